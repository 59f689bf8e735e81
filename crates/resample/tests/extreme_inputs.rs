//! Extreme but type-valid inputs to the public API: each test names the defect it catches.

use mcl_resample::{Execution, LogWeights, Resampler, Scheme};

/// The normalised weights `exp ℓ_i` of `w`, which must be normalised.
fn weights(w: &LogWeights) -> Vec<f64> {
    (0..w.len())
        .map(|i| w.weight(i).expect("normalised"))
        .collect()
}

/// Catches: `normalize` subtracting `log_total = m + ln S` rounded, which for |m| ≳ 1e16 loses
/// ln S (in part or whole): `[−1e17, −1e17]` came out as log-weights (0, 0), so
/// `weight(i) = 1` for both and Σ w̃ = 2 while `is_normalized()` said 1; 1000 equal log-weights
/// of −5e15 summed to 0.91, `[−1e16, −1e16 + 2]` to 1.135, and `[f64::MAX, f64::MAX]` to 2.
/// The log-weights and the ESS are right now, in every precision and execution; ordinary
/// log-weights keep their bits (the value-stability tests).
#[test]
fn huge_log_weights_normalise_to_one() {
    let cases: Vec<(Vec<f64>, Vec<f64>)> = vec![
        (vec![-1e17, -1e17], vec![0.5, 0.5]),
        (vec![1e17, 1e17], vec![0.5, 0.5]),
        (vec![f64::MAX, f64::MAX], vec![0.5, 0.5]),
        (
            vec![f64::MIN, f64::MIN, f64::NEG_INFINITY],
            vec![0.5, 0.5, 0.0],
        ),
        (vec![-5e15; 1000], vec![1e-3; 1000]),
        (
            vec![-1e16, -1e16 + 2.0],
            vec![1.0 / (1.0 + 2f64.exp()), 1.0 / (1.0 + (-2f64).exp())],
        ),
    ];
    let execs = [
        Execution::new(),
        Execution::new()
            .with_chunk_len(3)
            .unwrap()
            .with_parallel_threshold(0),
    ];
    for (raw, want) in &cases {
        for exec in execs {
            for p in [mcl_math::Precision::Double, mcl_math::Precision::Single] {
                let mut w = LogWeights::from_log_weights(raw.clone())
                    .with_execution(exec)
                    .with_precision(p);
                let n = w.normalize().unwrap();
                let got = weights(&w);
                let sum: f64 = got.iter().sum();
                // Tolerance: the round-off of ln S and of summing up to 1000 weights.
                assert!((sum - 1.0).abs() < 1e-12, "{:?}: Σ w̃ = {sum}", &raw[..2]);
                for (g, e) in got.iter().zip(want) {
                    // Single precision: exp_single's 1.1e-8 relative error.
                    assert!((g - e).abs() <= 2e-8 * e, "{:?}: {g} vs {e}", &raw[..2]);
                }
                let ess_want = 1.0 / want.iter().map(|x| x * x).sum::<f64>();
                // 1e-6: the ESS squares the weights, doubling exp_single's 1.1e-8 relative error
                // and more through 1000 terms; far below any wrong normalisation (a factor 2).
                assert!((n.ess - ess_want).abs() < 1e-6 * ess_want);
            }
        }
    }
    // A resample from such weights leaves uniform weights; the ancestors avoid the zero one.
    let mut w = LogWeights::from_log_weights(vec![f64::MIN, f64::NEG_INFINITY, f64::MIN]);
    let mut a = vec![0u32; 4];
    Resampler::new(Scheme::Systematic)
        .resample_keyed(&mut w, &mut a, 7)
        .unwrap();
    assert_eq!(a, [0, 0, 2, 2]);
    assert_eq!(weights(&w), [0.25; 4]);
}

/// Ordinary log-weights (|log_total| well below 2²²) are normalised by the one subtraction
/// `ℓ − log_total`, bit for bit: the split form applies only where that rounding would show.
#[test]
fn ordinary_log_weights_keep_the_single_subtraction() {
    for base in [0.0, -1e3, -5e4, 2e6, -4e6] {
        let raw: Vec<f64> = (0..5000)
            .map(|i| base - ((i * 7919 % 1013) as f64) * 0.37)
            .collect();
        let mut w = LogWeights::from_log_weights(raw.clone());
        let n = w.normalize().unwrap();
        for (l, r) in w.log_weights().iter().zip(&raw) {
            assert_eq!(l.to_bits(), (r - n.log_total).to_bits(), "base {base}");
        }
    }
}
