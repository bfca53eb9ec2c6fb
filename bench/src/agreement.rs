//! How well simulated scores agree with real ones, as SimplerEnv measures it
//! (`simpler_env/utils/metrics.py`): the Pearson correlation of the two score vectors, and the
//! mean maximum rank violation (MMRV), over items that are policies or tasks alike.
//!
//! MMRV: for each item `i`, the largest real-score margin `|real_i - real_j|` over the items
//! `j` whose order the simulation gets wrong (`(sim_i > sim_j) != (real_i > real_j)`, strict
//! comparisons, so a tie on one side and an order on the other is a violation); then the mean
//! over `i`. 0 means every order is right; it is in the scores' units.

/// Pearson's correlation of `sim` and `real` (equal lengths); 1 when the two are equal (as
/// SimplerEnv has it, so two constant and equal vectors agree), `None` when one of them is
/// constant and they differ, or there are fewer than two items.
pub fn pearson(sim: &[f64], real: &[f64]) -> Option<f64> {
    assert_eq!(
        sim.len(),
        real.len(),
        "pearson: vectors of different lengths"
    );
    if sim.len() < 2 {
        return None;
    }
    if sim == real {
        return Some(1.0);
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let (ms, mr) = (mean(sim), mean(real));
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for (s, r) in sim.iter().zip(real) {
        sxy += (s - ms) * (r - mr);
        sxx += (s - ms) * (s - ms);
        syy += (r - mr) * (r - mr);
    }
    if sxx == 0.0 || syy == 0.0 {
        return None;
    }
    Some(sxy / (sxx * syy).sqrt())
}

/// SimplerEnv's mean maximum rank violation of `sim` against `real` (equal lengths).
pub fn mmrv(sim: &[f64], real: &[f64]) -> f64 {
    assert_eq!(sim.len(), real.len(), "mmrv: vectors of different lengths");
    if sim.is_empty() {
        return 0.0;
    }
    let worst: f64 = (0..sim.len())
        .map(|i| {
            (0..sim.len())
                .filter(|&j| (sim[i] > sim[j]) != (real[i] > real[j]))
                .map(|j| (real[i] - real[j]).abs())
                .fold(0.0, f64::max)
        })
        .sum();
    worst / sim.len() as f64
}
