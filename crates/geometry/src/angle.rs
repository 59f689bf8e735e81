//! Angle helpers: wrapping to (−π, π], differences and weighted circular means.

use std::f64::consts::{PI, TAU};
use std::fmt;

/// Wraps an angle in radians to the half-open interval (−π, π].
///
/// # Formula
/// ```text
/// r = a − 2π·floor((a + π) / (2π));   if r ≤ −π { r += 2π };   if r > π { r −= 2π }
/// ```
/// Angles already in (−π, π] are returned bit for bit. The endpoint fix-up matters: the bare
/// `atan2(sin a, cos a)` form (ROS amcl's) returns exactly −π for a = −π, and the floor form
/// returns [−π, π) before the fix-up (`probrob.md` §0.1). In f64, −π + 2π is exactly π.
///
/// A non-finite input gives NaN.
///
/// # Domain
/// Every finite input gives a result in (−π, π]. Below 2⁵⁴ (1.8e16) rad the floor form above
/// is used, bit-identical to `mcl_math::wrap_angle`: the remainder to within |a|·1.5e-16 rad
/// (the rounding of `τ·floor`, and τ ≠ 2π in f64), 1e-10 rad at |a| = 10⁶
/// (`mcl_data::MAX_ABS_ANGLE`), but nearly arbitrary towards 2⁵⁴. From 2⁵⁴ up, where the
/// floor form's roundings would exceed its one ±2π fix-up (1e18 gave 121.7), the result is
/// `atan2(sin a, cos a)` (−π mapped to π): the remainder of the exact binary value of `a`.
///
/// # Example
/// ```
/// use mcl_geometry::wrap_angle;
/// use std::f64::consts::PI;
/// assert_eq!(wrap_angle(-PI), PI);
/// assert_eq!(wrap_angle(PI), PI);
/// assert!((wrap_angle(3.0 * PI / 2.0) + PI / 2.0).abs() < 1e-15);
/// ```
#[inline]
pub fn wrap_angle(a: f64) -> f64 {
    if a > -PI && a <= PI {
        return a;
    }
    if !a.is_finite() {
        return f64::NAN;
    }
    if a.abs() >= FLOOR_FORM_MAX {
        // The floor form's roundings exceed its one ±2π fix-up here: reduce through sin and
        // cos (exact argument reduction in libm), then map atan2's −π to π.
        let r = a.sin().atan2(a.cos());
        return if r <= -PI { PI } else { r };
    }
    let mut r = a - TAU * ((a + PI) / TAU).floor();
    if r <= -PI {
        r += TAU;
    }
    if r > PI {
        r -= TAU;
    }
    r
}

/// The signed difference `a − b`, wrapped to (−π, π].
///
/// This is the shortest rotation that takes heading `b` to heading `a`: positive when `a` lies
/// counter-clockwise of `b`. Every residual between two angles in the project goes through it.
///
/// # Example
/// ```
/// use mcl_geometry::angle_diff;
/// // From just below +π to just above −π is a small counter-clockwise step.
/// let d = angle_diff(-3.13, 3.13);
/// assert!((d - (2.0 * std::f64::consts::PI - 6.26)).abs() < 1e-12);
/// ```
#[inline]
pub fn angle_diff(a: f64, b: f64) -> f64 {
    wrap_angle(a - b)
}

/// From this magnitude (2⁵⁴) up, [`wrap_angle`] reduces through `sin` and `cos`: the floor
/// form's roundings (up to ulp(a)/2 in `τ·floor`) could exceed its one ±2π correction.
const FLOOR_FORM_MAX: f64 = 18_014_398_509_481_984.0;

/// The weighted circular mean of a set of angles and its mean resultant length.
///
/// # Formula
/// ```text
/// W = Σ wᵢ,  C = Σ wᵢ cos θᵢ / W,  S = Σ wᵢ sin θᵢ / W
/// mean = atan2(S, C),  R̄ = sqrt(C² + S²) ∈ [0, 1]
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CircularMean {
    /// The mean direction in (−π, π].
    pub mean: f64,
    /// The mean resultant length R̄ in [0, 1]: 1 when every angle is the same.
    pub resultant_length: f64,
}

impl CircularMean {
    /// The circular variance estimate `−2 ln R̄` (rad²), clamped at 0.
    ///
    /// For a wrapped normal distribution this equals σ² exactly; it is what ROS amcl and Beluga
    /// report as the heading variance. It is not the "circular variance" `1 − R̄`, which is a
    /// different quantity (`probrob.md` §9).
    pub fn variance(&self) -> f64 {
        (-2.0 * self.resultant_length.ln()).max(0.0)
    }
}

/// Why a circular mean could not be formed.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub enum CircularMeanError {
    /// `angles` and `weights` differ in length.
    LengthMismatch {
        /// Number of angles given.
        angles: usize,
        /// Number of weights given.
        weights: usize,
    },
    /// A weight is negative, NaN or infinite.
    InvalidWeight {
        /// Index of the first bad weight.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// An angle is NaN or infinite.
    NonFiniteAngle {
        /// Index of the first bad angle.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// The weights sum to zero (or there are no angles).
    ZeroTotalWeight,
    /// The resultant vanishes (for example two antipodal angles of equal weight): no mean
    /// direction exists.
    Undefined {
        /// The mean resultant length that was found.
        resultant_length: f64,
    },
}

impl fmt::Display for CircularMeanError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::LengthMismatch { angles, weights } => {
                write!(f, "{angles} angles but {weights} weights")
            }
            Self::InvalidWeight { index, value } => {
                write!(
                    f,
                    "weight {index} is {value}; weights must be finite and non-negative"
                )
            }
            Self::NonFiniteAngle { index, value } => write!(f, "angle {index} is {value}"),
            Self::ZeroTotalWeight => write!(f, "the weights sum to zero"),
            Self::Undefined { resultant_length } => write!(
                f,
                "the angles cancel out (mean resultant length {resultant_length:e}): no mean direction"
            ),
        }
    }
}

impl std::error::Error for CircularMeanError {}

/// Below this mean resultant length the direction is rounding noise: two antipodal unit vectors
/// cancel to about 1e-16, and the mean of n such pairs to about n·1e-16 / n.
const UNDEFINED_RESULTANT: f64 = 1e-12;

/// Below this total weight the products `w·cos θ` may be subnormal (below 2.2e-308, losing
/// digits); from 1e-270 up, a weight that small is below 1e-37 of the total, far below one ulp.
const MIN_UNSCALED_WEIGHT_SUM: f64 = 1e-270;

/// Two powers of two whose product `k` brings `max_w` (finite, > 0) into [1, 2) (as two
/// factors, each within f64's range, since `2^1074` alone is not). Multiplying by them is
/// exact (bar subnormal results), so rescaling values whose squares or sums would leave
/// `f64`'s range by them changes nothing but the range: [`weighted_circular_mean`] for extreme
/// weights, and `mcl_likelihood::measurement_jacobian` for extreme distances.
///
/// # Example
/// ```
/// let (a, b) = mcl_geometry::unit_scale(3e-300);
/// assert!((1.0..2.0).contains(&(3e-300 * a * b)));
/// ```
pub fn unit_scale(max_w: f64) -> (f64, f64) {
    let e = max_w.log2().floor() as i32; // in [−1074, 1023]
    let half = -e / 2;
    (2f64.powi(half), 2f64.powi(-e - half))
}

/// The weighted circular mean of `angles` (radians) with non-negative `weights`.
///
/// Weights need not be normalised, and may be anywhere in f64's range (from subnormal to
/// `f64::MAX`): a total that would overflow, or is below 1e-270, is summed again with the
/// weights scaled by a power of two. Never the arithmetic mean of the angles, which is wrong
/// across the ±π seam (`probrob.md` §9).
///
/// # Errors
/// [`CircularMeanError`] for mismatched lengths, a negative or non-finite weight, a non-finite
/// angle, a zero total weight, or a resultant length below 1e-12 (no defined direction).
///
/// # Example
/// ```
/// use mcl_geometry::weighted_circular_mean;
/// use std::f64::consts::PI;
/// let m = weighted_circular_mean(&[PI - 0.1, -PI + 0.1], &[1.0, 1.0])?;
/// assert!((m.mean.abs() - PI).abs() < 1e-12);
/// # Ok::<(), mcl_geometry::CircularMeanError>(())
/// ```
pub fn weighted_circular_mean(
    angles: &[f64],
    weights: &[f64],
) -> Result<CircularMean, CircularMeanError> {
    if angles.len() != weights.len() {
        return Err(CircularMeanError::LengthMismatch {
            angles: angles.len(),
            weights: weights.len(),
        });
    }
    let (mut c, mut s, mut w_sum) = (0.0, 0.0, 0.0);
    for (i, (&a, &w)) in angles.iter().zip(weights).enumerate() {
        if !(w.is_finite() && w >= 0.0) {
            return Err(CircularMeanError::InvalidWeight { index: i, value: w });
        }
        if !a.is_finite() {
            return Err(CircularMeanError::NonFiniteAngle { index: i, value: a });
        }
        let (sa, ca) = a.sin_cos();
        c += w * ca;
        s += w * sa;
        w_sum += w;
    }
    if w_sum <= 0.0 {
        return Err(CircularMeanError::ZeroTotalWeight);
    }
    if !(w_sum.is_finite() && w_sum >= MIN_UNSCALED_WEIGHT_SUM) {
        // The sums overflowed (weights near f64::MAX: inf / inf gave a NaN mean) or the weights
        // are so small that their products with cos and sin lost precision as subnormals: sum
        // again with the weights scaled by a power of two that brings the largest near 1.
        // Power-of-two scaling is exact, so it changes nothing but the range.
        (c, s, w_sum) = (0.0, 0.0, 0.0);
        let (k1, k2) = unit_scale(weights.iter().copied().fold(0.0, f64::max));
        for (&a, &w) in angles.iter().zip(weights) {
            let w = w * k1 * k2;
            let (sa, ca) = a.sin_cos();
            c += w * ca;
            s += w * sa;
            w_sum += w;
        }
    }
    let (c, s) = (c / w_sum, s / w_sum);
    let resultant_length = c.hypot(s).min(1.0);
    if resultant_length < UNDEFINED_RESULTANT {
        return Err(CircularMeanError::Undefined { resultant_length });
    }
    Ok(CircularMean {
        mean: wrap_angle(s.atan2(c)),
        resultant_length,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_endpoints() {
        assert_eq!(wrap_angle(PI), PI);
        assert_eq!(wrap_angle(-PI), PI);
        assert_eq!(wrap_angle(3.0 * PI), PI);
        assert_eq!(wrap_angle(-3.0 * PI), PI);
        assert_eq!(wrap_angle(0.0), 0.0);
        assert!(wrap_angle(f64::NAN).is_nan());
        assert!(wrap_angle(f64::INFINITY).is_nan());
    }

    #[test]
    fn wrap_values() {
        // 1e-15: one rounding of a − 2π on values of order 10.
        assert!((wrap_angle(TAU + 0.5) - 0.5).abs() < 1e-15);
        assert!((wrap_angle(-TAU - 0.5) + 0.5).abs() < 1e-15);
        assert!((wrap_angle(PI + 0.25) - (0.25 - PI)).abs() < 1e-15);
    }

    #[test]
    fn diff_behind_robot() {
        let d = angle_diff(3.13, -3.13);
        // 1e-12: the subtraction 6.26 − 2π rounds at the 1e-15 level.
        assert!((d - (6.26 - TAU)).abs() < 1e-12);
    }

    #[test]
    fn circular_mean_errors() {
        assert_eq!(
            weighted_circular_mean(&[0.0], &[]),
            Err(CircularMeanError::LengthMismatch {
                angles: 1,
                weights: 0
            })
        );
        assert_eq!(
            weighted_circular_mean(&[0.0, 1.0], &[1.0, -1.0]),
            Err(CircularMeanError::InvalidWeight {
                index: 1,
                value: -1.0
            })
        );
        assert_eq!(
            weighted_circular_mean(&[], &[]),
            Err(CircularMeanError::ZeroTotalWeight)
        );
        assert!(matches!(
            weighted_circular_mean(&[0.0, PI], &[1.0, 1.0]),
            Err(CircularMeanError::Undefined { .. })
        ));
        assert!(matches!(
            weighted_circular_mean(&[f64::NAN], &[1.0]),
            Err(CircularMeanError::NonFiniteAngle { index: 0, .. })
        ));
    }

    #[test]
    fn circular_mean_identical_angles() {
        let m = weighted_circular_mean(&[0.7; 5], &[0.2; 5]).unwrap();
        // 1e-15: five sin/cos roundings.
        assert!((m.mean - 0.7).abs() < 1e-15);
        assert!(m.variance() >= 0.0 && m.variance() < 1e-14);
    }

    #[test]
    fn circular_mean_weights_matter() {
        let m = weighted_circular_mean(&[0.0, 1.0], &[3.0, 1.0]).unwrap();
        let expected = (1.0f64.sin()).atan2(3.0 + 1.0f64.cos());
        assert!((m.mean - expected).abs() < 1e-15);
    }
}
