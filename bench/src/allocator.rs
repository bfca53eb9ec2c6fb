//! How the `sinkbench` binary's allocator (mimalloc) treats freed memory.
//!
//! Where it sits in the data flow: [`crate::process::prepare`] calls [`keep_freed_pages`]
//! first thing in `main` (and in the benches that time what it runs); every allocation of training, evaluation and
//! collection then goes through mimalloc with that setting.
//!
//! mimalloc 3 hands freed pages back to the kernel ("purges" them) a second after they were
//! freed. A `small` training step takes about a second and frees and reallocates the same
//! large activation buffers each step, so the kernel zeroes them and faults them in again
//! every step: 300,000 minor page faults in 40 steps, and 11% of the wall time
//! (docs/training.md, Speed). The process's working set is the same each step, so keeping
//! the pages costs no more memory at its peak.

/// mimalloc's `mi_option_purge_delay` (its index in mimalloc 3's `mi_option_e`).
const PURGE_DELAY: libmimalloc_sys::mi_option_t = 15;

/// Tells mimalloc never to purge freed pages, unless `MIMALLOC_PURGE_DELAY` says otherwise.
/// Call it at the start of `main`, before any thread starts (mimalloc's options are not
/// thread-safe to set).
pub fn keep_freed_pages() {
    if std::env::var_os("MIMALLOC_PURGE_DELAY").is_none() {
        // SAFETY: mi_option_set writes one option slot; called before other threads run.
        #[allow(unsafe_code)]
        unsafe {
            libmimalloc_sys::mi_option_set(PURGE_DELAY, -1)
        };
    }
}

/// mimalloc's purge delay now, in milliseconds (-1: never).
pub fn purge_delay_ms() -> std::ffi::c_long {
    // SAFETY: mi_option_get reads one option slot.
    #[allow(unsafe_code)]
    unsafe {
        libmimalloc_sys::mi_option_get(PURGE_DELAY)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_option_is_mimallocs_purge_delay_and_is_turned_off() {
        let left_to_us = std::env::var_os("MIMALLOC_PURGE_DELAY").is_none();
        if left_to_us {
            // mimalloc 3's documented default for purge_delay: 1000 ms. Another index
            // (an upgrade that renumbers the options) reads another default.
            assert_eq!(purge_delay_ms(), 1000);
        }
        keep_freed_pages();
        if left_to_us {
            assert_eq!(purge_delay_ms(), -1);
        }
    }
}
