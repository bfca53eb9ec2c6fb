//! Parallel trials on plain threads.
//!
//! Where it sits in the data flow: [`crate::runner::evaluate`] runs its trials through
//! [`run_on_threads`]. A trial blocks for long stretches: on the shared batcher
//! ([`sinkbench_policies::prismatic::Batcher`]) until its batch runs, on a policy server.
//! Trials must therefore not be rayon jobs: a rayon worker that waits for a join (candle's
//! matrix products split over rayon) steals other jobs of its pool onto its own stack, so a
//! thread leading a batch could start another trial inside that batch's matrix product, whose
//! request then waited for the batch that its own thread was leading: every trial asleep, the
//! evaluation hung. Plain threads take the next trial only when the last one returned, and
//! their matrix products run on rayon's global pool, whose workers hold no trials.

use std::sync::atomic::{AtomicUsize, Ordering};

/// `f` of every item, on up to `threads` threads at once, each thread taking the next item
/// when it finishes one; the results in the items' order. Each thread keeps its own
/// (index, result) pairs and hands them back when it joins: no shared, lockable output.
pub fn run_on_threads<T, R, F>(items: &[T], threads: usize, f: F) -> Vec<R>
where
    T: Sync,
    R: Send,
    F: Fn(&T) -> R + Sync,
{
    let next = AtomicUsize::new(0);
    let threads = threads.clamp(1, items.len().max(1));
    let mut out: Vec<Option<R>> = (0..items.len()).map(|_| None).collect();
    std::thread::scope(|s| {
        let handles: Vec<_> = (0..threads)
            .map(|_| {
                s.spawn(|| {
                    let mut done = Vec::new();
                    loop {
                        let i = next.fetch_add(1, Ordering::Relaxed);
                        let Some(item) = items.get(i) else {
                            return done;
                        };
                        done.push((i, f(item)));
                    }
                })
            })
            .collect();
        for h in handles {
            // A panicking item panics the caller, as it would have run on the caller's thread.
            let done = h.join().unwrap_or_else(|e| std::panic::resume_unwind(e));
            for (i, r) in done {
                out[i] = Some(r);
            }
        }
    });
    out.into_iter()
        .map(|r| r.expect("every item ran"))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rayon::prelude::*;
    use std::sync::{mpsc, Barrier};
    use std::time::Duration;

    #[test]
    fn results_come_back_in_the_items_order() {
        let items: Vec<u64> = (0..50).collect();
        let out = run_on_threads(&items, 3, |&x| x * x);
        assert_eq!(out, items.iter().map(|x| x * x).collect::<Vec<_>>());
        assert!(run_on_threads(&Vec::<u8>::new(), 4, |&x| x).is_empty());
    }

    #[test]
    fn a_panicking_item_panics_the_caller_after_the_others_ran() {
        let ran = AtomicUsize::new(0);
        let items: Vec<u32> = (0..8).collect();
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            run_on_threads(&items, 3, |&x| {
                assert_ne!(x, 2, "item 2 fails");
                ran.fetch_add(1, Ordering::Relaxed);
                x
            })
        }));
        assert!(r.is_err());
        // The panicking thread stops taking items; the other two run the rest.
        assert_eq!(ran.load(Ordering::Relaxed), 7);
    }

    /// Items that use rayon inside and then wait for each other (as trials wait for their
    /// batch) all run at once on their own threads: none is started on another's stack.
    #[test]
    fn blocking_items_that_use_rayon_run_side_by_side() {
        let n = 6;
        let (tx, rx) = mpsc::channel();
        std::thread::spawn(move || {
            let barrier = Barrier::new(n);
            let items: Vec<usize> = (0..n).collect();
            let sums = run_on_threads(&items, n, |&i| {
                let s: u64 = (0..20_000u64).into_par_iter().map(|x| x % 7).sum();
                barrier.wait();
                s + i as u64
            });
            let _ = tx.send(sums);
        });
        let sums = rx
            .recv_timeout(Duration::from_secs(60))
            .expect("the items waited for each other forever");
        let base: u64 = (0..20_000u64).map(|x| x % 7).sum();
        assert_eq!(sums, (0..n as u64).map(|i| base + i).collect::<Vec<_>>());
    }
}
