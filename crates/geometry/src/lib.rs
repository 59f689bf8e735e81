//! Planar geometry for `mcl`: SE(2) poses, angle helpers, homogeneous transforms and Gaussian
//! poses.
//!
//! # Conventions (stated once, used by every crate of the project)
//! * Units: metres and radians; `f64` throughout.
//! * Vectors are column vectors; a pose `a_from_b` maps `p_in_b` to `p_in_a = R(θ) p_in_b + t`.
//! * θ is measured counter-clockwise from the +x axis and kept in (−π, π] by [`wrap_angle`].
//!   Differences of angles go through [`angle_diff`], never a bare subtraction.
//! * Variables carry their frames: `world_from_robot`, `landmark_in_world`,
//!   `landmark_in_robot`. Compositions then read right to left:
//!   `a_from_c = a_from_b.compose(&b_from_c)`.
//! * Covariances are of `(x, y, θ)` in that order, in m², m·rad and rad².
//!
//! # Example
//! ```
//! use mcl_geometry::{Pose2, PoseError};
//! use glam::DVec2;
//! let world_from_robot = Pose2::new(1.0, 0.0, std::f64::consts::FRAC_PI_2)?;
//! let robot_from_sensor = Pose2::new(0.1, 0.0, 0.0)?;
//! let world_from_sensor = world_from_robot.compose(&robot_from_sensor);
//! let landmark_in_sensor = DVec2::new(2.0, 0.0);
//! let landmark_in_world = world_from_sensor.transform_point(landmark_in_sensor);
//! assert!((landmark_in_world - DVec2::new(1.0, 2.1)).length() < 1e-12);
//! # Ok::<(), PoseError>(())
//! ```

mod angle;
mod gaussian;
mod pose;

pub use angle::{
    CircularMean, CircularMeanError, angle_diff, unit_scale, weighted_circular_mean, wrap_angle,
};
pub use gaussian::{GaussianError, PoseGaussian, symmetrize};
pub use pose::{FromMatrixError, Pose2, PoseError};

/// Re-export of the glam types used in this crate's API.
pub use glam::{DAffine2, DMat3, DVec2, DVec3};
