//! KLD-sampling: the Fox (2003) bound on the particle count, and the histogram bins it counts.

use mcl_geometry::wrap_angle;
use statrs::distribution::{ContinuousCDF, Normal};
use std::f64::consts::TAU;
use std::fmt;

/// What to do while every particle falls into a single bin, where the bound is undefined.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum SingleBinPolicy {
    /// Stop at `min_particles`, as the book's `while M < M_χ or M < M_χmin` does (default).
    #[default]
    Min,
    /// Keep drawing up to `max_particles`, as ROS amcl's `pf_resample_limit` does for k ≤ 1.
    Max,
}

/// Configuration of KLD-sampling (`KLD_Sampling_MCL`, Table 8.4).
///
/// # Formula
/// ```text
/// M_χ(k) = (k−1)/(2ε) · {1 − 2/(9(k−1)) + sqrt(2/(9(k−1))) · z_{1−δ}}³,   k ≥ 2
/// ```
/// the Wilson–Hilferty approximation of `χ²_{k−1, 1−δ} / (2ε)`; `k` counts occupied bins.
///
/// # Parameters
/// * `epsilon` (ε > 0): the bound on the KL divergence between the sample-based and the true
///   posterior; default 0.01.
/// * `z`: the (1−δ)-quantile of the standard normal. Build it from a confidence with
///   [`KldConfig::with_confidence`] (0.99 gives z = 2.326); ROS amcl's `kld_z = 0.99` is a
///   probability used as a quantile (nav2 issue #4190), which [`KldConfig::with_raw_z`] reproduces
///   for parity only.
/// * `min_particles ≥ 1`, `max_particles ≥ min_particles`.
/// * bin sizes: 0.5 m × 0.5 m × 10° by default (amcl, Beluga).
/// * `single_bin_policy`: [`SingleBinPolicy::Min`] (book) or `Max` (amcl).
///
/// # Notes
/// The loop stops once `M ≥ max(M_χ, min)` (the book's count, ⌈M_χ⌉), not amcl's limit + 1.
///
/// # Example
/// ```
/// use mcl_filter::KldConfig;
/// let kld = KldConfig::new(0.01, 100, 100_000)?.with_confidence(0.99)?;
/// assert_eq!(kld.bound(10), 1085);
/// # Ok::<(), mcl_filter::KldError>(())
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KldConfig {
    epsilon: f64,
    z: f64,
    min_particles: usize,
    max_particles: usize,
    bin_size: [f64; 3],
    single_bin_policy: SingleBinPolicy,
}

/// Why a [`KldConfig`] was rejected.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub enum KldError {
    /// ε is not a positive finite number.
    Epsilon(f64),
    /// The confidence 1 − δ is not inside (0, 1).
    Confidence(f64),
    /// z is not finite.
    Z(f64),
    /// `min_particles` is 0 or exceeds `max_particles`.
    ParticleLimits {
        /// The minimum given.
        min: usize,
        /// The maximum given.
        max: usize,
    },
    /// A bin size is not positive and finite.
    BinSize {
        /// `"x"`, `"y"` or `"theta"`.
        axis: &'static str,
        /// The value given.
        value: f64,
    },
}

impl fmt::Display for KldError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Epsilon(v) => write!(f, "KLD epsilon = {v}; it must be positive and finite"),
            Self::Confidence(v) => write!(f, "KLD confidence = {v}; it must lie in (0, 1)"),
            Self::Z(v) => write!(f, "KLD z = {v}; it must be finite"),
            Self::ParticleLimits { min, max } => write!(
                f,
                "KLD particle limits min = {min}, max = {max}; need 1 ≤ min ≤ max"
            ),
            Self::BinSize { axis, value } => {
                write!(
                    f,
                    "KLD bin size along {axis} = {value}; it must be positive and finite"
                )
            }
        }
    }
}

impl std::error::Error for KldError {}

impl KldConfig {
    /// ε and particle limits, with confidence 0.99, 0.5 m × 0.5 m × 10° bins and the book's
    /// single-bin policy.
    ///
    /// # Errors
    /// [`KldError`] for ε ≤ 0 or non-finite, `min = 0` or `min > max`.
    pub fn new(epsilon: f64, min_particles: usize, max_particles: usize) -> Result<Self, KldError> {
        if !(epsilon.is_finite() && epsilon > 0.0) {
            return Err(KldError::Epsilon(epsilon));
        }
        if min_particles == 0 || min_particles > max_particles {
            return Err(KldError::ParticleLimits {
                min: min_particles,
                max: max_particles,
            });
        }
        Self {
            epsilon,
            z: 0.0,
            min_particles,
            max_particles,
            bin_size: [0.5, 0.5, 10f64.to_radians()],
            single_bin_policy: SingleBinPolicy::Min,
        }
        .with_confidence(0.99)
    }

    /// Sets z to the `confidence` (= 1 − δ) quantile of the standard normal.
    ///
    /// # Errors
    /// [`KldError::Confidence`] unless `0 < confidence < 1`.
    pub fn with_confidence(mut self, confidence: f64) -> Result<Self, KldError> {
        if !(confidence > 0.0 && confidence < 1.0) {
            return Err(KldError::Confidence(confidence));
        }
        self.z = Normal::standard().inverse_cdf(confidence);
        Ok(self)
    }

    /// Sets z directly (amcl parity: amcl's `kld_z = 0.99` is this with z = 0.99).
    ///
    /// # Errors
    /// [`KldError::Z`] if z is not finite.
    pub fn with_raw_z(mut self, z: f64) -> Result<Self, KldError> {
        if !z.is_finite() {
            return Err(KldError::Z(z));
        }
        self.z = z;
        Ok(self)
    }

    /// Sets the bin sizes (m, m, rad).
    ///
    /// # Errors
    /// [`KldError::BinSize`] for a non-positive or non-finite size.
    pub fn with_bin_size(mut self, x: f64, y: f64, theta: f64) -> Result<Self, KldError> {
        for (axis, value) in [("x", x), ("y", y), ("theta", theta)] {
            if !(value.is_finite() && value > 0.0) {
                return Err(KldError::BinSize { axis, value });
            }
        }
        self.bin_size = [x, y, theta];
        Ok(self)
    }

    /// Sets the single-bin policy.
    pub fn with_single_bin_policy(mut self, policy: SingleBinPolicy) -> Self {
        self.single_bin_policy = policy;
        self
    }

    /// ε.
    pub fn epsilon(&self) -> f64 {
        self.epsilon
    }

    /// z, the (1 − δ) standard-normal quantile in use.
    pub fn z(&self) -> f64 {
        self.z
    }

    /// The minimum particle count.
    pub fn min_particles(&self) -> usize {
        self.min_particles
    }

    /// The maximum particle count.
    pub fn max_particles(&self) -> usize {
        self.max_particles
    }

    /// Bin sizes (m, m, rad).
    pub fn bin_size(&self) -> [f64; 3] {
        self.bin_size
    }

    /// The single-bin policy.
    pub fn single_bin_policy(&self) -> SingleBinPolicy {
        self.single_bin_policy
    }

    /// The unclamped Wilson–Hilferty count `⌈M_χ(k)⌉` for `k ≥ 2` occupied bins; `None` for k < 2.
    ///
    /// A count beyond `usize::MAX`, or beyond `f64` (`M_χ = +∞`, e.g. for ε = 1e-310, whose `2ε`
    /// leaves `k − 1` over a subnormal, or a raw z of 1e200), is `usize::MAX`; a negative count
    /// (a hugely negative raw z makes the cubed factor negative) is 0.
    pub fn chi_bound(&self, k: usize) -> Option<usize> {
        if k < 2 {
            return None;
        }
        let km1 = (k - 1) as f64;
        let a = 2.0 / (9.0 * km1);
        let b = 1.0 - a + a.sqrt() * self.z;
        let m = km1 / (2.0 * self.epsilon) * b * b * b;
        // m ≥ 0 for any sensible z; a hugely negative raw z could make b < 0. +∞ saturates to
        // usize::MAX (`as` saturates); NaN (+∞ · 0, a count of exactly 0 times an infinite
        // 1/ε) is 0.
        Some(if m > 0.0 { m.ceil() as usize } else { 0 })
    }

    /// The number of particles needed with `k` occupied bins, clamped to [min, max]; for k < 2 the
    /// single-bin policy decides.
    pub fn bound(&self, k: usize) -> usize {
        match self.chi_bound(k) {
            Some(m) => m.clamp(self.min_particles, self.max_particles),
            None => match self.single_bin_policy {
                SingleBinPolicy::Min => self.min_particles,
                SingleBinPolicy::Max => self.max_particles,
            },
        }
    }

    /// The histogram bin of a pose: `floor(x/bx)`, `floor(y/by)`, and `floor(θ/bθ)` of the
    /// wrapped heading taken modulo the number of heading bins, so θ = +π shares the bin of −π + 0
    /// and the ±π seam adds nothing to k (spec §6.3).
    ///
    /// The position indices are exact whatever the position (see [`BinKey`]): poses in different
    /// bins never share a key, however far from the origin or however small the bins.
    #[inline]
    pub fn bin(&self, x: f64, y: f64, theta: f64) -> BinKey {
        let n_theta = (TAU / self.bin_size[2]).ceil() as i64;
        let it = ((wrap_angle(theta) / self.bin_size[2]).floor() as i64).rem_euclid(n_theta.max(1));
        // `+ 0.0` turns the −0 of x = −0 into +0, the index of x = +0.
        BinKey {
            x: (x / self.bin_size[0]).floor() + 0.0,
            y: (y / self.bin_size[1]).floor() + 0.0,
            theta: it,
        }
    }

    /// The number of heading bins around the circle.
    pub fn theta_bins(&self) -> i64 {
        (TAU / self.bin_size[2]).ceil() as i64
    }
}

/// A KLD / cluster histogram bin: integer indices along x, y and θ.
///
/// The x and y indices `floor(x/bx)`, `floor(y/by)` are integers held as `f64`, which are exact:
/// an integer type would saturate (an `i64` at 2⁶³ bins, 4.6e18 m with 0.5 m bins, or 9.2 m with
/// 1e-18 m bins) and put every pose beyond into one edge bin. Beyond 2⁵³ bins from the origin
/// consecutive indices are not all representable; a bin there touches no other along that axis
/// (none can be adjacent). The one inexact case is a quotient beyond `f64::MAX`, possible only
/// with bins under 1 m (|x| > 9e307 m with 0.5 m bins): its index is ±∞, shared by every such
/// pose on that side. A NaN coordinate gives a NaN index, a bin of its own.
///
/// Keys compare by the indices' bits (so a NaN index equals itself); the order is x, then y
/// (by [`f64::total_cmp`]), then θ.
#[derive(Clone, Copy, Debug)]
pub struct BinKey {
    x: f64,
    y: f64,
    theta: i64,
}

impl BinKey {
    /// `floor(x / bx)`.
    pub fn x(&self) -> f64 {
        self.x
    }

    /// `floor(y / by)`.
    pub fn y(&self) -> f64 {
        self.y
    }

    /// The heading bin, in `0..theta_bins`.
    pub fn theta(&self) -> i64 {
        self.theta
    }

    /// The key with its indices moved by `(dx, dy)` ∈ {−1, 0, 1}² and its heading bin set to
    /// `theta`, or `None` if a moved index is not the next integer (beyond 2⁵³ bins, or ±∞ or
    /// NaN): no bin is adjacent there.
    pub(crate) fn neighbour(&self, dx: f64, dy: f64, theta: i64) -> Option<BinKey> {
        let step = |v: f64, d: f64| {
            let n = v + d;
            // Exact for |v| < 2⁵³ (so ordinary keys step as integers do); +0 stays +0.
            (d == 0.0 || n - v == d).then_some(if d == 0.0 { v } else { n })
        };
        Some(BinKey {
            x: step(self.x, dx)?,
            y: step(self.y, dy)?,
            theta,
        })
    }

    fn bits(&self) -> (u64, u64, i64) {
        (self.x.to_bits(), self.y.to_bits(), self.theta)
    }
}

impl PartialEq for BinKey {
    fn eq(&self, other: &Self) -> bool {
        self.bits() == other.bits()
    }
}

impl Eq for BinKey {}

impl std::hash::Hash for BinKey {
    fn hash<H: std::hash::Hasher>(&self, state: &mut H) {
        self.bits().hash(state);
    }
}

impl PartialOrd for BinKey {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for BinKey {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.x
            .total_cmp(&other.x)
            .then(self.y.total_cmp(&other.y))
            .then(self.theta.cmp(&other.theta))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bound_table() {
        // probrob.md §6.3, exact integers, n = ceil(...).
        let ks = [2, 3, 4, 5, 10, 100, 1000];
        let rows: [(Option<f64>, f64, f64, [usize; 7]); 5] = [
            (
                Some(0.90),
                0.0,
                0.01,
                [132, 228, 311, 388, 734, 5871, 52835],
            ),
            (
                Some(0.99),
                0.0,
                0.01,
                [330, 462, 569, 666, 1085, 6733, 55297],
            ),
            (None, 3.0, 0.01, [527, 674, 794, 901, 1363, 7332, 56923]),
            (Some(0.99), 0.0, 0.05, [66, 93, 114, 134, 217, 1347, 11060]),
            (None, 0.99, 0.01, [97, 182, 257, 327, 651, 5644, 52162]),
        ];
        for (confidence, raw_z, eps, want) in rows {
            let base = KldConfig::new(eps, 1, usize::MAX).unwrap();
            let cfg = match confidence {
                Some(c) => base.with_confidence(c).unwrap(),
                None => base.with_raw_z(raw_z).unwrap(),
            };
            for (k, w) in ks.iter().zip(want) {
                assert_eq!(
                    cfg.chi_bound(*k),
                    Some(w),
                    "z = {}, ε = {eps}, k = {k}",
                    cfg.z()
                );
            }
        }
    }

    #[test]
    fn z_from_confidence() {
        let cfg = KldConfig::new(0.01, 1, 10).unwrap();
        // 1e-5: the spec quotes z = 2.32635 to 6 digits.
        assert!((cfg.z() - 2.32635).abs() < 1e-5);
    }

    #[test]
    fn single_bin_policies_and_clamp() {
        let cfg = KldConfig::new(0.01, 50, 5000).unwrap();
        assert_eq!(cfg.bound(1), 50);
        assert_eq!(
            cfg.with_single_bin_policy(SingleBinPolicy::Max).bound(1),
            5000
        );
        assert_eq!(cfg.bound(1000), 5000);
        assert_eq!(KldConfig::new(0.01, 400, 5000).unwrap().bound(2), 400);
    }

    #[test]
    fn bins_wrap_at_pi() {
        let cfg = KldConfig::new(0.01, 1, 10).unwrap();
        let pi = std::f64::consts::PI;
        assert_eq!(cfg.bin(0.0, 0.0, pi), cfg.bin(0.0, 0.0, -pi + 1e-12));
        assert_eq!(cfg.bin(0.0, 0.0, -pi), cfg.bin(0.0, 0.0, pi));
        assert_ne!(cfg.bin(0.0, 0.0, pi - 1e-9), cfg.bin(0.0, 0.0, -pi + 1e-9));
        let b = cfg.bin(0.74, -0.01, 0.05);
        assert_eq!((b.x(), b.y(), b.theta()), (1.0, -1.0, 0));
        assert_eq!(cfg.theta_bins(), 36);
    }

    #[test]
    fn rejects_bad_config() {
        assert_eq!(KldConfig::new(0.0, 1, 2), Err(KldError::Epsilon(0.0)));
        assert_eq!(
            KldConfig::new(0.1, 0, 2),
            Err(KldError::ParticleLimits { min: 0, max: 2 })
        );
        assert_eq!(
            KldConfig::new(0.1, 3, 2),
            Err(KldError::ParticleLimits { min: 3, max: 2 })
        );
        let c = KldConfig::new(0.1, 1, 2).unwrap();
        assert_eq!(c.with_confidence(1.0), Err(KldError::Confidence(1.0)));
        assert!(matches!(
            c.with_bin_size(0.5, -1.0, 0.1),
            Err(KldError::BinSize { axis: "y", .. })
        ));
    }
}
