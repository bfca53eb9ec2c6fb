//! candle's threads on the CPU, set once per process.
//!
//! Where it sits in the data flow: before any model runs, the `sinkbench` binary (and the
//! benches that time what it runs) call [`set_candle_threads`]; every matrix product and
//! elementwise op of [`super::llama`], [`super::vit`] and training then runs with what it set.
//!
//! Two defaults of candle-core 0.11 cost an evaluation 42% of its wall time on the 2-core
//! development machine (docs/performance.md):
//! - it asks for its thread count at every matrix product (`utils::get_num_threads`) and,
//!   unless `RAYON_NUM_THREADS` is set, counts the physical cores each time, which on Linux
//!   machines without CPU capacities (most x86 ones) means reading and parsing /proc/cpuinfo;
//! - large elementwise ops split across its own pool of spinning threads
//!   (`CANDLE_NUM_THREADS`), whose waits spin against the trials' other threads: an evaluation
//!   already keeps every core busy with one batch per core, physics and rendering. Training
//!   did not measurably gain from that pool either.

/// Sets, where the user has not: `RAYON_NUM_THREADS` to the count candle would compute, so
/// that candle reads it instead of counting cores at every matrix product (rayon's global
/// pool, which the same variable would size, is built first with its own default, the
/// logical CPUs); and `CANDLE_NUM_THREADS` to 1, so that elementwise ops run on the thread
/// that calls them. Matrix products still split across threads, and no result changes: the
/// split is of independent outputs. Call it at the start of `main`, before any thread starts
/// (it sets environment variables).
pub fn set_candle_threads() {
    if std::env::var_os("RAYON_NUM_THREADS").is_none() {
        let count = candle_core::utils::get_num_threads();
        // Fails only when the global pool exists already; it then keeps its size either way.
        let _ = rayon::ThreadPoolBuilder::new().build_global();
        std::env::set_var("RAYON_NUM_THREADS", count.to_string());
    }
    if std::env::var_os("CANDLE_NUM_THREADS").is_none() {
        std::env::set_var("CANDLE_NUM_THREADS", "1");
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_count_is_candles_own_and_is_then_read_from_the_environment() {
        let before = candle_core::utils::get_num_threads();
        let pool_left_to_user = std::env::var("CANDLE_NUM_THREADS").ok();
        set_candle_threads();
        let set = std::env::var("RAYON_NUM_THREADS").expect("set");
        assert_eq!(set.parse::<usize>().ok(), Some(before));
        assert_eq!(candle_core::utils::get_num_threads(), before);
        let pool = std::env::var("CANDLE_NUM_THREADS").ok();
        assert_eq!(pool, pool_left_to_user.or(Some("1".into())));
    }
}
