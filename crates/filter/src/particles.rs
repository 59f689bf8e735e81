//! The structure-of-arrays particle set and the regions particles are drawn from.

use crate::short;
use mcl_geometry::Pose2;
use std::fmt;

/// Particle poses as structure-of-arrays: `x[i]`, `y[i]`, `theta[i]` are particle `i`.
///
/// Three contiguous `f64` arrays let the motion and measurement kernels stream through memory
/// and vectorise; a `Vec<Pose2>` would interleave them.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Particles {
    /// x coordinates (m).
    pub x: Vec<f64>,
    /// y coordinates (m).
    pub y: Vec<f64>,
    /// Headings (rad), in (−π, π].
    pub theta: Vec<f64>,
}

impl Particles {
    /// An empty set with room for `n` particles.
    pub fn with_capacity(n: usize) -> Self {
        Self {
            x: Vec::with_capacity(n),
            y: Vec::with_capacity(n),
            theta: Vec::with_capacity(n),
        }
    }

    /// The particles of a slice of poses.
    pub fn from_poses(poses: &[Pose2]) -> Self {
        let mut p = Self::with_capacity(poses.len());
        for pose in poses {
            p.push(pose);
        }
        p
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// True when there are no particles.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// Particle `i` as a pose.
    ///
    /// # Panics
    /// If `i >= self.len()`.
    pub fn pose(&self, i: usize) -> Pose2 {
        Pose2::new_unchecked(self.x[i], self.y[i], self.theta[i])
    }

    /// Appends a particle.
    pub fn push(&mut self, pose: &Pose2) {
        self.x.push(pose.x());
        self.y.push(pose.y());
        self.theta.push(pose.theta());
    }

    /// Sets the length to `n` (new particles at the origin).
    pub fn resize(&mut self, n: usize) {
        self.x.resize(n, 0.0);
        self.y.resize(n, 0.0);
        self.theta.resize(n, 0.0);
    }

    /// Bytes held by the three arrays' allocations.
    pub fn capacity_bytes(&self) -> usize {
        (self.x.capacity() + self.y.capacity() + self.theta.capacity()) * size_of::<f64>()
    }
}

/// An axis-aligned rectangle of the plane, for global initialisation and random injection.
/// Headings are uniform over (−π, π].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Region {
    x_min: f64,
    x_max: f64,
    y_min: f64,
    y_max: f64,
}

/// Why a [`Region`] was rejected.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub enum RegionError {
    /// A bound is not finite, or a minimum is not below its maximum.
    Bounds {
        /// `"x"` or `"y"`.
        axis: &'static str,
        /// The minimum given.
        min: f64,
        /// The maximum given.
        max: f64,
    },
    /// The width `max − min` overflows `f64` (e.g. [−1e308, 1e308]): no sample would be finite.
    Width {
        /// `"x"` or `"y"`.
        axis: &'static str,
        /// The minimum given.
        min: f64,
        /// The maximum given.
        max: f64,
    },
}

impl fmt::Display for RegionError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Bounds { axis, min, max } => write!(
                f,
                "region {axis} range [{}, {}] is empty or not finite; need min < max",
                short(*min),
                short(*max)
            ),
            Self::Width { axis, min, max } => write!(
                f,
                "region {axis} range [{}, {}] is too wide: its width max - min overflows f64 \
                 (it must be at most {})",
                short(*min),
                short(*max),
                short(f64::MAX)
            ),
        }
    }
}

impl std::error::Error for RegionError {}

impl Region {
    /// The rectangle `[x_min, x_max) × [y_min, y_max)`.
    ///
    /// # Errors
    /// [`RegionError::Bounds`] for a non-finite bound or an empty range, [`RegionError::Width`]
    /// for a range whose width `max − min` overflows (`sample` would give ±∞).
    pub fn new(x_min: f64, x_max: f64, y_min: f64, y_max: f64) -> Result<Self, RegionError> {
        for (axis, min, max) in [("x", x_min, x_max), ("y", y_min, y_max)] {
            if !(min.is_finite() && max.is_finite() && min < max) {
                return Err(RegionError::Bounds { axis, min, max });
            }
            if !(max - min).is_finite() {
                return Err(RegionError::Width { axis, min, max });
            }
        }
        Ok(Self {
            x_min,
            x_max,
            y_min,
            y_max,
        })
    }

    /// `(x_min, x_max, y_min, y_max)`.
    pub fn bounds(&self) -> (f64, f64, f64, f64) {
        (self.x_min, self.x_max, self.y_min, self.y_max)
    }

    /// A pose uniform over the rectangle, with a uniform heading.
    pub fn sample<R: rand::Rng + ?Sized>(&self, rng: &mut R) -> Pose2 {
        use rand::RngExt;
        let u: f64 = rng.random();
        let v: f64 = rng.random();
        let w: f64 = rng.random();
        Pose2::new_unchecked(
            self.x_min + u * (self.x_max - self.x_min),
            self.y_min + v * (self.y_max - self.y_min),
            std::f64::consts::PI * (1.0 - 2.0 * w),
        )
    }
}
