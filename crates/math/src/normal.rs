//! Standard-normal generation: Box–Muller on blocks of random `u64`, vectorised.
//!
//! # Algorithm
//! Box–Muller (Box & Muller 1958): with U uniform on (0, 1) and T uniform on (0, 1)
//! independent, `R = sqrt(−2 ln U)` and `(R cos 2πT, R sin 2πT)` are two independent N(0, 1).
//!
//! # Formula
//! ```text
//! U = (⌊w / 2¹²⌋ + ½) · 2⁻⁵²          52 random bits, U ∈ [2⁻⁵³, 1 − 2⁻⁵³]
//! T = (a + ½) · 2⁻³²                  a: 32 random bits
//! (z₀, z₁) = sqrt(−2 ln U) · (cos 2πT, sin 2πT)
//! ```
//! A block of [`NORMAL_BLOCK`] = 32 normals uses [`NORMAL_BLOCK_WORDS`] = 24 words: 16 for the
//! radii and 8 whose low and high halves give the 16 angles.
//!
//! # Notes
//! * Exactness: the only departures from N(0, 1) are the 52-bit grid of U (|z| ≤ 8.5717: the
//!   largest radius, sqrt(2 · 53 ln 2) = 8.571674; P(|Z| > 8.57) ≈ 1e-17), the 32-bit grid of
//!   the angle (a 1.5e-9 rad step) and the ≤ 1-ulp errors of [`crate::ln`] and
//!   [`crate::sin_cos_turns`]. The KS, moment and power tests are in `tests/normal.rs`.
//! * Why not the ziggurat (rand_distr's `StandardNormal`): it is scalar, with a data-dependent
//!   branch and table loads; Box–Muller here is branch-free and vectorises. See `NOTES.md` for
//!   the benchmark.
//! * Single precision: [`box_muller_f32`] makes a pair from ONE `u64` (32 bits of U, 24 of the
//!   angle) with [`crate::ln_f32`] and [`crate::sin_cos_turns_f32`]; |z| ≤ 6.76371, P(|Z| >
//!   6.7637) = 1.3e-11. [`crate::LaneRng::normal_block_f32`] gives [`NORMAL_BLOCK_F32`] = 64 of
//!   them from 32 lane words; tests in `tests/normal_f32.rs`.
//! * Stream layout: [`fill_standard_normal`] consumes exactly `NORMAL_BLOCK_WORDS ·
//!   ceil(len / NORMAL_BLOCK)` words from the RNG (`Rng::next_u64`), so a partial last block
//!   still consumes a whole block. The same seed gives the same bits.

use rand::Rng;

use crate::explog::ln_normal;
use crate::explog32::ln_f32_normal;
use crate::trig::sin_cos_turns_half;
use crate::trig32::sin_cos_turns_half_f32;
use crate::{ROUND_MAGIC, dispatch};

/// Normals produced per block by [`standard_normal_block`] and [`fill_standard_normal`].
pub const NORMAL_BLOCK: usize = 32;
/// Random `u64` words consumed per block: `NORMAL_BLOCK / 2` radii + `NORMAL_BLOCK / 4` words
/// holding two 32-bit angles each.
pub const NORMAL_BLOCK_WORDS: usize = NORMAL_BLOCK / 2 + NORMAL_BLOCK / 4;

const HALF: usize = NORMAL_BLOCK / 2;
const QUARTER: usize = NORMAL_BLOCK / 4;
const TWO52: f64 = 4_503_599_627_370_496.0;
const TWO_M53: f64 = 1.110_223_024_625_156_5e-16;
const TWO_M32: f64 = 2.328_306_436_538_696_3e-10;

/// Two independent standard normals from 64 + 32 random bits (Box–Muller), branch-free.
///
/// `radius_bits` supplies U (its top 52 bits), `angle_bits` the angle T. Returns
/// `(R cos 2πT, R sin 2πT)`; both are finite, |z| ≤ 8.58, for every input. Inline it into your
/// own loop over a buffer of random words to fuse normal generation with a kernel.
///
/// # Example
/// ```
/// let (z0, z1) = mcl_math::box_muller(0x9E37_79B9_7F4A_7C15, 0x1234_5678);
/// assert!(z0.is_finite() && z1.is_finite());
/// ```
#[inline(always)]
pub fn box_muller(radius_bits: u64, angle_bits: u32) -> (f64, f64) {
    box_muller_wide(radius_bits, u64::from(angle_bits))
}

/// [`box_muller`] with the angle's 32 bits in the low half of a `u64` (`angle_bits < 2³²`).
#[inline(always)]
pub(crate) fn box_muller_wide(radius_bits: u64, angle_bits: u64) -> (f64, f64) {
    let r = box_muller_wide_radius(radius_bits);
    let (s, c) = box_muller_wide_turn(angle_bits);
    (r * c, r * s)
}

/// The radius `sqrt(−2 ln U)` of [`box_muller_wide`] from its 64 radius bits.
#[inline(always)]
pub(crate) fn box_muller_wide_radius(radius_bits: u64) -> f64 {
    // 1 + m·2⁻⁵² built from bits, minus 1: exact; + 2⁻⁵³ centres the grid: exact.
    let u = (f64::from_bits(0x3ff0_0000_0000_0000 | (radius_bits >> 12)) - 1.0) + TWO_M53;
    (-2.0 * ln_normal(u)).sqrt()
}

/// `(sin 2πT, cos 2πT)` of [`box_muller_wide`] from its angle bits (`angle_bits < 2³²`).
#[inline(always)]
pub(crate) fn box_muller_wide_turn(angle_bits: u64) -> (f64, f64) {
    debug_assert!(angle_bits >> 32 == 0);
    // a as f64 by the 2⁵² trick (exact), then (a + ½)·2⁻³².
    let a = f64::from_bits(0x4330_0000_0000_0000 | angle_bits) - TWO52;
    let t = (a + 0.5) * TWO_M32; // in (0, 1)
    // `sin_cos_turns(t)` without its range check (t is far inside it): the same reduction to
    // [−½, ½] turns, then the same kernel.
    let tr = t - ((t + ROUND_MAGIC) - ROUND_MAGIC);
    sin_cos_turns_half(tr)
}

/// Normals produced by [`crate::LaneRng::normal_block_f32`]: 32 words, one pair per word.
pub const NORMAL_BLOCK_F32: usize = 64;

const TWO_M16_F32: f32 = 1.525_878_9e-5; // 2^-16
const TWO_M24_F32: f32 = 5.960_464_5e-8; // 2^-24
const TWO_M32_F32: f32 = 2.328_306_4e-10; // 2^-32

/// Two independent standard normals in single precision from ONE random `u64` (Box–Muller),
/// branch-free.
///
/// # Formula
/// ```text
/// k = word >> 32,  U = (k + ½) · 2⁻³² rounded once to f32      U ∈ [2⁻³³, 1]
/// s = (word as u32 >> 8) − 2²³, T = (s + ½) · 2⁻²⁴  (exact)    T ∈ (−½, ½)
/// R = sqrt(−2 ln_f32 U),  (z₀, z₁) = (R cos 2πT, R sin 2πT)
/// ```
/// U is built exactly in `f32` without `f64`: k = 2¹⁶·h + l, and h·2⁻¹⁶ and (l + ½)·2⁻³² are
/// both exact `f32` (16 and 17 bits), so their sum is (k + ½)·2⁻³² correctly rounded; small U
/// keep their full relative precision. T is the top 24 bits of the low half, exact, symmetric
/// about 0 (the 2²⁴ angles are the midpoints of a uniform grid of 2⁻²⁴ turns, 3.7e-7 rad).
/// [`crate::ln_f32`] (≤ 1 ulp) and [`crate::sin_cos_turns_f32`] (≤ 1 ulp) do the rest.
///
/// # Tail
/// The largest radius comes from k = 0, U = 2⁻³³: R_max = sqrt(66 ln 2) = 6.7637056, which
/// rounds to the `f32` 6.7637057, so **|z| ≤ 6.763706** for every input. The truncation:
/// P(R > R_max) = 2⁻³³ = 1.2e-10 for the pair, and for one
/// component P(|Z| > 6.7637) = 1.3e-11 under N(0, 1) (the mass beyond R_max is put on the
/// radii just below it). Near U = 1 the f32 grid (2⁻²⁴) rounds U, and k ≥ 2³² − 2⁷ gives
/// U = 1, R = 0 (probability 2⁻²⁵); rounding U moves the CDF of R by at most 2⁻²⁵ = 3e-8.
///
/// # Example
/// ```
/// let (z0, z1) = mcl_math::box_muller_f32(0x9E37_79B9_7F4A_7C15);
/// assert!(z0.is_finite() && z1.is_finite());
/// let (z0, z1) = mcl_math::box_muller_f32(0); // the largest radius
/// assert!((z0.hypot(z1) - 6.7637).abs() < 1e-4);
/// ```
#[inline(always)]
pub fn box_muller_f32(word: u64) -> (f32, f32) {
    box_muller_f32_halves((word >> 32) as u32, word as u32)
}

/// [`box_muller_f32`] on the two halves of the word (k = high, a = low): all-32-bit lanes, so
/// a block loop over split halves runs 16 pairs per AVX-512 register.
#[inline(always)]
pub(crate) fn box_muller_f32_halves(k: u32, a: u32) -> (f32, f32) {
    // i32 → f32 conversions of numbers below 2^24: exact, and vectorised (cvtdq2ps).
    let h = (k >> 16) as i32 as f32;
    let l = (k & 0xffff) as i32 as f32;
    let u = h * TWO_M16_F32 + (l + 0.5) * TWO_M32_F32; // both terms exact: one rounding
    let r = (-2.0 * ln_f32_normal(u)).sqrt();
    let s = ((a >> 8) as i32 - (1 << 23)) as f32; // exact, in [-2^23, 2^23)
    let t = (s + 0.5) * TWO_M24_F32; // exact, in (−½, ½)
    // `sin_cos_turns_f32(t)` for t already in (−½, ½): the same bits, without the reduction
    // and the range check.
    let (sn, cs) = sin_cos_turns_half_f32(t);
    (r * cs, r * sn)
}

/// [`NORMAL_BLOCK`] standard normals from [`NORMAL_BLOCK_WORDS`] words of `rng`.
///
/// Element `i < 16` is `R_i cos 2πT_i`, element `16 + i` is `R_i sin 2πT_i`, where `R_i` comes
/// from word `i` and `T_i` from the low (i < 8) or high (i ≥ 8) half of word `16 + i mod 8`.
#[inline]
pub fn standard_normal_block<R: Rng + ?Sized>(rng: &mut R) -> [f64; NORMAL_BLOCK] {
    block_kernel(rng)
}

#[inline(always)]
fn block_kernel<R: Rng + ?Sized>(rng: &mut R) -> [f64; NORMAL_BLOCK] {
    let mut words = [0u64; NORMAL_BLOCK_WORDS];
    for w in words.iter_mut() {
        *w = rng.next_u64();
    }
    normals_from_words(&words)
}

/// The deterministic map from a block of words to a block of normals (vectorised: each step
/// is a straight loop over fixed-size arrays).
#[inline(always)]
pub(crate) fn normals_from_words(words: &[u64; NORMAL_BLOCK_WORDS]) -> [f64; NORMAL_BLOCK] {
    let mut angle = [0u32; HALF];
    for i in 0..QUARTER {
        let w = words[HALF + i];
        angle[i] = w as u32;
        angle[QUARTER + i] = (w >> 32) as u32;
    }
    let mut out = [0.0; NORMAL_BLOCK];
    let (lo, hi) = out.split_at_mut(HALF);
    for i in 0..HALF {
        (lo[i], hi[i]) = box_muller(words[i], angle[i]);
    }
    out
}

/// Fills `out` with independent standard normals from `rng` (vectorised Box–Muller, through
/// [`dispatch`]).
///
/// Consumes `NORMAL_BLOCK_WORDS · ceil(out.len() / NORMAL_BLOCK)` words; the output for a
/// prefix length is a prefix of the output for a longer length only when the shorter length is a
/// multiple of [`NORMAL_BLOCK`].
///
/// # Example
/// ```
/// use rand::SeedableRng;
/// use rand_xoshiro::Xoshiro256PlusPlus;
///
/// let mut rng = Xoshiro256PlusPlus::seed_from_u64(42);
/// let mut z = vec![0.0; 1000];
/// mcl_math::fill_standard_normal(&mut rng, &mut z);
/// let mean = z.iter().sum::<f64>() / 1000.0;
/// assert!(mean.abs() < 0.2); // 6.3 standard errors (1/sqrt(1000) = 0.032)
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn fill_standard_normal<R: Rng + ?Sized>(rng: &mut R, out: &mut [f64]) {
    dispatch(
        #[inline(always)]
        || fill_kernel(rng, out),
    );
}

#[inline(always)]
fn fill_kernel<R: Rng + ?Sized>(rng: &mut R, out: &mut [f64]) {
    let mut chunks = out.chunks_exact_mut(NORMAL_BLOCK);
    for chunk in &mut chunks {
        chunk.copy_from_slice(&block_kernel(rng));
    }
    let rest = chunks.into_remainder();
    if !rest.is_empty() {
        let block = block_kernel(rng);
        rest.copy_from_slice(&block[..rest.len()]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_muller_hand_values() {
        // radius bits 0 → U = 2^-53, R = sqrt(106 ln 2) = 8.571674; angle bits 0 → T = 2^-33.
        let (z0, z1) = box_muller(0, 0);
        let r = (106.0 * core::f64::consts::LN_2).sqrt();
        let th = core::f64::consts::TAU * 2f64.powi(-33);
        assert!((z0 - r * th.cos()).abs() < 1e-14, "{z0}");
        assert!((z1 - r * th.sin()).abs() < 1e-20, "{z1}");
        // top bit set, rest zero → U = 0.5 + 2^-53; angle a = 2^30 → T ≈ 1/4 → (≈0, R).
        let (z0, z1) = box_muller(1 << 63, 1 << 30);
        let r = (-2.0 * (0.5 + 2f64.powi(-53)).ln()).sqrt();
        assert!(z0.abs() < 1e-9 && (z1 - r).abs() < 1e-15, "{z0} {z1}");
        // all ones: U = 1 − 2^-53, R = sqrt(2·2^-53) ≈ 1.49e-8.
        let (z0, z1) = box_muller(u64::MAX, u32::MAX);
        assert!(z0.abs() <= 1.5e-8 && z1.abs() < 1e-15, "{z0} {z1}");
    }

    #[test]
    fn box_muller_f32_smoke() {
        // k = 0: U = 2^-33, the largest radius sqrt(66 ln 2); angle bits 2^31 → s = 0, T = 2^-25.
        let (z0, z1) = box_muller_f32(0x0000_0000_8000_0000);
        let r = (66.0 * core::f64::consts::LN_2).sqrt();
        assert!(
            (f64::from(z0) - r).abs() < 1e-5 && z1 > 0.0 && z1 < 1e-5,
            "{z0} {z1}"
        );
        // All ones: U rounds to 1, R = 0.
        assert_eq!(box_muller_f32(u64::MAX), (0.0, 0.0));
        for w in [1u64, 0x1234_5678_9ABC_DEF0, 0xFFFF_0000_0000_FFFF] {
            let (a, b) = box_muller_f32(w);
            assert!(a.is_finite() && b.is_finite() && a.hypot(b) <= 6.7638);
        }
    }

    #[test]
    fn block_layout() {
        let words: [u64; NORMAL_BLOCK_WORDS] =
            core::array::from_fn(|i| (i as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15));
        let out = normals_from_words(&words);
        let (c3, s3) = box_muller(words[3], words[16 + 3] as u32);
        let (c12, s12) = box_muller(words[12], (words[16 + 4] >> 32) as u32);
        assert_eq!((out[3], out[16 + 3]), (c3, s3));
        assert_eq!((out[12], out[16 + 12]), (c12, s12));
    }
}
