//! The Augmented MCL recovery estimator (`Augmented_MCL`, Table 8.3), in the log domain.

use crate::short;
use std::fmt;

/// Short- and long-term averages of the measurement likelihood, and the probability of injecting
/// a random particle that follows from them.
///
/// # Algorithm
/// `Augmented_MCL` (Probabilistic Robotics Table 8.3), with the corrections of `probrob.md` §6.2:
///
/// ```text
/// ℓ_avg  = logsumexp_i(ln w̃_{t−1,i} + ℓ_i)          # likelihoods weighted by the previous weights
/// ℓ_slow = logaddexp(ln(1 − α_slow) + ℓ_slow, ln α_slow + ℓ_avg)     (first update: ℓ_slow = ℓ_avg)
/// ℓ_fast = logaddexp(ln(1 − α_fast) + ℓ_fast, ln α_fast + ℓ_avg)     (first update: ℓ_fast = ℓ_avg)
/// p      = max(0, 1 − exp(ℓ_fast − ℓ_slow)),  and p = 0 while ℓ_slow = −∞
/// ```
///
/// # Parameters
/// * `alpha_slow`, `alpha_fast`: smoothing rates, `0 ≤ alpha_slow < alpha_fast ≤ 1`; the amcl
///   defaults are 0.001 and 0.1.
/// * `reset_on_positive_probability` (default `true`): after a resample in which `p > 0`, both
///   averages return to "unset" and the next update re-initialises them (amcl, Beluga). The book
///   has no reset; with it, a sustained drop in likelihood raises `p` for one resample and then
///   becomes the new baseline, instead of spiralling into randomness.
///
/// # Notes
/// * The average is weighted by the previous normalised weights, not a plain mean: right after a
///   resample (w̃ = 1/N) it equals the book's mean of raw likelihoods, and unlike amcl's
///   `Σ prev_w·p / N` it does not depend on N, which KLD-sampling varies (spec §6.2, §12 row 16).
/// * "Unset" is an `Option`, not amcl's stored 0, so a genuinely zero average is not mistaken for
///   it (spec §6.2).
/// * A degenerate step (every likelihood zero, `ℓ_avg = −∞`) is fed in as the book would; while the
///   filters are unset it leaves them unset (spec §5.6).
///
/// # Example
/// ```
/// use mcl_filter::RecoveryEstimator;
/// let mut r = RecoveryEstimator::new(0.001, 0.1)?;
/// assert_eq!(r.update(0.0), 0.0);          // first update initialises both averages at ln 1
/// let p = r.update(0.1f64.ln());           // the likelihood drops tenfold
/// assert!((p - 0.0891803).abs() < 1e-7);
/// # Ok::<(), mcl_filter::RecoveryError>(())
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct RecoveryEstimator {
    alpha_slow: f64,
    alpha_fast: f64,
    reset_on_positive_probability: bool,
    /// `(ℓ_slow, ℓ_fast)`, or `None` while unset.
    state: Option<(f64, f64)>,
}

/// Why a [`RecoveryEstimator`] could not be built.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub enum RecoveryError {
    /// `alpha_slow` or `alpha_fast` is outside [0, 1] or not finite.
    AlphaOutOfRange {
        /// `"alpha_slow"` or `"alpha_fast"`.
        name: &'static str,
        /// The value given.
        value: f64,
    },
    /// `alpha_slow ≥ alpha_fast`: the short-term average must react faster.
    NotSlowerThanFast {
        /// The `alpha_slow` given.
        alpha_slow: f64,
        /// The `alpha_fast` given.
        alpha_fast: f64,
    },
    /// A log-average given to [`RecoveryEstimator::with_state`] is NaN or +∞.
    InvalidState {
        /// `"l_slow"` or `"l_fast"`.
        name: &'static str,
        /// The value given.
        value: f64,
    },
}

impl fmt::Display for RecoveryError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::AlphaOutOfRange { name, value } => {
                write!(f, "{name} = {value}; it must lie in [0, 1]")
            }
            Self::NotSlowerThanFast {
                alpha_slow,
                alpha_fast,
            } => write!(
                f,
                "alpha_slow = {alpha_slow} must be smaller than alpha_fast = {alpha_fast}"
            ),
            Self::InvalidState { name, value } => write!(
                f,
                "{name} = {}; a log-average must be a number below +inf (-inf for an average of 0)",
                short(*value)
            ),
        }
    }
}

impl std::error::Error for RecoveryError {}

/// One exponential smoothing step in the log domain: `ln((1 − α)·eˡ + α·eˣ)`.
///
/// Factored about `m = max(ℓ, x)`, so that equal inputs return `m` exactly (`(1 − α) + α` rounds
/// to 1): a constant likelihood then gives an injection probability of exactly 0 forever.
#[inline]
fn smooth(alpha: f64, l: f64, x: f64) -> f64 {
    let m = l.max(x);
    if m == f64::NEG_INFINITY {
        return m;
    }
    m + ((1.0 - alpha) * (l - m).exp() + alpha * (x - m).exp()).ln()
}

impl RecoveryEstimator {
    /// An estimator with the reset enabled and both averages unset.
    ///
    /// # Errors
    /// [`RecoveryError`] if an alpha is outside [0, 1] or `alpha_slow ≥ alpha_fast`.
    pub fn new(alpha_slow: f64, alpha_fast: f64) -> Result<Self, RecoveryError> {
        for (name, value) in [("alpha_slow", alpha_slow), ("alpha_fast", alpha_fast)] {
            if !(0.0..=1.0).contains(&value) {
                return Err(RecoveryError::AlphaOutOfRange { name, value });
            }
        }
        if alpha_slow >= alpha_fast {
            return Err(RecoveryError::NotSlowerThanFast {
                alpha_slow,
                alpha_fast,
            });
        }
        Ok(Self {
            alpha_slow,
            alpha_fast,
            reset_on_positive_probability: true,
            state: None,
        })
    }

    /// Turns the amcl/Beluga reset on (the default) or off (the book).
    pub fn with_reset(mut self, reset_on_positive_probability: bool) -> Self {
        self.reset_on_positive_probability = reset_on_positive_probability;
        self
    }

    /// Sets both averages `(ℓ_slow, ℓ_fast)` (natural logs), e.g. `Some((0.0, 0.0))` for
    /// w_slow = w_fast = 1 in tests, or `None` for unset. Each may be any number or −∞ (an
    /// average of 0).
    ///
    /// # Errors
    /// [`RecoveryError::InvalidState`] for a NaN or +∞ log-average (naming `l_slow` or
    /// `l_fast`): [`probability`](Self::probability) would be NaN.
    pub fn with_state(mut self, state: Option<(f64, f64)>) -> Result<Self, RecoveryError> {
        if let Some((slow, fast)) = state {
            for (name, value) in [("l_slow", slow), ("l_fast", fast)] {
                if value.is_nan() || value == f64::INFINITY {
                    return Err(RecoveryError::InvalidState { name, value });
                }
            }
        }
        self.state = state;
        Ok(self)
    }

    /// `alpha_slow`.
    pub fn alpha_slow(&self) -> f64 {
        self.alpha_slow
    }

    /// `alpha_fast`.
    pub fn alpha_fast(&self) -> f64 {
        self.alpha_fast
    }

    /// Whether the reset is on.
    pub fn reset_on_positive_probability(&self) -> bool {
        self.reset_on_positive_probability
    }

    /// `(ℓ_slow, ℓ_fast)`, or `None` while unset.
    pub fn state(&self) -> Option<(f64, f64)> {
        self.state
    }

    /// Forgets both averages.
    pub fn reset(&mut self) {
        self.state = None;
    }

    /// Feeds one measurement update's `ℓ_avg` (the log of the weighted average likelihood) into
    /// both averages. Returns the injection probability that follows, without applying the reset.
    pub fn observe(&mut self, log_avg: f64) -> f64 {
        self.state = match self.state {
            // Unset, and nothing to initialise from: stay unset (spec §5.6).
            None if log_avg == f64::NEG_INFINITY => None,
            None => Some((log_avg, log_avg)),
            Some((slow, fast)) => Some((
                smooth(self.alpha_slow, slow, log_avg),
                smooth(self.alpha_fast, fast, log_avg),
            )),
        };
        self.probability()
    }

    /// The current injection probability `max(0, 1 − w_fast/w_slow)`; 0 while unset or while
    /// `w_slow = 0` (tested before forming `ℓ_fast − ℓ_slow`, which would be NaN).
    pub fn probability(&self) -> f64 {
        match self.state {
            None => 0.0,
            Some((slow, _)) if slow == f64::NEG_INFINITY => 0.0,
            Some((slow, fast)) => (1.0 - (fast - slow).exp()).clamp(0.0, 1.0),
        }
    }

    /// Call after a resample that used probability `p`: applies the reset rule.
    pub fn after_resample(&mut self, p: f64) {
        if self.reset_on_positive_probability && p > 0.0 {
            self.state = None;
        }
    }

    /// [`observe`](Self::observe) followed by [`after_resample`](Self::after_resample): one step in
    /// which every update resamples. Returns the probability used.
    pub fn update(&mut self, log_avg: f64) -> f64 {
        let p = self.observe(log_avg);
        self.after_resample(p);
        p
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    // Golden values of probrob.md §6.2, α_slow = 0.001, α_fast = 0.1.
    fn est(reset: bool) -> RecoveryEstimator {
        RecoveryEstimator::new(0.001, 0.1)
            .unwrap()
            .with_reset(reset)
    }

    #[test]
    fn constant_input_never_injects() {
        let mut r = est(false).with_state(Some((0.0, 0.0))).unwrap();
        for _ in 0..1000 {
            assert_eq!(r.update(0.0), 0.0);
        }
    }

    #[test]
    fn one_drop() {
        let mut r = est(false).with_state(Some((0.0, 0.0))).unwrap();
        let p = r.update(0.1f64.ln());
        let (slow, fast) = r.state().unwrap();
        // 1e-12: a few log/exp roundings.
        assert!((slow.exp() - 0.9991).abs() < 1e-12);
        assert!((fast.exp() - 0.91).abs() < 1e-12);
        assert!((p - (1.0 - 0.91 / 0.9991)).abs() < 1e-12);
        assert!((p - 0.0891803).abs() < 1e-7);
    }

    #[test]
    fn closed_form_constant_drop() {
        // p_n = 1 − (0.1 + 0.9·0.9ⁿ)/(0.1 + 0.9·0.999ⁿ), absolute tolerance 1e-12 (spec §6.2).
        let mut r = est(false).with_state(Some((0.0, 0.0))).unwrap();
        let golden = [
            (10, 0.5824483),
            (1000, 0.7679415),
            (10000, 4.063949e-4),
            (20000, 1.836568e-8),
        ];
        let mut n = 0;
        for (target, value) in golden {
            let mut p = 0.0;
            while n < target {
                p = r.update(0.1f64.ln());
                n += 1;
            }
            let closed = 1.0 - (0.1 + 0.9 * 0.9f64.powi(n)) / (0.1 + 0.9 * 0.999f64.powi(n));
            assert!(
                (p - closed).abs() < 1e-12,
                "n = {n}: {p} vs closed form {closed}"
            );
            // The spec quotes 7 significant digits.
            assert!(
                (p - value).abs() <= 1e-7 * value.max(1e-6),
                "n = {n}: {p} vs {value}"
            );
        }
    }

    #[test]
    fn higher_likelihood_gives_zero_not_negative() {
        let mut r = est(false).with_state(Some((0.0, 0.0))).unwrap();
        assert_eq!(r.update(2.0f64.ln()), 0.0);
    }

    #[test]
    fn reset_on_and_off_from_unset() {
        let inputs = [1.0f64, 0.1, 0.1, 0.1];
        let mut on = est(true);
        let got: Vec<f64> = inputs.iter().map(|w| on.update(w.ln())).collect();
        assert_eq!(got[0], 0.0);
        assert!((got[1] - 0.0891803).abs() < 1e-7);
        assert_eq!(got[2], 0.0);
        assert_eq!(got[3], 0.0);

        let mut off = est(false);
        let got: Vec<f64> = inputs.iter().map(|w| off.update(w.ln())).collect();
        for (g, want) in got.iter().zip([0.0, 0.0891803, 0.1695059, 0.2418551]) {
            assert!((g - want).abs() < 1e-7, "{g} vs {want}");
        }
    }

    #[test]
    fn guards() {
        let r = est(false)
            .with_state(Some((f64::NEG_INFINITY, f64::NEG_INFINITY)))
            .unwrap();
        assert_eq!(r.probability(), 0.0);
        // ℓ_fast = −∞ with a finite ℓ_slow correctly gives p = 1.
        let r = est(false)
            .with_state(Some((0.0, f64::NEG_INFINITY)))
            .unwrap();
        assert_eq!(r.probability(), 1.0);
        // A degenerate step with unset filters leaves them unset.
        let mut r = est(true);
        assert_eq!(r.update(f64::NEG_INFINITY), 0.0);
        assert_eq!(r.state(), None);
    }

    #[test]
    fn rejects_bad_alphas() {
        assert!(matches!(
            RecoveryEstimator::new(0.1, 0.01),
            Err(RecoveryError::NotSlowerThanFast { .. })
        ));
        assert!(matches!(
            RecoveryEstimator::new(-0.1, 0.5),
            Err(RecoveryError::AlphaOutOfRange {
                name: "alpha_slow",
                ..
            })
        ));
        assert!(matches!(
            RecoveryEstimator::new(0.1, f64::NAN),
            Err(RecoveryError::AlphaOutOfRange {
                name: "alpha_fast",
                ..
            })
        ));
    }
}
