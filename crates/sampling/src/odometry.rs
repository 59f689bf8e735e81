//! `OdometryModel`: the odometry motion model, `sample_motion_model_odometry`.

use crate::error::check_noise;
use crate::{DensityVariant, MotionModel, ParameterError, check_lengths, log_add_exp, log_normal};
use mcl_geometry::{DMat3, DVec3, Pose2, PoseGaussian, angle_diff, wrap_angle};
use mcl_math::Precision;
use rand_distr::{Distribution, StandardNormal};
use std::f64::consts::PI;

/// ROS amcl's default `update_min_d` (m), the nominal translation of
/// [`legacy_amcl_diff_alphas`].
pub const AMCL_UPDATE_MIN_D: f64 = 0.2;
/// ROS amcl's default `update_min_a` (rad, π/6), the nominal rotation of
/// [`legacy_amcl_diff_alphas`].
pub const AMCL_UPDATE_MIN_A: f64 = PI / 6.0;

/// How the measured odometry increment is decomposed (`probrob.md` §3.2).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OdometryRules {
    /// Below this translation (m) the bearing of the displacement is noise, and δrot1 is set to
    /// 0 (or π, see `reverse_tiny_fix`). Default 0.01 m, as amcl, nav2 and Beluga.
    pub min_trans_for_bearing: f64,
    /// PR #745 (issue #746): in the tiny-translation case, δrot1 = π when the displacement
    /// projected on the old odometry heading is negative, so a tiny reverse move goes backwards.
    /// Default `true`.
    pub reverse_tiny_fix: bool,
    /// amcl's noise fold for reverse driving: inside the variances only, each rotation is
    /// replaced by `min(|angle_diff(δ, 0)|, |angle_diff(δ, π)|)`. Default `true`.
    pub fold_reverse_noise: bool,
}

impl Default for OdometryRules {
    fn default() -> Self {
        Self {
            min_trans_for_bearing: 0.01,
            reverse_tiny_fix: true,
            fold_reverse_noise: true,
        }
    }
}

/// One odometry step, decomposed once into `(δrot1, δtrans, δrot2)` (eq. 23) plus the rotation
/// magnitudes used inside the variances (folded for reverse driving).
///
/// Built once per step from two odometry poses, so that the per-particle loop only samples.
/// There is no `dt`: the odometry model is driven by the measured increment alone.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OdometryControl {
    rot1: f64,
    trans: f64,
    rot2: f64,
    rot1_noise: f64,
    rot2_noise: f64,
}

/// `min(|angle_diff(δ, 0)|, |angle_diff(δ, π)|)` (`probrob.md` §3.2; not `min(|δ|, |π − δ|)`,
/// which does not fold negative angles).
#[inline]
fn fold(delta: f64) -> f64 {
    angle_diff(delta, 0.0)
        .abs()
        .min(angle_diff(delta, PI).abs())
}

impl OdometryControl {
    /// The increment from odometry pose `prev` to `now` with the default [`OdometryRules`].
    ///
    /// # Example
    /// ```
    /// use mcl_geometry::Pose2;
    /// use mcl_sampling::OdometryControl;
    /// let u = OdometryControl::from_poses(&Pose2::new(0.0, 0.0, 0.1)?, &Pose2::new(0.3, 0.12, 0.5)?);
    /// assert!((u.rot1() - 0.2805063771).abs() < 1e-9);
    /// assert!((u.trans() - 0.3231098884).abs() < 1e-9);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn from_poses(prev: &Pose2, now: &Pose2) -> Self {
        Self::from_poses_with(prev, now, &OdometryRules::default())
    }

    /// The increment from odometry pose `prev` to `now` under `rules`:
    ///
    /// ```text
    /// δrot1  = angle_diff(atan2(ȳ' − ȳ, x̄' − x̄), θ̄)   (θ̄: the previous ODOMETRY heading)
    ///          or, if δtrans < min_trans_for_bearing, 0 (π if reverse_tiny_fix and the move
    ///          projected on θ̄ is negative)
    /// δtrans = hypot(x̄' − x̄, ȳ' − ȳ)
    /// δrot2  = angle_diff(θ̄' − θ̄, δrot1)
    /// ```
    /// A negative `min_trans_for_bearing` acts as 0; a non-finite pose (impossible for a
    /// [`Pose2`] built with `new`) gives a non-finite control, and poses more than
    /// [`crate::MAX_CONTROL`] (1e15 m) apart a control that [`OdometryControl::from_increments`]
    /// would refuse, for which the samplers' results are not guaranteed finite.
    pub fn from_poses_with(prev: &Pose2, now: &Pose2, rules: &OdometryRules) -> Self {
        let (dx, dy) = (now.x() - prev.x(), now.y() - prev.y());
        let trans = dx.hypot(dy);
        let rot1 = if trans < rules.min_trans_for_bearing {
            let (s, c) = prev.theta().sin_cos();
            if rules.reverse_tiny_fix && c * dx + s * dy < 0.0 {
                PI
            } else {
                0.0
            }
        } else {
            angle_diff(dy.atan2(dx), prev.theta())
        };
        let rot2 = angle_diff(now.theta() - prev.theta(), rot1);
        Self::from_increments_with(rot1, trans, rot2, rules.fold_reverse_noise)
    }

    /// A control from already decomposed increments (rad, m, rad), with the reverse fold.
    ///
    /// # Errors
    /// [`ParameterError::NonFiniteControl`] for a non-finite increment,
    /// [`ParameterError::ControlTooLarge`] for one above [`crate::MAX_CONTROL`] (1e15) in
    /// magnitude.
    pub fn from_increments(rot1: f64, trans: f64, rot2: f64) -> Result<Self, ParameterError> {
        crate::error::check_control(["rot1", "trans", "rot2"], [rot1, trans, rot2])?;
        Ok(Self::from_increments_with(rot1, trans, rot2, true))
    }

    fn from_increments_with(rot1: f64, trans: f64, rot2: f64, fold_noise: bool) -> Self {
        let (rot1_noise, rot2_noise) = if fold_noise {
            (fold(rot1), fold(rot2))
        } else {
            (rot1.abs(), rot2.abs())
        };
        Self {
            rot1,
            trans,
            rot2,
            rot1_noise,
            rot2_noise,
        }
    }

    /// δrot1 (rad).
    #[inline]
    pub const fn rot1(&self) -> f64 {
        self.rot1
    }

    /// δtrans (m).
    #[inline]
    pub const fn trans(&self) -> f64 {
        self.trans
    }

    /// δrot2 (rad).
    #[inline]
    pub const fn rot2(&self) -> f64 {
        self.rot2
    }

    /// The rotation magnitudes `(|δrot1|, |δrot2|)` used in the variances: folded by
    /// `min(|angle_diff(δ, 0)|, |angle_diff(δ, π)|)` unless the fold was disabled.
    #[inline]
    pub const fn noise_rotations(&self) -> (f64, f64) {
        (self.rot1_noise, self.rot2_noise)
    }
}

/// How the odometry noise variance grows with the size of the motion.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
#[non_exhaustive]
pub enum VarianceGrowth {
    /// The book's (second printing) form: `var = α1 δrot1² + α2 δtrans²`, etc. Variance ∝ step²,
    /// so the same path split into k steps has 1/k of the variance: the spread depends on the
    /// update rate. The default, for parity with the book, amcl `diff-corrected`, nav2 and
    /// Beluga (`probrob.md` §3.1, §12 row 4).
    #[default]
    Quadratic,
    /// `var = α1 |δrot1| + α2 |δtrans|`, etc.: variance additive along the path, so one 1 m step
    /// and two 0.5 m steps give the same spread. The α then have units rad (α1), rad²/m (α2),
    /// m (α3), m²/rad (α4).
    Linear,
}

/// The odometry motion model of *Probabilistic Robotics* §5.4.
///
/// # Algorithm
/// `sample_motion_model_odometry` (Table 5.6; course notes eq. 23–25), the density
/// `motion_model_odometry` (Table 5.5) made consistent with the sampler, and the EKF
/// linearisation of §8.2 (course notes eq. 26–27).
///
/// # Formula
/// ```text
/// σ1² = α1 δrot1² + α2 δtrans²,   σt² = α3 δtrans² + α4 (δrot1² + δrot2²),
/// σ2² = α1 δrot2² + α2 δtrans²    (rotations folded for reverse driving, §3.2)
/// δ̂rot1 = δrot1 − σ1 z1,  δ̂trans = δtrans − σt z2,  δ̂rot2 = δrot2 − σ2 z3,   z ~ N(0, 1)
/// x' = x + δ̂trans cos(θ + δ̂rot1),  y' = y + δ̂trans sin(θ + δ̂rot1),
/// θ' = wrap(θ + δ̂rot1 + δ̂rot2)
/// ```
///
/// # Parameters
/// `alpha = [α1, α2, α3, α4]`, finite and ≥ 0, coefficients of **variances**: α1 rotation noise
/// from rotation (dimensionless), α2 rotation noise from translation (rad²/m²), α3 translation
/// noise from translation (dimensionless), α4 translation noise from rotation (m²/rad²); units
/// for [`VarianceGrowth::Quadratic`], the default.
///
/// # Example
/// ```
/// use mcl_geometry::Pose2;
/// use mcl_sampling::{MotionModel, OdometryControl, OdometryModel};
/// use rand::SeedableRng;
/// use rand_xoshiro::Xoshiro256PlusPlus;
///
/// let model = OdometryModel::new([1e-3, 1e-3, 1e-3, 1e-3])?;
/// let u = OdometryControl::from_poses(&Pose2::new(0.0, 0.0, 0.0)?, &Pose2::new(0.5, 0.0, 0.1)?);
/// let (mut x, mut y, mut theta) = (vec![0.0; 100], vec![0.0; 100], vec![0.0; 100]);
/// let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
/// model.sample_batch(&u, &mut x, &mut y, &mut theta, &mut rng);
/// assert!(x.iter().all(|&xi| (xi - 0.5).abs() < 0.2));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
///
/// # Notes
/// * The decomposition (with the 1 cm / PR #745 tiny-translation rule and the reverse fold) is
///   done once per step by [`OdometryControl::from_poses`], on the **measured** increment only.
/// * Noise is subtracted, as in amcl; for a zero-mean symmetric noise that is the same
///   distribution as adding it.
/// * [`MotionModel::log_density`] (`PoseSpace`) uses the sampler's measured variances, sums
///   the forward pre-image `(δ̂rot1, δ̂trans, δ̂rot2)` and the backward one
///   `(δ̂rot1 + π, −δ̂trans, δ̂rot2 − π)`, and divides by `δ̂trans`, floored at 1e-12 m
///   (`probrob.md` §4). The book's δ̂trans ≥ 0 inverse alone misses the samples whose drawn
///   translation is negative.
/// * A zero variance (zero motion, all α = 0, or σ1 of an in-place rotation) makes the
///   pose-space distribution singular; densities floor variances at
///   [`DENSITY_VARIANCE_FLOOR`](crate::DENSITY_VARIANCE_FLOOR).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OdometryModel {
    alpha: [f64; 4],
    growth: VarianceGrowth,
    precision: Precision,
}

impl OdometryModel {
    /// A model with `[α1, α2, α3, α4]` and the book's [`VarianceGrowth::Quadratic`].
    ///
    /// # Errors
    /// [`ParameterError::InvalidNoise`] naming the first α that is negative, non-finite or above
    /// [`crate::MAX_NOISE`] (1e30).
    pub fn new(alpha: [f64; 4]) -> Result<Self, ParameterError> {
        Self::with_growth(alpha, VarianceGrowth::Quadratic)
    }

    /// The same model with its batch sampler ([`MotionModel::sample_batch`], the filter's
    /// predict) in `precision` ([`Precision::Double`] by default). The scalar methods
    /// (`sample`, `log_density`, `propagate`) always run in `f64`.
    ///
    /// With [`Precision::Single`] the three standard normals come from
    /// `mcl_math::LaneRng::normal_block_f32` (single-precision Box–Muller, 64 normals from 32
    /// words instead of 32 from 24), the noisy increments `δ̂ = δ − σ z` and the heading's
    /// `sin_cos(θ + δ̂rot1)` are computed in `f32` (the heading reduced to [−π, π] in `f64`
    /// and rounded), and the pose update `x += δ̂trans cos`, `y += δ̂trans sin`,
    /// `θ = wrap(θ + δ̂rot1 + δ̂rot2)` in `f64`, so the heading keeps its `f64` precision from
    /// step to step. What changes: the noise samples are `f32` numbers (a relative rounding
    /// of 6e-8, irrelevant beside the noise itself; the tails of the normals are those of
    /// `mcl_math::box_muller_f32`), and each displacement's direction carries an absolute error
    /// of a few 1e-7 rad (a 10 cm step moves by a few 1e-8 m). The statistical tests of the
    /// batch sampler run in both precisions (`tests/odometry_stats.rs`). About 2× faster on
    /// the sampler (docs/performance.md); the same bits at every thread count and every vector
    /// level.
    pub fn with_precision(mut self, precision: Precision) -> Self {
        self.precision = precision;
        self
    }

    /// The precision of the batch sampler ([`OdometryModel::with_precision`]).
    pub fn precision(&self) -> Precision {
        self.precision
    }

    /// A model with `[α1, α2, α3, α4]` and the chosen variance growth law.
    ///
    /// # Errors
    /// [`ParameterError::InvalidNoise`] naming the first α that is negative, non-finite or above
    /// [`crate::MAX_NOISE`] (1e30).
    pub fn with_growth(alpha: [f64; 4], growth: VarianceGrowth) -> Result<Self, ParameterError> {
        let alpha = check_noise(["alpha1", "alpha2", "alpha3", "alpha4"], alpha)?;
        Ok(Self {
            alpha,
            growth,
            precision: Precision::Double,
        })
    }

    /// The coefficients `[α1, α2, α3, α4]`.
    #[inline]
    pub const fn alpha(&self) -> [f64; 4] {
        self.alpha
    }

    /// The variance growth law.
    #[inline]
    pub const fn growth(&self) -> VarianceGrowth {
        self.growth
    }

    /// The sampler's variances `(σ1², σt², σ2²)` of (δrot1, δtrans, δrot2) for a control, in
    /// rad², m², rad².
    #[inline]
    pub fn variances(&self, control: &OdometryControl) -> [f64; 3] {
        self.variances_of(control.rot1_noise, control.trans.abs(), control.rot2_noise)
    }

    #[inline]
    fn variances_of(&self, r1: f64, t: f64, r2: f64) -> [f64; 3] {
        let [a1, a2, a3, a4] = self.alpha;
        let (r1, t, r2) = match self.growth {
            VarianceGrowth::Quadratic => (r1 * r1, t * t, r2 * r2),
            VarianceGrowth::Linear => (r1.abs(), t.abs(), r2.abs()),
        };
        [a1 * r1 + a2 * t, a3 * t + a4 * (r1 + r2), a1 * r2 + a2 * t]
    }

    /// The forward-pre-image increments `(δ̂rot1, δ̂trans, δ̂rot2)` with δ̂trans ≥ 0 that take
    /// `from` to `to` (no tiny-translation rule: this is a hypothesis, not a measurement).
    pub fn increments(from: &Pose2, to: &Pose2) -> [f64; 3] {
        let (dx, dy) = (to.x() - from.x(), to.y() - from.y());
        let rot1 = angle_diff(dy.atan2(dx), from.theta());
        let trans = dx.hypot(dy);
        let rot2 = angle_diff(to.theta() - from.theta(), rot1);
        [rot1, trans, rot2]
    }

    /// `log p(to | from, control)` in the chosen variant (`probrob.md` §4).
    ///
    /// * [`DensityVariant::PoseSpace`]: measured variances with the fold, both pre-images,
    ///   divided by δ̂trans (floored at 1e-12 m). Integrates to 1 over pose space.
    /// * [`DensityVariant::NoiseSpace`]: measured variances, forward pre-image only, no
    ///   Jacobian.
    /// * [`DensityVariant::BookLiteral`]: Table 5.5 as printed: variances from the
    ///   *hypothesised* increments (quadratic, no fold), forward pre-image only, no Jacobian.
    pub fn log_density_variant(
        &self,
        variant: DensityVariant,
        from: &Pose2,
        control: &OdometryControl,
        to: &Pose2,
    ) -> f64 {
        let [r1, t, r2] = Self::increments(from, to);
        let f = |r1: f64, t: f64, r2: f64, var: [f64; 3]| {
            log_normal(angle_diff(control.rot1, r1), var[0])
                + log_normal(control.trans - t, var[1])
                + log_normal(angle_diff(control.rot2, r2), var[2])
        };
        match variant {
            DensityVariant::PoseSpace => {
                let var = self.variances(control);
                let fwd = f(r1, t, r2, var);
                let bwd = f(r1 + PI, -t, r2 - PI, var);
                log_add_exp(fwd, bwd) - t.max(1e-12).ln()
            }
            DensityVariant::NoiseSpace => f(r1, t, r2, self.variances(control)),
            DensityVariant::BookLiteral => {
                let [a1, a2, a3, a4] = self.alpha;
                let var = [
                    a1 * r1 * r1 + a2 * t * t,
                    a3 * t * t + a4 * (r1 * r1 + r2 * r2),
                    a1 * r2 * r2 + a2 * t * t,
                ];
                f(r1, t, r2, var)
            }
        }
    }

    /// `(G, V, M)` of `probrob.md` §8.2 at the prior mean (course notes eq. 26–27): `V`'s
    /// columns are `∂/∂δrot1, ∂/∂δtrans, ∂/∂δrot2`, `M` the diagonal of the sampler's
    /// variances (folded rotations).
    pub fn jacobians(&self, mean: &Pose2, control: &OdometryControl) -> (DMat3, DMat3, DMat3) {
        let (s, c) = (mean.theta() + control.rot1).sin_cos();
        let t = control.trans;
        let g = DMat3::from_cols(DVec3::X, DVec3::Y, DVec3::new(-t * s, t * c, 1.0));
        let v = DMat3::from_cols(
            DVec3::new(-t * s, t * c, 1.0),
            DVec3::new(c, s, 0.0),
            DVec3::new(0.0, 0.0, 1.0),
        );
        let m = DMat3::from_diagonal(DVec3::from_array(self.variances(control)));
        (g, v, m)
    }
}

/// The sampler's deterministic map, shared by `sample` and `sample_batch`.
#[inline(always)]
fn step(x: f64, y: f64, theta: f64, r1: f64, t: f64, r2: f64) -> (f64, f64, f64) {
    let (s, c) = (theta + r1).sin_cos();
    (x + t * c, y + t * s, wrap_angle(theta + r1 + r2))
}

/// One noisy step: standard normals in the order rot1, trans, rot2.
#[inline(always)]
fn draw<R: rand::Rng + ?Sized>(
    x: f64,
    y: f64,
    theta: f64,
    u: &OdometryControl,
    sigma: [f64; 3],
    rng: &mut R,
) -> (f64, f64, f64) {
    let z1: f64 = StandardNormal.sample(rng);
    let z2: f64 = StandardNormal.sample(rng);
    let z3: f64 = StandardNormal.sample(rng);
    step(
        x,
        y,
        theta,
        u.rot1 - sigma[0] * z1,
        u.trans - sigma[1] * z2,
        u.rot2 - sigma[2] * z3,
    )
}

impl MotionModel for OdometryModel {
    type Control = OdometryControl;

    fn sample<R: rand::Rng + ?Sized>(
        &self,
        pose: &Pose2,
        control: &OdometryControl,
        rng: &mut R,
    ) -> Pose2 {
        let sigma = self.variances(control).map(f64::sqrt);
        let (x, y, t) = draw(pose.x(), pose.y(), pose.theta(), control, sigma, rng);
        Pose2::new_unchecked(x, y, t)
    }

    fn sample_batch<R: rand::Rng + ?Sized>(
        &self,
        control: &OdometryControl,
        x: &mut [f64],
        y: &mut [f64],
        theta: &mut [f64],
        rng: &mut R,
    ) {
        check_lengths(x, y, theta);
        let sigma = self.variances(control).map(f64::sqrt);
        let c = [control.rot1, control.trans, control.rot2];
        match self.precision {
            Precision::Single => crate::kernel::odometry_batch_single(c, sigma, x, y, theta, rng),
            _ => crate::kernel::odometry_batch(c, sigma, x, y, theta, rng),
        }
    }

    fn log_density(&self, from: &Pose2, control: &OdometryControl, to: &Pose2) -> f64 {
        self.log_density_variant(DensityVariant::PoseSpace, from, control, to)
    }

    fn propagate(&self, prior: &PoseGaussian, control: &OdometryControl) -> PoseGaussian {
        let (g, v, m) = self.jacobians(&prior.mean, control);
        let (x, y, t) = step(
            prior.mean.x(),
            prior.mean.y(),
            prior.mean.theta(),
            control.rot1,
            control.trans,
            control.rot2,
        );
        prior.propagate(Pose2::new_unchecked(x, y, t), &g, &(v * m * v.transpose()))
    }
}

/// Converts ROS1 amcl `diff` (uncorrected) alphas to this crate's variance coefficients.
///
/// amcl's old `diff` model passed `α δ²` as a **standard deviation**, so σ_old = α·d², while
/// here σ = sqrt(α')·d. Matching one noise term at a nominal step gives `α'_k = α_k² · d_k²`,
/// where `d_k` is the nominal size of the increment that α_k multiplies: `d_rot` for α1 and α4
/// (they multiply δrot²), `d_trans` for α2 and α3 (they multiply δtrans²) (`probrob.md` §3.2).
/// Pass [`AMCL_UPDATE_MIN_D`] and [`AMCL_UPDATE_MIN_A`] for amcl's defaults.
///
/// **Approximate**: exact only for a single noise term at exactly the nominal step; the old
/// model's σ is quadratic in the step and its terms add as standard deviations, so no mapping
/// is exact in general.
///
/// # Example
/// ```
/// use mcl_sampling::{legacy_amcl_diff_alphas, AMCL_UPDATE_MIN_A, AMCL_UPDATE_MIN_D};
/// let a = legacy_amcl_diff_alphas([0.2; 4], AMCL_UPDATE_MIN_D, AMCL_UPDATE_MIN_A);
/// assert!((a[1] - 0.0016).abs() < 1e-15);
/// ```
pub fn legacy_amcl_diff_alphas(alpha: [f64; 4], d_trans: f64, d_rot: f64) -> [f64; 4] {
    let d = [d_rot, d_trans, d_trans, d_rot];
    std::array::from_fn(|k| alpha[k] * alpha[k] * d[k] * d[k])
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_xoshiro::Xoshiro256PlusPlus;

    fn pose(x: f64, y: f64, t: f64) -> Pose2 {
        Pose2::new(x, y, t).unwrap()
    }

    #[test]
    fn rejects_bad_alphas() {
        let e = OdometryModel::new([0.0, 0.0, 0.0, -1.0]).unwrap_err();
        assert_eq!(
            e,
            ParameterError::InvalidNoise {
                name: "alpha4",
                value: -1.0
            }
        );
        assert!(OdometryControl::from_increments(f64::NAN, 0.0, 0.0).is_err());
    }

    #[test]
    fn decomposition_golden_vector() {
        // probrob.md §3.3 test 1; 1e-9: ten printed digits.
        let u = OdometryControl::from_poses(&pose(0.0, 0.0, 0.1), &pose(0.30, 0.12, 0.5));
        assert!((u.rot1() - 0.2805063771).abs() < 1e-9);
        assert!((u.trans() - 0.3231098884).abs() < 1e-9);
        assert!((u.rot2() - 0.1194936229).abs() < 1e-9);
        let model = OdometryModel::new([0.0; 4]).unwrap();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(0);
        let p = model.sample(&pose(2.0, -1.0, 2.9), &u, &mut rng);
        // The heading wrapped: 2.9 + 0.4 − 2π.
        assert!(
            p.abs_diff_eq(&pose(1.6771347198, -1.0125702358, -2.9831853072), 1e-9),
            "{p}"
        );
        // The batch kernel (its own sin_cos, ≤ 1 ulp) agrees to 1e-15.
        let (mut x, mut y, mut t) = ([2.0], [-1.0], [2.9]);
        model.sample_batch(&u, &mut x, &mut y, &mut t, &mut rng);
        assert!(pose(x[0], y[0], t[0]).abs_diff_eq(&p, 1e-15));
    }

    #[test]
    fn backward_fold_worked_example() {
        // probrob.md §3.2: o0 = (0, 0, 0.1), o1 = (−0.30, −0.02, 0.1).
        let u = OdometryControl::from_poses(&pose(0.0, 0.0, 0.1), &pose(-0.30, -0.02, 0.1));
        assert!((u.rot1() - 3.10816).abs() < 1e-5 && (u.rot2() + 3.10816).abs() < 1e-5);
        assert!((u.trans() - 0.300666).abs() < 1e-6);
        let (f1, f2) = u.noise_rotations();
        assert!((f1 - 0.033432).abs() < 1e-6 && (f2 - 0.033432).abs() < 1e-6);
        // α = 1e-3: rotation std 0.0096 folded vs 0.0987 unfolded (5e-5: 3-4 printed digits).
        let model = OdometryModel::new([1e-3; 4]).unwrap();
        let s1 = model.variances(&u)[0].sqrt();
        assert!((s1 - 0.0096).abs() < 5e-5, "{s1}");
        let rules = OdometryRules {
            fold_reverse_noise: false,
            ..Default::default()
        };
        let raw = OdometryControl::from_poses_with(
            &pose(0.0, 0.0, 0.1),
            &pose(-0.30, -0.02, 0.1),
            &rules,
        );
        assert!((model.variances(&raw)[0].sqrt() - 0.0987).abs() < 5e-5);
        // The naive min(|δ|, |π − δ|) would not fold δrot2 = −3.108: the real fold does.
        assert!((fold(-3.108161) - 0.033432).abs() < 1e-6);
        // The cloud moves backwards: along heading 0.1 the mean projection is −0.30 (4σ/√N).
        let n = 20_000;
        let (mut x, mut y, mut t) = (vec![0.0; n], vec![0.0; n], vec![0.1; n]);
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(11);
        model.sample_batch(&u, &mut x, &mut y, &mut t, &mut rng);
        let proj: f64 = (0..n)
            .map(|i| x[i] * 0.1f64.cos() + y[i] * 0.1f64.sin())
            .sum::<f64>()
            / n as f64;
        assert!(proj < -0.29, "{proj}");
    }

    #[test]
    fn tiny_reverse_moves_backwards() {
        // §3.3 test 5 (issue #746): 5 mm reverse + 0.3 rad rotation.
        let u = OdometryControl::from_poses(&pose(0.0, 0.0, 0.0), &pose(-0.005, 0.0, 0.3));
        assert_eq!(u.rot1(), PI);
        let model = OdometryModel::new([0.0; 4]).unwrap();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(0);
        let p = model.sample(&pose(1.0, 1.0, 0.0), &u, &mut rng);
        // 1e-12: round-off of cos π and the wrap.
        assert!(p.abs_diff_eq(&pose(0.995, 1.0, 0.3), 1e-12), "{p}");
        // Without PR #745 (amcl's rule) the particle goes forward: the bug the fix exists for.
        let rules = OdometryRules {
            reverse_tiny_fix: false,
            ..Default::default()
        };
        let u =
            OdometryControl::from_poses_with(&pose(0.0, 0.0, 0.0), &pose(-0.005, 0.0, 0.3), &rules);
        let p = model.sample(&pose(1.0, 1.0, 0.0), &u, &mut rng);
        assert!((p.x() - 1.005).abs() < 1e-12);
    }

    #[test]
    fn linear_growth_is_update_rate_invariant() {
        // Straight 1 m in one step vs two 0.5 m steps, only α3: var(x) is α3·1 under Linear in
        // both cases; under Quadratic it is α3·1 vs 2·α3·0.25.
        let a = [0.0, 0.0, 0.01, 0.0];
        let one = OdometryControl::from_increments(0.0, 1.0, 0.0).unwrap();
        let half = OdometryControl::from_increments(0.0, 0.5, 0.0).unwrap();
        let lin = OdometryModel::with_growth(a, VarianceGrowth::Linear).unwrap();
        let quad = OdometryModel::new(a).unwrap();
        let prior = PoseGaussian::from_variances(pose(0.0, 0.0, 0.0), [0.0; 3]).unwrap();
        let var_x = |m: &OdometryModel, u: &[OdometryControl]| {
            let mut g = prior;
            for c in u {
                g = m.propagate(&g, c);
            }
            g.cov.col(0)[0]
        };
        // 1e-15: a few roundings.
        assert!((var_x(&lin, &[one]) - var_x(&lin, &[half, half])).abs() < 1e-15);
        assert!((var_x(&quad, &[one]) - 2.0 * var_x(&quad, &[half, half])).abs() < 1e-15);
        assert_eq!(VarianceGrowth::default(), VarianceGrowth::Quadratic);
    }

    #[test]
    fn legacy_alphas_match_the_spec() {
        // §3.2: α = 0.2 at the amcl defaults gives α2' = α3' = 0.0016 and α1' = α4' ≈ 0.011.
        let a = legacy_amcl_diff_alphas([0.2; 4], AMCL_UPDATE_MIN_D, AMCL_UPDATE_MIN_A);
        assert!((a[1] - 0.0016).abs() < 1e-15 && (a[2] - 0.0016).abs() < 1e-15);
        let r = 0.04 * (PI / 6.0).powi(2);
        assert!((a[0] - r).abs() < 1e-15 && (a[3] - r).abs() < 1e-15);
        assert!((a[0] - 0.011).abs() < 1e-4);
    }

    #[test]
    fn jacobians_finite_difference_at_prior_heading() {
        let model = OdometryModel::new([1e-3; 4]).unwrap();
        let u = OdometryControl::from_poses(&pose(0.0, 0.0, 0.1), &pose(0.30, 0.12, 0.5));
        let (g, v, _) = model.jacobians(&pose(2.0, -1.0, 2.9), &u);
        let e = 1e-6;
        let f = |t: f64, r1: f64, tr: f64, r2: f64| {
            let (x, y, th) = step(2.0, -1.0, t, r1, tr, r2);
            DVec3::new(x, y, th)
        };
        let (r1, tr, r2) = (u.rot1(), u.trans(), u.rot2());
        let cols = [
            (f(2.9 + e, r1, tr, r2) - f(2.9 - e, r1, tr, r2)) / (2.0 * e),
            (f(2.9, r1 + e, tr, r2) - f(2.9, r1 - e, tr, r2)) / (2.0 * e),
            (f(2.9, r1, tr + e, r2) - f(2.9, r1, tr - e, r2)) / (2.0 * e),
            (f(2.9, r1, tr, r2 + e) - f(2.9, r1, tr, r2 - e)) / (2.0 * e),
        ];
        // 1e-6 (§8.3): central-difference truncation and cancellation at h = 1e-6. The θ' wrap
        // is not crossed: θ' = −2.98 is far from ±π.
        assert!((g.col(2) - cols[0]).abs().max_element() < 1e-6);
        assert!((v.col(0) - cols[1]).abs().max_element() < 1e-6);
        assert!((v.col(1) - cols[2]).abs().max_element() < 1e-6);
        assert!((v.col(2) - cols[3]).abs().max_element() < 1e-6);
    }

    #[test]
    fn density_variants_by_hand() {
        let model = OdometryModel::new([0.02, 0.01, 0.03, 0.01]).unwrap();
        let u = OdometryControl::from_poses(&pose(0.0, 0.0, 0.0), &pose(0.3, 0.0, 0.0));
        let from = pose(1.0, 1.0, 0.5);
        // A hypothesis 0.31 m ahead along heading 0.5 + 0.01, final heading 0.52.
        let to = pose(1.0 + 0.31 * 0.51f64.cos(), 1.0 + 0.31 * 0.51f64.sin(), 0.52);
        let var = model.variances(&u);
        let fwd = log_normal(-0.01, var[0]) + log_normal(-0.01, var[1]) + log_normal(-0.01, var[2]);
        let ns = model.log_density_variant(DensityVariant::NoiseSpace, &from, &u, &to);
        // 1e-9: the hypothesis increments are recovered to ~1e-15, the log density is smooth.
        assert!((ns - fwd).abs() < 1e-9);
        // The backward pre-image is ~exp(−0.6²/(2σt²)) smaller: negligible here.
        let ps = model.log_density(&from, &u, &to);
        assert!((ps - (fwd - 0.31f64.ln())).abs() < 1e-9);
        // BookLiteral: variances from the hypothesis (0.01, 0.31, 0.01).
        let bv = [
            0.02 * 1e-4 + 0.01 * 0.0961,
            0.03 * 0.0961 + 0.01 * 2e-4,
            0.02 * 1e-4 + 0.01 * 0.0961,
        ];
        let want = log_normal(-0.01, bv[0]) + log_normal(-0.01, bv[1]) + log_normal(-0.01, bv[2]);
        let bl = model.log_density_variant(DensityVariant::BookLiteral, &from, &u, &to);
        assert!((bl - want).abs() < 1e-9);
    }
}
