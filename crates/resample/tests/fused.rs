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
