//! A simulated world for the filter's tests: landmarks, a true trajectory driven through the
//! odometry model, and range-bearing frames sampled from the landmark model.

#![allow(dead_code)] // each test binary uses a different part

use mcl_filter::{FilterConfig, Initialization, ParticleFilter, StepReport, UpdateStatus};
use mcl_geometry::Pose2;
use mcl_likelihood::{Detection, Landmark, LandmarkMap, LandmarkModel, SensorSpec};
use mcl_sampling::{MotionModel, OdometryControl, OdometryModel};
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

pub(crate) const ALPHAS: [f64; 4] = [0.02, 0.005, 0.02, 0.005];

pub(crate) struct World {
    pub(crate) map: LandmarkMap,
    pub(crate) truth: Vec<Pose2>,
    pub(crate) controls: Vec<OdometryControl>,
    pub(crate) frames: Vec<Vec<Detection>>,
}

pub(crate) fn sensor_model() -> LandmarkModel {
    LandmarkModel::new(0.1, 0.05)
        .and_then(|m| m.with_sensor(SensorSpec::new(12.0, std::f64::consts::TAU, 0.0)?))
        .expect("valid sensor")
}

pub(crate) fn motion_model() -> OdometryModel {
    OdometryModel::new(ALPHAS).expect("valid alphas")
}

/// A 20 m × 20 m world with `landmarks` random landmarks; the robot drives a loop of radius
/// about 3 m. At step `kidnap_at` the true pose jumps 5 m along +x (the odometry does not see it).
pub(crate) fn world(seed: u64, landmarks: usize, steps: usize, kidnap_at: Option<usize>) -> World {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let lms: Vec<Landmark> = (0..landmarks)
        .map(|i| {
            Landmark::new(
                i as u32 + 1,
                20.0 * rng.random::<f64>(),
                20.0 * rng.random::<f64>(),
            )
        })
        .collect();
    let map = LandmarkMap::new(lms).expect("valid map");
    let motion = motion_model();
    let sensor = sensor_model();
    let mut pose = Pose2::new(7.0, 7.0, 0.0).expect("finite");
    let mut truth = Vec::new();
    let mut controls = Vec::new();
    let mut frames = Vec::new();
    for t in 0..steps {
        let control = OdometryControl::from_increments(0.05, 0.3, 0.05).expect("finite");
        pose = motion.sample(&pose, &control, &mut rng);
        if Some(t) == kidnap_at {
            pose = Pose2::new_unchecked(pose.x() + 5.0, pose.y(), pose.theta());
        }
        let mut frame = Vec::new();
        sensor.sample_frame(&pose, &map, &mut rng, &mut frame);
        truth.push(pose);
        controls.push(control);
        frames.push(frame);
    }
    World {
        map,
        truth,
        controls,
        frames,
    }
}

pub(crate) fn start_pose() -> Pose2 {
    Pose2::new(7.0, 7.0, 0.0).expect("finite")
}

/// A tight Gaussian prior around [`start_pose`] (σ 0.1 m, 0.1 m, 0.05 rad).
pub(crate) fn prior() -> Initialization {
    Initialization::Gaussian(
        mcl_geometry::PoseGaussian::from_variances(start_pose(), [0.01, 0.01, 0.0025])
            .expect("valid prior"),
    )
}

pub(crate) fn filter(
    config: FilterConfig,
    init: Initialization,
) -> ParticleFilter<OdometryModel, LandmarkModel> {
    ParticleFilter::new(motion_model(), sensor_model(), config, init).expect("valid filter")
}

pub(crate) fn position_error(a: &Pose2, b: &Pose2) -> f64 {
    (a.translation() - b.translation()).length()
}

pub(crate) fn arena() -> mcl_filter::Region {
    mcl_filter::Region::new(0.0, 20.0, 0.0, 20.0).expect("valid region")
}

/// Step `t` of `w` through `f`, which must be a normal (not degenerate) update; `what` names
/// the case in the failure message.
pub(crate) fn normal_step(
    f: &mut ParticleFilter<OdometryModel, LandmarkModel>,
    w: &World,
    t: usize,
    what: &str,
) -> StepReport {
    let r = f
        .step(&w.controls[t], &w.frames[t], &w.map)
        .expect("valid frame");
    assert!(
        matches!(r.update, UpdateStatus::Normal { .. }),
        "{what}, step {t}: {r:?}"
    );
    r
}
