//! `Pose2`: a rigid transform of the plane, SE(2), in (x, y, θ) form.

use crate::angle::{angle_diff, wrap_angle};
use glam::{DAffine2, DMat3, DVec2, DVec3};
use std::fmt;
use std::ops::Mul;

/// A 2-D pose, or equivalently the rigid transform `a_from_b` that maps coordinates in frame `b`
/// to coordinates in frame `a`.
///
/// # Conventions
/// * `(x, y)` is the origin of frame `b` expressed in frame `a`; `theta` is the rotation from
///   `a`'s +x axis to `b`'s +x axis, counter-clockwise positive, in radians, kept in (−π, π].
/// * Points are column vectors: `p_in_a = R(θ)·p_in_b + t`, and the homogeneous matrix is
///   `[[cos θ, −sin θ, x], [sin θ, cos θ, y], [0, 0, 1]]` (course notes eq. 28–29).
/// * Name variables by their frames, `world_from_robot`, so that compositions read right to left:
///   `a_from_c = a_from_b.compose(b_from_c)`.
///
/// # Example
/// ```
/// use mcl_geometry::{Pose2, PoseError};
/// use glam::DVec2;
/// let world_from_robot = Pose2::new(2.0, 1.0, std::f64::consts::FRAC_PI_2)?;
/// let landmark_in_robot = DVec2::new(1.0, 0.0); // one metre straight ahead
/// let landmark_in_world = world_from_robot.transform_point(landmark_in_robot);
/// assert!((landmark_in_world - DVec2::new(2.0, 2.0)).length() < 1e-12);
/// assert!((world_from_robot.inverse_transform_point(landmark_in_world) - landmark_in_robot)
///     .length() < 1e-12);
/// # Ok::<(), PoseError>(())
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Pose2 {
    x: f64,
    y: f64,
    theta: f64,
}

/// Why a pose could not be built.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub enum PoseError {
    /// A coordinate is NaN or infinite.
    NonFinite {
        /// Which coordinate: `"x"`, `"y"` or `"theta"`.
        field: &'static str,
        /// The value given.
        value: f64,
    },
}

impl fmt::Display for PoseError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::NonFinite { field, value } => {
                write!(f, "pose coordinate {field} is {value}; it must be finite")
            }
        }
    }
}

impl std::error::Error for PoseError {}

/// Why a 3×3 matrix is not a rigid transform of the plane.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub enum FromMatrixError {
    /// An entry is NaN or infinite.
    NonFinite {
        /// Row of the entry (0-based).
        row: usize,
        /// Column of the entry (0-based).
        col: usize,
        /// Its value.
        value: f64,
    },
    /// The bottom row is not `[0, 0, 1]`.
    NotAffine {
        /// The bottom row found.
        bottom_row: [f64; 3],
    },
    /// The upper-left 2×2 block is not orthonormal: `max |RᵀR − I|` exceeds the tolerance.
    NotOrthonormal {
        /// The largest entry of `|RᵀR − I|`.
        deviation: f64,
    },
    /// The upper-left block is orthonormal but a reflection (determinant −1).
    Reflection {
        /// Its determinant.
        determinant: f64,
    },
    /// The tolerance of [`Pose2::from_matrix_with_tolerance`] is NaN, negative or infinite.
    InvalidTolerance {
        /// The tolerance given.
        tolerance: f64,
    },
}

impl fmt::Display for FromMatrixError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::NonFinite { row, col, value } => {
                write!(
                    f,
                    "matrix entry ({row}, {col}) is {value}; it must be finite"
                )
            }
            Self::NotAffine { bottom_row } => {
                write!(
                    f,
                    "bottom row is {bottom_row:?}, not [0, 0, 1]: not a rigid transform"
                )
            }
            Self::NotOrthonormal { deviation } => write!(
                f,
                "rotation block is not orthonormal (max |RᵀR − I| = {deviation:e}): not a rigid transform"
            ),
            Self::Reflection { determinant } => write!(
                f,
                "rotation block has determinant {determinant}: a reflection, not a rotation"
            ),
            Self::InvalidTolerance { tolerance } => write!(
                f,
                "from_matrix tolerance is {tolerance}; it must be finite and >= 0"
            ),
        }
    }
}

impl std::error::Error for FromMatrixError {}

impl Pose2 {
    /// The identity transform (0, 0, 0).
    pub const IDENTITY: Pose2 = Pose2 {
        x: 0.0,
        y: 0.0,
        theta: 0.0,
    };

    /// A pose from its coordinates; `theta` is wrapped to (−π, π] by [`wrap_angle`].
    ///
    /// # Errors
    /// [`PoseError::NonFinite`] if any coordinate is NaN or infinite.
    pub fn new(x: f64, y: f64, theta: f64) -> Result<Self, PoseError> {
        for (field, value) in [("x", x), ("y", y), ("theta", theta)] {
            if !value.is_finite() {
                return Err(PoseError::NonFinite { field, value });
            }
        }
        Ok(Self::new_unchecked(x, y, theta))
    }

    /// A pose from its coordinates without the finiteness check; `theta` is still wrapped.
    ///
    /// For hot paths whose inputs are finite by construction. A non-finite input gives a pose
    /// for which [`Pose2::is_finite`] is false (a non-finite heading becomes NaN).
    #[inline]
    pub fn new_unchecked(x: f64, y: f64, theta: f64) -> Self {
        Self {
            x,
            y,
            theta: wrap_angle(theta),
        }
    }

    /// The identity transform (0, 0, 0).
    #[inline]
    pub const fn identity() -> Self {
        Self::IDENTITY
    }

    /// x coordinate of the origin (m).
    #[inline]
    pub const fn x(&self) -> f64 {
        self.x
    }

    /// y coordinate of the origin (m).
    #[inline]
    pub const fn y(&self) -> f64 {
        self.y
    }

    /// Heading (rad), in (−π, π].
    #[inline]
    pub const fn theta(&self) -> f64 {
        self.theta
    }

    /// The translation `(x, y)`.
    #[inline]
    pub const fn translation(&self) -> DVec2 {
        DVec2::new(self.x, self.y)
    }

    /// `(x, y, θ)` as a vector.
    #[inline]
    pub const fn to_vec3(&self) -> DVec3 {
        DVec3::new(self.x, self.y, self.theta)
    }

    /// True when x, y and θ are all finite.
    #[inline]
    pub fn is_finite(&self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.theta.is_finite()
    }

    /// `a_from_c = a_from_b.compose(b_from_c)`: apply `b_from_c` first, then `self`.
    ///
    /// ```text
    /// x = x_ab + cos θ_ab · x_bc − sin θ_ab · y_bc
    /// y = y_ab + sin θ_ab · x_bc + cos θ_ab · y_bc
    /// θ = wrap(θ_ab + θ_bc)
    /// ```
    #[inline]
    pub fn compose(&self, other: &Pose2) -> Pose2 {
        let (s, c) = self.theta.sin_cos();
        Pose2::new_unchecked(
            self.x + c * other.x - s * other.y,
            self.y + s * other.x + c * other.y,
            self.theta + other.theta,
        )
    }

    /// The inverse transform: `b_from_a = a_from_b.inverse()`, `(−Rᵀt, −θ)`.
    #[inline]
    pub fn inverse(&self) -> Pose2 {
        let (s, c) = self.theta.sin_cos();
        Pose2::new_unchecked(
            -(c * self.x + s * self.y),
            s * self.x - c * self.y,
            -self.theta,
        )
    }

    /// `self⁻¹ ∘ other`: `other` expressed in `self`'s frame.
    ///
    /// With two odometry poses `world_from_odom_prev` and `world_from_odom_now`,
    /// `world_from_odom_prev.between(&world_from_odom_now)` is the motion increment in the
    /// previous robot frame, `prev_from_now`.
    #[inline]
    pub fn between(&self, other: &Pose2) -> Pose2 {
        let (s, c) = self.theta.sin_cos();
        let (dx, dy) = (other.x - self.x, other.y - self.y);
        Pose2::new_unchecked(c * dx + s * dy, -s * dx + c * dy, other.theta - self.theta)
    }

    /// Maps a point from this pose's frame into the parent frame: `p_in_a = R p_in_b + t`.
    #[inline]
    pub fn transform_point(&self, p: DVec2) -> DVec2 {
        let (s, c) = self.theta.sin_cos();
        DVec2::new(self.x + c * p.x - s * p.y, self.y + s * p.x + c * p.y)
    }

    /// Maps a point from the parent frame into this pose's frame: `p_in_b = Rᵀ (p_in_a − t)`.
    #[inline]
    pub fn inverse_transform_point(&self, p: DVec2) -> DVec2 {
        let (s, c) = self.theta.sin_cos();
        let (dx, dy) = (p.x - self.x, p.y - self.y);
        DVec2::new(c * dx + s * dy, -s * dx + c * dy)
    }

    /// The same transform as a glam [`DAffine2`].
    pub fn to_affine(&self) -> DAffine2 {
        DAffine2::from_angle_translation(self.theta, self.translation())
    }

    /// The homogeneous matrix `[[R, t], [0, 1]]` (course notes eq. 28–29), column-major as glam
    /// stores it.
    pub fn to_matrix(&self) -> DMat3 {
        let (s, c) = self.theta.sin_cos();
        DMat3::from_cols(
            DVec3::new(c, s, 0.0),
            DVec3::new(-s, c, 0.0),
            DVec3::new(self.x, self.y, 1.0),
        )
    }

    /// Default tolerance of [`Pose2::from_matrix`] on `|RᵀR − I|` and the bottom row: a matrix
    /// built from a pose and multiplied a few hundred times stays within 1e-12; 1e-9 leaves room
    /// for matrices written out with 10 significant digits.
    pub const FROM_MATRIX_TOLERANCE: f64 = 1e-9;

    /// The pose of a homogeneous rigid transform, with [`Pose2::FROM_MATRIX_TOLERANCE`].
    ///
    /// # Errors
    /// [`FromMatrixError`] naming the defect: a non-finite entry, a bottom row other than
    /// `[0, 0, 1]`, a non-orthonormal rotation block, or a reflection.
    pub fn from_matrix(m: &DMat3) -> Result<Pose2, FromMatrixError> {
        Self::from_matrix_with_tolerance(m, Self::FROM_MATRIX_TOLERANCE)
    }

    /// As [`Pose2::from_matrix`], with an explicit tolerance on the bottom row and on
    /// `max |RᵀR − I|`.
    ///
    /// # Errors
    /// As [`Pose2::from_matrix`], and [`FromMatrixError::InvalidTolerance`] if `tolerance` is
    /// NaN (every comparison with it is false, so any matrix would pass), negative or infinite.
    pub fn from_matrix_with_tolerance(m: &DMat3, tolerance: f64) -> Result<Pose2, FromMatrixError> {
        if !(tolerance.is_finite() && tolerance >= 0.0) {
            return Err(FromMatrixError::InvalidTolerance { tolerance });
        }
        let e = |row: usize, col: usize| m.col(col)[row];
        for row in 0..3 {
            for col in 0..3 {
                let value = e(row, col);
                if !value.is_finite() {
                    return Err(FromMatrixError::NonFinite { row, col, value });
                }
            }
        }
        let bottom_row = [e(2, 0), e(2, 1), e(2, 2)];
        if bottom_row[0].abs() > tolerance
            || bottom_row[1].abs() > tolerance
            || (bottom_row[2] - 1.0).abs() > tolerance
        {
            return Err(FromMatrixError::NotAffine { bottom_row });
        }
        let (a, b, c, d) = (e(0, 0), e(0, 1), e(1, 0), e(1, 1));
        // RᵀR − I for R = [[a, b], [c, d]].
        let deviation = (a * a + c * c - 1.0)
            .abs()
            .max((b * b + d * d - 1.0).abs())
            .max((a * b + c * d).abs());
        if deviation > tolerance {
            return Err(FromMatrixError::NotOrthonormal { deviation });
        }
        let determinant = a * d - b * c;
        if determinant < 0.0 {
            return Err(FromMatrixError::Reflection { determinant });
        }
        Ok(Pose2::new_unchecked(e(0, 2), e(1, 2), c.atan2(a)))
    }

    /// True when the positions differ by at most `max_abs_diff` in x and in y and the headings by
    /// at most `max_abs_diff` through [`angle_diff`], so that π and −π + 1e-16 compare equal.
    pub fn abs_diff_eq(&self, other: &Pose2, max_abs_diff: f64) -> bool {
        (self.x - other.x).abs() <= max_abs_diff
            && (self.y - other.y).abs() <= max_abs_diff
            && angle_diff(self.theta, other.theta).abs() <= max_abs_diff
    }
}

impl fmt::Display for Pose2 {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "({}, {}, {})", self.x, self.y, self.theta)
    }
}

/// `a_from_b * b_from_c` is [`Pose2::compose`].
impl Mul<Pose2> for Pose2 {
    type Output = Pose2;
    #[inline]
    fn mul(self, rhs: Pose2) -> Pose2 {
        self.compose(&rhs)
    }
}

/// `a_from_b * p_in_b` is [`Pose2::transform_point`].
impl Mul<DVec2> for Pose2 {
    type Output = DVec2;
    #[inline]
    fn mul(self, rhs: DVec2) -> DVec2 {
        self.transform_point(rhs)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn new_rejects_non_finite() {
        assert!(matches!(
            Pose2::new(f64::NAN, 0.0, 0.0),
            Err(PoseError::NonFinite { field: "x", .. })
        ));
        assert!(matches!(
            Pose2::new(0.0, f64::INFINITY, 0.0),
            Err(PoseError::NonFinite { field: "y", .. })
        ));
        assert!(matches!(
            Pose2::new(0.0, 0.0, f64::NEG_INFINITY),
            Err(PoseError::NonFinite { field: "theta", .. })
        ));
        let msg = Pose2::new(0.0, 0.0, f64::NAN).unwrap_err().to_string();
        assert!(msg.contains("theta") && msg.contains("NaN"), "{msg}");
    }

    #[test]
    fn new_wraps_theta() {
        assert_eq!(Pose2::new(0.0, 0.0, -PI).unwrap().theta(), PI);
        assert!((Pose2::new(0.0, 0.0, 2.0 * PI + 0.1).unwrap().theta() - 0.1).abs() < 1e-15);
    }

    #[test]
    fn hand_computed_compose() {
        let a = Pose2::new(1.0, 2.0, PI / 2.0).unwrap();
        let b = Pose2::new(3.0, 0.5, PI / 4.0).unwrap();
        let c = a.compose(&b);
        // R(π/2)·(3, 0.5) = (−0.5, 3); 1e-15: cos(π/2) = 6e-17 rounding.
        assert!(c.abs_diff_eq(&Pose2::new(0.5, 5.0, 3.0 * PI / 4.0).unwrap(), 1e-15));
    }

    #[test]
    fn from_matrix_defects() {
        let good = Pose2::new(1.0, -2.0, 0.3).unwrap().to_matrix();
        assert!(
            Pose2::from_matrix(&good)
                .unwrap()
                .abs_diff_eq(&Pose2::new(1.0, -2.0, 0.3).unwrap(), 1e-15)
        );

        let mut m = good;
        m.z_axis.z = 2.0;
        assert!(matches!(
            Pose2::from_matrix(&m),
            Err(FromMatrixError::NotAffine { .. })
        ));

        let mut m = good;
        m.x_axis.x *= 1.01;
        assert!(matches!(
            Pose2::from_matrix(&m),
            Err(FromMatrixError::NotOrthonormal { .. })
        ));

        let mut m = good;
        m.y_axis = -m.y_axis; // flip one column of R: a reflection
        m.y_axis.z = 0.0;
        assert!(matches!(
            Pose2::from_matrix(&m),
            Err(FromMatrixError::Reflection { .. })
        ));

        let mut m = good;
        m.z_axis.x = f64::NAN;
        assert_eq!(
            Pose2::from_matrix(&m)
                .map_err(|e| matches!(e, FromMatrixError::NonFinite { row: 0, col: 2, .. })),
            Err(true)
        );
    }
}
