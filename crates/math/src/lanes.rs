//! [`LaneRng`]: eight interleaved xoshiro256++ generators, stepped together so that the random
//! words of a block of normals come out of vector registers.
//!
//! # Why
//! The scalar xoshiro256++ behind `rand_xoshiro::Xoshiro256PlusPlus` is a serial dependency
//! chain: about 1 ns per `u64` here, i.e. 0.75 ns of every Box–Muller normal (24 words per 32
//! normals) before any arithmetic. Eight independent states laid out as `[[u64; 8]; 4]` (state
//! word k of lane i at `s[k][i]`) make one step eight-wide: AVX-512 does it in a handful of
//! instructions (`vprolq` for the rotations), AVX2 in two halves, SSE2 in four quarters. The
//! result bits do not depend on which: integer adds, shifts, rotations and xors are exact.
//!
//! # Algorithm
//! Lane i runs xoshiro256++ (Blackman & Vigna 2019; the same update as
//! `rand_xoshiro::Xoshiro256PlusPlus::next_u64`) on its own 256-bit state. [`LaneRng::from_rng`]
//! fills the 32 state words from 32 consecutive `next_u64` of a parent generator (lane by lane:
//! lane 0 takes words 0–3), so the lane streams are a deterministic function of the parent's
//! stream. An all-zero lane state (the one state xoshiro cannot leave; probability 2⁻²⁵⁶) is
//! replaced by a fixed non-zero constant.
//!
//! # Notes
//! Seeding eight xoshiro states from the output of a ninth is the construction the xoshiro
//! authors recommend against only for *correlated* seeds (e.g. consecutive integers); 256 output
//! bits of a full-period generator per lane are not correlated in that sense. The normals built on
//! it pass the crate's KS and moment tests (`tests/normal.rs`).

use rand::Rng;

use crate::normal::{box_muller_f32_halves, normals_from_words};
use crate::{NORMAL_BLOCK, NORMAL_BLOCK_F32};

/// Number of interleaved generators in a [`LaneRng`] (words per [`LaneRng::next_words`]).
pub const RNG_LANES: usize = 8;

/// Replacement for an all-zero lane state (the golden-ratio constant, as SplitMix64 uses).
const NONZERO: u64 = 0x9E37_79B9_7F4A_7C15;

/// Eight xoshiro256++ generators stepped in lock-step (see the module docs).
///
/// # Example
/// ```
/// use mcl_math::LaneRng;
/// use rand::SeedableRng;
/// use rand_xoshiro::Xoshiro256PlusPlus;
///
/// let mut parent = Xoshiro256PlusPlus::seed_from_u64(1);
/// let mut lanes = LaneRng::from_rng(&mut parent);
/// let z = lanes.normal_block(); // 32 standard normals
/// assert!(z.iter().all(|v| v.is_finite()));
/// ```
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LaneRng {
    s: [[u64; RNG_LANES]; 4],
}

impl LaneRng {
    /// Seeds the eight lanes from 32 consecutive words of `rng` (lane i from words 4i..4i+4).
    pub fn from_rng<R: Rng + ?Sized>(rng: &mut R) -> Self {
        let mut s = [[0u64; RNG_LANES]; 4];
        for lane in 0..RNG_LANES {
            for word in &mut s {
                word[lane] = rng.next_u64();
            }
            if s.iter().all(|w| w[lane] == 0) {
                s[0][lane] = NONZERO;
            }
        }
        Self { s }
    }

    /// One xoshiro256++ step of every lane: word i comes from lane i.
    #[inline(always)]
    pub fn next_words(&mut self) -> [u64; RNG_LANES] {
        let [s0, s1, s2, s3] = &mut self.s;
        let mut out = [0u64; RNG_LANES];
        for i in 0..RNG_LANES {
            out[i] = s0[i]
                .wrapping_add(s3[i])
                .rotate_left(23)
                .wrapping_add(s0[i]);
            let t = s1[i] << 17;
            s2[i] ^= s0[i];
            s3[i] ^= s1[i];
            s1[i] ^= s2[i];
            s0[i] ^= s3[i];
            s2[i] ^= t;
            s3[i] = s3[i].rotate_left(45);
        }
        out
    }

    /// [`NORMAL_BLOCK`] = 32 standard normals (Box–Muller, the layout of
    /// [`crate::standard_normal_block`]) from three steps of the lanes (24 words: steps 1 and 2
    /// give the 16 radius words, step 3 the 8 angle words).
    ///
    /// Inline: call it inside your own loop under [`crate::dispatch`] and the whole block, RNG
    /// included, is compiled for the widest vector set.
    #[inline(always)]
    pub fn normal_block(&mut self) -> [f64; NORMAL_BLOCK] {
        let a = self.next_words();
        let b = self.next_words();
        let c = self.next_words();
        let mut words = [0u64; crate::NORMAL_BLOCK_WORDS];
        words[..RNG_LANES].copy_from_slice(&a);
        words[RNG_LANES..2 * RNG_LANES].copy_from_slice(&b);
        words[2 * RNG_LANES..].copy_from_slice(&c);
        normals_from_words(&words)
    }

    /// [`NORMAL_BLOCK_F32`] = 64 standard normals in single precision ([`crate::box_muller_f32`], one
    /// pair per word) from four steps of the lanes (32 words).
    ///
    /// Layout: word i (step ⌊i/8⌋, lane i mod 8; i < 32) gives the pair (R_i cos 2πT_i,
    /// R_i sin 2πT_i) = `box_muller_f32(word_i)`; element `i` of the block is R_i cos 2πT_i and
    /// element `32 + i` is R_i sin 2πT_i. The tail is that of [`crate::box_muller_f32`]:
    /// |z| ≤ 6.7637.
    ///
    /// Inline: call it inside your own loop under [`crate::dispatch`] and the whole block, RNG
    /// included, is compiled for the widest vector set (the bits do not depend on it).
    ///
    /// # Example
    /// ```
    /// use mcl_math::{LaneRng, box_muller_f32};
    /// use rand::SeedableRng;
    /// use rand_xoshiro::Xoshiro256PlusPlus;
    ///
    /// let mut lanes = LaneRng::from_rng(&mut Xoshiro256PlusPlus::seed_from_u64(1));
    /// let mut copy = lanes.clone();
    /// let z = lanes.normal_block_f32();
    /// let w = copy.next_words(); // words 0..8
    /// assert_eq!((z[3], z[32 + 3]), box_muller_f32(w[3]));
    /// ```
    #[inline(always)]
    pub fn normal_block_f32(&mut self) -> [f32; NORMAL_BLOCK_F32] {
        const PAIRS: usize = NORMAL_BLOCK_F32 / 2;
        let mut words = [0u64; PAIRS];
        for step in words.chunks_exact_mut(RNG_LANES) {
            step.copy_from_slice(&self.next_words());
        }
        // Split the words into 32-bit halves first, so the arithmetic runs on u32/f32 lanes.
        let (mut k, mut a) = ([0u32; PAIRS], [0u32; PAIRS]);
        for i in 0..PAIRS {
            k[i] = (words[i] >> 32) as u32;
            a[i] = words[i] as u32;
        }
        let mut out = [0.0f32; NORMAL_BLOCK_F32];
        let (lo, hi) = out.split_at_mut(PAIRS);
        for i in 0..PAIRS {
            (lo[i], hi[i]) = box_muller_f32_halves(k[i], a[i]);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_xoshiro::Xoshiro256PlusPlus;

    #[test]
    fn each_lane_is_the_scalar_xoshiro256plusplus() {
        // Lane i seeded with state words (a, b, c, d) must give exactly rand_xoshiro's stream
        // for the same state (from_seed takes the four words little-endian).
        let mut parent = Xoshiro256PlusPlus::seed_from_u64(99);
        let mut copy = parent.clone();
        let mut lanes = LaneRng::from_rng(&mut parent);
        let mut scalar: Vec<Xoshiro256PlusPlus> = (0..RNG_LANES)
            .map(|_| {
                let mut seed = [0u8; 32];
                for k in 0..4 {
                    seed[8 * k..8 * k + 8].copy_from_slice(&copy.next_u64().to_le_bytes());
                }
                Xoshiro256PlusPlus::from_seed(seed)
            })
            .collect();
        for _ in 0..100 {
            let w = lanes.next_words();
            for (i, r) in scalar.iter_mut().enumerate() {
                assert_eq!(w[i], r.next_u64(), "lane {i}");
            }
        }
        // The parent advanced by exactly 32 words.
        assert_eq!(parent.next_u64(), copy.next_u64());
    }

    #[test]
    fn all_zero_lane_state_is_replaced() {
        struct Zero;
        impl rand::TryRng for Zero {
            type Error = core::convert::Infallible;
            fn try_next_u32(&mut self) -> Result<u32, Self::Error> {
                Ok(0)
            }
            fn try_next_u64(&mut self) -> Result<u64, Self::Error> {
                Ok(0)
            }
            fn try_fill_bytes(&mut self, dst: &mut [u8]) -> Result<(), Self::Error> {
                dst.fill(0);
                Ok(())
            }
        }
        let mut lanes = LaneRng::from_rng(&mut Zero);
        // Without the replacement every word would be 0 forever.
        let w: Vec<u64> = (0..4).flat_map(|_| lanes.next_words()).collect();
        assert!(w.iter().all(|&v| v != 0), "{w:?}");
    }
}
