//! Pose estimates from a weighted particle set: mean, covariance and clusters.

use crate::kld::{BinKey, KldConfig};
use crate::short;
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
    /// A particle's x, y or θ is NaN or infinite.
    NonFinitePose {
        /// Index of the first such particle.
        index: usize,
        /// Its x.
        x: f64,
        /// Its y.
        y: f64,
        /// Its θ.
        theta: f64,
    },
    /// The covariance is beyond the range of `f64` (e.g. particles at x = ±1e200 m, a variance
    /// of 1e400 m²).
    CovarianceOverflow,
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
            Self::NonFinitePose { index, x, y, theta } => write!(
                f,
                "particle {index} has a non-finite pose (x = {}, y = {}, theta = {})",
                short(*x),
                short(*y),
                short(*theta)
            ),
            Self::CovarianceOverflow => write!(
                f,
                "the particles are too far apart: their covariance exceeds the range of f64"
            ),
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
    /// The largest valid weight.
    max_w: f64,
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
        self.max_w = self.max_w.max(o.max_w);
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
/// `weights` need not be normalised: any finite non-negative scale works. Deterministic: blocks
/// of [`ESTIMATE_CHUNK`] particles are summed separately and combined in block order, whatever
/// the thread count.
///
/// # Range
/// While the largest weight lies in [1e-100, 1e100] and every sum stays finite (always for a
/// filter's normalised weights and positions below 1e150 m), the weights and positions are used
/// as given. Otherwise, so that `w²` or `w·x` cannot overflow or underflow (weights of 1e200, or
/// of 1e-200, or two particles at x = 1e308 m), the sums are formed again with the weights
/// divided by their maximum and, along an axis with a coordinate beyond 2⁴⁷⁸ m, the positions
/// multiplied by 2⁻⁵⁴⁶ (exact; scaled back after). The estimate is then right whenever it is
/// representable.
///
/// # Errors
/// [`EstimateError`] for empty or mismatched slices, a negative or non-finite weight, a zero total
/// weight, headings with no defined mean, a NaN or infinite pose
/// ([`EstimateError::NonFinitePose`]), or a covariance beyond the range of `f64`
/// ([`EstimateError::CovarianceOverflow`]).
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
    match moments(x, y, theta, &weight, estimator, [1.0, 1.0], None)? {
        Moments::Done(e) => Ok(e),
        Moments::Rescale { max_weight } => rescaled(x, y, theta, &weight, estimator, max_weight),
    }
}

/// The range of the largest weight in which [`estimate`] uses the weights as given: their
/// squares neither overflow nor underflow, nor do their products with positions up to 1e200 m.
/// Outside it (or when a sum or the covariance overflows) the weights are divided by their
/// maximum first. A filter's normalised weights always lie inside (their maximum is ≥ 1/N).
const UNSCALED_WEIGHTS: std::ops::RangeInclusive<f64> = 1e-100..=1e100;

/// Positions are multiplied by [`POSITION_SCALE`] along an axis on which some |coordinate|
/// exceeds this (2⁴⁷⁸, 7.8e143 m), so that sums of up to 2⁶⁴ weighted positions and squared
/// deviations stay finite.
const POSITION_LIMIT: f64 = f64::from_bits((1023 + 478) << 52);

/// 2⁻⁵⁴⁶: takes any finite |coordinate| (< 2¹⁰²⁴) below [`POSITION_LIMIT`]; a power of two, so the
/// scaling and its undoing are exact (a coordinate below 2⁻⁴⁷⁶ m loses bits, far below the
/// rounding of the sums it joins).
const POSITION_SCALE: f64 = f64::from_bits((1023 - 546) << 52);

/// What one reduction found.
enum Moments {
    /// The estimate.
    Done(Estimate),
    /// The weights or positions are out of the range in which the sums are safe: rescale.
    Rescale {
        /// The largest weight.
        max_weight: f64,
    },
}

/// The two passes of [`estimate_with`] over the positions multiplied by `scale` (x, y) and the
/// weights `weight(i)`. Without `hull` (the ordinary path), returns [`Moments::Rescale`]
/// instead of an estimate whose sums may have over- or underflowed. With it (the rescaled
/// path: the scaled `[min, max]` of x and of y over the particles of positive weight), the mean
/// is clamped into it, where it lies but for rounding, so that equal coordinates have a mean
/// equal to them and no spread even at 1e308 m, and a covariance beyond `f64` is
/// [`EstimateError::CovarianceOverflow`].
fn moments<W>(
    x: &[f64],
    y: &[f64],
    theta: &[f64],
    weight: &W,
    estimator: CovarianceEstimator,
    scale: [f64; 2],
    hull: Option<[[f64; 2]; 2]>,
) -> Result<Moments, EstimateError>
where
    W: Fn(usize) -> f64 + Sync + Send,
{
    let n = x.len();
    let [sx, sy] = scale;
    let check = hull.is_none();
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
                m.x += w * (x[i] * sx);
                m.y += w * (y[i] * sy);
                m.c += w * c;
                m.s += w * s;
                m.max_w = m.max_w.max(w);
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
    let rescale = Ok(Moments::Rescale {
        max_weight: first.max_w,
    });
    let sums = [first.w, first.w2, first.x, first.y, first.c, first.s];
    if check && !(UNSCALED_WEIGHTS.contains(&first.max_w) && sums.iter().all(|v| v.is_finite())) {
        return rescale;
    }
    let total = first.w;
    let (mut mx, mut my) = (first.x / total, first.y / total);
    if let Some([[x0, x1], [y0, y1]]) = hull {
        (mx, my) = (mx.max(x0).min(x1), my.max(y0).min(y1));
    }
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
                let dx = x[i] * sx - mx;
                let dy = y[i] * sy - my;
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
    let inv = if denom > total * 1e-12 {
        1.0 / denom
    } else {
        0.0
    };
    let m = second.0.map(|v| v * inv);
    if !m.iter().all(|v| v.is_finite()) {
        return if check {
            rescale
        } else {
            Err(EstimateError::CovarianceOverflow)
        };
    }
    let cov = DMat3::from_cols(
        DVec3::new(m[0], m[1], m[2]),
        DVec3::new(m[1], m[3], m[4]),
        DVec3::new(m[2], m[4], m[5]),
    );
    Ok(Moments::Done(Estimate {
        mean: Pose2::new_unchecked(mx, my, mt),
        cov,
        heading_resultant_length: r_bar,
        heading_variance: (-2.0 * r_bar.ln()).max(0.0),
        ess: 1.0 / sum_w2,
    }))
}

/// [`estimate_with`] when the weights' products or sums may leave `f64`: the weights divided by
/// their maximum (so they lie in [0, 1] and the largest is 1), and the positions along an axis
/// with a coordinate beyond [`POSITION_LIMIT`] multiplied by [`POSITION_SCALE`], the results
/// scaled back.
fn rescaled<W>(
    x: &[f64],
    y: &[f64],
    theta: &[f64],
    weight: &W,
    estimator: CovarianceEstimator,
    max_weight: f64,
) -> Result<Estimate, EstimateError>
where
    W: Fn(usize) -> f64 + Sync + Send,
{
    // Only a non-finite pose makes the sums non-finite with weights in [0, 1] and scaled
    // positions: name it. The largest |coordinate| of every particle (a zero weight times an
    // infinite squared deviation would be NaN) sets the scales; the range of those of positive
    // weight bounds the mean.
    let (mut ax, mut ay) = (0.0f64, 0.0f64);
    let mut hull = [[f64::INFINITY, f64::NEG_INFINITY]; 2];
    for i in 0..x.len() {
        let (px, py, pt) = (x[i], y[i], theta[i]);
        if !(px.is_finite() && py.is_finite() && pt.is_finite()) {
            return Err(EstimateError::NonFinitePose {
                index: i,
                x: px,
                y: py,
                theta: pt,
            });
        }
        (ax, ay) = (ax.max(px.abs()), ay.max(py.abs()));
        if weight(i) > 0.0 {
            for (h, v) in hull.iter_mut().zip([px, py]) {
                *h = [h[0].min(v), h[1].max(v)];
            }
        }
    }
    let axis_scale = |a: f64| {
        if a > POSITION_LIMIT {
            POSITION_SCALE
        } else {
            1.0
        }
    };
    let (sx, sy) = (axis_scale(ax), axis_scale(ay));
    let hull = [hull[0].map(|v| v * sx), hull[1].map(|v| v * sy)];
    let unit = |i: usize| weight(i) / max_weight;
    let e = match moments(x, y, theta, &unit, estimator, [sx, sy], Some(hull))? {
        Moments::Done(e) => e,
        // Unreachable: with a hull, `moments` does not ask to rescale.
        Moments::Rescale { .. } => return Err(EstimateError::CovarianceOverflow),
    };
    // Undo the position scales: exact (powers of two). The mean lies between the smallest and
    // the largest coordinate, so a mean past ±f64::MAX is rounding: clamp it.
    let (ux, uy) = (1.0 / sx, 1.0 / sy);
    let mean = |m: f64, u: f64| (m * u).clamp(-f64::MAX, f64::MAX);
    let u = [ux, uy, 1.0];
    let mut cols = e.cov.to_cols_array_2d();
    for (c, col) in cols.iter_mut().enumerate() {
        for (r, v) in col.iter_mut().enumerate() {
            *v = *v * u[r] * u[c];
            if !v.is_finite() {
                return Err(EstimateError::CovarianceOverflow);
            }
        }
    }
    Ok(Estimate {
        mean: Pose2::new_unchecked(mean(e.mean.x(), ux), mean(e.mean.y(), uy), e.mean.theta()),
        cov: DMat3::from_cols_array_2d(&cols),
        ..e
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
/// The bins' indices are exact at any distance (see [`BinKey`]): particles in bins that do not
/// touch are never joined, however far from the origin (x = ±1e19 m, or 5e18 and 6e18 m) or
/// however small the bins. Beyond 2⁵³ bins from the origin no two bins touch along that axis.
/// The cluster weights are formed with the weights divided by their maximum when it lies outside
/// [1e-100, 1e100], as in [`estimate`].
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
            let here = ws.keys[b as usize];
            let bt = here.theta();
            for dx in [-1.0, 0.0, 1.0] {
                for dy in [-1.0, 0.0, 1.0] {
                    for dt in -1..=1 {
                        // `bt` is in 0..n_theta, so `bt + dt` cannot overflow; an index with no
                        // next integer (±∞, or beyond 2⁵³ bins) has no neighbour that way.
                        let Some(key) = here.neighbour(dx, dy, (bt + dt).rem_euclid(n_theta))
                        else {
                            continue;
                        };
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
    // The clusters' shares, with the weights divided by their maximum when it is outside
    // [`UNSCALED_WEIGHTS`] (weights of 1e308 would sum to +∞); the division by 1 otherwise
    // keeps the bits. Bad weights are left to `estimate`, which names them.
    let max_w = weights
        .iter()
        .fold(0.0, |m: f64, &w| if w.is_finite() { m.max(w) } else { m });
    let unit = if max_w > 0.0 && !UNSCALED_WEIGHTS.contains(&max_w) {
        max_w
    } else {
        1.0
    };
    let total: f64 = weights.iter().map(|w| w / unit).sum();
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
        let w: f64 = ws.member_weights.iter().map(|w| w / unit).sum();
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
