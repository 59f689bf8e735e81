//! Statistical tests of the three course-notes models (FreePoint2, OmniPose, UnicycleEuler),
//! through the batch path: KS of a standardised channel and cloud vs `propagate`.
//!
//! Their state update is linear in the noise, so `propagate` is exact for a fixed start and the
//! §10 item 4 bound applies without a linearisation bias.

mod common;

use common::*;
use mcl_geometry::{DMat3, Pose2, PoseGaussian, angle_diff};
use mcl_sampling::{
    FreePoint2, MotionModel, OmniControl, OmniPose, PointControl, UnicycleEuler, VelocityControl,
};
use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;

const N: usize = 200_000;

fn cloud<M: MotionModel>(model: &M, u: &M::Control, start: Pose2, seed: u64) -> [Vec<f64>; 3] {
    let (mut x, mut y, mut t) = (
        vec![start.x(); N],
        vec![start.y(); N],
        vec![start.theta(); N],
    );
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    model.sample_batch(u, &mut x, &mut y, &mut t, &mut rng);
    [x, y, t]
}

/// Cloud covariance vs `propagate` with the §10 item 4 metric over the entries with P_ii > 0
/// (a point model leaves θ fixed: its θ row is zero on both sides and is compared exactly).
fn check<M: MotionModel>(model: &M, u: &M::Control, start: Pose2, seed: u64, label: &str) {
    let c = cloud(model, u, start, seed);
    let (m, cov) = cloud_mean_cov(&c[0], &c[1], &c[2]);
    let prior = PoseGaussian::from_variances(start, [0.0; 3]).unwrap();
    let lin = model.propagate(&prior, u);
    let d = [
        m[0] - lin.mean.x(),
        m[1] - lin.mean.y(),
        angle_diff(m[2], lin.mean.theta()),
    ];
    let live: Vec<usize> = (0..3).filter(|&i| lin.cov.col(i)[i] > 0.0).collect();
    for i in 0..3 {
        if live.contains(&i) {
            // 4.5 standard errors of the mean.
            let se = (lin.cov.col(i)[i] / N as f64).sqrt();
            assert!(d[i].abs() < 4.5 * se, "{label}: mean[{i}] off by {}", d[i]);
        } else {
            // 1e-9 rad: the circular mean sums 2e5 sines and cosines (round-off ~N·ε ≈ 2e-11).
            assert!(
                d[i].abs() < 1e-9 && cov[i][i] < 1e-18,
                "{label}: channel {i} should be fixed"
            );
        }
    }
    // Restrict the metric to the live block.
    let mut p = DMat3::IDENTITY;
    let mut cl = [[0.0; 3]; 3];
    for r in 0..3 {
        for q in 0..3 {
            cl[r][q] = if r == q { 1.0 } else { 0.0 };
        }
    }
    let mut pc = p.to_cols_array_2d();
    for &r in &live {
        for &q in &live {
            pc[q][r] = lin.cov.col(q)[r];
            cl[r][q] = cov[r][q];
        }
    }
    p = DMat3::from_cols_array_2d(&pc);
    let ratio = linearisation_ratio(&cl, &p, N);
    assert!(
        ratio < 1.0,
        "{label}: normalised covariance error {ratio} × the bound"
    );
}

#[test]
fn clouds_match_propagation() {
    let start = Pose2::new(1.0, -2.0, 0.7).unwrap();
    let pu = PointControl::new(1.0, -0.5, 0.5).unwrap();
    check(
        &FreePoint2::with_state_noise([0.01, 0.02]).unwrap(),
        &pu,
        start,
        1,
        "point/state",
    );
    check(
        &FreePoint2::with_action_noise([0.04, 0.01]).unwrap(),
        &pu,
        start,
        2,
        "point/action",
    );
    let ou = OmniControl::new(1.0, -0.5, 0.8, 0.5).unwrap();
    check(
        &OmniPose::with_state_noise([0.01, 0.02, 0.005]).unwrap(),
        &ou,
        start,
        3,
        "omni/state",
    );
    check(
        &OmniPose::with_action_noise([0.04, 0.01, 0.02]).unwrap(),
        &ou,
        start,
        4,
        "omni/action",
    );
    let eu = VelocityControl::new(1.0, 0.8, 0.5).unwrap();
    check(
        &UnicycleEuler::with_state_noise([0.01, 0.02, 0.005]).unwrap(),
        &eu,
        start,
        5,
        "euler/state",
    );
    check(
        &UnicycleEuler::with_action_noise([0.04, 0.01]).unwrap(),
        &eu,
        start,
        6,
        "euler/action",
    );
}

#[test]
fn noise_space_ks_and_variance_power() {
    // Euler with action noise: v̂ = (displacement along θ)/Δt, ω̂ = angle_diff(θ', θ)/Δt.
    let m = [0.04, 0.01];
    let model = UnicycleEuler::with_action_noise(m).unwrap();
    let u = VelocityControl::new(1.0, 0.8, 0.5).unwrap();
    let start = Pose2::new(1.0, -2.0, 3.0).unwrap(); // θ' crosses +π for most samples
    let c = cloud(&model, &u, start, 7);
    let (s, co) = start.theta().sin_cos();
    let zv: Vec<f64> = (0..N)
        .map(|i| (((c[0][i] - 1.0) * co + (c[1][i] + 2.0) * s) / 0.5 - 1.0) / m[0].sqrt())
        .collect();
    let zw: Vec<f64> = (0..N)
        .map(|i| (angle_diff(c[2][i], 3.0) / 0.5 - 0.8) / m[1].sqrt())
        .collect();
    // KS: α = 1e-3, critical value 1.9495/√N = 0.004359 at N = 2e5.
    let crit = ks_critical_1e3(N);
    assert!(ks_standard_normal(zv.clone()) < crit);
    assert!(ks_standard_normal(zw) < crit);
    // Power: had the sampler used the variance 0.04 as the std (σ 0.04 instead of 0.2), the
    // standardised channel would be 0.2·z: D ≈ 0.4.
    let bug: Vec<f64> = zv.iter().map(|z| z * m[0].sqrt()).collect();
    assert!(ks_standard_normal(bug) > 10.0 * crit);
    // Headings wrapped.
    assert!(
        c[2].iter()
            .all(|&a| a > -std::f64::consts::PI && a <= std::f64::consts::PI)
    );
}
