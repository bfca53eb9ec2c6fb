//! Batched inference across the trials that run at once.
//!
//! Where it sits in the data flow: every trial's [`super::VlaPolicy`] of a run may share one
//! [`Batcher`] over the run's one model. A trial's step hands its request (image pixels and
//! prompt ids) to the batcher and blocks; the batcher runs the requests that arrived together
//! as one [`PrismaticVla::generate_batch`], so that a GPU reads the 7B weights once per token
//! for several trials instead of once per trial. Whoever's request has waited long enough, or
//! completes a full batch, runs the batch for everyone in it (no extra thread).
//!
//! Which requests share a batch depends on timing; the results do not, as far as the device's
//! arithmetic allows: on the CPU a batched row is bit for bit its request's own generation
//! (tests/policies_golden.rs). GPU kernels may round a batch differently from a single row.

use std::collections::BTreeMap;
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::time::{Duration, Instant};

use super::error::{ModelError, Result};
use super::model::{Generation, GenerationRequest, PrismaticVla};

/// How long a request waits for others before it runs with those that came (default).
pub const DEFAULT_WAIT: Duration = Duration::from_millis(20);

/// Gathers concurrent generation requests into batches of up to `max_batch`.
pub struct Batcher {
    model: Arc<PrismaticVla>,
    max_batch: usize,
    wait: Duration,
    lanes: usize,
    state: Mutex<State>,
    changed: Condvar,
}

#[derive(Default)]
struct State {
    next_id: u64,
    pending: Vec<Pending>,
    finished: BTreeMap<u64, std::result::Result<Generation, String>>,
    /// Requests run so far and the batches they ran in (for the manifest and tests).
    requests: u64,
    batches: u64,
    /// Batches running now, and the most that ever ran at once.
    running: usize,
    peak_running: usize,
}

struct Pending {
    id: u64,
    request: GenerationRequest,
    max_new: usize,
    since: Instant,
}

impl Batcher {
    /// A batcher over `model` running up to `max_batch` requests at once, each waiting at most
    /// `wait` for company.
    pub fn new(model: Arc<PrismaticVla>, max_batch: usize, wait: Duration) -> Self {
        // A GPU runs one batch at a time best; the CPU one per core.
        let lanes = if model.device().is_cpu() {
            std::thread::available_parallelism().map_or(1, |n| n.get())
        } else {
            1
        };
        Batcher {
            model,
            max_batch: max_batch.max(1),
            wait,
            lanes,
            state: Mutex::new(State::default()),
            changed: Condvar::new(),
        }
    }

    /// This batcher with at most `lanes` batches running at once (at least 1).
    pub fn with_lanes(mut self, lanes: usize) -> Self {
        self.lanes = lanes.max(1);
        self
    }

    /// The most batches that run at once.
    pub fn lanes(&self) -> usize {
        self.lanes
    }

    /// The most batches that have run at once so far (for tests).
    pub fn peak_running(&self) -> usize {
        self.lock().map(|s| s.peak_running).unwrap_or(0)
    }

    /// The model the batches run on.
    pub fn model(&self) -> &Arc<PrismaticVla> {
        &self.model
    }

    /// The largest batch.
    pub fn max_batch(&self) -> usize {
        self.max_batch
    }

    /// Requests served and batches run so far.
    pub fn counts(&self) -> (u64, u64) {
        self.lock()
            .map(|s| (s.requests, s.batches))
            .unwrap_or((0, 0))
    }

    fn lock(&self) -> Result<MutexGuard<'_, State>> {
        self.state
            .lock()
            .map_err(|_| ModelError::Batch("the batcher's lock is poisoned".into()))
    }

    /// Generates for `request` (up to `max_new` tokens), in a batch with whatever requests of
    /// the same budget arrive meanwhile.
    pub fn generate(&self, request: GenerationRequest, max_new: usize) -> Result<Generation> {
        let mut st = self.lock()?;
        let id = st.next_id;
        st.next_id += 1;
        st.pending.push(Pending {
            id,
            request,
            max_new,
            since: Instant::now(),
        });
        self.changed.notify_all();
        loop {
            if let Some(r) = st.finished.remove(&id) {
                return r.map_err(ModelError::Batch);
            }
            let Some(since) = st.pending.iter().find(|p| p.id == id).map(|p| p.since) else {
                // Another request's batch took this one: wait for its result.
                st = self
                    .changed
                    .wait(st)
                    .map_err(|_| ModelError::Batch("the batcher's lock is poisoned".into()))?;
                continue;
            };
            if st.running >= self.lanes {
                // Every lane is busy: gather until one frees.
                st = self
                    .changed
                    .wait(st)
                    .map_err(|_| ModelError::Batch("the batcher's lock is poisoned".into()))?;
                continue;
            }
            let company = st.pending.iter().filter(|p| p.max_new == max_new).count();
            let waited = since.elapsed();
            if company < self.max_batch && waited < self.wait {
                st = self
                    .changed
                    .wait_timeout(st, self.wait - waited)
                    .map_err(|_| ModelError::Batch("the batcher's lock is poisoned".into()))?
                    .0;
                continue;
            }
            // Lead: this request and the oldest others of its budget, up to a full batch.
            let mut taken: Vec<Pending> = Vec::new();
            let mut rest = Vec::new();
            let mut mine_taken = false;
            for p in std::mem::take(&mut st.pending) {
                // Room for others, keeping a place for this request until it is in.
                let room = self.max_batch - taken.len() - usize::from(!mine_taken);
                if p.id == id {
                    mine_taken = true;
                    taken.push(p);
                } else if p.max_new == max_new && room > 0 {
                    taken.push(p);
                } else {
                    rest.push(p);
                }
            }
            st.pending = rest;
            st.running += 1;
            st.peak_running = st.peak_running.max(st.running);
            drop(st);
            let ids: Vec<u64> = taken.iter().map(|p| p.id).collect();
            let requests: Vec<GenerationRequest> = taken.into_iter().map(|p| p.request).collect();
            let result = self.model.generate_batch(&requests, max_new);
            st = self.lock()?;
            st.running -= 1;
            st.requests += ids.len() as u64;
            st.batches += 1;
            match result {
                Ok(generations) => {
                    for (k, g) in ids.into_iter().zip(generations) {
                        st.finished.insert(k, Ok(g));
                    }
                }
                Err(e) => {
                    for k in ids {
                        st.finished.insert(k, Err(e.to_string()));
                    }
                }
            }
            self.changed.notify_all();
        }
    }
}
