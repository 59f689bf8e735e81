//! Seeded simulator for `mcl`: a scenario (TOML) becomes a [`Dataset`](mcl_data::Dataset) with
//! ground truth, bit-identical for the same scenario and seed.
//!
//! * [`Scenario`]: the file format (documented on the type): a map (listed or random from the
//!   seed), a trajectory (waypoints with a steering law, or a control script), the motion
//!   model's noise (velocity or odometry model, after `mcl-sampling`), the sensor (max range,
//!   field of view, noise, false-detection rate, after `mcl-likelihood`), rates, duration,
//!   seed, and optional kidnappings.
//! * [`simulate`]: runs it. The true motion is drawn with `mcl_sampling`'s `sample`, the
//!   frames with `mcl_likelihood::LandmarkModel::sample_frame`: the simulator has no noise code
//!   of its own, so its data follow the filter's models exactly.
//!
//! # Example
//! ```
//! let scenario = mcl_sim::Scenario::from_toml_str(r#"
//! name = "doc"
//! seed = 1
//! duration = 5.0
//! control_rate = 10.0
//! measurement_rate = 2.0
//! [map]
//! random = { count = 10, x = [-5.0, 5.0], y = [-5.0, 5.0] }
//! [trajectory]
//! start = [0.0, 0.0, 0.0]
//! script = [ { duration = 5.0, v = 0.3, omega = 0.1 } ]
//! [motion]
//! model = "velocity"
//! alpha = [0.01, 0.001, 0.001, 0.01, 0.0001, 0.0001]
//! [sensor]
//! max_range = 6.0
//! field_of_view = 3.141592653589793
//! sigma_range = 0.1
//! sigma_bearing = 0.05
//! false_detection_rate = 0.2
//! "#)?;
//! let a = mcl_sim::simulate(&scenario)?;
//! let b = mcl_sim::simulate(&scenario)?;
//! assert_eq!(a, b);
//! assert_eq!(a.frames.len(), 10);
//! # Ok::<(), mcl_sim::ScenarioError>(())
//! ```

mod scenario;
mod simulate;

pub use scenario::{
    DEFAULT_TOLERANCE, Kidnap, LandmarkSpec, MAX_ALPHA, MAX_FALSE_DETECTION_RATE,
    MAX_FALSE_DETECTIONS, MAX_LANDMARKS, MAX_SIGMA_BEARING, MAX_SIGMA_RANGE, MAX_SIGNATURE,
    MAX_STEPS, MapSpec, MotionSpec, RandomMap, Scenario, ScenarioError, ScriptStep, SensorParams,
    TrajectorySpec,
};
pub use simulate::{STEERING_GAIN, simulate};
