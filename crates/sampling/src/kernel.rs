//! Vectorised batch kernels for the filter's hot path (odometry and velocity models).
//!
//! The particles are processed in chunks of [`CHUNK`] = 32. For each chunk three blocks of 32
//! standard normals are drawn (the chunk's first-noise normals, then its second, then its
//! third) with `mcl_math`'s Box–Muller on a [`LaneRng`]: eight xoshiro256++ lanes seeded from 32
//! words of the caller's RNG. A branch-free lane loop then applies the model with
//! [`sin_cos_small`] (fdlibm kernels, f64 selects only) and a branch-free wrap. The whole chunk
//! loop, normals included, runs under [`mcl_math::dispatch`], i.e. compiled for AVX-512 or AVX2
//! when the CPU has them, with the same bits on every level (integer and correctly rounded IEEE
//! operations only: no FMA contraction, and the explicit `mul_add`s of `mcl_math`'s polynomials
//! and of the single-precision kernels are one rounding on every level; tested below for every
//! level this CPU supports).
//!
//! The scalar `sample` methods stay on `std` and rand_distr's ziggurat and draw their three
//! normals particle by particle, so the batch and the scalar path agree **in distribution, not
//! bit for bit**; each is deterministic for a given seed.
//!
//! Why this shape (measurements in `NOTES.md`): the scalar loop costs ≈ 25–31 ns per odometry
//! particle here and the budget is 15 ns. With the ziggurat (scalar, one table lookup and
//! a data-dependent branch per normal) outside the dispatched region, the kernel cost 17 ns; with
//! the lane RNG and Box–Muller inside it, 10–12 ns (N = 1e6, one thread; `cargo bench -p
//! mcl-sampling --bench sampling -- 'odometry/1000000'`). The lane closures must be
//! `#[inline(always)]`: a closure that is not inlined into the `#[target_feature]` wrapper is
//! compiled for the baseline and called per chunk, which made an earlier attempt at dispatching
//! this loop gain nothing. `mcl_math::sin_cos` (full range, double-double reduction, integer
//! quadrant logic) was ≈ 3 ns per particle slower than [`sin_cos_small`], whose arguments are
//! already reduced to [−π, π].

use mcl_math::{LaneRng, NORMAL_BLOCK, NORMAL_BLOCK_F32, SimdLevel, reduce_angle};
use std::f64::consts::{PI, TAU};

/// Particles per chunk (one buffer of normals per noise channel).
pub(crate) const CHUNK: usize = 32;

const ROUND_MAGIC: f64 = 6_755_399_441_055_744.0; // 1.5·2⁵²: x + M − M rounds to nearest

// π/2 = PIO2_1 + PIO2_1T, PIO2_1 with 33 significant bits (fdlibm __rem_pio2), so n·PIO2_1 is
// exact for |n| < 2²⁰.
const PIO2_1: f64 = 1.570_796_326_734_125_6; // 0x3FF921FB_54400000
const PIO2_1T: f64 = 6.077_100_506_506_192e-11; // 0x3DD0B461_1A626331
// fdlibm __kernel_sin / __kernel_cos coefficients on [−π/4, π/4] (the same as mcl_math's).
const S1: f64 = -1.666_666_666_666_663_2e-1;
const S2: f64 = 8.333_333_333_322_49e-3;
const S3: f64 = -1.984_126_982_985_795e-4;
const S4: f64 = 2.755_731_370_707_007e-6;
const S5: f64 = -2.505_076_025_340_686_3e-8;
const S6: f64 = 1.589_690_995_211_55e-10;
const C1: f64 = 4.166_666_666_666_66e-2;
const C2: f64 = -1.388_888_888_887_411e-3;
const C3: f64 = 2.480_158_728_947_673e-5;
const C4: f64 = -2.755_731_435_139_066_3e-7;
const C5: f64 = 2.087_572_321_298_175e-9;
const C6: f64 = -1.135_964_755_778_819_5e-11;

/// `(sin a, cos a)` for |a| ≤ 2π (the kernels only pass arguments reduced by [`reduce_angle`]), with
/// only `f64` arithmetic and compares, so that the lane loops vectorise on baseline x86-64
/// (SSE2). `mcl_math::sin_cos` serves the full range with a double-double reduction and integer
/// quadrant logic, which did not pay off here (`NOTES.md`).
///
/// # Algorithm
/// n = round(a·2/π); r = (a − n·PIO2_1) − n·PIO2_1T (the first product exact); fdlibm's kernel
/// polynomials on r ∈ [−π/4, π/4]; quadrant n mod 4 by float selects. The reduction and the
/// polynomials in fused multiply-adds (`mul_add`, correctly rounded on every level). Error within
/// 2.3e-16 absolute of `f64::sin_cos` on [−2π, 2π] (tested below).
#[inline(always)]
pub(crate) fn sin_cos_small(a: f64) -> (f64, f64) {
    let n = a.mul_add(std::f64::consts::FRAC_2_PI, ROUND_MAGIC) - ROUND_MAGIC;
    let r = (-n).mul_add(PIO2_1T, (-n).mul_add(PIO2_1, a));
    let z = r * r;
    let w = z * z;
    let sr = (z * w).mul_add(z.mul_add(S6, S5), z.mul_add(z.mul_add(S4, S3), S2));
    let ks = (z * r).mul_add(z.mul_add(sr, S1), r);
    let cr = (w * w).mul_add(
        z.mul_add(z.mul_add(C6, C5), C4),
        z * z.mul_add(z.mul_add(C3, C2), C1),
    );
    let hz = 0.5 * z;
    let one_minus = 1.0 - hz;
    let kc = one_minus + z.mul_add(cr, (1.0 - one_minus) - hz);
    // q = n mod 4 for n ∈ [−4, 4]: odd n swaps; sin < 0 in quadrants 2, 3; cos < 0 in 1, 2.
    let q = n - 4.0 * ((n * 0.25 + ROUND_MAGIC) - ROUND_MAGIC); // n mod 4 in {−1, 0, 1, 2}
    let q = if q < 0.0 { q + 4.0 } else { q };
    let odd = q == 1.0 || q == 3.0;
    let s = if odd { kc } else { ks };
    let c = if odd { ks } else { kc };
    let s = if q >= 2.0 { -s } else { s };
    let c = if q == 1.0 || q == 2.0 { -c } else { c };
    (s, c)
}

/// Branch-free wrap to (−π, π] for |a| < 2⁵⁰: [`reduce_angle`] and two endpoint selects.
/// Returns `a` unchanged (bit for bit) when it is already in (−π, π]; NaN stays NaN.
#[inline(always)]
pub(crate) fn wrap_fast(a: f64) -> f64 {
    let r = reduce_angle(a);
    let r = if r > PI { r - TAU } else { r };
    if r <= -PI { r + TAU } else { r }
}

/// `(x, y, θ) += odometry step` for every particle; `c` = (rot1, trans, rot2), `s` = the three
/// standard deviations. Normals are subtracted, as in the scalar sampler.
pub(crate) fn odometry_batch<R: rand::Rng + ?Sized>(
    c: [f64; 3],
    s: [f64; 3],
    x: &mut [f64],
    y: &mut [f64],
    theta: &mut [f64],
    rng: &mut R,
) {
    // |θ + r1| and |θ + r1 + r2| ≤ π + |rot1| + |rot2| + Z_F64_MAX·(σ1 + σ3): past
    // REDUCE_ANGLE_SAFE the angles take the exact reduction (`WIDE`).
    let wide = PI + c[0].abs() + c[2].abs() + Z_F64_MAX * (s[0] + s[2]) >= REDUCE_ANGLE_SAFE;
    #[inline(always)]
    fn lanes<const WIDE: bool>(
        c: [f64; 3],
        s: [f64; 3],
        z: &[[f64; CHUNK]; 3],
        x: &mut [f64],
        y: &mut [f64],
        t: &mut [f64],
    ) {
        for j in 0..x.len() {
            let r1 = c[0] - s[0] * z[0][j];
            let tr = c[1] - s[1] * z[1][j];
            let r2 = c[2] - s[2] * z[2][j];
            let (sn, cs) = sin_cos_small(reduce::<WIDE>(t[j] + r1));
            x[j] += tr * cs;
            y[j] += tr * sn;
            t[j] = wrap::<WIDE>(t[j] + r1 + r2);
        }
    }
    if wide {
        chunked(
            x,
            y,
            theta,
            rng,
            #[inline(always)]
            |z, x, y, t| lanes::<true>(c, s, z, x, y, t),
        );
    } else {
        chunked(
            x,
            y,
            theta,
            rng,
            #[inline(always)]
            |z, x, y, t| lanes::<false>(c, s, z, x, y, t),
        );
    }
}

/// The largest |z| of the `f64` normal blocks (`mcl_math::box_muller`: |z| ≤ 8.58 for every
/// input).
const Z_F64_MAX: f64 = 8.58;

/// Below this bound on an angle the kernels reduce it by [`reduce_angle`] (exact
/// round-to-nearest of a/2π for |a| < 2⁵¹); from it on by [`wrap_exact`]: 2⁵⁰ rad.
const REDUCE_ANGLE_SAFE: f64 = 1_125_899_906_842_624.0;

/// `a` wrapped to (−π, π] by the exact remainder of a / τ (τ = 2π rounded; `f64::rem_euclid`,
/// a libm `fmod`, exact for every finite `a`): the slow path of the kernels for angles past
/// [`REDUCE_ANGLE_SAFE`], where [`reduce_angle`]'s rounding trick no longer holds.
#[inline(always)]
fn wrap_exact(a: f64) -> f64 {
    let r = a.rem_euclid(TAU);
    if r > PI { r - TAU } else { r }
}

/// The kernels' reduction of a `sin_cos_small` argument: [`reduce_angle`], or with `WIDE`
/// [`wrap_exact`].
#[inline(always)]
fn reduce<const WIDE: bool>(a: f64) -> f64 {
    if WIDE { wrap_exact(a) } else { reduce_angle(a) }
}

/// The kernels' heading wrap to (−π, π]: [`wrap_fast`], or with `WIDE` [`wrap_exact`].
#[inline(always)]
fn wrap<const WIDE: bool>(a: f64) -> f64 {
    if WIDE { wrap_exact(a) } else { wrap_fast(a) }
}

/// Particles per chunk of the single-precision kernels (one [`NORMAL_BLOCK_F32`] of normals
/// per noise channel).
pub(crate) const CHUNK32: usize = NORMAL_BLOCK_F32;

/// [`odometry_batch`] in single precision (`Precision::Single`): the three noise samples and
/// the heading's `sin_cos` in `f32` from `f32` normals ([`LaneRng::normal_block_f32`]), the
/// pose update in `f64`. Three loops per chunk, the middle one pure `f32` (a loop that mixes
/// `f64` and `f32` vectorises at the `f64` width):
///
/// 1. the headings reduced to [−π, π] in `f64` and rounded to `f32`;
/// 2. `r1 = rot1 − σ1 z1`, `t = trans − σ2 z2`, `r2 = rot2 − σ3 z3` and `sin_cos(θ + r1)`, in
///    `f32`;
/// 3. `x += t cos`, `y += t sin`, `θ = wrap(θ + r1 + r2)` in `f64` (the `f32` values converted
///    exactly).
///
/// So θ keeps its `f64` precision across steps; the displacement's direction carries the
/// `f32` error of the rounded heading and of `sin_cos_f32` (a few 1e-7 rad), its length the
/// `f32` rounding of `t` (relative 6e-8). A call whose |rot1| + 6.76·σ1 could carry the sine's
/// argument past `sin_cos_f32`'s 10⁴ rad (where it returns NaN: an unwrapped rotation) runs
/// [`odometry_batch`] instead.
pub(crate) fn odometry_batch_single<R: rand::Rng + ?Sized>(
    c: [f64; 3],
    s: [f64; 3],
    x: &mut [f64],
    y: &mut [f64],
    theta: &mut [f64],
    rng: &mut R,
) {
    odometry_batch_single_at(SimdLevel::detect(), c, s, x, y, theta, rng);
}

/// [`odometry_batch_single`] compiled for `level` (the tests compare the levels bit for bit).
fn odometry_batch_single_at<R: rand::Rng + ?Sized>(
    level: SimdLevel,
    c: [f64; 3],
    s: [f64; 3],
    x: &mut [f64],
    y: &mut [f64],
    theta: &mut [f64],
    rng: &mut R,
) {
    // |θ + r1| ≤ π + |rot1| + Z_F32_MAX·σ1: where that may pass sin_cos_f32's domain (10⁴ rad,
    // NaN beyond), the call runs the double-precision kernel instead.
    if PI + c[0].abs() + Z_F32_MAX * s[0] >= SIN_COS_F32_SAFE {
        return odometry_batch(c, s, x, y, theta, rng);
    }
    let (c32, s32) = (c.map(|v| v as f32), s.map(|v| v as f32));
    #[inline(always)]
    fn lanes(
        c: [f32; 3],
        s: [f32; 3],
        z: &[[f32; CHUNK32]; 3],
        x: &mut [f64],
        y: &mut [f64],
        t: &mut [f64],
    ) {
        let n = x.len();
        let h = headings_f32(&t[..n]);
        let [mut r1, mut tr, mut r2, mut sn, mut cs] = [[0.0f32; CHUNK32]; 5];
        for j in 0..CHUNK32 {
            r1[j] = (-s[0]).mul_add(z[0][j], c[0]);
            tr[j] = (-s[1]).mul_add(z[1][j], c[1]);
            r2[j] = (-s[2]).mul_add(z[2][j], c[2]);
            (sn[j], cs[j]) = mcl_math::sin_cos_f32(h[j] + r1[j]);
        }
        displace(x, y, &tr, &sn, &cs);
        let t = &mut t[..n];
        for j in 0..n {
            t[j] = wrap_fast(t[j] + f64::from(r1[j]) + f64::from(r2[j]));
        }
    }
    chunked_single_at(
        level,
        x,
        y,
        theta,
        rng,
        #[inline(always)]
        |z, x, y, t| lanes(c32, s32, z, x, y, t),
    );
}

/// The largest |z| of [`LaneRng::normal_block_f32`]: `box_muller_f32`'s radius bound
/// `sqrt(66 ln 2)` = 6.76370…, rounded up.
const Z_F32_MAX: f64 = 6.7638;

/// A bound on the `f32` products of the velocity kernel (v̂Δt, γ̂Δt) past which the call runs
/// the double-precision kernel: 1e30, well inside `f32::MAX` (3.4e38).
const F32_SAFE: f64 = 1e30;

/// Half of [`mcl_math::SIN_COS_F32_MAX`] (10⁴ rad, past which `sin_cos_f32` returns NaN):
/// where a bound on a single-precision kernel's `sin_cos` arguments reaches it, the call runs
/// the double-precision kernel (the margin covers the `f32` rounding of the bound's terms many
/// times over).
const SIN_COS_F32_SAFE: f64 = 5_000.0;

/// [`velocity_batch`] in single precision (`Precision::Single`), in the three loops of
/// [`odometry_batch_single`]: the noisy `v̂, ω̂, γ̂`, the chord `d = v̂Δt·sinc(h)` with
/// `h = ω̂Δt/2`, `sin_cos(θ + h)` and the heading increment `(ω̂ + γ̂)Δt` in `f32`; the pose
/// update in `f64`. A call whose Δt/2·(|ω| + 6.76·σ_ω) could carry the sines' arguments past
/// `sin_cos_f32`'s 10⁴ rad (a long step), or whose v̂Δt, γ̂Δt could pass 1e30, runs
/// [`velocity_batch`] instead.
pub(crate) fn velocity_batch_single<R: rand::Rng + ?Sized>(
    u: [f64; 3],
    s: [f64; 3],
    x: &mut [f64],
    y: &mut [f64],
    theta: &mut [f64],
    rng: &mut R,
) {
    velocity_batch_single_at(SimdLevel::detect(), u, s, x, y, theta, rng);
}

/// [`velocity_batch_single`] compiled for `level` (the tests compare the levels bit for bit).
fn velocity_batch_single_at<R: rand::Rng + ?Sized>(
    level: SimdLevel,
    u: [f64; 3],
    s: [f64; 3],
    x: &mut [f64],
    y: &mut [f64],
    theta: &mut [f64],
    rng: &mut R,
) {
    // |h| ≤ Δt/2·(|ω| + Z_F32_MAX·σ_ω) and |θ + h| ≤ π + |h|: where that may pass
    // sin_cos_f32's domain (10⁴ rad, NaN beyond), or v̂Δt or γ̂Δt may not fit f32, the call
    // runs the double-precision kernel instead.
    let dt = u[2];
    if PI + 0.5 * dt * (u[1].abs() + Z_F32_MAX * s[1]) >= SIN_COS_F32_SAFE
        || dt * (u[0].abs() + Z_F32_MAX * (s[0] + s[2])) >= F32_SAFE
    {
        return velocity_batch(u, s, x, y, theta, rng);
    }
    let (u32s, s32) = (u.map(|v| v as f32), s.map(|v| v as f32));
    #[inline(always)]
    fn lanes(
        u: [f32; 3],
        s: [f32; 3],
        z: &[[f32; CHUNK32]; 3],
        x: &mut [f64],
        y: &mut [f64],
        t: &mut [f64],
    ) {
        let n = x.len();
        let a = headings_f32(&t[..n]);
        let dt = u[2];
        let [mut d, mut dth, mut sn, mut cs] = [[0.0f32; CHUNK32]; 4];
        for j in 0..CHUNK32 {
            let v = s[0].mul_add(z[0][j], u[0]);
            let w = s[1].mul_add(z[1][j], u[1]);
            let g = s[2] * z[2][j];
            let h = 0.5 * w * dt;
            let (sh, _) = mcl_math::sin_cos_f32(h);
            let sinc = if h.abs() < 1e-4 {
                1.0 - h * h / 6.0
            } else {
                sh / h
            };
            d[j] = v * dt * sinc;
            (sn[j], cs[j]) = mcl_math::sin_cos_f32(a[j] + h);
            dth[j] = w * dt + g * dt;
        }
        displace(x, y, &d, &sn, &cs);
        let t = &mut t[..n];
        for j in 0..n {
            t[j] = wrap_fast(t[j] + f64::from(dth[j]));
        }
    }
    chunked_single_at(
        level,
        x,
        y,
        theta,
        rng,
        #[inline(always)]
        |z, x, y, t| lanes(u32s, s32, z, x, y, t),
    );
}

/// Loop 1 of the single-precision kernels: a chunk's headings reduced to [−π, π] in `f64`
/// and rounded to `f32` (the entries past `t.len()` stay 0).
#[inline(always)]
fn headings_f32(t: &[f64]) -> [f32; CHUNK32] {
    let mut h = [0.0f32; CHUNK32];
    for (hj, &tj) in h.iter_mut().zip(t) {
        *hj = reduce_angle(tj) as f32;
    }
    h
}

/// The position half of loop 3 of the single-precision kernels: `x += d cos`, `y += d sin`
/// in `f64`, from the chunk's `f32` step lengths and heading cosines and sines.
#[inline(always)]
fn displace(
    x: &mut [f64],
    y: &mut [f64],
    d: &[f32; CHUNK32],
    sn: &[f32; CHUNK32],
    cs: &[f32; CHUNK32],
) {
    let n = x.len();
    let y = &mut y[..n];
    for j in 0..n {
        let dj = f64::from(d[j]);
        x[j] += dj * f64::from(cs[j]);
        y[j] += dj * f64::from(sn[j]);
    }
}

/// [`chunked_at`] for the single-precision kernels: chunks of [`CHUNK32`] particles, three
/// blocks of [`NORMAL_BLOCK_F32`] `f32` normals each (a partial last chunk still draws three
/// whole blocks).
///
/// A copy of [`chunked_at`] with the other block type, on purpose: one generic loop taking
/// the block draw as an `#[inline(always)]` closure was 2.4× slower for both precisions
/// (`sampling/odometry/1000` 44.5 against 18.7 µs, alternated; sixth session): the draw was
/// then not inlined into the dispatched function.
#[inline(always)]
fn chunked_single_at<R: rand::Rng + ?Sized>(
    level: SimdLevel,
    x: &mut [f64],
    y: &mut [f64],
    theta: &mut [f64],
    rng: &mut R,
    mut lanes: impl FnMut(&[[f32; CHUNK32]; 3], &mut [f64], &mut [f64], &mut [f64]),
) {
    if x.is_empty() {
        return;
    }
    let mut normals = LaneRng::from_rng(rng);
    let body = mcl_math::dispatch_at(
        level,
        #[inline(always)]
        move || {
            let mut fill = || {
                [
                    normals.normal_block_f32(),
                    normals.normal_block_f32(),
                    normals.normal_block_f32(),
                ]
            };
            let mut xs = x.chunks_exact_mut(CHUNK32);
            let mut ys = y.chunks_exact_mut(CHUNK32);
            let mut ts = theta.chunks_exact_mut(CHUNK32);
            for ((xc, yc), tc) in (&mut xs).zip(&mut ys).zip(&mut ts) {
                let z = fill();
                lanes(&z, xc, yc, tc);
            }
            let (xr, yr, tr) = (
                xs.into_remainder(),
                ys.into_remainder(),
                ts.into_remainder(),
            );
            if !xr.is_empty() {
                let z = fill();
                lanes(&z, xr, yr, tr);
            }
        },
    );
    if let Err(baseline) = body {
        baseline();
    }
}

/// `(x, y, θ) += velocity step` (chord/sinc form) for every particle; `u` = (v, ω, Δt), `s` =
/// the standard deviations of (v̂, ω̂, γ̂).
pub(crate) fn velocity_batch<R: rand::Rng + ?Sized>(
    u: [f64; 3],
    s: [f64; 3],
    x: &mut [f64],
    y: &mut [f64],
    theta: &mut [f64],
    rng: &mut R,
) {
    #[inline(always)]
    fn lanes<const WIDE: bool>(
        u: [f64; 3],
        s: [f64; 3],
        z: &[[f64; CHUNK]; 3],
        x: &mut [f64],
        y: &mut [f64],
        t: &mut [f64],
    ) {
        let dt = u[2];
        for j in 0..x.len() {
            let v = u[0] + s[0] * z[0][j];
            let w = u[1] + s[1] * z[1][j];
            let g = s[2] * z[2][j];
            let h = 0.5 * w * dt;
            // sin h = sin(reduce h); the reduction keeps any finite h inside sin_cos_small's domain.
            let (sh, _) = sin_cos_small(reduce::<WIDE>(h));
            let sinc = if h.abs() < 1e-4 {
                1.0 - h * h / 6.0
            } else {
                sh / h
            };
            let d = v * dt * sinc;
            let (sn, cs) = sin_cos_small(reduce::<WIDE>(t[j] + h));
            x[j] += d * cs;
            y[j] += d * sn;
            t[j] = wrap::<WIDE>(t[j] + w * dt + g * dt);
        }
    }
    // |h|, |θ + h| and |θ + (ω̂ + γ̂)Δt| ≤ π + Δt·(|ω| + Z_F64_MAX·(σ_ω + σ_γ)): past
    // REDUCE_ANGLE_SAFE the angles take the exact reduction (`WIDE`).
    let wide = PI + u[2] * (u[1].abs() + Z_F64_MAX * (s[1] + s[2])) >= REDUCE_ANGLE_SAFE;
    if wide {
        chunked(
            x,
            y,
            theta,
            rng,
            #[inline(always)]
            |z, x, y, t| lanes::<true>(u, s, z, x, y, t),
        );
    } else {
        chunked(
            x,
            y,
            theta,
            rng,
            #[inline(always)]
            |z, x, y, t| lanes::<false>(u, s, z, x, y, t),
        );
    }
}

/// Runs `lanes` over chunks of [`CHUNK`] particles with three fresh normal buffers each, all of
/// it compiled for the widest vector set of the CPU ([`mcl_math::dispatch`]; the same bits on
/// every level). The normals come from a [`LaneRng`] seeded by 32 words of `rng` (one Box–Muller
/// block of 32 per channel and chunk); a partial last chunk still draws three whole blocks.
#[inline(always)]
fn chunked<R: rand::Rng + ?Sized>(
    x: &mut [f64],
    y: &mut [f64],
    theta: &mut [f64],
    rng: &mut R,
    lanes: impl FnMut(&[[f64; CHUNK]; 3], &mut [f64], &mut [f64], &mut [f64]),
) {
    chunked_at(SimdLevel::detect(), x, y, theta, rng, lanes);
}

/// [`chunked`] compiled for `level` (the baseline if this CPU lacks it); the tests compare the
/// levels bit for bit.
#[inline(always)]
fn chunked_at<R: rand::Rng + ?Sized>(
    level: SimdLevel,
    x: &mut [f64],
    y: &mut [f64],
    theta: &mut [f64],
    rng: &mut R,
    mut lanes: impl FnMut(&[[f64; CHUNK]; 3], &mut [f64], &mut [f64], &mut [f64]),
) {
    const _: () = assert!(CHUNK == NORMAL_BLOCK);
    if x.is_empty() {
        return;
    }
    let mut normals = LaneRng::from_rng(rng);
    let body = mcl_math::dispatch_at(
        level,
        #[inline(always)]
        move || {
            let mut fill = || {
                [
                    normals.normal_block(),
                    normals.normal_block(),
                    normals.normal_block(),
                ]
            };
            let mut xs = x.chunks_exact_mut(CHUNK);
            let mut ys = y.chunks_exact_mut(CHUNK);
            let mut ts = theta.chunks_exact_mut(CHUNK);
            for ((xc, yc), tc) in (&mut xs).zip(&mut ys).zip(&mut ts) {
                let z = fill();
                lanes(&z, xc, yc, tc);
            }
            let (xr, yr, tr) = (
                xs.into_remainder(),
                ys.into_remainder(),
                ts.into_remainder(),
            );
            if !xr.is_empty() {
                let z = fill();
                lanes(&z, xr, yr, tr);
            }
        },
    );
    if let Err(baseline) = body {
        baseline();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mcl_geometry::wrap_angle;

    #[test]
    fn every_vector_level_gives_the_same_bits() {
        // The dispatched chunk loop (lane RNG, Box–Muller, model) must not depend on the
        // instruction set: run both kernels at every level this CPU has and compare bit for bit.
        // 100 particles = 3 whole chunks and a partial one.
        use rand::SeedableRng;
        let run = |level: SimdLevel, velocity: bool| {
            let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(5);
            let mut x: Vec<f64> = (0..100).map(|i| 0.1 * i as f64).collect();
            let mut y: Vec<f64> = (0..100).map(|i| -0.05 * i as f64).collect();
            let mut t: Vec<f64> = (0..100).map(|i| -3.1 + 0.062 * i as f64).collect();
            let (u, s) = ([0.3, 0.5, 0.1], [0.05, 0.02, 0.04]);
            let step = |z: &[[f64; CHUNK]; 3], x: &mut [f64], y: &mut [f64], t: &mut [f64]| {
                for j in 0..x.len() {
                    let (sn, cs) = sin_cos_small(reduce_angle(t[j] + u[0] - s[0] * z[0][j]));
                    let d = u[1] - s[1] * z[1][j];
                    x[j] += d * cs;
                    y[j] += d * sn;
                    t[j] = wrap_fast(t[j] + u[2] - s[2] * z[2][j] + if velocity { d } else { 0.0 });
                }
            };
            chunked_at(level, &mut x, &mut y, &mut t, &mut rng, step);
            let bits = |v: &[f64]| v.iter().map(|a| a.to_bits()).collect::<Vec<_>>();
            (bits(&x), bits(&y), bits(&t))
        };
        for velocity in [false, true] {
            let base = run(SimdLevel::Baseline, velocity);
            for level in [SimdLevel::Avx2, SimdLevel::Avx512] {
                if level.is_supported() {
                    assert_eq!(run(level, velocity), base, "{level:?}");
                } else {
                    eprintln!("skipped: {level:?} not supported by this CPU");
                }
            }
        }
    }

    #[test]
    fn single_precision_every_vector_level_gives_the_same_bits() {
        // Both single-precision kernels, one after the other. 150 particles = 2 whole chunks
        // of 64 and a partial one; headings across (−π, π].
        use rand::SeedableRng;
        let run = |level: SimdLevel| {
            let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(6);
            let mut x: Vec<f64> = (0..150).map(|i| 0.1 * i as f64).collect();
            let mut y: Vec<f64> = (0..150).map(|i| -0.05 * i as f64).collect();
            let mut t: Vec<f64> = (0..150).map(|i| -3.1 + 0.0414 * i as f64).collect();
            let (c, s) = ([0.3, 0.5, -0.1], [0.05, 0.02, 0.04]);
            odometry_batch_single_at(level, c, s, &mut x, &mut y, &mut t, &mut rng);
            let (u, s) = ([1.0, 0.6, 0.1], [0.05, 0.02, 0.04]);
            velocity_batch_single_at(level, u, s, &mut x, &mut y, &mut t, &mut rng);
            // And the calls that run the double-precision kernel (an unwrapped rotation of
            // 2e4 rad, a velocity step with ωΔt/2 = 3e4 rad), the latter's exact-wrap path
            // among them (a rotation of 1e16 rad).
            let (c, s) = ([2e4, 0.5, -0.1], [0.05, 0.02, 0.04]);
            odometry_batch_single_at(level, c, s, &mut x, &mut y, &mut t, &mut rng);
            let (u, s) = ([1.0, 6.0, 1e4], [0.05, 0.02, 0.04]);
            velocity_batch_single_at(level, u, s, &mut x, &mut y, &mut t, &mut rng);
            let (c, s) = ([1e16, 0.5, -0.1], [0.05, 0.02, 0.04]);
            odometry_batch_single_at(level, c, s, &mut x, &mut y, &mut t, &mut rng);
            let bits = |v: &[f64]| v.iter().map(|a| a.to_bits()).collect::<Vec<_>>();
            (bits(&x), bits(&y), bits(&t))
        };
        let base = run(SimdLevel::Baseline);
        for level in [SimdLevel::Avx2, SimdLevel::Avx512] {
            if level.is_supported() {
                assert_eq!(run(level), base, "{level:?}");
            } else {
                eprintln!("skipped: {level:?} not supported by this CPU");
            }
        }
    }

    #[test]
    fn wide_path_bounds_and_wrap_exact() {
        // Z_F32_MAX covers box_muller_f32's largest |z|, sqrt(66 ln 2); Z_F64_MAX box_muller's.
        let r32 = (66.0 * std::f64::consts::LN_2).sqrt();
        assert!(Z_F32_MAX >= r32 && Z_F32_MAX - r32 < 1e-4);
        let r64 = (106.0 * std::f64::consts::LN_2).sqrt(); // U ≥ 2⁻⁵³
        assert!(Z_F64_MAX >= r64 && Z_F64_MAX - r64 < 1e-2, "{r64}");
        assert!(SIN_COS_F32_SAFE <= f64::from(mcl_math::SIN_COS_F32_MAX) / 2.0);
        assert_eq!(REDUCE_ANGLE_SAFE, 2f64.powi(50));
        // wrap_exact: into (−π, π] for every finite angle, the exact remainder.
        for a in [
            0.0,
            1.0,
            -3.0,
            PI,
            7.0,
            -2e4,
            1e15,
            3e16,
            -1e30,
            1e300,
            f64::MAX,
            f64::MIN,
        ] {
            let r = wrap_exact(a);
            assert!(r > -PI && r <= PI, "{a} → {r}");
        }
        assert!((wrap_exact(7.0) - (7.0 - TAU)).abs() < 1e-15);
        assert_eq!(
            wrap_exact(1e17),
            (1e17f64 % TAU) - if 1e17f64 % TAU > PI { TAU } else { 0.0 }
        );
        // The fast reduction agrees with it below REDUCE_ANGLE_SAFE (up to the rounding of
        // n·τ, n·ulp(τ) rad).
        for a in [3.5, -100.25, 12345.678, 1e9 + 0.5, -1e14 - 0.25] {
            let (f, e) = (wrap_fast(a), wrap_exact(a));
            assert!((f - e).abs() <= 1e-15 * a.abs().max(1.0), "{a}: {f} vs {e}");
        }
    }

    #[test]
    fn sin_cos_small_matches_std() {
        // Dense sweep of [−2π, 2π] plus the quadrant boundaries; 2.3e-16 absolute ≈ 1 ulp of 1
        // (the fdlibm kernels are < 1 ulp; the reduction adds < 1e-25 for |n| ≤ 4).
        let mut worst: f64 = 0.0;
        let mut check = |a: f64| {
            let (s, c) = sin_cos_small(a);
            let (ws, wc) = a.sin_cos();
            worst = worst.max((s - ws).abs()).max((c - wc).abs());
        };
        for i in 0..=400_000 {
            check(-TAU + 2.0 * TAU * i as f64 / 400_000.0);
        }
        for k in -4..=4 {
            let b = k as f64 * std::f64::consts::FRAC_PI_4;
            for d in [-1e-9, -1e-15, 0.0, 1e-15, 1e-9] {
                check(b + d);
            }
        }
        assert!(worst < 2.3e-16, "max abs error {worst:e}");
        assert_eq!(sin_cos_small(0.0), (0.0, 1.0));
    }

    #[test]
    fn wrap_fast_agrees_with_wrap_angle() {
        // In range: bit for bit. Out of range: off 2π·n by n·(2π − τ) and one rounding,
        // about 4e-15 rad for |a| < 20; asserted below 1e-14 rad.
        for &a in &[0.0, -0.0, PI, -PI, 3.0, 1e-300] {
            let w = wrap_fast(a);
            assert!(w > -PI && w <= PI, "{a} → {w}");
            if a > -PI && a <= PI {
                assert_eq!(w.to_bits(), a.to_bits());
            }
        }
        assert_eq!(wrap_fast(-PI), PI);
        for i in 0..20_001 {
            let a = -20.0 + 40.0 * i as f64 / 20_000.0;
            let (w, want) = (wrap_fast(a), wrap_angle(a));
            assert!(w > -PI && w <= PI, "{a} → {w}");
            assert!(
                mcl_geometry::angle_diff(w, want).abs() < 1e-14,
                "{a}: {w} vs {want}"
            );
        }
        assert!(wrap_fast(f64::NAN).is_nan());
    }
}
