//! `SensorSpec`: what the sensor can see (maximum range, field of view) and how often it reports
//! something that is not there (false-detection rate).

use std::f64::consts::TAU;
use std::fmt;

use crate::measurement::RangeBearing;

/// The sensor's field of regard and clutter rate.
///
/// # Parameters
/// * `max_range`: metres, in (0, ∞]; ∞ means unbounded (then there is no uniform outlier
///   density, and the robust option is refused).
/// * `field_of_view`: radians, in (0, 2π], centred on the sensor's +x axis: a bearing φ is in
///   view when |φ| ≤ field_of_view / 2.
/// * `false_detection_rate`: the expected number of false detections per frame (a Poisson
///   mean, ≥ 0), spread uniformly over range × field of view. Used by
///   [`crate::LandmarkModel::sample_frame`] (the simulator); the likelihood's outlier weight
///   is a separate parameter ([`crate::LandmarkModel::with_robust`]).
///
/// In the likelihood the sensor's region (range × field of view) is the support of the robust
/// option's uniform outlier density. Association gating is by Mahalanobis distance: a
/// candidate inside the gate predicts a feature within ≈ √gate·σ of the measured one, so it
/// is in view up to that margin whenever the measurement is.
///
/// # Example
/// ```
/// use mcl_likelihood::{RangeBearing, SensorSpec, ModelError};
/// let sensor = SensorSpec::new(5.0, std::f64::consts::PI, 0.5)?;
/// assert!(sensor.in_view(&RangeBearing::new(4.0, 1.5)));
/// assert!(!sensor.in_view(&RangeBearing::new(4.0, 1.6))); // beyond ±90°
/// // Uniform density over [0, 5] m × [−π/2, π/2]: 1 / (5π).
/// assert!((sensor.log_uniform_density() + (5.0 * std::f64::consts::PI).ln()).abs() < 1e-15);
/// # Ok::<(), ModelError>(())
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SensorSpec {
    max_range: f64,
    field_of_view: f64,
    false_detection_rate: f64,
}

/// Why a model or sensor parameter was rejected.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub enum ModelError {
    /// A standard deviation is NaN, infinite, or out of range (the model needs σ in
    /// [[`crate::SIGMA_MIN`], [`crate::SIGMA_MAX`]], and the common bearing error τ to be 0 or
    /// in (0, [`crate::SIGMA_MAX`]]; the samplers of [`crate::RangeBearingNoise`] accept any
    /// σ in [0, [`crate::SIGMA_MAX`]]).
    InvalidSigma {
        /// `"sigma_range"`, `"sigma_bearing"`, `"sigma_signature"` or `"common_bearing"`.
        name: &'static str,
        /// The value given.
        value: f64,
    },
    /// A sensor parameter is out of range.
    InvalidSensor {
        /// `"max_range"`, `"field_of_view"` or `"false_detection_rate"`.
        name: &'static str,
        /// The value given.
        value: f64,
    },
    /// The robust option's outlier weight `z_rand` is not in [0, 1).
    InvalidOutlierWeight {
        /// The value given.
        value: f64,
    },
    /// The robust option, or a false-detection rate > 0, needs a bounded sensor (finite max
    /// range) for its uniform density.
    UnboundedSensor,
    /// The sensor mounting pose `robot_from_sensor` is not finite.
    NonFiniteMount,
    /// The association gate probability is not in (0, 1).
    InvalidGate {
        /// The value given.
        value: f64,
    },
    /// A common bearing error (`common_bearing` τ > 0) and the robust mixture were both asked
    /// for: the frame's joint density has no closed form then.
    CommonBearingWithRobust,
}

/// A number for a message: the shorter of Rust's plain and exponent forms, both exact (`1e-320`,
/// not 320 digits).
fn short(v: f64) -> String {
    let (plain, exp) = (v.to_string(), format!("{v:e}"));
    if exp.len() < plain.len() { exp } else { plain }
}

impl fmt::Display for ModelError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::InvalidSigma {
                name: "common_bearing",
                value,
            } => write!(
                f,
                "common_bearing is {}; it must be 0 (off) or a standard deviation in (0, 1e150] rad",
                short(*value)
            ),
            Self::InvalidSigma { name, value } => write!(
                f,
                "{name} is {}; it must be a standard deviation in [1e-150, 1e150] (0 to 1e150 for sampling only)",
                short(*value)
            ),
            Self::InvalidSensor { name, value } => match *name {
                "max_range" => write!(f, "max_range is {value}; it must be > 0 (may be infinite)"),
                "field_of_view" => {
                    write!(f, "field_of_view is {value}; it must be in (0, 2π] radians")
                }
                _ => write!(f, "{name} is {value}; it must be finite and >= 0"),
            },
            Self::InvalidOutlierWeight { value } => {
                write!(f, "outlier weight z_rand is {value}; it must be in [0, 1)")
            }
            Self::UnboundedSensor => write!(
                f,
                "the robust option and a false-detection rate > 0 need a finite sensor max_range (uniform density)"
            ),
            Self::NonFiniteMount => write!(f, "robot_from_sensor is not a finite pose"),
            Self::InvalidGate { value } => {
                write!(f, "gate probability is {value}; it must be in (0, 1)")
            }
            Self::CommonBearingWithRobust => write!(
                f,
                "a common bearing error (common_bearing > 0) cannot be combined with the robust mixture"
            ),
        }
    }
}

impl std::error::Error for ModelError {}

impl Default for SensorSpec {
    fn default() -> Self {
        Self::UNBOUNDED
    }
}

impl SensorSpec {
    /// Unbounded range, full circle, no false detections.
    pub const UNBOUNDED: SensorSpec = SensorSpec {
        max_range: f64::INFINITY,
        field_of_view: TAU,
        false_detection_rate: 0.0,
    };

    /// A validated sensor description (see the type's parameters).
    ///
    /// # Errors
    /// [`ModelError::InvalidSensor`] naming the parameter; [`ModelError::UnboundedSensor`] for
    /// a false-detection rate > 0 with an infinite max range.
    pub fn new(
        max_range: f64,
        field_of_view: f64,
        false_detection_rate: f64,
    ) -> Result<Self, ModelError> {
        // NaN fails every comparison, so it is rejected too.
        if max_range.is_nan() || max_range <= 0.0 {
            return Err(ModelError::InvalidSensor {
                name: "max_range",
                value: max_range,
            });
        }
        if !(field_of_view > 0.0 && field_of_view <= TAU) {
            return Err(ModelError::InvalidSensor {
                name: "field_of_view",
                value: field_of_view,
            });
        }
        if !(false_detection_rate >= 0.0 && false_detection_rate.is_finite()) {
            return Err(ModelError::InvalidSensor {
                name: "false_detection_rate",
                value: false_detection_rate,
            });
        }
        if false_detection_rate > 0.0 && !max_range.is_finite() {
            return Err(ModelError::UnboundedSensor);
        }
        Ok(Self {
            max_range,
            field_of_view,
            false_detection_rate,
        })
    }

    /// Maximum range, metres (may be ∞).
    pub fn max_range(&self) -> f64 {
        self.max_range
    }

    /// Field of view, radians, centred on the sensor's +x axis.
    pub fn field_of_view(&self) -> f64 {
        self.field_of_view
    }

    /// Expected false detections per frame.
    pub fn false_detection_rate(&self) -> f64 {
        self.false_detection_rate
    }

    /// Whether the sensor could report this feature: 0 ≤ r ≤ max_range and |φ| ≤ fov / 2.
    pub fn in_view(&self, m: &RangeBearing) -> bool {
        m.range >= 0.0 && m.range <= self.max_range && m.bearing.abs() <= 0.5 * self.field_of_view
    }

    /// ln of the uniform density over [0, max_range] × [−fov/2, fov/2]: `−ln(max_range · fov)`;
    /// −∞ for an unbounded sensor.
    ///
    /// Finite for every bounded sensor: where the product over- or underflows (a max range
    /// near `f64::MAX`, or a region below `f64::MIN_POSITIVE`, e.g. 1e-200 m × 1e-200 rad) it
    /// is `−(ln max_range + ln fov)` instead; the product form, and its bits, everywhere else.
    pub fn log_uniform_density(&self) -> f64 {
        let area = self.max_range * self.field_of_view;
        if area.is_normal() {
            -area.ln()
        } else {
            // 0, subnormal or ∞: the product lost the value (∞ for an unbounded sensor stays
            // −∞ here too).
            -(self.max_range.ln() + self.field_of_view.ln())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_bad_parameters() {
        for (args, name) in [
            ((0.0, 1.0, 0.0), "max_range"),
            ((f64::NAN, 1.0, 0.0), "max_range"),
            ((1.0, 0.0, 0.0), "field_of_view"),
            ((1.0, 7.0, 0.0), "field_of_view"),
            ((1.0, f64::NAN, 0.0), "field_of_view"),
            ((1.0, 1.0, -0.1), "false_detection_rate"),
            ((1.0, 1.0, f64::INFINITY), "false_detection_rate"),
        ] {
            let e = SensorSpec::new(args.0, args.1, args.2).unwrap_err();
            assert!(
                matches!(e, ModelError::InvalidSensor { name: n, .. } if n == name),
                "{e}"
            );
            assert!(e.to_string().contains(name));
        }
        assert!(SensorSpec::new(f64::INFINITY, TAU, 0.0).is_ok());
        assert_eq!(
            SensorSpec::new(f64::INFINITY, TAU, 0.1),
            Err(ModelError::UnboundedSensor)
        );
    }

    #[test]
    fn view_and_density() {
        let s = SensorSpec::new(2.0, 1.0, 0.0).unwrap();
        assert!(s.in_view(&RangeBearing::new(2.0, 0.5)));
        assert!(!s.in_view(&RangeBearing::new(2.0001, 0.0)));
        assert!(!s.in_view(&RangeBearing::new(-0.1, 0.0)));
        assert!(!s.in_view(&RangeBearing::new(1.0, -0.51)));
        assert_eq!(s.log_uniform_density(), -(2.0f64.ln()));
        assert_eq!(
            SensorSpec::UNBOUNDED.log_uniform_density(),
            f64::NEG_INFINITY
        );
    }
}
