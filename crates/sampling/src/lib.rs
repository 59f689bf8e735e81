//! Motion models for `mcl`: sampling, log-density and linearised propagation.
//!
//! Five models, after the course notes (seed §2–5) and *Probabilistic Robotics* ch. 5 and 7
//! (`probrob.md` §1–4, §8):
//!
//! | model | state update | noise |
//! |---|---|---|
//! | [`FreePoint2`] | `p' = p + Δt·u` (eq. 7) | state `R` (eq. 9) or action `M` (eq. 10) |
//! | [`OmniPose`] | `(x, y, θ) + Δt·(vx, vy, ω)` (eq. 11) | state `R` or action `M` |
//! | [`UnicycleEuler`] | first-order unicycle (eq. 15) | action `M` through `V` (eq. 18) or state `R` |
//! | [`VelocityModel`] | `sample_motion_model_velocity` (eq. 21–22), chord/sinc form | α1..α6 |
//! | [`OdometryModel`] | `sample_motion_model_odometry` (eq. 23–25) | α1..α4 |
//!
//! Every model implements [`MotionModel`]: `sample` one pose, `sample_batch` a
//! structure-of-arrays particle set in place (no allocation, one RNG), `log_density` of a
//! successor pose normalised in pose space, and `propagate` a [`PoseGaussian`] through the
//! Jacobians at the prior mean. The other density variants ([`DensityVariant`]) are reached
//! through each model's `log_density_variant`.
//!
//! # Conventions
//! * Every noise parameter is a **variance** (or a coefficient of a variance), never a standard
//!   deviation (`probrob.md` §0.2). The samplers draw `σ·z` with `σ = sqrt(variance)`.
//! * Headings of sampled poses are wrapped to (−π, π]; angle residuals go through
//!   [`angle_diff`](mcl_geometry::angle_diff).
//! * The time step `Δt` lives in the **control**, not in the model: real data arrives at
//!   irregular intervals, so one model serves every step and each control carries its own `Δt`.
//!
//! # Example
//! ```
//! use mcl_geometry::Pose2;
//! use mcl_sampling::{MotionModel, VelocityControl, VelocityModel};
//! use rand::SeedableRng;
//! use rand_xoshiro::Xoshiro256PlusPlus;
//!
//! let model = VelocityModel::new([1e-3; 6])?;
//! let u = VelocityControl::new(1.0, 0.5, 0.1)?;
//! let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
//! let start = Pose2::new(0.0, 0.0, 0.0)?;
//! let next = model.sample(&start, &u, &mut rng);
//! assert!(model.log_density(&start, &u, &next).is_finite());
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod error;
mod euler;
mod kernel;
mod odometry;
mod omni;
mod point;
mod velocity;

pub use error::{MAX_CONTROL, MAX_NOISE, ParameterError};
pub use euler::UnicycleEuler;
pub use mcl_math::Precision;
pub use odometry::{
    AMCL_UPDATE_MIN_A, AMCL_UPDATE_MIN_D, OdometryControl, OdometryModel, OdometryRules,
    VarianceGrowth, legacy_amcl_diff_alphas,
};
pub use omni::{OmniControl, OmniPose};
pub use point::{FreePoint2, PointControl};
pub use velocity::{VelocityControl, VelocityModel, VelocityNoise};

use mcl_geometry::{Pose2, PoseGaussian};
use rand::SeedableRng;

/// The project's portable, seedable generator (`probrob.md` §10 item 1), re-exported so that
/// callers (the CLI, examples) need no RNG crate of their own.
pub use rand_xoshiro::Xoshiro256PlusPlus;

/// A [`Xoshiro256PlusPlus`] seeded from `seed` (rand's `seed_from_u64`, SplitMix64 expansion).
/// The same seed gives the same stream on every platform.
///
/// # Example
/// ```
/// use rand::RngExt;
/// let mut a = mcl_sampling::seeded_rng(7);
/// let mut b = mcl_sampling::seeded_rng(7);
/// assert_eq!(a.random::<u64>(), b.random::<u64>());
/// ```
pub fn seeded_rng(seed: u64) -> Xoshiro256PlusPlus {
    Xoshiro256PlusPlus::seed_from_u64(seed)
}

/// A probabilistic motion model `p(x_t | x_{t−1}, u_t)`.
///
/// The filter is generic over this trait. Implementations validate their parameters once, in
/// `new`; after that none of these methods can fail.
pub trait MotionModel: Send + Sync {
    /// The control of one step; carries `dt` where the model needs it (real data has irregular
    /// `dt`).
    type Control: Copy + Send + Sync + std::fmt::Debug;

    /// Draws one successor of `pose` under `control`.
    fn sample<R: rand::Rng + ?Sized>(
        &self,
        pose: &Pose2,
        control: &Self::Control,
        rng: &mut R,
    ) -> Pose2;

    /// Moves every particle of a structure-of-arrays slice in place with one RNG (`x`, `y`,
    /// `theta` have equal length). No allocation.
    ///
    /// The same seed gives the same bits. The result has the distribution of calling
    /// [`MotionModel::sample`] on each particle; for the simple models it is that call, bit for
    /// bit, while [`VelocityModel`] and [`OdometryModel`] use a vectorised kernel (normals drawn
    /// per chunk, a reduced-range `sin_cos`) that draws its normals in a different order.
    /// Their headings may be any angle with |θ| < 2⁵⁰ rad (a [`Pose2`]'s are in (−π, π]); the
    /// results' are in (−π, π].
    ///
    /// # Panics
    /// If the three slices differ in length (a programming error, not a data error).
    fn sample_batch<R: rand::Rng + ?Sized>(
        &self,
        control: &Self::Control,
        x: &mut [f64],
        y: &mut [f64],
        theta: &mut [f64],
        rng: &mut R,
    );

    /// `log p(to | from, control)`, the [`DensityVariant::PoseSpace`] variant: the density of
    /// [`MotionModel::sample`]'s output with respect to `dx dy dθ`.
    fn log_density(&self, from: &Pose2, control: &Self::Control, to: &Pose2) -> f64;

    /// Linearised propagation `Σ' = G Σ Gᵀ + V M Vᵀ` (or `+ R`), Jacobians at the prior mean.
    fn propagate(&self, prior: &PoseGaussian, control: &Self::Control) -> PoseGaussian;
}

/// Which normalisation a motion density uses (`probrob.md` §2.2 and §4).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
#[non_exhaustive]
pub enum DensityVariant {
    /// The default: the density of the sampler's output in pose space `(x', y', θ')`. It
    /// includes the change-of-variables factor, and for the odometry model the sum over the
    /// forward and backward pre-images. It integrates to 1 over pose space.
    #[default]
    PoseSpace,
    /// The density of the noise at the inverted noise, without the Jacobian (the book's tables
    /// with their known errors fixed). For parity with code that works in noise space.
    NoiseSpace,
    /// The book's table as printed, with only angle wrapping added. For parity tests only; it
    /// is wrong in places (`probrob.md` §2.1, §4).
    BookLiteral,
}

/// Where a model with additive Gaussian noise puts it (course notes §2.2).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum NoiseLocation {
    /// Added to the state: `x_t = g(x_{t−1}, u_t) + ε`, `ε ~ N(0, R)`.
    State,
    /// Added to the control: `x_t = g(x_{t−1}, u_t + ε')`, `ε' ~ N(0, M)`.
    Action,
}

/// Variances below this are raised to it inside densities (never in the samplers), so that a
/// zero variance gives a very narrow but finite density instead of a delta function
/// (`probrob.md` §4, edge cases). Units are those of the channel (m², rad², (m/s)², …).
pub const DENSITY_VARIANCE_FLOOR: f64 = 1e-12;

/// `ln N(a; 0, var)` with `var` floored at [`DENSITY_VARIANCE_FLOOR`].
#[inline]
pub(crate) fn log_normal(a: f64, var: f64) -> f64 {
    let var = var.max(DENSITY_VARIANCE_FLOOR);
    -0.5 * ((std::f64::consts::TAU * var).ln() + a * a / var)
}

/// `sin h / h`, with the series `1 − h²/6` for `|h| < 1e-4` (relative error < 1e-17 there).
#[inline(always)]
pub(crate) fn sinc(h: f64) -> f64 {
    if h.abs() < 1e-4 {
        1.0 - h * h / 6.0
    } else {
        h.sin() / h
    }
}

/// `d sinc(h)/dh = (h cos h − sin h)/h²`, with the series `−h/3 + h³/30` for `|h| < 1e-3`
/// (truncation error ≈ h⁵/840 < 2e-18 there).
#[inline]
pub(crate) fn sinc_derivative(h: f64) -> f64 {
    if h.abs() < 1e-3 {
        -h / 3.0 + h * h * h / 30.0
    } else {
        (h * h.cos() - h.sin()) / (h * h)
    }
}

/// `ln(e^a + e^b)` without overflow; `−∞` if both are `−∞`.
#[inline]
pub(crate) fn log_add_exp(a: f64, b: f64) -> f64 {
    let m = a.max(b);
    if m == f64::NEG_INFINITY {
        return m;
    }
    m + ((a - m).exp() + (b - m).exp()).ln()
}

/// Checks the three slices of a batch have one length.
#[inline]
pub(crate) fn check_lengths(x: &[f64], y: &[f64], theta: &[f64]) {
    assert!(
        x.len() == y.len() && y.len() == theta.len(),
        "sample_batch: slices differ in length (x {}, y {}, theta {})",
        x.len(),
        y.len(),
        theta.len()
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sinc_series_matches_closed_form_at_the_switch() {
        // Either side of the 1e-4 switch the two forms agree to round-off (1e-16 relative).
        for h in [9.999e-5, 1.0001e-4, -1.0001e-4] {
            let closed: f64 = f64::sin(h) / h;
            assert!((sinc(h) - closed).abs() < 1e-15, "{h}");
        }
        assert_eq!(sinc(0.0), 1.0);
        // s'(h) by central difference of sinc at h = 0.3: 1e-8 covers the O(ε²) truncation.
        let (h, e) = (0.3, 1e-5);
        let fd = (sinc(h + e) - sinc(h - e)) / (2.0 * e);
        assert!((sinc_derivative(h) - fd).abs() < 1e-8);
        // And at the 1e-3 switch the series matches the closed form to 1e-12 (cancellation in
        // the closed form costs ~1e-10 relative there).
        let h: f64 = 1.0001e-3;
        let closed = (h * h.cos() - h.sin()) / (h * h);
        assert!((sinc_derivative(h) - closed).abs() < 1e-11);
    }

    #[test]
    fn log_normal_and_log_add_exp() {
        // ln N(1; 0, 4) = −½ ln(8π) − 1/8.
        let want = -0.5 * (8.0 * std::f64::consts::PI).ln() - 0.125;
        assert!((log_normal(1.0, 4.0) - want).abs() < 1e-15);
        assert!((log_add_exp(0.0, 0.0) - 2f64.ln()).abs() < 1e-15);
        assert_eq!(
            log_add_exp(f64::NEG_INFINITY, f64::NEG_INFINITY),
            f64::NEG_INFINITY
        );
        assert_eq!(log_add_exp(-1000.0, f64::NEG_INFINITY), -1000.0);
    }
}
