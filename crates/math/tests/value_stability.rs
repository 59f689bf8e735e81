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
