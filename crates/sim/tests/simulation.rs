//! The simulator: reproducibility, agreement with the likelihood and motion models, kidnapping,
//! the bundled scenarios and their generated datasets, and scenario errors.

use mcl_data::{CommandIntegrator, Controls, Dataset};
use mcl_geometry::{Pose2, angle_diff};
use mcl_likelihood::{LandmarkModel, RangeBearing, SensorSpec};
use mcl_sim::{MotionSpec, Scenario, ScenarioError, ScriptStep, simulate};
use statrs::distribution::{ContinuousCDF, Normal};
use std::path::PathBuf;

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn bundled(name: &str) -> Scenario {
    let path = repo().join("data/scenarios").join(format!("{name}.toml"));
    Scenario::from_toml_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// Every f64 of `d` as bits, plus ids (PartialEq alone would equate −0.0 and 0.0).
fn bits(d: &Dataset) -> Vec<u64> {
    let mut out = vec![d.t0.to_bits()];
    for l in &d.landmarks {
        out.extend([u64::from(l.id), l.x.to_bits(), l.y.to_bits()]);
    }
    match &d.controls {
        Controls::Velocity(c) => c
            .iter()
            .for_each(|c| out.extend([c.t, c.v, c.omega].map(f64::to_bits))),
        Controls::Odometry(c) => c
            .iter()
            .for_each(|p| out.extend([p.t, p.x, p.y, p.theta].map(f64::to_bits))),
        _ => unreachable!(),
    }
    for f in &d.frames {
        out.push(f.t.to_bits());
        for det in &f.detections {
            out.extend([
                det.landmark_id.map_or(u64::MAX, u64::from),
                det.range.to_bits(),
                det.bearing.to_bits(),
            ]);
        }
    }
    for p in d.ground_truth.iter().flatten() {
        out.extend([p.t, p.x, p.y, p.theta].map(f64::to_bits));
    }
    out
}

/// One-sample Kolmogorov–Smirnov statistic of `z` against `cdf`.
fn ks(z: &mut [f64], cdf: impl Fn(f64) -> f64) -> f64 {
    z.sort_by(f64::total_cmp);
    let n = z.len() as f64;
    z.iter()
        .enumerate()
        .map(|(i, &v)| {
            let f = cdf(v);
            (f - i as f64 / n).abs().max(((i + 1) as f64 / n - f).abs())
        })
        .fold(0.0, f64::max)
}

/// KS critical value at α = 1e-3: c(α)/√n with c = sqrt(−ln(α/2)/2) = 1.9495.
fn ks_critical(n: usize) -> f64 {
    (-(0.5e-3f64).ln() / 2.0).sqrt() / (n as f64).sqrt()
}

fn pose(p: &mcl_data::TimedPose) -> Pose2 {
    Pose2::new_unchecked(p.x, p.y, p.theta)
}

#[test]
fn same_seed_same_bits_other_seed_other_data() {
    let s = bundled("default");
    let a = simulate(&s).unwrap();
    let b = simulate(&s).unwrap();
    assert_eq!(bits(&a), bits(&b));
    let c = simulate(&s.clone().with_seed(s.seed + 1)).unwrap();
    assert_ne!(bits(&a), bits(&c));
    // Streams are separate: other sensor noise leaves the map and the true path untouched.
    let mut s2 = s.clone();
    s2.sensor.sigma_range *= 2.0;
    let d = simulate(&s2).unwrap();
    assert_eq!(a.landmarks, d.landmarks);
    assert_eq!(a.ground_truth, d.ground_truth);
    assert_eq!(a.controls, d.controls);
    assert_ne!(a.frames, d.frames);
}

#[test]
fn bundled_datasets_are_what_the_scenarios_generate() {
    // The golden files in data/datasets: regenerating must give the same bits. If this fails
    // after a deliberate change of a sampler's stream, regenerate them (see the scenario headers)
    // and mark the change as value-breaking in the changelog.
    for name in ["default", "kidnap"] {
        let fresh = simulate(&bundled(name)).unwrap();
        let stored = mcl_data::read_native(&repo().join("data/datasets").join(name)).unwrap();
        assert_eq!(bits(&stored), bits(&fresh), "{name}");
        assert_eq!(stored, fresh);
    }
}

#[test]
fn bundled_scenarios_have_the_promised_shape() {
    let d = simulate(&bundled("default")).unwrap();
    assert_eq!(d.landmarks.len(), 25);
    assert_eq!(d.controls.len(), 1200);
    assert_eq!(d.frames.len(), 240);
    // The robot goes round the 12 m square: it passes near every corner.
    let gt = d.ground_truth.as_ref().unwrap();
    for (cx, cy) in [(6.0, -6.0), (6.0, 6.0), (-6.0, 6.0)] {
        let closest = gt
            .iter()
            .map(|p| (p.x - cx).hypot(p.y - cy))
            .fold(f64::INFINITY, f64::min);
        // 0.3 m: the 0.25 m tolerance plus noise.
        assert!(closest < 0.3, "corner ({cx}, {cy}): {closest}");
    }
    // Frames see landmarks (about 6 of 25 within 8 m and 180 degrees).
    let mean = d.detection_count() as f64 / d.frames.len() as f64;
    assert!(mean > 2.0, "{mean}");

    // Large: 100 m x 100 m, 1,000 landmarks; shortened here to keep the test fast.
    let mut large = bundled("large");
    assert_eq!(large.duration, 600.0);
    large.duration = 20.0;
    let d = simulate(&large).unwrap();
    assert_eq!(d.landmarks.len(), 1000);
    assert!(
        d.landmarks
            .iter()
            .all(|l| (0.0..=100.0).contains(&l.x) && (0.0..=100.0).contains(&l.y))
    );
    assert_eq!(d.frames.len(), 100);
}

#[test]
fn kidnapping_moves_the_truth_not_the_controls() {
    let s = bundled("kidnap");
    let d = simulate(&s).unwrap();
    let gt = d.ground_truth.as_ref().unwrap();
    // at = 60 s falls on step 600 (t = 60.0): the pose recorded there is the kidnap pose.
    let k = gt.iter().position(|p| p.t == 60.0).unwrap();
    let [x, y, th] = s.kidnap[0].to;
    assert_eq!((gt[k].x, gt[k].y, gt[k].theta), (x, y, th));
    let jump = (gt[k].x - gt[k - 1].x).hypot(gt[k].y - gt[k - 1].y);
    // One step moves at most 0.05 m (0.5 m/s for 0.1 s): 1 m can only be the kidnapping.
    assert!(jump > 1.0, "{jump}");
    // Up to the kidnapping, the run equals the default scenario's.
    let base = simulate(&bundled("default")).unwrap();
    assert_eq!(&base.ground_truth.as_ref().unwrap()[..k], &gt[..k]);
}

/// A scenario for the distribution tests: 40 landmarks, a slow loop, full circle, no clutter.
fn measurement_scenario() -> Scenario {
    let mut s = bundled("default");
    s.name = "measurements".into();
    s.duration = 200.0;
    s.map.random = Some(mcl_sim::RandomMap {
        count: 40,
        x: [-10.0, 10.0],
        y: [-10.0, 10.0],
        first_id: 1,
    });
    s.sensor.false_detection_rate = 0.0;
    s.sensor.field_of_view = std::f64::consts::TAU;
    s.sensor.max_range = 12.0;
    s
}

#[test]
fn measurements_follow_the_likelihood_model() {
    let s = measurement_scenario();
    let d = simulate(&s).unwrap();
    let sensor = SensorSpec::new(s.sensor.max_range, s.sensor.field_of_view, 0.0).unwrap();
    let model = LandmarkModel::new(s.sensor.sigma_range, s.sensor.sigma_bearing)
        .unwrap()
        .with_sensor(sensor)
        .unwrap();
    let gt = d.ground_truth.as_ref().unwrap();
    let (mut zr, mut zb, mut ll) = (Vec::new(), Vec::new(), Vec::new());
    let mut wrong_scale = Vec::new();
    for f in &d.frames {
        // Frames fall on ground-truth times exactly.
        let p = pose(gt.iter().find(|p| p.t == f.t).unwrap());
        let mut seen = 0;
        for l in &d.landmarks {
            let lm = mcl_likelihood::Landmark::new(l.id, l.x, l.y);
            let pred = model.predict(&p, &lm);
            if sensor.in_view(&RangeBearing::new(pred.range, pred.bearing)) {
                seen += 1;
            }
        }
        // Every landmark in view is detected, and nothing else (no clutter here).
        assert_eq!(f.detections.len(), seen, "t = {}", f.t);
        for det in &f.detections {
            let l = d
                .landmarks
                .iter()
                .find(|l| Some(l.id) == det.landmark_id)
                .unwrap();
            let lm = mcl_likelihood::Landmark::new(l.id, l.x, l.y);
            let pred = model.predict(&p, &lm);
            zr.push((det.range - pred.range) / s.sensor.sigma_range);
            zb.push(angle_diff(det.bearing, pred.bearing) / s.sensor.sigma_bearing);
            wrong_scale.push((det.range - pred.range) / s.sensor.sigma_range.powi(2));
            ll.push(model.log_likelihood_known(
                &p,
                &RangeBearing::new(det.range, det.bearing),
                &lm,
            ));
        }
    }
    let n = zr.len();
    assert!(n > 5000, "{n} detections");
    let std_normal = Normal::new(0.0, 1.0).unwrap();
    let crit = ks_critical(n);
    let d_r = ks(&mut zr, |z| std_normal.cdf(z));
    let d_b = ks(&mut zb, |z| std_normal.cdf(z));
    assert!(
        d_r < crit,
        "range residuals: D = {d_r}, critical {crit} (alpha 1e-3)"
    );
    assert!(
        d_b < crit,
        "bearing residuals: D = {d_b}, critical {crit} (alpha 1e-3)"
    );
    // Power: had the simulator used σ² where σ belongs (0.01 instead of 0.1), the residuals
    // scaled by σ² would look standard normal; scaled by σ they are 10x too wide. The same
    // test on the wrongly scaled residuals must reject.
    let d_wrong = ks(&mut wrong_scale, |z| std_normal.cdf(z));
    assert!(d_wrong > 10.0 * crit, "{d_wrong}");
    // Mean log-likelihood: E ln q = −ln(2π σ_r σ_φ) − E[(z_r² + z_φ²)/2] = −ln(2π σ_r σ_φ) − 1.
    // The sd of (z_r² + z_φ²)/2 is 1, so the tolerance 4/√n is 4 standard errors.
    let mean_ll = ll.iter().sum::<f64>() / n as f64;
    let want =
        -(2.0 * std::f64::consts::PI * s.sensor.sigma_range * s.sensor.sigma_bearing).ln() - 1.0;
    assert!(
        (mean_ll - want).abs() < 4.0 / (n as f64).sqrt(),
        "{mean_ll} vs {want}"
    );
}

#[test]
fn false_detections_are_poisson_and_uniform() {
    let mut s = measurement_scenario();
    s.duration = 500.0;
    s.sensor.false_detection_rate = 0.7;
    s.sensor.field_of_view = std::f64::consts::PI;
    s.sensor.max_range = 8.0;
    let d = simulate(&s).unwrap();
    let counts: Vec<f64> = d
        .frames
        .iter()
        .map(|f| {
            f.detections
                .iter()
                .filter(|d| d.landmark_id.is_none())
                .count() as f64
        })
        .collect();
    let n = counts.len() as f64;
    let mean = counts.iter().sum::<f64>() / n;
    let var = counts.iter().map(|c| (c - mean).powi(2)).sum::<f64>() / (n - 1.0);
    // Poisson(0.7): mean 0.7, sd of the mean sqrt(0.7/n); 4 standard errors.
    assert!((mean - 0.7).abs() < 4.0 * (0.7 / n).sqrt(), "{mean}");
    // Variance = mean for a Poisson; the sd of the sample variance is about
    // sqrt((μ + 2μ²)/n) = sqrt(1.68/n); 4 standard errors.
    assert!((var - 0.7).abs() < 4.0 * (1.68 / n).sqrt(), "{var}");
    // Ranges uniform on [0, 8], bearings uniform on [−π/2, π/2]: KS, alpha 1e-3.
    let mut r: Vec<f64> = Vec::new();
    let mut b: Vec<f64> = Vec::new();
    for f in &d.frames {
        for det in f.detections.iter().filter(|d| d.landmark_id.is_none()) {
            r.push(det.range);
            b.push(det.bearing);
        }
    }
    let crit = ks_critical(r.len());
    assert!(ks(&mut r, |x| (x / 8.0).clamp(0.0, 1.0)) < crit);
    let half = std::f64::consts::FRAC_PI_2;
    assert!(ks(&mut b, |x| ((x + half) / (2.0 * half)).clamp(0.0, 1.0)) < crit);
}

#[test]
fn noise_free_motion_follows_the_controls_exactly() {
    // Velocity model, α = 0: the truth is the exact integral of the recorded commands.
    let mut s = bundled("default");
    s.duration = 60.0;
    s.motion = MotionSpec::Velocity { alpha: [0.0; 6] };
    let d = simulate(&s).unwrap();
    let Controls::Velocity(c) = &d.controls else {
        panic!()
    };
    let integ = CommandIntegrator::new(c).unwrap();
    let gt = d.ground_truth.as_ref().unwrap();
    let start = pose(&gt[0]);
    for p in gt.iter().step_by(50) {
        let want = start.compose(&integ.increment(0.0, p.t).unwrap());
        // 1e-9: 600 compositions of round-off (each ~1e-15 relative) at coordinates ~10 m.
        assert!(
            pose(p).abs_diff_eq(&want, 1e-9),
            "t = {}: {} vs {want}",
            p.t,
            pose(p)
        );
    }

    // Odometry model, α = 0, a script fast enough (5 cm per step) that amcl's 1 cm rule never
    // applies: the truth is the recorded odometry (whose frame starts at the true start).
    s.motion = MotionSpec::Odometry { alpha: [0.0; 4] };
    s.trajectory.waypoints.clear();
    // The steering law's keys are errors with a script.
    (s.trajectory.speed, s.trajectory.max_turn_rate) = (None, None);
    (s.trajectory.tolerance, s.trajectory.repeat) = (None, false);
    s.trajectory.script = vec![
        ScriptStep {
            duration: 20.0,
            v: 0.5,
            omega: 0.2,
        },
        ScriptStep {
            duration: 40.0,
            v: 0.5,
            omega: -0.1,
        },
    ];
    let d = simulate(&s).unwrap();
    let Controls::Odometry(o) = &d.controls else {
        panic!()
    };
    let gt = d.ground_truth.as_ref().unwrap();
    assert_eq!(o.len(), gt.len());
    for (a, b) in o.iter().zip(gt) {
        assert_eq!(a.t, b.t);
        // 1e-9: as above.
        assert!(pose(a).abs_diff_eq(&pose(b), 1e-9), "t = {}", a.t);
    }
    // And with noise the truth leaves the odometry: the test above has power.
    s.motion = MotionSpec::Odometry {
        alpha: [1e-3, 1e-3, 1e-3, 1e-3],
    };
    let d = simulate(&s).unwrap();
    let (Controls::Odometry(o), Some(gt)) = (&d.controls, &d.ground_truth) else {
        panic!()
    };
    let last = (o.last().unwrap(), gt.last().unwrap());
    assert!((last.0.x - last.1.x).hypot(last.0.y - last.1.y) > 0.05);
}

#[test]
fn velocity_noise_has_the_model_spread() {
    // The velocity model's noise, seen through the simulator: with a constant command, the
    // spread of the one-step displacement along the heading is σ_v·dt with
    // σ_v² = α1 v² + α2 ω² (spec §1). One run, many steps: the per-step residual
    // d − v·dt (chord ≈ arc for ω·dt = 0.02) is ~N(0, (σ_v dt)²).
    let mut s = bundled("default");
    s.duration = 500.0;
    s.trajectory.waypoints.clear();
    // The steering law's keys are errors with a script.
    (s.trajectory.speed, s.trajectory.max_turn_rate) = (None, None);
    (s.trajectory.tolerance, s.trajectory.repeat) = (None, false);
    s.trajectory.script = vec![ScriptStep {
        duration: 500.0,
        v: 1.0,
        omega: 0.2,
    }];
    let alpha = [0.01, 0.0, 0.0, 0.0, 0.0, 0.0];
    s.motion = MotionSpec::Velocity { alpha };
    let d = simulate(&s).unwrap();
    let gt = d.ground_truth.as_ref().unwrap();
    let dt = 0.1;
    let sigma = (alpha[0] * 1.0f64).sqrt() * dt;
    let mut z: Vec<f64> = gt
        .windows(2)
        .map(|w| ((w[1].x - w[0].x).hypot(w[1].y - w[0].y) - 1.0 * dt) / sigma)
        .collect();
    // Bias of the chord vs the arc: v dt (1 − sinc(ω dt / 2)) = 0.1 · 1.7e-5 = 1.7e-6 m,
    // 1.7e-4 σ: negligible against the KS resolution here (1/√5000 ≈ 0.014).
    let n = z.len();
    let d_ks = ks(&mut z, |x| Normal::new(0.0, 1.0).unwrap().cdf(x));
    assert!(d_ks < ks_critical(n), "D = {d_ks}");
    // Power: reading α1 as a standard deviation (σ_v = α1·v = 0.01 instead of 0.1) would make
    // the residuals 10x narrower than N(0, σ²) says.
    let mut narrow: Vec<f64> = z.iter().map(|v| v * 0.1).collect();
    assert!(ks(&mut narrow, |x| Normal::new(0.0, 1.0).unwrap().cdf(x)) > 10.0 * ks_critical(n));
}

#[test]
fn scenario_errors_name_the_place() {
    let e = Scenario::from_toml_str("name = \"x\"\nseed = 1\nduration = [\n").unwrap_err();
    assert!(
        matches!(e, ScenarioError::Toml { line: Some(_), .. }),
        "{e}"
    );
    let mut text = std::fs::read_to_string(repo().join("data/scenarios/default.toml")).unwrap();
    text = text.replace("duration = 120.0", "duration = -1.0");
    let e = Scenario::from_toml_str(&text).unwrap_err();
    assert_eq!(e.to_string(), "duration is -1.0; it must be finite and > 0");
    let text = std::fs::read_to_string(repo().join("data/scenarios/default.toml"))
        .unwrap()
        .replace("measurement_rate = 2.0", "measurement_rate = 3.0");
    let e = Scenario::from_toml_str(&text).unwrap_err();
    assert!(
        e.to_string().starts_with("control_rate / measurement_rate"),
        "{e}"
    );
    let text = std::fs::read_to_string(repo().join("data/scenarios/default.toml"))
        .unwrap()
        .replace("speed = 0.5", "sped = 0.5");
    let e = Scenario::from_toml_str(&text).unwrap_err();
    let ScenarioError::Toml { line, message, .. } = &e else {
        panic!("{e}")
    };
    assert!(message.contains("sped"), "{e}");
    assert!(line.is_some());
    // The models' own checks come through simulate.
    let mut s = bundled("default");
    s.sensor.sigma_range = 0.0;
    let e = simulate(&s).unwrap_err();
    assert!(e.to_string().contains("sigma_range"), "{e}");
    let mut s = bundled("default");
    s.motion = MotionSpec::Velocity {
        alpha: [0.0, -1.0, 0.0, 0.0, 0.0, 0.0],
    };
    assert!(simulate(&s).unwrap_err().to_string().contains("alpha2"));
    // A scenario survives a round trip through TOML.
    let s = bundled("kidnap");
    assert_eq!(
        Scenario::from_toml_str(&s.to_toml_string().unwrap()).unwrap(),
        s
    );
}
