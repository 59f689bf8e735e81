//! Value stability: the first outputs of `stream_rng` and the ancestors of each scheme for
//! fixed inputs and keys are pinned. A change here is a value-breaking change (CHANGELOG).
//! The same golden values must hold with the `parallel` feature on and off
//! (`cargo test -p mcl-resample --no-default-features --test value_stability`), and at any
//! thread count; the large case runs above the parallel threshold.

mod common;

use common::fnv1a;
use mcl_resample::{Execution, LogWeights, Resampler, Scheme, stream_key, stream_rng};
use rand::Rng;

#[test]
fn stream_rng_first_outputs() {
    let first = |s, t, c| {
        let mut r = stream_rng(s, t, c);
        [r.next_u64(), r.next_u64(), r.next_u64()]
    };
    let got = [first(0, 0, 0), first(42, 7, 3)];
    let keys = [stream_key(0, 0, 0), stream_key(42, 7, 3)];
    eprintln!("stream keys {keys:#018x?}, outputs {got:#018x?}");
    assert_eq!(keys, GOLDEN_KEYS);
    assert_eq!(got, GOLDEN_STREAMS);
}

const GOLDEN_KEYS: [u64; 2] = [0x1e35_cdb4_bf4f_6f16, 0x662c_9547_ce08_46d9];
const GOLDEN_STREAMS: [[u64; 3]; 2] = [
    [
        0xbad9_ebca_4641_d04e,
        0x50d7_08cd_8528_c6b8,
        0xef7a_8324_8910_6d4f,
    ],
    [
        0x48b2_ffed_dfe9_72c5,
        0xf0ff_7716_1048_d9ab,
        0x9080_d737_b6bd_bbc8,
    ],
];

#[test]
fn small_ancestors_per_scheme() {
    let w = [0.05, 0.0, 0.3, 0.15, 0.2, 0.0, 0.25, 0.05];
    let mut got = Vec::new();
    for s in Scheme::ALL {
        let mut a = vec![0u32; 10];
        Resampler::new(s)
            .ancestors_from_weights_keyed(&w, &mut a, 0x5eed)
            .expect("valid");
        got.push(a);
    }
    eprintln!("{got:?}");
    assert_eq!(got, GOLDEN_SMALL.map(|a| a.to_vec()));
}

/// M·w̃ = (0.5, 0, 3, 1.5, 2, 0, 2.5, 0.5); in Scheme::ALL order. Residual: the 8
/// deterministic copies (0, 0, 3, 1, 2, 0, 2, 0) first, then 2 draws from the remainders.
const GOLDEN_SMALL: [[u32; 10]; 4] = [
    [2, 2, 2, 2, 2, 3, 4, 4, 6, 6],
    [0, 2, 2, 2, 3, 4, 4, 6, 6, 6],
    [2, 2, 2, 3, 3, 4, 4, 6, 6, 7],
    [2, 2, 2, 3, 4, 4, 6, 6, 0, 6],
];

#[test]
fn large_ancestors_per_scheme() {
    // 200 000 log-weights (above the default parallel threshold), default execution.
    let n = 200_000;
    let mut r = stream_rng(1, 2, 3);
    let raw: Vec<f64> = (0..n)
        .map(|_| {
            let u = (r.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
            -40.0 * u * u
        })
        .collect();
    assert!(n >= Execution::DEFAULT_PARALLEL_THRESHOLD);
    let mut got = Vec::new();
    for s in Scheme::ALL {
        let mut w = LogWeights::from_log_weights(raw.clone());
        let stats = w.normalize().expect("valid");
        let mut a = vec![0u32; n];
        Resampler::new(s)
            .resample_keyed(&mut w, &mut a, 77)
            .expect("valid");
        got.push((fnv1a(&a), stats.ess.to_bits()));
    }
    eprintln!("{got:#018x?}");
    assert_eq!(got, GOLDEN_LARGE);
}

/// (FNV-1a of the ancestors, bits of the ESS), in Scheme::ALL order.
const GOLDEN_LARGE: [(u64, u64); 4] = [
    (0x2e2d_d34a_75e3_a58f, 0x40e3_5f01_5da0_4c96),
    (0x78b1_655c_cc09_ab68, 0x40e3_5f01_5da0_4c96),
    (0xd1ee_72e6_d677_195f, 0x40e3_5f01_5da0_4c96),
    (0xa016_a3d1_0a18_7c17, 0x40e3_5f01_5da0_4c96),
];
