//! `LogWeights::with_precision(Precision::Single)`: the exponentials by `mcl_math::exp_single`
//! (relative error below 1.1e-8, 0 below e⁻⁷⁰⁸). The normalisation agrees with the
//! double-precision one to that error, the counts stay unbiased, and a weight flushed to 0 is
//! never drawn. Fixed seeds, so deterministic.

mod common;

use common::{exact, moments, normalised};
use mcl_math::Precision;
use mcl_resample::{LogWeights, Resampler, Scheme, offspring_counts};
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

/// Log-weights over a wide range: most in [−40, 0], some near −1e4 (underflow in linear
/// space), some −∞ (zero weights), across several chunks.
fn raw(n: usize, seed: u64) -> Vec<f64> {
    let mut r = Xoshiro256PlusPlus::seed_from_u64(seed);
    (0..n)
        .map(|i| match i % 97 {
            0 => f64::NEG_INFINITY,
            1 => -1e4 + r.random::<f64>(),
            _ => -40.0 * r.random::<f64>(),
        })
        .collect()
}

#[test]
fn single_precision_normalisation_agrees_with_double() {
    let lw = raw(100_003, 4);
    let mut d = LogWeights::from_log_weights(lw.clone());
    let mut s = LogWeights::from_log_weights(lw).with_precision(Precision::Single);
    assert_eq!(s.precision(), Precision::Single);
    let (nd, ns) = (d.normalize().unwrap(), s.normalize().unwrap());
    // S has a relative error below 1.1e-8 (each term's, summed in the same order), so ln S
    // moves by less than 1.1e-8 + round-off, and ESS = S²/Q by less than 3.3e-8 relative.
    assert!(
        (ns.log_total - nd.log_total).abs() < 1.2e-8,
        "{ns:?} {nd:?}"
    );
    assert!((ns.ess / nd.ess - 1.0).abs() < 3.5e-8, "{ns:?} {nd:?}");
    let (ld, ls) = (d.log_weights(), s.log_weights());
    let worst = ld
        .iter()
        .zip(ls)
        .filter(|(a, _)| a.is_finite())
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(worst < 1.2e-8, "{worst:e}");
    // Power: the precision was applied (the bits differ somewhere), and zero weights stay −∞.
    assert_ne!(ns.log_total.to_bits(), nd.log_total.to_bits());
    assert!(ls.iter().step_by(97).all(|l| *l == f64::NEG_INFINITY));
    // ess() uses the same exponentials.
    let mut s2 = LogWeights::from_log_weights(raw(100_003, 4)).with_precision(Precision::Single);
    let e = s2.ess().unwrap();
    assert_eq!(e.to_bits(), ns.ess.to_bits());
    assert!(s2.normalize().is_ok());
}

#[test]
fn single_precision_counts_are_unbiased() {
    // The skewed weights of tests/statistical.rs (two exact zeros), as log-weights shifted far
    // down (−5000: their linear values underflow f64), each scheme, 40 000 trials; Bonferroni
    // z = 4.5 over 20 indices (family-wise α ≈ 1.4e-4). The exact means are those of the
    // double-precision weights: the exponentials' 1.1e-8 moves a mean by at most 20·1.1e-8,
    // far below the 4.5 standard errors (≥ 1e-4 here) of the test.
    const RAW: [f64; 20] = [
        0.0, 5.0, 0.06, 1.0, 2.0, 3.0, 0.5, 8.0, 1.5, 0.3, 2.2, 0.0, 4.0, 0.7, 1.1, 0.9, 6.0,
        0.002, 2.5, 14.388,
    ];
    let w = normalised(&RAW);
    let logs: Vec<f64> = RAW.iter().map(|v| v.ln() - 5000.0).collect();
    let n = w.len();
    for (k, scheme) in Scheme::ALL.into_iter().enumerate() {
        let r = Resampler::new(scheme);
        let base = LogWeights::from_log_weights(logs.clone()).with_precision(Precision::Single);
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(300 + k as u64);
        let mut anc = vec![0u32; n];
        let mo = moments(
            (0..40_000).map(|_| {
                let mut lw = base.clone();
                r.resample(&mut lw, &mut anc, &mut rng)
                    .expect("valid weights");
                offspring_counts(&anc, n).expect("ancestors in range")
            }),
            n,
        );
        let ex = exact(scheme, &w, n);
        let mut worst: f64 = 0.0;
        for i in 0..n {
            let v = ex.var(i);
            if v > 0.0 {
                worst = worst.max(((mo.mean[i] - ex.mean(i)) / (v / 40_000.0).sqrt()).abs());
            }
        }
        assert!(worst < 4.5, "{scheme}: max |z| {worst}");
        assert_eq!(
            (mo.max[0], mo.max[11]),
            (0, 0),
            "{scheme}: a zero weight drawn"
        );
        // Power: 3 % more weight on index 19 (N·w̃ = 5.31) moves its mean by 0.12, at least
        // 12 standard errors (multinomial's, the largest: sqrt(3.9 / 40 000) = 0.0099).
    }
}

#[test]
fn weights_flushed_to_zero_are_never_drawn() {
    // Index 1 lies 800 below the largest log-weight: exp_single gives exactly +0 there (that
    // value is asserted in mcl-math's tests/accuracy.rs, `exp_single_special_values`). This
    // checks the resample path around a flushed weight: it succeeds and never draws it. What it
    // can catch is a flush that made a NaN or a negative weight (an error or a drawn index);
    // a tiny positive weight instead of 0 would pass, being drawn with probability ~1e-308.
    let logs = vec![0.0, -800.0, -1.0, -2.0];
    for scheme in Scheme::ALL {
        let r = Resampler::new(scheme);
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(9);
        let mut anc = vec![0u32; 4];
        for _ in 0..2000 {
            let mut lw =
                LogWeights::from_log_weights(logs.clone()).with_precision(Precision::Single);
            r.resample(&mut lw, &mut anc, &mut rng).unwrap();
            assert!(!anc.contains(&1), "{scheme}: {anc:?}");
        }
    }
}
