//! The single-precision batch samplers with angles past `mcl_math::SIN_COS_F32_MAX` (10⁴ rad,
//! where `sin_cos_f32` returns NaN): an unwrapped odometry rotation, a long velocity step,
//! and noise wide enough to carry the angle there. The results must be finite and, where the
//! angle is meaningful in `f32`, agree with the double-precision sampler's noise-free map.

use mcl_geometry::angle_diff;
use mcl_sampling::{
    MotionModel, OdometryControl, OdometryModel, Precision, VelocityControl, VelocityModel,
};
use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;

const N: usize = 300;

fn run<M: MotionModel>(model: &M, u: &M::Control) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let mut x: Vec<f64> = (0..N).map(|i| i as f64 * 0.01).collect();
    let mut y: Vec<f64> = (0..N).map(|i| -(i as f64) * 0.02).collect();
    let mut t: Vec<f64> = (0..N).map(|i| -3.1 + i as f64 * 0.0207).collect();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
    model.sample_batch(u, &mut x, &mut y, &mut t, &mut rng);
    (x, y, t)
}

fn all_finite(r: &(Vec<f64>, Vec<f64>, Vec<f64>)) -> bool {
    r.0.iter().chain(&r.1).chain(&r.2).all(|v| v.is_finite())
}

#[test]
fn odometry_single_is_finite_past_the_sin_cos_domain() {
    // rot1 = 2e4 + 0.3 rad (unwrapped), no noise: the same map as 0.3 rad + whole turns.
    let turns = (2e4 / std::f64::consts::TAU).round() * std::f64::consts::TAU;
    let quiet = OdometryModel::new([0.0; 4]).unwrap();
    for rot1 in [0.3 + turns, -0.3 - turns, 1e7, 1e12, 1e30] {
        let u = OdometryControl::from_increments(rot1, 0.25, -0.1).unwrap();
        let single = run(&quiet.with_precision(Precision::Single), &u);
        assert!(all_finite(&single), "rot1 {rot1}");
        assert!(
            all_finite(&run(&quiet, &u)),
            "rot1 {rot1}, double precision"
        );
        if rot1.abs() < 1e5 {
            // f32(rot1) is within 1e-3 rad of rot1 here (ulp 2⁻⁹ at 2e4): compare with the
            // double-precision map at that tolerance (0.25 m · 2e-3 rad = 5e-4 m).
            let double = run(&quiet, &u);
            for i in 0..N {
                let e = (single.0[i] - double.0[i]).hypot(single.1[i] - double.1[i]);
                assert!(e < 1e-3, "rot1 {rot1}, particle {i}: {e} m");
                assert!(angle_diff(single.2[i], double.2[i]).abs() < 2e-3);
            }
        }
    }
    // Noise wide enough to reach past 10⁴ rad: σ_rot1 = sqrt(α1)·|rot1| = 3000 rad.
    let wide = OdometryModel::new([9e6, 0.0, 0.0, 0.0])
        .unwrap()
        .with_precision(Precision::Single);
    let u = OdometryControl::from_increments(1.0, 0.25, 0.0).unwrap();
    assert!(all_finite(&run(&wide, &u)));
}

#[test]
fn velocity_single_is_finite_past_the_sin_cos_domain() {
    let quiet = VelocityModel::new([0.0; 6]).unwrap();
    // ω Δt / 2 = 1.5e4 rad, 5e6, 5e12 and 5e29 rad.
    for (w, dt) in [(10.0, 3000.0), (1e4, 1e3), (1e10, 1e3), (1e27, 1e3)] {
        let u = VelocityControl::new(0.5, w, dt).unwrap();
        let single = run(&quiet.with_precision(Precision::Single), &u);
        assert!(all_finite(&single), "ω {w}, Δt {dt}");
        assert!(
            all_finite(&run(&quiet, &u)),
            "ω {w}, Δt {dt}, double precision"
        );
        if w * dt < 1e5 {
            // The chord is |2v/ω·sin(ωΔt/2)| ≤ 0.1 m; f32(ωΔt/2) within 1e-3 rad of the f64.
            let double = run(&quiet, &u);
            for i in 0..N {
                let e = (single.0[i] - double.0[i]).hypot(single.1[i] - double.1[i]);
                assert!(e < 1e-3, "ω {w}, particle {i}: {e} m");
            }
        }
    }
    let wide = VelocityModel::new([0.0, 0.0, 0.0, 1.0, 0.0, 0.0])
        .unwrap()
        .with_precision(Precision::Single);
    // σ_ω = sqrt(α4)·|ω| = 10 rad/s over Δt = 3000 s: h reaches 1e5 rad.
    let u = VelocityControl::new(0.5, 10.0, 3000.0).unwrap();
    assert!(all_finite(&run(&wide, &u)));
}
