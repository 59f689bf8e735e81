//! Statistical checks of the weighted circular mean (probrob.md §9).

use mcl_geometry::{angle_diff, weighted_circular_mean, wrap_angle};
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};
use rand_xoshiro::Xoshiro256PlusPlus;
use std::f64::consts::PI;

#[test]
fn wrapped_normal_around_pi() {
    // A wrapped N(π, 0.3²) cloud straddles the seam: half the samples sit near −π.
    let n = 200_000;
    let sigma = 0.3;
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(20261214);
    let normal = Normal::new(PI, sigma).expect("valid normal");
    let angles: Vec<f64> = (0..n)
        .map(|_| wrap_angle(normal.sample(&mut rng)))
        .collect();
    let weights = vec![1.0; n];
    let m = weighted_circular_mean(&angles, &weights).expect("concentrated cloud");
    // The circular mean's standard error is about σ/√n; 4 SE.
    let tol = 4.0 * sigma / (n as f64).sqrt();
    assert!(
        angle_diff(m.mean, PI).abs() < tol,
        "mean {} vs π (tolerance {tol:e})",
        m.mean
    );
    // −2 ln R̄ estimates σ² = 0.09 for a wrapped normal; 2 % relative (spec §9; the estimator's
    // relative SE at n = 2e5 is about 0.3 %).
    assert!(
        (m.variance() - sigma * sigma).abs() < 0.02 * sigma * sigma,
        "var {}",
        m.variance()
    );
    // Power: the arithmetic mean is nowhere near ±π here; it lands within a few tenths of 0.
    let arithmetic = angles.iter().sum::<f64>() / n as f64;
    assert!(
        angle_diff(arithmetic, PI).abs() > 1.0,
        "arithmetic mean {arithmetic}"
    );
}

#[test]
fn weights_shift_the_mean() {
    // Two clusters at ±0.5 with weights 3:1: the mean is atan2(3 sin .5 − sin .5, 4 cos .5).
    let angles = [0.5, -0.5];
    let m = weighted_circular_mean(&angles, &[3.0, 1.0]).expect("defined");
    let expected = (2.0 * 0.5f64.sin()).atan2(4.0 * 0.5f64.cos());
    // 1e-15: four roundings.
    assert!((m.mean - expected).abs() < 1e-15);
    // Scaling every weight changes nothing (up to round-off).
    let m2 = weighted_circular_mean(&angles, &[300.0, 100.0]).expect("defined");
    assert!((m2.mean - m.mean).abs() < 1e-15);
}
