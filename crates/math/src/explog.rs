//! `exp` and `ln` (natural logarithm), branch-free.
//!
//! `ln` is fdlibm's `__ieee754_log` with the reduction done by integer bit operations instead of
//! branches; `exp` is a Cody–Waite reduction to |r| ≤ ln2/2 with a degree-13 Taylor polynomial
//! (truncation error < 4e-18 relative) and a two-factor power-of-two scale so subnormal results
//! round once.

use crate::{
    MathError, ROUND_MAGIC, ROUND_MAGIC_BITS, SimdLevel, check_len, dispatch, dispatch_at,
};

const LN2_HI: f64 = 6.931_471_803_691_238e-1; // 0x3FE62E42_FEE00000 (32 significant bits)
const LN2_LO: f64 = 1.908_214_929_270_587_7e-10; // 0x3DEA39EF_35793C76
const LOG2_E: f64 = core::f64::consts::LOG2_E;

// fdlibm log: ln(1+f) = 2s + 2s·s²·(LG1 + …), s = f/(2+f).
const LG1: f64 = 6.666_666_666_666_735e-1; // 0x3FE55555_55555593
const LG2: f64 = 3.999_999_999_940_942e-1; // 0x3FD99999_9997FA04
const LG3: f64 = 2.857_142_874_366_239e-1; // 0x3FD24924_94229359
const LG4: f64 = 2.222_219_843_214_978_4e-1; // 0x3FCC71C5_1D8E78AF
const LG5: f64 = 1.818_357_216_161_805e-1; // 0x3FC74664_96CB03DE
const LG6: f64 = 1.531_383_769_920_937_3e-1; // 0x3FC39A09_D078C69F
const LG7: f64 = 1.479_819_860_511_658_6e-1; // 0x3FC2F112_DF3E5244

const TWO52: f64 = 4_503_599_627_370_496.0;
const TWO54: f64 = 18_014_398_509_481_984.0;

/// Natural logarithm, branch-free; vectorises when called per element in a loop.
///
/// # Accuracy
/// Over all of `f64` (subnormals included): within 1 ulp of `f64::ln` (measured maximum in
/// `NOTES.md`; tests in `tests/accuracy.rs`).
///
/// # Special values (as `f64::ln`)
/// `ln(±0) = −inf`, `ln(1) = +0`, `ln(+inf) = +inf`, `ln(x < 0) = NaN`, `ln(−inf) = NaN`,
/// `ln(NaN) = NaN`.
///
/// # Algorithm
/// x = 2ᵏ·m with m ∈ [√2/2, √2) from the exponent bits (subnormals pre-scaled by 2⁵⁴);
/// f = m − 1, s = f/(2+f), ln m = f − f²/2 + s(f²/2 + R(s²)) with fdlibm's degree-14 minimax
/// R; k·ln 2 added in two pieces (k·LN2_HI exact).
#[inline(always)]
pub fn ln(x: f64) -> f64 {
    let sub = x < f64::MIN_POSITIVE;
    let xs = if sub { x * TWO54 } else { x };
    let kbias = if sub { -54.0 } else { 0.0 };
    let v = ln_core(xs, kbias);
    let v = if x == f64::INFINITY { x } else { v };
    let v = if x == 0.0 { f64::NEG_INFINITY } else { v };
    // False for negatives and NaN.
    if x >= 0.0 { v } else { f64::NAN }
}

/// [`ln`] of a positive normal finite `x` (`f64::MIN_POSITIVE ≤ x < ∞`): the same bits there,
/// without the selects for subnormals, zero, infinity and negatives (Box–Muller's uniforms
/// lie in (0, 1)).
#[inline(always)]
pub(crate) fn ln_normal(x: f64) -> f64 {
    debug_assert!(
        (f64::MIN_POSITIVE..f64::INFINITY).contains(&x),
        "ln_normal({x})"
    );
    ln_core(x, 0.0)
}

/// The reduction and polynomial of [`ln`] for a normal `xs`, `kbias` added to its exponent.
#[inline(always)]
fn ln_core(xs: f64, kbias: f64) -> f64 {
    let bits = xs.to_bits();
    // Move the exponent boundary from 1 to √2/2 (fdlibm): hx = high word + (0x3ff00000 − 0x3fe6a09e).
    let hx = (bits >> 32).wrapping_add(0x3ff0_0000 - 0x3fe6_a09e);
    let kraw = (hx >> 20) & 0x7ff;
    let k = (f64::from_bits(0x4330_0000_0000_0000 | kraw) - (TWO52 + 1023.0)) + kbias;
    let hm = (hx & 0x000f_ffff) + 0x3fe6_a09e;
    let m = f64::from_bits((hm << 32) | (bits & 0xffff_ffff));
    let f = m - 1.0;
    let hfsq = 0.5 * f * f;
    let s = f / (2.0 + f);
    let z = s * s;
    let w = z * z;
    let t1 = w * w.mul_add(w.mul_add(LG6, LG4), LG2);
    let t2 = z * w.mul_add(w.mul_add(w.mul_add(LG7, LG5), LG3), LG1);
    let r = t2 + t1;
    s * (hfsq + r) + k * LN2_LO - hfsq + f + k * LN2_HI
}

/// `out[i] = ln(x[i])` ([`ln`] per element, vectorised through [`dispatch`]).
///
/// # Errors
/// [`MathError::LengthMismatch`] if `out` is not as long as `x`.
pub fn ln_slice(x: &[f64], out: &mut [f64]) -> Result<(), MathError> {
    check_len("out", x.len(), out.len())?;
    dispatch(
        #[inline(always)]
        || {
            for (xi, oi) in x.iter().zip(out.iter_mut()) {
                *oi = ln(*xi);
            }
        },
    );
    Ok(())
}

// 1/k! for k = 2..=13.
const E2: f64 = 0.5;
const E3: f64 = 1.666_666_666_666_666_6e-1;
const E4: f64 = 4.166_666_666_666_666_4e-2;
const E5: f64 = 8.333_333_333_333_333e-3;
const E6: f64 = 1.388_888_888_888_889e-3;
const E7: f64 = 1.984_126_984_126_984e-4;
const E8: f64 = 2.480_158_730_158_73e-5;
const E9: f64 = 2.755_731_922_398_589e-6;
const E10: f64 = 2.755_731_922_398_589_3e-7;
const E11: f64 = 2.505_210_838_544_172e-8;
const E12: f64 = 2.087_675_698_786_81e-9;
const E13: f64 = 1.605_904_383_682_161_3e-10;

/// eˣ, branch-free; vectorises when called per element in a loop.
///
/// # Accuracy
/// Over all of `f64`: within 1 ulp of `f64::exp` for normal results (measured maximum in
/// `NOTES.md`; tests in `tests/accuracy.rs`); subnormal results (x < −708.4) are rounded once
/// from the normal-range value and agree with std to 1 ulp of the subnormal.
///
/// # Special values (as `f64::exp`)
/// `exp(±0) = 1`, `exp(x > 709.782712893384) = +inf`, `exp(+inf) = +inf`,
/// `exp(x < −745.1332191019412) = +0`, `exp(−inf) = +0`, `exp(NaN) = NaN`.
///
/// # Algorithm
/// x clamped to [−746, 710]; k = round(x/ln 2), r = (x − k·LN2_HI) − k·LN2_LO as a
/// double-double (the first product exact); eʳ = 1 + r + r²·P(r) with 1 + r exact with the Taylor polynomial to r¹³ (|r| ≤ 0.347,
/// truncation < 4e-18); result eʳ · 2^⌊k/2⌉ · 2^(k−⌊k/2⌉), so overflow gives inf and underflow
/// rounds once.
#[inline(always)]
pub fn exp(x: f64) -> f64 {
    let xc = if x > 710.0 { 710.0 } else { x };
    let xc = if xc < -746.0 { -746.0 } else { xc }; // NaN passes through both
    let kd = xc * LOG2_E + ROUND_MAGIC;
    let k = kd - ROUND_MAGIC;
    let hi = xc - k * LN2_HI; // exact: |k| ≤ 1077 has 11 bits, LN2_HI 32
    let lo = k * LN2_LO;
    let r = hi - lo;
    let rlo = (hi - r) - lo; // r + rlo = hi − lo to ~2⁻¹⁰⁵ relative
    let r2 = r * r;
    let r4 = r2 * r2;
    // Estrin-style split of P(r) = E2 + E3 r + … + E13 r¹¹ for shorter dependency chains.
    let p01 = r.mul_add(E3, E2);
    let p23 = r.mul_add(E5, E4);
    let p45 = r.mul_add(E7, E6);
    let p67 = r.mul_add(E9, E8);
    let p89 = r.mul_add(E11, E10);
    let pab = r.mul_add(E13, E12);
    let q0 = r2.mul_add(p23, p01);
    let q1 = r2.mul_add(p67, p45);
    let q2 = r2.mul_add(pab, p89);
    let p = r4.mul_add(r4.mul_add(q2, q1), q0);
    // 1 + r + r²·p with 1 + r summed exactly (|r| < 1): only the last addition rounds.
    let s0 = 1.0 + r;
    let e0 = ((1.0 - s0) + r) + rlo;
    let er = s0 + r2.mul_add(p, e0);
    // 2^k as two factors 2^k1 · 2^k2, k1 = round(k/2), each |k_i| ≤ 539.
    let k1d = k * 0.5 + ROUND_MAGIC;
    let k1 = k1d.to_bits().wrapping_sub(ROUND_MAGIC_BITS);
    let k2 = kd.to_bits().wrapping_sub(ROUND_MAGIC_BITS).wrapping_sub(k1);
    let s1 = f64::from_bits(k1.wrapping_add(1023) << 52);
    let s2 = f64::from_bits(k2.wrapping_add(1023) << 52);
    er * s1 * s2
}

/// Below this argument [`exp_single`] returns +0 (its scale `2ᵏ⁻¹` needs `k ≥ −1021`).
pub const EXP_SINGLE_FLUSH: f64 = -708.0;

/// eˣ to about single-precision accuracy, in `f64`, branch-free: the exponential of the
/// log-weights in the opt-in single-precision mode (`Precision::Single`), where the
/// likelihood's terms carry `f32` errors anyway. About half the floating-point operations of
/// [`exp`], which it replaces there.
///
/// # Accuracy
/// Relative error below **1.1e-8** for every x in [[`EXP_SINGLE_FLUSH`], 709.78] against
/// `f64::exp` (the Taylor polynomial's truncation, at most `|r|⁸/8!·e^{2|r|}` = 1.04e-8 with
/// |r| ≤ ln 2 / 2, plus a few ulp of rounding; the measured maximum is printed by
/// `tests/accuracy.rs`). For comparison, one `f32` rounding is 6e-8.
///
/// # Special values
/// `exp_single(x < −708) = +0` (**flushed**: the results below e⁻⁷⁰⁸ = 3.3e-308 are 0, where
/// [`exp`] gives them down to 2⁻¹⁰⁷⁴), `exp_single(−inf) = +0`, `exp_single(±0) = 1`,
/// `exp_single(x > 709.782712893384) = +inf` (as std), `exp_single(+inf) = +inf`,
/// `exp_single(NaN) = NaN`.
///
/// # Algorithm
/// x clamped to [−708, 709.79]; k = round(x/ln 2), r = x − k·ln 2 by two fused multiply-adds
/// (ln 2 as a 32-bit head, whose product with k is exact, and a tail); eʳ by the Taylor
/// polynomial to r⁷ (Estrin's scheme); the result `(eʳ · 2ᵏ⁻¹) · 2`, where the first product is
/// exact (`2ᵏ⁻¹` normal for k ≥ −1021) and the doubling rounds once, to +inf above the
/// largest double; arguments below the flush bound select +0.
///
/// # Example
/// ```
/// let x = -3.25;
/// assert!((mcl_math::exp_single(x) / x.exp() - 1.0).abs() < 1.1e-8);
/// assert_eq!(mcl_math::exp_single(-708.5), 0.0);
/// ```
#[inline(always)]
pub fn exp_single(x: f64) -> f64 {
    let xc = if x > 709.79 { 709.79 } else { x };
    let xc = if xc < EXP_SINGLE_FLUSH {
        EXP_SINGLE_FLUSH
    } else {
        xc
    }; // NaN passes through both
    let kd = xc.mul_add(LOG2_E, ROUND_MAGIC);
    let k = kd - ROUND_MAGIC;
    // k·(−LN2_HI) is exact (at most 43 bits). No negated k: a NaN x reaches both operands with
    // the same bits, so the NaN that comes out does not depend on which one an FMA passes on.
    let r = k.mul_add(-LN2_HI, xc);
    let r = k.mul_add(-LN2_LO, r);
    let r2 = r * r;
    let p01 = 1.0 + r;
    let p23 = r.mul_add(E3, E2);
    let p45 = r.mul_add(E5, E4);
    let p67 = r.mul_add(E7, E6);
    let q0 = r2.mul_add(p23, p01);
    let q1 = r2.mul_add(p67, p45);
    let er = (r2 * r2).mul_add(q1, q0);
    // 2^(k−1) from k's integer bits in kd (k ≥ −1021 after the clamp: a normal power of two).
    let k1 = kd.to_bits().wrapping_sub(ROUND_MAGIC_BITS);
    let s = f64::from_bits(k1.wrapping_add(1022) << 52);
    let y = (er * s) * 2.0;
    if x < EXP_SINGLE_FLUSH { 0.0 } else { y }
}

/// `x[i] = exp(x[i])` in place: [`exp`] per element, the same bits, vectorised.
///
/// On a CPU with AVX-512F (the [`SimdLevel`] that [`dispatch`] picks) the last step, the scale
/// `eʳ · 2^⌊k/2⌉ · 2^(k−⌊k/2⌉)`, is one `vscalefpd` (`eʳ · 2ᵏ` rounded once) instead of
/// nine integer and floating-point instructions: the same value, because the first factor is
/// exact (`eʳ ∈ [0.7, 1.5]`, `|⌊k/2⌉| ≤ 539`), so the two-factor product rounds once too, to
/// the same nearest double, subnormal, zero or infinity included. Everything before it is the
/// same operations in the same order. The loop is 41 instead of 49 instructions per eight
/// elements (the resampler's, by `llvm-mca`); elsewhere the [`exp`] loop under [`dispatch`].
pub fn exp_in_place(x: &mut [f64]) {
    exp_in_place_at(SimdLevel::detect(), x);
}

/// [`exp_in_place`] at `level` (the tests compare the levels bit for bit); a level this CPU
/// does not support runs the baseline loop.
pub(crate) fn exp_in_place_at(level: SimdLevel, x: &mut [f64]) {
    #[cfg(target_arch = "x86_64")]
    if level == SimdLevel::Avx512 && level.is_supported() {
        // SAFETY: this CPU has AVX-512F (checked just above).
        unsafe { avx512::exp_in_place(x) };
        return;
    }
    // `#[inline(always)]`: compiled inside the level's `#[target_feature]` wrapper.
    let run = dispatch_at(
        level,
        #[inline(always)]
        || {
            for v in x.iter_mut() {
                *v = exp(*v);
            }
        },
    );
    if let Err(run) = run {
        run();
    }
}

/// [`exp`] on eight lanes in AVX-512F intrinsics, with `vscalefpd` for the scale
/// ([`exp_in_place`]).
#[cfg(target_arch = "x86_64")]
mod avx512 {
    use super::*;
    use core::arch::x86_64::*;

    /// `x[i] = exp(x[i])`.
    ///
    /// # Safety
    /// The CPU must have AVX-512F.
    #[target_feature(enable = "avx512f")]
    pub(super) unsafe fn exp_in_place(x: &mut [f64]) {
        let mut blocks = x.chunks_exact_mut(8);
        for b in &mut blocks {
            // SAFETY: `b` is eight f64 (unaligned loads and stores).
            unsafe {
                let v = _mm512_loadu_pd(b.as_ptr());
                _mm512_storeu_pd(b.as_mut_ptr(), exp8(v));
            }
        }
        for v in blocks.into_remainder() {
            *v = exp(*v);
        }
    }

    /// [`exp`] of eight lanes: each operation of the scalar function in the same order (the
    /// clamps as `min`/`max` with the constant first, which pass a NaN through as the scalar
    /// comparisons do), then `eʳ · 2ᵏ` by `vscalefpd`.
    #[target_feature(enable = "avx512f")]
    fn exp8(x: __m512d) -> __m512d {
        let c = _mm512_set1_pd;
        let fma = |a, b, c| _mm512_fmadd_pd(a, b, c);
        // `if x > 710 { 710 } else { x }`: vminpd returns its second operand unless the first
        // is smaller, so a NaN x passes; likewise for the lower clamp.
        let xc = _mm512_min_pd(c(710.0), x);
        let xc = _mm512_max_pd(c(-746.0), xc);
        let kd = _mm512_add_pd(_mm512_mul_pd(xc, c(LOG2_E)), c(ROUND_MAGIC));
        let k = _mm512_sub_pd(kd, c(ROUND_MAGIC));
        let hi = _mm512_sub_pd(xc, _mm512_mul_pd(k, c(LN2_HI)));
        let lo = _mm512_mul_pd(k, c(LN2_LO));
        let r = _mm512_sub_pd(hi, lo);
        let rlo = _mm512_sub_pd(_mm512_sub_pd(hi, r), lo);
        let r2 = _mm512_mul_pd(r, r);
        let r4 = _mm512_mul_pd(r2, r2);
        let p01 = fma(r, c(E3), c(E2));
        let p23 = fma(r, c(E5), c(E4));
        let p45 = fma(r, c(E7), c(E6));
        let p67 = fma(r, c(E9), c(E8));
        let p89 = fma(r, c(E11), c(E10));
        let pab = fma(r, c(E13), c(E12));
        let q0 = fma(r2, p23, p01);
        let q1 = fma(r2, p67, p45);
        let q2 = fma(r2, pab, p89);
        let p = fma(r4, fma(r4, q2, q1), q0);
        let s0 = _mm512_add_pd(c(1.0), r);
        let e0 = _mm512_add_pd(_mm512_add_pd(_mm512_sub_pd(c(1.0), s0), r), rlo);
        let er = _mm512_add_pd(s0, fma(r2, p, e0));
        _mm512_scalef_pd(er, k)
    }
}

/// `out[i] = exp(x[i])` ([`exp`] per element, vectorised through [`dispatch`]).
///
/// # Errors
/// [`MathError::LengthMismatch`] if `out` is not as long as `x`.
pub fn exp_slice(x: &[f64], out: &mut [f64]) -> Result<(), MathError> {
    check_len("out", x.len(), out.len())?;
    dispatch(
        #[inline(always)]
        || {
            for (xi, oi) in x.iter().zip(out.iter_mut()) {
                *oi = exp(*xi);
            }
        },
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `exp_in_place` at every level this CPU has (the AVX-512 kernel with `vscalefpd`, the
    /// AVX2 and baseline loops) against the scalar `exp`, bit for bit (NaN payloads included),
    /// on: every special value and the edges of the clamps, the overflow and the subnormal
    /// range; 300 000 random bit patterns (all of f64: NaNs, infinities, subnormals); 300 000
    /// uniforms on [−750, 712] (every k, the subnormal and overflow results); 300 000
    /// normalised log-weights in [−40, 0]; lengths that leave a remainder of 0 to 7 after the
    /// blocks of eight. A kernel whose scale differed (`er·2ᵏ` rounded twice, or one factor
    /// for a subnormal 2ᵏ) fails on the subnormal results, and a clamp that swapped its
    /// operands fails on NaN (it would give exp(710) or exp(−746)).
    #[test]
    fn exp_in_place_is_exp_bitwise_at_every_level() {
        let mut rng = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = move || {
            rng ^= rng << 13;
            rng ^= rng >> 7;
            rng ^= rng << 17;
            rng
        };
        let unit = |b: u64| (b >> 11) as f64 / (1u64 << 53) as f64;
        let mut x: Vec<f64> = vec![
            0.0,
            -0.0,
            1.0,
            -1.0,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            -f64::NAN,
            f64::from_bits(0x7ff0_0000_0000_0123),
            f64::from_bits(0xfff8_0000_dead_beef),
            f64::MIN_POSITIVE,
            f64::MAX,
            f64::MIN,
            709.782_712_893_384,
            709.782_712_893_385,
            709.8,
            710.0,
            710.1,
            711.0,
            -708.396_418_532_264,
            -708.4,
            -709.0,
            -720.0,
            -744.0,
            -745.133_219_101_941_2,
            -745.133_219_101_941_3,
            -745.2,
            -746.0,
            -746.1,
            -1e6,
            0.346_573_590_279_972_6,
            -0.346_573_590_279_972_6,
            1e-300,
            -1e-300,
        ];
        for _ in 0..300_000 {
            x.push(f64::from_bits(next()));
            x.push(-750.0 + 1462.0 * unit(next()));
            x.push(-40.0 * unit(next()));
        }
        let want: Vec<u64> = x.iter().map(|&v| exp(v).to_bits()).collect();
        let mut levels = vec![SimdLevel::Baseline];
        for level in [SimdLevel::Avx2, SimdLevel::Avx512] {
            if level.is_supported() {
                levels.push(level);
            } else {
                eprintln!("SKIPPED: exp_in_place at {level:?} (not supported by this CPU)");
            }
        }
        for level in levels {
            for cut in 0..8 {
                let mut got = x[..x.len() - cut].to_vec();
                exp_in_place_at(level, &mut got);
                for (i, g) in got.iter().enumerate() {
                    assert_eq!(g.to_bits(), want[i], "{level:?}: exp({:e})", x[i]);
                }
            }
        }
    }

    #[test]
    fn ln_normal_is_ln_on_normal_inputs() {
        // Bit patterns spread over every exponent of the positive normal f64 (a stride of
        // about 2^42 through the 2^63 patterns, offset so the mantissas vary), the ends of
        // Box–Muller's range (2^-53·(k + 1/2), k < 2^52) and seeded uniforms in (0, 1).
        let (lo, hi) = (f64::MIN_POSITIVE.to_bits(), f64::INFINITY.to_bits());
        let stride = (hi - lo) / 2_000_003;
        let mut bits = lo;
        while bits < hi {
            let x = f64::from_bits(bits);
            assert_eq!(ln_normal(x).to_bits(), ln(x).to_bits(), "{x:e}");
            bits += stride;
        }
        let mut w = 0x9E37_79B9_7F4A_7C15_u64;
        for _ in 0..1_000_000 {
            w = w
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let u = (f64::from_bits(0x3ff0_0000_0000_0000 | (w >> 12)) - 1.0) + 2f64.powi(-53);
            assert_eq!(ln_normal(u).to_bits(), ln(u).to_bits(), "{u:e}");
        }
        for x in [2f64.powi(-53), 0.5, 1.0 - f64::EPSILON / 2.0, 1.0, f64::MAX] {
            assert_eq!(ln_normal(x).to_bits(), ln(x).to_bits(), "{x:e}");
        }
    }

    #[test]
    fn ln_hand_values() {
        assert_eq!(ln(1.0), 0.0);
        assert_eq!(ln(core::f64::consts::E), 1.0);
        assert_eq!(ln(2.0), core::f64::consts::LN_2);
        assert_eq!(ln(0.0), f64::NEG_INFINITY);
        assert_eq!(ln(-0.0), f64::NEG_INFINITY);
        assert_eq!(ln(f64::INFINITY), f64::INFINITY);
        assert!(ln(-1.0).is_nan() && ln(f64::NEG_INFINITY).is_nan() && ln(f64::NAN).is_nan());
        // Smallest subnormal: ln(2^-1074) = -1074 ln 2 = -744.4400719213812.
        assert!((ln(f64::from_bits(1)) + 744.440_071_921_381_2).abs() < 1e-12);
    }

    #[test]
    fn exp_hand_values() {
        assert_eq!(exp(0.0), 1.0);
        assert_eq!(exp(-0.0), 1.0);
        assert_eq!(exp(1.0), core::f64::consts::E);
        assert_eq!(exp(710.0), f64::INFINITY);
        assert_eq!(exp(f64::INFINITY), f64::INFINITY);
        assert_eq!(exp(-746.0), 0.0);
        assert_eq!(exp(f64::NEG_INFINITY), 0.0);
        assert!(exp(f64::NAN).is_nan());
        // e^-745 = 4.94e-324 rounds to the smallest subnormal 2^-1074.
        assert_eq!(exp(-745.0), f64::from_bits(1));
    }

    #[test]
    fn taylor_coefficients_are_inverse_factorials() {
        let c = [E2, E3, E4, E5, E6, E7, E8, E9, E10, E11, E12, E13];
        let mut fact = 1.0f64;
        for (i, ci) in c.iter().enumerate() {
            fact *= (i + 2) as f64;
            // 1 ulp: the factorial is exact up to 13!, the quotient rounds once.
            assert!((ci * fact - 1.0).abs() <= f64::EPSILON, "1/{}!", i + 2);
        }
    }

    #[test]
    fn slices_check_lengths() {
        let mut o = [0.0; 3];
        assert!(ln_slice(&[1.0, 2.0], &mut o).is_err());
        assert!(exp_slice(&[1.0, 2.0], &mut o[..2]).is_ok());
        assert_eq!(o[0], core::f64::consts::E);
    }
}
