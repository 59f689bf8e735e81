//! The simulation loop: scenario in, dataset with ground truth out.

use crate::scenario::{DEFAULT_TOLERANCE, MotionSpec, Scenario, ScenarioError, TrajectorySpec};
use mcl_data::{
    Controls, Dataset, Detection, Landmark, MeasurementFrame, TimedPose, VelocityCommand,
    arc_increment,
};
use mcl_geometry::{Pose2, angle_diff};
use mcl_likelihood::{LandmarkMap, LandmarkModel, SensorSpec};
use mcl_sampling::{MotionModel, OdometryControl, OdometryModel, VelocityControl, VelocityModel};
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

/// Steering gain of the waypoint follower [1/s]: ω = clamp(K·α, ±max_turn_rate).
pub const STEERING_GAIN: f64 = 2.0;

/// The three random streams of a run, derived from one seed: the map's, the motion's, the
/// sensor's. Each is the previous one advanced by `jump()` (2^128 draws), so changing, say,
/// the sensor noise leaves the map and the true trajectory bit-identical.
struct Streams {
    map: Xoshiro256PlusPlus,
    motion: Xoshiro256PlusPlus,
    sensor: Xoshiro256PlusPlus,
}

impl Streams {
    fn new(seed: u64) -> Streams {
        let map = Xoshiro256PlusPlus::seed_from_u64(seed);
        let mut motion = map.clone();
        motion.jump();
        let mut sensor = motion.clone();
        sensor.jump();
        Streams {
            map,
            motion,
            sensor,
        }
    }
}

/// What commands the robot: a waypoint follower or a script.
struct Controller<'a> {
    spec: &'a TrajectorySpec,
    /// Next waypoint; `None` once the last was reached (and `repeat` is off).
    target: Option<usize>,
}

impl Controller<'_> {
    /// The command `(v, ω)` at time `t` for the true pose `truth`.
    ///
    /// Waypoints: turn toward the target with ω = clamp(K·α, ±ω_max), where α is the bearing
    /// of the target, and drive at `speed·max(0, cos α)` (slow while facing away). Script: the
    /// step active at `t`; zero after the last.
    fn command(&mut self, t: f64, truth: &Pose2) -> (f64, f64) {
        let spec = self.spec;
        if spec.waypoints.is_empty() {
            let mut end = 0.0;
            for s in &spec.script {
                end += s.duration;
                if t < end {
                    return (s.v, s.omega);
                }
            }
            return (0.0, 0.0);
        }
        let tolerance = spec.tolerance.unwrap_or(DEFAULT_TOLERANCE);
        let n = spec.waypoints.len();
        // Advance past reached waypoints (at most one lap per call).
        for _ in 0..n {
            let Some(i) = self.target else { break };
            let [wx, wy] = spec.waypoints[i];
            if (wx - truth.x()).hypot(wy - truth.y()) > tolerance {
                break;
            }
            self.target = if i + 1 < n {
                Some(i + 1)
            } else if spec.repeat {
                Some(0)
            } else {
                None
            };
        }
        let Some(i) = self.target else {
            return (0.0, 0.0);
        };
        let [wx, wy] = spec.waypoints[i];
        let alpha = angle_diff((wy - truth.y()).atan2(wx - truth.x()), truth.theta());
        let w_max = spec.max_turn_rate.unwrap_or(0.0);
        let omega = (STEERING_GAIN * alpha).clamp(-w_max, w_max);
        let v = spec.speed.unwrap_or(0.0) * alpha.cos().max(0.0);
        (v, omega)
    }
}

/// The true motion, after the scenario's model.
enum Motion {
    Velocity(VelocityModel),
    Odometry(OdometryModel),
}

/// Runs `scenario` and returns the dataset, with ground truth.
///
/// # Algorithm
/// With `dt = 1 / control_rate` and steps `k = 0 .. round(duration · control_rate)`, at
/// `t_k = k / control_rate`:
/// 1. the controller computes `u_k = (v, ω)` from the *true* pose (a perfectly informed
///    planner), recorded as the control at `t_k`;
/// 2. the true pose moves by the motion model's `sample` (velocity model: `u_k` held for `dt`;
///    odometry model: the noise-free odometry increment `arc(u_k, dt)`; the recorded control is
///    then the odometry pose, integrated from `start` (the odometry frame starts aligned
///    with the world));
/// 3. a kidnapping with `at` in `(t_k, t_{k+1}]` replaces the true pose;
/// 4. the ground truth records the pose at `t_{k+1}`, and every `control_rate /
///    measurement_rate`-th step a frame at `t_{k+1}`: `LandmarkModel::sample_frame` (a noisy
///    detection of every landmark in view, then Poisson false detections with no id). A
///    detection whose drawn range is ≤ 0 (the Gaussian range noise of a landmark within a few
///    σ_r of the sensor) is not reported: no sensor measures a negative distance, and the
///    readers reject one.
///
/// Randomness: one `Xoshiro256PlusPlus` from `seed`, with jump-separated streams for the map,
/// the motion and the sensor. The same scenario and seed give the same bits.
///
/// # Errors
/// [`ScenarioError`]: an invalid parameter (named), a model rejecting its noise, or
/// [`ScenarioError::Diverged`] when the true pose leaves the dataset bounds (a trajectory too
/// long for them, or huge motion noise), [`ScenarioError::OdometryDiverged`] when the odometry
/// model's recorded odometry pose does.
pub fn simulate(scenario: &Scenario) -> Result<Dataset, ScenarioError> {
    scenario.validate()?;
    let mut rng = Streams::new(scenario.seed);

    // Map.
    let landmarks: Vec<Landmark> = match &scenario.map.random {
        Some(r) => (0..r.count)
            .map(|i| Landmark {
                id: r.first_id + i,
                x: r.x[0] + (r.x[1] - r.x[0]) * rng.map.random::<f64>(),
                y: r.y[0] + (r.y[1] - r.y[0]) * rng.map.random::<f64>(),
                signature: None,
            })
            .collect(),
        None => scenario
            .map
            .landmarks
            .iter()
            .map(|l| Landmark {
                id: l.id,
                x: l.x,
                y: l.y,
                signature: l.signature,
            })
            .collect(),
    };
    let map = LandmarkMap::new(
        landmarks
            .iter()
            .map(|l| {
                let m = mcl_likelihood::Landmark::new(l.id, l.x, l.y);
                match l.signature {
                    Some(s) => m.with_signature(s),
                    None => m,
                }
            })
            .collect(),
    )
    .map_err(ScenarioError::Map)?;

    // Models.
    let s = &scenario.sensor;
    let mut sensor_model =
        LandmarkModel::new(s.sigma_range, s.sigma_bearing).map_err(ScenarioError::Sensor)?;
    if let Some(sig) = s.sigma_signature {
        sensor_model = sensor_model
            .with_sigma_signature(sig)
            .map_err(ScenarioError::Sensor)?;
    }
    let sensor_model = sensor_model
        .with_common_bearing(s.common_bearing)
        .map_err(ScenarioError::Sensor)?
        .with_sensor(
            SensorSpec::new(s.max_range, s.field_of_view, s.false_detection_rate)
                .map_err(ScenarioError::Sensor)?,
        )
        .map_err(ScenarioError::Sensor)?;
    let motion = match scenario.motion {
        MotionSpec::Velocity { alpha } => {
            Motion::Velocity(VelocityModel::new(alpha).map_err(ScenarioError::Motion)?)
        }
        MotionSpec::Odometry { alpha } => {
            Motion::Odometry(OdometryModel::new(alpha).map_err(ScenarioError::Motion)?)
        }
    };

    let steps = (scenario.duration * scenario.control_rate).round() as u64;
    let every = (scenario.control_rate / scenario.measurement_rate).round() as u64;
    let dt = 1.0 / scenario.control_rate;
    let time = |k: u64| k as f64 / scenario.control_rate;
    let [sx, sy, st] = scenario.trajectory.start;
    let mut truth = Pose2::new_unchecked(sx, sy, st);
    let mut odometry = truth;
    let mut controller = Controller {
        spec: &scenario.trajectory,
        target: Some(0),
    };
    let pose_at = |t: f64, p: &Pose2| TimedPose {
        t,
        x: p.x(),
        y: p.y(),
        theta: p.theta(),
    };
    let mut commands = Vec::new();
    let mut odometry_poses = Vec::new();
    let mut ground_truth = vec![pose_at(0.0, &truth)];
    let mut frames = Vec::new();
    let mut scratch = Vec::new();
    if matches!(motion, Motion::Odometry(_)) {
        odometry_poses.push(pose_at(0.0, &odometry));
    }
    for k in 0..steps {
        let (t, t_next) = (time(k), time(k + 1));
        let (v, omega) = controller.command(t, &truth);
        match &motion {
            Motion::Velocity(model) => {
                commands.push(VelocityCommand { t, v, omega });
                let u = VelocityControl::new(v, omega, dt).map_err(ScenarioError::Motion)?;
                truth = model.sample(&truth, &u, &mut rng.motion);
            }
            Motion::Odometry(model) => {
                let next = odometry.compose(&arc_increment(v, omega, dt));
                let u = OdometryControl::from_poses(&odometry, &next);
                truth = model.sample(&truth, &u, &mut rng.motion);
                odometry = next;
                if !(odometry.x().abs() <= mcl_data::MAX_ABS_COORDINATE
                    && odometry.y().abs() <= mcl_data::MAX_ABS_COORDINATE)
                {
                    return Err(ScenarioError::OdometryDiverged {
                        t: t_next,
                        pose: [odometry.x(), odometry.y(), odometry.theta()],
                    });
                }
                odometry_poses.push(pose_at(t_next, &odometry));
            }
        }
        for kid in &scenario.kidnap {
            if kid.at > t && kid.at <= t_next {
                truth = Pose2::new_unchecked(kid.to[0], kid.to[1], kid.to[2]);
            }
        }
        if !(truth.x().abs() <= mcl_data::MAX_ABS_COORDINATE
            && truth.y().abs() <= mcl_data::MAX_ABS_COORDINATE
            && truth.theta().abs() <= mcl_data::MAX_ABS_ANGLE)
        {
            return Err(ScenarioError::Diverged {
                t: t_next,
                pose: [truth.x(), truth.y(), truth.theta()],
            });
        }
        ground_truth.push(pose_at(t_next, &truth));
        if (k + 1) % every == 0 {
            scratch.clear();
            sensor_model.sample_frame(&truth, &map, &mut rng.sensor, &mut scratch);
            frames.push(MeasurementFrame {
                t: t_next,
                detections: scratch
                    .iter()
                    .filter(|d| d.measurement.range > 0.0)
                    .map(|d| Detection {
                        landmark_id: d.id.map(|id| id.0),
                        range: d.measurement.range,
                        bearing: d.measurement.bearing,
                        signature: d.measurement.signature,
                    })
                    .collect(),
            });
        }
    }
    let controls = match motion {
        Motion::Velocity(_) => Controls::Velocity(commands),
        Motion::Odometry(_) => Controls::Odometry(odometry_poses),
    };
    let dataset = Dataset {
        name: scenario.name.clone(),
        t0: 0.0,
        landmarks,
        controls,
        frames,
        ground_truth: Some(ground_truth),
    };
    dataset.validate().map_err(ScenarioError::Data)?;
    Ok(dataset)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::ScriptStep;

    fn scenario() -> Scenario {
        Scenario::from_toml_str(
            r#"
name = "unit"
seed = 3
duration = 10.0
control_rate = 10.0
measurement_rate = 2.0
[map]
landmarks = [ { id = 1, x = 3.0, y = 0.0 }, { id = 2, x = 0.0, y = 3.0 } ]
[trajectory]
start = [0.0, 0.0, 0.0]
waypoints = [[2.0, 0.0], [2.0, 2.0], [0.0, 2.0], [0.0, 0.0]]
speed = 0.5
max_turn_rate = 1.0
repeat = true
[motion]
model = "velocity"
alpha = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
[sensor]
max_range = 10.0
field_of_view = 6.283185307179586
sigma_range = 0.1
sigma_bearing = 0.05
"#,
        )
        .unwrap()
    }

    #[test]
    fn counts_and_times() {
        let d = simulate(&scenario()).unwrap();
        assert_eq!(d.controls.len(), 100);
        let gt = d.ground_truth.as_ref().unwrap();
        assert_eq!(gt.len(), 101);
        assert_eq!(d.frames.len(), 20);
        // Frames fall on ground-truth times exactly.
        assert_eq!(d.frames[0].t, gt[5].t);
        assert_eq!(d.frames[19].t, 10.0);
        // Full circle, 10 m range, no clutter: both landmarks in every frame.
        assert!(d.frames.iter().all(|f| f.detections.len() == 2));
    }

    /// `[sensor] common_bearing` reaches the sensor model: with a tiny independent σ_φ, the two
    /// detections of a frame carry the same bearing error (to 1e-4 rad), and it varies
    /// between frames with about τ's size (without the key all errors would be ~1e-6).
    #[test]
    fn common_bearing_is_shared_within_a_frame() {
        let mut s = scenario();
        s.sensor.sigma_bearing = 1e-6;
        s.sensor.common_bearing = 0.05;
        let d = simulate(&s).unwrap();
        let gt = d.ground_truth.as_ref().unwrap();
        let mut sum_sq = 0.0;
        for (i, f) in d.frames.iter().enumerate() {
            let g = &gt[5 * (i + 1)];
            assert_eq!(f.t, g.t);
            let e: Vec<f64> = f
                .detections
                .iter()
                .map(|det| {
                    let l = d
                        .landmarks
                        .iter()
                        .find(|l| Some(l.id) == det.landmark_id)
                        .unwrap();
                    let predicted = mcl_geometry::angle_diff((l.y - g.y).atan2(l.x - g.x), g.theta);
                    mcl_geometry::angle_diff(det.bearing, predicted)
                })
                .collect();
            assert_eq!(e.len(), 2);
            assert!((e[0] - e[1]).abs() < 1e-4, "frame {i}: {e:?}");
            sum_sq += e[0] * e[0];
        }
        // 20 frames: the RMS of the common offset is τ = 0.05 within a factor ~1.5
        // (χ²₂₀: the 0.1 % quantiles of s/τ are 0.54 and 1.51).
        let rms = (sum_sq / d.frames.len() as f64).sqrt();
        assert!(rms > 0.027 && rms < 0.076, "{rms}");
    }

    #[test]
    fn waypoint_follower_reaches_waypoints() {
        let mut s = scenario();
        s.duration = 60.0;
        s.trajectory.repeat = false;
        let d = simulate(&s).unwrap();
        let gt = d.ground_truth.as_ref().unwrap();
        // Every waypoint is passed within the tolerance, in order; at the end the robot stops
        // at the last one (0, 0).
        let mut next = 0;
        for p in gt {
            if next < 4 {
                let [wx, wy] = s.trajectory.waypoints[next];
                if (p.x - wx).hypot(p.y - wy) <= DEFAULT_TOLERANCE {
                    next += 1;
                }
            }
        }
        assert_eq!(next, 4);
        let last = gt.last().unwrap();
        assert!(last.x.hypot(last.y) <= DEFAULT_TOLERANCE);
    }

    #[test]
    fn script_is_followed_then_stops() {
        let mut s = scenario();
        s.trajectory.waypoints.clear();
        // The steering law's keys are errors with a script.
        (s.trajectory.speed, s.trajectory.max_turn_rate) = (None, None);
        s.trajectory.repeat = false;
        s.trajectory.script = vec![
            ScriptStep {
                duration: 2.0,
                v: 0.5,
                omega: 0.0,
            },
            ScriptStep {
                duration: 1.0,
                v: 0.0,
                omega: 0.5,
            },
        ];
        let d = simulate(&s).unwrap();
        let Controls::Velocity(c) = &d.controls else {
            panic!()
        };
        assert_eq!((c[0].v, c[0].omega), (0.5, 0.0));
        assert_eq!((c[19].v, c[20].v, c[20].omega), (0.5, 0.0, 0.5));
        assert_eq!((c[30].v, c[30].omega), (0.0, 0.0));
        let gt = d.ground_truth.as_ref().unwrap();
        let end = gt.last().unwrap();
        // Noise-free: 1 m ahead, then 0.5 rad on the spot. 1e-9: 100 compositions of round-off.
        assert!((end.x - 1.0).abs() < 1e-9 && end.y.abs() < 1e-9 && (end.theta - 0.5).abs() < 1e-9);
    }
}
