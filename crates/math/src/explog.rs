//! `exp` and `ln` (natural logarithm), branch-free.
//!
//! `ln` is fdlibm's `__ieee754_log` with the reduction done by integer bit operations instead of
//! branches; `exp` is a Cody–Waite reduction to |r| ≤ ln2/2 with a degree-13 Taylor polynomial
//! (truncation error < 4e-18 relative) and a two-factor power-of-two scale so subnormal results
//! round once.

use crate::{MathError, ROUND_MAGIC, ROUND_MAGIC_BITS, check_len, dispatch};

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
