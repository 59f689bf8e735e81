//! Statistical tests of the velocity model, through the batch path (`sample_batch`).
//!
//! Every test has a fixed seed, so it is deterministic; α and the critical value are written
//! beside each check. The `*_fails_*` tests show the checks have power against the classic bugs.
//! The distribution tests run the batch sampler in both precisions (`Precision::Double` and
//! `Precision::Single`): each must pass the same checks.

mod common;

use common::*;
use mcl_geometry::{DMat3, DVec3, Pose2, PoseGaussian, angle_diff};
use mcl_sampling::{
    DensityVariant, MotionModel, Precision, VelocityControl, VelocityModel, VelocityNoise,
};
use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use rand_xoshiro::Xoshiro256PlusPlus;
use std::f64::consts::PI;

const ALPHA: [f64; 6] = [0.01, 0.02, 0.03, 0.04, 0.05, 0.06];
const N_KS: usize = 200_000;
const PRECISIONS: [Precision; 2] = [Precision::Double, Precision::Single];

/// Varied start poses (headings over (−π, π], so wrapping is exercised) and their batch samples.
fn batch_cloud(
    model: &VelocityModel,
    u: &VelocityControl,
    n: usize,
    seed: u64,
) -> (Vec<Pose2>, Vec<f64>, Vec<f64>, Vec<f64>) {
    let starts: Vec<Pose2> = (0..n)
        .map(|i| {
            let f = i as f64 / n as f64;
            Pose2::new_unchecked(10.0 * f - 5.0, 3.0 - 6.0 * f, -PI + 2.0 * PI * f)
        })
        .collect();
    let mut x: Vec<f64> = starts.iter().map(Pose2::x).collect();
    let mut y: Vec<f64> = starts.iter().map(Pose2::y).collect();
    let mut t: Vec<f64> = starts.iter().map(Pose2::theta).collect();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    model.sample_batch(u, &mut x, &mut y, &mut t, &mut rng);
    (starts, x, y, t)
}

/// Standardised noise `((v̂−v)/σ_v, (ω̂−ω)/σ_ω, γ̂/σ_γ)` recovered by the signed inverse.
fn standardised(
    model: &VelocityModel,
    u: &VelocityControl,
    starts: &[Pose2],
    x: &[f64],
    y: &[f64],
    t: &[f64],
) -> [Vec<f64>; 3] {
    let s = model.variances(u).map(f64::sqrt);
    let mut out = [Vec::new(), Vec::new(), Vec::new()];
    for i in 0..starts.len() {
        let r = VelocityModel::invert(&starts[i], &Pose2::new_unchecked(x[i], y[i], t[i]), u.dt());
        out[0].push((r.v_hat - u.v()) / s[0]);
        out[1].push((r.omega_hat - u.omega()) / s[1]);
        out[2].push(r.gamma_hat / s[2]);
    }
    out
}

#[test]
fn noise_space_ks_all_quadrants() {
    for p in PRECISIONS {
        noise_space_ks(VelocityModel::new(ALPHA).unwrap().with_precision(p));
    }
}

fn noise_space_ks(model: VelocityModel) {
    let p = model.precision();
    for (k, (v, w)) in [(1.0, 0.5), (1.0, -0.5), (-1.0, 0.5), (-0.5, -1.0)]
        .into_iter()
        .enumerate()
    {
        let u = VelocityControl::new(v, w, 0.5).unwrap();
        let (starts, x, y, t) = batch_cloud(&model, &u, N_KS, 100 + k as u64);
        // Headings come back wrapped to (−π, π].
        assert!(t.iter().all(|&a| a > -PI && a <= PI));
        for (c, z) in standardised(&model, &u, &starts, &x, &y, &t)
            .into_iter()
            .enumerate()
        {
            let n = z.len() as f64;
            let mean = z.iter().sum::<f64>() / n;
            let sd = (z.iter().map(|a| (a - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
            // Moments: |mean| < 4/√N, |sd − 1| < 4/√(2N) (standardised units).
            assert!(
                mean.abs() < 4.0 / n.sqrt(),
                "{p:?} ({v},{w}) channel {c}: mean {mean}"
            );
            assert!(
                (sd - 1.0).abs() < 4.0 / (2.0 * n).sqrt(),
                "{p:?} ({v},{w}) channel {c}: sd {sd}"
            );
            // KS against N(0,1): α = 1e-3, critical value 1.9495/√N = 0.004359 at N = 2e5.
            let d = ks_standard_normal(z);
            assert!(
                d < ks_critical_1e3(N_KS),
                "{p:?} ({v},{w}) channel {c}: D = {d}"
            );
        }
    }
}

/// The classic bug: the variance expression passed where a standard deviation belongs
/// (`σ = α1 v² + α2 ω²` instead of its square root). Here σ² = 0.015 → σ_bug = 0.015 vs 0.122:
/// the KS statistic is ≈ 0.4, a hundred times the critical value.
#[test]
fn ks_fails_when_variance_is_used_as_std() {
    let model = VelocityModel::new(ALPHA).unwrap();
    let u = VelocityControl::new(1.0, 0.5, 0.5).unwrap();
    let var = model.variances(&u);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(5);
    let start = Pose2::new(1.0, 2.0, 0.3).unwrap();
    let mut zv = Vec::with_capacity(N_KS);
    let mut zg = Vec::with_capacity(N_KS);
    for _ in 0..N_KS {
        // Buggy sampler: std = variance, and γ̂ left out.
        let a: f64 = StandardNormal.sample(&mut rng);
        let b: f64 = StandardNormal.sample(&mut rng);
        let n = VelocityNoise {
            v_hat: u.v() + var[0] * a,
            omega_hat: u.omega() + var[1] * b,
            gamma_hat: 0.0,
        };
        let p = VelocityModel::apply(&start, &n, u.dt());
        let r = VelocityModel::invert(&start, &p, u.dt());
        zv.push((r.v_hat - u.v()) / var[0].sqrt());
        zg.push(r.gamma_hat / var[2].sqrt());
    }
    let crit = ks_critical_1e3(N_KS);
    let dv = ks_standard_normal(zv);
    let dg = ks_standard_normal(zg);
    eprintln!("power: D(σ-for-var) {dv:.3}, D(no γ̂) {dg:.3}, crit {crit:.5}");
    assert!(
        dv > 10.0 * crit,
        "σ-for-variance bug not detected: D = {dv}"
    );
    // A sampler without γ̂ gives γ̂ ≡ 0: D = 0.5.
    assert!(dg > 10.0 * crit, "missing γ̂ not detected: D = {dg}");
}

/// Headings must be wrapped: a batch started at θ = 3 turning left crosses +π.
#[test]
fn batch_headings_are_wrapped() {
    let model = VelocityModel::new(ALPHA).unwrap();
    let u = VelocityControl::new(1.0, 1.0, 0.5).unwrap();
    let n = 10_000;
    let (mut x, mut y, mut t) = (vec![0.0; n], vec![0.0; n], vec![3.0; n]);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(9);
    model.sample_batch(&u, &mut x, &mut y, &mut t, &mut rng);
    assert!(t.iter().all(|&a| a > -PI && a <= PI));
    // Most samples crossed the seam (mean 3.5 → −2.78): an unwrapped sampler fails the first
    // assertion for them.
    assert!(t.iter().filter(|&&a| a < 0.0).count() > n / 2);
}

#[test]
fn batch_is_deterministic_and_noise_free_equals_scalar() {
    let model = VelocityModel::new(ALPHA).unwrap();
    let u = VelocityControl::new(0.7, -0.3, 0.2).unwrap();
    // 1000 is not a multiple of the 32-particle chunk: the partial last chunk is exercised.
    let (_, x1, y1, t1) = batch_cloud(&model, &u, 1000, 42);
    let (_, x2, y2, t2) = batch_cloud(&model, &u, 1000, 42);
    assert!(x1 == x2 && y1 == y2 && t1 == t2);
    let (_, x3, _, _) = batch_cloud(&model, &u, 1000, 43);
    assert!(x1 != x3);
    // Without noise the batch kernel is the scalar map up to the kernel's ≤ 1-ulp sin_cos:
    // 1e-14 absolute on coordinates up to 5 m.
    let quiet = VelocityModel::new([0.0; 6]).unwrap();
    for w in [0.0, 1e-9, -0.3, 2.0] {
        let u = VelocityControl::new(0.7, w, 0.2).unwrap();
        let (starts, x, y, t) = batch_cloud(&quiet, &u, 1000, 1);
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
        for i in 0..starts.len() {
            let p = quiet.sample(&starts[i], &u, &mut rng);
            assert!(
                p.abs_diff_eq(&Pose2::new_unchecked(x[i], y[i], t[i]), 1e-14),
                "{i}"
            );
        }
        // In single precision: within the f32 roundings of the chord (relative 2e-7 of
        // 0.14 m), of its direction (a few 1e-7 rad) and of the heading increment (6e-8 of
        // 0.4 rad): 1e-7 m and 1e-7 rad.
        let (_, xs, ys, ts) = batch_cloud(&quiet.with_precision(Precision::Single), &u, 1000, 1);
        for i in 0..starts.len() {
            let p = quiet.sample(&starts[i], &u, &mut rng);
            let e = (p.x() - xs[i]).hypot(p.y() - ys[i]);
            assert!(e < 1e-7, "w {w}, {i}: position error {e}");
            assert!(angle_diff(p.theta(), ts[i]).abs() < 1e-7, "w {w}, {i}");
        }
    }
    let single = model.with_precision(Precision::Single);
    let (_, xs, _, _) = batch_cloud(&single, &u, 1000, 42);
    assert!(xs == batch_cloud(&single, &u, 1000, 42).1 && xs != x1);
}

/// Small-noise cloud vs the linearised Gaussian (probrob.md §1.3 test 5, §8.3, §10 item 4):
/// e_ij < 4.5·sqrt((1 + ρ²)/N) for every i ≤ j, Bonferroni over the six entries.
fn linearisation_check(prior_var: f64, seed: u64, precision: Precision) -> f64 {
    let model = VelocityModel::new([1e-4; 6])
        .unwrap()
        .with_precision(precision);
    let u = VelocityControl::new(1.0, 0.6, 0.5).unwrap();
    let n = 400_000;
    let mean = Pose2::new(0.3, -0.2, 0.4).unwrap();
    let prior = PoseGaussian::from_variances(mean, [prior_var; 3]).unwrap();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let sd = prior_var.sqrt();
    let mut draw = |m: f64| {
        let z: f64 = StandardNormal.sample(&mut rng);
        m + sd * z
    };
    let mut x: Vec<f64> = Vec::with_capacity(n);
    let mut y: Vec<f64> = Vec::with_capacity(n);
    let mut t: Vec<f64> = Vec::with_capacity(n);
    for _ in 0..n {
        x.push(draw(mean.x()));
        y.push(draw(mean.y()));
        t.push(draw(mean.theta()));
    }
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed + 1);
    model.sample_batch(&u, &mut x, &mut y, &mut t, &mut rng);
    let (m, c) = cloud_mean_cov(&x, &y, &t);
    let lin = model.propagate(&prior, &u);
    // The mean agrees within 4.5 standard errors per coordinate (the second-order bias is
    // ~v·Δt·σ²/2 ≈ 1e-5·… far below).
    let d = [
        m[0] - lin.mean.x(),
        m[1] - lin.mean.y(),
        angle_diff(m[2], lin.mean.theta()),
    ];
    for a in 0..3 {
        let se = (lin.cov.col(a)[a] / n as f64).sqrt();
        assert!(d[a].abs() < 4.5 * se, "mean[{a}] off by {} (SE {se})", d[a]);
    }
    let r = linearisation_ratio(&c, &lin.cov, n);
    eprintln!("velocity linearisation ({precision:?}, prior var {prior_var}): ratio {r:.3}");
    r
}

#[test]
fn cloud_matches_linearisation_fixed_start() {
    for p in PRECISIONS {
        let r = linearisation_check(0.0, 21, p);
        assert!(
            r < 1.0,
            "{p:?}: normalised covariance error {r} × the §10 bound"
        );
    }
}

#[test]
fn cloud_matches_linearisation_gaussian_prior() {
    // §8.3: prior Σ = 1e-4·I.
    for p in PRECISIONS {
        let r = linearisation_check(1e-4, 31, p);
        assert!(
            r < 1.0,
            "{p:?}: normalised covariance error {r} × the §10 bound"
        );
    }
}

/// Power: the book's 2-column V (no γ̂ column) leaves Δt²σ_γ² out of Σ_θθ, half of it here, and
/// G and V evaluated at the posterior heading are wrong too; both fail the same check.
#[test]
fn linearisation_check_fails_on_classic_bugs() {
    let model = VelocityModel::new([1e-4; 6]).unwrap();
    let u = VelocityControl::new(1.0, 0.6, 0.5).unwrap();
    let n = 400_000;
    let start = Pose2::new(0.3, -0.2, 0.4).unwrap();
    let (mut x, mut y, mut t) = (
        vec![start.x(); n],
        vec![start.y(); n],
        vec![start.theta(); n],
    );
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(21);
    model.sample_batch(&u, &mut x, &mut y, &mut t, &mut rng);
    let (_, c) = cloud_mean_cov(&x, &y, &t);
    let (_, jv, m) = model.jacobians(&start, &u);
    // 2-column V: zero the γ̂ column.
    let v2 = DMat3::from_cols(jv.col(0), jv.col(1), DVec3::ZERO);
    let p2 = v2 * m * v2.transpose();
    let r2 = linearisation_ratio(&c, &p2, n);
    eprintln!("2-column V ratio {r2:.2}");
    assert!(r2 > 1.0);
    // Jacobians at the posterior heading θ + ωΔt.
    let post = Pose2::new(start.x(), start.y(), start.theta() + 0.3).unwrap();
    let (_, jvp, _) = model.jacobians(&post, &u);
    let pp = jvp * m * jvp.transpose();
    let rp = linearisation_ratio(&c, &pp, n);
    eprintln!("posterior-heading ratio {rp:.2}");
    assert!(rp > 1.0);
}

/// Sampler vs density: χ² of binned samples against the PoseSpace density integrated over the
/// same bins (probrob.md §2.3 "shape"), α = 1e-3, critical value from χ²(cells − 1).
#[test]
fn sampler_matches_pose_space_density_chi2() {
    for p in PRECISIONS {
        sampler_chi2(VelocityModel::new([0.01; 6]).unwrap().with_precision(p));
    }
}

fn sampler_chi2(model: VelocityModel) {
    // All four sign quadrants and a nearly straight arc (§2.3).
    for (k, (v, w)) in [
        (1.0, 0.5),
        (1.0, -0.5),
        (-1.0, 0.5),
        (-1.0, -0.5),
        (1.0, 1e-6),
    ]
    .into_iter()
    .enumerate()
    {
        let u = VelocityControl::new(v, w, 1.0).unwrap();
        let start = Pose2::new(0.0, 0.0, 0.0).unwrap();
        let n = 200_000;
        let (mut x, mut y, mut t) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(70 + k as u64);
        model.sample_batch(&u, &mut x, &mut y, &mut t, &mut rng);
        let (m, c) = cloud_mean_cov(&x, &y, &t);
        let sd = [c[0][0].sqrt(), c[1][1].sqrt(), c[2][2].sqrt()];
        let lo = [0, 1, 2].map(|a| m[a] - 3.0 * sd[a]);
        let hi = [0, 1, 2].map(|a| m[a] + 3.0 * sd[a]);
        let density = |px: f64, py: f64, pt: f64| {
            model.log_density(&start, &u, &Pose2::new_unchecked(px, py, pt))
        };
        let (chi2, crit, cells) = chi2_pose_grid(&x, &y, &t, lo, hi, 10, density).unwrap();
        eprintln!("velocity ({v},{w}): chi2 {chi2:.1} crit {crit:.1} cells {cells}");
        assert!(cells > 100, "too few cells: {cells}");
        assert!(
            chi2 < crit,
            "({v},{w}): χ² = {chi2} ≥ {crit} with {cells} cells"
        );
        // Power: the NoiseSpace variant (no Jacobian) is not a pose-space density; with
        // |det J| = |v̂|Δt⁴sinc²/2 ≈ 0.47 it over-predicts every bin by ~2×.
        let noise = |px: f64, py: f64, pt: f64| {
            model.log_density_variant(
                DensityVariant::NoiseSpace,
                &start,
                &u,
                &Pose2::new_unchecked(px, py, pt),
            )
        };
        let r = chi2_pose_grid(&x, &y, &t, lo, hi, 10, noise);
        eprintln!("NoiseSpace as pose density: {r:?}");
        assert!(r.map_or(true, |(c2, cr, _)| c2 > cr));
        // Power: the literal Table 5.1 inverse gets v̂'s sign wrong for (+, −) and (−, +), so
        // even with the Jacobian its density misses the cloud there (§2.1).
        if v * w < 0.0 {
            let literal = |px: f64, py: f64, pt: f64| {
                let to = Pose2::new_unchecked(px, py, pt);
                let lit = model.log_density_variant(DensityVariant::BookLiteral, &start, &u, &to);
                let n = VelocityModel::invert(&start, &to, u.dt());
                let s = (0.5 * n.omega_hat).sin() / (0.5 * n.omega_hat);
                lit - (n.v_hat.abs() * s * s / 2.0).ln()
            };
            let r = chi2_pose_grid(&x, &y, &t, lo, hi, 10, literal);
            eprintln!("BookLiteral / |det J| ({v},{w}): {r:?}");
            assert!(r.map_or(true, |(c2, cr, _)| c2 > cr));
        }
    }
}
