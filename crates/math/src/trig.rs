//! `sin_cos` with Cody–Waite range reduction and `atan2` with an octant reduction; branch-free.
//!
//! The polynomial kernels are fdlibm's (`__kernel_sin`, `__kernel_cos`, `atan`), whose minimax
//! coefficients are quoted with their hex bit patterns; the reductions are rewritten here without
//! branches so that the lane functions vectorise.

use crate::{MathError, ROUND_MAGIC, check_len, dispatch};

/// The largest |x| for which [`sin_cos`] reduces its argument itself: 2²⁰.
///
/// Below it the quadrant count n = round(x · 2/π) is < 2²⁰, so n times each 33-bit piece of π/2
/// is exact and the reduced argument carries ≥ 100 correct bits. [`sin_cos`] returns NaN for
/// finite |x| above it; [`sin_cos_slice`] falls back to `f64::sin_cos` for those elements.
pub const SIN_COS_MAX: f64 = 1_048_576.0;

const FRAC_2_PI: f64 = core::f64::consts::FRAC_2_PI; // 0x3FE45F30_6DC9C883
// π/2 in four pieces (fdlibm __rem_pio2): the first three have 33 significant bits.
const PIO2_1: f64 = 1.570_796_326_734_125_6; // 0x3FF921FB_54400000
const PIO2_2: f64 = 6.077_100_506_303_966e-11; // 0x3DD0B461_1A600000
const PIO2_3: f64 = 2.022_266_248_711_166_5e-21; // 0x3BA3198A_2E000000
const PIO2_3T: f64 = 8.478_427_660_368_9e-32; // 0x397B839A_252049C1

// fdlibm __kernel_sin on [-π/4, π/4].
const S1: f64 = -1.666_666_666_666_663_2e-1; // 0xBFC55555_55555549
const S2: f64 = 8.333_333_333_322_49e-3; // 0x3F811111_1110F8A6
const S3: f64 = -1.984_126_982_985_795e-4; // 0xBF2A01A0_19C161D5
const S4: f64 = 2.755_731_370_707_007e-6; // 0x3EC71DE3_57B1FE7D
const S5: f64 = -2.505_076_025_340_686_3e-8; // 0xBE5AE5E6_8A2B9CEB
const S6: f64 = 1.589_690_995_211_55e-10; // 0x3DE5D93A_5ACFD57C
// fdlibm __kernel_cos on [-π/4, π/4].
const C1: f64 = 4.166_666_666_666_66e-2; // 0x3FA55555_5555554C
const C2: f64 = -1.388_888_888_887_411e-3; // 0xBF56C16C_16C15177
const C3: f64 = 2.480_158_728_947_673e-5; // 0x3EFA01A0_19CB1590
const C4: f64 = -2.755_731_435_139_066_3e-7; // 0xBE927E4F_809C52AD
const C5: f64 = 2.087_572_321_298_175e-9; // 0x3E21EE9E_BDB4B1C4
const C6: f64 = -1.135_964_755_778_819_5e-11; // 0xBDA8FAE9_BE8838D4

/// Error-free sum: `a + b = s + e` exactly (Knuth's TwoSum, no magnitude precondition).
#[inline(always)]
fn two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    let bb = s - a;
    let e = (a - (s - bb)) + (b - bb);
    (s, e)
}

/// The polynomial `c[0] + w·(c[1] + w·(…))` in fused Horner steps.
#[inline(always)]
fn horner(w: f64, c: &[f64]) -> f64 {
    let (last, rest) = c.split_last().expect("a non-empty polynomial");
    rest.iter().rev().fold(*last, |u, &ci| u.mul_add(w, ci))
}

/// sin(x + y) for |x + y| ≤ π/4 (+ a hair), y a tail below ulp(x).
#[inline(always)]
fn kernel_sin(x: f64, y: f64) -> f64 {
    let z = x * x;
    let w = z * z;
    let r = (z * w).mul_add(z.mul_add(S6, S5), z.mul_add(z.mul_add(S4, S3), S2));
    let v = z * x;
    x - ((z * (0.5 * y - v * r) - y) - v * S1)
}

/// cos(x + y) for |x + y| ≤ π/4 (+ a hair), y a tail below ulp(x).
#[inline(always)]
fn kernel_cos(x: f64, y: f64) -> f64 {
    let z = x * x;
    let w = z * z;
    let r = (w * w).mul_add(
        z.mul_add(z.mul_add(C6, C5), C4),
        z * z.mul_add(z.mul_add(C3, C2), C1),
    );
    let hz = 0.5 * z;
    let w = 1.0 - hz;
    w + (((1.0 - w) - hz) + (z * r - x * y))
}

/// Maps kernel values (sin r, cos r) to (sin x, cos x) for x = r + q·π/2.
#[inline(always)]
fn quadrant(ks: f64, kc: f64, q: u64) -> (f64, f64) {
    let swap = q & 1 != 0;
    let s = if swap { kc } else { ks };
    let c = if swap { ks } else { kc };
    // sin flips sign in quadrants 2, 3; cos in quadrants 1, 2.
    let s_sign = (q & 2) << 62;
    let c_sign = (q.wrapping_add(1) & 2) << 62;
    (
        f64::from_bits(s.to_bits() ^ s_sign),
        f64::from_bits(c.to_bits() ^ c_sign),
    )
}

/// `(sin x, cos x)`, branch-free; vectorises when called per element in a loop.
///
/// # Accuracy
/// For |x| ≤ [`SIN_COS_MAX`] (2²⁰): within 1 ulp of `f64::sin_cos` (measured maximum in
/// `NOTES.md`; tests in `tests/accuracy.rs`), including the arguments closest to multiples of
/// π/2, where the result is tiny and the reduction needs ~120 bits of π.
///
/// # Special values
/// `sin_cos(±0) = (±0, 1)`; subnormal x gives (x, 1); `±inf`, NaN and finite |x| > 2²⁰ give
/// `(NaN, NaN)` (use [`sin_cos_slice`] for full-range arguments).
///
/// # Algorithm
/// n = round(x · 2/π) with the 1.5·2⁵² trick; r = x − n·π/2 with π/2 split into 33+33+33+53 bits
/// (each n·piece exact) accumulated as a double-double (TwoSum); fdlibm's degree-13/14
/// polynomial kernels on r ∈ [−π/4, π/4]; the quadrant n mod 4 selects and negates by bit ops.
#[inline(always)]
pub fn sin_cos(x: f64) -> (f64, f64) {
    let kd = x * FRAC_2_PI + ROUND_MAGIC;
    let q = kd.to_bits();
    let n = kd - ROUND_MAGIC;
    let r1 = x - n * PIO2_1; // exact: n·PIO2_1 exact, Sterbenz
    let (s, e) = two_sum(r1, -(n * PIO2_2));
    let lo = (e - n * PIO2_3) - n * PIO2_3T;
    let (y0, y1) = two_sum(s, lo);
    let (sn, cs) = quadrant(kernel_sin(y0, y1), kernel_cos(y0, y1), q);
    let sn = if x == 0.0 { x } else { sn }; // keeps sin(−0) = −0 (TwoSum loses the sign)
    // False for NaN too, which keeps NaN → NaN.
    let ok = x.abs() <= SIN_COS_MAX;
    (
        if ok { sn } else { f64::NAN },
        if ok { cs } else { f64::NAN },
    )
}

/// `(sin 2πt, cos 2πt)` for a phase `t` in turns, branch-free.
///
/// The reduction is exact (t − round(t), then 4t − round(4t): no π involved), so the error is
/// that of the kernels plus one rounding of the reduced angle (measured in `NOTES.md`). Domain
/// |t| < 2⁵⁰; NaN outside it and for non-finite t. This is the angle step of [`crate::box_muller`].
#[inline(always)]
pub fn sin_cos_turns(t: f64) -> (f64, f64) {
    let tr = t - ((t + ROUND_MAGIC) - ROUND_MAGIC); // exact, in [-0.5, 0.5]
    let (s, c) = sin_cos_turns_half(tr);
    let ok = t.abs() < 1_125_899_906_842_624.0; // 2^50; false for NaN
    (if ok { s } else { f64::NAN }, if ok { c } else { f64::NAN })
}

/// [`sin_cos_turns`] of `t ∈ [−½, ½]`: the same bits there (t − round(t) = t), without the
/// first reduction and the range check (Box–Muller reduces its angle in (0, 1) itself and
/// needs no check). Other arguments (what the reduction leaves of an argument out of the
/// public domain) give values without meaning, which [`sin_cos_turns`] replaces by NaN.
#[inline(always)]
pub(crate) fn sin_cos_turns_half(tr: f64) -> (f64, f64) {
    let t4 = tr * 4.0; // exact
    let kd = t4 + ROUND_MAGIC;
    let q = kd.to_bits(); // low bits: round(4·tr) in two's complement
    let f = t4 - (kd - ROUND_MAGIC); // exact, in [-0.5, 0.5]
    let a = f * core::f64::consts::FRAC_PI_2;
    quadrant(kernel_sin(a, 0.0), kernel_cos(a, 0.0), q)
}

/// `(sin x, cos x)` for every element, over the whole `f64` range.
///
/// Runs [`sin_cos`] (vectorised, through [`dispatch`]) and recomputes with `f64::sin_cos` the rare elements with
/// finite |x| > [`SIN_COS_MAX`], so the accuracy statement of [`sin_cos`] holds for |x| ≤ 2²⁰
/// and std's accuracy beyond. Deterministic per build target.
///
/// # Errors
/// [`MathError::LengthMismatch`] if `sin` or `cos` is not as long as `x`.
pub fn sin_cos_slice(x: &[f64], sin: &mut [f64], cos: &mut [f64]) -> Result<(), MathError> {
    check_len("sin", x.len(), sin.len())?;
    check_len("cos", x.len(), cos.len())?;
    dispatch(
        #[inline(always)]
        || sin_cos_slice_kernel(x, sin, cos),
    );
    Ok(())
}

#[inline(always)]
fn sin_cos_slice_kernel(x: &[f64], sin: &mut [f64], cos: &mut [f64]) {
    const CHUNK: usize = 256;
    for ((xc, sc), cc) in x
        .chunks(CHUNK)
        .zip(sin.chunks_mut(CHUNK))
        .zip(cos.chunks_mut(CHUNK))
    {
        for ((xi, si), ci) in xc.iter().zip(sc.iter_mut()).zip(cc.iter_mut()) {
            (*si, *ci) = sin_cos(*xi);
        }
        let any_big = xc
            .iter()
            .fold(false, |acc, v| acc | (v.abs() > SIN_COS_MAX));
        if any_big {
            for ((xi, si), ci) in xc.iter().zip(sc.iter_mut()).zip(cc.iter_mut()) {
                if xi.abs() > SIN_COS_MAX && xi.is_finite() {
                    (*si, *ci) = xi.sin_cos();
                }
            }
        }
    }
}

/// `a − τ·round(a/τ)` with τ = 2π rounded to `f64`, branch-free in two fused steps, for
/// |a| < 2⁵¹ (the nearest integer n by the 1.5·2⁵² trick, the product `τ·n` fused into the
/// subtraction): in [−π, π] up to one rounding.
///
/// The cheap reduction of the hot loops (the motion kernels' headings, the likelihood's
/// bearing residual and single-precision headings): no division and no endpoint handling, so
/// `±π` may come out as `∓π` and a result may lie an ulp beyond ±π; and as an angle it is off
/// the exact reduction by n·(2π − τ), about n·2.4e-16 rad. Use [`wrap_angle`] for the (−π, π]
/// convention. Angles well inside (−π, π) come back unchanged (n = 0). Correctly rounded
/// operations only: the same bits at every [`crate::SimdLevel`].
///
/// Outside |a| < 2⁵¹ there is no check (a hot-loop function): the result is not NaN but may
/// lie outside [−π, π] (`reduce_angle(3.83e15)` is −3.21), and non-finite input gives NaN.
///
/// # Example
/// ```
/// let r = mcl_math::reduce_angle(7.0);
/// assert!((r - (7.0 - std::f64::consts::TAU)).abs() < 1e-15);
/// assert_eq!(mcl_math::reduce_angle(0.5), 0.5);
/// ```
#[inline(always)]
pub fn reduce_angle(a: f64) -> f64 {
    use core::f64::consts::TAU;
    let n = a.mul_add(1.0 / TAU, ROUND_MAGIC) - ROUND_MAGIC;
    (-n).mul_add(TAU, a)
}

/// The exclusive bound of [`wrap_angle`]'s domain, 2⁵⁴: below it the rounding of its formula
/// stays within the one ±2π correction.
const WRAP_ANGLE_MAX: f64 = 18_014_398_509_481_984.0;

/// An angle wrapped to (−π, π], branch-free: bit-identical to `mcl_geometry::wrap_angle` for
/// |a| < 2⁵⁴.
///
/// Same formula as geometry's (a − 2π·⌊(a + π)/2π⌋, then one ±2π correction), with `floor`
/// done by the 2⁵² rounding trick plus a compare so that it vectorises on SSE2; angles already
/// in (−π, π] are returned unchanged. Tested bit for bit against geometry's version in
/// `tests/accuracy.rs`.
///
/// # Domain
/// |a| < 2⁵⁴ (1.8e16 rad); non-finite input and finite |a| ≥ 2⁵⁴ give NaN. Beyond 2⁵⁴ the
/// rounding of `2π·⌊…⌋` (up to ulp(a)/2) and of the quotient can exceed the one ±2π
/// correction, and the formula leaves (−π, π] (a = 1.37e17 gave −9.72). Geometry's version
/// reduces such angles exactly, through `sin` and `cos`, instead.
#[inline(always)]
pub fn wrap_angle(a: f64) -> f64 {
    use core::f64::consts::{PI, TAU};
    let v = (a + PI) / TAU;
    const TWO52: f64 = 4_503_599_627_370_496.0;
    // Round |v| to an integer with 2^52 (valid for |v| < 2^52; above it v is integral anyway).
    let rn = ((v.abs() + TWO52) - TWO52).copysign(v);
    let rn = if v.abs() < TWO52 { rn } else { v };
    let fl = if rn > v { rn - 1.0 } else { rn };
    let r = a - TAU * fl;
    let r = if r <= -PI { r + TAU } else { r };
    let r = if r > PI { r - TAU } else { r };
    // False for ±inf and NaN too.
    let r = if a.abs() < WRAP_ANGLE_MAX {
        r
    } else {
        f64::NAN
    };
    if a > -PI && a <= PI { a } else { r }
}

// fdlibm atan on |t| ≤ 7/16: atan(t) = t − t·(Σ AT[i] t^(2i+2)).
const AT: [f64; 11] = [
    3.333_333_333_333_293e-1,    // 0x3FD55555_5555550D
    -1.999_999_999_987_648_3e-1, // 0xBFC99999_9998EBC4
    1.428_571_427_250_346_6e-1,  // 0x3FC24924_920083FF
    -1.111_111_040_546_235_6e-1, // 0xBFBC71C6_FE231671
    9.090_887_133_436_507e-2,    // 0x3FB745CD_C54C206E
    -7.691_876_205_044_83e-2,    // 0xBFB3B0F2_AF749A6D
    6.661_073_137_387_531e-2,    // 0x3FB10D66_A0D03D51
    -5.833_570_133_790_573_5e-2, // 0xBFADDE2D_52DEFD9A
    4.976_877_994_615_932_4e-2,  // 0x3FA97B4B_24760DEB
    -3.653_157_274_421_691_6e-2, // 0xBFA2B444_2C6A6C2F
    1.628_582_011_536_578_2e-2,  // 0x3F90AD3A_E322DA11
];
const PI_HI: f64 = core::f64::consts::PI; // 0x400921FB_54442D18
const PI_LO: f64 = 1.224_646_799_147_353_2e-16; // 0x3CA1A626_33145C07
const PI3_4_HI: f64 = 2.356_194_490_192_345; // 0x4002D97C_7F3321D2
const PI3_4_LO: f64 = 9.184_850_993_605_148e-17; // 0x3C9A7939_4C9E8A0A
const PI_2_HI: f64 = core::f64::consts::FRAC_PI_2; // 0x3FF921FB_54442D18
const PI_2_LO: f64 = 6.123_233_995_736_766e-17; // 0x3C91A626_33145C07
const PI_4_HI: f64 = core::f64::consts::FRAC_PI_4; // 0x3FE921FB_54442D18
const PI_4_LO: f64 = 3.061_616_997_868_383e-17; // 0x3C81A626_33145C07
const TAN_PI_8: f64 = 0.414_213_562_373_095_03; // √2 − 1
const TAN_3PI_8: f64 = 2.414_213_562_373_095; // √2 + 1

/// `atan2(y, x)` in (−π, π], branch-free; vectorises when called per element in a loop.
///
/// # Accuracy
/// Over all of `f64 × f64`: within 2 ulp of `f64::atan2` (measured maximum in `NOTES.md`;
/// tests in `tests/accuracy.rs`).
///
/// # Special values (as C99 / `f64::atan2`)
/// `atan2(±0, +0) = ±0`, `atan2(±0, −0) = ±π`, `atan2(±0, x<0) = ±π`, `atan2(y≠0, ±0) = ±π/2`,
/// `atan2(±y, +inf) = ±0`, `atan2(±y, −inf) = ±π`, `atan2(±inf, x finite) = ±π/2`,
/// `atan2(±inf, +inf) = ±π/4`, `atan2(±inf, −inf) = ±3π/4`; NaN in either argument gives NaN.
///
/// # Algorithm
/// With a = |x|, b = |y|, one division gives t ∈ [−(√2−1), √2−1] and a base angle:
/// b ≤ a·tan(π/8): t = b/a, base 0; b ≥ a·tan(3π/8): t = −a/b, base π/2; else
/// t = (b−a)/(b+a), base π/4. atan t by fdlibm's degree-23 odd minimax polynomial; the base (or
/// π − base when x < 0, with the polynomial negated) is added in double-double so only the last
/// addition rounds; the sign of y is copied onto the result. Inputs above 2¹⁰⁰⁰ are scaled by
/// 2⁻⁸ first so b + a cannot overflow.
#[inline(always)]
pub fn atan2(y: f64, x: f64) -> f64 {
    let (ax, ay) = (x.abs(), y.abs());
    // The scale from the raw magnitudes, beside the special-value tests rather than after
    // them (a shorter dependency chain; the same bits: where the tests replace a and b by 1,
    // the scaled values are not used, and (0, 0) scales to (0, 0)).
    let big = ax.max(ay) > 1.071_508_607_186_267_3e301; // 2^1000
    let scale = if big { 0.003_906_25 } else { 1.0 }; // 2^-8, exact
    let both_zero = (ax == 0.0) & (ay == 0.0);
    let both_inf = (ax == f64::INFINITY) & (ay == f64::INFINITY);
    // atan2(0, 0) behaves as atan2(0, 1); atan2(inf, inf) as atan2(1, 1).
    let a = if both_zero | both_inf {
        1.0
    } else {
        ax * scale
    };
    let b = if both_inf { 1.0 } else { ay * scale };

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
    let w = z * z;
    let s1 = z * horner(w, &[AT[0], AT[2], AT[4], AT[6], AT[8], AT[10]]);
    let s2 = w * horner(w, &[AT[1], AT[3], AT[5], AT[7], AT[9]]);
    let p = (-t).mul_add(s1 + s2, t); // atan(t)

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

/// `out[i] = atan2(y[i], x[i])` ([`atan2`] per element, vectorised through [`dispatch`]).
///
/// # Errors
/// [`MathError::LengthMismatch`] if `x` or `out` is not as long as `y`.
pub fn atan2_slice(y: &[f64], x: &[f64], out: &mut [f64]) -> Result<(), MathError> {
    check_len("x", y.len(), x.len())?;
    check_len("out", y.len(), out.len())?;
    dispatch(
        #[inline(always)]
        || {
            for ((yi, xi), oi) in y.iter().zip(x).zip(out.iter_mut()) {
                *oi = atan2(*yi, *xi);
            }
        },
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};

    /// `reduce_angle(a)` against the exact `a − n·τ` (n = round(a/τ), τ = 2π in `f64`, the
    /// product's rounding error recovered by an FMA, `a − n·τ` then exact by Sterbenz): within
    /// one rounding (half an ulp of π, ≤ 2.3e-16), within two ulp of [−π, π] (π + 4ε), the input itself
    /// well inside (−π, π), and ±π to one of ±π. A wrong rounding constant, or the product `n·τ` rounded before the
    /// subtraction (an error of up to ulp(a)/2, 7e-12 at |a| = 7e4), fails it.
    #[test]
    fn reduce_angle_is_a_minus_n_tau_to_one_rounding() {
        use core::f64::consts::TAU;
        for i in 0..200_001 {
            let a = (i as f64 - 100_000.0) * 0.731 + 1e-3 * (i % 7) as f64;
            let r = reduce_angle(a);
            let n = (a / TAU).round();
            let p = n * TAU;
            let e = n.mul_add(TAU, -p);
            let exact = (a - p) - e;
            assert!((r - exact).abs() <= 2.3e-16, "{a}: {r} vs {exact}");
            assert!(r.abs() <= PI + 4.0 * f64::EPSILON, "{a}: {r}");
        }
        for a in [0.0, -0.0, 1.0, -3.0, PI - 1e-6, 1e-6 - PI] {
            assert_eq!(reduce_angle(a).to_bits(), a.to_bits(), "{a}");
        }
        for a in [PI, -PI] {
            assert_eq!(reduce_angle(a).abs(), PI, "{a}");
        }
    }

    #[test]
    fn sin_cos_turns_half_is_sin_cos_turns_on_half_turns() {
        // Every magnitude bit pattern up to ½ at a fixed stride (all exponents, varied
        // mantissas), both signs, and the ends and quarter points.
        let stride = 0.5f64.to_bits() / 1_000_003;
        let mut b: u64 = 0;
        while b <= 0.5f64.to_bits() {
            for t in [f64::from_bits(b), -f64::from_bits(b)] {
                let (h, f) = (sin_cos_turns_half(t), sin_cos_turns(t));
                assert_eq!(
                    (h.0.to_bits(), h.1.to_bits()),
                    (f.0.to_bits(), f.1.to_bits()),
                    "{t:e}"
                );
            }
            b += stride;
        }
        for t in [0.5, -0.5, 0.25, -0.25, 0.125, f64::EPSILON] {
            let (h, f) = (sin_cos_turns_half(t), sin_cos_turns(t));
            assert_eq!(
                (h.0.to_bits(), h.1.to_bits()),
                (f.0.to_bits(), f.1.to_bits()),
                "{t:e}"
            );
        }
    }

    #[test]
    fn pi_pieces_sum_to_half_pi() {
        // Each of the first three pieces has ≥ 20 trailing zero bits, so n · piece is exact.
        for p in [PIO2_1, PIO2_2, PIO2_3] {
            assert!(p.to_bits().trailing_zeros() >= 20, "{p:e}");
        }
        assert_eq!(PIO2_1 + PIO2_2, FRAC_PI_2);
    }

    #[test]
    fn sin_cos_hand_values() {
        assert_eq!(sin_cos(0.0), (0.0, 1.0));
        let (s, c) = sin_cos(-0.0);
        assert!(s == 0.0 && s.is_sign_negative() && c == 1.0);
        // sin(π) for π rounded to f64 is π − fl(π) = 1.2246467991473532e-16.
        let (s, c) = sin_cos(PI);
        assert!((s - 1.224_646_799_147_353_2e-16).abs() < 1e-31, "{s:e}");
        assert_eq!(c, -1.0);
        let (s, c) = sin_cos(FRAC_PI_4);
        assert!((s - c).abs() < 2e-16 && (s - 0.5f64.sqrt()).abs() < 2e-16);
        let (s, c) = sin_cos(1e-310);
        assert_eq!((s, c), (1e-310, 1.0));
        for v in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 2e6, -1e300] {
            let (s, c) = sin_cos(v);
            assert!(s.is_nan() && c.is_nan(), "{v}");
        }
    }

    #[test]
    fn sin_cos_turns_hand_values() {
        assert_eq!(sin_cos_turns(0.0), (0.0, 1.0));
        assert_eq!(sin_cos_turns(0.25), (1.0, 0.0));
        let (s, c) = sin_cos_turns(0.5);
        assert!(s == 0.0 && c == -1.0, "{s} {c}");
        assert_eq!(sin_cos_turns(0.75), (-1.0, 0.0));
        assert_eq!(sin_cos_turns(-0.25), (-1.0, 0.0));
        let (s, c) = sin_cos_turns(0.125);
        assert!((s - 0.5f64.sqrt()).abs() < 2e-16 && (c - 0.5f64.sqrt()).abs() < 2e-16);
        assert_eq!(sin_cos_turns(12345.75), (-1.0, 0.0));
        assert!(sin_cos_turns(1e300).0.is_nan());
        assert!(sin_cos_turns(f64::NAN).0.is_nan() && sin_cos_turns(f64::INFINITY).1.is_nan());
    }

    #[test]
    fn atan2_hand_values() {
        assert_eq!(atan2(1.0, 1.0), FRAC_PI_4);
        assert_eq!(atan2(1.0, 0.0), FRAC_PI_2);
        assert_eq!(atan2(0.0, -1.0), PI);
        assert_eq!(atan2(-0.0, -1.0), -PI);
        assert_eq!(atan2(1.0, -1.0), 0.75 * PI);
        assert!((atan2(1.0, 3f64.sqrt()) - PI / 6.0).abs() < 2e-16);
    }

    #[test]
    fn slices_check_lengths() {
        let x = [1.0, 2.0];
        let mut a = [0.0; 2];
        let mut b = [0.0; 1];
        let err = sin_cos_slice(&x, &mut a, &mut b).unwrap_err();
        assert_eq!(
            err,
            MathError::LengthMismatch {
                what: "cos",
                expected: 2,
                actual: 1
            }
        );
        assert!(err.to_string().contains("`cos` has length 1, expected 2"));
        assert!(atan2_slice(&x, &x[..1], &mut a).is_err());
    }
}
