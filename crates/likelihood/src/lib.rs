//! Landmark measurement model for `mcl`: a map of point landmarks with a spatial index, the
//! range-bearing(-signature) model of Probabilistic Robotics (prediction h, its Jacobian H,
//! log-likelihood with known or unknown correspondence, a robust outlier mixture), sampling of
//! measurements and of poses from a measurement, and the structure-of-arrays batch form the
//! particle filter calls.
//!
//! # Conventions
//! * Noise parameters are **standard deviations** (σ_r in m, σ_φ in rad, σ_s unitless); the
//!   book writes their squares.
//! * Densities are in log space (`log_likelihood`), natural log.
//! * Bearings are relative to the sensor heading, wrapped to (−π, π]; residuals go through
//!   `angle_diff`. The sensor sits at `robot_from_sensor` on the robot (default identity):
//!   `world_from_sensor = world_from_robot ∘ robot_from_sensor`.
//!
//! # Example
//! ```
//! use mcl_likelihood::{Detection, Landmark, LandmarkMap, LandmarkModel, MeasurementModel};
//! use mcl_geometry::Pose2;
//! use rand::SeedableRng;
//! use rand_xoshiro::Xoshiro256PlusPlus;
//! let map = LandmarkMap::new(vec![Landmark::new(6, 3.0, 4.0), Landmark::new(7, -1.0, 2.0)])?;
//! let model = LandmarkModel::new(0.1, 0.05)?;
//! let truth = Pose2::new(0.5, 0.5, 0.2)?;
//! let mut rng = Xoshiro256PlusPlus::seed_from_u64(42);
//! let frame: Vec<Detection> = map.landmarks().iter()
//!     .map(|l| Detection::known(l.id, model.sample(&truth, l, &mut rng)))
//!     .collect();
//! // Two particles: the truth scores higher than a pose 1 m off.
//! let (x, y, theta) = ([0.5, 1.5], [0.5, 0.5], [0.2, 0.2]);
//! let mut log_weights = [0.0; 2];
//! model.accumulate_log_likelihood(&frame, &map, &x, &y, &theta, &mut log_weights)?;
//! assert!(log_weights[0] > log_weights[1]);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod batch;
mod map;
mod measurement;
mod model;
mod noise;
mod sensor;

pub use map::{Landmark, LandmarkId, LandmarkMap, MapError};
pub use mcl_math::Precision;
pub use measurement::{
    Detection, RangeBearing, RangeMeasure, SINGLE_BEARING_ERROR, measurement_jacobian, predict,
};
pub use model::{Association, LandmarkModel, LikelihoodError};
pub use noise::{RangeBearingNoise, SIGMA_MAX, SIGMA_MIN, SamplePoseError};
pub use sensor::{ModelError, SensorSpec};

use mcl_geometry::Pose2;

/// A measurement model the particle filter can weight particles with.
///
/// Implemented by [`LandmarkModel`] with `Frame = [Detection]` and `Map = LandmarkMap`.
pub trait MeasurementModel: Send + Sync {
    /// One frame of measurements taken at one time (e.g. `[Detection]`).
    type Frame: ?Sized + Sync;
    /// The map the frame is scored against (e.g. `LandmarkMap`).
    type Map: ?Sized + Sync;
    /// Why a frame could not be scored.
    type Error: std::error::Error + Send + Sync + 'static;

    /// ln p(frame | pose, map): for independent measurements the sum over the frame's
    /// measurements (a model may couple them, e.g. [`LandmarkModel::with_common_bearing`]).
    ///
    /// # Errors
    /// A frame that does not fit the map (e.g. an unknown landmark id).
    fn log_likelihood(
        &self,
        pose: &Pose2,
        frame: &Self::Frame,
        map: &Self::Map,
    ) -> Result<f64, Self::Error>;

    /// Adds ln p(frame | particle i) to `log_weights[i]` for a structure-of-arrays slice.
    /// Validates the frame once up front (unknown landmark id → `Err`, nothing added), then
    /// runs the hot loop with no allocation. This is the filter's hot path.
    ///
    /// # Errors
    /// As [`MeasurementModel::log_likelihood`], plus slices of different lengths; on error
    /// `log_weights` is unchanged.
    fn accumulate_log_likelihood(
        &self,
        frame: &Self::Frame,
        map: &Self::Map,
        x: &[f64],
        y: &[f64],
        theta: &[f64],
        log_weights: &mut [f64],
    ) -> Result<(), Self::Error>;

    /// A pose drawn from one usable measurement of the frame (sensor resetting); `None` if the
    /// frame has none.
    fn sample_pose<R: rand::Rng + ?Sized>(
        &self,
        frame: &Self::Frame,
        map: &Self::Map,
        rng: &mut R,
    ) -> Option<Pose2>;
}
