//! Pose estimates from a weighted particle set: mean, covariance and clusters.

use crate::kld::{BinKey, KldConfig};
use mcl_geometry::{DMat3, DVec3, Pose2, angle_diff, wrap_angle};
use std::collections::HashMap;
use std::fmt;

/// Particles per block of the reductions. Fixed, so sums are formed in the same order whatever
/// the thread count.
pub const ESTIMATE_CHUNK: usize = 4096;

/// Which covariance estimator to use.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum CovarianceEstimator {
    /// `Σ w̃ (x − x̄)(x − x̄)ᵀ / (1 − Σ w̃²)`: unbiased for a weighted sample (Beluga); zero
    /// when one particle carries all the weight (ESS = 1), where it is undefined. Default.
    #[default]
    Unbiased,
    /// `Σ w̃ (x − x̄)(x − x̄)ᵀ`: the population form (ROS amcl), computed centred.
    Biased,
}

/// A weighted estimate of the pose.
///
/// # Notes
/// * The heading mean is circular: `atan2(Σ w sin θ, Σ w cos θ)`, never an arithmetic mean.
/// * The covariance is that of the tangent-space deviations `(x − x̄, y − ȳ, angle_diff(θ, θ̄))`,
///   computed in two passes (centred), so a cloud 1e5 m from the origin keeps its centimetres.
///   It is positive semi-definite by construction and meaningful while the headings are
///   concentrated (`heading_resultant_length` near 1). `heading_variance` gives `−2 ln R̄`, which
///   equals σ² exactly for a wrapped normal (probrob.md §9) and is what amcl reports.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Estimate {
    /// Weighted mean pose.
    pub mean: Pose2,
    /// Covariance of `(x, y, θ)`.
    pub cov: DMat3,
    /// Mean resultant length R̄ ∈ [0, 1] of the headings.
    pub heading_resultant_length: f64,
    /// `−2 ln R̄` (rad²), clamped at 0.
    pub heading_variance: f64,
    /// Effective sample size `1 / Σ w̃²`.
    pub ess: f64,
}

/// Why no estimate could be formed.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub enum EstimateError {
    /// The particle set is empty.
    Empty,
    /// Slices of different lengths were given.
    LengthMismatch,
    /// A weight is negative or not finite.
    InvalidWeight {
        /// Index of the first bad weight.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// The weights sum to zero.
    ZeroTotalWeight,
    /// The headings cancel out (R̄ below 1e-12): no mean heading exists.
    UndefinedHeading,
}

impl fmt::Display for EstimateError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Empty => write!(f, "no particles to estimate from"),
            Self::LengthMismatch => write!(f, "particle and weight slices differ in length"),
            Self::InvalidWeight { index, value } => {
                write!(
                    f,
                    "weight {index} is {value}; weights must be finite and non-negative"
                )
            }
            Self::ZeroTotalWeight => write!(f, "the weights sum to zero"),
            Self::UndefinedHeading => {
                write!(f, "the particle headings cancel out: no mean heading")
            }
        }
    }
}

impl std::error::Error for EstimateError {}

/// Per-block first moments.
#[derive(Clone, Copy, Debug, Default)]
struct First {
    w: f64,
    w2: f64,
    x: f64,
    y: f64,
    c: f64,
    s: f64,
    bad: Option<(usize, f64)>,
}

impl First {
    fn add(mut self, o: First) -> First {
        self.w += o.w;
        self.w2 += o.w2;
        self.x += o.x;
        self.y += o.y;
        self.c += o.c;
        self.s += o.s;
        self.bad = self.bad.or(o.bad);
        self
    }
}

/// Per-block centred second moments: xx, xy, xθ, yy, yθ, θθ.
#[derive(Clone, Copy, Debug, Default)]
struct Second([f64; 6]);

impl Second {
    fn add(mut self, o: Second) -> Second {
        for (a, b) in self.0.iter_mut().zip(o.0) {
            *a += b;
        }
        self
    }
}

/// Runs `f` on each fixed block of `0..n` (in parallel with the `parallel` feature) and folds
/// the results in block order.
fn reduce_blocks<T, F, G>(n: usize, f: F, combine: G) -> T
where
    T: Send + Default + Copy,
    F: Fn(std::ops::Range<usize>) -> T + Sync + Send,
    G: Fn(T, T) -> T,
{
    let blocks = n.div_ceil(ESTIMATE_CHUNK);
    let range = |b: usize| b * ESTIMATE_CHUNK..((b + 1) * ESTIMATE_CHUNK).min(n);
    #[cfg(feature = "parallel")]
    {
        if blocks > 1 {
            use rayon::prelude::*;
            // A fixed-size stack buffer would cap N; the partials are 64 bytes per 4096
            // particles, so this small vector is the only allocation of an estimate.
            let partials: Vec<T> = (0..blocks).into_par_iter().map(|b| f(range(b))).collect();
            return partials.into_iter().fold(T::default(), combine);
        }
    }
    (0..blocks).map(|b| f(range(b))).fold(T::default(), combine)
}

/// The weighted estimate of a particle set given as structure-of-arrays slices.
///
/// `weights` need not be normalised. Deterministic: blocks of [`ESTIMATE_CHUNK`] particles are
/// summed separately and combined in block order, whatever the thread count.
///
/// # Errors
/// [`EstimateError`] for empty or mismatched slices, a negative or non-finite weight, a zero total
/// weight, or headings with no defined mean.
pub fn estimate(
    x: &[f64],
    y: &[f64],
    theta: &[f64],
    weights: &[f64],
    estimator: CovarianceEstimator,
) -> Result<Estimate, EstimateError> {
    if x.len() != weights.len() || y.len() != weights.len() || theta.len() != weights.len() {
        return Err(EstimateError::LengthMismatch);
    }
    estimate_with(x, y, theta, |i| weights[i], estimator)
}

/// [`estimate`] with the weight of particle `i` given by `weight(i)`, e.g. `exp` of a normalised
/// log-weight, so that no weight buffer is needed.
///
/// # Errors
/// As [`estimate`].
pub fn estimate_with<W>(
    x: &[f64],
    y: &[f64],
    theta: &[f64],
    weight: W,
    estimator: CovarianceEstimator,
) -> Result<Estimate, EstimateError>
where
    W: Fn(usize) -> f64 + Sync + Send,
{
    let n = x.len();
    if y.len() != n || theta.len() != n {
        return Err(EstimateError::LengthMismatch);
    }
    if n == 0 {
        return Err(EstimateError::Empty);
    }
    let first = reduce_blocks(
        n,
        |r| {
            let mut m = First::default();
            for i in r {
                let w = weight(i);
                if !(w.is_finite() && w >= 0.0) {
                    m.bad = m.bad.or(Some((i, w)));
                    continue;
                }
                let (s, c) = theta[i].sin_cos();
                m.w += w;
                m.w2 += w * w;
                m.x += w * x[i];
                m.y += w * y[i];
                m.c += w * c;
                m.s += w * s;
            }
            m
        },
        First::add,
    );
    if let Some((index, value)) = first.bad {
        return Err(EstimateError::InvalidWeight { index, value });
    }
    if first.w <= 0.0 {
        return Err(EstimateError::ZeroTotalWeight);
    }
    let total = first.w;
    let (mx, my) = (first.x / total, first.y / total);
    let (c, s) = (first.c / total, first.s / total);
    let r_bar = c.hypot(s).min(1.0);
    if r_bar < 1e-12 {
        return Err(EstimateError::UndefinedHeading);
    }
    let mt = wrap_angle(s.atan2(c));
    let second = reduce_blocks(
        n,
        |r| {
            let mut m = [0.0; 6];
            for i in r {
                let w = weight(i);
                let dx = x[i] - mx;
                let dy = y[i] - my;
                let dt = angle_diff(theta[i], mt);
                m[0] += w * dx * dx;
                m[1] += w * dx * dy;
                m[2] += w * dx * dt;
                m[3] += w * dy * dy;
                m[4] += w * dy * dt;
                m[5] += w * dt * dt;
            }
            Second(m)
        },
        Second::add,
    );
    let sum_w2 = first.w2 / (total * total);
    let denom = match estimator {
        CovarianceEstimator::Biased => total,
        CovarianceEstimator::Unbiased => total * (1.0 - sum_w2),
    };
    // ESS = 1 (one particle carries everything): the unbiased form is 0/0; report zero spread.
    let scale = if denom > total * 1e-12 {
        1.0 / denom
    } else {
        0.0
    };
    let m = second.0.map(|v| v * scale);
    let cov = DMat3::from_cols(
        DVec3::new(m[0], m[1], m[2]),
        DVec3::new(m[1], m[3], m[4]),
        DVec3::new(m[2], m[4], m[5]),
    );
    Ok(Estimate {
        mean: Pose2::new_unchecked(mx, my, mt),
        cov,
        heading_resultant_length: r_bar,
        heading_variance: (-2.0 * r_bar.ln()).max(0.0),
        ess: 1.0 / sum_w2,
    })
}

/// One cluster of the particle set: a connected group of occupied histogram bins.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cluster {
    /// Normalised weight of the cluster (the clusters' weights sum to 1).
    pub weight: f64,
    /// Number of particles in it.
    pub particles: usize,
    /// The cluster's estimate; its `ess` is that of the particles inside the cluster.
    pub estimate: Estimate,
}

/// Reusable buffers for [`clusters`], so that clustering every step allocates only while the
/// number of occupied bins grows.
#[derive(Clone, Debug, Default)]
pub struct ClusterWorkspace {
    bins: HashMap<BinKey, u32>,
    labels: Vec<u32>,
    stack: Vec<u32>,
    keys: Vec<BinKey>,
    member_weights: Vec<f64>,
}

/// The clusters of a weighted particle set, heaviest first, as ROS amcl forms them: particles are
/// binned as for KLD-sampling (`bins.bin`), and occupied bins that touch, including diagonally and
/// across the ±π heading seam, form one cluster.
///
/// Each cluster's heading variance divides the resultant by the cluster weight (the bug fixed in
/// ROS1 PR #1161, still present in the nav2 copy; probrob.md §9).
///
/// # Errors
/// As [`estimate`].
pub fn clusters(
    x: &[f64],
    y: &[f64],
    theta: &[f64],
    weights: &[f64],
    bins: &KldConfig,
    estimator: CovarianceEstimator,
    workspace: &mut ClusterWorkspace,
) -> Result<Vec<Cluster>, EstimateError> {
    let n = weights.len();
    if x.len() != n || y.len() != n || theta.len() != n {
        return Err(EstimateError::LengthMismatch);
    }
    let ws = workspace;
    ws.bins.clear();
    ws.keys.clear();
    for i in 0..n {
        let key = bins.bin(x[i], y[i], theta[i]);
        let next = ws.keys.len() as u32;
        ws.bins.entry(key).or_insert_with(|| {
            ws.keys.push(key);
            next
        });
    }
    // Connected components over the 26-neighbourhood; headings wrap modulo the bin count.
    let n_theta = bins.theta_bins();
    const UNSET: u32 = u32::MAX;
    ws.labels.clear();
    ws.labels.resize(ws.keys.len(), UNSET);
    let mut n_clusters = 0u32;
    for start in 0..ws.keys.len() {
        if ws.labels[start] != UNSET {
            continue;
        }
        ws.labels[start] = n_clusters;
        ws.stack.clear();
        ws.stack.push(start as u32);
        while let Some(b) = ws.stack.pop() {
            let BinKey([bx, by, bt]) = ws.keys[b as usize];
            for dx in -1..=1 {
                for dy in -1..=1 {
                    for dt in -1..=1 {
                        let key = BinKey([bx + dx, by + dy, (bt + dt).rem_euclid(n_theta)]);
                        if let Some(&nb) = ws.bins.get(&key)
                            && ws.labels[nb as usize] == UNSET
                        {
                            ws.labels[nb as usize] = n_clusters;
                            ws.stack.push(nb);
                        }
                    }
                }
            }
        }
        n_clusters += 1;
    }
    let total: f64 = weights.iter().sum();
    let mut out = Vec::with_capacity(n_clusters as usize);
    for label in 0..n_clusters {
        ws.member_weights.clear();
        let mut count = 0;
        for i in 0..n {
            let b = ws.bins[&bins.bin(x[i], y[i], theta[i])];
            let inside = ws.labels[b as usize] == label;
            count += usize::from(inside);
            ws.member_weights
                .push(if inside { weights[i] } else { 0.0 });
        }
        let w: f64 = ws.member_weights.iter().sum();
        if w <= 0.0 {
            continue;
        }
        let est = estimate(x, y, theta, &ws.member_weights, estimator)?;
        out.push(Cluster {
            weight: w / total,
            particles: count,
            estimate: est,
        });
    }
    out.sort_by(|a, b| b.weight.total_cmp(&a.weight));
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hand_computed_two_particles() {
        let e = estimate(
            &[0.0, 2.0],
            &[1.0, 1.0],
            &[0.1, 0.3],
            &[1.0, 3.0],
            CovarianceEstimator::Biased,
        )
        .unwrap();
        // 1e-15: a few roundings.
        assert!((e.mean.x() - 1.5).abs() < 1e-15);
        assert_eq!(e.mean.y(), 1.0);
        // var_x = 0.25·1.5² + 0.75·0.5² = 0.75.
        assert!((e.cov.col(0)[0] - 0.75).abs() < 1e-15);
        // ESS = 1/(0.25² + 0.75²) = 1.6.
        assert!((e.ess - 1.6).abs() < 1e-12);
        let u = estimate(
            &[0.0, 2.0],
            &[1.0, 1.0],
            &[0.1, 0.3],
            &[1.0, 3.0],
            CovarianceEstimator::Unbiased,
        )
        .unwrap();
        // Unbiased divides by 1 − Σw̃² = 0.375.
        assert!((u.cov.col(0)[0] - 0.75 / 0.375).abs() < 1e-12);
    }

    #[test]
    fn ess_one_gives_zero_covariance_not_nan() {
        let e = estimate(
            &[0.0, 5.0],
            &[0.0, 5.0],
            &[0.0, 1.0],
            &[0.0, 1.0],
            CovarianceEstimator::Unbiased,
        )
        .unwrap();
        assert_eq!(e.cov, DMat3::ZERO);
        assert_eq!(e.mean.x(), 5.0);
        assert_eq!(e.ess, 1.0);
    }

    #[test]
    fn errors() {
        let c = CovarianceEstimator::Biased;
        assert_eq!(estimate(&[], &[], &[], &[], c), Err(EstimateError::Empty));
        assert_eq!(
            estimate(&[0.0], &[0.0], &[0.0], &[0.0], c),
            Err(EstimateError::ZeroTotalWeight)
        );
        assert!(matches!(
            estimate(&[0.0], &[0.0], &[0.0], &[f64::NAN], c),
            Err(EstimateError::InvalidWeight { index: 0, .. })
        ));
        assert!(matches!(
            estimate(
                &[0.0, 0.0],
                &[0.0, 0.0],
                &[0.0, std::f64::consts::PI],
                &[1.0, 1.0],
                c
            ),
            Err(EstimateError::UndefinedHeading)
        ));
    }

    #[test]
    fn two_clusters_heaviest_first() {
        // 3 particles near (0, 0, 0) and 2 near (5, 5, π) straddling the seam.
        let x = [0.1, 0.2, 0.15, 5.1, 5.2];
        let y = [0.1, 0.1, 0.2, 5.1, 5.1];
        let pi = std::f64::consts::PI;
        let t = [0.0, 0.01, -0.01, pi - 0.01, -pi + 0.01];
        let w = [1.0, 1.0, 1.0, 2.0, 2.0];
        let cfg = KldConfig::new(0.01, 1, 10).unwrap();
        let mut ws = ClusterWorkspace::default();
        let cl = clusters(&x, &y, &t, &w, &cfg, CovarianceEstimator::Biased, &mut ws).unwrap();
        assert_eq!(cl.len(), 2, "{cl:?}");
        assert_eq!(cl[0].particles, 2);
        assert!((cl[0].weight - 4.0 / 7.0).abs() < 1e-15);
        assert!(angle_diff(cl[0].estimate.mean.theta(), pi).abs() < 1e-12);
        assert!((cl[1].estimate.mean.x() - 0.15).abs() < 1e-12);
    }
}
