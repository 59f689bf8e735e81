//! Statistical tests of the odometry model, through the batch path (`sample_batch`).
//!
//! Fixed seeds; α and the critical value beside each check; `*_fails_*` tests show power.
//! The distribution tests run the batch sampler in both precisions (`Precision::Double` and
//! `Precision::Single`): each must pass the same checks.

mod common;

use common::*;
use mcl_geometry::{Pose2, PoseGaussian, angle_diff};
use mcl_sampling::{
    DensityVariant, MotionModel, OdometryControl, OdometryModel, OdometryRules, Precision,
};
use rand::{RngExt, SeedableRng};
use rand_distr::{Distribution, StandardNormal};
use rand_xoshiro::Xoshiro256PlusPlus;
use std::f64::consts::PI;

const N_KS: usize = 200_000;

fn pose(x: f64, y: f64, t: f64) -> Pose2 {
    Pose2::new(x, y, t).unwrap()
}

/// `n` copies of `start`, moved by one batch call.
fn cloud(
    model: &OdometryModel,
    u: &OdometryControl,
    start: Pose2,
    n: usize,
    seed: u64,
) -> [Vec<f64>; 3] {
    let (mut x, mut y, mut t) = (
        vec![start.x(); n],
        vec![start.y(); n],
        vec![start.theta(); n],
    );
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    model.sample_batch(u, &mut x, &mut y, &mut t, &mut rng);
    [x, y, t]
}

/// Standardised increment residuals `(δ − δ̂)/σ` with the measured-variance σ (probrob.md §4
/// "how to test"); only valid where δtrans ≥ 6σt and all σ > 0.
fn residuals(
    model: &OdometryModel,
    u: &OdometryControl,
    start: &Pose2,
    c: &[Vec<f64>; 3],
) -> [Vec<f64>; 3] {
    let s = model.variances(u).map(f64::sqrt);
    assert!(
        u.trans() >= 6.0 * s[1] && s.iter().all(|&v| v > 0.0),
        "set-up outside the test's validity"
    );
    let mut out = [Vec::new(), Vec::new(), Vec::new()];
    for i in 0..c[0].len() {
        let [r1, t, r2] =
            OdometryModel::increments(start, &Pose2::new_unchecked(c[0][i], c[1][i], c[2][i]));
        out[0].push(angle_diff(u.rot1(), r1) / s[0]);
        out[1].push((u.trans() - t) / s[1]);
        out[2].push(angle_diff(u.rot2(), r2) / s[2]);
    }
    out
}

const PRECISIONS: [Precision; 2] = [Precision::Double, Precision::Single];

#[test]
fn increment_space_ks_forward_and_reverse() {
    for p in PRECISIONS {
        increment_space_ks(OdometryModel::new([0.01; 4]).unwrap().with_precision(p));
    }
}

fn increment_space_ks(model: OdometryModel) {
    let cases = [
        // §3.3 test 1 (forward) and the §3.2 reverse example (folded noise).
        (
            pose(0.0, 0.0, 0.1),
            pose(0.30, 0.12, 0.5),
            pose(2.0, -1.0, 2.9),
        ),
        (
            pose(0.0, 0.0, 0.1),
            pose(-0.30, -0.02, 0.1),
            pose(-1.0, 4.0, -3.0),
        ),
    ];
    for (k, (o0, o1, start)) in cases.into_iter().enumerate() {
        let u = OdometryControl::from_poses(&o0, &o1);
        let c = cloud(&model, &u, start, N_KS, 200 + k as u64);
        assert!(c[2].iter().all(|&a| a > -PI && a <= PI));
        for (ch, z) in residuals(&model, &u, &start, &c).into_iter().enumerate() {
            let n = z.len() as f64;
            let mean = z.iter().sum::<f64>() / n;
            let sd = (z.iter().map(|a| (a - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
            // |mean| < 4/√N, |sd − 1| < 4/√(2N) in standardised units.
            let p = model.precision();
            assert!(
                mean.abs() < 4.0 / n.sqrt(),
                "{p:?} case {k} channel {ch}: mean {mean}"
            );
            assert!(
                (sd - 1.0).abs() < 4.0 / (2.0 * n).sqrt(),
                "{p:?} case {k} channel {ch}: sd {sd}"
            );
            // KS: α = 1e-3, critical value 1.9495/√N = 0.004359 at N = 2e5.
            let d = ks_standard_normal(z);
            assert!(
                d < ks_critical_1e3(N_KS),
                "{p:?} case {k} channel {ch}: D = {d}"
            );
        }
    }
}

/// Power: a sampler that passes the variance `α1 δrot1² + α2 δtrans²` as the std (amcl `diff`,
/// issue #20) fails the same KS test (σ² = 0.0018 → σ_bug = 0.0018 vs 0.043, D ≈ 0.47).
#[test]
fn ks_fails_when_variance_is_used_as_std() {
    let model = OdometryModel::new([0.01; 4]).unwrap();
    let u = OdometryControl::from_poses(&pose(0.0, 0.0, 0.1), &pose(0.30, 0.12, 0.5));
    let var = model.variances(&u);
    let buggy = OdometryModel::new([0.0; 4]).unwrap();
    let start = pose(2.0, -1.0, 2.9);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
    let mut z = Vec::with_capacity(N_KS);
    for _ in 0..N_KS {
        let e: f64 = StandardNormal.sample(&mut rng);
        let bug =
            OdometryControl::from_increments(u.rot1() - var[0] * e, u.trans(), u.rot2()).unwrap();
        let p = buggy.sample(&start, &bug, &mut rng);
        let [r1, _, _] = OdometryModel::increments(&start, &p);
        z.push(angle_diff(u.rot1(), r1) / var[0].sqrt());
    }
    let d = ks_standard_normal(z);
    assert!(
        d > 10.0 * ks_critical_1e3(N_KS),
        "σ-for-variance bug not detected: D = {d}"
    );
}

#[test]
fn batch_is_deterministic_and_noise_free_equals_scalar() {
    let u = OdometryControl::from_poses(&pose(0.0, 0.0, 0.0), &pose(0.2, 0.05, -0.4));
    // 1000 is not a multiple of the 32-particle chunk: the partial last chunk is exercised.
    let n = 1000;
    let starts: Vec<Pose2> = (0..n)
        .map(|i| {
            Pose2::new_unchecked(
                i as f64 * 0.01,
                -(i as f64) * 0.02,
                -PI + 2.0 * PI * (i as f64 + 0.5) / n as f64,
            )
        })
        .collect();
    let run = |model: &OdometryModel, seed: u64| {
        let mut x: Vec<f64> = starts.iter().map(Pose2::x).collect();
        let mut y: Vec<f64> = starts.iter().map(Pose2::y).collect();
        let mut t: Vec<f64> = starts.iter().map(Pose2::theta).collect();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        model.sample_batch(&u, &mut x, &mut y, &mut t, &mut rng);
        (x, y, t)
    };
    let model = OdometryModel::new([0.02, 0.01, 0.03, 0.01]).unwrap();
    assert!(run(&model, 8) == run(&model, 8));
    assert!(run(&model, 8).0 != run(&model, 9).0);
    let single = model.with_precision(Precision::Single);
    assert!(run(&single, 8) == run(&single, 8));
    assert!(run(&single, 8).0 != run(&single, 9).0);
    assert!(run(&single, 8).0 != run(&model, 8).0);
    // Without noise the kernel is the scalar map up to the kernel's ≤ 1-ulp sin_cos: 1e-14
    // absolute on coordinates up to 20 m.
    let quiet = OdometryModel::new([0.0; 4]).unwrap();
    let (x, y, t) = run(&quiet, 1);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
    for i in 0..n {
        let p = quiet.sample(&starts[i], &u, &mut rng);
        assert!(
            p.abs_diff_eq(&Pose2::new_unchecked(x[i], y[i], t[i]), 1e-14),
            "{i}"
        );
    }
    // In single precision: the heading exactly (f64 θ + f32 increments that are exact here:
    // rot1 and rot2 rounded to f32 differ from the f64 ones by 6e-8 relative, 3e-8 rad),
    // the position within δtrans · (4e-7 rad of direction error + 6e-8 of length): 1e-7 m.
    let (x, y, t) = run(&quiet.with_precision(Precision::Single), 1);
    for i in 0..n {
        let p = quiet.sample(&starts[i], &u, &mut rng);
        let e = (p.x() - x[i]).hypot(p.y() - y[i]);
        assert!(e < 1e-7, "{i}: position error {e}");
        assert!(angle_diff(p.theta(), t[i]).abs() < 1e-7, "{i}");
    }
}

/// §3.3 test 3 and §8.3: small-noise cloud vs G Σ Gᵀ + V M Vᵀ with the §10 item 4 metric
/// (e_ij < 4.5·sqrt((1 + ρ²)/N), Bonferroni over six entries), N = 4e5, α = 1e-4.
fn linearisation_ratio_for(
    prior_var: f64,
    g_at_posterior: bool,
    seed: u64,
    precision: Precision,
) -> f64 {
    let model = OdometryModel::new([1e-4; 4])
        .unwrap()
        .with_precision(precision);
    let u = OdometryControl::from_poses(&pose(0.0, 0.0, 0.1), &pose(0.30, 0.12, 0.5));
    let n = 400_000;
    let mean = pose(2.0, -1.0, 2.9);
    let prior = PoseGaussian::from_variances(mean, [prior_var; 3]).unwrap();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let sd = prior_var.sqrt();
    let mut x = Vec::with_capacity(n);
    let mut y = Vec::with_capacity(n);
    let mut t = Vec::with_capacity(n);
    for _ in 0..n {
        let z: [f64; 3] = std::array::from_fn(|_| StandardNormal.sample(&mut rng));
        x.push(mean.x() + sd * z[0]);
        y.push(mean.y() + sd * z[1]);
        t.push(mcl_geometry::wrap_angle(mean.theta() + sd * z[2]));
    }
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed + 1);
    model.sample_batch(&u, &mut x, &mut y, &mut t, &mut rng);
    let (m, c) = cloud_mean_cov(&x, &y, &t);
    let lin = if g_at_posterior {
        // The codingrex bug: G and V evaluated at the posterior heading.
        let post = Pose2::new_unchecked(mean.x(), mean.y(), mean.theta() + u.rot1() + u.rot2());
        let (g, v, mm) = model.jacobians(&post, &u);
        prior.propagate(
            model.propagate(&prior, &u).mean,
            &g,
            &(v * mm * v.transpose()),
        )
    } else {
        model.propagate(&prior, &u)
    };
    if !g_at_posterior {
        let d = [
            m[0] - lin.mean.x(),
            m[1] - lin.mean.y(),
            angle_diff(m[2], lin.mean.theta()),
        ];
        for a in 0..3 {
            // 4.5 SE; the second-order bias δtrans·σ1²/2 ≈ 3e-6 m is below 0.5 SE.
            let se = (lin.cov.col(a)[a] / n as f64).sqrt();
            assert!(d[a].abs() < 4.5 * se, "mean[{a}] off by {} (SE {se})", d[a]);
        }
    }
    linearisation_ratio(&c, &lin.cov, n)
}

#[test]
fn cloud_matches_linearisation() {
    for p in PRECISIONS {
        for (var, seed) in [(0.0, 41), (1e-4, 51)] {
            let r = linearisation_ratio_for(var, false, seed, p);
            eprintln!("odometry linearisation ({p:?}, prior var {var}): ratio {r:.3}");
            assert!(
                r < 1.0,
                "{p:?} prior var {var}: normalised error {r} × the §10 bound"
            );
        }
    }
}

#[test]
fn linearisation_check_fails_with_g_at_posterior_heading() {
    // With a prior spread, G matters: evaluated at θ + δrot1 + δrot2 it rotates the θ column.
    let r = linearisation_ratio_for(1e-4, true, 51, Precision::Double);
    eprintln!("G at posterior heading: ratio {r:.2}");
    assert!(r > 1.0, "posterior-heading G not detected: ratio {r}");
}

/// Sampler vs PoseSpace density: χ² of binned samples against the density integrated over the
/// bins, α = 1e-3. A 0.3 m move with α = 0.02 (the backward pre-image is negligible).
#[test]
fn sampler_matches_pose_space_density_chi2() {
    for p in PRECISIONS {
        sampler_chi2(OdometryModel::new([0.02; 4]).unwrap().with_precision(p));
    }
}

fn sampler_chi2(model: OdometryModel) {
    let u = OdometryControl::from_poses(&pose(0.0, 0.0, 0.0), &pose(0.3, 0.05, 0.4));
    let start = pose(1.0, 2.0, -0.5);
    let n = 200_000;
    let [x, y, t] = cloud(&model, &u, start, n, 77);
    let (m, c) = cloud_mean_cov(&x, &y, &t);
    let sd = [c[0][0].sqrt(), c[1][1].sqrt(), c[2][2].sqrt()];
    let lo = [0, 1, 2].map(|a| m[a] - 3.0 * sd[a]);
    let hi = [0, 1, 2].map(|a| m[a] + 3.0 * sd[a]);
    let ps = |px: f64, py: f64, pt: f64| {
        model.log_density(&start, &u, &Pose2::new_unchecked(px, py, pt))
    };
    let (chi2, crit, cells) = chi2_pose_grid(&x, &y, &t, lo, hi, 10, ps).unwrap();
    eprintln!(
        "odometry chi2 ({:?}) {chi2:.1} crit {crit:.1} cells {cells}",
        model.precision()
    );
    assert!(
        cells > 100 && chi2 < crit,
        "χ² = {chi2} ≥ {crit} ({cells} cells)"
    );
    // Power: BookLiteral (no Jacobian, hypothesised variances) is not this distribution.
    let bl = |px: f64, py: f64, pt: f64| {
        model.log_density_variant(
            DensityVariant::BookLiteral,
            &start,
            &u,
            &Pose2::new_unchecked(px, py, pt),
        )
    };
    let r = chi2_pose_grid(&x, &y, &t, lo, hi, 10, bl);
    assert!(r.map_or(true, |(c2, cr, _)| c2 > cr));
}

/// Normalisation of the PoseSpace density where the backward pre-image carries mass
/// (probrob.md §4: 5 cm + 0.3 rad, α = 0.05, P(δ̂trans < 0) = 0.23). Monte-Carlo integration
/// in polar coordinates about the start (volume element ρ dρ dψ dθ'), since the density is
/// singular like 1/ρ there. Expect 1 within 3 SE; the forward pre-image alone gives ≈ 0.77.
#[test]
fn pose_space_density_integrates_to_one_with_backward_mass() {
    let model = OdometryModel::new([0.05; 4]).unwrap();
    let u = OdometryControl::from_poses(&pose(0.0, 0.0, 0.0), &pose(0.05, 0.0, 0.3));
    let start = pose(0.0, 0.0, 0.0);
    // σt ≈ σ2 ≈ 0.068, σ1 ≈ 0.011. Box: ρ ∈ [0, 0.4] (|δ̂trans| < 0.05 + 5σt), ψ within
    // ±0.1 rad (9σ1) of 0 (forward pre-image) or of π (backward), θ' within 0.3 ± 0.6
    // (8.8σ2; < 2π wide). Mass outside the box < 1e-6, far below the SE.
    let (rmax, tlo, thi) = (0.4, 0.3 - 0.6, 0.3 + 0.6);
    let vol = rmax * 0.4 * (thi - tlo);
    let n = 1_000_000;
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(99);
    let (mut sum, mut sum2, mut fwd) = (0.0, 0.0, 0.0);
    for _ in 0..n {
        let rho = rmax * rng.random::<f64>();
        let w = 0.4 * rng.random::<f64>();
        let psi = if w < 0.2 { w - 0.1 } else { PI + w - 0.3 };
        let th = tlo + (thi - tlo) * rng.random::<f64>();
        let to = Pose2::new_unchecked(rho * psi.cos(), rho * psi.sin(), th);
        let f = model.log_density(&start, &u, &to).exp() * rho * vol;
        sum += f;
        sum2 += f * f;
        let nf = model
            .log_density_variant(DensityVariant::NoiseSpace, &start, &u, &to)
            .exp();
        fwd += nf * vol; // forward pre-image only, /ρ cancels the ρ of the volume element
    }
    let mean = sum / n as f64;
    let se = ((sum2 / n as f64 - mean * mean) / n as f64).sqrt();
    let fwd = fwd / n as f64;
    eprintln!("∫ PoseSpace = {mean:.4} ± {se:.4}; forward only {fwd:.3}");
    assert!((mean - 1.0).abs() < 3.0 * se, "∫ = {mean} ± {se}");
    assert!(
        fwd < 0.9,
        "forward-only integral {fwd} should miss the backward mass"
    );
}

#[test]
fn fold_rules_flow_into_the_control() {
    // With the fold off, the reverse example carries ~100× the rotation variance.
    let model = OdometryModel::new([1e-3; 4]).unwrap();
    let (o0, o1) = (pose(0.0, 0.0, 0.1), pose(-0.30, -0.02, 0.1));
    let folded = OdometryControl::from_poses(&o0, &o1);
    let raw = OdometryControl::from_poses_with(
        &o0,
        &o1,
        &OdometryRules {
            fold_reverse_noise: false,
            ..Default::default()
        },
    );
    let n = 100_000;
    let spread = |u: &OdometryControl| {
        let c = cloud(&model, u, pose(0.0, 0.0, 0.1), n, 12);
        cloud_mean_cov(&c[0], &c[1], &c[2]).1[2][2].sqrt()
    };
    // probrob.md §3.2: heading spread 0.0135 rad folded vs 0.140 rad unfolded (3 digits;
    // tolerance 4σ/√(2N) relative ≈ 1% plus the printed rounding).
    let (sf, sr) = (spread(&folded), spread(&raw));
    assert!((sf - 0.0135).abs() < 0.0135 * 0.02, "{sf}");
    assert!((sr - 0.140).abs() < 0.140 * 0.02, "{sr}");
}
