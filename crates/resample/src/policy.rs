//! When to resample: on an ESS drop, every k steps, or always.

use std::fmt;

/// When to resample.
///
/// # Algorithm
/// Selective resampling (`probrob.md` §5.6; ROS amcl `selective_resampling`, Beluga
/// `on_effective_size_drop`): resample only when `ESS < resample_threshold·N`, default
/// `resample_threshold = 0.5`. Alternatively every `k` measurement updates, or on every
/// update (the book's MCL, Table 8.2).
///
/// # Parameters
/// * `resample_threshold`: a fraction of N in [0, 1]; 0 never resamples, 1 resamples unless
///   the weights are exactly uniform.
/// * `interval`: `k ≥ 1` updates; 1 is the same as [`always`](Self::always).
///
/// # Example
/// ```
/// use mcl_resample::ResamplePolicy;
/// let p = ResamplePolicy::default();
/// assert!(p.should_resample(499.0, 1000, 1));
/// assert!(!p.should_resample(500.0, 1000, 1));
/// let every3 = ResamplePolicy::every(3)?;
/// assert!(!every3.should_resample(1.0, 1000, 2) && every3.should_resample(1.0, 1000, 3));
/// # Ok::<(), mcl_resample::PolicyError>(())
/// ```
///
/// # Notes
/// Without a resample the next step's weights must be the previous ones times the new
/// likelihoods (§5.6), which is what keeping the same [`crate::LogWeights`] and accumulating
/// into it does.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ResamplePolicy(Kind);

#[derive(Clone, Copy, Debug, PartialEq)]
enum Kind {
    Always,
    Every(u64),
    EssBelow(f64),
}

/// An invalid [`ResamplePolicy`] parameter.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub enum PolicyError {
    /// `resample_threshold` is not in [0, 1] (or is NaN).
    Threshold {
        /// The rejected value.
        value: f64,
    },
    /// The interval is 0.
    Interval {
        /// The rejected value.
        value: u64,
    },
}

impl fmt::Display for PolicyError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Threshold { value } => {
                write!(f, "resample_threshold must be in [0, 1], got {value}")
            }
            Self::Interval { value } => {
                write!(f, "resample interval must be at least 1 step, got {value}")
            }
        }
    }
}

impl std::error::Error for PolicyError {}

impl Default for ResamplePolicy {
    /// `ESS < 0.5·N`.
    fn default() -> Self {
        Self(Kind::EssBelow(Self::DEFAULT_THRESHOLD))
    }
}

impl ResamplePolicy {
    /// The default `resample_threshold`, 0.5.
    pub const DEFAULT_THRESHOLD: f64 = 0.5;

    /// Resample on every update.
    pub fn always() -> Self {
        Self(Kind::Always)
    }

    /// Resample every `interval` updates.
    ///
    /// # Errors
    /// [`PolicyError::Interval`] for 0.
    pub fn every(interval: u64) -> Result<Self, PolicyError> {
        if interval == 0 {
            return Err(PolicyError::Interval { value: interval });
        }
        Ok(Self(Kind::Every(interval)))
    }

    /// Resample when `ESS < resample_threshold·N`.
    ///
    /// # Errors
    /// [`PolicyError::Threshold`] unless `0 ≤ resample_threshold ≤ 1`.
    pub fn ess_below(resample_threshold: f64) -> Result<Self, PolicyError> {
        if !(0.0..=1.0).contains(&resample_threshold) {
            return Err(PolicyError::Threshold {
                value: resample_threshold,
            });
        }
        Ok(Self(Kind::EssBelow(resample_threshold)))
    }

    /// The ESS threshold as a fraction of N, for an ESS policy.
    pub fn resample_threshold(&self) -> Option<f64> {
        match self.0 {
            Kind::EssBelow(t) => Some(t),
            _ => None,
        }
    }

    /// The interval in updates, for an every-k policy (1 for [`always`](Self::always)).
    pub fn interval(&self) -> Option<u64> {
        match self.0 {
            Kind::Always => Some(1),
            Kind::Every(k) => Some(k),
            Kind::EssBelow(_) => None,
        }
    }

    /// Whether to resample now, given the ESS and particle count `n` of the current weights and
    /// the number of updates since the last resample, this one included (≥ 1).
    pub fn should_resample(&self, ess: f64, n: usize, updates_since_resample: u64) -> bool {
        match self.0 {
            Kind::Always => true,
            Kind::Every(k) => updates_since_resample >= k,
            Kind::EssBelow(t) => ess < t * n as f64,
        }
    }
}

impl fmt::Display for ResamplePolicy {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.0 {
            Kind::Always => write!(f, "always"),
            Kind::Every(k) => write!(f, "every {k} updates"),
            Kind::EssBelow(t) => write!(f, "when ESS < {t}·N"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn validation() {
        assert_eq!(
            ResamplePolicy::ess_below(1.5),
            Err(PolicyError::Threshold { value: 1.5 })
        );
        assert!(ResamplePolicy::ess_below(f64::NAN).is_err());
        assert!(ResamplePolicy::ess_below(-0.1).is_err());
        assert_eq!(
            ResamplePolicy::every(0),
            Err(PolicyError::Interval { value: 0 })
        );
        assert!(
            PolicyError::Threshold { value: 2.0 }
                .to_string()
                .contains("resample_threshold must be in [0, 1], got 2")
        );
    }

    #[test]
    fn decisions() {
        let p = ResamplePolicy::default();
        assert_eq!(p.resample_threshold(), Some(0.5));
        assert_eq!(p.interval(), None);
        assert!(p.should_resample(49.9, 100, 1));
        assert!(!p.should_resample(50.0, 100, 7));
        let never = ResamplePolicy::ess_below(0.0).unwrap();
        assert!(!never.should_resample(1.0, 100, 1));
        let strict = ResamplePolicy::ess_below(1.0).unwrap();
        assert!(strict.should_resample(99.999, 100, 1));
        assert!(!strict.should_resample(100.0, 100, 1));
        assert!(ResamplePolicy::always().should_resample(100.0, 100, 1));
        assert_eq!(ResamplePolicy::always().interval(), Some(1));
        let e = ResamplePolicy::every(4).unwrap();
        let fired: Vec<bool> = (1..=5).map(|k| e.should_resample(1.0, 100, k)).collect();
        assert_eq!(fired, [false, false, false, true, true]);
        assert_eq!(e.to_string(), "every 4 updates");
    }
}
