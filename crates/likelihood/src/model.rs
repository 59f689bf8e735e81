//! `LandmarkModel`: the range-bearing(-signature) measurement model — prediction, log-likelihood
//! with known or unknown correspondence, the robust outlier mixture, and the samplers.

use crate::MeasurementModel;
use crate::map::{Landmark, LandmarkId, LandmarkMap};
use crate::measurement::{
    Detection, RangeBearing, RangeMeasure, delta, measurement_jacobian, predict,
};
use crate::noise::{RangeBearingNoise, SIGMA_MAX, SamplePoseError, check_sigma};
use crate::sensor::{ModelError, SensorSpec};
use mcl_geometry::{DMat3, DVec2, Pose2, angle_diff};
use mcl_math::Precision;
use rand::{Rng, RngExt};
use rand_distr::{Distribution, Poisson, StandardNormal};
use statrs::distribution::{ChiSquared, ContinuousCDF};
use std::f64::consts::TAU;
use std::fmt;

/// ln √(2π).
const LN_SQRT_2PI: f64 = 0.918_938_533_204_672_8;

/// The landmark measurement model of Probabilistic Robotics (course notes eq. 30–32).
///
/// # Algorithm
/// `landmark_model_known_correspondence` (Table 6.4, `probrob.md` §7.1) in log space; maximum-
/// likelihood association for unknown correspondence (§7.3); an optional robust mixture with a
/// uniform outlier density; `sample_landmark_model_known_correspondence` (Table 6.5, §7.2) for
/// sensor resetting.
///
/// # Formula
/// ```text
/// world_from_sensor = world_from_robot ∘ robot_from_sensor,   (x, y, θ) = world_from_sensor
/// r̂ = √((m_x − x)² + (m_y − y)²),   φ̂ = angle_diff(atan2(m_y − y, m_x − x), θ)
/// ln q = ln N(r − r̂; σ_r²) + ln N(angle_diff(φ, φ̂); σ_φ²) [+ ln N(s − s_j; σ_s²)]
/// depth ranges (RangeMeasure::Depth): r − r̂ becomes d − d̂,  d̂ = r̂ cos φ̂ = (m − t)·(cos θ, sin θ)
/// ln N(e; σ²) = −ln(σ √(2π)) − e² / (2σ²)
/// robust:  ln q' = ln((1 − z_rand)·q_rφ + z_rand / (max_range · fov)) [+ ln N(s − s_j; σ_s²)]
/// a frame: ln p(z | x, m) = Σ_i ln q_i
///   with a common bearing error τ: + τ² S₁² / (2σ_φ²(σ_φ² + kτ²)) − ½ ln(1 + kτ²/σ_φ²),
///   S₁ the sum of the k known detections' bearing residuals (see `with_common_bearing`)
/// ```
///
/// # Parameters
/// * `sigma_range` σ_r (m), `sigma_bearing` σ_φ (rad), `sigma_signature` σ_s (unitless):
///   **standard deviations**, finite and > 0. (The book writes the variances σ²; we take σ.)
/// * `sensor`: [`SensorSpec`] (default unbounded); its uniform density is the outlier density.
/// * `z_rand` ∈ [0, 1): the robust option's outlier weight (off by default).
/// * `gate_probability` ∈ (0, 1), default 0.99: association gate, a χ² quantile with 2 degrees
///   of freedom (3 with the signature term).
/// * `robot_from_sensor`: the sensor's mounting pose on the robot, default identity.
/// * `range_measure`: what the range measures, [`RangeMeasure::Distance`] (default) or
///   [`RangeMeasure::Depth`] (the depth along the sensor's axis; σ_r is then the depth noise).
/// * `common_bearing` τ ≥ 0 (rad), default 0: a bearing error shared by a frame's detections
///   ([`LandmarkModel::with_common_bearing`]); σ_φ is then the independent part.
/// * `precision`: [`Precision::Double`] (default) or [`Precision::Single`], the precision of
///   the batch path's pair loop ([`LandmarkModel::with_precision`]).
///
/// # Example
/// ```
/// use mcl_likelihood::{Detection, Landmark, LandmarkMap, LandmarkModel, MeasurementModel, RangeBearing};
/// use mcl_geometry::Pose2;
/// let map = LandmarkMap::new(vec![Landmark::new(6, 3.0, 4.0)])?;
/// let model = LandmarkModel::new(0.1, 0.05)?;
/// let world_from_robot = Pose2::new(0.0, 0.0, 0.0)?;
/// let frame = [Detection::known(6, RangeBearing::new(5.0, (4.0f64).atan2(3.0)))];
/// let ll = model.log_likelihood(&world_from_robot, &frame, &map)?;
/// // Zero residual: ln q = −ln(2π σ_r σ_φ).
/// assert!((ll + (2.0 * std::f64::consts::PI * 0.1 * 0.05).ln()).abs() < 1e-12);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
///
/// # Notes
/// * r̂ = 0 (sensor on the landmark): the bearing is undefined, so its term is the uniform
///   density 1/(2π) (`probrob.md` §7.1).
/// * The density is the Gaussian on ℝ × ℝ of the residuals; it is not renormalised for r ≥ 0
///   or for the wrap of φ. The missing mass is Φ(−r̂/σ_r) + 2Φ(−π/σ_φ), negligible when
///   r̂ ≫ σ_r and σ_φ ≪ π.
/// * The signature factor, when both the detection and the landmark carry a signature and
///   σ_s is set, does not depend on the pose. It is kept outside the robust mixture: it
///   multiplies every particle alike and cannot make a wrong detection hurt one more than
///   another.
/// * Unknown correspondence (`Detection::id == None`): per particle, the landmark k that
///   maximises `q(f | c = k)` among those inside the Mahalanobis gate
///   `d² = (e_r/σ_r)² + (e_φ/σ_φ)² [+ (e_s/σ_s)²] ≤ χ²_dof(gate_probability)`. When the
///   detection carries a signature and σ_s is set, only landmarks with a signature are
///   candidates (dof 3); otherwise dof 2. If no landmark passes the gate, the detection scores
///   the outlier floor: the Gaussian value at the gate's edge, `−ln(2π σ_r σ_φ) − gate/2`
///   (× the signature normaliser for dof 3), so the score is continuous in the pose and a
///   clutter detection never favours a particle by being unmatched. With the robust option,
///   the floor is `ln(z_rand / (max_range·fov))` instead (the mixture with no inlier).
///   Mutual exclusion (two features associated with one landmark) is **not** enforced, as in
///   the book's per-feature ML.
#[derive(Clone, Debug, PartialEq)]
pub struct LandmarkModel {
    noise: RangeBearingNoise,
    sensor: SensorSpec,
    robot_from_sensor: Pose2,
    z_rand: Option<f64>,
    gate_probability: f64,
    range_measure: RangeMeasure,
    /// τ (rad) of the bearing error common to a frame's known detections; 0 = off.
    common_bearing: f64,
    /// The precision of the batch path's pair loop.
    precision: Precision,
    /// With τ > 0: this model with σ_φ replaced by the marginal √(σ_φ² + τ²) and τ = 0, which
    /// scores and samples a detection on its own.
    alone: Option<Box<LandmarkModel>>,
    pub(crate) k: Derived,
}

/// Constants derived from the parameters, recomputed by every setter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Derived {
    /// 1 / (2σ_r²), 1 / (2σ_φ²).
    pub(crate) k_range: f64,
    pub(crate) k_bearing: f64,
    /// −ln(2π σ_r σ_φ): the (r, φ) normaliser.
    pub(crate) log_norm_rb: f64,
    /// ln(1/(2π)) − (−ln(σ_φ √(2π))): the bearing term replaced by the uniform one at r̂ = 0.
    pub(crate) bearing_undefined: f64,
    /// 1 / (2σ_s²) and −ln(σ_s √(2π)), if σ_s is set.
    pub(crate) k_signature: Option<(f64, f64)>,
    /// χ² gates with 2 and 3 degrees of freedom.
    pub(crate) gate2: f64,
    pub(crate) gate3: f64,
    /// ln(1 − z_rand) and ln(z_rand) + ln p_uniform, if robust.
    pub(crate) robust: Option<(f64, f64)>,
}

/// The constants of the common bearing error's correction
/// `G − L = τ² S₁² / (2σ²(σ² + kτ²)) − ½ ln(1 + kτ²/σ²)` (σ = σ_φ, the independent part).
///
/// Written so, the correction over- or underflows inside the accepted domain (σ in
/// [1e-150, 1e150], τ ≤ 1e150): kτ²/σ² = ∞ for σ = 1e-150 and τ = 1e150 (a −∞ frame), and
/// 2σ²(σ² + kτ²) = 0 for σ = τ = 1e-100 (0/0 = NaN). [`CommonBearing::plain`] tells where it is
/// exact, and is used there (its bits are those of every ordinary model);
/// [`CommonBearing::safe`] is the same quantity from ρ = (τ/σ)² elsewhere.
#[derive(Clone, Copy, Debug)]
pub(crate) struct CommonBearing {
    /// σ², τ².
    pub(crate) s2: f64,
    pub(crate) t2: f64,
    /// 1/(2σ²), the model's `k_bearing`.
    pub(crate) k_bearing: f64,
    /// ρ = (τ/σ)² (may be 0 or ∞: it over- or underflows where τ and σ are far apart).
    pub(crate) rho: f64,
    /// ln τ − ln σ = ½ ln ρ, finite.
    pub(crate) ln_ratio: f64,
}

impl CommonBearing {
    /// Whether the correction as written is exact (to a few ulps, or an absolute error far
    /// below any log-weight's resolution) for every particle whose count of defined bearings
    /// is at most `kmax` (its |S₁| is then at most `kmax`·π): σ² ≥ 2⁻²⁵⁶, so that a subnormal
    /// `τ²S₁²` or `kτ²/σ²` costs less than 2⁻⁵⁶⁰ in absolute terms and the denominator is
    /// normal, and nothing overflows at `kmax` (with a factor 2 of margin for the rounding).
    pub(crate) fn plain(&self, kmax: f64) -> bool {
        const LIMIT: f64 = f64::MAX / 2.0;
        let (s2, t2) = (self.s2, self.t2);
        let a = kmax * t2;
        let smax = kmax * 3.2;
        s2 >= 2f64.powi(-256)
            && a < LIMIT
            && 2.0 * s2 * (s2 + a) < LIMIT
            && a / s2 < LIMIT
            && t2 * smax * smax < LIMIT
    }

    /// The correction for k ≥ 0 defined bearings with residual sum `s1`, finite for every
    /// accepted σ and τ: with ρ = (τ/σ)² and x = kρ,
    /// `G = (1/(2σ²))·s1·(s1·ρ/(1 + x))` (ρ/(1 + x) ≤ 1/k, so no intermediate exceeds the
    /// result; clamped at f64::MAX, which a finite frame's independent terms then exceed by
    /// far) and `L = ½ ln(1 + x)`, or where x overflows `ln(τ/σ) + ½ ln k` (then
    /// 1 + x = x to far below an ulp). 0 for k = 0. `ln_1p` and `ln` are the logarithms to use
    /// (std in the scalar path, `mcl_math`'s in the batch kernel).
    #[inline(always)]
    pub(crate) fn safe(
        &self,
        s1: f64,
        k: f64,
        ln_1p: impl Fn(f64) -> f64,
        ln: impl Fn(f64) -> f64,
    ) -> f64 {
        let x = k * self.rho;
        let finite = x < f64::INFINITY;
        let (w, l) = if finite {
            (self.rho / (1.0 + x), 0.5 * ln_1p(x))
        } else {
            (1.0 / k, self.ln_ratio + 0.5 * ln(k))
        };
        let g = (self.k_bearing * (s1 * (s1 * w))).min(f64::MAX);
        if k > 0.0 { g - l } else { 0.0 }
    }
}

/// Why a frame could not be scored.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub enum LikelihoodError {
    /// A detection names a landmark id the map does not have.
    UnknownLandmark {
        /// Position of the detection in the frame.
        index: usize,
        /// The id.
        id: LandmarkId,
    },
    /// A detection has a NaN or infinite component.
    NonFiniteMeasurement {
        /// Position of the detection in the frame.
        index: usize,
        /// `"range"`, `"bearing"` or `"signature"`.
        field: &'static str,
        /// The value.
        value: f64,
    },
    /// The structure-of-arrays slices differ in length.
    LengthMismatch {
        /// Lengths of x, y, theta, log_weights.
        lengths: [usize; 4],
    },
}

impl fmt::Display for LikelihoodError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::UnknownLandmark { index, id } => {
                write!(f, "detection {index}: landmark id {id} is not in the map")
            }
            Self::NonFiniteMeasurement {
                index,
                field,
                value,
            } => write!(
                f,
                "detection {index}: {field} is {value}; it must be finite"
            ),
            Self::LengthMismatch { lengths } => write!(
                f,
                "particle slices differ in length: x {}, y {}, theta {}, log_weights {}",
                lengths[0], lengths[1], lengths[2], lengths[3]
            ),
        }
    }
}

impl std::error::Error for LikelihoodError {}

/// The result of associating one feature at one pose ([`LandmarkModel::associate`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Association {
    /// Index into [`LandmarkMap::landmarks`] of the chosen landmark; `None` if none passed the
    /// gate.
    pub landmark_index: Option<usize>,
    /// Squared Mahalanobis distance of the chosen landmark (∞ if none).
    pub mahalanobis_squared: f64,
    /// ln q of the feature: the chosen landmark's value, or the outlier floor.
    pub log_likelihood: f64,
}

impl LandmarkModel {
    /// A model with noise σ_r (m) and σ_φ (rad), both **standard deviations** > 0; unbounded
    /// sensor, no signature term, no robust mixture, gate probability 0.99, sensor at the robot
    /// origin.
    ///
    /// # Errors
    /// [`ModelError::InvalidSigma`] naming the parameter.
    pub fn new(sigma_range: f64, sigma_bearing: f64) -> Result<Self, ModelError> {
        check_sigma("sigma_range", sigma_range, false)?;
        check_sigma("sigma_bearing", sigma_bearing, false)?;
        let mut m = Self {
            noise: RangeBearingNoise::new(sigma_range, sigma_bearing)?,
            sensor: SensorSpec::UNBOUNDED,
            robot_from_sensor: Pose2::IDENTITY,
            z_rand: None,
            gate_probability: 0.99,
            range_measure: RangeMeasure::Distance,
            common_bearing: 0.0,
            precision: Precision::Double,
            alone: None,
            k: Derived {
                k_range: 0.0,
                k_bearing: 0.0,
                log_norm_rb: 0.0,
                bearing_undefined: 0.0,
                k_signature: None,
                gate2: 0.0,
                gate3: 0.0,
                robust: None,
            },
        };
        m.rebuild();
        Ok(m)
    }

    /// The same model with the signature term: σ_s, a **standard deviation** > 0.
    ///
    /// # Errors
    /// [`ModelError::InvalidSigma`] for `"sigma_signature"`.
    pub fn with_sigma_signature(mut self, sigma_signature: f64) -> Result<Self, ModelError> {
        check_sigma("sigma_signature", sigma_signature, false)?;
        self.noise = self.noise.with_sigma_signature(sigma_signature)?;
        self.rebuild();
        Ok(self.refresh_alone())
    }

    /// The same model with a sensor description.
    ///
    /// # Errors
    /// [`ModelError::UnboundedSensor`] if the robust option is on and `sensor` is unbounded.
    pub fn with_sensor(mut self, sensor: SensorSpec) -> Result<Self, ModelError> {
        if self.z_rand.is_some() && !sensor.max_range().is_finite() {
            return Err(ModelError::UnboundedSensor);
        }
        self.sensor = sensor;
        self.rebuild();
        Ok(self.refresh_alone())
    }

    /// The same model with the robust mixture `(1 − z_rand)·N + z_rand·uniform`, the uniform
    /// density being over the sensor's range × field of view. `z_rand = 0` is the plain model
    /// computed through the mixture code.
    ///
    /// # Errors
    /// [`ModelError::InvalidOutlierWeight`] unless 0 ≤ z_rand < 1;
    /// [`ModelError::UnboundedSensor`] if the sensor's max range is infinite.
    pub fn with_robust(mut self, z_rand: f64) -> Result<Self, ModelError> {
        if !(0.0..1.0).contains(&z_rand) {
            return Err(ModelError::InvalidOutlierWeight { value: z_rand });
        }
        if !self.sensor.max_range().is_finite() {
            return Err(ModelError::UnboundedSensor);
        }
        if self.common_bearing > 0.0 {
            return Err(ModelError::CommonBearingWithRobust);
        }
        self.z_rand = Some(z_rand);
        self.rebuild();
        Ok(self)
    }

    /// The same model with another association gate probability (χ² quantile).
    ///
    /// # Errors
    /// [`ModelError::InvalidGate`] unless 0 < p < 1.
    pub fn with_gate_probability(mut self, p: f64) -> Result<Self, ModelError> {
        if !(p > 0.0 && p < 1.0) {
            return Err(ModelError::InvalidGate { value: p });
        }
        self.gate_probability = p;
        self.rebuild();
        Ok(self.refresh_alone())
    }

    /// The same model with the sensor mounted at `robot_from_sensor` on the robot
    /// (`world_from_sensor = world_from_robot ∘ robot_from_sensor`).
    ///
    /// # Errors
    /// [`ModelError::NonFiniteMount`] if the pose is not finite (possible through
    /// `Pose2::new_unchecked`).
    pub fn with_robot_from_sensor(mut self, robot_from_sensor: Pose2) -> Result<Self, ModelError> {
        if !robot_from_sensor.is_finite() {
            return Err(ModelError::NonFiniteMount);
        }
        self.robot_from_sensor = robot_from_sensor;
        Ok(self.refresh_alone())
    }

    /// The same model with the range measuring `range_measure`: the distance (the default) or
    /// the depth along the sensor's optical axis. With [`RangeMeasure::Depth`] the range term
    /// is `ln N(d − d̂; σ_r²)` with `d̂ = r̂ cos φ̂`, the predicted distance times the cosine of the
    /// predicted bearing relative to the sensor's axis, and σ_r is the depth noise; the bearing
    /// and signature terms are unchanged.
    pub fn with_range_measure(mut self, range_measure: RangeMeasure) -> Self {
        self.range_measure = range_measure;
        self.refresh_alone()
    }

    /// The same model with its batch path ([`MeasurementModel::accumulate_log_likelihood`],
    /// the filter's hot loop) computing each (particle, detection) pair in `precision`
    /// ([`Precision::Double`] by default). Applies to every option (distance or depth ranges,
    /// signatures, robust mixture, common bearing error, sensor mount); detections of unknown
    /// correspondence are associated and scored by the scalar path, in `f64`.
    ///
    /// # Why there is a choice
    /// The pair loop (one landmark, one particle: predicted range and bearing, residuals, wrap,
    /// weighted squares) is bound by its vector arithmetic. In `f32` a vector register holds
    /// twice the lanes, and the square root and the division inside `atan2` are cheaper, so
    /// `Single` is 2.6–3.0× faster on that loop (`likelihood/gaussian-single` against
    /// `likelihood/gaussian` in the crate's bench; figures in `docs/performance.md`). It is an
    /// opt-in speed-for-precision trade: `Double` stays the default and keeps every golden output.
    ///
    /// # What changes with `Single`
    /// The differences `Δ = m − t` from the sensor to the landmark are taken in `f64` and rounded to
    /// `f32`, the sensor heading is wrapped to [−π, π] in `f64` and rounded to `f32` (for depth
    /// readings also its cosine and sine), the measured bearing wrapped and rounded likewise;
    /// then the predicted range or depth, `mcl_math::atan2_f32`, both residuals, the wrap of the
    /// bearing residual and the weighted squares are computed in `f32`. The pair's log-term is
    /// converted to `f64` and added to the log-weight in `f64`, as are the normaliser, the
    /// signature factor, the robust mixture and the common-bearing correction; the sums over
    /// steps are `f64` sums. Without the robust mixture and the common bearing error, the terms
    /// of a frame's known detections are summed per particle in `f32` and added once.
    ///
    /// # Error bound (per pair; tested against the scalar `f64` path in `tests/batch.rs`)
    /// With `u = 2⁻²⁴`, the exact predicted range `r̂`, residuals `e_r`, `e_φ`, measured bearing
    /// `φ` and sensor heading `θ`, the computed residuals are within `ε_r = 16u·(r̂ + |e_r|)` and
    /// `ε_φ = SINGLE_BEARING_ERROR + 8u·(|φ| + |θ| + 2π)` (3.3e-6 rad at φ = θ = 0, at most
    /// 6.3e-6 rad with |φ|, |θ| ≤ π),
    /// and the log-term within `k_r·ε_r·(2|e_r| + ε_r) + k_φ·ε_φ·(2|e_φ| + ε_φ) + 4u·(k_r·e_r² +
    /// k_φ·e_φ²)`, `k = 1/(2σ²)`; the `f32` sum of a frame's K plain Gaussian terms `q_k` adds
    /// at most `(K − 1)·u·Σ|q_k|`. For a particle 10 m from the landmark with σ_r = 0.1 m,
    /// σ_φ = 0.05 rad and one-σ residuals that is about 1e-4 in the log-weight (a weight ratio of
    /// 1 ± 1e-4), far below the Monte Carlo error of any particle set (`|φ|` and `|θ|` in the
    /// bound may be taken as their wrapped values). Limits: the sensor heading must be below 2⁵¹
    /// rad in magnitude (the `f64` wrap's rounding trick); a sensor closer to a landmark than about 1e-22 m predicts `r̂ = 0` (the bearing
    /// counts as undefined only where `Δ` is zero in `f32`, below 1e-45 m); one farther than
    /// about 1.8e19 m predicts `r̂ = ∞`.
    ///
    /// The scalar methods ([`MeasurementModel::log_likelihood`] and the others) always run
    /// in `f64`: they are the reference the batch is tested against. `Single` gives the same bits
    /// at every thread count and every vector level, like `Double` (tested).
    pub fn with_precision(mut self, precision: Precision) -> Self {
        self.precision = precision;
        self.refresh_alone()
    }

    /// The same model with a bearing error common to the detections of one frame: within a
    /// frame, the bearing residual of known detection i is `e_i = c + n_i` with one
    /// `c ~ N(0, τ²)` for the frame and independent `n_i ~ N(0, σ_φ²)`; σ_φ
    /// ([`LandmarkModel::sigma_bearing`]) is then the independent part. `τ = 0` turns it off
    /// (the default: independent bearings).
    ///
    /// # Formula
    /// The frame's joint density marginalises `c` in closed form. With the k known detections
    /// whose bearing is defined (r̂ > 0), `S₁ = Σ e_i`:
    /// ```text
    /// ln p(frame) = Σ_i ln q_i(σ_φ) − ½ ln(1 + k τ²/σ_φ²) + τ² S₁² / (2 σ_φ² (σ_φ² + k τ²))
    /// ```
    /// i.e. the independent terms plus a correction; for k = 1 it is the Gaussian with the
    /// marginal variance σ_φ² + τ². The range (and signature) terms stay independent.
    ///
    /// # Notes
    /// * A frame's detections of **unknown** correspondence are associated and scored on their
    ///   own, with the marginal bearing noise √(σ_φ² + τ²); their share of `c` is not
    ///   modelled (it would need the association of every detection jointly).
    /// * So are single detections: [`LandmarkModel::log_likelihood_known`],
    ///   [`LandmarkModel::log_likelihood_detection`], [`LandmarkModel::associate`],
    ///   [`LandmarkModel::sample`] and [`LandmarkModel::sample_pose_from`] use the marginal
    ///   noise; [`LandmarkModel::sample_frame`] draws one `c` per frame.
    /// * `c` is drawn afresh for every frame: an offset that persists across frames is treated
    ///   as independent between them.
    ///
    /// # Errors
    /// [`ModelError::InvalidSigma`] (`"common_bearing"`) unless 0 ≤ τ ≤ [`crate::SIGMA_MAX`]
    /// (1e150 rad, the bound of every σ: beyond it τ² overflows, and such an angle means
    /// nothing); [`ModelError::CommonBearingWithRobust`] if the robust mixture is on and τ > 0.
    pub fn with_common_bearing(mut self, tau: f64) -> Result<Self, ModelError> {
        // NaN fails the comparisons too.
        if !(0.0..=SIGMA_MAX).contains(&tau) {
            return Err(ModelError::InvalidSigma {
                name: "common_bearing",
                value: tau,
            });
        }
        if tau > 0.0 && self.z_rand.is_some() {
            return Err(ModelError::CommonBearingWithRobust);
        }
        self.common_bearing = tau;
        Ok(self.refresh_alone())
    }

    /// Rebuilds [`LandmarkModel::alone`] from the current parameters (every setter ends here).
    fn refresh_alone(mut self) -> Self {
        self.alone = None;
        if self.common_bearing > 0.0 {
            let (sb, tau) = (self.noise.sigma_bearing(), self.common_bearing);
            let mut alone = self.clone();
            alone.common_bearing = 0.0;
            alone.noise = RangeBearingNoise::new(self.noise.sigma_range(), sb.hypot(tau))
                .expect("σ_r > 0 and √(σ_φ² + τ²) > 0 were checked");
            if let Some(ss) = self.noise.sigma_signature() {
                alone.noise = alone
                    .noise
                    .with_sigma_signature(ss)
                    .expect("σ_s was checked");
            }
            alone.rebuild();
            self.alone = Some(Box::new(alone));
        }
        self
    }

    /// The model that scores and samples one detection on its own: `self`, or with a common
    /// bearing error the marginal model (see [`LandmarkModel::with_common_bearing`]).
    #[inline]
    pub(crate) fn alone(&self) -> &LandmarkModel {
        self.alone.as_deref().unwrap_or(self)
    }

    /// The common bearing error's correction to the sum of a frame's independent terms, for k
    /// known detections with bearing residual sum `s1`:
    /// `τ² s1² / (2σ²(σ² + kτ²)) − ½ ln(1 + kτ²/σ²)` (0 for k = 0 or τ = 0). The scalar
    /// reference of the batch kernel's correction. That expression as written where it is
    /// exact ([`CommonBearing::plain`]), else [`CommonBearing::safe`].
    pub(crate) fn common_correction(&self, s1: f64, k: f64) -> f64 {
        let c = self.common_constants();
        if c.plain(k) {
            c.t2 * s1 * s1 / (2.0 * c.s2 * (c.s2 + k * c.t2)) - 0.5 * (k * c.t2 / c.s2).ln_1p()
        } else {
            c.safe(s1, k, f64::ln_1p, f64::ln)
        }
    }

    /// The common bearing error's constants (see [`CommonBearing`]).
    pub(crate) fn common_constants(&self) -> CommonBearing {
        let (sb, tau) = (self.noise.sigma_bearing(), self.common_bearing);
        let q = tau / sb;
        CommonBearing {
            s2: sb.powi(2),
            t2: tau.powi(2),
            k_bearing: self.k.k_bearing,
            rho: q * q,
            ln_ratio: tau.ln() - sb.ln(),
        }
    }

    fn rebuild(&mut self) {
        let (sr, sb) = (self.noise.sigma_range(), self.noise.sigma_bearing());
        let log_norm_b = -(sb.ln() + LN_SQRT_2PI);
        let gate3 = ChiSquared::new(3.0)
            .map(|c| c.inverse_cdf(self.gate_probability))
            .unwrap_or(f64::INFINITY);
        self.k = Derived {
            k_range: 0.5 / (sr * sr),
            k_bearing: 0.5 / (sb * sb),
            log_norm_rb: -(sr.ln() + LN_SQRT_2PI) + log_norm_b,
            bearing_undefined: -TAU.ln() - log_norm_b,
            k_signature: self
                .noise
                .sigma_signature()
                .map(|ss| (0.5 / (ss * ss), -(ss.ln() + LN_SQRT_2PI))),
            // χ²₂ has the closed-form quantile −2 ln(1 − p).
            gate2: -2.0 * (-self.gate_probability).ln_1p(),
            gate3,
            robust: self
                .z_rand
                .map(|z| ((-z).ln_1p(), z.ln() + self.sensor.log_uniform_density())),
        };
    }

    /// σ_r, metres (a standard deviation).
    pub fn sigma_range(&self) -> f64 {
        self.noise.sigma_range()
    }

    /// σ_φ, radians (a standard deviation).
    pub fn sigma_bearing(&self) -> f64 {
        self.noise.sigma_bearing()
    }

    /// σ_s (a standard deviation), if the signature term is on.
    pub fn sigma_signature(&self) -> Option<f64> {
        self.noise.sigma_signature()
    }

    /// The noise, for the samplers.
    pub fn noise(&self) -> &RangeBearingNoise {
        &self.noise
    }

    /// The sensor description.
    pub fn sensor(&self) -> &SensorSpec {
        &self.sensor
    }

    /// The robust option's outlier weight, if on.
    pub fn z_rand(&self) -> Option<f64> {
        self.z_rand
    }

    /// The association gate probability.
    pub fn gate_probability(&self) -> f64 {
        self.gate_probability
    }

    /// The sensor's mounting pose on the robot.
    pub fn robot_from_sensor(&self) -> &Pose2 {
        &self.robot_from_sensor
    }

    /// What the range measures.
    pub fn range_measure(&self) -> RangeMeasure {
        self.range_measure
    }

    /// τ (rad), the standard deviation of the bearing error common to a frame's detections;
    /// 0 when off (see [`LandmarkModel::with_common_bearing`]).
    pub fn common_bearing(&self) -> f64 {
        self.common_bearing
    }

    /// The precision of the batch path's pair loop ([`LandmarkModel::with_precision`]).
    pub fn precision(&self) -> Precision {
        self.precision
    }

    /// `world_from_robot ∘ robot_from_sensor`.
    #[inline]
    pub fn world_from_sensor(&self, world_from_robot: &Pose2) -> Pose2 {
        world_from_robot.compose(&self.robot_from_sensor)
    }

    /// h (eq. 30): the noise-free feature of `landmark` seen from `world_from_robot` (through
    /// the sensor mount), the bearing wrapped to (−π, π], the signature copied.
    pub fn predict(&self, world_from_robot: &Pose2, landmark: &Landmark) -> RangeBearing {
        let (range, bearing) = predict(
            &self.world_from_sensor(world_from_robot),
            landmark.landmark_in_world,
        );
        RangeBearing {
            range,
            bearing,
            signature: landmark.signature,
        }
    }

    /// The Jacobian H of h with respect to the robot pose (see [`measurement_jacobian`]);
    /// `None` when the sensor is on the landmark.
    pub fn jacobian(&self, world_from_robot: &Pose2, landmark: &Landmark) -> Option<DMat3> {
        measurement_jacobian(
            world_from_robot,
            &self.robot_from_sensor,
            landmark.landmark_in_world,
        )
    }

    /// The signature factor's ln, if it applies (both sides carry a signature and σ_s is set).
    #[inline]
    fn signature_term(&self, measured: Option<f64>, landmark: Option<f64>) -> Option<(f64, f64)> {
        match (self.k.k_signature, measured, landmark) {
            (Some((k, norm)), Some(s), Some(sj)) => {
                let e = s - sj;
                Some((norm - k * e * e, 2.0 * k * e * e))
            }
            _ => None,
        }
    }

    /// The Gaussian (r, φ) term and its squared Mahalanobis distance, from a sensor pose
    /// given as numbers (the scalar reference for the batch kernel).
    #[inline]
    pub(crate) fn gaussian_rb(
        &self,
        sx: f64,
        sy: f64,
        stheta: f64,
        landmark_in_world: DVec2,
        m: &RangeBearing,
    ) -> (f64, f64) {
        let (dx, dy, r_hat, scale) = delta(landmark_in_world, sx, sy);
        let er = match self.range_measure {
            RangeMeasure::Distance => m.range - r_hat,
            // d̂ = r̂ cos(atan2(dy, dx) − θ) = dx cos θ + dy sin θ.
            RangeMeasure::Depth => {
                let (s, c) = stheta.sin_cos();
                m.range - scale * (dx * c + dy * s)
            }
        };
        let mut d2k = self.k.k_range * er * er;
        let mut ll = self.k.log_norm_rb;
        if r_hat > 0.0 {
            let phi_hat = angle_diff(dy.atan2(dx), stheta);
            let eb = angle_diff(m.bearing, phi_hat);
            d2k += self.k.k_bearing * eb * eb;
        } else {
            ll += self.k.bearing_undefined;
        }
        (ll - d2k, 2.0 * d2k)
    }

    /// The robust mixture applied to a Gaussian (r, φ) log-term `g`, if the option is on.
    #[inline]
    pub(crate) fn mix(&self, g: f64) -> f64 {
        match self.k.robust {
            Some((ln_in, ln_out)) => log_add_exp(ln_in + g, ln_out),
            None => g,
        }
    }

    /// ln q of a feature `m` of a known landmark (Table 6.4 in log space), robust mixture
    /// included if on. The frame functions sum this over detections. With a common bearing
    /// error ([`LandmarkModel::with_common_bearing`]) it is the feature on its own, with the
    /// marginal bearing noise.
    ///
    /// The measurement is not checked (this is the per-pair term the frame functions sum after
    /// checking the frame once): a NaN component gives NaN, an infinite one −∞, or with the
    /// robust mixture on its outlier term alone, `ln(z_rand / (max_range · fov))`.
    /// [`LandmarkModel::log_likelihood_detection`] checks it and names it.
    pub fn log_likelihood_known(
        &self,
        world_from_robot: &Pose2,
        m: &RangeBearing,
        landmark: &Landmark,
    ) -> f64 {
        if let Some(alone) = &self.alone {
            return alone.log_likelihood_known(world_from_robot, m, landmark);
        }
        self.known_term(world_from_robot, m, landmark)
    }

    /// ln q of a known feature with this model's own σ_φ (the independent part).
    fn known_term(&self, world_from_robot: &Pose2, m: &RangeBearing, landmark: &Landmark) -> f64 {
        let s = self.world_from_sensor(world_from_robot);
        let (g, _) = self.gaussian_rb(s.x(), s.y(), s.theta(), landmark.landmark_in_world, m);
        let sig = self
            .signature_term(m.signature, landmark.signature)
            .map_or(0.0, |t| t.0);
        self.mix(g) + sig
    }

    /// Maximum-likelihood association of a feature at one pose (`probrob.md` §7.3; see the
    /// type's notes for the gate and the floor). The candidates come from the map's spatial
    /// index: landmarks within `r + √gate·σ_r` of the sensor, the only ones that can pass.
    ///
    /// The measurement is not checked: with a NaN or infinite component no landmark passes the
    /// gate and the result is the floor. [`LandmarkModel::log_likelihood_detection`] checks it
    /// and names it.
    pub fn associate(
        &self,
        world_from_robot: &Pose2,
        m: &RangeBearing,
        map: &LandmarkMap,
    ) -> Association {
        let s = self.world_from_sensor(world_from_robot);
        self.alone()
            .associate_sensor(s.x(), s.y(), s.theta(), m, map)
    }

    pub(crate) fn associate_sensor(
        &self,
        sx: f64,
        sy: f64,
        stheta: f64,
        m: &RangeBearing,
        map: &LandmarkMap,
    ) -> Association {
        let with_sig = self.k.k_signature.is_some() && m.signature.is_some();
        let gate = if with_sig { self.k.gate3 } else { self.k.gate2 };
        let radius = self.candidate_radius(m, gate);
        let mut best = Association {
            landmark_index: None,
            mahalanobis_squared: f64::INFINITY,
            log_likelihood: f64::NEG_INFINITY,
        };
        // The (r, φ) Gaussian part of the best candidate, for the robust mixture.
        let mut best_g = f64::NEG_INFINITY;
        map.for_each_within(DVec2::new(sx, sy), radius, |i, l| {
            if with_sig && l.signature.is_none() {
                return;
            }
            let (g, mut d2) = self.gaussian_rb(sx, sy, stheta, l.landmark_in_world, m);
            let mut ll = g;
            if let Some((t, e2)) = self.signature_term(m.signature, l.signature) {
                ll += t;
                d2 += e2;
            }
            if d2 <= gate && ll > best.log_likelihood {
                best = Association {
                    landmark_index: Some(i),
                    mahalanobis_squared: d2,
                    log_likelihood: ll,
                };
                best_g = g;
            }
        });
        let sig_norm = if with_sig {
            self.k.k_signature.map_or(0.0, |(_, n)| n)
        } else {
            0.0
        };
        let log_likelihood = match (self.k.robust, best.landmark_index) {
            (None, Some(_)) => best.log_likelihood,
            (None, None) => self.k.log_norm_rb + sig_norm - 0.5 * gate,
            // Mix the (r, φ) part only; the signature factor stays outside (see Notes).
            (Some(_), Some(_)) => self.mix(best_g) + (best.log_likelihood - best_g),
            (Some((_, ln_out)), None) => ln_out + sig_norm,
        };
        Association {
            log_likelihood,
            ..best
        }
    }

    /// The distance within which every landmark that can pass the gate lies. A landmark passes
    /// only if `|e_r| ≤ √gate σ_r` and `|e_φ| ≤ √gate σ_φ`. For a distance that bounds `r̂` by
    /// `r + √gate σ_r`. For a depth it bounds `d̂ = r̂ cos φ̂` by `d + √gate σ_r` and `|φ̂|` by
    /// `|φ| + √gate σ_φ`, so `r̂ ≤ (d + √gate σ_r) / cos(|φ| + √gate σ_φ)` while that angle is
    /// below π/2, and the whole map otherwise (a landmark near ±90° can be far at any depth).
    fn candidate_radius(&self, m: &RangeBearing, gate: f64) -> f64 {
        let g = gate.sqrt();
        match self.range_measure {
            RangeMeasure::Distance => m.range + g * self.noise.sigma_range(),
            RangeMeasure::Depth => {
                let widest = m.bearing.abs() + g * self.noise.sigma_bearing();
                let c = widest.cos();
                if widest < std::f64::consts::FRAC_PI_2 && c > 0.0 {
                    // A relative 1e-9 margin so that round-off cannot drop a landmark that
                    // sits on the bound.
                    (m.range + g * self.noise.sigma_range()) / c * (1.0 + 1e-9)
                } else {
                    f64::INFINITY
                }
            }
        }
    }

    /// ln q of one detection: known correspondence if it carries an id, ML association if not.
    ///
    /// # Errors
    /// As [`LandmarkModel::validate_frame`] for a frame of this one detection (reported with
    /// index 0): [`LikelihoodError::UnknownLandmark`] if the id is not in the map,
    /// [`LikelihoodError::NonFiniteMeasurement`] for a NaN or infinite component.
    pub fn log_likelihood_detection(
        &self,
        world_from_robot: &Pose2,
        detection: &Detection,
        map: &LandmarkMap,
    ) -> Result<f64, LikelihoodError> {
        self.validate_frame(std::slice::from_ref(detection), map)?;
        self.detection_term(world_from_robot, detection, map)
    }

    /// [`LandmarkModel::log_likelihood_detection`] of a detection already validated.
    fn detection_term(
        &self,
        world_from_robot: &Pose2,
        detection: &Detection,
        map: &LandmarkMap,
    ) -> Result<f64, LikelihoodError> {
        match detection.id {
            Some(id) => {
                let l = map
                    .get(id)
                    .ok_or(LikelihoodError::UnknownLandmark { index: 0, id })?;
                Ok(self.log_likelihood_known(world_from_robot, &detection.measurement, l))
            }
            None => Ok(self
                .associate(world_from_robot, &detection.measurement, map)
                .log_likelihood),
        }
    }

    /// Checks a frame against the map: every id known, every component finite.
    ///
    /// # Errors
    /// The first offending detection, as [`LikelihoodError`].
    pub fn validate_frame(
        &self,
        frame: &[Detection],
        map: &LandmarkMap,
    ) -> Result<(), LikelihoodError> {
        for (index, d) in frame.iter().enumerate() {
            let m = &d.measurement;
            for (field, value) in [
                ("range", m.range),
                ("bearing", m.bearing),
                ("signature", m.signature.unwrap_or(0.0)),
            ] {
                if !value.is_finite() {
                    return Err(LikelihoodError::NonFiniteMeasurement {
                        index,
                        field,
                        value,
                    });
                }
            }
            if let Some(id) = d.id
                && map.index_of(id).is_none()
            {
                return Err(LikelihoodError::UnknownLandmark { index, id });
            }
        }
        Ok(())
    }

    /// The per-detection constant of a known detection in the batch kernel: the signature
    /// factor (pose-independent).
    pub(crate) fn signature_constant(&self, m: &RangeBearing, l: &Landmark) -> f64 {
        self.signature_term(m.signature, l.signature)
            .map_or(0.0, |t| t.0)
    }

    /// A noisy feature of `landmark` seen from `world_from_robot` (eq. 30–31, through the sensor
    /// mount): h plus Gaussian noise, the signature noisy too when the landmark has one. With
    /// [`RangeMeasure::Depth`] the range is the depth `d̂ = r̂ cos φ̂` plus the noise (the same
    /// random stream as for a distance).
    ///
    /// With a common bearing error it is the feature on its own: the marginal bearing noise
    /// √(σ_φ² + τ²).
    pub fn sample<R: Rng + ?Sized>(
        &self,
        world_from_robot: &Pose2,
        landmark: &Landmark,
        rng: &mut R,
    ) -> RangeBearing {
        self.alone()
            .sample_own(world_from_robot, landmark, rng, 0.0)
    }

    /// [`LandmarkModel::sample`] with this model's own σ_φ, the bearing moved by `common`
    /// (and wrapped again) when it is not 0.
    fn sample_own<R: Rng + ?Sized>(
        &self,
        world_from_robot: &Pose2,
        landmark: &Landmark,
        rng: &mut R,
        common: f64,
    ) -> RangeBearing {
        let s = self.world_from_sensor(world_from_robot);
        let mut z =
            self.noise
                .sample_measurement(&s, landmark.landmark_in_world, landmark.signature, rng);
        if self.range_measure == RangeMeasure::Depth {
            let d = landmark.landmark_in_world - s.translation();
            let (sn, c) = s.theta().sin_cos();
            let (r_hat, _) = predict(&s, landmark.landmark_in_world);
            // The noise drawn on r̂, moved onto d̂.
            z.range = (d.x * c + d.y * sn) + (z.range - r_hat);
        }
        if common != 0.0 {
            z.bearing = mcl_geometry::wrap_angle(z.bearing + common);
        }
        z
    }

    /// One simulated frame, appended to `out`: a known-id detection (noisy, by
    /// [`LandmarkModel::sample`]) of every landmark whose noise-free feature is in the sensor's
    /// view, in map-index order, then Poisson(`false_detection_rate`) false detections, uniform
    /// over range × field of view, with `id: None`.
    ///
    /// The random stream: with a common bearing error (τ > 0) first one normal for the
    /// frame's common offset `c = τ·N(0, 1)`, added to every known detection's bearing; then
    /// the detections' noise in order (independent σ_φ), then the Poisson count, then two
    /// uniforms per false detection (the stream with τ = 0 is the one without the option).
    pub fn sample_frame<R: Rng + ?Sized>(
        &self,
        world_from_robot: &Pose2,
        map: &LandmarkMap,
        rng: &mut R,
        out: &mut Vec<Detection>,
    ) {
        let s = self.world_from_sensor(world_from_robot);
        let first = out.len();
        map.for_each_within(s.translation(), self.sensor.max_range(), |i, l| {
            let (range, bearing) = predict(&s, l.landmark_in_world);
            if self.sensor.in_view(&RangeBearing::new(range, bearing)) {
                // Stash the index; the noise is drawn below in map order.
                out.push(Detection {
                    id: Some(LandmarkId(i as u32)),
                    measurement: RangeBearing::new(range, bearing),
                });
            }
        });
        out[first..].sort_unstable_by_key(|d| d.id);
        let common = if self.common_bearing > 0.0 {
            let z: f64 = StandardNormal.sample(rng);
            self.common_bearing * z
        } else {
            0.0
        };
        for d in &mut out[first..] {
            let l = &map.landmarks()[d.id.map_or(0, |id| id.0 as usize)];
            d.id = Some(l.id);
            d.measurement = self.sample_own(world_from_robot, l, rng, common);
        }
        let rate = self.sensor.false_detection_rate();
        let fov = self.sensor.field_of_view();
        if rate > 0.0 && self.sensor.max_range().is_finite() {
            let count = Poisson::new(rate).map_or(0.0, |p| p.sample(rng)) as usize;
            for _ in 0..count {
                let range = self.sensor.max_range() * rng.random::<f64>();
                let bearing = fov * (rng.random::<f64>() - 0.5);
                out.push(Detection::unknown(RangeBearing::new(range, bearing)));
            }
        }
    }

    /// A robot pose consistent with `measurement` of `landmark` (Table 6.5 with the redraw of
    /// r̂ ≤ 0, see [`RangeBearingNoise::sample_sensor_pose`]), mapped through the sensor
    /// mount: `world_from_robot = world_from_sensor ∘ robot_from_sensor⁻¹`.
    ///
    /// With [`RangeMeasure::Depth`] the depth `d` is first read as the distance `d / cos φ` at
    /// the measured bearing, with the range noise `σ_r / cos φ` (to first order in the
    /// noise): a proposal for sensor resetting, not the exact inverse of the depth model.
    ///
    /// With a common bearing error the measurement is taken on its own: the marginal bearing
    /// noise √(σ_φ² + τ²).
    ///
    /// # Errors
    /// [`SamplePoseError`] for a range ≤ 0 or non-finite inputs; for a depth, also a bearing
    /// not ahead of the sensor (`cos φ ≤ 0`, reported as [`SamplePoseError::InvalidBearing`]);
    /// [`SamplePoseError::PoseOverflow`] if the pose (or for a depth the distance `d / cos φ`)
    /// is not finite.
    pub fn sample_pose_from<R: Rng + ?Sized>(
        &self,
        landmark: &Landmark,
        measurement: &RangeBearing,
        rng: &mut R,
    ) -> Result<Pose2, SamplePoseError> {
        if let Some(alone) = &self.alone {
            return alone.sample_pose_from(landmark, measurement, rng);
        }
        let world_from_sensor = match self.range_measure {
            RangeMeasure::Distance => {
                self.noise
                    .sample_sensor_pose(landmark.landmark_in_world, measurement, rng)?
            }
            RangeMeasure::Depth => {
                let c = measurement.bearing.cos();
                if c.is_nan() || c <= 0.0 {
                    return Err(SamplePoseError::InvalidBearing {
                        bearing: measurement.bearing,
                    });
                }
                let as_distance = RangeBearing {
                    range: measurement.range / c,
                    ..*measurement
                };
                // Errors name the measured depth, not the distance d / cos φ.
                let range = measurement.range;
                if range > 0.0 && range.is_finite() && !as_distance.range.is_finite() {
                    return Err(SamplePoseError::PoseOverflow { range });
                }
                // σ_r / cos φ may exceed SIGMA_MAX (cos φ ≥ ≈ 1e-19 for a finite φ, so it
                // stays below ≈ 1e170 and σ·N(0, 1) finite).
                let noise = self
                    .noise
                    .with_sigma_range_unbounded(self.noise.sigma_range() / c);
                noise
                    .sample_sensor_pose(landmark.landmark_in_world, &as_distance, rng)
                    .map_err(|e| match e {
                        SamplePoseError::InvalidRange { .. } => {
                            SamplePoseError::InvalidRange { range }
                        }
                        SamplePoseError::PoseOverflow { .. } => {
                            SamplePoseError::PoseOverflow { range }
                        }
                        e => e,
                    })?
            }
        };
        let world_from_robot = world_from_sensor.compose(&self.robot_from_sensor.inverse());
        if world_from_robot.is_finite() {
            Ok(world_from_robot)
        } else {
            Err(SamplePoseError::PoseOverflow {
                range: measurement.range,
            })
        }
    }

    /// Whether a detection can seed a pose: known id in the map, finite, range > 0, and for a
    /// depth a bearing ahead of the sensor.
    fn usable_for_pose(&self, d: &Detection, map: &LandmarkMap) -> bool {
        let m = &d.measurement;
        d.id.is_some_and(|id| map.index_of(id).is_some())
            && m.range > 0.0
            && m.range.is_finite()
            && m.bearing.is_finite()
            && (self.range_measure == RangeMeasure::Distance || m.bearing.cos() > 0.0)
    }
}

/// ln(eᵃ + eᵇ) without overflow; −∞ if both are −∞.
#[inline]
pub(crate) fn log_add_exp(a: f64, b: f64) -> f64 {
    let (hi, lo) = if a >= b { (a, b) } else { (b, a) };
    if hi == f64::NEG_INFINITY {
        return hi;
    }
    hi + (lo - hi).exp().ln_1p()
}

impl MeasurementModel for LandmarkModel {
    type Frame = [Detection];
    type Map = LandmarkMap;
    type Error = LikelihoodError;

    /// Σ over the frame's detections of ln q (known or associated); validates the frame first.
    fn log_likelihood(
        &self,
        pose: &Pose2,
        frame: &[Detection],
        map: &LandmarkMap,
    ) -> Result<f64, LikelihoodError> {
        self.validate_frame(frame, map)?;
        let mut sum = 0.0;
        if self.common_bearing == 0.0 {
            for d in frame {
                sum += self.detection_term(pose, d, map)?;
            }
            return Ok(sum);
        }
        // The common bearing error: independent terms with σ_φ for the known detections,
        // the correction from S₁ and k (see `with_common_bearing`); unknown ones alone.
        let s = self.world_from_sensor(pose);
        let (mut s1, mut k) = (0.0, 0usize);
        for (index, d) in frame.iter().enumerate() {
            match d.id {
                Some(id) => {
                    let l = map
                        .get(id)
                        .ok_or(LikelihoodError::UnknownLandmark { index, id })?;
                    sum += self.known_term(pose, &d.measurement, l);
                    // r̂ > 0, as in `gaussian_rb`.
                    let (dx, dy, r_hat, _) = delta(l.landmark_in_world, s.x(), s.y());
                    if r_hat > 0.0 {
                        s1 +=
                            angle_diff(d.measurement.bearing, angle_diff(dy.atan2(dx), s.theta()));
                        k += 1;
                    }
                }
                None => sum += self.associate(pose, &d.measurement, map).log_likelihood,
            }
        }
        Ok(sum + self.common_correction(s1, k as f64))
    }

    fn accumulate_log_likelihood(
        &self,
        frame: &[Detection],
        map: &LandmarkMap,
        x: &[f64],
        y: &[f64],
        theta: &[f64],
        log_weights: &mut [f64],
    ) -> Result<(), LikelihoodError> {
        crate::batch::accumulate(self, frame, map, x, y, theta, log_weights)
    }

    /// Picks one usable detection uniformly (known id in the map, range > 0, finite; an
    /// unknown-id detection cannot seed a pose), then [`LandmarkModel::sample_pose_from`].
    /// Draws one uniform index, then the Table 6.5 stream. `None` also when that draw fails
    /// ([`SamplePoseError::PoseOverflow`]: a pose beyond `f64::MAX`).
    fn sample_pose<R: rand::Rng + ?Sized>(
        &self,
        frame: &[Detection],
        map: &LandmarkMap,
        rng: &mut R,
    ) -> Option<Pose2> {
        let usable = frame
            .iter()
            .filter(|d| self.usable_for_pose(d, map))
            .count();
        if usable == 0 {
            return None;
        }
        let k = rng.random_range(0..usable);
        let d = frame
            .iter()
            .filter(|d| self.usable_for_pose(d, map))
            .nth(k)?;
        let l = map.get(d.id?)?;
        self.sample_pose_from(l, &d.measurement, rng).ok()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_xoshiro::Xoshiro256PlusPlus;
    use std::f64::consts::PI;

    fn map2() -> LandmarkMap {
        LandmarkMap::new(vec![
            Landmark::new(6, 3.0, 4.0),
            Landmark::new(7, -2.0, 1.0),
        ])
        .unwrap()
    }

    #[test]
    fn rejects_bad_parameters() {
        for (r, b, name) in [
            (0.0, 0.1, "sigma_range"),
            (-0.1, 0.1, "sigma_range"),
            (f64::NAN, 0.1, "sigma_range"),
            (0.1, 0.0, "sigma_bearing"),
            (0.1, f64::INFINITY, "sigma_bearing"),
            // Finite but beyond the density's range: 1/(2σ²) or σ² would overflow.
            (1e-320, 0.1, "sigma_range"),
            (0.1, 1e-151, "sigma_bearing"),
            (2e150, 0.1, "sigma_range"),
        ] {
            let e = LandmarkModel::new(r, b).unwrap_err();
            assert!(
                matches!(e, ModelError::InvalidSigma { name: n, .. } if n == name),
                "{e}"
            );
            assert!(e.to_string().starts_with(name), "{e}");
        }
        // The bounds themselves are accepted.
        assert!(LandmarkModel::new(1e-150, 1e150).is_ok());
        let m = LandmarkModel::new(0.1, 0.1).unwrap();
        assert!(m.clone().with_sigma_signature(0.0).is_err());
        assert!(m.clone().with_sigma_signature(1e-200).is_err());
        assert_eq!(
            m.clone().with_robust(0.1).unwrap_err(),
            ModelError::UnboundedSensor
        );
        let bounded = m
            .clone()
            .with_sensor(SensorSpec::new(10.0, PI, 0.0).unwrap())
            .unwrap();
        for z in [-0.1, 1.0, f64::NAN] {
            assert!(matches!(
                bounded.clone().with_robust(z),
                Err(ModelError::InvalidOutlierWeight { .. })
            ));
        }
        let robust = bounded.with_robust(0.1).unwrap();
        assert_eq!(
            robust.with_sensor(SensorSpec::UNBOUNDED).unwrap_err(),
            ModelError::UnboundedSensor
        );
        for p in [0.0, 1.0, f64::NAN] {
            assert!(m.clone().with_gate_probability(p).is_err());
        }
        assert_eq!(
            m.clone()
                .with_robot_from_sensor(Pose2::new_unchecked(f64::NAN, 0.0, 0.0))
                .unwrap_err(),
            ModelError::NonFiniteMount
        );
    }

    /// The gates are the χ² quantiles: χ²₂(0.99) = 9.210340371976184, χ²₃(0.99) = 11.344866730144373.
    #[test]
    fn gate_quantiles() {
        let m = LandmarkModel::new(0.1, 0.1).unwrap();
        assert!((m.k.gate2 - 9.210_340_371_976_184).abs() < 1e-12);
        // 1e-8: statrs' inverse CDF is iterative.
        assert!(
            (m.k.gate3 - 11.344_866_730_144_373).abs() < 1e-8,
            "{}",
            m.k.gate3
        );
    }

    /// Table 6.4 by hand. Robot at (0, 0, 0.5), landmark (3, 4): r̂ = 5, φ̂ = atan2(4, 3) − 0.5 =
    /// 0.42729521800161223. Measurement (5.1, 0.4): e_r = −0.1, e_φ = −0.027295218001612165.
    /// σ_r = 0.2, σ_φ = 0.05: ln q = −ln(2π·0.2·0.05) − 0.01/0.08 − e_φ²/0.005
    /// = 2.767293119578746 − 0.125 − 0.14900578515110655 = 2.4932873344276394.
    #[test]
    fn known_correspondence_hand_computed() {
        let m = LandmarkModel::new(0.2, 0.05).unwrap();
        let pose = Pose2::new(0.0, 0.0, 0.5).unwrap();
        let l = Landmark::new(6, 3.0, 4.0);
        let z = RangeBearing::new(5.1, 0.4);
        let eb = 0.4 - (4f64.atan2(3.0) - 0.5);
        let want = -(TAU * 0.2 * 0.05).ln() - 0.01 / 0.08 - eb * eb / 0.005;
        let got = m.log_likelihood_known(&pose, &z, &l);
        // 1e-12: a handful of operations on O(1) values.
        assert!((got - want).abs() < 1e-12, "{got} vs {want}");
        assert!((want - 2.493_287_334_427_639_4).abs() < 1e-12, "{want}");
        // σ passed where a variance belongs (σ² = 0.04 as σ) gives a clearly different value.
        let wrong = LandmarkModel::new(0.04, 0.0025).unwrap();
        assert!((wrong.log_likelihood_known(&pose, &z, &l) - want).abs() > 1.0);
    }

    /// The depth model by hand. Robot at (0, 0, 0.5), landmark (3, 4): d̂ = r̂ cos φ̂ =
    /// 3 cos 0.5 + 4 sin 0.5 = 4.55044984008793. Measurement (4.6, 0.4): e_d =
    /// 0.04955015991206935, e_φ = −0.027295218001612165. σ_d = 0.2, σ_φ = 0.05: ln q =
    /// −ln(2π·0.2·0.05) − e_d²/0.08 − e_φ²/0.005 = 2.767293119578746 − 0.030690229341395554
    /// − 0.14900578515110655 = 2.587597105086244. The batch path gives the same value.
    #[test]
    fn depth_known_correspondence_hand_computed() {
        let m = LandmarkModel::new(0.2, 0.05)
            .unwrap()
            .with_range_measure(RangeMeasure::Depth);
        assert_eq!(m.range_measure(), RangeMeasure::Depth);
        let pose = Pose2::new(0.0, 0.0, 0.5).unwrap();
        let l = Landmark::new(6, 3.0, 4.0);
        let z = RangeBearing::new(4.6, 0.4);
        let r_hat = 5.0f64;
        let phi_hat = 4f64.atan2(3.0) - 0.5;
        let ed = 4.6 - r_hat * phi_hat.cos();
        let eb = 0.4 - phi_hat;
        let want = -(TAU * 0.2 * 0.05).ln() - ed * ed / 0.08 - eb * eb / 0.005;
        // 1e-12: a handful of operations on O(1) values.
        assert!((want - 2.587_597_105_086_244).abs() < 1e-12, "{want}");
        let got = m.log_likelihood_known(&pose, &z, &l);
        assert!((got - want).abs() < 1e-12, "{got} vs {want}");
        let map = LandmarkMap::new(vec![l]).unwrap();
        let frame = [Detection::known(6, z)];
        let mut lw = [0.0];
        m.accumulate_log_likelihood(&frame, &map, &[0.0], &[0.0], &[0.5], &mut lw)
            .unwrap();
        assert!((lw[0] - want).abs() < 1e-12, "{} vs {want}", lw[0]);
        // Read as a distance the same reading scores e_r = −0.4: clearly different.
        let plain = LandmarkModel::new(0.2, 0.05).unwrap();
        assert!((plain.log_likelihood_known(&pose, &z, &l) - want).abs() > 1.0);
        // A mount turns the axis: the sensor turned by +0.5 on a robot at heading 0 is the
        // same sensor pose.
        let mounted = m
            .clone()
            .with_robot_from_sensor(Pose2::new(0.0, 0.0, 0.5).unwrap())
            .unwrap();
        let got = mounted.log_likelihood_known(&Pose2::IDENTITY, &z, &l);
        assert!((got - want).abs() < 1e-12, "{got} vs {want}");
    }

    /// Depth sampling and its inverse at zero noise: the sampled range is d̂ = r̂ cos φ̂, and the
    /// pose sampled from it reproduces the reading; a depth reading behind the sensor cannot
    /// seed a pose.
    #[test]
    fn depth_sampling_round_trips() {
        let m = LandmarkModel::new(1e-150, 1e-150)
            .unwrap()
            .with_range_measure(RangeMeasure::Depth)
            .with_robot_from_sensor(Pose2::new(0.1, -0.05, 0.2).unwrap())
            .unwrap();
        let l = Landmark::new(1, 3.0, 1.0);
        let robot = Pose2::new(0.5, 0.2, -0.1).unwrap();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(5);
        let z = m.sample(&robot, &l, &mut rng);
        let (r_hat, phi_hat) = predict(&m.world_from_sensor(&robot), l.landmark_in_world);
        assert!((z.range - r_hat * phi_hat.cos()).abs() < 1e-12, "{z:?}");
        assert!((z.bearing - phi_hat).abs() < 1e-12, "{z:?}");
        for _ in 0..50 {
            let p = m.sample_pose_from(&l, &z, &mut rng).unwrap();
            let back = m.sample(&p, &l, &mut rng);
            assert!((back.range - z.range).abs() < 1e-9, "{back:?} vs {z:?}");
            assert!(angle_diff(back.bearing, z.bearing).abs() < 1e-9);
        }
        let behind = RangeBearing::new(1.0, 2.0);
        assert!(matches!(
            m.sample_pose_from(&l, &behind, &mut rng),
            Err(SamplePoseError::InvalidBearing { .. })
        ));
        let map = LandmarkMap::new(vec![l]).unwrap();
        assert_eq!(
            m.sample_pose(&[Detection::known(1, behind)], &map, &mut rng),
            None
        );
    }

    /// Association of depth readings: the candidate radius covers a landmark far off-axis (a
    /// small depth, a large distance), and ML picks the landmark that generated the reading.
    #[test]
    fn depth_association_reaches_off_axis_landmarks() {
        let map = LandmarkMap::new(vec![
            Landmark::new(1, 1.0, 0.0),
            // At bearing 1.3 rad and 6 m: depth 1.6 m, distance 6 m.
            Landmark::new(2, 6.0 * 1.3f64.cos(), 6.0 * 1.3f64.sin()),
            Landmark::new(3, 1.6, 0.3),
        ])
        .unwrap();
        let m = LandmarkModel::new(0.05, 0.01)
            .unwrap()
            .with_range_measure(RangeMeasure::Depth);
        for j in 0..3 {
            let l = &map.landmarks()[j];
            let (r_hat, phi_hat) = predict(&Pose2::IDENTITY, l.landmark_in_world);
            let z = RangeBearing::new(r_hat * phi_hat.cos() + 0.01, phi_hat - 0.002);
            let a = m.associate(&Pose2::IDENTITY, &z, &map);
            assert_eq!(a.landmark_index, Some(j), "{z:?}");
            assert_eq!(
                a.log_likelihood,
                m.log_likelihood_known(&Pose2::IDENTITY, &z, l)
            );
        }
        // Near ±90° the radius is the whole map.
        let wide = RangeBearing::new(0.5, 1.55);
        assert_eq!(m.candidate_radius(&wide, m.k.gate2), f64::INFINITY);
    }

    /// Bearing residual across ±π: landmark behind the robot, measured at +3.13 and predicted
    /// at −3.13; the residual is 2π − 6.26 = 0.0231853, not 6.26.
    #[test]
    fn bearing_residual_wraps() {
        let m = LandmarkModel::new(0.1, 0.05).unwrap();
        let l = Landmark::new(1, (-3.13f64).cos() * 2.0, (-3.13f64).sin() * 2.0);
        let z = RangeBearing::new(2.0, 3.13);
        let eb = TAU - 6.26;
        let want = -(TAU * 0.1 * 0.05).ln() - eb * eb / (2.0 * 0.05 * 0.05);
        let got = m.log_likelihood_known(&Pose2::IDENTITY, &z, &l);
        // 1e-9: r̂ = 2 up to round-off in cos/sin, e_r ≈ 1e-16.
        assert!((got - want).abs() < 1e-9, "{got} vs {want}");
    }

    /// r̂ = 0: the bearing term is the uniform 1/(2π), whatever the bearing.
    #[test]
    fn range_zero_skips_bearing() {
        let m = LandmarkModel::new(0.1, 0.05).unwrap();
        let l = Landmark::new(1, 1.0, 1.0);
        let pose = Pose2::new(1.0, 1.0, 0.3).unwrap();
        let a = m.log_likelihood_known(&pose, &RangeBearing::new(0.0, 0.0), &l);
        let b = m.log_likelihood_known(&pose, &RangeBearing::new(0.0, 2.0), &l);
        let want = -(0.1 * TAU.sqrt()).ln() - TAU.ln();
        assert_eq!(a, b);
        assert!((a - want).abs() < 1e-12);
    }

    /// The signature factor: N(s − s_j; σ_s²) added when both sides have one, ignored otherwise.
    #[test]
    fn signature_term() {
        let m = LandmarkModel::new(0.1, 0.05)
            .unwrap()
            .with_sigma_signature(0.5)
            .unwrap();
        let l = Landmark::new(1, 3.0, 4.0).with_signature(2.0);
        let z = RangeBearing::new(5.0, 4f64.atan2(3.0));
        let base = m.log_likelihood_known(&Pose2::IDENTITY, &z, &l);
        let with = m.log_likelihood_known(&Pose2::IDENTITY, &z.with_signature(3.0), &l);
        let want = -(0.5 * TAU.sqrt()).ln() - 1.0 / (2.0 * 0.25);
        assert!((with - base - want).abs() < 1e-12);
        let plain = LandmarkModel::new(0.1, 0.05).unwrap();
        assert_eq!(
            plain.log_likelihood_known(&Pose2::IDENTITY, &z.with_signature(3.0), &l),
            base
        );
    }

    /// The mount: a sensor 0.5 m ahead and turned by π/2 sees what a robot at that pose sees.
    #[test]
    fn mount_is_applied() {
        let mount = Pose2::new(0.5, 0.0, PI / 2.0).unwrap();
        let m = LandmarkModel::new(0.1, 0.05)
            .unwrap()
            .with_robot_from_sensor(mount)
            .unwrap();
        let l = Landmark::new(1, 1.0, 2.0);
        let robot = Pose2::new(0.5, 0.0, 0.0).unwrap();
        let z = m.predict(&robot, &l);
        // Sensor at (1, 0) facing +y: landmark (1, 2) is dead ahead at 2 m.
        assert!(
            (z.range - 2.0).abs() < 1e-12 && z.bearing.abs() < 1e-12,
            "{z:?}"
        );
        // sample_pose_from at zero noise inverts it.
        let exact = LandmarkModel::new(1e-150, 1e-150)
            .unwrap()
            .with_robot_from_sensor(mount)
            .unwrap();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(4);
        for _ in 0..50 {
            let p = exact.sample_pose_from(&l, &z, &mut rng).unwrap();
            let back = exact.predict(&p, &l);
            assert!((back.range - 2.0).abs() < 1e-12 && back.bearing.abs() < 1e-12);
        }
    }

    #[test]
    fn unknown_landmark_is_an_error() {
        let m = LandmarkModel::new(0.1, 0.05).unwrap();
        let frame = [
            Detection::known(6, RangeBearing::new(5.0, 0.0)),
            Detection::known(99, RangeBearing::new(5.0, 0.0)),
        ];
        let e = m
            .log_likelihood(&Pose2::IDENTITY, &frame, &map2())
            .unwrap_err();
        assert_eq!(
            e,
            LikelihoodError::UnknownLandmark {
                index: 1,
                id: LandmarkId(99)
            }
        );
        assert!(e.to_string().contains("landmark id 99"), "{e}");
        let frame = [Detection::known(6, RangeBearing::new(f64::NAN, 0.0))];
        assert!(matches!(
            m.log_likelihood(&Pose2::IDENTITY, &frame, &map2()),
            Err(LikelihoodError::NonFiniteMeasurement { field: "range", .. })
        ));
    }

    /// Association: landmark B generated the measurement; ML picks B and scores it exactly as
    /// the known-correspondence model does. Close landmarks (0.3 m apart, σ_r = 0.05).
    #[test]
    fn association_picks_the_right_landmark() {
        let map = LandmarkMap::new(vec![
            Landmark::new(1, 5.0, 0.0),
            Landmark::new(2, 5.0, 0.3),
            Landmark::new(3, 5.3, 0.0),
        ])
        .unwrap();
        let m = LandmarkModel::new(0.05, 0.01).unwrap();
        let pose = Pose2::new(0.1, -0.2, 0.05).unwrap();
        for j in 0..3 {
            let l = &map.landmarks()[j];
            let z = m.predict(&pose, l);
            let z = RangeBearing::new(z.range + 0.01, z.bearing - 0.002);
            let a = m.associate(&pose, &z, &map);
            assert_eq!(a.landmark_index, Some(j));
            assert_eq!(a.log_likelihood, m.log_likelihood_known(&pose, &z, l));
            let d = Detection::unknown(z);
            assert_eq!(
                m.log_likelihood(&pose, &[d], &map).unwrap(),
                a.log_likelihood
            );
        }
    }

    /// Equal geometry, different signatures: the choice follows the signature.
    #[test]
    fn association_follows_the_signature() {
        let map = LandmarkMap::new(vec![
            Landmark::new(1, 5.0, 0.0).with_signature(1.0),
            Landmark::new(2, 5.0, 0.0).with_signature(4.0),
        ])
        .unwrap();
        let m = LandmarkModel::new(0.05, 0.01)
            .unwrap()
            .with_sigma_signature(0.5)
            .unwrap();
        for (s, want) in [(1.2, 0), (3.7, 1)] {
            let z = RangeBearing::new(5.0, 0.0).with_signature(s);
            let a = m.associate(&Pose2::IDENTITY, &z, &map);
            assert_eq!(a.landmark_index, Some(want), "s = {s}");
            assert_eq!(
                a.log_likelihood,
                m.log_likelihood_known(&Pose2::IDENTITY, &z, &map.landmarks()[want])
            );
        }
    }

    /// The gate rejects an outlier: a feature 1 m (20 σ_r) from every landmark's prediction
    /// scores the floor, the Gaussian value at the gate's edge; just inside the gate it
    /// matches. The floor is below every gated match's score.
    #[test]
    fn gate_rejects_outliers() {
        let map = map2();
        let m = LandmarkModel::new(0.05, 0.01).unwrap();
        let l = &map.landmarks()[0];
        let z = m.predict(&Pose2::IDENTITY, l);
        let far = RangeBearing::new(z.range + 1.0, z.bearing);
        let a = m.associate(&Pose2::IDENTITY, &far, &map);
        assert_eq!(a.landmark_index, None);
        let floor = -(TAU * 0.05 * 0.01).ln() - 0.5 * m.k.gate2;
        assert!((a.log_likelihood - floor).abs() < 1e-12);
        // √9.21 σ_r = 0.1517 m: 0.15 m passes, 0.153 m does not.
        let inside = RangeBearing::new(z.range + 0.15, z.bearing);
        let a = m.associate(&Pose2::IDENTITY, &inside, &map);
        assert_eq!(a.landmark_index, Some(0));
        assert!(a.log_likelihood > floor);
        let outside = RangeBearing::new(z.range + 0.153, z.bearing);
        assert_eq!(
            m.associate(&Pose2::IDENTITY, &outside, &map).landmark_index,
            None
        );
        // Robust: the floor is ln(z_rand · p_uniform).
        let r = m
            .clone()
            .with_sensor(SensorSpec::new(10.0, PI, 0.0).unwrap())
            .unwrap()
            .with_robust(0.2)
            .unwrap();
        let a = r.associate(&Pose2::IDENTITY, &far, &map);
        assert!((a.log_likelihood - (0.2f64.ln() - (10.0 * PI).ln())).abs() < 1e-12);
        let a = r.associate(&Pose2::IDENTITY, &inside, &map);
        let want = r.log_likelihood_known(&Pose2::IDENTITY, &inside, l);
        assert!((a.log_likelihood - want).abs() < 1e-12);
    }

    /// The robust mixture by hand: ln(0.9·q + 0.1/(10·π)), and a wrong detection costs at most
    /// ln(z_rand·p_uniform) instead of −e²/(2σ²).
    #[test]
    fn robust_mixture_hand_computed() {
        let m = LandmarkModel::new(0.2, 0.05)
            .unwrap()
            .with_sensor(SensorSpec::new(10.0, PI, 0.0).unwrap())
            .unwrap()
            .with_robust(0.1)
            .unwrap();
        let pose = Pose2::new(0.0, 0.0, 0.5).unwrap();
        let l = Landmark::new(6, 3.0, 4.0);
        let z = RangeBearing::new(5.1, 0.4);
        let eb = 0.4 - (4f64.atan2(3.0) - 0.5);
        let q = (-(TAU * 0.2 * 0.05).ln() - 0.01 / 0.08 - eb * eb / 0.005).exp();
        let want = (0.9 * q + 0.1 / (10.0 * PI)).ln();
        assert!((m.log_likelihood_known(&pose, &z, &l) - want).abs() < 1e-12);
        let wrong = RangeBearing::new(1.0, -1.0);
        let ll = m.log_likelihood_known(&pose, &wrong, &l);
        assert!((ll - (0.1f64 / (10.0 * PI)).ln()).abs() < 1e-9, "{ll}");
        assert!(log_add_exp(f64::NEG_INFINITY, f64::NEG_INFINITY) == f64::NEG_INFINITY);
    }

    #[test]
    fn sample_pose_picks_a_usable_detection() {
        let m = LandmarkModel::new(1e-150, 1e-150).unwrap();
        let map = map2();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(8);
        assert_eq!(m.sample_pose(&[], &map, &mut rng), None);
        let unusable = [
            Detection::unknown(RangeBearing::new(2.0, 0.0)),
            Detection::known(6, RangeBearing::new(0.0, 0.0)),
            Detection::known(99, RangeBearing::new(2.0, 0.0)),
        ];
        assert_eq!(m.sample_pose(&unusable, &map, &mut rng), None);
        let mut frame = unusable.to_vec();
        frame.push(Detection::known(7, RangeBearing::new(2.0, 0.7)));
        for _ in 0..20 {
            let p = m.sample_pose(&frame, &map, &mut rng).unwrap();
            let z = m.predict(&p, &map.landmarks()[1]);
            assert!((z.range - 2.0).abs() < 1e-12 && (z.bearing - 0.7).abs() < 1e-12);
        }
    }

    /// sample_frame: every in-view landmark once, in map order, none outside; false
    /// detections unknown and in view.
    #[test]
    fn sample_frame_sees_what_is_in_view() {
        let map = LandmarkMap::new(vec![
            Landmark::new(10, 3.0, 0.0),
            Landmark::new(11, -3.0, 0.0),
            Landmark::new(12, 0.0, 3.0),
            Landmark::new(13, 20.0, 0.0),
        ])
        .unwrap();
        let sensor = SensorSpec::new(5.0, PI, 2.0).unwrap();
        let m = LandmarkModel::new(0.01, 0.01)
            .unwrap()
            .with_sensor(sensor)
            .unwrap();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(2);
        let mut total_false = 0;
        for _ in 0..500 {
            let mut out = vec![];
            m.sample_frame(&Pose2::IDENTITY, &map, &mut rng, &mut out);
            let ids: Vec<_> = out.iter().filter_map(|d| d.id).collect();
            assert_eq!(ids, vec![LandmarkId(10), LandmarkId(12)]);
            for d in out.iter().filter(|d| d.id.is_none()) {
                assert!(sensor.in_view(&d.measurement));
                total_false += 1;
            }
        }
        // Poisson(2) × 500 frames: mean 1000, sd √1000 = 31.6; 4 sd = 126.
        assert!((total_false as f64 - 1000.0).abs() < 126.0, "{total_false}");
    }

    /// A two-detection frame with a common bearing error, by hand. Robot at (0, 0, 0.5),
    /// landmarks 6 at (3, 4) and 7 at (−2, 1), measurements (5.1, 0.4) and (2.2, 2.2):
    /// e_r = (0.1, 2.2 − √5), e_φ = (−0.027295218001612165, 0.02205495541101321). σ_r = 0.2,
    /// σ_φ = 0.02, τ = 0.03: the bearings are jointly Gaussian with covariance
    /// [[σ² + τ², τ²], [τ², σ² + τ²]], here computed by its explicit inverse and determinant
    /// (not the closed form the model uses). Pinned: 4.848262164817352 (Python, same formula);
    /// the independent model on the same frame gives 5.686593985472594 (the two residuals
    /// have opposite signs, which a shared offset makes less likely).
    #[test]
    fn common_bearing_frame_hand_computed() {
        let (sr, sb, tau) = (0.2, 0.02, 0.03);
        let model = LandmarkModel::new(sr, sb)
            .unwrap()
            .with_common_bearing(tau)
            .unwrap();
        let map = map2();
        let pose = Pose2::new(0.0, 0.0, 0.5).unwrap();
        let frame = [
            Detection::known(6, RangeBearing::new(5.1, 0.4)),
            Detection::known(7, RangeBearing::new(2.2, 2.2)),
        ];
        let er = [0.1f64, 2.2 - 5f64.sqrt()];
        let eb = [
            0.4 - (4f64.atan2(3.0) - 0.5),
            angle_diff(2.2, 1f64.atan2(-2.0) - 0.5),
        ];
        let ln_n = |e: f64, s: f64| -(s * (TAU).sqrt()).ln() - e * e / (2.0 * s * s);
        let (a, c) = (sb * sb + tau * tau, tau * tau);
        let det = a * a - c * c;
        let q = (a * eb[0] * eb[0] - 2.0 * c * eb[0] * eb[1] + a * eb[1] * eb[1]) / det;
        let want = ln_n(er[0], sr) + ln_n(er[1], sr) - TAU.ln() - 0.5 * det.ln() - 0.5 * q;
        // 1e-12: a few dozen operations on O(1) values.
        assert!((want - 4.848_262_164_817_352).abs() < 1e-12, "{want}");
        let got = model.log_likelihood(&pose, &frame, &map).unwrap();
        assert!((got - want).abs() < 1e-12, "{got} vs {want}");
        // Power: the independent model (τ = 0) on the same frame is far off.
        let indep = LandmarkModel::new(sr, sb)
            .unwrap()
            .log_likelihood(&pose, &frame, &map)
            .unwrap();
        assert!((indep - 5.686_593_985_472_594).abs() < 1e-12, "{indep}");
        // The batch path on one particle.
        let mut lw = [0.0];
        model
            .accumulate_log_likelihood(&frame, &map, &[0.0], &[0.0], &[0.5], &mut lw)
            .unwrap();
        // 1e-12: mcl-math's atan2 and ln are within 2 ulp of std.
        assert!((lw[0] - want).abs() < 1e-12, "{} vs {want}", lw[0]);
    }

    /// One detection alone, with a common bearing error, is the Gaussian with the marginal
    /// bearing noise √(σ_φ² + τ²): through the frame function, the single-detection
    /// functions, the batch path, and with unknown correspondence.
    #[test]
    fn common_bearing_single_detection_is_the_marginal() {
        let (sr, sb, tau) = (0.2, 0.02, 0.03);
        let sensor = SensorSpec::new(20.0, PI, 0.0).unwrap();
        let common = LandmarkModel::new(sr, sb)
            .unwrap()
            .with_common_bearing(tau)
            .unwrap()
            .with_sensor(sensor)
            .unwrap();
        let marginal = LandmarkModel::new(sr, sb.hypot(tau))
            .unwrap()
            .with_sensor(sensor)
            .unwrap();
        let map = map2();
        let pose = Pose2::new(0.1, -0.2, 0.5).unwrap();
        let z = RangeBearing::new(5.1, 0.45);
        let l = map.get(LandmarkId(6)).unwrap();
        let want = marginal.log_likelihood_known(&pose, &z, l);
        // 1e-12: the closed form for k = 1 against the Gaussian with the summed variance.
        for frame in [[Detection::known(6, z)], [Detection::unknown(z)]] {
            let got = common.log_likelihood(&pose, &frame, &map).unwrap();
            assert!((got - want).abs() < 1e-12, "{got} vs {want}");
            let mut lw = [0.0];
            common
                .accumulate_log_likelihood(&frame, &map, &[0.1], &[-0.2], &[0.5], &mut lw)
                .unwrap();
            assert!((lw[0] - want).abs() < 1e-12, "{} vs {want}", lw[0]);
        }
        let single = common.log_likelihood_known(&pose, &z, l);
        assert!((single - want).abs() < 1e-15, "{single} vs {want}");
        assert_eq!(
            common.associate(&pose, &z, &map),
            marginal.associate(&pose, &z, &map)
        );
        // Power: the independent part alone (σ_φ = 0.02) scores it differently; the bearing
        // normalisers alone differ by ln(√(0.02² + 0.03²)/0.02) = 0.59, so > 0.1 has room.
        let own = LandmarkModel::new(sr, sb)
            .unwrap()
            .log_likelihood_known(&pose, &z, l);
        assert!((own - want).abs() > 0.1, "{own} vs {want}");
        // τ = 0 is the model without the option, and the setters keep the marginal model in
        // step (a mount set after the option moves both).
        assert_eq!(
            LandmarkModel::new(sr, sb)
                .unwrap()
                .with_common_bearing(0.0)
                .unwrap(),
            LandmarkModel::new(sr, sb).unwrap()
        );
        let mount = Pose2::new(0.1, 0.0, 0.2).unwrap();
        let a = common.clone().with_robot_from_sensor(mount).unwrap();
        let b = marginal.clone().with_robot_from_sensor(mount).unwrap();
        assert_eq!(
            a.log_likelihood_known(&pose, &z, l),
            b.log_likelihood_known(&pose, &z, l)
        );
    }

    #[test]
    fn common_bearing_rejects_bad_values() {
        let m = LandmarkModel::new(0.1, 0.02).unwrap();
        for tau in [-0.01, f64::NAN, f64::INFINITY] {
            let e = m.clone().with_common_bearing(tau).unwrap_err();
            assert!(
                matches!(
                    e,
                    ModelError::InvalidSigma {
                        name: "common_bearing",
                        ..
                    }
                ),
                "{e}"
            );
            assert!(e.to_string().starts_with("common_bearing"), "{e}");
        }
        let bounded = m
            .with_sensor(SensorSpec::new(10.0, PI, 0.0).unwrap())
            .unwrap();
        assert_eq!(
            bounded
                .clone()
                .with_robust(0.1)
                .unwrap()
                .with_common_bearing(0.02)
                .unwrap_err(),
            ModelError::CommonBearingWithRobust
        );
        assert_eq!(
            bounded
                .clone()
                .with_common_bearing(0.02)
                .unwrap()
                .with_robust(0.1)
                .unwrap_err(),
            ModelError::CommonBearingWithRobust
        );
    }
}
