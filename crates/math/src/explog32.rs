//! Single-precision natural logarithm [`ln_f32`], branch-free (fdlibm `logf` with the reduction
//! done by integer bit operations, as the `f64` [`crate::ln`]).
//!
//! The polynomial is FreeBSD msun's `logf` (`e_logf.c`, derived from Sun's fdlibm), a degree-8
//! minimax in s² with |error| < 2⁻³⁴·²⁴; its coefficients are quoted with their `f32` bit
//! patterns.

// ln 2 in two pieces: LN2_HI = ln 2 truncated to 16 bits (15 significant: bit 16 is 0), so
// k·LN2_HI is exact for every |k| < 2⁸ (k ∈ [−149, 128] here); LN2_LO = the rest rounded to f32.
const LN2_HI: f32 = 0.693_145_75; // 0x3F317200
const LN2_LO: f32 = 1.428_606_8e-6; // 0x35BFBE8E

// FreeBSD logf: ln(1+f) = 2s + s·R(s²) with R(z) = LG1·z + LG2·z² + LG3·z³ + LG4·z⁴, s = f/(2+f).
const LG1: f32 = 0.666_666_6; // 0x3F2AAAAA
const LG2: f32 = 0.400_009_72; // 0x3ECCCE13
const LG3: f32 = 0.284_987_87; // 0x3E91E9EE
const LG4: f32 = 0.242_790_79; // 0x3E789E26

const TWO25: f32 = 33_554_432.0; // 2^25: scales subnormals to normals
const TWO23: f32 = 8_388_608.0; // 2^23: exponent field → f32 by the bit trick

/// Natural logarithm in single precision, branch-free; vectorises when called per element in a
/// loop (8 lanes with AVX2, 16 with AVX-512).
///
/// # Accuracy
/// Over all of `f32`, subnormals included: within **1 ulp** of `(x as f64).ln()` rounded to
/// `f32` (measured maximum over every positive `f32` in `tests/accuracy_f32.rs`; `NOTES.md`).
///
/// # Special values (as `f32::ln`)
/// `ln_f32(±0) = −inf`, `ln_f32(1) = +0`, `ln_f32(+inf) = +inf`, `ln_f32(x < 0) = NaN`,
/// `ln_f32(−inf) = NaN`, `ln_f32(NaN) = NaN`.
///
/// # Algorithm
/// x = 2ᵏ·m with m ∈ [√2/2, √2) from the exponent bits (subnormals pre-scaled by 2²⁵);
/// f = m − 1, s = f/(2+f), ln m = f − f²/2 + s(f²/2 + R(s²)) with FreeBSD's `logf` minimax R;
/// k·ln 2 added in two pieces (k·LN2_HI exact), in fdlibm's order
/// `k·LN2_HI − ((f²/2 − (s(f²/2 + R) + k·LN2_LO)) − f)`. Plain IEEE `f32` arithmetic, R's two
/// halves each with one fused multiply-add (`mul_add`, correctly rounded on every level), no
/// libm: the same bits at every [`crate::SimdLevel`].
///
/// # Example
/// ```
/// use mcl_math::ln_f32;
/// assert_eq!(ln_f32(1.0), 0.0);
/// assert_eq!(ln_f32(0.0), f32::NEG_INFINITY);
/// assert!(ln_f32(-1.0).is_nan());
/// let v = ln_f32(10.0);
/// assert!((v - 10f32.ln()).abs() <= f32::EPSILON * v);
/// ```
#[inline(always)]
pub fn ln_f32(x: f32) -> f32 {
    let sub = x < f32::MIN_POSITIVE;
    let xs = if sub { x * TWO25 } else { x };
    let kbias = if sub { -25.0 } else { 0.0 };
    let v = ln_f32_core(xs, kbias);
    let v = if x == f32::INFINITY { x } else { v };
    let v = if x == 0.0 { f32::NEG_INFINITY } else { v };
    // False for negatives and NaN.
    if x >= 0.0 { v } else { f32::NAN }
}

/// [`ln_f32`] of a positive normal finite `x` (`f32::MIN_POSITIVE ≤ x < ∞`): the same bits
/// there, without the selects for subnormals, zero, infinity and negatives. Box–Muller's
/// uniforms lie in [2⁻³³, 1], so its radius takes this (about 16 of the 129 vector
/// instructions per 16 pairs were those selects).
#[inline(always)]
pub(crate) fn ln_f32_normal(x: f32) -> f32 {
    debug_assert!(
        (f32::MIN_POSITIVE..f32::INFINITY).contains(&x),
        "ln_f32_normal({x})"
    );
    ln_f32_core(x, 0.0)
}

/// The reduction and polynomial of [`ln_f32`] for a normal `xs`, `kbias` added to its exponent.
#[inline(always)]
fn ln_f32_core(xs: f32, kbias: f32) -> f32 {
    let bits = xs.to_bits();
    // Move the exponent boundary from 1 to √2/2: add 0x3f800000 − 0x3f3504f3 (fdlibm).
    let hx = bits.wrapping_add(0x3f80_0000 - 0x3f35_04f3);
    let kraw = (hx >> 23) & 0xff;
    // The biased exponent as f32 by the 2²³ trick (exact), unbiased.
    let k = (f32::from_bits(0x4B00_0000 | kraw) - (TWO23 + 127.0)) + kbias;
    let m = f32::from_bits((hx & 0x007f_ffff) + 0x3f35_04f3);
    let f = m - 1.0;
    let hfsq = 0.5 * f * f;
    let s = f / (2.0 + f);
    let z = s * s;
    let w = z * z;
    let t1 = w * w.mul_add(LG4, LG2);
    let t2 = z * w.mul_add(LG3, LG1);
    let r = t2 + t1;
    k * LN2_HI - ((hfsq - (s * (hfsq + r) + k * LN2_LO)) - f)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ln_f32_normal_is_ln_f32_on_normal_inputs() {
        // Every 61st positive normal f32 (35 million values, every exponent and a spread of
        // mantissas), and the ends of Box–Muller's range.
        let mut bits = f32::MIN_POSITIVE.to_bits();
        while bits < f32::INFINITY.to_bits() {
            let x = f32::from_bits(bits);
            assert_eq!(ln_f32_normal(x).to_bits(), ln_f32(x).to_bits(), "{x:e}");
            bits += 61;
        }
        for x in [2f32.powi(-33), 0.5, 1.0 - f32::EPSILON / 2.0, 1.0, f32::MAX] {
            assert_eq!(ln_f32_normal(x).to_bits(), ln_f32(x).to_bits(), "{x:e}");
        }
    }

    #[test]
    fn constants_are_what_they_say() {
        let ln2 = core::f64::consts::LN_2;
        // LN2_HI has at most 16 significant bits (the low 8 mantissa bits are 0), so k·LN2_HI
        // fits 24 bits for |k| < 2^8.
        assert_eq!(LN2_HI.to_bits() & 0xff, 0);
        assert!((f64::from(LN2_HI) + f64::from(LN2_LO) - ln2).abs() < 1e-13);
        assert_eq!(TWO25, 2f32.powi(25));
        assert_eq!(TWO23, 2f32.powi(23));
        // The decimal literals are the quoted bit patterns.
        let bits = [LN2_HI, LN2_LO, LG1, LG2, LG3, LG4].map(f32::to_bits);
        assert_eq!(
            bits,
            [
                0x3F31_7200,
                0x35BF_BE8E,
                0x3F2A_AAAA,
                0x3ECC_CE13,
                0x3E91_E9EE,
                0x3E78_9E26
            ]
        );
    }

    #[test]
    fn ln_f32_hand_values() {
        assert_eq!(ln_f32(1.0), 0.0);
        assert_eq!(ln_f32(2.0), core::f32::consts::LN_2);
        assert_eq!(ln_f32(core::f32::consts::E), 1.0);
        assert_eq!(ln_f32(0.0), f32::NEG_INFINITY);
        assert_eq!(ln_f32(-0.0), f32::NEG_INFINITY);
        assert_eq!(ln_f32(f32::INFINITY), f32::INFINITY);
        assert!(ln_f32(-1.0).is_nan() && ln_f32(f32::NEG_INFINITY).is_nan());
        assert!(ln_f32(f32::NAN).is_nan());
        // Smallest subnormal: ln(2^-149) = -149 ln 2 = -103.27893.
        assert_eq!(
            ln_f32(f32::from_bits(1)),
            (-149.0 * core::f64::consts::LN_2) as f32
        );
        assert_eq!(ln_f32(f32::MAX), (f64::from(f32::MAX)).ln() as f32);
    }
}
