//! The batch samplers with extreme accepted controls and noise: angles past
//! `mcl_math::SIN_COS_F32_MAX` (10⁴ rad, where `sin_cos_f32` returns NaN) in single precision,
//! and past 2⁵⁰ rad (where the kernels' fast angle reduction stops being exact) in double. The
//! results must be finite with headings in (−π, π], and agree with the noise-free map where
//! the angle is meaningful; controls and noise beyond `MAX_CONTROL` / `MAX_NOISE` are refused.

use mcl_geometry::angle_diff;
use mcl_sampling::{
    MAX_CONTROL, MAX_NOISE, MotionModel, OdometryControl, OdometryModel, ParameterError, Precision,
    VelocityControl, VelocityModel,
};
use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
use std::f64::consts::{PI, TAU};

const N: usize = 300;

type Cloud = (Vec<f64>, Vec<f64>, Vec<f64>);

fn run<M: MotionModel>(model: &M, u: &M::Control) -> Cloud {
    let mut x: Vec<f64> = (0..N).map(|i| i as f64 * 0.01).collect();
    let mut y: Vec<f64> = (0..N).map(|i| -(i as f64) * 0.02).collect();
    let mut t: Vec<f64> = (0..N).map(|i| -3.1 + i as f64 * 0.0207).collect();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
    model.sample_batch(u, &mut x, &mut y, &mut t, &mut rng);
    (x, y, t)
}

/// Finite positions, headings in (−π, π].
fn sane(r: &Cloud) -> bool {
    r.0.iter().chain(&r.1).all(|v| v.is_finite()) && r.2.iter().all(|&t| t > -PI && t <= PI)
}

/// Both precisions of `model` give sane clouds for `u`; returns (single, double).
fn both<M: MotionModel + Copy + WithPrecision>(
    model: M,
    u: &M::Control,
    what: &str,
) -> (Cloud, Cloud) {
    let single = run(&model.single(), u);
    let double = run(&model, u);
    assert!(sane(&single), "{what}: single precision");
    assert!(sane(&double), "{what}: double precision");
    (single, double)
}

trait WithPrecision {
    fn single(self) -> Self;
}
impl WithPrecision for OdometryModel {
    fn single(self) -> Self {
        self.with_precision(Precision::Single)
    }
}
impl WithPrecision for VelocityModel {
    fn single(self) -> Self {
        self.with_precision(Precision::Single)
    }
}

#[test]
fn odometry_past_the_angle_domains() {
    // rot1 = 2e4 + 0.3 rad (unwrapped), no noise: the same map as 0.3 rad plus whole turns.
    let turns = (2e4 / TAU).round() * TAU;
    let quiet = OdometryModel::new([0.0; 4]).unwrap();
    for rot1 in [0.3 + turns, -0.3 - turns, 1e7, 1e12, 3e14, -MAX_CONTROL] {
        let u = OdometryControl::from_increments(rot1, 0.25, -0.1).unwrap();
        let (single, double) = both(quiet, &u, &format!("rot1 {rot1}"));
        // Against the noise-free map of rot1 mod τ (the exact remainder of the f64 rot1),
        // below 1e8 rad (beyond, the reductions' roundings, n·ulp(τ), reach 1e-8 rad).
        if rot1.abs() < 1e8 {
            let r = rot1.rem_euclid(TAU);
            let ur = OdometryControl::from_increments(r, 0.25, -0.1).unwrap();
            let want = run(&quiet, &ur);
            for (got, tol) in [(&single, 1e-6), (&double, 1e-9)] {
                for i in 0..N {
                    let e = (got.0[i] - want.0[i]).hypot(got.1[i] - want.1[i]);
                    assert!(e < tol, "rot1 {rot1}, particle {i}: {e} m");
                    assert!(angle_diff(got.2[i], want.2[i]).abs() < 4.0 * tol);
                }
            }
        }
    }
    // Noise wide enough to reach past 10⁴ rad (σ_rot1 = sqrt(α1)·|rot1| = 3000 rad), and the
    // largest accepted noise on the largest accepted control (σ ≈ 1e30).
    let wide = OdometryModel::new([9e6, 0.0, 0.0, 0.0]).unwrap();
    both(
        wide,
        &OdometryControl::from_increments(1.0, 0.25, 0.0).unwrap(),
        "σ 3000 rad",
    );
    let widest = OdometryModel::new([MAX_NOISE; 4]).unwrap();
    let u = OdometryControl::from_increments(MAX_CONTROL, MAX_CONTROL, -MAX_CONTROL).unwrap();
    both(widest, &u, "σ 1e30");
}

#[test]
fn velocity_past_the_angle_domains() {
    let quiet = VelocityModel::new([0.0; 6]).unwrap();
    // ω Δt / 2 = 1.5e4 rad, 5e6, 5e12 and 5e29 rad.
    for (w, dt) in [
        (10.0, 3000.0),
        (1e4, 1e3),
        (1e10, 1e3),
        (MAX_CONTROL, MAX_CONTROL),
    ] {
        let u = VelocityControl::new(0.5, w, dt).unwrap();
        let (single, double) = both(quiet, &u, &format!("ω {w}, Δt {dt}"));
        if w * dt < 1e5 {
            // The chord is |2v/ω·sin(ωΔt/2)| ≤ 0.1 m.
            for i in 0..N {
                let e = (single.0[i] - double.0[i]).hypot(single.1[i] - double.1[i]);
                assert!(e < 1e-3, "ω {w}, particle {i}: {e} m");
            }
        }
    }
    // σ_ω = sqrt(α4)·|ω| = 10 rad/s over Δt = 3000 s: h reaches 1e5 rad; and the largest
    // accepted noise and controls.
    let wide = VelocityModel::new([0.0, 0.0, 0.0, 1.0, 0.0, 0.0]).unwrap();
    both(
        wide,
        &VelocityControl::new(0.5, 10.0, 3000.0).unwrap(),
        "σ_ω 10",
    );
    let widest = VelocityModel::new([MAX_NOISE; 6]).unwrap();
    let u = VelocityControl::new(MAX_CONTROL, -MAX_CONTROL, MAX_CONTROL).unwrap();
    both(widest, &u, "σ 1e30");
}

#[test]
fn controls_and_noise_past_the_bounds_are_refused() {
    let big = MAX_CONTROL * 1.01;
    assert!(matches!(
        OdometryControl::from_increments(big, 0.0, 0.0),
        Err(ParameterError::ControlTooLarge { name: "rot1", .. })
    ));
    assert!(matches!(
        OdometryControl::from_increments(0.0, big, 0.0),
        Err(ParameterError::ControlTooLarge { name: "trans", .. })
    ));
    assert!(matches!(
        VelocityControl::new(0.0, -big, 1.0),
        Err(ParameterError::ControlTooLarge { name: "omega", .. })
    ));
    assert!(matches!(
        VelocityControl::new(1.0, 0.0, big),
        Err(ParameterError::InvalidDt { .. })
    ));
    let e = OdometryModel::new([0.0, MAX_NOISE * 1.01, 0.0, 0.0]).unwrap_err();
    assert!(matches!(
        e,
        ParameterError::InvalidNoise { name: "alpha2", .. }
    ));
    assert!(e.to_string().contains("1e30"), "{e}");
    let e = VelocityControl::new(2e15, 0.0, 1.0).unwrap_err();
    assert!(
        e.to_string().contains("control v is 2000000000000000"),
        "{e}"
    );
    assert!(e.to_string().contains("1e15"), "{e}");
}

#[test]
fn velocity_density_is_finite_for_extreme_steps() {
    // dt⁴ underflows below about 1e-77 s: the pose-space density's Jacobian term used to be
    // ln 0 (a density of +∞); from → from and a sampled successor, tiny and huge Δt.
    use mcl_geometry::Pose2;
    let model = VelocityModel::new([0.01; 6]).unwrap();
    let from = Pose2::new(1.0, 2.0, 0.3).unwrap();
    for dt in [1e-300, 1e-90, 1e-78, 1e-3, 1.0, 1e15] {
        let u = VelocityControl::new(0.5, 0.2, dt).unwrap();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
        let to = model.sample(&from, &u, &mut rng);
        for p in [from, to] {
            let d = model.log_density(&from, &u, &p);
            assert!(d.is_finite(), "Δt {dt}: {d}");
        }
    }
}
