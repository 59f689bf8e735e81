//! Single-precision `atan2`, `sin_cos` and `sin_cos_turns`, branch-free.
//!
//! For the opt-in single-precision modes of the likelihood's and the motion model's hot loops:
//! twice the lanes per vector register of the `f64` versions. The `atan2` polynomial is a
//! minimax fit of our own on [0, 1] (`tools/fit_atan_f32.py`); the sine and cosine kernels are FreeBSD msun's
//! `__kernel_sindf` / `__kernel_cosdf` minimax polynomials (derived from Sun's fdlibm), with
//! the coefficients rounded to `f32` and evaluated in `f32`. Coefficients are quoted with their
//! `f32` bit patterns.

use crate::{MathError, check_len, dispatch};

// atan t = t + t·z·u(z), z = t², on 0 ≤ t ≤ 1: u of degree 7, a minimax fit of
// (atan √z / √z − 1) / z weighted by the result's ulp (Lawson's iteration on 4000 Chebyshev
// nodes: `tools/fit_atan_f32.py`), |error| < 0.28·2⁻²⁴ relative before rounding; coefficients
// rounded to f32, lowest degree first.
const U: [f32; 8] = [
    -0.333_331_53,  // 0xBEAAAA6E
    0.199_937_73,   // 0x3E4CBC7A
    -0.142_110_53,  // 0xBE11856C
    0.106_659_934,  // 0x3DDA7086
    -0.075_521_894, // 0xBD9AAB39
    0.043_211_564,  // 0x3D30FE9C
    -0.016_367_743, // 0xBC8615A5
    0.002_920_646,  // 0x3B3F684F
];

// Base angles as hi + lo pairs: hi = the angle rounded to f32, lo = the rest rounded to f32.
const PI_HI: f32 = core::f32::consts::PI; // 0x40490FDB
const PI_LO: f32 = -8.742_278e-8; // 0xB3BBBD2E
const PI_2_HI: f32 = core::f32::consts::FRAC_PI_2; // 0x3FC90FDB
const PI_2_LO: f32 = -4.371_139e-8; // 0xB33BBD2E

/// `atan2(y, x)` in single precision, in [−π, π] (−π only for y = −0, x < 0, as `f32::atan2`),
/// branch-free, with one division; vectorises when called per element in a loop (8 lanes with
/// AVX2, 16 with AVX-512). Speed against the `f64` [`crate::atan2_slice`] and `f32::atan2`:
/// `NOTES.md`.
///
/// # Accuracy
/// Over all of `f32 × f32`, subnormals included: within **2 ulp** (of the `f32` result) of
/// `(y as f64).atan2(x as f64)` rounded to `f32`, and within 1.73 ulp of the exact value
/// (measured maxima over 2.7e7 inputs: random bit patterns, subnormal and huge pairs, circles
/// of every radius, ulp-by-ulp sweeps around the diagonal and the axes; `NOTES.md`,
/// `tests/accuracy_f32.rs`). Absolute error: at most 2.14e-7 rad (measured; asserted ≤ 2.4e-7 for
/// |x|, |y| ≤ 1e6). The worst case is near the diagonal (t → 1, result ≈ π/4), where the
/// polynomial's correction is largest.
///
/// # Special values (as C99 / `f32::atan2`, the same list as [`crate::atan2`])
/// `atan2_f32(±0, +0) = ±0`, `atan2_f32(±0, −0) = ±π`, `atan2_f32(±0, x<0) = ±π`,
/// `atan2_f32(y≠0, ±0) = ±π/2`, `atan2_f32(±y, +inf) = ±0`, `atan2_f32(±y, −inf) = ±π`,
/// `atan2_f32(±inf, x finite) = ±π/2`, `atan2_f32(±inf, +inf) = ±π/4`,
/// `atan2_f32(±inf, −inf) = ±3π/4`; NaN in either argument gives NaN. π, π/2, π/4, 3π/4 here
/// are the `f32` nearest to them (`core::f32::consts::PI` etc.).
///
/// # Algorithm
/// With a = |x|, b = |y|: t = min(a, b) / max(a, b) ∈ [0, 1] (the one division), atan t by
/// the odd polynomial t + t·z·u(z) of degree 15 (u by Estrin's scheme, `(t·z)·u + t` fused),
/// and the result
/// base + (±atan t + lo) with base 0 (b ≤ a, x ≥ 0), π/2 (b > a; minus atan t for x ≥ 0, plus
/// for x < 0) or π (b ≤ a, x < 0; minus atan t), the base a hi + lo pair of `f32`, so only the
/// last addition rounds at the result's scale; the sign of y is copied onto the result. The
/// minimum and maximum are selects on b > a, so a NaN in either argument reaches t. 0/0 is
/// taken as t = 0 and inf/inf as t = 1 (the quotient is NaN there). No range
/// reduction beyond the swap: a reduction to |t| ≤ tan(π/8), as the `f64` [`crate::atan2`]
/// does, needs a select of numerators and of denominators by the same condition, which LLVM
/// turns into one division per branch. Plain IEEE `+ − × ÷`, the polynomial's steps and the
/// final `(t·z)·u + t` as fused multiply-adds (`mul_add`: correctly rounded on every level;
/// with Estrin's scheme the chain from z to atan t is 4 dependent steps, with Horner and plain
/// multiplies and adds it was 18), comparisons as selects, no libm: the same bits at every
/// [`crate::SimdLevel`].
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
    atan2_f32_finish(y, x, atan2_f32_ratio(y, x))
}

/// The first half of [`atan2_f32`]: the ratio t = min(|x|, |y|) / max(|x|, |y|) ∈ [0, 1]
/// (0 for 0/0, 1 for inf/inf), its one division. `atan2_f32_finish(y, x,
/// atan2_f32_ratio(y, x))` is `atan2_f32(y, x)`, bit for bit: a loop that stores the ratios
/// and a second loop that finishes them split the division's latency from the polynomial's,
/// so that more iterations overlap (`docs/performance.md`, seventeenth session).
///
/// # Example
/// ```
/// use mcl_math::{atan2_f32, atan2_f32_finish, atan2_f32_ratio};
/// assert_eq!(atan2_f32_ratio(-1.0, 4.0), 0.25);
/// let t = atan2_f32_ratio(3.0, -2.0);
/// assert_eq!(atan2_f32_finish(3.0, -2.0, t), atan2_f32(3.0, -2.0));
/// ```
#[inline(always)]
pub fn atan2_f32_ratio(y: f32, x: f32) -> f32 {
    let a = x.abs();
    let b = y.abs();
    let swap = b > a;
    let (mn, mx) = if swap { (a, b) } else { (b, a) };
    let q = mn / mx;
    // 0/0 (both zero) and inf/inf (both infinite) are NaN: t = 0 and 1 there. Any other
    // mn = mx gives q = 1, and a NaN argument (mn ≠ mx) stays NaN.
    if mn != mx {
        q
    } else if mx == 0.0 {
        0.0
    } else {
        1.0
    }
}

/// The second half of [`atan2_f32`]: the angle from `t = atan2_f32_ratio(y, x)` (the
/// polynomial and the quadrant), no division. With any other `t` the result is unspecified
/// (finite for finite `t` in [0, 1]).
///
/// # Example
/// ```
/// use mcl_math::{atan2_f32, atan2_f32_finish, atan2_f32_ratio};
/// let (y, x) = (-0.5f32, -7.0f32);
/// assert_eq!(atan2_f32_finish(y, x, atan2_f32_ratio(y, x)), atan2_f32(y, x));
/// ```
#[inline(always)]
pub fn atan2_f32_finish(y: f32, x: f32, t: f32) -> f32 {
    let swap = y.abs() > x.abs();
    let z = t * t;
    // u(z) by Estrin's scheme (a 12-cycle dependency chain from z where Horner's is 28), and
    // t·z formed beside it, so that atan t = (t·z)·u + t is one step after u.
    let z2 = z * z;
    let z4 = z2 * z2;
    let q0 = z2.mul_add(z.mul_add(U[3], U[2]), z.mul_add(U[1], U[0]));
    let q1 = z2.mul_add(z.mul_add(U[7], U[6]), z.mul_add(U[5], U[4]));
    let u = z4.mul_add(q1, q0);
    let p = (t * z).mul_add(u, t); // atan(t)

    let neg_x = x.is_sign_negative();
    // b ≤ a: p (x ≥ 0) or π − p (x < 0); b > a: π/2 − p (x ≥ 0) or π/2 + p (x < 0).
    let (bh, bl) = if swap {
        (PI_2_HI, PI_2_LO)
    } else if neg_x {
        (PI_HI, PI_LO)
    } else {
        (0.0, 0.0)
    };
    let ps = if swap != neg_x { -p } else { p };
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

// FreeBSD __kernel_sindf on |x| ≤ π/4: sin x ≈ x + KS1·x³ + KS2·x⁵ + KS3·x⁷ + KS4·x⁹
// (|sin(x)/x − s(x)| < 2^-37.5 with the double coefficients), rounded to f32.
const KS1: f32 = -0.166_666_67; // 0xBE2AAAAB
const KS2: f32 = 0.008_333_329; // 0x3C088884
const KS3: f32 = -0.000_198_393_35; // 0xB95007CF
const KS4: f32 = 2.718_311_4e-6; // 0x36366C3C
// FreeBSD __kernel_cosdf on |x| ≤ π/4: cos x ≈ 1 + C0·x² + KC1·x⁴ + KC2·x⁶ + KC3·x⁸ (|error| <
// 2^-34.1), with C0 = −0.499999997251031 written as −1/2 + KC0D so that 1 − x²/2 can be summed
// exactly (fdlibm's w + ((1 − w) − x²/2) trick).
const KC0D: f32 = 2.748_969e-9; // 0x313CE860 = C0 + 1/2 rounded to f32
const KC1: f32 = 0.041_666_623; // 0x3D2AAA9F
const KC2: f32 = -0.001_388_676_3; // 0xBAB6043F
const KC3: f32 = 2.439_044_9e-5; // 0x37CC9A17

/// `1.5 · 2²³`: adding and subtracting it rounds an `f32` with |v| < 2²² to the nearest integer
/// (ties to even), and the low mantissa bits of the sum hold that integer in two's complement.
const ROUND32: f32 = 12_582_912.0;

/// sin(x + y) for |x + y| ≤ π/4 (+ a hair), y a tail below ulp(x) (fdlibm's `__kernel_sin` form).
#[inline(always)]
fn kernel_sin_f32(x: f32, y: f32) -> f32 {
    let z = x * x;
    let v = z * x;
    let r = z.mul_add(z.mul_add(KS4, KS3), KS2);
    x - (-v).mul_add(KS1, z.mul_add((-v).mul_add(r, 0.5 * y), -y))
}

/// cos(x + y) for |x + y| ≤ π/4 (+ a hair), y a tail below ulp(x) (fdlibm's `__kernel_cos` form).
#[inline(always)]
fn kernel_cos_f32(x: f32, y: f32) -> f32 {
    let z = x * x;
    // cos x = 1 − z/2 + z·r.
    let r = z.mul_add(z.mul_add(z.mul_add(KC3, KC2), KC1), KC0D);
    let hz = 0.5 * z;
    let w = 1.0 - hz;
    w + (((1.0 - w) - hz) + z.mul_add(r, -(x * y)))
}

/// Maps kernel values (sin r, cos r) to (sin x, cos x) for x = r + q·π/2 (q mod 4 in the low bits).
#[inline(always)]
fn quadrant_f32(ks: f32, kc: f32, q: u32) -> (f32, f32) {
    let swap = q & 1 != 0;
    let s = if swap { kc } else { ks };
    let c = if swap { ks } else { kc };
    // sin flips sign in quadrants 2, 3; cos in quadrants 1, 2.
    let s_sign = (q & 2) << 30;
    let c_sign = (q.wrapping_add(1) & 2) << 30;
    (
        f32::from_bits(s.to_bits() ^ s_sign),
        f32::from_bits(c.to_bits() ^ c_sign),
    )
}

/// The exclusive bound of [`sin_cos_turns_f32`]'s domain: |t| < 2²².
pub const SIN_COS_TURNS_F32_MAX: f32 = 4_194_304.0;

/// `(sin 2πt, cos 2πt)` in single precision for a phase `t` in turns, branch-free.
///
/// # Domain
/// |t| < [`SIN_COS_TURNS_F32_MAX`] = 2²² (there every `f32` has at least one fractional bit
/// below the quarter turn); `(NaN, NaN)` outside it and for non-finite t.
///
/// # Accuracy
/// Within **1 ulp** of the `f64` std `sin`/`cos` of 2π·(t − round t) (the exactly reduced angle)
/// rounded to `f32` (measured maximum over 1.3e7 inputs: random bit patterns over the domain, dense
/// ulp sweeps around every eighth of a turn at several integer offsets, a 2²²-step sweep of [0, 1];
/// `tests/accuracy_f32.rs`, `NOTES.md`); absolute error 4.61e-8. Exact zeros and ones: `(0, 1)` at
/// integer t, `(±1, 0)` at quarter turns.
///
/// # Algorithm
/// As the `f64` [`crate::sin_cos_turns`]: t − round(t), then f = 4t − round(4t) ∈ [−½, ½],
/// both exact (the 1.5·2²³ trick); the quadrant round(4t) mod 4 selects and negates by bit
/// operations. The angle f·π/2 is formed as a hi + lo pair, π/2 as PI_2_HI + PI_2_LO (`f32`
/// nearest and the rest): hi = f·PI_2_HI rounded, lo = its rounding error (exact with one
/// fused multiply-add) plus f·PI_2_LO, so the kernels see the reduced angle to ~2⁻⁴⁸ relative;
/// FreeBSD's `__kernel_sindf`/`__kernel_cosdf` polynomials evaluated in `f32`. The
/// reduction's product and the kernels' polynomials in fused multiply-adds (`mul_add`,
/// correctly rounded on every level), no libm: the same bits at every [`crate::SimdLevel`].
///
/// # Example
/// ```
/// use mcl_math::sin_cos_turns_f32;
/// assert_eq!(sin_cos_turns_f32(0.25), (1.0, 0.0));
/// assert_eq!(sin_cos_turns_f32(3.0), (0.0, 1.0));
/// let (s, c) = sin_cos_turns_f32(0.1);
/// let a = core::f64::consts::TAU * 0.1f32 as f64;
/// assert!((s as f64 - a.sin()).abs() < 1e-7 && (c as f64 - a.cos()).abs() < 1e-7);
/// ```
#[inline(always)]
pub fn sin_cos_turns_f32(t: f32) -> (f32, f32) {
    let tr = t - ((t + ROUND32) - ROUND32); // exact, in [-0.5, 0.5]
    let (s, c) = sin_cos_turns_half_f32(tr);
    let ok = t.abs() < SIN_COS_TURNS_F32_MAX; // false for NaN
    (if ok { s } else { f32::NAN }, if ok { c } else { f32::NAN })
}

/// [`sin_cos_turns_f32`] of `t ∈ [−½, ½]`: the same bits there (t − round(t) = t), without
/// the first reduction and the range check (Box–Muller's angles lie in (−½, ½)). Other
/// arguments (what the reduction leaves of an argument out of the public domain) give values
/// without meaning, which [`sin_cos_turns_f32`] replaces by NaN.
#[inline(always)]
pub(crate) fn sin_cos_turns_half_f32(tr: f32) -> (f32, f32) {
    let t4 = tr * 4.0; // exact
    let kd = t4 + ROUND32;
    let q = kd.to_bits(); // low bits: round(4·tr) in two's complement
    let f = t4 - (kd - ROUND32); // exact, in [-0.5, 0.5]
    // a = f·π/2 as ah + al: ah = f·PI_2_HI rounded, al its rounding error (exact by the FMA)
    // plus f·PI_2_LO, so ah + al = f·π/2 to ~2⁻⁴⁸ relative, |al| ≤ ulp(ah); ±0 stays ±0.
    let ah = f * PI_2_HI;
    let al = f.mul_add(PI_2_LO, f.mul_add(PI_2_HI, -ah));
    quadrant_f32(kernel_sin_f32(ah, al), kernel_cos_f32(ah, al), q)
}

/// The largest |x| for which [`sin_cos_f32`] reduces its argument: 10⁴.
///
/// There the quadrant count n = round(x · 2/π) ≤ 6367 < 2¹³, so n times the 8- and 11-bit
/// pieces of π/2 is exact (see [`sin_cos_f32`]); headings reduced to about [−2π, 2π] are far
/// inside it.
pub const SIN_COS_F32_MAX: f32 = 10_000.0;

const FRAC_2_PI32: f32 = core::f32::consts::FRAC_2_PI; // 0x3F22F983
// π/2 in three pieces (Cody–Waite): 8 and 11 significant bits, then the rest rounded to f32.
const PIO2_1: f32 = 1.570_312_5; // 0x3FC90000
const PIO2_2: f32 = 0.000_483_751_3; // 0x39FDA000
const PIO2_3: f32 = 7.549_79e-8; // 0x33A22169 (π/2 − the three pieces: −1.7e-15)

/// `(sin x, cos x)` in single precision for |x| ≤ [`SIN_COS_F32_MAX`] = 10⁴, branch-free.
///
/// For the opt-in single-precision motion sampler, whose headings are already reduced to about
/// [−2π, 2π].
///
/// # Accuracy
/// Absolute error against `f64` std `sin`/`cos` of the same `f32` x: measured **4.62e-8** over
/// the whole domain (asserted ≤ 2e-7), and within **1 ulp** (of the `f32` result) for
/// |x| ≤ 2π wherever |result| ≥ 2⁻¹⁰ (3.8e7 inputs, `tests/accuracy_f32.rs`; `NOTES.md`).
/// Next to a multiple of π/2 the result is tiny and its error in ulp grows (974 ulp at worst,
/// at x = 6715.15) while the absolute error stays ~1e-14: π/2 is carried to 1.7e-15 and
/// n·PIO2_3 is rounded once.
///
/// # Special values
/// `sin_cos_f32(±0) = (±0, 1)`; subnormal x gives (x, 1); `±inf`, NaN and |x| > 10⁴ give
/// `(NaN, NaN)`.
///
/// # Algorithm
/// n = round(x · 2/π) (the 1.5·2²³ trick on a fused x·2/π + 1.5·2²³); r = x − n·PIO2_1 − n·PIO2_2 −
/// n·PIO2_3 with π/2 in 8 + 11 + 24 bits (Cody–Waite): for |n| < 2¹³ both n·PIO2_1 and n·PIO2_2 are
/// exact and so are the first two (fused) subtractions (every intermediate lies on a grid of 2⁻²²
/// or finer with fewer than 24 bits), and the last subtraction's rounding error is passed to the
/// kernels as a tail; FreeBSD's `__kernel_sindf`/`__kernel_cosdf` in `f32`; the quadrant n mod 4
/// selects and negates by bit operations. The kernels' polynomials and final sums in fused
/// multiply-adds (`mul_add`, correctly rounded on every level), no libm: the same bits at every
/// [`crate::SimdLevel`].
///
/// # Example
/// ```
/// use mcl_math::sin_cos_f32;
/// let (s, c) = sin_cos_f32(1.0);
/// assert!((s as f64 - 1f64.sin()).abs() < 2e-7 && (c as f64 - 1f64.cos()).abs() < 2e-7);
/// assert_eq!(sin_cos_f32(0.0), (0.0, 1.0));
/// assert!(sin_cos_f32(2e4).0.is_nan());
/// ```
#[inline(always)]
pub fn sin_cos_f32(x: f32) -> (f32, f32) {
    let kd = x.mul_add(FRAC_2_PI32, ROUND32);
    let q = kd.to_bits();
    let n = kd - ROUND32;
    let r1 = (-n).mul_add(PIO2_1, x); // exact
    let r2 = (-n).mul_add(PIO2_2, r1); // exact
    let p3 = n * PIO2_3;
    let r = r2 - p3;
    let y = (r2 - r) - p3;
    let (s, c) = quadrant_f32(kernel_sin_f32(r, y), kernel_cos_f32(r, y), q);
    // False for NaN too, which keeps NaN → NaN.
    let ok = x.abs() <= SIN_COS_F32_MAX;
    (if ok { s } else { f32::NAN }, if ok { c } else { f32::NAN })
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f32::consts::{FRAC_PI_2, FRAC_PI_4, PI};

    #[test]
    fn sin_cos_turns_half_f32_is_sin_cos_turns_f32_on_half_turns() {
        // Every magnitude bit pattern up to ½ at a fixed stride (all exponents, varied
        // mantissas), both signs, and the ends and quarter points.
        let stride = 509;
        let mut b: u32 = 0;
        while b <= 0.5f32.to_bits() {
            for t in [f32::from_bits(b), -f32::from_bits(b)] {
                let (h, f) = (sin_cos_turns_half_f32(t), sin_cos_turns_f32(t));
                assert_eq!(
                    (h.0.to_bits(), h.1.to_bits()),
                    (f.0.to_bits(), f.1.to_bits()),
                    "{t:e}"
                );
            }
            b += stride;
        }
        for t in [0.5, -0.5, 0.25, -0.25, 0.125, f32::EPSILON] {
            let (h, f) = (sin_cos_turns_half_f32(t), sin_cos_turns_f32(t));
            assert_eq!(
                (h.0.to_bits(), h.1.to_bits()),
                (f.0.to_bits(), f.1.to_bits()),
                "{t:e}"
            );
        }
    }

    #[test]
    fn constants_are_what_they_say() {
        assert_eq!(
            U.map(f32::to_bits),
            [
                0xBEAA_AA6E,
                0x3E4C_BC7A,
                0xBE11_856C,
                0x3DDA_7086,
                0xBD9A_AB39,
                0x3D30_FE9C,
                0xBC86_15A5,
                0x3B3F_684F
            ]
        );
        // hi + lo equals the f64 angle to ~2^-48 relative (lo is itself rounded).
        for (hi, lo, v) in [
            (PI_HI, PI_LO, core::f64::consts::PI),
            (PI_2_HI, PI_2_LO, core::f64::consts::FRAC_PI_2),
        ] {
            assert!((f64::from(hi) + f64::from(lo) - v).abs() < 1e-14 * v, "{v}");
            assert_eq!(hi, v as f32);
        }
        assert_eq!(ROUND32, 1.5 * 2f32.powi(23));
        assert_eq!(SIN_COS_TURNS_F32_MAX, 2f32.powi(22));
        let pio2 = core::f64::consts::FRAC_PI_2;
        assert_eq!(PIO2_1.to_bits() & 0xFFFF, 0); // ≤ 8 significant bits
        assert_eq!(PIO2_2.to_bits() & 0x1FFF, 0); // ≤ 11 significant bits
        assert!((f64::from(PIO2_1) + f64::from(PIO2_2) + f64::from(PIO2_3) - pio2).abs() < 3e-15);
        // n·PIO2_2 exact for |n| < 2^13 needs n ≤ round(10^4 · 2/π) = 6366 or 6367.
        const { assert!(SIN_COS_F32_MAX * FRAC_2_PI32 < 8191.0) };
        // The decimal literals are the quoted bit patterns.
        let bits = [KS1, KS2, KS3, KS4, KC0D, KC1, KC2, KC3, PIO2_2, PIO2_3].map(f32::to_bits);
        assert_eq!(
            bits,
            [
                0xBE2A_AAAB,
                0x3C08_8884,
                0xB950_07CF,
                0x3636_6C3C,
                0x313C_E860,
                0x3D2A_AA9F,
                0xBAB6_043F,
                0x37CC_9A17,
                0x39FD_A000,
                0x33A2_2169
            ]
        );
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

    #[test]
    fn sin_cos_f32_hand_values() {
        assert_eq!(sin_cos_turns_f32(0.0), (0.0, 1.0));
        assert!(sin_cos_turns_f32(-0.0).0.is_sign_negative());
        assert_eq!(sin_cos_turns_f32(0.25), (1.0, 0.0));
        assert_eq!(sin_cos_turns_f32(0.5), (0.0, -1.0));
        assert_eq!(sin_cos_turns_f32(-0.25), (-1.0, 0.0));
        assert_eq!(sin_cos_turns_f32(1000.0), (0.0, 1.0));
        assert!(sin_cos_turns_f32(4_194_304.0).0.is_nan());
        assert!(sin_cos_turns_f32(f32::INFINITY).1.is_nan());
        let (s, c) = sin_cos_turns_f32(0.125);
        let h = 0.5f64.sqrt() as f32; // √2/2 rounded to f32
        assert!((s - h).abs() <= f32::EPSILON * 0.5 && (c - h).abs() <= f32::EPSILON * 0.5);
        assert_eq!(sin_cos_f32(0.0), (0.0, 1.0));
        assert!(sin_cos_f32(-0.0).0.is_sign_negative());
        for x in [0.5f32, 1.0, 2.0, 3.0, -3.0, PI, 6.0, -6.25, 100.0, 9999.0] {
            let (s, c) = sin_cos_f32(x);
            let (s64, c64) = f64::from(x).sin_cos();
            assert!(
                (f64::from(s) - s64).abs() < 2e-7 && (f64::from(c) - c64).abs() < 2e-7,
                "{x}"
            );
        }
        assert!(sin_cos_f32(10_001.0).0.is_nan() && sin_cos_f32(f32::NAN).1.is_nan());
    }
}
