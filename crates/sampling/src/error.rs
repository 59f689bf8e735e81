//! `ParameterError`: why a model or a control could not be built.

use std::fmt;

/// The largest magnitude a control component or a time step may have: 1e15 (m, rad, m/s,
/// rad/s, s). Far beyond any robot, and small enough that every sampler's arithmetic stays
/// finite and its angle reductions exact with noise parameters up to [`MAX_NOISE`].
pub const MAX_CONTROL: f64 = 1e15;

/// The largest noise parameter (an α coefficient or a variance): 1e30. With controls up to
/// [`MAX_CONTROL`], a variance `α·δ²` stays below 1e61, its standard deviation below 1e31.
pub const MAX_NOISE: f64 = 1e30;

/// Why a model's parameters or a control were rejected. `Display` names the parameter and the
/// value.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub enum ParameterError {
    /// A noise parameter (an α coefficient or a variance) is negative, NaN, infinite or above
    /// [`MAX_NOISE`].
    InvalidNoise {
        /// The parameter, e.g. `"alpha3"` or `"R[1]"`.
        name: &'static str,
        /// The value given.
        value: f64,
    },
    /// A control value is NaN or infinite.
    NonFiniteControl {
        /// The control component, e.g. `"v"` or `"omega"`.
        name: &'static str,
        /// The value given.
        value: f64,
    },
    /// The time step is not finite and positive, or above [`MAX_CONTROL`].
    InvalidDt {
        /// The value given (s).
        value: f64,
    },
    /// A control value's magnitude is above [`MAX_CONTROL`].
    ControlTooLarge {
        /// The control component, e.g. `"v"` or `"trans"`.
        name: &'static str,
        /// The value given.
        value: f64,
    },
    /// A model option is out of range (e.g. a negative distance threshold).
    InvalidOption {
        /// The option.
        name: &'static str,
        /// The value given.
        value: f64,
    },
}

impl fmt::Display for ParameterError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::InvalidNoise { name, value } => write!(
                f,
                "noise parameter {name} is {value}; it must be finite, non-negative and at most \
                 {MAX_NOISE:e} (mcl_sampling::MAX_NOISE)"
            ),
            Self::ControlTooLarge { name, value } => write!(
                f,
                "control {name} is {value}; its magnitude must be at most {MAX_CONTROL:e} \
                 (mcl_sampling::MAX_CONTROL)"
            ),
            Self::NonFiniteControl { name, value } => {
                write!(f, "control {name} is {value}; it must be finite")
            }
            Self::InvalidDt { value } => write!(
                f,
                "time step dt is {value}; it must be finite, > 0 and at most {MAX_CONTROL:e} s"
            ),
            Self::InvalidOption { name, value } => {
                write!(
                    f,
                    "option {name} is {value}; it must be finite and non-negative"
                )
            }
        }
    }
}

impl std::error::Error for ParameterError {}

/// Checks noise parameters: finite, ≥ 0 and ≤ [`MAX_NOISE`]. `names[i]` names `values[i]`.
pub(crate) fn check_noise<const N: usize>(
    names: [&'static str; N],
    values: [f64; N],
) -> Result<[f64; N], ParameterError> {
    for (name, value) in names.into_iter().zip(values) {
        if !(value.is_finite() && (0.0..=MAX_NOISE).contains(&value)) {
            return Err(ParameterError::InvalidNoise { name, value });
        }
    }
    Ok(values)
}

/// Checks control components are finite.
pub(crate) fn check_control<const N: usize>(
    names: [&'static str; N],
    values: [f64; N],
) -> Result<(), ParameterError> {
    for (name, value) in names.into_iter().zip(values) {
        if !value.is_finite() {
            return Err(ParameterError::NonFiniteControl { name, value });
        }
        if value.abs() > MAX_CONTROL {
            return Err(ParameterError::ControlTooLarge { name, value });
        }
    }
    Ok(())
}

/// Checks a time step: finite, > 0 and ≤ [`MAX_CONTROL`].
pub(crate) fn check_dt(dt: f64) -> Result<f64, ParameterError> {
    if dt.is_finite() && dt > 0.0 && dt <= MAX_CONTROL {
        Ok(dt)
    } else {
        Err(ParameterError::InvalidDt { value: dt })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_name_parameter_and_value() {
        let e = check_noise(["alpha1", "alpha2"], [0.1, -2.0]).unwrap_err();
        assert_eq!(
            e,
            ParameterError::InvalidNoise {
                name: "alpha2",
                value: -2.0
            }
        );
        assert!(e.to_string().contains("alpha2 is -2"), "{e}");
        assert!(check_noise(["a"], [f64::NAN]).is_err());
        assert!(check_noise(["a"], [f64::INFINITY]).is_err());
        assert!(check_noise(["a"], [0.0]).is_ok());
        let e = check_dt(0.0).unwrap_err();
        assert!(e.to_string().contains("dt is 0"), "{e}");
        assert!(check_dt(-1.0).is_err() && check_dt(f64::NAN).is_err());
        let e = check_control(["v", "omega"], [1.0, f64::NAN]).unwrap_err();
        assert!(e.to_string().contains("omega is NaN"), "{e}");
    }
}
