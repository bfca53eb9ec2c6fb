//! The statistics behind the tables: Wilson intervals for success rates, bootstrap intervals
//! for partial-credit means, exact McNemar for paired successes, and a paired sign-flip
//! permutation test for paired scores. Resampling is seeded, so a table is reproducible.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// z for a two-sided 95% interval.
pub const Z95: f64 = 1.959963984540054;

/// Wilson score interval for `k` successes in `n` trials.
pub fn wilson(k: f64, n: usize, z: f64) -> (f64, f64) {
    if n == 0 {
        return (0.0, 1.0);
    }
    let n = n as f64;
    let p = k / n;
    let z2 = z * z;
    let centre = (p + z2 / (2.0 * n)) / (1.0 + z2 / n);
    let half = z / (1.0 + z2 / n) * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt();
    ((centre - half).max(0.0), (centre + half).min(1.0))
}

/// Percentile bootstrap 95% interval of the mean (`resamples` draws, seeded).
pub fn bootstrap_mean(values: &[f64], resamples: usize, seed: u64) -> (f64, f64) {
    if values.is_empty() {
        return (0.0, 1.0);
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let n = values.len();
    let mut means: Vec<f64> = (0..resamples)
        .map(|_| (0..n).map(|_| values[rng.random_range(0..n)]).sum::<f64>() / n as f64)
        .collect();
    means.sort_by(f64::total_cmp);
    let q = |p: f64| means[((p * (resamples - 1) as f64).round() as usize).min(resamples - 1)];
    (q(0.025), q(0.975))
}

/// Mean and 95% interval of trial scores: Wilson when every score is 0 or 1, else bootstrap.
pub fn score_interval(scores: &[f64]) -> (f64, f64, f64) {
    let n = scores.len();
    let mean = if n == 0 {
        0.0
    } else {
        scores.iter().sum::<f64>() / n as f64
    };
    let binary = scores.iter().all(|s| *s == 0.0 || *s == 1.0);
    let (lo, hi) = if binary {
        wilson(scores.iter().sum(), n, Z95)
    } else {
        bootstrap_mean(scores, 2000, 0x5eed)
    };
    (mean, lo, hi)
}

fn ln_choose(n: u64, k: u64) -> f64 {
    let lf = |m: u64| (1..=m).map(|i| (i as f64).ln()).sum::<f64>();
    lf(n) - lf(k) - lf(n - k)
}

/// Exact two-sided McNemar test on the discordant pairs: `b` trials only A solved, `c` only B.
pub fn mcnemar_exact(b: u64, c: u64) -> f64 {
    let n = b + c;
    if n == 0 {
        return 1.0;
    }
    let k = b.min(c);
    let tail: f64 = (0..=k)
        .map(|i| (ln_choose(n, i) - n as f64 * std::f64::consts::LN_2).exp())
        .sum();
    (2.0 * tail).min(1.0)
}

/// Paired sign-flip permutation test of the mean difference `a - b`; exact up to 2^16
/// arrangements, else `resamples` random flips (seeded). Returns the two-sided p-value.
pub fn paired_permutation(a: &[f64], b: &[f64], resamples: usize, seed: u64) -> f64 {
    let d: Vec<f64> = a
        .iter()
        .zip(b)
        .map(|(x, y)| x - y)
        .filter(|v| *v != 0.0)
        .collect();
    let n = d.len();
    if n == 0 {
        return 1.0;
    }
    let observed = d.iter().sum::<f64>().abs() - 1e-12;
    let (mut hits, mut total) = (0u64, 0u64);
    if n <= 16 {
        for mask in 0u32..(1 << n) {
            let s: f64 = d
                .iter()
                .enumerate()
                .map(|(i, v)| if mask >> i & 1 == 1 { -v } else { *v })
                .sum();
            hits += (s.abs() >= observed) as u64;
            total += 1;
        }
    } else {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        for _ in 0..resamples {
            let s: f64 = d
                .iter()
                .map(|v| if rng.random_bool(0.5) { -v } else { *v })
                .sum();
            hits += (s.abs() >= observed) as u64;
            total += 1;
        }
    }
    hits as f64 / total as f64
}

/// Paired bootstrap 95% interval of the mean difference `a - b`.
pub fn paired_bootstrap(a: &[f64], b: &[f64], resamples: usize, seed: u64) -> (f64, f64) {
    let d: Vec<f64> = a.iter().zip(b).map(|(x, y)| x - y).collect();
    bootstrap_mean(&d, resamples, seed)
}

/// Smallest difference in success rate a paired test on `n` trials can detect at 95%
/// confidence with 80% power, for baseline rate `p` (normal approximation).
pub fn detectable_difference(n: usize, p: f64) -> f64 {
    if n == 0 {
        return 1.0;
    }
    let sd = (2.0 * p.max(0.05) * (1.0 - p.min(0.95))).sqrt();
    ((Z95 + Z80) * sd / (n as f64).sqrt()).min(1.0)
}

/// Trials per arm that a two-sided two-proportion z-test at level 0.05 needs to detect rates
/// `p1` against `p2` with 80% power (Fleiss' formula without continuity correction: the
/// textbook sample size for comparing two success rates). Unpaired, so conservative for
/// paired trials whose outcomes go together. `None` when the rates are equal.
pub fn trials_for_power(p1: f64, p2: f64) -> Option<usize> {
    let d = (p1 - p2).abs();
    if d < 1e-12 {
        return None;
    }
    let pbar = (p1 + p2) / 2.0;
    let a = Z95 * (2.0 * pbar * (1.0 - pbar)).sqrt();
    let b = Z80 * (p1 * (1.0 - p1) + p2 * (1.0 - p2)).sqrt();
    Some(((a + b).powi(2) / (d * d)).ceil().max(1.0) as usize)
}

/// The standard normal's 80th percentile (`z` for 80% power).
pub const Z80: f64 = 0.841_621_233_572_914_3;

/// The exact power of the two-sided pooled two-proportion z-test at level 0.05 with `n`
/// trials per arm and true rates `p1`, `p2`: the probability, summed over every pair of
/// binomial outcomes, that the test rejects. The check on [`trials_for_power`].
pub fn exact_power(n: usize, p1: f64, p2: f64) -> f64 {
    let pmf = |p: f64| -> Vec<f64> {
        // Binomial probabilities by the recurrence, in log space for large n.
        let ln_c = |k: usize| -> f64 {
            (1..=k)
                .map(|i| ((n - k + i) as f64 / i as f64).ln())
                .sum::<f64>()
        };
        (0..=n)
            .map(|k| {
                if p <= 0.0 {
                    return if k == 0 { 1.0 } else { 0.0 };
                }
                if p >= 1.0 {
                    return if k == n { 1.0 } else { 0.0 };
                }
                (ln_c(k) + k as f64 * p.ln() + (n - k) as f64 * (1.0 - p).ln()).exp()
            })
            .collect()
    };
    let (a, b) = (pmf(p1), pmf(p2));
    let nf = n as f64;
    let mut power = 0.0;
    for (k1, pa) in a.iter().enumerate() {
        for (k2, pb) in b.iter().enumerate() {
            let pooled = (k1 + k2) as f64 / (2.0 * nf);
            let se = (pooled * (1.0 - pooled) * 2.0 / nf).sqrt();
            let diff = (k1 as f64 - k2 as f64) / nf;
            if se > 0.0 && (diff / se).abs() > Z95 {
                power += pa * pb;
            }
        }
    }
    power
}
