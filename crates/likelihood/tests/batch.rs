//! The batch (structure-of-arrays) path against the scalar path, and its error contract.

use mcl_geometry::Pose2;
use mcl_likelihood::{
    Detection, Landmark, LandmarkId, LandmarkMap, LandmarkModel, LikelihoodError, MeasurementModel,
    Precision, RangeBearing, RangeMeasure, SINGLE_BEARING_ERROR, SensorSpec,
};
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use std::f64::consts::PI;

struct Case {
    map: LandmarkMap,
    frame: Vec<Detection>,
    x: Vec<f64>,
    y: Vec<f64>,
    theta: Vec<f64>,
}

/// A random map, a frame generated from a random true pose (some detections without id, some
/// with signatures, one with a wrong id), and particles scattered around the truth, with a few
/// exactly on a landmark (r̂ = 0) and headings at ±π.
fn case(seed: u64, n: usize, with_unknown: bool) -> Case {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let landmarks: Vec<Landmark> = (0..30)
        .map(|i| {
            let l = Landmark::new(
                6 + i,
                rng.random_range(-10.0..10.0),
                rng.random_range(-10.0..10.0),
            );
            if i % 3 == 0 {
                l.with_signature(i as f64)
            } else {
                l
            }
        })
        .collect();
    let map = LandmarkMap::new(landmarks).unwrap();
    let truth = Pose2::new(0.5, -0.3, 2.9).unwrap();
    let generator = LandmarkModel::new(0.2, 0.05).unwrap();
    let mut frame = Vec::new();
    for (k, l) in map.landmarks().iter().take(8).enumerate() {
        let mut m = generator.sample(&truth, l, &mut rng);
        if k == 2 {
            m.signature = Some(3.5);
        }
        let id = if with_unknown && k % 4 == 1 {
            None
        } else if k == 5 {
            Some(map.landmarks()[20].id) // a wrong id
        } else {
            Some(l.id)
        };
        frame.push(Detection { id, measurement: m });
    }
    let mut x = Vec::with_capacity(n);
    let mut y = Vec::with_capacity(n);
    let mut theta = Vec::with_capacity(n);
    for i in 0..n {
        if i % 97 == 3 {
            // Exactly on a landmark.
            let l = &map.landmarks()[i % 8];
            x.push(l.landmark_in_world.x);
            y.push(l.landmark_in_world.y);
            theta.push(0.1);
        } else {
            x.push(truth.x() + rng.random_range(-1.0..1.0));
            y.push(truth.y() + rng.random_range(-1.0..1.0));
            theta.push(if i % 50 == 7 {
                PI
            } else {
                truth.theta() + rng.random_range(-0.5..0.5)
            });
        }
    }
    Case {
        map,
        frame,
        x,
        y,
        theta,
    }
}

fn models() -> Vec<LandmarkModel> {
    let sensor = SensorSpec::new(15.0, 2.0 * PI, 0.0).unwrap();
    let base = LandmarkModel::new(0.2, 0.05).unwrap();
    let sig = base.clone().with_sigma_signature(0.7).unwrap();
    let robust = sig
        .clone()
        .with_sensor(sensor)
        .unwrap()
        .with_robust(0.05)
        .unwrap();
    let mut out = Vec::new();
    for m in [base, sig, robust] {
        for mount in [
            Pose2::IDENTITY,
            Pose2::new(0.0, 0.0, 0.3).unwrap(),
            Pose2::new(0.2, -0.1, -0.4).unwrap(),
        ] {
            let mounted = m.clone().with_robot_from_sensor(mount).unwrap();
            // The same model reading the ranges as depths along the sensor's axis.
            out.push(mounted.clone().with_range_measure(RangeMeasure::Depth));
            out.push(mounted);
        }
    }
    out
}

/// The models of [`models`] without the robust mixture, with a common bearing error
/// (τ = 0.04): the frame is scored jointly, so these are not additive over detections.
fn common_models() -> Vec<LandmarkModel> {
    models()
        .into_iter()
        .filter(|m| m.z_rand().is_none())
        .map(|m| m.with_common_bearing(0.04).unwrap())
        .collect()
}

/// Every particle's accumulated value equals the scalar log_likelihood at its pose, for every
/// model variant (distance and depth ranges, with and without a common bearing error), with known, unknown and wrong ids, r̂ = 0 particles and headings at π, and N
/// not a multiple of the block size.
#[test]
fn batch_matches_scalar() {
    for (seed, n, unknown) in [
        (1, 1000, false),
        (2, 777, true),
        (3, 1, true),
        (4, 0, false),
    ] {
        assert_batch_matches_scalar(&case(seed, n, unknown), seed);
    }
}

/// A frame longer than the batch call resolves up front (16 detections; longer ones resolve
/// their landmarks per block): 24 detections, each landmark seen three times, N over several
/// blocks, still equal to the scalar path for every model variant. A fallback that skipped or
/// misread a detection past the 16th would miss up to a third of the frame.
#[test]
fn batch_matches_scalar_on_long_frames() {
    for (seed, unknown) in [(5, false), (6, true)] {
        let mut c = case(seed, 700, unknown);
        let once = c.frame.clone();
        c.frame.extend(once.iter().cloned());
        c.frame.extend(once);
        assert_eq!(c.frame.len(), 24);
        assert_batch_matches_scalar(&c, seed);
    }
}

/// The batch path's additions against the scalar `log_likelihood` of each particle, for every
/// model of [`models`] and [`common_models`].
fn assert_batch_matches_scalar(c: &Case, seed: u64) {
    let n = c.x.len();
    for model in models().into_iter().chain(common_models()) {
        let init: Vec<f64> = (0..n).map(|i| -0.01 * i as f64).collect();
        let mut lw = init.clone();
        model
            .accumulate_log_likelihood(&c.frame, &c.map, &c.x, &c.y, &c.theta, &mut lw)
            .unwrap();
        for i in 0..n {
            let pose = Pose2::new_unchecked(c.x[i], c.y[i], c.theta[i]);
            let want = model.log_likelihood(&pose, &c.frame, &c.map).unwrap();
            let got = lw[i] - init[i];
            // Relative 1e-10: the batch kernel sums terms in another order and reduces the
            // bearing residual by round-to-nearest instead of two wraps; terms reach ~1e4
            // (a 1 m error at σ_r = 0.2 is 12.5, a 3 rad error at σ_φ = 0.05 is 1800).
            let tol = 1e-10 * want.abs().max(1.0);
            assert!(
                (got - want).abs() <= tol,
                "seed {seed} particle {i}: batch {got} vs scalar {want} ({model:?})"
            );
        }
    }
}

/// The batch path adds; it does not overwrite. Two frames accumulated one after the other equal
/// the two frames concatenated.
#[test]
fn batch_accumulates() {
    let c = case(5, 300, true);
    let model = LandmarkModel::new(0.2, 0.05).unwrap();
    let (a, b) = c.frame.split_at(3);
    let mut lw1 = vec![0.0; 300];
    model
        .accumulate_log_likelihood(a, &c.map, &c.x, &c.y, &c.theta, &mut lw1)
        .unwrap();
    model
        .accumulate_log_likelihood(b, &c.map, &c.x, &c.y, &c.theta, &mut lw1)
        .unwrap();
    let mut lw2 = vec![0.0; 300];
    model
        .accumulate_log_likelihood(&c.frame, &c.map, &c.x, &c.y, &c.theta, &mut lw2)
        .unwrap();
    for i in 0..300 {
        // 1e-10 relative: the same terms summed in another order.
        assert!((lw1[i] - lw2[i]).abs() <= 1e-10 * lw2[i].abs().max(1.0));
    }
}

/// An unknown id or a non-finite value anywhere in the frame: an error, and nothing added.
#[test]
fn batch_errors_leave_weights_untouched() {
    let c = case(6, 600, false);
    let model = LandmarkModel::new(0.2, 0.05).unwrap();
    let init = vec![1.5; 600];
    let mut frame = c.frame.clone();
    frame.push(Detection::known(999, RangeBearing::new(1.0, 0.0)));
    let mut lw = init.clone();
    let e = model
        .accumulate_log_likelihood(&frame, &c.map, &c.x, &c.y, &c.theta, &mut lw)
        .unwrap_err();
    assert_eq!(
        e,
        LikelihoodError::UnknownLandmark {
            index: 8,
            id: LandmarkId(999)
        }
    );
    assert_eq!(lw, init);
    let mut frame = c.frame.clone();
    frame[4].measurement.bearing = f64::NAN;
    let e = model
        .accumulate_log_likelihood(&frame, &c.map, &c.x, &c.y, &c.theta, &mut lw)
        .unwrap_err();
    assert!(matches!(
        e,
        LikelihoodError::NonFiniteMeasurement {
            index: 4,
            field: "bearing",
            ..
        }
    ));
    assert_eq!(lw, init);
    let e = model
        .accumulate_log_likelihood(&c.frame, &c.map, &c.x[..599], &c.y, &c.theta, &mut lw)
        .unwrap_err();
    assert!(e.to_string().contains("x 599"), "{e}");
    assert_eq!(lw, init);
}

/// Same inputs, same bits (no hidden state, no thread dependence).
#[test]
fn batch_is_deterministic() {
    let c = case(7, 2000, true);
    let model = models().pop().unwrap();
    let mut a = vec![0.0; 2000];
    let mut b = vec![0.0; 2000];
    model
        .accumulate_log_likelihood(&c.frame, &c.map, &c.x, &c.y, &c.theta, &mut a)
        .unwrap();
    model
        .accumulate_log_likelihood(&c.frame, &c.map, &c.x, &c.y, &c.theta, &mut b)
        .unwrap();
    assert!(a.iter().zip(&b).all(|(p, q)| p.to_bits() == q.to_bits()));
}

/// `c` translated by `(ox, oy)`: the map and the particles moved, the frame (relative
/// readings) as it is, so every likelihood is the same up to the f64 rounding of the shift.
fn shifted(mut c: Case, ox: f64, oy: f64) -> Case {
    let landmarks = c
        .map
        .landmarks()
        .iter()
        .map(|l| {
            let mut l = *l;
            l.landmark_in_world += mcl_geometry::DVec2::new(ox, oy);
            l
        })
        .collect();
    c.map = LandmarkMap::new(landmarks).unwrap();
    c.x.iter_mut().for_each(|x| *x += ox);
    c.y.iter_mut().for_each(|y| *y += oy);
    c
}

/// `c` with its headings and bearings off [−π, π] by whole turns: particle `i`'s heading plus 2π·m
/// for m cycling through −1000, −1, 0, 1, 3, 1000, and every other measured bearing plus or minus
/// two turns (so that a bearing left unwrapped puts the residual beyond the one conditional 2π of
/// the single-precision wrap). The same likelihoods up to the f64 rounding; the single-precision
/// path must wrap them (a residual left 2π off costs k_φ·4π² ≈ 7900 nats at σ_φ = 0.05).
fn spun(mut c: Case) -> Case {
    let turns = [-1000.0, -1.0, 0.0, 1.0, 3.0, 1000.0];
    for (i, t) in c.theta.iter_mut().enumerate() {
        *t += 2.0 * PI * turns[i % turns.len()];
    }
    for (k, d) in c.frame.iter_mut().enumerate() {
        if k % 2 == 1 {
            d.measurement.bearing += if d.measurement.bearing < 0.0 {
                4.0
            } else {
                -4.0
            } * PI;
        }
    }
    c
}

/// The bound of [`Precision::Single`]'s docs on `|batch(Single) − scalar|` for one particle:
/// per known detection `k_r·ε_r·(2|e_r| + ε_r) + k_φ·ε_φ·(2|e_φ| + ε_φ) + 4u·(k_r e_r² +
/// k_φ e_φ²)` with `ε_r = 16u·(r̂ + |e_r|)`, `ε_φ = SINGLE_BEARING_ERROR + 8u·(|φ| + |θ| + 2π)`
/// (`θ` the sensor heading), or at `r̂ = 0` the `f32` rounding of the uniform bearing term; the
/// common bearing error's correction moved by at most `τ²(2|S₁|ΔS₁ + ΔS₁²)/(2σ²(σ² + kτ²))`,
/// `ΔS₁ = Σ ε_φ`.
fn single_bound(
    model: &LandmarkModel,
    pose: &Pose2,
    frame: &[Detection],
    map: &LandmarkMap,
) -> f64 {
    let u = 2f64.powi(-24);
    let k_r = 0.5 / model.sigma_range().powi(2);
    let s2 = model.sigma_bearing().powi(2);
    let k_b = 0.5 / s2;
    let heading = model.world_from_sensor(pose).theta();
    let undefined = -(2.0 * PI).ln() + (model.sigma_bearing() * (2.0 * PI).sqrt()).ln();
    let (mut bound, mut s1, mut ds1, mut k) = (0.0, 0.0, 0.0, 0.0);
    // The plain Gaussian terms of the frame are summed in f32: (K − 1)·u·Σ|q_k| more, with
    // |q_k| as computed (at most the exact term plus its own bound).
    let (mut known, mut sum_q) = (0.0, 0.0);
    for d in frame {
        let Some(l) = d.id.and_then(|id| map.get(id)) else {
            continue; // unknown ids are scored by the scalar path in f64 either way
        };
        let pred = model.predict(pose, l);
        let distance = (l.landmark_in_world - model.world_from_sensor(pose).translation()).length();
        // The range residual of the model's measure: distance, or depth r̂ cos φ̂.
        let predicted = match model.range_measure() {
            RangeMeasure::Depth => pred.range * pred.bearing.cos(),
            _ => pred.range,
        };
        let er = (d.measurement.range - predicted).abs();
        let eps_r = 16.0 * u * (distance + er);
        let mut b = k_r * eps_r * (2.0 * er + eps_r) + 4.0 * u * k_r * er * er;
        if distance > 0.0 {
            let eb = mcl_geometry::angle_diff(d.measurement.bearing, pred.bearing);
            let eps_b = SINGLE_BEARING_ERROR
                + 8.0 * u * (d.measurement.bearing.abs() + heading.abs() + 2.0 * PI);
            b += k_b * eps_b * (2.0 * eb.abs() + eps_b) + 4.0 * u * k_b * eb * eb;
            s1 += eb;
            ds1 += eps_b;
            k += 1.0;
        } else {
            b += u * undefined.abs();
        }
        let q = if distance > 0.0 {
            let eb = mcl_geometry::angle_diff(d.measurement.bearing, pred.bearing);
            k_r * er * er + k_b * eb * eb
        } else {
            k_r * er * er + undefined.abs()
        };
        known += 1.0;
        sum_q += q + b;
        bound += b;
    }
    if model.z_rand().is_none() && model.common_bearing() == 0.0 && known > 1.0 {
        bound += (known - 1.0) * u * sum_q;
    }
    let t2 = model.common_bearing().powi(2);
    if t2 > 0.0 {
        bound += t2 * (2.0 * s1.abs() * ds1 + ds1 * ds1) / (2.0 * s2 * (s2 + k * t2));
    }
    bound
}

/// `Precision::Single` against the scalar f64 path, for every model variant of
/// [`batch_matches_scalar`] (distance and depth ranges, signatures, robust, mounts, common
/// bearing error), within the documented bound per particle. Power: the single-precision
/// results differ from the double ones, and the largest error reaches a stated fraction of
/// its bound, so an error 20× the documented one (a wrong rounding, or a bound that is not
/// the one the code meets) fails.
#[test]
fn single_precision_within_its_bound() {
    let mut worst: f64 = 0.0;
    let mut differ = 0;
    // The last case at UTM-like coordinates (Δ is taken in f64 before its rounding to f32,
    // so the distance from the origin does not enter the bound).
    // And a case with headings and bearings off [−π, π] by whole turns (`spun`).
    for (seed, n, unknown, origin, spin) in [
        (11, 1000, false, (0.0, 0.0), false),
        (12, 777, true, (0.0, 0.0), false),
        (13, 1, true, (0.0, 0.0), false),
        (14, 500, false, (4.5e5, 5.2e6), false),
        (15, 600, false, (0.0, 0.0), true),
    ] {
        let c = shifted(case(seed, n, unknown), origin.0, origin.1);
        let c = if spin { spun(c) } else { c };
        for double in models().into_iter().chain(common_models()) {
            let single = double.clone().with_precision(Precision::Single);
            assert_eq!(single.precision(), Precision::Single);
            let [mut lw_s, mut lw_d] = [vec![0.0; n], vec![0.0; n]];
            for (m, lw) in [(&single, &mut lw_s), (&double, &mut lw_d)] {
                m.accumulate_log_likelihood(&c.frame, &c.map, &c.x, &c.y, &c.theta, lw)
                    .unwrap();
            }
            for i in 0..n {
                let pose = Pose2::new_unchecked(c.x[i], c.y[i], c.theta[i]);
                let want = double.log_likelihood(&pose, &c.frame, &c.map).unwrap();
                let bound = single_bound(&single, &pose, &c.frame, &c.map);
                let err = (lw_s[i] - want).abs();
                assert!(
                    err <= bound + 1e-10 * want.abs().max(1.0),
                    "seed {seed} particle {i}: single {} vs scalar {want}, bound {bound} ({double:?})",
                    lw_s[i]
                );
                // Only where the bound is well above the double-precision noise.
                if bound > 1e3 * 1e-10 * want.abs().max(1.0) {
                    worst = worst.max(err / bound);
                }
                differ += usize::from(lw_s[i] != lw_d[i]);
            }
        }
    }
    assert!(differ > 1000, "{differ}");
    eprintln!("largest error / bound: {worst}");
    assert!(worst > 0.05, "{worst}");
}
