//! Random-stream derivation: the chunk, not the thread, owns randomness.

use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;

/// The SplitMix64 output finaliser (Steele, Lea, Flood 2014; the `mix64` variant 13 of
/// D. Stafford), a bijection of `u64` with full avalanche.
#[inline]
const fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// The golden-ratio increment of SplitMix64; added between rounds so that the three inputs are
/// not interchangeable (`stream_rng(a, b, c)` and `stream_rng(b, a, c)` differ).
const GOLDEN: u64 = 0x9e37_79b9_7f4a_7c15;

/// The 64-bit key of the stream for `(seed, step, chunk)`.
///
/// `mix64(mix64(mix64(seed + G) ^ (step + 2G)) ^ (chunk + 3G))` with wrapping arithmetic and
/// `G = 0x9e3779b97f4a7c15`.
#[inline]
pub const fn stream_key(seed: u64, step: u64, chunk: u64) -> u64 {
    let h = mix64(seed.wrapping_add(GOLDEN));
    let h = mix64(h ^ step.wrapping_add(GOLDEN.wrapping_mul(2)));
    mix64(h ^ chunk.wrapping_add(GOLDEN.wrapping_mul(3)))
}

/// The random stream owned by chunk `chunk` of step `step` of the run seeded with `seed`.
///
/// Every randomised pass of `mcl` over particles cuts the particles into chunks of a fixed
/// length and gives chunk `c` the generator `stream_rng(seed, step, c)`. Which thread runs a
/// chunk then cannot change what it draws, so results are bit-identical at any thread count and
/// with the `parallel` feature off (`probrob.md` §10; rust-random/rand
/// `examples/rayon-monte-carlo.rs` shows why a per-thread generator is not).
///
/// # Formula
/// ```text
/// key = mix64(mix64(mix64(seed + G) ^ (step + 2G)) ^ (chunk + 3G)),  G = 0x9e3779b97f4a7c15
/// stream_rng = Xoshiro256PlusPlus::seed_from_u64(key)      (SplitMix64 fills the 256-bit state)
/// ```
/// `mix64` is the SplitMix64 finaliser; all arithmetic wraps.
///
/// # Value stability
/// This function is part of the value-stability promise: for given inputs it returns the same
/// generator in every release of this crate with the same major version (changing it is a
/// value-breaking change and is marked as such in the changelog). The crate's tests pin its
/// first outputs.
///
/// # Example
/// ```
/// use mcl_resample::stream_rng;
/// use rand::Rng;
/// let mut a = stream_rng(42, 7, 3);
/// let mut b = stream_rng(42, 7, 3);
/// assert_eq!(a.next_u64(), b.next_u64());
/// assert_ne!(stream_rng(42, 7, 3).next_u64(), stream_rng(42, 7, 4).next_u64());
/// ```
pub fn stream_rng(seed: u64, step: u64, chunk: u64) -> Xoshiro256PlusPlus {
    Xoshiro256PlusPlus::seed_from_u64(stream_key(seed, step, chunk))
}

/// A uniform number in [0, 1) from the top 53 bits of `x` (multiples of 2⁻⁵³).
#[inline]
pub(crate) fn unit_f64(x: u64) -> f64 {
    const SCALE: f64 = 1.0 / (1u64 << 53) as f64;
    (x >> 11) as f64 * SCALE
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

    #[test]
    fn mix64_is_the_splitmix64_finaliser() {
        // SplitMix64 seeded with 0 returns mix64(G) first: 0xe220a8397b1dcdaf is its published
        // first output (Vigna's splitmix64.c, seed 0).
        assert_eq!(mix64(GOLDEN), 0xe220_a839_7b1d_cdaf);
    }

    #[test]
    fn inputs_are_not_interchangeable() {
        let k = stream_key(1, 2, 3);
        assert_ne!(k, stream_key(2, 1, 3));
        assert_ne!(k, stream_key(1, 3, 2));
        assert_ne!(k, stream_key(3, 2, 1));
        assert_eq!(k, stream_key(1, 2, 3));
    }

    #[test]
    fn unit_f64_covers_zero_to_one_exclusive() {
        assert_eq!(unit_f64(0), 0.0);
        assert_eq!(unit_f64(u64::MAX), 1.0 - f64::EPSILON / 2.0);
        assert_eq!(unit_f64(1 << 63), 0.5);
    }

    #[test]
    fn stream_matches_seed_from_u64_of_key() {
        let mut a = stream_rng(5, 6, 7);
        let mut b = Xoshiro256PlusPlus::seed_from_u64(stream_key(5, 6, 7));
        for _ in 0..4 {
            assert_eq!(a.next_u64(), b.next_u64());
        }
    }
}
