//! The statistics behind the tables, against known values and as properties.

use proptest::prelude::*;
use sinkbench_bench::stats::*;

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() < tol
}

#[test]
fn wilson_matches_known_values() {
    // Wilson 95% intervals (z = 1.96): 5/10, 0/10, 10/10, 7/10.
    let cases = [
        (5.0, 10, 0.2366, 0.7634),
        (0.0, 10, 0.0, 0.2775),
        (10.0, 10, 0.7225, 1.0),
        (7.0, 10, 0.3968, 0.8922),
    ];
    for (k, n, lo, hi) in cases {
        let (l, h) = wilson(k, n, Z95);
        assert!(
            close(l, lo, 1e-4) && close(h, hi, 1e-4),
            "{k}/{n}: [{l}, {h}]"
        );
    }
    // Ten trials give an interval about 0.3 either side, as the issue says.
    let (l, h) = wilson(5.0, 10, Z95);
    assert!(close(h - l, 0.53, 0.01));
}

#[test]
fn mcnemar_exact_matches_the_binomial() {
    assert!(close(mcnemar_exact(0, 6), 2.0 * 0.5f64.powi(6), 1e-12));
    assert!(close(mcnemar_exact(1, 9), 2.0 * 11.0 / 1024.0, 1e-12));
    assert!(close(mcnemar_exact(9, 1), mcnemar_exact(1, 9), 1e-15));
    assert_eq!(mcnemar_exact(3, 3), 1.0);
    assert_eq!(mcnemar_exact(0, 0), 1.0);
    // 0 vs 5 discordant pairs is not significant at 0.05 (p = 0.0625).
    assert!(close(mcnemar_exact(0, 5), 0.0625, 1e-12));
}

#[test]
fn paired_permutation_is_exact_for_small_n() {
    let a = [1.0; 10];
    let b = [0.0; 10];
    // Only the two all-same-sign arrangements of 1024 are as extreme.
    assert!(close(
        paired_permutation(&a, &b, 1000, 1),
        2.0 / 1024.0,
        1e-12
    ));
    assert_eq!(paired_permutation(&a, &a, 1000, 1), 1.0);
}

#[test]
fn bootstrap_is_seeded_and_brackets_the_mean() {
    let v = [0.0, 0.5, 1.0, 1.0, 0.5, 0.0, 1.0, 1.0, 0.5, 1.0];
    let (l, h) = bootstrap_mean(&v, 2000, 7);
    assert_eq!((l, h), bootstrap_mean(&v, 2000, 7));
    assert!(l < 0.65 && 0.65 < h, "[{l}, {h}]");
    assert_eq!(bootstrap_mean(&[0.5; 8], 500, 1), (0.5, 0.5));
    let (m, lo, hi) = score_interval(&[1.0, 0.0, 1.0, 1.0]);
    assert_eq!(m, 0.75);
    assert_eq!((lo, hi), wilson(3.0, 4, Z95), "0/1 scores use Wilson");
}

proptest! {
    #[test]
    fn wilson_brackets_the_rate(n in 1usize..200, frac in 0.0f64..=1.0) {
        let k = (frac * n as f64).round();
        let (l, h) = wilson(k, n, Z95);
        let p = k / n as f64;
        prop_assert!(0.0 <= l && l <= p + 1e-12 && p <= h + 1e-12 && h <= 1.0);
    }

    #[test]
    fn mcnemar_is_a_symmetric_probability(b in 0u64..60, c in 0u64..60) {
        let p = mcnemar_exact(b, c);
        prop_assert!(p > 0.0 && p <= 1.0);
        prop_assert!((p - mcnemar_exact(c, b)).abs() < 1e-12);
    }

    #[test]
    fn permutation_p_is_symmetric(a in prop::collection::vec(0.0f64..=1.0, 1..12), seed in 0u64..100) {
        let b: Vec<f64> = a.iter().map(|v| 1.0 - v).collect();
        let p = paired_permutation(&a, &b, 500, seed);
        prop_assert!(p > 0.0 && p <= 1.0);
        prop_assert!((p - paired_permutation(&b, &a, 500, seed)).abs() < 1e-12);
    }
}

#[test]
fn mmrv_and_pearson_follow_simplerenvs_definitions() {
    use sinkbench_bench::agreement::{mmrv, pearson};
    // Worked by hand: item 1 and item 2 swap order (real margin 0.5), item 0 is right.
    let (sim, real) = ([0.9, 0.5, 0.6], [0.8, 0.7, 0.2]);
    assert!(close(mmrv(&sim, &real), 1.0 / 3.0, 1e-12));
    // A tie in simulation against an order in reality is a violation (strict comparisons),
    // counted from the side whose real score is higher: (0 + 0.3) / 2.
    assert!(close(mmrv(&[0.5, 0.5], &[0.3, 0.6]), 0.15, 1e-12));
    // Right order everywhere: no violation, whatever the gaps.
    assert_eq!(mmrv(&[0.1, 0.2, 0.3], &[0.2, 0.5, 0.9]), 0.0);
    // Pearson of (1, 2, 3) and (2, 5, 9): 7 / sqrt(2 * 24.667).
    let r = pearson(&[0.1, 0.2, 0.3], &[0.2, 0.5, 0.9]).unwrap();
    assert!(close(r, 7.0 / (2.0f64 * (74.0 / 3.0)).sqrt(), 1e-9), "{r}");
    assert!(close(
        pearson(&[1.0, 2.0], &[2.0, 1.0]).unwrap(),
        -1.0,
        1e-12
    ));
    assert_eq!(pearson(&[0.5, 0.5], &[0.5, 0.5]), Some(1.0));
    assert_eq!(pearson(&[0.5, 0.5], &[0.1, 0.9]), None);
}

#[test]
fn trials_for_power_matches_the_textbook_and_the_exact_binomial_power() {
    // 50% against 80%: 39 per arm (the usual two-proportion sample size, alpha 0.05
    // two-sided, 80% power, no continuity correction); 65% against 85%: 73.
    assert_eq!(trials_for_power(0.5, 0.8), Some(39));
    assert_eq!(trials_for_power(0.8, 0.5), Some(39));
    assert_eq!(trials_for_power(0.65, 0.85), Some(73));
    assert_eq!(trials_for_power(0.4, 0.4), None);
    // The exact power of the z-test at that size, over every pair of binomial outcomes, is
    // about 80%; at a quarter of it, far less; the 10 real trials of the paper detect only
    // differences of about 0.5.
    for (p1, p2) in [(0.5, 0.8), (0.65, 0.85), (0.2, 0.6)] {
        let n = trials_for_power(p1, p2).unwrap();
        let power = exact_power(n, p1, p2);
        assert!(
            (0.74..0.88).contains(&power),
            "{p1} vs {p2}: n {n}, exact power {power}"
        );
        assert!(exact_power(n / 4, p1, p2) < 0.45);
    }
    assert!(trials_for_power(0.3, 0.8).unwrap() <= 16);
    assert!(trials_for_power(0.3, 0.5).unwrap() > 80);
}
