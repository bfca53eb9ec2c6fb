//! One process-wide setting that software rendering needs to be fast.
//!
//! Mesa's software rasterizers (lavapipe, llvmpipe) allocate and free large blocks every frame.
//! glibc's malloc hands blocks that large back to the kernel as soon as they are freed, so each
//! frame faults its memory back in page by page: on this project's 2-core machine that is a
//! third of a 256x256 frame's time (6.5 ms against 4.1 ms, `cargo bench -p sinkbench-sim
//! --bench render`). The `sinkbench` binary and the benchmarks call [`keep_freed_memory`]
//! first thing; a program that links the library and renders on a CPU may do the same.

/// Tells glibc's malloc to serve large blocks from its heap and keep freed memory for reuse
/// (mmap threshold 64 MiB, trim threshold 512 MiB), which holds on to at most the peak memory
/// the process already used. Does nothing on other C libraries. Call it before starting
/// threads.
pub fn keep_freed_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        // SAFETY: mallopt only changes two of glibc's malloc tuning parameters; it takes plain
        // integers, touches no memory of ours, and is documented as safe to call at any time
        // (the values apply to later allocations).
        #[allow(unsafe_code)]
        unsafe {
            libc::mallopt(libc::M_MMAP_THRESHOLD, 64 << 20);
            libc::mallopt(libc::M_TRIM_THRESHOLD, 512 << 20);
        }
    }
}
