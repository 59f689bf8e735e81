//! `PoseGaussian`: a Gaussian belief over a pose, mean plus 3×3 covariance.

use crate::angle::angle_diff;
use crate::pose::Pose2;
use glam::{DMat3, DVec3};
use std::fmt;

/// A Gaussian over poses: `mean` and the covariance `cov` of `(x, y, θ)`.
///
/// The heading is an angle: every residual against the mean goes through [`angle_diff`], so a
/// pose at θ = π − ε and a mean at −π + ε are 2ε apart, not 2π − 2ε. The Gaussian is a good
/// description only while the heading spread is well below π.
///
/// # Example
/// ```
/// use mcl_geometry::{Pose2, PoseGaussian};
/// use glam::{DMat3, DVec3};
/// let world_from_robot = PoseGaussian::new(
///     Pose2::new(1.0, 2.0, 0.0)?,
///     DMat3::from_diagonal(DVec3::new(0.01, 0.01, 0.001)),
/// )?;
/// // One standard deviation along x is Mahalanobis distance 1.
/// let d = world_from_robot.mahalanobis(&Pose2::new(1.1, 2.0, 0.0)?)?;
/// assert!((d - 1.0).abs() < 1e-12);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PoseGaussian {
    /// The mean pose.
    pub mean: Pose2,
    /// Covariance of `(x, y, θ)` in m², m·rad and rad²; symmetric positive semi-definite.
    pub cov: DMat3,
}

/// Why a covariance was rejected or could not be used.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub enum GaussianError {
    /// An entry is NaN or infinite.
    NonFinite {
        /// Row of the entry (0-based).
        row: usize,
        /// Column of the entry (0-based).
        col: usize,
        /// Its value.
        value: f64,
    },
    /// `cov[row][col]` and `cov[col][row]` differ by more than 1e-9 relative to the diagonal.
    NotSymmetric {
        /// Row of the first asymmetric pair.
        row: usize,
        /// Column of the first asymmetric pair.
        col: usize,
    },
    /// The covariance has a negative eigenvalue (beyond round-off).
    NotPositiveSemiDefinite,
    /// The covariance is singular, so a Mahalanobis distance is undefined.
    Singular,
}

impl fmt::Display for GaussianError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::NonFinite { row, col, value } => {
                write!(
                    f,
                    "covariance entry ({row}, {col}) is {value}; it must be finite"
                )
            }
            Self::NotSymmetric { row, col } => {
                write!(
                    f,
                    "covariance entries ({row}, {col}) and ({col}, {row}) differ: not symmetric"
                )
            }
            Self::NotPositiveSemiDefinite => {
                write!(
                    f,
                    "covariance has a negative eigenvalue: not positive semi-definite"
                )
            }
            Self::Singular => write!(f, "covariance is singular: Mahalanobis distance undefined"),
        }
    }
}

impl std::error::Error for GaussianError {}

/// Entry (row, col) of a glam matrix (glam stores columns).
#[inline]
fn at(m: &DMat3, row: usize, col: usize) -> f64 {
    m.col(col)[row]
}

/// Lower Cholesky factor of a symmetric 3×3 matrix, or `None` if it is not positive definite.
fn cholesky(m: &DMat3) -> Option<[[f64; 3]; 3]> {
    let mut l = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..=i {
            let mut s = at(m, i, j);
            for k in 0..j {
                s -= l[i][k] * l[j][k];
            }
            if i == j {
                // NaN too, not only `s <= 0`: a NaN pivot (an overflow to inf times a zero,
                // from a huge off-diagonal entry over a tiny diagonal) is no Cholesky factor.
                if s <= 0.0 || s.is_nan() {
                    return None;
                }
                l[i][i] = s.sqrt();
            } else {
                l[i][j] = s / l[j][j];
            }
        }
    }
    Some(l)
}

impl PoseGaussian {
    /// A Gaussian from a mean and a covariance.
    ///
    /// # Errors
    /// [`GaussianError`] if an entry is non-finite, the matrix is not symmetric (1e-9 relative to
    /// the largest diagonal entry, which allows the round-off of a `J Σ Jᵀ` product), or it has an
    /// eigenvalue below −1e-12 times its largest diagonal entry.
    pub fn new(mean: Pose2, cov: DMat3) -> Result<Self, GaussianError> {
        for row in 0..3 {
            for col in 0..3 {
                let value = at(&cov, row, col);
                if !value.is_finite() {
                    return Err(GaussianError::NonFinite { row, col, value });
                }
            }
        }
        let scale = (0..3)
            .map(|i| at(&cov, i, i).abs())
            .fold(0.0, f64::max)
            .max(f64::MIN_POSITIVE);
        for row in 0..3 {
            for col in row + 1..3 {
                if (at(&cov, row, col) - at(&cov, col, row)).abs() > 1e-9 * scale {
                    return Err(GaussianError::NotSymmetric { row, col });
                }
            }
        }
        // PSD: Σ + εI must be positive definite for ε = 1e-12·scale.
        let shifted = cov + DMat3::from_diagonal(DVec3::splat(1e-12 * scale));
        if cholesky(&shifted).is_none() {
            return Err(GaussianError::NotPositiveSemiDefinite);
        }
        Ok(Self { mean, cov })
    }

    /// A Gaussian with a diagonal covariance `diag(var_x, var_y, var_theta)` (variances, not
    /// standard deviations).
    ///
    /// # Errors
    /// As [`PoseGaussian::new`]: a negative or non-finite variance is rejected.
    pub fn from_variances(mean: Pose2, variances: [f64; 3]) -> Result<Self, GaussianError> {
        Self::new(mean, DMat3::from_diagonal(DVec3::from_array(variances)))
    }

    /// The residual `pose − mean` as `(dx, dy, angle_diff(θ, θ_mean))`.
    #[inline]
    pub fn residual(&self, pose: &Pose2) -> DVec3 {
        DVec3::new(
            pose.x() - self.mean.x(),
            pose.y() - self.mean.y(),
            angle_diff(pose.theta(), self.mean.theta()),
        )
    }

    /// The squared Mahalanobis distance `dᵀ Σ⁻¹ d` of `pose` from the mean, with the heading
    /// residual wrapped.
    ///
    /// # Errors
    /// [`GaussianError::Singular`] if the covariance is not positive definite.
    pub fn mahalanobis_squared(&self, pose: &Pose2) -> Result<f64, GaussianError> {
        let l = cholesky(&self.cov).ok_or(GaussianError::Singular)?;
        let d = self.residual(pose);
        // Solve L z = d; then dᵀΣ⁻¹d = |z|².
        let z0 = d.x / l[0][0];
        let z1 = (d.y - l[1][0] * z0) / l[1][1];
        let z2 = (d.z - l[2][0] * z0 - l[2][1] * z1) / l[2][2];
        Ok(z0 * z0 + z1 * z1 + z2 * z2)
    }

    /// The Mahalanobis distance of `pose` from the mean.
    ///
    /// # Errors
    /// [`GaussianError::Singular`] if the covariance is not positive definite.
    pub fn mahalanobis(&self, pose: &Pose2) -> Result<f64, GaussianError> {
        self.mahalanobis_squared(pose).map(f64::sqrt)
    }

    /// `J Σ Jᵀ`, symmetrised, for a Jacobian `J` of a map evaluated at the mean.
    pub fn propagate_cov(&self, jacobian: &DMat3) -> DMat3 {
        symmetrize(&(*jacobian * self.cov * jacobian.transpose()))
    }

    /// The linearised image of this Gaussian under a map with Jacobian `J` at the mean and
    /// additive noise `Q`: mean `new_mean`, covariance `Σ' = J Σ Jᵀ + Q` (symmetrised).
    ///
    /// For control-space noise pass `Q = V M Vᵀ` (a 3×2 `V` padded with a zero column and `M`
    /// with a zero row and column). The course notes' eq. 20 prints `G Σᵀ + R`; that is a typo
    /// for `G Σ Gᵀ + R` (`probrob.md` §8).
    pub fn propagate(&self, new_mean: Pose2, jacobian: &DMat3, noise: &DMat3) -> PoseGaussian {
        PoseGaussian {
            mean: new_mean,
            cov: symmetrize(&(self.propagate_cov(jacobian) + *noise)),
        }
    }
}

/// `(A + Aᵀ)/2`: removes the asymmetry that round-off leaves in a product like `J Σ Jᵀ`.
pub fn symmetrize(m: &DMat3) -> DMat3 {
    (*m + m.transpose()) * 0.5
}

#[cfg(test)]
mod tests {
    use super::*;

    fn diag(a: f64, b: f64, c: f64) -> DMat3 {
        DMat3::from_diagonal(DVec3::new(a, b, c))
    }

    #[test]
    fn rejects_bad_covariances() {
        let mean = Pose2::identity();
        let mut m = diag(1.0, 1.0, 1.0);
        m.y_axis.x = 0.5; // entry (0, 1) only
        assert_eq!(
            PoseGaussian::new(mean, m),
            Err(GaussianError::NotSymmetric { row: 0, col: 1 })
        );
        assert_eq!(
            PoseGaussian::new(mean, diag(1.0, -1.0, 1.0)),
            Err(GaussianError::NotPositiveSemiDefinite)
        );
        assert!(matches!(
            PoseGaussian::new(mean, diag(1.0, f64::NAN, 1.0)),
            Err(GaussianError::NonFinite { row: 1, col: 1, .. })
        ));
        // A singular but PSD covariance is a valid Gaussian, without a Mahalanobis distance.
        let g = PoseGaussian::new(mean, diag(1.0, 1.0, 0.0)).unwrap();
        assert_eq!(g.mahalanobis(&mean), Err(GaussianError::Singular));
    }

    #[test]
    fn mahalanobis_wraps_heading() {
        let g = PoseGaussian::from_variances(
            Pose2::new(0.0, 0.0, std::f64::consts::PI - 0.05).unwrap(),
            [1.0, 1.0, 0.01],
        )
        .unwrap();
        let p = Pose2::new(0.0, 0.0, -std::f64::consts::PI + 0.05).unwrap();
        // The heading residual is 0.1 rad = 1 σ, not 2π − 0.1. 1e-12: wrap round-off.
        assert!((g.mahalanobis(&p).unwrap() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn mahalanobis_correlated_hand_computed() {
        // Σ = [[2, 1, 0], [1, 2, 0], [0, 0, 1]]; Σ⁻¹ on the xy block = [[2, −1], [−1, 2]] / 3.
        let cov = DMat3::from_cols(
            DVec3::new(2.0, 1.0, 0.0),
            DVec3::new(1.0, 2.0, 0.0),
            DVec3::Z,
        );
        let g = PoseGaussian::new(Pose2::identity(), cov).unwrap();
        let d2 = g
            .mahalanobis_squared(&Pose2::new(1.0, 0.0, 0.5).unwrap())
            .unwrap();
        // 1e-15: a handful of roundings.
        assert!((d2 - (2.0 / 3.0 + 0.25)).abs() < 1e-15);
    }

    #[test]
    fn propagate_hand_computed() {
        let g = PoseGaussian::from_variances(Pose2::identity(), [1.0, 2.0, 3.0]).unwrap();
        // J = [[1, 0, 2], [0, 1, 0], [0, 0, 1]]: x' = x + 2θ.
        let j = DMat3::from_cols(DVec3::X, DVec3::Y, DVec3::new(2.0, 0.0, 1.0));
        let q = diag(0.1, 0.0, 0.0);
        let out = g.propagate(Pose2::identity(), &j, &q);
        // var(x') = 1 + 4·3 + 0.1, cov(x', θ) = 2·3.
        assert_eq!(at(&out.cov, 0, 0), 13.1);
        assert_eq!(at(&out.cov, 0, 2), 6.0);
        assert_eq!(at(&out.cov, 2, 0), 6.0);
        assert_eq!(at(&out.cov, 1, 1), 2.0);
        assert_eq!(at(&out.cov, 2, 2), 3.0);
    }
}
