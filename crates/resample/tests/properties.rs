//! Deterministic properties of the four schemes (`probrob.md` §5.1, §5.6, §5.7, §10 item 7):
//! Σc = M, systematic counts in {⌊M w̃⌋, ⌈M w̃⌉}, residual counts ≥ ⌊M w̃⌋, zero weights never
//! chosen (systematic offsets injected at both ends of (0, 1/M]), N = 1, one-hot weights,
//! log-weights near −1e4, the 0.1 × 10 round-off regression, and a proptest fuzz.

mod common;

use common::{exact, moments, normalised};
use mcl_resample::{LogWeights, Resampler, Scheme, offspring_counts};
use proptest::prelude::*;
use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;

/// Keys that put the systematic offset s at both ends of (0, 1]: key 0 gives s = 1 (r = 1/M),
/// key u64::MAX gives s = 2⁻⁵³ (r → 0⁺), plus the middle and a few arbitrary ones.
const KEYS: [u64; 6] = [
    0,
    u64::MAX,
    1 << 63,
    1,
    0x0123_4567_89ab_cdef,
    (1 << 63) - 1,
];

fn counts(scheme: Scheme, w: &[f64], m: usize, key: u64) -> Vec<u32> {
    let mut a = vec![0; m];
    Resampler::new(scheme)
        .ancestors_from_weights_keyed(w, &mut a, key)
        .expect("valid weights");
    offspring_counts(&a, w.len()).expect("ancestors in range")
}

fn log_counts(scheme: Scheme, log_w: &[f64], m: usize, key: u64) -> Vec<u32> {
    let mut weights = LogWeights::from_log_weights(log_w.to_vec());
    let mut a = vec![0; m];
    Resampler::new(scheme)
        .resample_keyed(&mut weights, &mut a, key)
        .expect("valid weights");
    assert_eq!(weights.len(), m);
    assert!(weights.is_normalized());
    offspring_counts(&a, log_w.len()).expect("ancestors in range")
}

#[test]
fn dyadic_weights_with_injected_offsets_give_exact_counts() {
    // Multiples of 1/8: the cumulative sums are exact (§5.7). M·w̃ integer → every scheme but
    // multinomial gives exactly M·w̃; zeros (leading, inner, trailing) are never chosen.
    let w = [0.0, 0.125, 0.0, 0.375, 0.0, 0.5, 0.0];
    for key in KEYS {
        for s in [Scheme::Stratified, Scheme::Systematic, Scheme::Residual] {
            assert_eq!(
                counts(s, &w, 8, key),
                [0, 1, 0, 3, 0, 4, 0],
                "{s} key {key:#x}"
            );
            assert_eq!(
                counts(s, &w, 16, key),
                [0, 2, 0, 6, 0, 8, 0],
                "{s} key {key:#x}"
            );
        }
        let c = counts(Scheme::Multinomial, &w, 8, key);
        assert_eq!(c.iter().sum::<u32>(), 8);
        assert_eq!((c[0], c[2], c[4], c[6]), (0, 0, 0, 0), "key {key:#x}");
        // M = 4: M·w̃ = (0, .5, 0, 1.5, 0, 2, 0); systematic in {floor, ceil}.
        let c = counts(Scheme::Systematic, &w, 4, key);
        assert!(c[1] <= 1 && (1..=2).contains(&c[3]) && c[5] == 2, "{c:?}");
        assert_eq!((c[0], c[2], c[4], c[6]), (0, 0, 0, 0));
    }
    // The spec's example: w̃ = [0, .5, .5], M = 4 → [0, 2, 2] at both ends of the offset.
    for key in KEYS {
        assert_eq!(
            counts(Scheme::Systematic, &[0.0, 0.5, 0.5], 4, key),
            [0, 2, 2]
        );
    }
}

#[test]
fn systematic_counts_are_floor_or_ceil_and_residual_at_least_floor() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(11);
    for trial in 0..2000 {
        let n = 1 + trial % 37;
        let m = [n, 2 * n + 3, 1 + n / 3][trial % 3];
        let raw: Vec<f64> = (0..n)
            .map(|_| {
                let u = rand::RngExt::random::<f64>(&mut rng);
                if u < 0.2 { 0.0 } else { u * u }
            })
            .collect();
        if raw.iter().all(|&x| x == 0.0) {
            continue;
        }
        let w = normalised(&raw);
        let key = rand::Rng::next_u64(&mut rng);
        let sys = counts(Scheme::Systematic, &raw, m, key);
        let res = counts(Scheme::Residual, &raw, m, key);
        for i in 0..n {
            let x = m as f64 * w[i];
            // "Up to the rounding of the cumulative sums" (§5.1): within 1e-9 of an integer the
            // boundary is round-off, so either neighbour is allowed there.
            let (lo, hi) = if (x - x.round()).abs() < 1e-9 {
                (x.round() - 1.0, x.round() + 1.0)
            } else {
                (x.floor(), x.ceil())
            };
            let c = f64::from(sys[i]);
            assert!(
                lo.max(0.0) <= c && c <= hi,
                "sys {c} for M·w̃ = {x}, trial {trial}"
            );
            assert!(
                f64::from(res[i]) >= (x - 1e-9).floor(),
                "res {} for {x}",
                res[i]
            );
            if raw[i] == 0.0 {
                assert_eq!((sys[i], res[i]), (0, 0));
            }
        }
        assert_eq!(sys.iter().sum::<u32>() as usize, m);
        assert_eq!(res.iter().sum::<u32>() as usize, m);
    }
}

#[test]
fn one_particle_and_one_hot_weights() {
    for s in Scheme::ALL {
        for key in KEYS {
            assert_eq!(counts(s, &[0.7], 5, key), [5], "{s}");
            assert_eq!(counts(s, &[3.0], 1, key), [1], "{s}");
            for hot in [0, 3, 5] {
                let mut w = [0.0; 6];
                w[hot] = 1.0;
                let mut expect = [0u32; 6];
                expect[hot] = 9;
                assert_eq!(counts(s, &w, 9, key), expect, "{s} hot {hot}");
                let lw: Vec<f64> = w.iter().map(|x| x.ln()).collect();
                assert_eq!(log_counts(s, &lw, 9, key), expect, "{s} hot {hot} (log)");
            }
        }
    }
}

#[test]
fn log_weights_near_minus_1e4_resample_correctly() {
    // exp(−1e4) underflows to 0 in linear space; log-sum-exp must not care. Dyadic relative
    // weights (1, 3, 0, 4)/8: systematic, stratified and residual counts are exact.
    let base = -1e4;
    let lw = [base, base + 3f64.ln(), f64::NEG_INFINITY, base + 4f64.ln()];
    assert_eq!(lw[0].exp(), 0.0, "the test needs linear-space underflow");
    // exp(ℓ − logsumexp) is dyadic only up to round-off, so points exactly on a stratum end
    // (the offset keys 0, 1 and u64::MAX) may fall on either side of a cumulative weight
    // (§5.7: "use dyadic weights when injecting r"): there, check {floor, ceil} ± 1 only.
    for key in KEYS {
        for s in [Scheme::Stratified, Scheme::Systematic, Scheme::Residual] {
            let c = log_counts(s, &lw, 8, key);
            assert_eq!(c.iter().sum::<u32>(), 8);
            assert_eq!(c[2], 0);
            // Keys 0 and 1 give s = 1 (their top 53 bits are 0), u64::MAX gives s = 2⁻⁵³.
            if key >> 11 == 0 || key == u64::MAX {
                for (ci, e) in c.iter().zip([1, 3, 0, 4]) {
                    assert!(ci.abs_diff(e) <= 1, "{s} key {key:#x}: {c:?}");
                }
            } else {
                assert_eq!(c, [1, 3, 0, 4], "{s} key {key:#x}");
            }
        }
    }
    // Multinomial (and the others) unbiased from these log-weights, over 20 000 trials: the
    // multinomial variance bounds every scheme's (§5.5), so 4.5σ of it is a valid bound.
    let w = [0.125, 0.375, 0.0, 0.5];
    for s in Scheme::ALL {
        let ex = exact(Scheme::Multinomial, &w, 8);
        let mo = moments(
            (0..20_000u64).map(|k| log_counts(s, &lw, 8, k.wrapping_mul(0x9e37_79b9_7f4a_7c15))),
            4,
        );
        for i in 0..4 {
            let sd = (ex.var(i) / 20_000.0).sqrt();
            if sd == 0.0 {
                assert_eq!(mo.max[i], 0);
            } else {
                let z = (mo.mean[i] - 8.0 * w[i]) / sd;
                assert!(z.abs() < 4.5, "{s} index {i}: z = {z}");
            }
        }
    }
}

#[test]
fn tenths_sum_below_one_without_going_out_of_bounds() {
    // Ten weights of 0.1 sum to 0.9999999999999999 in sequence (§5.7 round-off regression).
    let w = [0.1; 10];
    assert_eq!(w.iter().sum::<f64>(), 1.0 - f64::EPSILON / 2.0);
    for key in KEYS {
        for s in Scheme::ALL {
            for m in [10, 11, 1, 100] {
                let c = counts(s, &w, m, key);
                assert_eq!(c.iter().sum::<u32>() as usize, m, "{s}");
                // Mid-stratum points (s = 1/2) are far from every boundary; at the ends of the
                // offset range round-off decides (§5.7 quotes [1,1,1,1,1,1,1,1,0,2] for r = 1/M).
                if m == 10 && s != Scheme::Multinomial && key == 1 << 63 {
                    assert_eq!(c, [1; 10], "{s} key {key:#x}");
                }
            }
        }
    }
    let lw = [0.1f64.ln(); 10];
    for key in KEYS {
        for s in Scheme::ALL {
            let c = log_counts(s, &lw, 10, key);
            assert_eq!(c.iter().sum::<u32>(), 10);
        }
    }
}

#[test]
fn sorted_output_order() {
    let w = [0.3, 0.0, 1.2, 0.5, 2.0, 0.01];
    for s in [Scheme::Multinomial, Scheme::Stratified, Scheme::Systematic] {
        let mut a = vec![0; 50];
        Resampler::new(s)
            .ancestors_from_weights_keyed(&w, &mut a, 99)
            .unwrap();
        assert!(a.windows(2).all(|p| p[0] <= p[1]), "{s}: {a:?}");
    }
}

fn weights_strategy() -> impl Strategy<Value = Vec<f64>> {
    prop::collection::vec(
        prop_oneof![
            2 => Just(0.0),
            6 => 0.0..10.0f64,
            1 => 1e-300..1e-290f64,
            1 => Just(0.1),
        ],
        1..60,
    )
    .prop_filter("needs a positive weight", |w| w.iter().any(|&x| x > 0.0))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]

    #[test]
    fn fuzz_counts_sum_and_zero_weights(w in weights_strategy(), m in 1usize..120, key: u64) {
        for s in Scheme::ALL {
            let c = counts(s, &w, m, key);
            prop_assert_eq!(c.iter().sum::<u32>() as usize, m);
            for (i, &x) in w.iter().enumerate() {
                if x == 0.0 {
                    prop_assert_eq!(c[i], 0, "{} chose zero weight {}", s, i);
                }
            }
            let lw: Vec<f64> = w.iter().map(|x| x.ln()).collect();
            let c = log_counts(s, &lw, m, key);
            prop_assert_eq!(c.iter().sum::<u32>() as usize, m);
            for (i, &x) in w.iter().enumerate() {
                if x == 0.0 {
                    prop_assert_eq!(c[i], 0, "{} (log) chose zero weight {}", s, i);
                }
            }
        }
    }

    #[test]
    fn fuzz_normalised_weights_off_by_round_off(n in 1usize..40, m in 1usize..80, key: u64, eps in -4i32..=4) {
        // Weights that sum to 1 ± a few ulp (§10 item 7: "no panics on weights that sum to
        // 1 ± 1e-15").
        let mut w = vec![1.0 / n as f64; n];
        w[0] += f64::from(eps) * f64::EPSILON;
        for s in Scheme::ALL {
            let c = counts(s, &w, m, key);
            prop_assert_eq!(c.iter().sum::<u32>() as usize, m);
        }
    }
}
