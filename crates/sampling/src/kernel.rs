//! Vectorised batch kernels for the filter's hot path (odometry and velocity models).
//!
//! The particles are processed in chunks of [`CHUNK`] = 32. For each chunk three buffers of 32
//! standard normals are drawn with rand_distr's ziggurat `StandardNormal` (channel by channel:
//! 32 for the first noise, then 32 for the second, then 32 for the third), and a branch-free
//! lane loop applies the model with `mcl_math::sin_cos` and a branch-free wrap. The scalar
//! `sample` methods stay on `std` and draw their three normals particle by particle, so the batch
//! and the scalar path agree **in distribution, not bit for bit**; each is deterministic for a
//! given seed. Why: the scalar loop costs ≈ 31 ns per odometry particle here, the budget
//! is 15 ns. `mcl_math`'s Box–Muller normals were measured too and were slower than the
//! ziggurat on this machine (`NOTES.md`), so only its `sin_cos` is used.

use mcl_math::sin_cos;
use rand_distr::{Distribution, StandardNormal};
use std::f64::consts::{PI, TAU};

/// Particles per chunk (one buffer of normals per noise channel).
pub(crate) const CHUNK: usize = 32;

const ROUND_MAGIC: f64 = 6_755_399_441_055_744.0; // 1.5·2⁵²: x + M − M rounds to nearest

/// `a − 2π·round(a/2π)`: in [−π, π] up to rounding, for |a| < 2⁵⁰. Enough for a `sin_cos`
/// argument (no endpoint fix-up needed there).
#[inline(always)]
fn reduce(a: f64) -> f64 {
    a - ((a * (1.0 / TAU) + ROUND_MAGIC) - ROUND_MAGIC) * TAU
}

/// Branch-free wrap to (−π, π] for |a| < 2⁵⁰: `a − 2π·round(a/2π)` and two endpoint selects.
/// Returns `a` unchanged (bit for bit) when it is already in (−π, π]; NaN stays NaN.
#[inline(always)]
pub(crate) fn wrap_fast(a: f64) -> f64 {
    let n = (a * (1.0 / TAU) + ROUND_MAGIC) - ROUND_MAGIC;
    let r = a - n * TAU;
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
    #[inline(always)]
    fn lanes(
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
            let (sn, cs) = sin_cos(reduce(t[j] + r1));
            x[j] += tr * cs;
            y[j] += tr * sn;
            t[j] = wrap_fast(t[j] + r1 + r2);
        }
    }
    chunked(x, y, theta, rng, |z, x, y, t| lanes(c, s, z, x, y, t));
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
    fn lanes(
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
            // sin h = sin(wrap h); the wrap keeps any finite h inside mcl_math's sin_cos domain.
            let (sh, _) = sin_cos(reduce(h));
            let sinc = if h.abs() < 1e-4 {
                1.0 - h * h / 6.0
            } else {
                sh / h
            };
            let d = v * dt * sinc;
            let (sn, cs) = sin_cos(reduce(t[j] + h));
            x[j] += d * cs;
            y[j] += d * sn;
            t[j] = wrap_fast(t[j] + w * dt + g * dt);
        }
    }
    chunked(x, y, theta, rng, |z, x, y, t| lanes(u, s, z, x, y, t));
}

/// Runs `lanes` over chunks of [`CHUNK`] particles with three fresh normal buffers each; a
/// partial last chunk of m particles draws 3·m normals.
#[inline(always)]
fn chunked<R: rand::Rng + ?Sized>(
    x: &mut [f64],
    y: &mut [f64],
    theta: &mut [f64],
    rng: &mut R,
    mut lanes: impl FnMut(&[[f64; CHUNK]; 3], &mut [f64], &mut [f64], &mut [f64]),
) {
    let mut z = [[0.0; CHUNK]; 3];
    let fill = |z: &mut [[f64; CHUNK]; 3], m: usize, rng: &mut R| {
        for channel in z.iter_mut() {
            for v in &mut channel[..m] {
                *v = StandardNormal.sample(rng);
            }
        }
    };
    let mut xs = x.chunks_exact_mut(CHUNK);
    let mut ys = y.chunks_exact_mut(CHUNK);
    let mut ts = theta.chunks_exact_mut(CHUNK);
    for ((xc, yc), tc) in (&mut xs).zip(&mut ys).zip(&mut ts) {
        fill(&mut z, CHUNK, rng);
        lanes(&z, xc, yc, tc);
    }
    let (xr, yr, tr) = (
        xs.into_remainder(),
        ys.into_remainder(),
        ts.into_remainder(),
    );
    if !xr.is_empty() {
        fill(&mut z, xr.len(), rng);
        lanes(&z, xr, yr, tr);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mcl_geometry::wrap_angle;

    #[test]
    fn wrap_fast_agrees_with_wrap_angle() {
        // In range: bit for bit. Out of range: within 1 ulp of 2π·n (4e-15 for |a| < 20).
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
