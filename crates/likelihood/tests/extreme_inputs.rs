//! Accepted but extreme inputs: each test pins a case an adversarial probe found to give a NaN,
//! an infinity or a wrong value, and checks the finite, meaningful result the model now gives
//! (or the error it now reports). Every test failed before its fix.

use mcl_geometry::Pose2;
use mcl_likelihood::{
    Detection, Landmark, LandmarkMap, LandmarkModel, MeasurementModel, ModelError, Precision,
    RangeBearing, RangeMeasure, SIGMA_MAX, SensorSpec,
};
use std::f64::consts::{PI, TAU};

fn map(landmarks: &[(u32, f64, f64)]) -> LandmarkMap {
    LandmarkMap::new(
        landmarks
            .iter()
            .map(|&(id, x, y)| Landmark::new(id, x, y))
            .collect(),
    )
    .unwrap()
}

/// The batch path's log-weights for particles `(x, y, θ)`, starting from 0.
fn batch(
    model: &LandmarkModel,
    frame: &[Detection],
    map: &LandmarkMap,
    x: &[f64],
    y: &[f64],
    t: &[f64],
) -> Vec<f64> {
    let mut lw = vec![0.0; x.len()];
    model
        .accumulate_log_likelihood(frame, map, x, y, t, &mut lw)
        .unwrap();
    lw
}

/// The scalar path's log-likelihoods for the same particles.
fn scalar(
    model: &LandmarkModel,
    frame: &[Detection],
    map: &LandmarkMap,
    x: &[f64],
    y: &[f64],
    t: &[f64],
) -> Vec<f64> {
    (0..x.len())
        .map(|i| {
            model
                .log_likelihood(&Pose2::new(x[i], y[i], t[i]).unwrap(), frame, map)
                .unwrap()
        })
        .collect()
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|a| a.to_bits()).collect()
}

/// |a − b| ≤ tol·max(1, |b|), both finite. 1e-12: a frame's sum of a few terms, each a few
/// roundings (double precision, or single precision where it falls back to double); 1e-9 where
/// the far landmark's `ln` and squares of 1e25-sized numbers lose a few more digits relative to
/// the O(1) result.
fn close(a: f64, b: f64, tol: f64) -> bool {
    a.is_finite() && b.is_finite() && (a - b).abs() <= tol * b.abs().max(1.0)
}

/// The batch path in single precision on the given particles: its log-weights, checked to be
/// the double-precision path's bit for bit (the fallback), and finite.
fn single_is_double(
    model: &LandmarkModel,
    frame: &[Detection],
    map: &LandmarkMap,
    x: &[f64],
    y: &[f64],
    t: &[f64],
) -> Vec<f64> {
    let double = batch(model, frame, map, x, y, t);
    let single = batch(
        &model.clone().with_precision(Precision::Single),
        frame,
        map,
        x,
        y,
        t,
    );
    assert!(single.iter().all(|v| v.is_finite()), "{single:?}");
    assert_eq!(bits(&single), bits(&double), "{single:?} vs {double:?}");
    double
}

/// Catches: single precision with σ below ≈ 3.8e-20, where k = 1/(2σ²) overflows `f32` and an
/// exact residual gives ∞·0 = NaN (was `[NaN, -inf]` for the brief's repro); also σ so large
/// that k is below `f32`'s normal range (k rounded to 0 in `f32` dropped the range term
/// silently: 0.5 nat off here). Such a model takes the double-precision kernel.
#[test]
fn single_precision_falls_back_for_constants_beyond_f32() {
    // The brief's repro: landmark (3, 4), an exact measurement, σ_r = 1e-20.
    let map34 = map(&[(1, 3.0, 4.0)]);
    let frame = [Detection::known(1, RangeBearing::new(5.0, 4f64.atan2(3.0)))];
    let (x, y, t) = ([0.0, 0.5], [0.0; 2], [0.0; 2]);
    let m = LandmarkModel::new(1e-20, 0.05).unwrap();
    let lw = single_is_double(&m, &frame, &map34, &x, &y, &t);
    assert!(close(lw[0], -(TAU * 1e-20 * 0.05).ln(), 1e-12), "{lw:?}");
    // Landmark on the axis (every atan2 exact), tiny σ_r, σ_φ or both.
    let map = map(&[(1, 5.0, 0.0)]);
    let frame = [Detection::known(1, RangeBearing::new(5.0, 0.0))];
    for (sr, sb) in [(1e-20, 0.05), (0.1, 1e-20), (1e-150, 1e-150)] {
        let m = LandmarkModel::new(sr, sb).unwrap();
        let lw = single_is_double(&m, &frame, &map, &x, &y, &t);
        // The exact match scores the normaliser −ln(2π σ_r σ_φ).
        let norm = -((TAU * sr).ln() + sb.ln());
        assert!(close(lw[0], norm, 1e-12), "{sr} {sb}: {} vs {norm}", lw[0]);
    }
    // σ_r = 1e25: k_r = 5e-51 is 0 in f32; the residual of 1e25 m costs 0.5 nat in f64.
    let m = LandmarkModel::new(1e25, 0.05).unwrap();
    let far = [Detection::known(1, RangeBearing::new(5.0 + 1e25, 0.0))];
    let lw = single_is_double(&m, &far, &map, &[0.0], &[0.0], &[0.0]);
    let want = -(TAU * 1e25 * 0.05).ln() - 0.5;
    assert!(close(lw[0], want, 1e-12), "{} vs {want}", lw[0]);
}

/// Catches: a measured range beyond `f32::MAX` (1e39), which single precision rounded to ∞
/// (log-weight −∞, where double precision gives −5e79); and ranges or distances beyond ≈ 1e19
/// m, where the `f32` squares overflow (an exact match at 5e25 m gave −∞). The call (range)
/// or the block (distance) takes the double-precision kernel; other blocks keep their bits.
#[test]
fn single_precision_falls_back_for_ranges_and_distances_beyond_f32() {
    let m = LandmarkModel::new(0.1, 0.05).unwrap();
    let map1 = map(&[(1, 3.0, 4.0)]);
    let bearing = 4f64.atan2(3.0);
    let frame = [Detection::known(1, RangeBearing::new(1e39, bearing))];
    let lw = single_is_double(&m, &frame, &map1, &[0.0], &[0.0], &[0.0]);
    assert!(close(lw[0], -50.0 * 1e78, 1e-12), "{}", lw[0]);
    // A landmark 5e25 m away, measured exactly (3·2⁸⁰, 4·2⁸⁰: r̂ = 5·2⁸⁰ exactly).
    let s = 2f64.powi(80);
    let far_map = map(&[(1, 3.0 * s, 4.0 * s)]);
    let frame = [Detection::known(1, RangeBearing::new(5.0 * s, bearing))];
    let lw = single_is_double(&m, &frame, &far_map, &[0.0], &[0.0], &[0.0]);
    let norm = -(TAU * 0.1 * 0.05).ln();
    assert!(close(lw[0], norm, 1e-9), "{} vs {norm}", lw[0]);
    // 300 particles near the landmark (3, 4), one of them (in the second block) 3e25 m away:
    // the first block keeps the single-precision bits, the second is the double-precision one.
    let frame = [Detection::known(1, RangeBearing::new(5.0, bearing))];
    let n = 300;
    let x: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin()).collect();
    let y: Vec<f64> = (0..n).map(|i| (i as f64 * 0.11).cos()).collect();
    let t: Vec<f64> = (0..n).map(|i| (i as f64 * 0.73).sin()).collect();
    let single = m.clone().with_precision(Precision::Single);
    let ordinary = batch(&single, &frame, &map1, &x, &y, &t);
    let mut x_far = x.clone();
    x_far[280] = 3e25;
    let got = batch(&single, &frame, &map1, &x_far, &y, &t);
    assert_eq!(bits(&got[..256]), bits(&ordinary[..256]));
    let double = batch(&m, &frame, &map1, &x_far, &y, &t);
    assert_eq!(bits(&got[256..]), bits(&double[256..]));
    assert!(close(got[280], -50.0 * 9e50, 1e-12), "{}", got[280]);
    // Power: the single-precision bits differ from the double-precision ones.
    assert_ne!(bits(&ordinary[..256]), bits(&double[..256]));
}

/// Catches: `with_common_bearing(τ)` accepted any finite τ; from τ ≈ 1.3e154 on, τ² overflows
/// and every frame scored NaN (even one of unknown detections only). τ is now bounded by
/// `SIGMA_MAX` (1e150 rad, itself meaningless for an angle), with an error naming it.
#[test]
fn common_bearing_beyond_sigma_max_is_an_error() {
    let m = LandmarkModel::new(0.1, 0.05).unwrap();
    for tau in [1.0001e150, 1e154, 1e200, f64::MAX] {
        let e = m.clone().with_common_bearing(tau).unwrap_err();
        assert!(
            matches!(
                e,
                ModelError::InvalidSigma {
                    name: "common_bearing",
                    ..
                }
            ),
            "{e}"
        );
        let msg = e.to_string();
        assert!(
            msg.starts_with("common_bearing") && msg.contains("1e150"),
            "{msg}"
        );
    }
    assert!(m.clone().with_common_bearing(SIGMA_MAX).is_ok());
    assert!(m.with_common_bearing(0.0).is_ok());
}

/// The frame log-likelihood of exact matches (bearing residuals exactly 0) of `k` known
/// detections with the common bearing error: Σ −ln(2π σ_r σ_φ) − ½ ln(1 + kτ²/σ_φ²), the
/// last term written as ln(hypot(σ_φ, √k τ)/σ_φ) so that it neither overflows nor underflows.
fn exact_matches(sr: f64, sb: f64, tau: f64, k: f64) -> f64 {
    let norm = -((TAU * sr).ln() + sb.ln());
    k * norm - (sb.hypot(k.sqrt() * tau).ln() - sb.ln())
}

/// Catches: the common bearing error's correction `τ²S₁²/(2σ²(σ² + kτ²)) − ½ ln(1 + kτ²/σ²)`
/// over- and underflowing inside the accepted domain: with σ_φ = 1e-150 and τ = 1e150,
/// kτ²/σ² = ∞ (the frame scored −∞, the truth ≈ −3e2); with σ_φ = τ = 1e-100 the denominator
/// 2σ²(σ² + kτ²) underflows to 0 and an exact match gave 0/0 = NaN (a frame of unknown
/// detections only too). Checked through the scalar frame function and the batch path in
/// both precisions, for one and two exact matches (landmarks on the sensor's axis, so that
/// every atan2 is exact) and for a frame of one unknown detection (the marginal model).
#[test]
fn common_bearing_correction_is_finite_over_the_domain() {
    let map = map(&[(1, 5.0, 0.0), (2, -3.0, 0.0)]);
    let one = [Detection::known(1, RangeBearing::new(5.0, 0.0))];
    let two = [
        Detection::known(1, RangeBearing::new(5.0, 0.0)),
        Detection::known(2, RangeBearing::new(3.0, PI)),
    ];
    let unknown = [Detection::unknown(RangeBearing::new(5.0, 0.0))];
    let sr = 0.1;
    for (sb, tau) in [
        (0.05, SIGMA_MAX),
        (1e-150, SIGMA_MAX),
        (1e-100, 1e-100),
        (1e-150, 1e-160),
        (1e-150, 1e-300),
        (0.05, 1e-300),
        (1e-150, 1.0),
    ] {
        let m = LandmarkModel::new(sr, sb)
            .unwrap()
            .with_common_bearing(tau)
            .unwrap();
        let marginal = LandmarkModel::new(sr, sb.hypot(tau)).unwrap();
        for (frame, want) in [
            (&one[..], exact_matches(sr, sb, tau, 1.0)),
            (&two[..], exact_matches(sr, sb, tau, 2.0)),
            (
                &unknown[..],
                marginal
                    .log_likelihood(&Pose2::IDENTITY, &unknown, &map)
                    .unwrap(),
            ),
        ] {
            let what = format!("σ_φ {sb:e}, τ {tau:e}, {} detections", frame.len());
            let got = m.log_likelihood(&Pose2::IDENTITY, frame, &map).unwrap();
            assert!(close(got, want, 1e-12), "{what}: scalar {got} vs {want}");
            for p in [Precision::Double, Precision::Single] {
                let lw = batch(
                    &m.clone().with_precision(p),
                    frame,
                    &map,
                    &[0.0],
                    &[0.0],
                    &[0.0],
                );
                assert!(
                    close(lw[0], want, 1e-12),
                    "{what}, {p:?}: {} vs {want}",
                    lw[0]
                );
            }
        }
        // One exact match is the marginal Gaussian.
        let single = marginal
            .log_likelihood(&Pose2::IDENTITY, &one, &map)
            .unwrap();
        assert!(
            close(exact_matches(sr, sb, tau, 1.0), single, 1e-12),
            "{single}"
        );
    }
}

/// Catches: the batch path with a sensor mount offset or depth ranges used `mcl_math::sin_cos`
/// on the particles' headings, which is NaN beyond 2²⁰ rad (the scalar path was fine); and
/// beyond ≈ 1.4e16 rad the branch-free wrap of the bearing residual is wrong without a NaN.
/// Such particles now get the scalar path's value; the others in the block keep their bits.
#[test]
fn batch_handles_headings_beyond_the_lane_functions() {
    let map = map(&[(1, 3.0, 4.0), (2, -2.0, 1.0)]);
    let frame = [
        Detection::known(1, RangeBearing::new(5.1, 0.4)),
        Detection::known(2, RangeBearing::new(2.2, 2.2)),
        Detection::unknown(RangeBearing::new(5.0, 0.35)),
    ];
    let t = [0.3, 2f64.powi(20) + 0.3, 1e7 + 0.1, -3e9, 1e17, -1e300, 0.5];
    let (x, y) = ([0.1; 7], [-0.2; 7]);
    let mount = Pose2::new(0.1, 0.05, 0.2).unwrap();
    let base = LandmarkModel::new(0.2, 0.05).unwrap();
    for (name, m) in [
        ("plain", base.clone()),
        ("mount", base.clone().with_robot_from_sensor(mount).unwrap()),
        (
            "depth",
            base.clone().with_range_measure(RangeMeasure::Depth),
        ),
        (
            "mounted depth",
            base.clone()
                .with_robot_from_sensor(mount)
                .unwrap()
                .with_range_measure(RangeMeasure::Depth),
        ),
        (
            "mounted common",
            base.clone()
                .with_robot_from_sensor(mount)
                .unwrap()
                .with_common_bearing(0.03)
                .unwrap(),
        ),
    ] {
        let want = scalar(&m, &frame, &map, &x, &y, &t);
        for p in [Precision::Double, Precision::Single] {
            let m = m.clone().with_precision(p);
            let got = batch(&m, &frame, &map, &x, &y, &t);
            // The single-precision bound for these O(10) terms is well below 1e-3.
            let tol = if p == Precision::Double { 1e-12 } else { 1e-3 };
            for i in 0..t.len() {
                assert!(
                    close(got[i], want[i], tol),
                    "{name}, {p:?}, θ = {:e}: {} vs {}",
                    t[i],
                    got[i],
                    want[i]
                );
            }
            // The ordinary headings keep the bits they have in a block of their own.
            let own = batch(&m, &frame, &map, &[0.1, 0.1], &[-0.2, -0.2], &[0.3, 0.5]);
            assert_eq!(bits(&[got[0], got[6]]), bits(&own), "{name}, {p:?}");
        }
    }
}

/// Catches: the robust mixture's outlier density `−ln(max_range · fov)`, whose product
/// underflowed for a tiny sensor (1e-200 m × 1e-200 rad: every log-likelihood +∞) and
/// overflowed for max_range = f64::MAX (−∞ where the truth is −711.6). Ordinary sensors keep
/// the bits of the product form.
#[test]
fn robust_outlier_density_for_extreme_sensors() {
    let tiny = SensorSpec::new(1e-200, 1e-200, 0.0).unwrap();
    let want = -(1e-200f64.ln() + 1e-200f64.ln());
    assert!(
        close(tiny.log_uniform_density(), want, 1e-15),
        "{}",
        tiny.log_uniform_density()
    );
    let huge = SensorSpec::new(f64::MAX, TAU, 0.0).unwrap();
    let want = -(f64::MAX.ln() + TAU.ln());
    assert!(
        close(huge.log_uniform_density(), want, 1e-15),
        "{}",
        huge.log_uniform_density()
    );
    assert!((want + 711.62).abs() < 0.01, "{want}");
    // Ordinary sensors: the product form's bits.
    for (r, f) in [(10.0, PI), (12.0, TAU), (5.0, 1.0), (1e-3, 0.1)] {
        let s = SensorSpec::new(r, f, 0.0).unwrap();
        assert_eq!(s.log_uniform_density().to_bits(), (-(r * f).ln()).to_bits());
    }
    // The mixture with the tiny sensor is finite: the outlier density is huge, so a detection
    // scores about ln(z_rand) + 921.
    let map = map(&[(1, 3.0, 4.0)]);
    let frame = [Detection::known(1, RangeBearing::new(5.0, 0.9))];
    for sensor in [tiny, huge] {
        let m = LandmarkModel::new(0.1, 0.05)
            .unwrap()
            .with_sensor(sensor)
            .unwrap()
            .with_robust(0.1)
            .unwrap();
        let ll = m.log_likelihood(&Pose2::IDENTITY, &frame, &map).unwrap();
        assert!(ll.is_finite(), "{ll}");
        for p in [Precision::Double, Precision::Single] {
            let lw = batch(
                &m.clone().with_precision(p),
                &frame,
                &map,
                &[0.0],
                &[0.0],
                &[0.0],
            );
            assert!(close(lw[0], ll, 1e-6), "{p:?}: {} vs {ll}", lw[0]);
        }
    }
}

/// Catches: coordinate differences whose squares overflow (|Δ| ≳ 1.3e154 m): an exact match
/// 5e200 m away scored −∞ (r̂ = √∞), and with depth ranges a difference beyond f64::MAX gave
/// ∞·cos − ∞·sin = NaN. The scalar path now scales; the batch path gives such particles the
/// scalar value.
#[test]
fn far_coordinates_are_scaled() {
    let s = 2f64.powi(665); // 3s, 4s, 5s exact: r̂ = 5s exactly
    let bearing = 4f64.atan2(3.0);
    let m = LandmarkModel::new(0.1, 0.05).unwrap();
    let norm = -(TAU * 0.1 * 0.05).ln();
    let far = map(&[(1, 3.0 * s, 4.0 * s)]);
    let frame = [Detection::known(1, RangeBearing::new(5.0 * s, bearing))];
    let got = m.log_likelihood(&Pose2::IDENTITY, &frame, &far).unwrap();
    assert!(close(got, norm, 1e-12), "{got} vs {norm}");
    for p in [Precision::Double, Precision::Single] {
        let lw = batch(
            &m.clone().with_precision(p),
            &frame,
            &far,
            &[0.0],
            &[0.0],
            &[0.0],
        );
        assert!(close(lw[0], norm, 1e-12), "{p:?}: {}", lw[0]);
    }
    // Depth, the landmark at (5, 1e308) and the sensor at (0, −1e308), heading 0:
    // Δ = (5, 2e308) overflows (d̂ = Δx cos θ + Δy sin θ was 5 + ∞·0 = NaN). The depth along
    // the axis is 5 and the bearing π/2: an exact match.
    let d = m.clone().with_range_measure(RangeMeasure::Depth);
    let edge = map(&[(1, 5.0, 1e308)]);
    let frame = [Detection::known(1, RangeBearing::new(5.0, PI / 2.0))];
    let got = d
        .log_likelihood(&Pose2::new(0.0, -1e308, 0.0).unwrap(), &frame, &edge)
        .unwrap();
    assert!(close(got, norm, 1e-12), "{got} vs {norm}");
    for p in [Precision::Double, Precision::Single] {
        let lw = batch(
            &d.clone().with_precision(p),
            &frame,
            &edge,
            &[0.0],
            &[-1e308],
            &[0.0],
        );
        assert_eq!(lw[0].to_bits(), got.to_bits(), "{p:?}: {} vs {got}", lw[0]);
    }
}
