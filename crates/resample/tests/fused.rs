//! `Resampler::resample_gather` against the two calls it fuses (`resample`, then
//! `SoaGather::gather_columns`): the same ancestors, the same columns and the same weights after,
//! bit for bit, for every scheme, on the serial and the parallel path, with chunk lengths that
//! do and do not divide N, and with more or fewer outputs than inputs.

use mcl_resample::{Execution, LogWeights, ResampleError, Resampler, Scheme, SoaGather};
use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;

/// Normalised log-weights with a spread, some −∞ and a few dominant particles.
fn weights(n: usize, seed: u64, exec: Execution) -> LogWeights {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let raw = (0..n)
        .map(|i| {
            let u: f64 = rand::RngExt::random(&mut rng);
            match i % 53 {
                7 => f64::NEG_INFINITY,
                11 => 4.0,
                _ => -30.0 * u * u,
            }
        })
        .collect();
    let mut w = LogWeights::from_log_weights(raw).with_execution(exec);
    w.normalize().expect("valid");
    w
}

fn columns(n: usize) -> [Vec<f64>; 3] {
    [
        (0..n).map(|i| i as f64).collect(),
        (0..n).map(|i| -(i as f64) * 0.5).collect(),
        (0..n).map(|i| (i as f64).cos()).collect(),
    ]
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

#[test]
fn fused_equals_resample_then_gather() {
    let cases = [
        (1, 1),
        (5, 5),
        (5, 9),
        (1000, 1000),
        (1000, 377),
        (20_000, 20_000),
        (20_000, 31_000),
    ];
    for scheme in Scheme::ALL {
        for (n, m) in cases {
            for chunk in [1, 7, 64, 8192] {
                for threshold in [0, usize::MAX] {
                    let exec = Execution::new()
                        .with_chunk_len(chunk)
                        .unwrap()
                        .with_parallel_threshold(threshold);
                    let r = Resampler::new(scheme).with_execution(exec);
                    // Reference: the two calls.
                    let mut w1 = weights(n, 3, exec);
                    let mut a1 = vec![0u32; m];
                    let [mut x1, mut y1, mut t1] = columns(n);
                    let mut rng1 = Xoshiro256PlusPlus::seed_from_u64(99);
                    r.resample(&mut w1, &mut a1, &mut rng1).unwrap();
                    SoaGather::new()
                        .gather_columns(&a1, &mut [&mut x1, &mut y1, &mut t1])
                        .unwrap();
                    // Fused.
                    let mut w2 = weights(n, 3, exec);
                    let mut a2 = vec![u32::MAX; m];
                    let [mut x2, mut y2, mut t2] = columns(n);
                    let mut rng2 = Xoshiro256PlusPlus::seed_from_u64(99);
                    let mut g = SoaGather::new().with_execution(exec);
                    r.resample_gather(
                        &mut w2,
                        &mut a2,
                        &mut g,
                        [&mut x2, &mut y2, &mut t2],
                        &mut rng2,
                    )
                    .unwrap();
                    let what = format!("{scheme} n {n} m {m} chunk {chunk} threshold {threshold}");
                    assert_eq!(a1, a2, "ancestors, {what}");
                    assert_eq!(bits(&x1), bits(&x2), "x, {what}");
                    assert_eq!(bits(&y1), bits(&y2), "y, {what}");
                    assert_eq!(bits(&t1), bits(&t2), "theta, {what}");
                    assert_eq!(
                        bits(w1.log_weights()),
                        bits(w2.log_weights()),
                        "weights, {what}"
                    );
                    assert!(w2.is_normalized() && w2.len() == m);
                    // One draw each.
                    assert_eq!(
                        rand::Rng::next_u64(&mut rng1),
                        rand::Rng::next_u64(&mut rng2)
                    );
                }
            }
        }
    }
}

#[test]
fn fused_reuses_its_spares_and_refuses_short_columns() {
    let n = 5000;
    let r = Resampler::new(Scheme::Systematic);
    let mut g = SoaGather::new();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
    let [mut x, mut y, mut t] = columns(n);
    let mut a = vec![0u32; n];
    let mut w = weights(n, 5, Execution::new());
    r.resample_gather(&mut w, &mut a, &mut g, [&mut x, &mut y, &mut t], &mut rng)
        .unwrap();
    assert_eq!(g.spare_capacity(), 3 * n, "one spare per column");
    let caps = (x.capacity(), y.capacity(), t.capacity(), g.spare_capacity());
    for seed in 6..9 {
        let mut w = weights(n, seed, Execution::new());
        r.resample_gather(&mut w, &mut a, &mut g, [&mut x, &mut y, &mut t], &mut rng)
            .unwrap();
    }
    assert_eq!(
        caps,
        (x.capacity(), y.capacity(), t.capacity(), g.spare_capacity())
    );

    // A column one short: an error naming it, nothing changed, no draw.
    let mut w = weights(n, 10, Execution::new());
    let before = bits(w.log_weights());
    let mut short = vec![0.0; n - 1];
    let mut rng2 = rng.clone();
    let e = r
        .resample_gather(&mut w, &mut a, &mut g, [&mut x, &mut short], &mut rng)
        .unwrap_err();
    assert_eq!(
        e,
        ResampleError::ColumnLength {
            column: 1,
            len: n - 1,
            expected: n
        }
    );
    assert!(e.to_string().contains("column 1 holds 4999 values"), "{e}");
    assert_eq!(before, bits(w.log_weights()));
    assert_eq!(short, vec![0.0; n - 1]);
    assert_eq!(
        rand::Rng::next_u64(&mut rng),
        rand::Rng::next_u64(&mut rng2)
    );
}

/// The systematic merge from log-weights reads the running sums that its totals pass leaves
/// in the weight buffer; from linear weights it adds them up itself. Given the same linear
/// weights (`mcl_math::exp` of the normalised log-weights, which is what the log-weight path
/// exponentiates to) both must give the same ancestors, bit for bit: serial and parallel, at
/// sizes whose chunks are summed one, two and four at a time (1, 13 and 37 chunks of 8192).
#[test]
fn systematic_from_log_weights_equals_from_linear_weights() {
    for n in [5_000, 100_000, 300_000] {
        for exec in [Execution::new(), Execution::new().serial()] {
            let w = weights(n, 9, exec);
            let linear: Vec<f64> = w.log_weights().iter().map(|&l| mcl_math::exp(l)).collect();
            let r = Resampler::new(Scheme::Systematic).with_execution(exec);
            for key in [0, 12_345, u64::MAX] {
                let mut from_log = vec![0u32; n];
                r.resample_keyed(&mut w.clone(), &mut from_log, key)
                    .expect("valid");
                let mut from_linear = vec![0u32; n];
                r.ancestors_from_weights_keyed(&linear, &mut from_linear, key)
                    .expect("valid");
                assert_eq!(from_log, from_linear, "n {n}, key {key}, {exec:?}");
            }
        }
    }
}

/// `Resampler::normalize_resample_gather` against its definition: the normalisation is
/// `LogWeights::normalize`'s, bit for bit (log total, ESS, the log mean likelihood), and the
/// ancestors are those of `ancestors_from_weights_keyed` on the linear weights
/// `exp(ℓ_i − max ℓ)` with the key drawn from the same RNG; the columns are gathered by them
/// and the weights are uniform after. Every scheme, serial and parallel, with a chunk length
/// that does not divide N, and with the weights cut into the resampler's chunks or into others
/// (the normalisation's sums are the weights' own chunks', the merge's totals the
/// resampler's; 2, 26 and 52 of the resampler's chunks, which its first pass takes one, two
/// and four to a task). Power: the linear weights are not the normalised ones (their
/// total is Σ ≥ 1), so a merge that exponentiated them again, or a normalisation that
/// skipped the maximum, would give other ancestors and fail.
#[test]
fn normalize_resample_gather_equals_its_definition() {
    for scheme in Scheme::ALL {
        for (n, m) in [
            (1, 1),
            (1000, 1000),
            (20_000, 20_000),
            (20_000, 7_001),
            (40_000, 40_000),
        ] {
            for (threshold, weight_chunk) in [(0, 777), (usize::MAX, 777), (0, 500)] {
                let exec = Execution::new()
                    .with_chunk_len(777)
                    .unwrap()
                    .with_parallel_threshold(threshold);
                let r = Resampler::new(scheme).with_execution(exec);
                let wexec = exec.with_chunk_len(weight_chunk).unwrap();
                // Unnormalised weights (a log-likelihood added after a normalisation).
                let mut raw = weights(n, 31, wexec);
                let add: Vec<f64> = (0..n).map(|i| -((i % 17) as f64) * 0.75 + 3.0).collect();
                raw.accumulate(&add).expect("same length");
                let mut reference = raw.clone();
                let want_norm = reference.normalize().expect("valid");
                let max = raw
                    .log_weights()
                    .iter()
                    .fold(f64::NEG_INFINITY, |a, &b| a.max(b));
                let linear: Vec<f64> = raw
                    .log_weights()
                    .iter()
                    .map(|&l| mcl_math::exp(l - max))
                    .collect();
                let mut rng = Xoshiro256PlusPlus::seed_from_u64(5);
                let key = rand::Rng::next_u64(&mut rng.clone());
                let mut want_anc = vec![0u32; m];
                r.ancestors_from_weights_keyed(&linear, &mut want_anc, key)
                    .expect("valid");

                let mut w = raw.clone();
                let [mut x, mut y, mut t] = columns(n);
                let src = columns(n);
                let mut anc = vec![0u32; m];
                let mut g = SoaGather::new();
                let norm = r
                    .normalize_resample_gather(
                        &mut w,
                        &mut anc,
                        &mut g,
                        [&mut x, &mut y, &mut t],
                        &mut rng,
                    )
                    .expect("valid");
                let what = format!(
                    "{scheme:?}, n {n}, m {m}, threshold {threshold}, weight chunks {weight_chunk}"
                );
                assert_eq!(
                    norm.log_total.to_bits(),
                    want_norm.log_total.to_bits(),
                    "{what}"
                );
                assert_eq!(norm.ess.to_bits(), want_norm.ess.to_bits(), "{what}");
                assert_eq!(
                    norm.log_mean_likelihood.map(f64::to_bits),
                    want_norm.log_mean_likelihood.map(f64::to_bits),
                    "{what}"
                );
                assert!(norm.log_mean_likelihood.is_some(), "{what}");
                assert_eq!(anc, want_anc, "{what}");
                for (col, s) in [&x, &y, &t].into_iter().zip(&src) {
                    let want: Vec<f64> = anc.iter().map(|&a| s[a as usize]).collect();
                    assert_eq!(bits(col), bits(&want), "{what}");
                }
                assert!(w.is_normalized() && w.len() == m, "{what}");
                let u = -(m as f64).ln();
                assert!(w.log_weights().iter().all(|&l| l == u), "{what}");
            }
        }
    }
}

/// A degenerate buffer: the error of `normalize`, the weights reset to uniform, the RNG not
/// used, the columns untouched.
#[test]
fn normalize_resample_gather_reports_degenerate_weights() {
    let r = Resampler::new(Scheme::Systematic);
    let mut w = LogWeights::from_log_weights(vec![0.0, f64::NAN, -1.0]);
    let [mut x, mut y, mut t] = columns(3);
    let mut anc = vec![0u32; 3];
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(5);
    let before = rng.clone();
    let err = r
        .normalize_resample_gather(
            &mut w,
            &mut anc,
            &mut SoaGather::new(),
            [&mut x, &mut y, &mut t],
            &mut rng,
        )
        .unwrap_err();
    assert!(matches!(err, ResampleError::Weights(_)), "{err:?}");
    assert_eq!(rng, before);
    assert_eq!(bits(&x), bits(&columns(3)[0]));
    assert!(w.log_weights().iter().all(|&l| l == -(3f64).ln()));
}

/// After a systematic resample with as many outputs as inputs, the merge itself leaves the
/// uniform log-weight `−ln N` in every entry, including the chunks past the last positive
/// weight, which no merge task visits. Here the weights are positive only in the first 100 of
/// 5000 entries (chunks of 64: 77 of the 79 chunks hold only zero weights), through each
/// entry point, serial and parallel; the buffer must be exactly what `reset_uniform` writes.
#[test]
fn systematic_leaves_uniform_weights_past_the_last_positive_one() {
    let n = 5000;
    let raw = || {
        let v = (0..n)
            .map(|i| {
                if i < 100 {
                    -((i % 7) as f64)
                } else {
                    f64::NEG_INFINITY
                }
            })
            .collect();
        LogWeights::from_log_weights(v)
    };
    let want = LogWeights::uniform(n);
    for threshold in [0, usize::MAX] {
        let exec = Execution::new()
            .with_chunk_len(64)
            .unwrap()
            .with_parallel_threshold(threshold);
        let r = Resampler::new(Scheme::Systematic).with_execution(exec);
        for entry in 0..3 {
            let mut w = raw().with_execution(exec);
            let mut anc = vec![u32::MAX; n];
            let [mut x, mut y, mut t] = columns(n);
            let mut rng = Xoshiro256PlusPlus::seed_from_u64(8);
            let mut g = SoaGather::new();
            match entry {
                0 => r.resample(&mut w, &mut anc, &mut rng).map(|_| ()),
                1 => {
                    r.resample_gather(&mut w, &mut anc, &mut g, [&mut x, &mut y, &mut t], &mut rng)
                }
                _ => r
                    .normalize_resample_gather(&mut w, &mut anc, &mut g, [&mut x], &mut rng)
                    .map(|_| ()),
            }
            .expect("valid");
            let what = format!("entry {entry}, threshold {threshold}");
            assert!(anc.iter().all(|&a| a < 100), "{what}");
            assert!(w.is_normalized() && w.len() == n, "{what}");
            assert_eq!(bits(w.log_weights()), bits(want.log_weights()), "{what}");
        }
    }
}
