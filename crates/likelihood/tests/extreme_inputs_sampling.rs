//! Accepted but extreme inputs to the samplers, the prediction and its Jacobian, association
//! and the map: each test pins a case an adversarial probe found to give a NaN, an infinity, a
//! wrong value or a misleading error, and checks what the crate now gives. Every test failed
//! before its fix.

use mcl_geometry::{DVec2, Pose2, angle_diff, wrap_angle};
use mcl_likelihood::{
    Detection, Landmark, LandmarkMap, LandmarkModel, LikelihoodError, MeasurementModel, ModelError,
    RangeBearing, RangeBearingNoise, RangeMeasure, SIGMA_MAX, SamplePoseError,
    measurement_jacobian, predict,
};
use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
use std::f64::consts::FRAC_PI_2;

fn rng() -> Xoshiro256PlusPlus {
    Xoshiro256PlusPlus::seed_from_u64(7)
}

/// Catches: `sample_sensor_pose` added the measured bearing unwrapped, `γ̂ + π − φ̂`; for
/// φ = 1e300 (or 1e17) rad γ̂ + π is lost in the sum, so every pose got the same heading
/// whatever its direction γ̂ from the landmark, and the pose did not reproduce the measurement
/// (off by up to π). The bearing is now wrapped first (the identity on (−π, π]).
#[test]
fn sample_pose_wraps_a_huge_bearing_first() {
    let noise = RangeBearingNoise::new(0.0, 0.0).unwrap();
    let mut rng = rng();
    let lm = DVec2::new(1.0, 2.0);
    for phi in [1e300, -1e17, 1e10] {
        let z = RangeBearing::new(3.0, phi);
        for _ in 0..50 {
            let pose = noise.sample_sensor_pose(lm, &z, &mut rng).unwrap();
            let (r_hat, phi_hat) = predict(&pose, lm);
            // 1e-12: a few operations on numbers of size ≤ 10.
            assert!((r_hat - 3.0).abs() < 1e-12, "{r_hat}");
            let e = angle_diff(phi_hat, wrap_angle(phi));
            assert!(e.abs() < 1e-12, "φ = {phi}: residual {e}");
        }
    }
}

/// Catches: `RangeBearingNoise` accepted any finite σ; with σ = 1e308, σ·N(0, 1) overflows
/// and `sample_measurement` gave an infinite range (about 1 draw in 5), `sample_sensor_pose`
/// an infinite pose. σ is now bounded by `SIGMA_MAX` with an error naming the parameter, and
/// the bound itself samples finite values.
#[test]
fn noise_sigma_beyond_sigma_max_is_an_error() {
    for (r, b, name) in [(1e308, 0.0, "sigma_range"), (0.0, 2e150, "sigma_bearing")] {
        let e = RangeBearingNoise::new(r, b).unwrap_err();
        assert!(
            matches!(e, ModelError::InvalidSigma { name: n, .. } if n == name),
            "{e}"
        );
    }
    let e = RangeBearingNoise::new(0.1, 0.1)
        .unwrap()
        .with_sigma_signature(f64::MAX)
        .unwrap_err();
    assert!(e.to_string().starts_with("sigma_signature is"), "{e}");
    let noise = RangeBearingNoise::new(SIGMA_MAX, SIGMA_MAX)
        .unwrap()
        .with_sigma_signature(SIGMA_MAX)
        .unwrap();
    let mut rng = rng();
    for _ in 0..200 {
        let z =
            noise.sample_measurement(&Pose2::IDENTITY, DVec2::new(3.0, 4.0), Some(1.0), &mut rng);
        assert!(z.range.is_finite() && z.bearing.is_finite(), "{z:?}");
        assert!(z.signature.unwrap().is_finite(), "{z:?}");
        let p = noise
            .sample_sensor_pose(DVec2::new(3.0, 4.0), &RangeBearing::new(1.0, 0.1), &mut rng)
            .unwrap();
        assert!(p.is_finite(), "{p:?}");
    }
}

/// Catches: a landmark at 1.7e308 m measured at range 1e308 gave `Ok` with an infinite pose
/// (`sample_sensor_pose`, `sample_pose_from`) and `sample_pose` a `Some` of it (about half of
/// the draws). Such a draw is now `SamplePoseError::PoseOverflow` (`None` from `sample_pose`).
#[test]
fn a_pose_beyond_f64_max_is_an_error() {
    let noise = RangeBearingNoise::new(0.1, 0.1).unwrap();
    let model = LandmarkModel::new(0.1, 0.1).unwrap();
    let l = Landmark::new(6, 1.7e308, 0.0);
    let map = LandmarkMap::new(vec![l]).unwrap();
    let z = RangeBearing::new(1e308, 0.1);
    let frame = [Detection::known(6, z)];
    let mut rng = rng();
    let (mut overflows, mut finite) = (0, 0);
    for _ in 0..100 {
        for r in [
            noise.sample_sensor_pose(l.landmark_in_world, &z, &mut rng),
            model.sample_pose_from(&l, &z, &mut rng),
        ] {
            match r {
                Ok(p) => {
                    assert!(p.is_finite(), "{p:?}");
                    finite += 1;
                }
                Err(e) => {
                    assert_eq!(e, SamplePoseError::PoseOverflow { range: 1e308 });
                    assert!(e.to_string().contains("is not finite"), "{e}");
                    overflows += 1;
                }
            }
        }
        if let Some(p) = model.sample_pose(&frame, &map, &mut rng) {
            assert!(p.is_finite(), "{p:?}");
        }
    }
    assert!(overflows > 0 && finite > 0, "{overflows} {finite}");
}

/// Catches: with depth ranges `sample_pose_from` reported the distance `d / cos φ`, not the
/// measured depth: a depth of 1e300 at φ = π/2 (cos φ = 6e-17) was "measured range is inf;
/// it must be finite", and a depth of −5 was reported as −5/cos φ. Now the overflow is
/// `PoseOverflow` and both name the depth given.
#[test]
fn depth_pose_errors_name_the_measured_depth() {
    let model = LandmarkModel::new(0.1, 0.1)
        .unwrap()
        .with_range_measure(RangeMeasure::Depth);
    let l = Landmark::new(6, 3.0, 4.0);
    let mut rng = rng();
    let e = model
        .sample_pose_from(&l, &RangeBearing::new(1e300, FRAC_PI_2), &mut rng)
        .unwrap_err();
    assert_eq!(e, SamplePoseError::PoseOverflow { range: 1e300 });
    let e = model
        .sample_pose_from(&l, &RangeBearing::new(-5.0, 0.5), &mut rng)
        .unwrap_err();
    assert_eq!(e, SamplePoseError::InvalidRange { range: -5.0 });
    // The largest σ_r at a near-90° bearing still samples (σ_r / cos φ ≈ 1.6e166).
    let wide = LandmarkModel::new(SIGMA_MAX, 0.1)
        .unwrap()
        .with_range_measure(RangeMeasure::Depth);
    let p = wide
        .sample_pose_from(&l, &RangeBearing::new(5.0, FRAC_PI_2), &mut rng)
        .unwrap();
    assert!(p.is_finite(), "{p:?}");
}

/// Catches: `measurement_jacobian` divided by q = |d|² as computed: for |d| = 3e-162 q is
/// subnormal and H was 5 % off (∂r̂/∂x = −0.954, not −1); from |d| ≈ 1.5e-162 down (q = 0)
/// and beyond ≈ 1.3e154 m (q = ∞) it returned `None`, which the doc reserved for a landmark
/// on the sensor. Now d is scaled by a power of two; `None` only where an entry overflows.
#[test]
fn jacobian_for_tiny_and_huge_distances() {
    for d in [3e-162, 1e-170, 1e-300, 1e155, 1e300] {
        let h = measurement_jacobian(&Pose2::IDENTITY, &Pose2::IDENTITY, DVec2::new(0.0, d))
            .unwrap_or_else(|| panic!("None at |d| = {d}"));
        // d = (0, d): ∂r̂/∂y = −1, ∂φ̂/∂x = 1/d, ∂φ̂/∂θ = −1, the rest 0.
        assert_eq!(h.col(1)[0], -1.0, "|d| = {d}");
        let want = 1.0 / d;
        // 1e-15: the rescaled entry is one division of exact powers of two, a few ulps at most;
        // the old subnormal q was 5 % off.
        assert!(
            ((h.col(0)[1] - want) / want).abs() < 1e-15,
            "{} vs {want}",
            h.col(0)[1]
        );
        assert_eq!((h.col(0)[0], h.col(1)[1], h.col(2)[1]), (0.0, 0.0, -1.0));
    }
    // Ordinary distances keep their bits (the closed form: d = (3, 4), q = 25).
    let h = measurement_jacobian(&Pose2::IDENTITY, &Pose2::IDENTITY, DVec2::new(3.0, 4.0)).unwrap();
    assert_eq!((h.col(0)[0], h.col(0)[1]), (-3.0 / 5.0, 4.0 / 25.0));
    // 1/|d| beyond f64::MAX, and the landmark on the sensor.
    assert!(
        measurement_jacobian(&Pose2::IDENTITY, &Pose2::IDENTITY, DVec2::new(1e-320, 0.0)).is_none()
    );
    assert!(measurement_jacobian(&Pose2::IDENTITY, &Pose2::IDENTITY, DVec2::ZERO).is_none());
}

/// Catches: `predict` took √(Δx² + Δy²), ∞ for a landmark 1e200 m away (`sample_measurement`
/// and `sample_frame` gave infinite ranges), and for a difference beyond f64::MAX the bearing
/// of (∞, ∞). It now uses the halved difference where the squares overflow.
#[test]
fn predict_far_landmarks() {
    let (r, phi) = predict(&Pose2::IDENTITY, DVec2::new(1e200, -1e200));
    assert_eq!(r, 2f64.sqrt() * 1e200);
    // 1e-15: an atan2 of the halved difference, within 2 ulp of −π/4 (ulp 1.1e-16).
    assert!((phi + std::f64::consts::FRAC_PI_4).abs() < 1e-15, "{phi}");
    let (r, phi) = predict(
        &Pose2::new(1.7e308, 0.0, 0.0).unwrap(),
        DVec2::new(1.7e308, 1.7e308),
    );
    assert_eq!((r, phi), (1.7e308, FRAC_PI_2));
    let noise = RangeBearingNoise::new(0.0, 0.0).unwrap();
    let z = noise.sample_measurement(&Pose2::IDENTITY, DVec2::new(1e200, 0.0), None, &mut rng());
    assert_eq!((z.range, z.bearing), (1e200, 0.0));
}

/// Catches: a map whose bounding box has an area beyond f64::MAX (spans 1e160 m × 1e160 m,
/// or 1e300 × 1e10) built an infinite grid cell, so 1/cell = 0 and a query of infinite radius
/// computed (−∞ − origin)·0 = NaN and visited nothing: `sample_frame` with an unbounded sensor
/// (the default) saw no landmark at all (and, before the `predict` fix, gave the far one an
/// infinite range).
#[test]
fn huge_maps_answer_infinite_radius_queries() {
    for far in [(1e160, 1e160), (1e300, 1e10), (-1.7e308, 1.7e308)] {
        let map = LandmarkMap::new(vec![
            Landmark::new(1, 0.0, 0.0),
            Landmark::new(2, far.0, far.1),
            Landmark::new(3, 1.0, 0.0),
        ])
        .unwrap();
        let mut n = 0;
        map.for_each_within(DVec2::ZERO, f64::INFINITY, |_, _| n += 1);
        assert_eq!(n, 3, "{far:?}");
        let mut near = Vec::new();
        map.for_each_within(DVec2::ZERO, 2.0, |_, l| near.push(l.id.0));
        near.sort_unstable();
        assert_eq!(near, [1, 3], "{far:?}");
    }
    let map = LandmarkMap::new(vec![
        Landmark::new(1, 3.0, 4.0),
        Landmark::new(2, 1e160, 1e160),
    ])
    .unwrap();
    let mut out = Vec::new();
    LandmarkModel::new(0.1, 0.1).unwrap().sample_frame(
        &Pose2::IDENTITY,
        &map,
        &mut rng(),
        &mut out,
    );
    assert_eq!(out.len(), 2, "{out:?}");
    assert!(
        out.iter().all(|d| d.measurement.range.is_finite()),
        "{out:?}"
    );
}

/// Catches: `log_likelihood_detection` returns a `Result` but did not check the measurement:
/// a NaN range scored `Ok(NaN)` for a known detection and `Ok(` the outlier floor `)` for an
/// unknown one. It now gives `NonFiniteMeasurement`, as the frame functions do.
#[test]
fn log_likelihood_detection_rejects_non_finite_measurements() {
    let map = LandmarkMap::new(vec![Landmark::new(6, 3.0, 4.0)]).unwrap();
    let model = LandmarkModel::new(0.1, 0.1).unwrap();
    for d in [
        Detection::known(6, RangeBearing::new(f64::NAN, 0.9)),
        Detection::unknown(RangeBearing::new(f64::NAN, 0.9)),
        Detection::unknown(RangeBearing::new(5.0, f64::INFINITY)),
        Detection::unknown(RangeBearing::new(5.0, 0.9).with_signature(f64::NAN)),
    ] {
        let e = model
            .log_likelihood_detection(&Pose2::IDENTITY, &d, &map)
            .unwrap_err();
        assert!(
            matches!(e, LikelihoodError::NonFiniteMeasurement { index: 0, .. }),
            "{e}"
        );
        // (NaN ≠ NaN: compared through the message.)
        let frame_error = model
            .log_likelihood(&Pose2::IDENTITY, &[d], &map)
            .unwrap_err();
        assert_eq!(frame_error.to_string(), e.to_string());
    }
    // A valid detection scores as the frame function does.
    let d = Detection::known(6, RangeBearing::new(5.0, 0.9));
    assert_eq!(
        model
            .log_likelihood_detection(&Pose2::IDENTITY, &d, &map)
            .unwrap(),
        model.log_likelihood(&Pose2::IDENTITY, &[d], &map).unwrap()
    );
}

/// Pins the documented contract of the unchecked per-pair functions: `log_likelihood_known`
/// and `associate` do not validate the measurement (the frame functions check a frame once):
/// a NaN component gives NaN and an infinite one −∞ (`log_likelihood_known`; with the robust
/// mixture, the outlier term alone), and `associate` the floor with no landmark; the checked
/// `log_likelihood_detection` names it. Catches a change to either side of that contract that
/// the docs would not follow.
#[test]
fn unchecked_pair_functions_follow_their_documented_contract() {
    let model = LandmarkModel::new(0.1, 0.05).unwrap();
    let l = Landmark::new(1, 3.0, 4.0);
    let map = LandmarkMap::new(vec![l]).unwrap();
    let pose = Pose2::new(0.0, 0.0, 0.0).unwrap();
    let floor = model
        .associate(&pose, &RangeBearing::new(500.0, 0.0), &map)
        .log_likelihood;
    for (r, phi) in [
        (f64::NAN, 0.9),
        (5.0, f64::NAN),
        (f64::INFINITY, 0.9),
        (5.0, f64::INFINITY),
    ] {
        let z = RangeBearing::new(r, phi);
        let k = model.log_likelihood_known(&pose, &z, &l);
        assert!(k.is_nan() || k == f64::NEG_INFINITY, "({r}, {phi}): {k}");
        let a = model.associate(&pose, &z, &map);
        assert_eq!(a.landmark_index, None, "({r}, {phi})");
        assert_eq!(a.log_likelihood.to_bits(), floor.to_bits(), "({r}, {phi})");
        let d = Detection::unknown(z);
        assert!(matches!(
            model.log_likelihood_detection(&pose, &d, &map),
            Err(LikelihoodError::NonFiniteMeasurement { .. })
        ));
    }
    let robust = LandmarkModel::new(0.1, 0.05)
        .unwrap()
        .with_sensor(mcl_likelihood::SensorSpec::new(10.0, 2.0, 0.0).unwrap())
        .unwrap()
        .with_robust(0.2)
        .unwrap();
    let outlier = (0.2f64 / 20.0).ln();
    let nan = robust.log_likelihood_known(&pose, &RangeBearing::new(f64::NAN, 0.9), &l);
    assert!(nan.is_nan(), "{nan}");
    let inf = robust.log_likelihood_known(&pose, &RangeBearing::new(f64::INFINITY, 0.9), &l);
    // 1e-12: ln(z_rand) plus the uniform density's ln, against one ln of the quotient.
    assert!((inf - outlier).abs() < 1e-12, "{inf} vs {outlier}");
}
