//! Statistical tests with fixed seeds: normalisation of the density, KS tests of the measurement
//! sampler, Table 6.5 in distribution, sampler-density cross-checks, and the robust option's ESS
//! under one wrong landmark id per frame.
//!
//! KS critical values: for n samples and α = 1e-3, D_crit = 1.9495 / √n (asymptotic Kolmogorov
//! distribution, `K⁻¹(1 − α)` = 1.9495). Each test below names its n.

use mcl_geometry::{DVec2, Pose2, angle_diff};
use mcl_likelihood::{
    Detection, Landmark, LandmarkMap, LandmarkModel, MeasurementModel, RangeBearing,
    RangeBearingNoise, SensorSpec, predict,
};
use rand::{RngExt, SeedableRng};
use rand_distr::{Distribution, StandardNormal};
use rand_xoshiro::Xoshiro256PlusPlus;
use statrs::distribution::{ContinuousCDF, Normal};
use std::f64::consts::{PI, TAU};

/// K⁻¹(1 − 1e-3) for the asymptotic Kolmogorov distribution.
const KS_1E3: f64 = 1.9495;

/// The one-sample KS statistic sup |F_n − F| of `xs` against `cdf`.
fn ks_statistic(xs: &mut [f64], cdf: impl Fn(f64) -> f64) -> f64 {
    xs.sort_by(f64::total_cmp);
    let n = xs.len() as f64;
    let mut d: f64 = 0.0;
    for (i, &x) in xs.iter().enumerate() {
        let f = cdf(x);
        d = d.max(f - i as f64 / n).max((i + 1) as f64 / n - f);
    }
    d
}

fn std_normal_cdf(x: f64) -> f64 {
    Normal::standard().cdf(x)
}

/// ∫∫ q(r, φ) dr dφ = 1 by the midpoint rule over r̂ ± 8σ_r and the whole circle, for a
/// landmark ahead and one behind (the Gaussian in φ straddles ±π, so only a wrapped residual
/// keeps its mass: without `angle_diff` the integral would be ≈ 0.5).
#[test]
fn density_integrates_to_one() {
    let model = LandmarkModel::new(0.1, 0.05).unwrap();
    let pose = Pose2::new(0.2, -0.1, 0.3).unwrap();
    for l in [Landmark::new(1, 4.0, 3.0), Landmark::new(2, -5.0, -0.1)] {
        let z = model.predict(&pose, &l);
        let (nr, nphi) = (400, 2000);
        let (r0, r1) = (z.range - 0.8, z.range + 0.8);
        let (hr, hphi) = ((r1 - r0) / nr as f64, TAU / nphi as f64);
        let mut total = 0.0;
        for i in 0..nr {
            let r = r0 + (i as f64 + 0.5) * hr;
            for j in 0..nphi {
                let phi = -PI + (j as f64 + 0.5) * hphi;
                let q = model.log_likelihood_known(&pose, &RangeBearing::new(r, phi), &l);
                total += q.exp();
            }
        }
        total *= hr * hphi;
        // 1e-6: the midpoint rule with h = σ/25 (r) and σ/16 (φ) on a Gaussian is accurate
        // to far below that; the mass beyond 8σ is 1e-15.
        assert!((total - 1.0).abs() < 1e-6, "∫q = {total} for {l:?}");
    }
}

/// The robust mixture integrates to 1 over the sensor's range × field of view when the
/// Gaussian lies well inside it: (1 − z)·1 + z·1.
#[test]
fn robust_density_integrates_to_one() {
    let sensor = SensorSpec::new(8.0, PI, 0.0).unwrap();
    let model = LandmarkModel::new(0.2, 0.1)
        .unwrap()
        .with_sensor(sensor)
        .unwrap()
        .with_robust(0.3)
        .unwrap();
    let l = Landmark::new(1, 4.0, 1.0);
    let (nr, nphi) = (1600, 1600);
    let (hr, hphi) = (8.0 / nr as f64, PI / nphi as f64);
    let mut total = 0.0;
    for i in 0..nr {
        let r = (i as f64 + 0.5) * hr;
        for j in 0..nphi {
            let phi = -0.5 * PI + (j as f64 + 0.5) * hphi;
            let q = model.log_likelihood_known(&Pose2::IDENTITY, &RangeBearing::new(r, phi), &l);
            total += q.exp();
        }
    }
    total *= hr * hphi;
    // 1e-5: h = σ/40 in both axes; the Gaussian mass outside the box is < 1e-20.
    assert!((total - 1.0).abs() < 1e-5, "∫q = {total}");
}

/// KS test of sampled measurements: the standardised residuals (r − r̂)/σ_r and
/// angle_diff(φ, φ̂)/σ_φ are N(0, 1). n = 20000 each, α = 1e-3, D_crit = 1.9495/√n = 0.01378.
/// Cases include a landmark behind the robot (bearings across ±π) and a sensor mount.
/// Power: standardising with σ² instead of σ (the variance/std mix-up) gives D ≈ 0.6.
#[test]
fn sampled_measurements_pass_ks() {
    let n = 20_000;
    let crit = KS_1E3 / (n as f64).sqrt();
    let cases = [
        (
            Pose2::new(0.0, 0.0, 0.0).unwrap(),
            Landmark::new(1, 3.0, 4.0),
            Pose2::IDENTITY,
        ),
        (
            Pose2::new(1.0, 1.0, 0.1).unwrap(),
            Landmark::new(2, -4.0, 1.05),
            Pose2::IDENTITY,
        ),
        (
            Pose2::new(1.0, -2.0, 2.0).unwrap(),
            Landmark::new(3, 2.0, 2.0).with_signature(5.0),
            Pose2::new(0.3, 0.1, -0.5).unwrap(),
        ),
    ];
    let (sr, sb, ss) = (0.3, 0.2, 0.7);
    let model = LandmarkModel::new(sr, sb)
        .unwrap()
        .with_sigma_signature(ss)
        .unwrap();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(77);
    for (pose, l, mount) in cases {
        let model = model.clone().with_robot_from_sensor(mount).unwrap();
        let z0 = model.predict(&pose, &l);
        let mut er = Vec::with_capacity(n);
        let mut eb = Vec::with_capacity(n);
        let mut es = Vec::with_capacity(n);
        for _ in 0..n {
            let z = model.sample(&pose, &l, &mut rng);
            assert!(z.bearing > -PI && z.bearing <= PI);
            er.push((z.range - z0.range) / sr);
            eb.push(angle_diff(z.bearing, z0.bearing) / sb);
            if let (Some(s), Some(s0)) = (z.signature, l.signature) {
                es.push((s - s0) / ss);
            }
        }
        let mut wrong: Vec<f64> = er.iter().map(|e| e * sr / (sr * sr)).collect();
        assert!(ks_statistic(&mut wrong, std_normal_cdf) > 10.0 * crit);
        for (name, xs) in [
            ("range", &mut er),
            ("bearing", &mut eb),
            ("signature", &mut es),
        ] {
            if xs.is_empty() {
                continue;
            }
            let d = ks_statistic(xs, std_normal_cdf);
            assert!(d < crit, "{name}: D = {d} ≥ {crit} for {l:?}");
        }
    }
}

/// Sampler against density: for z ~ the model, ln q(z) = −ln(2π σ_r σ_φ) − χ²₂/2, so
/// E[ln q] = −ln(2π σ_r σ_φ) − 1 and Var[ln q] = 1. n = 40000: 4 SE = 4/√n = 0.02.
/// A sampler or a density with σ² in place of σ moves the mean by ≥ ln(1/σ) ≫ 0.02.
#[test]
fn sampler_matches_density() {
    let model = LandmarkModel::new(0.15, 0.03).unwrap();
    let pose = Pose2::new(-1.0, 2.0, -3.0).unwrap();
    let l = Landmark::new(1, -6.0, 2.3);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(5);
    let n = 40_000;
    let lls: Vec<f64> = (0..n)
        .map(|_| {
            let z = model.sample(&pose, &l, &mut rng);
            model.log_likelihood_known(&pose, &z, &l)
        })
        .collect();
    let mean = lls.iter().sum::<f64>() / n as f64;
    let var = lls.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
    let want = -(TAU * 0.15 * 0.03).ln() - 1.0;
    assert!(
        (mean - want).abs() < 4.0 / (n as f64).sqrt(),
        "{mean} vs {want}"
    );
    // Var of a sample variance of ½χ²₂ (an Exp(1) shifted): Var(s²) ≈ (μ₄ − σ⁴)/n = 8/n;
    // 4 SE = 4·√(8/n) = 0.057.
    assert!((var - 1.0).abs() < 4.0 * (8.0 / n as f64).sqrt(), "{var}");
}

/// Table 6.5 in distribution (`probrob.md` §7.2): 2e5 poses from one measurement; the model's
/// prediction from each pose reproduces the measurement with residuals N(0, σ²).
/// Means |·| < 4σ/√N; stds within 4σ/√(2N) (0.63 %); KS at α = 1e-3 (D_crit = 0.00436).
#[test]
fn sample_pose_reproduces_the_measurement_in_distribution() {
    let (sr, sb) = (0.1, 0.05);
    let noise = RangeBearingNoise::new(sr, sb).unwrap();
    let lm = DVec2::new(1.0, -2.0);
    let z = RangeBearing::new(4.0, 0.7);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(65);
    let n = 200_000;
    let crit = KS_1E3 / (n as f64).sqrt();
    let mut er = Vec::with_capacity(n);
    let mut eb = Vec::with_capacity(n);
    for _ in 0..n {
        let p = noise.sample_sensor_pose(lm, &z, &mut rng).unwrap();
        let (r, phi) = predict(&p, lm);
        er.push((r - z.range) / sr);
        eb.push(angle_diff(phi, z.bearing) / sb);
    }
    for (name, xs) in [("range", &mut er), ("bearing", &mut eb)] {
        let mean = xs.iter().sum::<f64>() / n as f64;
        let sd = (xs.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt();
        assert!(mean.abs() < 4.0 / (n as f64).sqrt(), "{name} mean {mean}");
        assert!(
            (sd - 1.0).abs() < 4.0 / (2.0 * n as f64).sqrt(),
            "{name} sd {sd}"
        );
        let d = ks_statistic(xs, std_normal_cdf);
        assert!(d < crit, "{name}: D = {d}");
    }
}

/// At r = σ_r = 0.1 the redraw of r̂ ≤ 0 matters: the bearing residuals are still N(0, σ_φ²)
/// (without the redraw, Φ(−1) = 15.8 % of them are off by ≈ π), and r̂(x) follows N(r, σ_r²)
/// truncated to (0, ∞). n = 50000, α = 1e-3, D_crit = 0.00872.
#[test]
fn sample_pose_redraws_nonpositive_ranges() {
    let (sr, sb) = (0.1, 0.05);
    let noise = RangeBearingNoise::new(sr, sb).unwrap();
    let lm = DVec2::new(0.0, 0.0);
    let z = RangeBearing::new(0.1, -2.0);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(66);
    let n = 50_000;
    let crit = KS_1E3 / (n as f64).sqrt();
    let mut ranges = Vec::with_capacity(n);
    let mut eb = Vec::with_capacity(n);
    for _ in 0..n {
        let p = noise.sample_sensor_pose(lm, &z, &mut rng).unwrap();
        let (r, phi) = predict(&p, lm);
        ranges.push(r);
        eb.push(angle_diff(phi, z.bearing) / sb);
    }
    let far = eb.iter().filter(|e| e.abs() * sb > 1.0).count();
    assert_eq!(far, 0, "{far} bearing residuals > 1 rad");
    let d = ks_statistic(&mut eb, std_normal_cdf);
    assert!(d < crit, "bearing D = {d}");
    let p0 = std_normal_cdf(-z.range / sr);
    let truncated = |x: f64| ((std_normal_cdf((x - z.range) / sr) - p0) / (1.0 - p0)).max(0.0);
    let d = ks_statistic(&mut ranges, truncated);
    assert!(d < crit, "range D = {d}");
    // Power: against the untruncated normal the same ranges fail (D ≈ Φ(−1) = 0.16).
    assert!(ks_statistic(&mut ranges, |x| std_normal_cdf((x - z.range) / sr)) > crit);
}

/// ESS = (Σ w)² / Σ w² from log-weights.
fn ess(log_weights: &[f64]) -> f64 {
    let max = log_weights
        .iter()
        .copied()
        .fold(f64::NEG_INFINITY, f64::max);
    let (s1, s2) = log_weights.iter().fold((0.0, 0.0), |(a, b), &l| {
        let w = (l - max).exp();
        (a + w, b + w * w)
    });
    s1 * s1 / s2
}

/// Done-when of issue 4: frames with one deliberately wrong landmark id each. The plain model
/// collapses the weights (ESS ≈ 1), the robust option keeps them usable: ESS well above 1 and
/// close to the ESS of the same frame with the wrong detection removed.
///
/// Setup: 6 landmarks with MRCLAM's ids 6–11, N = 2000 particles drawn around the truth
/// (σ_xy = 0.1 m, σ_θ = 0.03 rad, a filter's predicted cloud), σ_r = 0.1 m, σ_φ = 0.05 rad,
/// 20 frames from fixed seeds; each frame's detection 0 carries the id of another landmark.
#[test]
fn robust_option_survives_a_wrong_id_per_frame() {
    let landmarks: Vec<Landmark> = [
        (2.0, 1.0),
        (5.0, -1.0),
        (4.0, 3.0),
        (-1.0, 4.0),
        (-3.0, -2.0),
        (1.0, -4.0),
    ]
    .iter()
    .enumerate()
    .map(|(i, &(x, y))| Landmark::new(6 + i as u32, x, y))
    .collect();
    let map = LandmarkMap::new(landmarks).unwrap();
    let sensor = SensorSpec::new(10.0, TAU, 0.0).unwrap();
    let plain = LandmarkModel::new(0.1, 0.05)
        .unwrap()
        .with_sensor(sensor)
        .unwrap();
    let robust = plain.clone().with_robust(0.1).unwrap();
    let truth = Pose2::new(0.5, 0.2, 0.3).unwrap();
    let n = 2000;
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(2024);
    let mut min_robust = f64::INFINITY;
    let mut max_plain: f64 = 0.0;
    let mut min_robust_abs = f64::INFINITY;
    for _frame in 0..20 {
        let mut x = Vec::with_capacity(n);
        let mut y = Vec::with_capacity(n);
        let mut theta = Vec::with_capacity(n);
        for _ in 0..n {
            let (a, b, c): (f64, f64, f64) = (
                StandardNormal.sample(&mut rng),
                StandardNormal.sample(&mut rng),
                StandardNormal.sample(&mut rng),
            );
            x.push(truth.x() + 0.1 * a);
            y.push(truth.y() + 0.1 * b);
            theta.push(truth.theta() + 0.03 * c);
        }
        let mut frame: Vec<Detection> = map
            .landmarks()
            .iter()
            .map(|l| Detection::known(l.id, plain.sample(&truth, l, &mut rng)))
            .collect();
        let wrong = map.landmarks()[1 + rng.random_range(0..5)].id;
        frame[0].id = Some(wrong);
        let mut lw_plain = vec![0.0; n];
        plain
            .accumulate_log_likelihood(&frame, &map, &x, &y, &theta, &mut lw_plain)
            .unwrap();
        let mut lw_robust = vec![0.0; n];
        robust
            .accumulate_log_likelihood(&frame, &map, &x, &y, &theta, &mut lw_robust)
            .unwrap();
        let mut lw_clean = vec![0.0; n];
        robust
            .accumulate_log_likelihood(&frame[1..], &map, &x, &y, &theta, &mut lw_clean)
            .unwrap();
        let (e_plain, e_robust, e_clean) = (ess(&lw_plain), ess(&lw_robust), ess(&lw_clean));
        min_robust = min_robust.min(e_robust / e_clean);
        min_robust_abs = min_robust_abs.min(e_robust);
        max_plain = max_plain.max(e_plain);
        assert!(
            e_robust > 50.0,
            "robust ESS {e_robust} (clean {e_clean}, plain {e_plain})"
        );
        assert!(
            e_robust > 0.5 * e_clean,
            "robust ESS {e_robust} vs clean {e_clean}"
        );
    }
    eprintln!(
        "N = {n}: plain ESS at most {max_plain:.2}; robust ESS at least {min_robust_abs:.0}, robust/clean ratio at least {min_robust:.3}"
    );
    // The test has power: the plain model's ESS collapses on every frame.
    assert!(max_plain < 5.0, "plain ESS up to {max_plain}");
    assert!(min_robust > 0.5, "{min_robust}");
}

/// Particle cloud against the linearised Gaussian: measurements of a landmark from poses drawn
/// from N(μ, Σ) have covariance ≈ H Σ Hᵀ + Q (H from `jacobian`, with a sensor mount), checked
/// with the normalised covariance error of `probrob.md` §10 item 4:
/// |C − P|_ij / √(P_ii P_jj) < 4.5·√((1 + ρ_ij²)/N), N = 4e5. Σ = 1e-4·I keeps the
/// linearisation bias (O(σ²/r) ≈ 2e-5 relative) far below the ≈ 0.7 % tolerance.
/// Power: a Jacobian without the mount's lever arm misses the θ coupling and fails.
#[test]
fn measurement_covariance_matches_linearisation() {
    let mount = Pose2::new(0.4, 0.2, 0.1).unwrap();
    let (sr, sb) = (0.01, 0.005);
    let model = LandmarkModel::new(sr, sb)
        .unwrap()
        .with_robot_from_sensor(mount)
        .unwrap();
    let mu = Pose2::new(1.0, 2.0, 0.3).unwrap();
    let l = Landmark::new(1, 4.0, 6.0);
    let s = 0.01; // pose standard deviation in x, y, θ
    let n = 400_000;
    let z0 = model.predict(&mu, &l);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(31);
    let (mut s_r, mut s_b, mut s_rr, mut s_bb, mut s_rb) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for _ in 0..n {
        let e: [f64; 3] = std::array::from_fn(|_| StandardNormal.sample(&mut rng));
        let p = Pose2::new_unchecked(mu.x() + s * e[0], mu.y() + s * e[1], mu.theta() + s * e[2]);
        let z = model.sample(&p, &l, &mut rng);
        let (dr, db) = (z.range - z0.range, angle_diff(z.bearing, z0.bearing));
        s_r += dr;
        s_b += db;
        s_rr += dr * dr;
        s_bb += db * db;
        s_rb += dr * db;
    }
    let nf = n as f64;
    let c = [
        [
            s_rr / nf - (s_r / nf).powi(2),
            s_rb / nf - s_r * s_b / (nf * nf),
        ],
        [0.0, s_bb / nf - (s_b / nf).powi(2)],
    ];
    let check = |h: &mcl_geometry::DMat3| -> bool {
        // P = H Σ Hᵀ + Q over the (r, φ) rows.
        let mut p = [[0.0; 2]; 2];
        for a in 0..2 {
            for b in 0..2 {
                p[a][b] = (0..3)
                    .map(|k| h.col(k)[a] * h.col(k)[b] * s * s)
                    .sum::<f64>();
            }
        }
        p[0][0] += sr * sr;
        p[1][1] += sb * sb;
        [(0, 0), (0, 1), (1, 1)].iter().all(|&(a, b)| {
            let scale = (p[a][a] * p[b][b]).sqrt();
            let rho = p[a][b] / scale;
            (c[a][b] - p[a][b]).abs() / scale < 4.5 * ((1.0 + rho * rho) / nf).sqrt()
        })
    };
    let h = model.jacobian(&mu, &l).unwrap();
    assert!(check(&h), "C = {c:?}, H = {h:?}");
    let no_lever = mcl_likelihood::measurement_jacobian(
        &mu,
        &Pose2::new(0.0, 0.0, 0.1).unwrap(),
        l.landmark_in_world,
    )
    .unwrap();
    assert!(
        !check(&no_lever),
        "the test has no power against a missing lever arm"
    );
}

/// Sampler against density for a common bearing error: frames of three detections drawn by
/// `sample_frame` (one common offset per frame) scored by the frame density. The six
/// residuals are jointly Gaussian, so ln p(frame) = −½ ln((2π)⁶ det Σ) − χ²₆/2 with
/// det Σ = σ_r⁶ · σ_φ⁴ (σ_φ² + 3τ²): E = that constant − 3, Var = 3. n = 20000 frames: 4 SE of
/// the mean = 4·√(3/n) = 0.049; of the sample variance, Y = χ²₆/2 has μ₄ = 5·Var² = 45, so
/// SE ≈ √((45 − 9)/n) = 0.042 and 4 SE = 0.17.
/// Power: frames drawn with independent bearings of the same marginal variance (the option
/// ignored by the sampler) have E[Mahalanobis] = 3(σ²+τ²)(σ²+2τ²)/(σ²(σ²+3τ²)) = 6.92
/// instead of 3, a mean lower by 1.96 (160 SE); the test asks for > 1.
#[test]
fn common_bearing_sampler_matches_density() {
    let (sr, sb, tau) = (0.1, 0.02, 0.03);
    let model = LandmarkModel::new(sr, sb)
        .unwrap()
        .with_common_bearing(tau)
        .unwrap();
    let independent = LandmarkModel::new(sr, sb.hypot(tau)).unwrap();
    let map = LandmarkMap::new(vec![
        Landmark::new(1, 3.0, 1.0),
        Landmark::new(2, -2.0, 4.0),
        Landmark::new(3, 1.0, -5.0),
    ])
    .unwrap();
    let pose = Pose2::new(0.2, -0.1, 0.3).unwrap();
    let n = 20_000;
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(31);
    let mut frame = Vec::new();
    let mut score = |sampler: &LandmarkModel, rng: &mut Xoshiro256PlusPlus| -> (f64, f64) {
        let mut lls = Vec::with_capacity(n);
        for _ in 0..n {
            frame.clear();
            sampler.sample_frame(&pose, &map, rng, &mut frame);
            assert_eq!(frame.len(), 3);
            lls.push(model.log_likelihood(&pose, &frame, &map).unwrap());
        }
        let mean = lls.iter().sum::<f64>() / n as f64;
        let var = lls.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
        (mean, var)
    };
    let (mean, var) = score(&model, &mut rng);
    let (s2, t2) = (sb * sb, tau * tau);
    let ln_det = 3.0 * (sr * sr).ln() + 2.0 * s2.ln() + (s2 + 3.0 * t2).ln();
    let want = -0.5 * (6.0 * TAU.ln() + ln_det) - 3.0;
    assert!(
        (mean - want).abs() < 4.0 * (3.0 / n as f64).sqrt(),
        "{mean} vs {want}"
    );
    assert!((var - 3.0).abs() < 0.17, "{var}");
    let (wrong, _) = score(&independent, &mut rng);
    assert!(want - wrong > 1.0, "{wrong} vs {want}");
}
