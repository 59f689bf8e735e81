//! Single-precision `atan2` with the octant reduction of the `f64` [`crate::atan2`]; branch-free.
//!
//! For the opt-in single-precision mode of the likelihood's hot loop: twice the lanes per vector
//! register of the `f64` version. The polynomial is Cephes' `atanf` (public domain, S. L.
//! Moshier); its coefficients are quoted with their `f32` bit patterns.

use crate::{MathError, check_len, dispatch};

// Cephes atanf on |t| ≤ tan(π/8): atan(t) = t + t·z·(((P3·z + P2)·z + P1)·z + P0), z = t².
const P3: f32 = 0.080_537_446; // 0x3DA4F0D1
const P2: f32 = -0.138_776_85; // 0xBE0E1B85
const P1: f32 = 0.199_777_11; // 0x3E4C925F
const P0: f32 = -0.333_329_5; // 0xBEAAAA2A

// Base angles as hi + lo pairs: hi = the angle rounded to f32, lo = the rest rounded to f32.
const PI_HI: f32 = core::f32::consts::PI; // 0x40490FDB
const PI_LO: f32 = -8.742_278e-8; // 0xB3BBBD2E
const PI3_4_HI: f32 = 2.356_194_5; // 0x4016CBE4
const PI3_4_LO: f32 = -5.962_440_3e-9; // 0xB1CCDE2E
const PI_2_HI: f32 = core::f32::consts::FRAC_PI_2; // 0x3FC90FDB
const PI_2_LO: f32 = -4.371_139e-8; // 0xB33BBD2E
const PI_4_HI: f32 = core::f32::consts::FRAC_PI_4; // 0x3F490FDB
const PI_4_LO: f32 = -2.185_569_4e-8; // 0xB2BBBD2E
const TAN_PI_8: f32 = 0.414_213_57; // √2 − 1, 0x3ED413CD
const TAN_3PI_8: f32 = 2.414_213_7; // √2 + 1, 0x401A827A

// Scaling: inputs above 2¹²⁰ by 2⁻⁸ (so b + a cannot overflow), pairs below 2⁻¹⁰⁰ by 2⁶⁴ (so
// the octant tests a·tan(π/8), a·tan(3π/8) are not rounded to subnormal precision). Both exact.
const BIG: f32 = f32::from_bits(0x7B80_0000); // 2^120
const TINY: f32 = f32::from_bits(0x0D80_0000); // 2^-100
const SCALE_DOWN: f32 = 0.003_906_25; // 2^-8
const SCALE_UP: f32 = f32::from_bits(0x5F80_0000); // 2^64

/// `atan2(y, x)` in single precision, in [−π, π] (−π only for y = −0, x < 0, as `f32::atan2`),
/// branch-free; vectorises when called per element in a loop (8 lanes with AVX2, 16 with
/// AVX-512): 1.8–2.2 ns per element in [`atan2_f32_slice`] against 3.7–3.9 ns for the `f64`
/// [`crate::atan2_slice`] and 19–24 ns for `f32::atan2` (`NOTES.md`).
///
/// # Accuracy
/// Over all of `f32 × f32`, subnormals included: within **2 ulp** (of the `f32` result) of
/// `(y as f64).atan2(x as f64)` rounded to `f32`, and within 2.48 ulp of the exact value
/// (measured maxima over 2.7e7 inputs: random bit patterns, subnormal and huge pairs, circles
/// of every radius, ulp-by-ulp sweeps around the octant boundaries and the axes; `NOTES.md`,
/// `tests/accuracy_f32.rs`). Absolute error: measured 1.9e-7 rad at most, 1.73e-7 rad for
/// |x|, |y| ≤ 1e6 (asserted ≤ 3e-7 there). The worst case is the π/4 sector near
/// t = −tan(π/8), as for the `f64` version.
///
/// # Special values (as C99 / `f32::atan2`, the same list as [`crate::atan2`])
/// `atan2_f32(±0, +0) = ±0`, `atan2_f32(±0, −0) = ±π`, `atan2_f32(±0, x<0) = ±π`,
/// `atan2_f32(y≠0, ±0) = ±π/2`, `atan2_f32(±y, +inf) = ±0`, `atan2_f32(±y, −inf) = ±π`,
/// `atan2_f32(±inf, x finite) = ±π/2`, `atan2_f32(±inf, +inf) = ±π/4`,
/// `atan2_f32(±inf, −inf) = ±3π/4`; NaN in either argument gives NaN. π, π/2, π/4, 3π/4 here
/// are the `f32` nearest to them (`core::f32::consts::PI` etc.).
///
/// # Algorithm
/// As [`crate::atan2`]: with a = |x|, b = |y|, one division gives t ∈ [−(√2−1), √2−1] and a
/// base angle: b ≤ a·tan(π/8): t = b/a, base 0; b > a·tan(3π/8): t = −a/b, base π/2; else
/// t = (b−a)/(b+a), base π/4. atan t by Cephes' `atanf` odd polynomial of degree 9; the base
/// (or π − base when x < 0, with the polynomial negated) is a hi + lo pair of `f32` added as
/// hi + (p + lo), so only the last addition rounds at the result's scale; the sign of y is
/// copied onto the result. Inputs above 2¹²⁰ are scaled by 2⁻⁸ first so b + a cannot
/// overflow, and pairs with both below 2⁻¹⁰⁰ by 2⁶⁴ so the octant tests keep full precision
/// (both scalings exact). Plain IEEE `+ − × ÷`, comparisons as selects: no FMA, no libm, the
/// same bits at every [`crate::SimdLevel`].
///
/// # Example
/// ```
/// use mcl_math::atan2_f32;
/// use core::f32::consts::{FRAC_PI_2, PI};
///
/// assert_eq!(atan2_f32(1.0, 0.0), FRAC_PI_2);
/// assert_eq!(atan2_f32(-0.0, -1.0), -PI);
/// let a = atan2_f32(1.0, -3.0);
/// assert!((a - 1f32.atan2(-3.0)).abs() <= 2.0 * f32::EPSILON * a.abs());
/// ```
#[inline(always)]
pub fn atan2_f32(y: f32, x: f32) -> f32 {
    let mut a = x.abs();
    let mut b = y.abs();
    let both_zero = (a == 0.0) & (b == 0.0);
    let both_inf = (a == f32::INFINITY) & (b == f32::INFINITY);
    // atan2(0, 0) behaves as atan2(0, 1); atan2(inf, inf) as atan2(1, 1).
    a = if both_zero | both_inf { 1.0 } else { a };
    b = if both_inf { 1.0 } else { b };
    let m = a.max(b);
    let scale = if m > BIG {
        SCALE_DOWN
    } else if m < TINY {
        SCALE_UP
    } else {
        1.0
    };
    a *= scale;
    b *= scale;

    let low = b <= a * TAN_PI_8;
    let high = b > a * TAN_3PI_8;
    let num = if low {
        b
    } else if high {
        -a
    } else {
        b - a
    };
    let den = if low {
        a
    } else if high {
        b
    } else {
        b + a
    };
    let t = num / den;
    let z = t * t;
    let p = (((P3 * z + P2) * z + P1) * z + P0) * z * t + t; // atan(t)

    let neg_x = x.is_sign_negative();
    // x ≥ 0: base + p; x < 0: (π − base) − p.
    let (bh, bl) = if low {
        if neg_x { (PI_HI, PI_LO) } else { (0.0, 0.0) }
    } else if high {
        (PI_2_HI, PI_2_LO)
    } else if neg_x {
        (PI3_4_HI, PI3_4_LO)
    } else {
        (PI_4_HI, PI_4_LO)
    };
    let ps = if neg_x { -p } else { p };
    let mag = bh + (ps + bl);
    mag.copysign(y)
}

/// `out[i] = atan2_f32(y[i], x[i])` ([`atan2_f32`] per element, vectorised through
/// [`dispatch`]); bit-identical to calling [`atan2_f32`] per element.
///
/// # Errors
/// [`MathError::LengthMismatch`] if `x` or `out` is not as long as `y`.
///
/// # Example
/// ```
/// let (y, x) = ([1.0f32, 0.0, -2.0], [1.0f32, -1.0, 0.0]);
/// let mut out = [0.0f32; 3];
/// mcl_math::atan2_f32_slice(&y, &x, &mut out)?;
/// assert_eq!(out, [mcl_math::atan2_f32(1.0, 1.0), core::f32::consts::PI, -core::f32::consts::FRAC_PI_2]);
/// # Ok::<(), mcl_math::MathError>(())
/// ```
pub fn atan2_f32_slice(y: &[f32], x: &[f32], out: &mut [f32]) -> Result<(), MathError> {
    check_len("x", y.len(), x.len())?;
    check_len("out", y.len(), out.len())?;
    dispatch(
        #[inline(always)]
        || {
            for ((yi, xi), oi) in y.iter().zip(x).zip(out.iter_mut()) {
                *oi = atan2_f32(*yi, *xi);
            }
        },
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f32::consts::{FRAC_PI_2, FRAC_PI_4, PI};

    #[test]
    fn constants_are_what_they_say() {
        assert_eq!(BIG, 2f32.powi(120));
        assert_eq!(TINY, 2f32.powi(-100));
        assert_eq!(SCALE_DOWN, 2f32.powi(-8));
        assert_eq!(SCALE_UP, 2f32.powi(64));
        // hi + lo equals the f64 angle to ~2^-48 relative (lo is itself rounded).
        for (hi, lo, v) in [
            (PI_HI, PI_LO, core::f64::consts::PI),
            (PI3_4_HI, PI3_4_LO, 0.75 * core::f64::consts::PI),
            (PI_2_HI, PI_2_LO, core::f64::consts::FRAC_PI_2),
            (PI_4_HI, PI_4_LO, core::f64::consts::FRAC_PI_4),
        ] {
            assert!((f64::from(hi) + f64::from(lo) - v).abs() < 1e-14 * v, "{v}");
            assert_eq!(hi, v as f32);
        }
        assert_eq!(TAN_PI_8, (2f64.sqrt() - 1.0) as f32);
        assert_eq!(TAN_3PI_8, (2f64.sqrt() + 1.0) as f32);
    }

    #[test]
    fn atan2_f32_hand_values() {
        assert_eq!(atan2_f32(1.0, 1.0), FRAC_PI_4);
        assert_eq!(atan2_f32(1.0, 0.0), FRAC_PI_2);
        assert_eq!(atan2_f32(0.0, -1.0), PI);
        assert_eq!(atan2_f32(-0.0, -1.0), -PI);
        assert_eq!(atan2_f32(1.0, -1.0), 0.75 * PI);
        assert!((atan2_f32(1.0, 3f32.sqrt()) - PI / 6.0).abs() < 2e-7);
        assert_eq!(atan2_f32(f32::MAX, f32::MAX), FRAC_PI_4);
        let tiny = f32::from_bits(1);
        assert_eq!(atan2_f32(tiny, tiny), FRAC_PI_4);
        assert_eq!(atan2_f32(-tiny, -tiny), -0.75 * PI);
    }

    #[test]
    fn slice_checks_lengths() {
        let x = [1.0f32, 2.0];
        let mut out = [0.0f32; 2];
        assert_eq!(
            atan2_f32_slice(&x, &x[..1], &mut out).unwrap_err(),
            MathError::LengthMismatch {
                what: "x",
                expected: 2,
                actual: 1
            }
        );
        assert!(atan2_f32_slice(&x, &x, &mut out[..1]).is_err());
        atan2_f32_slice(&x, &x, &mut out).unwrap();
        assert_eq!(out, [FRAC_PI_4; 2]);
    }
}
