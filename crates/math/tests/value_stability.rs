//! Value stability: the first normals for a fixed seed, pinned bit for bit. A change here is a
//! value-breaking change for every seeded result downstream (mark it in CHANGELOG.md).

use mcl_math::fill_standard_normal;
use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;

#[test]
fn first_normals_seed_42() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(42);
    let mut z = [0.0; 4];
    fill_standard_normal(&mut rng, &mut z);
    let got: Vec<u64> = z.iter().map(|v| v.to_bits()).collect();
    println!("{z:?} {got:#018x?}");
    // Exact: the map from words to normals is a fixed sequence of IEEE operations.
    assert_eq!(got, PINNED);
}

// -0.6408667, 1.4197037, -0.1800576, 0.6282819 (first lanes of block 0).
const PINNED: [u64; 4] = [
    0xbfe4_81fb_4094_1333,
    0x3ff6_b71b_22fa_d5e3,
    0xbfc7_0a20_b27b_d82b,
    0x3fe4_1ae2_336c_af52,
];

/// A 64-bit fingerprint of a sequence of f64 bit patterns (FNV-1a over the words).
fn fingerprint(v: impl Iterator<Item = f64>) -> u64 {
    v.fold(0xcbf2_9ce4_8422_2325u64, |h, x| {
        (h ^ x.to_bits()).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// The lane functions on fixed inputs, pinned by fingerprint. The build promise is "same bits
/// per build target"; these pins also hold across targets (x86-64 SSE2/AVX2/AVX-512, aarch64)
/// because no libm is involved and every fused multiply-add is an explicit `mul_add` (one
/// rounding wherever it runs), and a failure on a new target says so.
#[test]
fn lane_function_fingerprints() {
    let xs = || (0..100_000).map(|i| -700.0 + 1400.0 * (i as f64 + 0.25) / 100_000.0);
    let got = [
        fingerprint(xs().map(|x| mcl_math::sin_cos(x).0)),
        fingerprint(xs().map(|x| mcl_math::sin_cos(x).1)),
        fingerprint(xs().map(|x| mcl_math::atan2(x, 3.0 - x * 0.01))),
        fingerprint(xs().map(|x| mcl_math::ln(x.abs()))),
        fingerprint(xs().map(mcl_math::exp)),
        fingerprint(xs().map(|x| mcl_math::sin_cos_turns(x * 1e-3).0)),
    ];
    println!("{got:#018x?}");
    assert_eq!(got, FINGERPRINTS);
}

const FINGERPRINTS: [u64; 6] = [
    0x437e_4f1b_bfd5_814c,
    0xefff_57be_1ecc_abd1,
    0xe068_571d_6783_6354,
    0xd8a2_201a_7103_0680,
    0x943a_2d7b_d616_3b19,
    0x0eb8_f888_6278_9c33,
];
