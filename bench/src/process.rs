//! The process-wide settings the `sinkbench` binary makes before any thread starts.
//!
//! Where it sits in the data flow: `main`, and the benches that time what the binary runs,
//! call [`prepare`] first thing; every allocation, frame and model op of the process then runs
//! under these settings: glibc's malloc keeps freed memory for Mesa's rasterizer
//! (`sinkbench_sim::render::keep_freed_memory`), mimalloc keeps freed pages for training
//! ([`crate::allocator`]), and candle reads its CPU threads from the environment
//! (`sinkbench_policies::prismatic::set_candle_threads`).

/// Makes the three settings. Call it at the start of `main`, before any thread starts.
pub fn prepare() {
    sinkbench_sim::render::keep_freed_memory();
    #[cfg(not(target_env = "msvc"))]
    crate::allocator::keep_freed_pages();
    sinkbench_policies::prismatic::set_candle_threads();
}
