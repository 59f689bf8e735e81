//! Vectorisable `f64` transcendental functions (and single-precision `atan2`, `ln`, `sin_cos`
//! for the opt-in `f32` modes) and standard-normal generation for mcl's hot loops.
//!
//! Everything here is plain, branch-free Rust (IEEE `+ - * /`, `sqrt`, comparisons turned into
//! selects, integer bit tricks) so that LLVM auto-vectorises it for whatever target the crate is
//! built for (SSE2 on baseline x86-64, AVX2/AVX-512 with `-C target-cpu`, NEON on aarch64). Rust
//! never contracts `a * b + c` into a fused multiply-add; the polynomial steps (of the `f64` and
//! the `f32` functions) are explicit `mul_add`s, which are correctly rounded wherever they run (a
//! hardware FMA on AVX2 + FMA, AVX-512 and NEON, the Rust runtime's correctly rounded `fma`/`fmaf`
//! on baseline x86-64). No libm calls. So a given input gives the same bits on every machine of a
//! build target, and in fact for every instruction set width: the slice functions use [`dispatch`]
//! to run their loops with AVX2/AVX-512 when the CPU has them (`unsafe` calls of the
//! `#[target_feature]` wrappers, justified by the benchmark in `NOTES.md`), and the results are
//! bit-identical to the baseline SSE2 build (tested). Two pieces are written with vector
//! intrinsics: the step of [`LaneRng`]'s eight xoshiro lanes (AVX-512F, AVX2 or SSE2, chosen at
//! run time; integer operations, so the same words on every path, tested), which LLVM did not
//! vectorise reliably from plain Rust, and the AVX-512F kernel of [`exp_in_place`] (the scalar
//! [`exp`]'s operations, then one `vscalefpd` for its scale, which rounds to the same double;
//! tested bit for bit against [`exp`]).
//!
//! # Two layers
//!
//! * `#[inline(always)]` lane functions, [`sin_cos`], [`sin_cos_turns`], [`atan2`], [`ln`],
//!   [`exp`], [`exp_single`], [`box_muller`], [`LaneRng::normal_block`], and in `f32` [`atan2_f32`],
//!   [`ln_f32`], [`sin_cos_f32`], [`sin_cos_turns_f32`], [`box_muller_f32`],
//!   [`LaneRng::normal_block_f32`]:
//!   call them per element inside your own fused loop over structure-of-arrays slices and the loop
//!   still vectorises (they contain no branches and no calls).
//! * Slice functions, [`sin_cos_slice`], [`atan2_slice`], [`atan2_f32_slice`], [`ln_slice`],
//!   [`exp_slice`], [`fill_standard_normal`]: one call per batch.
//!
//! The `f32` functions serve the opt-in single-precision modes: [`atan2_f32`] the measurement
//! likelihood (the same octant reduction with `f32` arithmetic, about twice the `f64` version's
//! throughput), and [`ln_f32`], [`sin_cos_f32`], [`sin_cos_turns_f32`], [`box_muller_f32`] and
//! [`LaneRng::normal_block_f32`] (64 normals from 32 words, one pair per `u64`) the motion sampler.
//! Twice the lanes per vector register, the same rules (branch-free, no libm, the baseline's `fmaf`
//! from the Rust runtime, the same bits at every [`SimdLevel`]), with FMA in the polynomials (their
//! latency chains halved: `likelihood/gaussian-single` 13–25 % faster, `NOTES.md`, ninth session);
//! speeds in `NOTES.md`.
//!
//! # Accuracy (measured against Rust `std`, i.e. the platform libm; see `NOTES.md` and `tests/`)
//!
//! | function | domain | max error vs std (measured) | max abs error |
//! |---|---|---|---|
//! | [`sin_cos`] | \|x\| ≤ [`SIN_COS_MAX`] = 2²⁰ (NaN outside; the slice form uses std there) | 1 ulp | 1.1e-16 |
//! | [`sin_cos_turns`] (2πt) | \|t\| < 2⁵⁰ | 1 ulp at the reduced angle | 1.1e-16 + 5.6e-17 |
//! | [`atan2`] | all of `f64 × f64` | 2 ulp | 4.4e-16 |
//! | [`atan2_f32`] | all of `f32 × f32` | 2 ulp of `f32` (vs std `f64` atan2 rounded to `f32`; 1.73 ulp vs exact) | 2.14e-7 |
//! | [`ln`] | all of `f64`, subnormals included | 1 ulp | 1.1e-13 (at ln ≈ 709) |
//! | [`ln_f32`] | all of `f32`, subnormals included | 1 ulp of `f32` (vs std `f64` ln rounded to `f32`) | ≤ 1.5 ulp of `f32` vs exact (from the 1-ulp maximum) |
//! | [`sin_cos_turns_f32`] (2πt) | \|t\| < 2²² | 1 ulp of `f32` (vs std `f64` at the exactly reduced angle) | 4.61e-8 |
//! | [`sin_cos_f32`] | \|x\| ≤ [`SIN_COS_F32_MAX`] = 10⁴ (NaN outside) | 1 ulp for \|x\| ≤ 2π where \|result\| ≥ 2⁻¹⁰ (large near the zeros) | 4.62e-8 (asserted ≤ 2e-7) |
//! | [`exp`] | all of `f64`, subnormal results included | 1 ulp (also for subnormal results) | relative 2.2e-16 for normal results |
//! | [`exp_single`] | all of `f64`; +0 below [`EXP_SINGLE_FLUSH`] = −708 | relative 7.0e-9 (bound 1.1e-8) | — |
//!
//! Special values follow `f64`'s (`f32`'s) methods (documented per function); `sin_cos` returns
//! NaN for |x| > 2²⁰, `sin_cos_f32` for |x| > 10⁴, rather than a wrong value.
//!
//! Tails of the normals: [`box_muller`] |z| ≤ 8.58 (52-bit U, truncation P ≈ 1e-17);
//! [`box_muller_f32`] |z| ≤ 6.76371 (32-bit U; P(R > 6.7637) = 2⁻³³ = 1.2e-10 per pair,
//! P(|Z| > 6.7637) = 1.3e-11 per normal).
//!
//! # Example
//!
//! ```
//! use mcl_math::{atan2, fill_standard_normal, sin_cos};
//! use rand::SeedableRng;
//! use rand_xoshiro::Xoshiro256PlusPlus;
//!
//! let (s, c) = sin_cos(0.5);
//! assert!((s - 0.5f64.sin()).abs() < 1e-15 && (c - 0.5f64.cos()).abs() < 1e-15);
//! assert!((atan2(1.0, -1.0) - 0.75 * std::f64::consts::PI).abs() < 1e-15);
//!
//! let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
//! let mut z = [0.0; 100];
//! fill_standard_normal(&mut rng, &mut z);
//! assert!(z.iter().all(|v| v.is_finite()));
//! # Ok::<(), mcl_math::MathError>(())
//! ```

mod error;
mod explog;
mod explog32;
mod lanes;
mod normal;
mod precision;
mod simd;
mod trig;
mod trig32;

pub use error::MathError;
pub use explog::{EXP_SINGLE_FLUSH, exp, exp_in_place, exp_single, exp_slice, ln, ln_slice};
pub use explog32::ln_f32;
pub use lanes::{LaneRng, RNG_LANES};
pub use normal::{
    NORMAL_BLOCK, NORMAL_BLOCK_F32, NORMAL_BLOCK_WORDS, box_muller, box_muller_f32,
    fill_standard_normal, standard_normal_block,
};
pub use precision::Precision;
pub use simd::{ParseSimdLevelError, SimdLevel, dispatch, dispatch_at};
pub use trig::{
    SIN_COS_MAX, atan2, atan2_slice, reduce_angle, sin_cos, sin_cos_slice, sin_cos_turns,
    wrap_angle,
};
pub use trig32::{
    SIN_COS_F32_MAX, SIN_COS_TURNS_F32_MAX, atan2_f32, atan2_f32_finish, atan2_f32_ratio,
    atan2_f32_slice, sin_cos_f32, sin_cos_turns_f32,
};

/// `1.5 · 2⁵²`: adding and subtracting it rounds an `f64` with |v| < 2⁵¹ to the nearest integer
/// (ties to even), and the low mantissa bits of the sum hold that integer in two's complement.
pub(crate) const ROUND_MAGIC: f64 = 6_755_399_441_055_744.0;
/// The bit pattern of [`ROUND_MAGIC`].
pub(crate) const ROUND_MAGIC_BITS: u64 = 0x4338_0000_0000_0000;

/// Checks that an output slice has the length of the input.
pub(crate) fn check_len(
    what: &'static str,
    expected: usize,
    actual: usize,
) -> Result<(), MathError> {
    if expected == actual {
        Ok(())
    } else {
        Err(MathError::LengthMismatch {
            what,
            expected,
            actual,
        })
    }
}
