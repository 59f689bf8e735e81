//! [`LaneRng`]: eight interleaved xoshiro256++ generators, stepped together so that the random
//! words of a block of normals come out of vector registers.
//!
//! # Why
//! The scalar xoshiro256++ behind `rand_xoshiro::Xoshiro256PlusPlus` is a serial dependency
//! chain: about 1 ns per `u64` here, i.e. 0.75 ns of every Box–Muller normal (24 words per 32
//! normals) before any arithmetic. Eight independent states laid out as `[[u64; 8]; 4]` (state
//! word k of lane i at `s[k][i]`) make one step eight-wide: AVX-512 does it in a handful of
//! instructions (`vprolq` for the rotations), AVX2 in two halves, SSE2 in four quarters. The
//! step is written with those intrinsics, chosen at run time (see [`LaneRng::next_words`]):
//! from plain Rust, LLVM's SLP vectoriser vectorised the lane loop in some binaries and left
//! it scalar in others. The result bits do not depend on the path: integer adds, shifts,
//! rotations and xors are exact (tested against the portable loop and `rand_xoshiro`).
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

use crate::normal::{box_muller_f32_halves, box_muller_wide_radius, box_muller_wide_turn};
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
        let [w] = self.steps::<1>();
        w
    }

    /// `K` steps of every lane: row k holds the words of step k (as `K` calls of
    /// [`LaneRng::next_words`]).
    ///
    /// On x86-64 the steps are written with vector intrinsics (AVX-512F, else AVX2, else SSE2;
    /// the level from [`crate::SimdLevel::detect`]'s cache, read once per call), the state held in
    /// registers across the `K` steps, because LLVM's SLP vectoriser did not reliably vectorise
    /// the lane loop: the same source came out as vector code in one binary and as scalar
    /// `rol`/`xor` per lane in another, which made the odometry kernels up to 2× slower there
    /// (`NOTES.md`, eighth session). Every path does the same integer operations, so the words
    /// do not depend on the path (tested against the portable loop and `rand_xoshiro`).
    /// Elsewhere the portable loop runs.
    #[inline(always)]
    fn steps<const K: usize>(&mut self) -> [[u64; RNG_LANES]; K] {
        #[cfg(target_arch = "x86_64")]
        {
            match crate::SimdLevel::detect() {
                // SAFETY: this CPU has AVX-512F (detected).
                crate::SimdLevel::Avx512 => unsafe { x86::steps_avx512(&mut self.s) },
                // SAFETY: this CPU has AVX2 (detected with FMA, which the step does not use).
                crate::SimdLevel::Avx2 => unsafe { x86::steps_avx2(&mut self.s) },
                // SAFETY: SSE2 is part of the x86-64 baseline.
                crate::SimdLevel::Baseline => unsafe { x86::steps_sse2(&mut self.s) },
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        steps_portable(&mut self.s)
    }

    /// [`NORMAL_BLOCK`] = 32 standard normals (Box–Muller, the layout of
    /// [`crate::standard_normal_block`]) from three steps of the lanes (24 words: steps 1 and 2
    /// give the 16 radius words, step 3 the 8 angle words).
    ///
    /// Inline: call it inside your own loop under [`crate::dispatch`] and the whole block, RNG
    /// included, is compiled for the widest vector set.
    #[inline(always)]
    pub fn normal_block(&mut self) -> [f64; NORMAL_BLOCK] {
        // The layout of `normals_from_words` on the 24 words, written out on the three rows:
        // calling it on the flattened rows was 1.1–1.3× slower in `sampling/odometry`
        // (alternated three times, eighth session); the same values (tested below). The 16
        // radii in one loop, then the angles and products: the same operations as
        // `box_muller_wide` per pair, but the logarithm's and square root's chain no longer
        // shares an iteration with the sine's (`sampling/odometry` 4–7 % faster on the AMD
        // AVX2 machine, seventeenth session; in `f32` the same split was slower).
        let [a, b, c] = self.steps::<3>();
        let mut r = [0.0; 2 * RNG_LANES];
        for i in 0..RNG_LANES {
            r[i] = box_muller_wide_radius(a[i]);
            r[RNG_LANES + i] = box_muller_wide_radius(b[i]);
        }
        let mut out = [0.0; NORMAL_BLOCK];
        for i in 0..RNG_LANES {
            let (s, co) = box_muller_wide_turn(c[i] & 0xffff_ffff);
            (out[i], out[2 * RNG_LANES + i]) = (r[i] * co, r[i] * s);
        }
        for i in 0..RNG_LANES {
            let (s, co) = box_muller_wide_turn(c[i] >> 32);
            (out[RNG_LANES + i], out[3 * RNG_LANES + i]) =
                (r[RNG_LANES + i] * co, r[RNG_LANES + i] * s);
        }
        out
    }

    /// [`NORMAL_BLOCK_F32`] = 64 standard normals in single precision ([`crate::box_muller_f32`], one
    /// pair per word) from four steps of the lanes (32 words).
    ///
    /// Layout: word i (step ⌊i/8⌋, lane i mod 8; i < 32) gives the pair (R_i cos 2πT_i,
    /// R_i sin 2πT_i) = `box_muller_f32(word_i)`; element `i` of the block is R_i cos 2πT_i and
    /// element `32 + i` is R_i sin 2πT_i. The tail is that of [`crate::box_muller_f32`]:
    /// |z| ≤ 6.76371.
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
        let words: [[u64; RNG_LANES]; PAIRS / RNG_LANES] = self.steps();
        let words = words.as_flattened();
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

/// `K` xoshiro256++ steps of every lane, lane by lane (the reference for the vector paths).
#[cfg(any(not(target_arch = "x86_64"), test))]
#[inline(always)]
fn steps_portable<const K: usize>(s: &mut [[u64; RNG_LANES]; 4]) -> [[u64; RNG_LANES]; K] {
    let [mut s0, mut s1, mut s2, mut s3] = *s;
    let mut out = [[0u64; RNG_LANES]; K];
    for row in &mut out {
        for i in 0..RNG_LANES {
            row[i] = s0[i]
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
    }
    *s = [s0, s1, s2, s3];
    out
}

/// `steps_portable` (the reference loop, built for tests and other architectures) with x86-64
/// vector intrinsics: one register per state word (AVX-512F), two halves (AVX2) or four
/// quarters (SSE2, the x86-64 baseline), loaded once, stepped `K` times in registers, stored
/// once (unaligned loads and stores of the `[u64; 8]` rows). Inlined into the caller's loop
/// when the caller is compiled with the feature (as under [`crate::dispatch`]).
#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::RNG_LANES;
    use core::arch::x86_64::*;

    type State = [[u64; RNG_LANES]; 4];

    /// One xoshiro256++ step on registers `[s0, s1, s2, s3]` of one width: the output word,
    /// the new state. `$add`, `$xor`, `$shl` and `$rol` are that width's intrinsics (`$rol`
    /// a macro: AVX2 and SSE2 have no rotation).
    macro_rules! step {
        ($st:ident, $add:ident, $xor:ident, $shl:ident, $rol:ident) => {{
            let [s0, s1, s2, s3] = $st;
            let out = $add($rol!($add(s0, s3), 23), s0);
            let t = $shl::<17>(s1);
            let s2 = $xor(s2, s0);
            let s3 = $xor(s3, s1);
            let s1 = $xor(s1, s2);
            let s0 = $xor(s0, s3);
            let s2 = $xor(s2, t);
            let s3 = $rol!(s3, 45);
            $st = [s0, s1, s2, s3];
            out
        }};
    }

    /// Rotations of each width: AVX-512F has one (`vprolq`); AVX2 and SSE2 shift and or.
    macro_rules! rol512 {
        ($x:expr, $n:literal) => {
            _mm512_rol_epi64::<$n>($x)
        };
    }
    macro_rules! rol256 {
        ($x:expr, 23) => {
            _mm256_or_si256(_mm256_slli_epi64::<23>($x), _mm256_srli_epi64::<41>($x))
        };
        ($x:expr, 45) => {
            _mm256_or_si256(_mm256_slli_epi64::<45>($x), _mm256_srli_epi64::<19>($x))
        };
    }
    macro_rules! rol128 {
        ($x:expr, 23) => {
            _mm_or_si128(_mm_slli_epi64::<23>($x), _mm_srli_epi64::<41>($x))
        };
        ($x:expr, 45) => {
            _mm_or_si128(_mm_slli_epi64::<45>($x), _mm_srli_epi64::<19>($x))
        };
    }

    /// One `steps_*` function: the rows cut into registers of `$width` lanes, each part loaded
    /// once, stepped `K` times with [`step!`], stored once.
    macro_rules! steps_fn {
        ($(#[$doc:meta])* $name:ident, $feature:literal, $width:literal,
         $load:ident, $store:ident, $add:ident, $xor:ident, $shl:ident, $rol:ident) => {
            $(#[$doc])*
            #[inline]
            #[target_feature(enable = $feature)]
            pub(super) unsafe fn $name<const K: usize>(
                s: &mut State,
            ) -> [[u64; RNG_LANES]; K] {
                let mut out = [[0u64; RNG_LANES]; K];
                for at in (0..RNG_LANES).step_by($width) {
                    // SAFETY (every load and store): `$width` u64 from `at` of an 8-word row,
                    // at + $width ≤ 8, unaligned accesses.
                    let mut st = s
                        .each_ref()
                        .map(|r| unsafe { $load(r[at..].as_ptr().cast()) });
                    for row in &mut out {
                        let w = step!(st, $add, $xor, $shl, $rol);
                        unsafe { $store(row[at..].as_mut_ptr().cast(), w) };
                    }
                    for (row, v) in s.iter_mut().zip(st) {
                        unsafe { $store(row[at..].as_mut_ptr().cast(), v) };
                    }
                }
                out
            }
        };
    }

    steps_fn!(
        /// # Safety
        /// The CPU must support AVX-512F.
        steps_avx512, "avx512f", 8, _mm512_loadu_si512, _mm512_storeu_si512,
        _mm512_add_epi64, _mm512_xor_si512, _mm512_slli_epi64, rol512
    );
    steps_fn!(
        /// # Safety
        /// The CPU must support AVX2.
        steps_avx2, "avx2", 4, _mm256_loadu_si256, _mm256_storeu_si256,
        _mm256_add_epi64, _mm256_xor_si256, _mm256_slli_epi64, rol256
    );
    steps_fn!(
        /// # Safety
        /// The CPU must support SSE2, which every x86-64 CPU does.
        steps_sse2, "sse2", 2, _mm_loadu_si128, _mm_storeu_si128,
        _mm_add_epi64, _mm_xor_si128, _mm_slli_epi64, rol128
    );
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_xoshiro::Xoshiro256PlusPlus;

    #[test]
    fn every_vector_path_steps_as_the_portable_loop() {
        let mut parent = Xoshiro256PlusPlus::seed_from_u64(5);
        let start = LaneRng::from_rng(&mut parent).s;
        let mut want_state = start;
        let want: [[u64; RNG_LANES]; 5] = steps_portable(&mut want_state);
        // A wrong rotation, shift or xor order changes every word after the first step.
        assert_ne!(want[1], want[2]);
        let mut via_next = LaneRng { s: start };
        let rows: Vec<_> = (0..5).map(|_| via_next.next_words()).collect();
        assert_eq!((rows.as_slice(), via_next.s), (want.as_slice(), want_state));
        #[cfg(target_arch = "x86_64")]
        {
            type Steps5 = unsafe fn(&mut [[u64; RNG_LANES]; 4]) -> [[u64; RNG_LANES]; 5];
            let paths: [(&str, bool, Steps5); 3] = [
                ("SSE2", true, x86::steps_sse2::<5>),
                (
                    "AVX2",
                    std::is_x86_feature_detected!("avx2"),
                    x86::steps_avx2::<5>,
                ),
                (
                    "AVX-512F",
                    std::is_x86_feature_detected!("avx512f"),
                    x86::steps_avx512::<5>,
                ),
            ];
            for (name, supported, steps) in paths {
                if !supported {
                    eprintln!("{name} path skipped: this CPU does not have it");
                    continue;
                }
                let mut s = start;
                // SAFETY: this CPU supports the path (SSE2 is part of x86-64; the others
                // were detected above).
                let got = unsafe { steps(&mut s) };
                assert_eq!((got, s), (want, want_state), "{name}");
            }
        }
    }

    #[test]
    fn normal_block_is_standard_normal_block_on_the_lane_words() {
        let mut lanes = LaneRng::from_rng(&mut Xoshiro256PlusPlus::seed_from_u64(8));
        let mut copy = lanes.clone();
        for _ in 0..4 {
            let z = lanes.normal_block();
            let mut words = [0u64; crate::NORMAL_BLOCK_WORDS];
            for step in words.chunks_exact_mut(RNG_LANES) {
                step.copy_from_slice(&copy.next_words());
            }
            let want = crate::normal::normals_from_words(&words);
            assert_eq!(z.map(f64::to_bits), want.map(f64::to_bits));
        }
    }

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
