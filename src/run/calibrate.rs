//! `mcl calibrate`: fit the motion and measurement noise, a range bias, the sensor latency and
//! its mounting pose to a dataset with ground truth, by maximum likelihood of the residuals.
//!
//! # Method
//! * **Measurement.** For every detection of a known landmark, the truth pose at the frame time
//!   minus the latency `L` (interpolated), composed with the mount `robot_from_sensor = (m_x,
//!   m_y, m_θ)`, predicts `(r̂, φ̂)`. The model is the one `mcl run` uses: `r − b = r̂ + ε_r`,
//!   `φ = φ̂ + ε_φ`, `ε_r ~ N(0, σ_r²)`, `ε_φ ~ N(0, σ_φ²)`, independent. The seven parameters
//!   `(L, m_x, m_y, m_θ, b, σ_r, σ_φ)` maximise the joint log-likelihood (Nelder–Mead on
//!   `(L, m, b, ln σ_r, ln σ_φ)`, `L ≥ 0` enforced by a penalty). For fixed geometry the ML `b`
//!   is the mean range residual and `σ²` the mean squared residual, so the optimiser only has
//!   to find the geometry. Depth ranges: with `range_kind = "depth"` the residual is the
//!   converted distance's, `(r − b) / cos φ − r̂` (the bias weighted by the secant); with
//!   `"depth_exact"` it is the depth's, `r − b − r̂ cos φ̂` with φ̂ the predicted bearing in
//!   the sensor frame, so `σ_r` and `b` are fitted in depth. The two are compared by the
//!   log-density of the readings as recorded ([`MeasurementFit::readings_log_likelihood`]).
//! * **A bearing error common to a frame** (`fit_common_bearing`, `--common-bearing`). At the
//!   geometry above, the bearing residuals are grouped by frame and `(σ_φ, τ)` of the model
//!   `e_i = c + n_i` (`c ~ N(0, τ²)` shared by the frame's detections, `n_i ~ N(0, σ_φ²)`)
//!   maximise the frames' joint likelihood (closed form; see [`CommonBearingFit`]). The
//!   independent model is the case `τ = 0`, so the two are compared by the likelihood ratio.
//! * **Motion.** Over the intervals the filter uses (consecutive frame times minus the latency,
//!   optionally merged to at least `window` seconds) the commanded increment — the velocity
//!   commands scaled by `(k_v, k_ω)` and integrated exactly, or the odometry poses' increment
//!   scaled the same way — is decomposed into `(δrot1, δtrans, δrot2)` and compared with the
//!   true increment. The residuals of the two components the truth determines well, the
//!   translation `e_t = δ̂trans − δtrans` and the heading change `e_θ = Δθ̂ − Δθ`, are Gaussian
//!   under the odometry model with variances (growth `g(x) = |x|` linear, `x²` quadratic)
//!   ```text
//!   var e_t = α3 g(δtrans) + α4 (g(δrot1) + g(δrot2))
//!   var e_θ = σ1² + σ2² = α1 (g(δrot1) + g(δrot2)) + 2 α2 g(δtrans)
//!   ```
//!   and `(k_v, k_ω, ln α1..ln α4)` maximise their joint likelihood. The split of a heading
//!   error between δrot1 and δrot2 is not used: for the millimetre increments of a 4 Hz camera
//!   the direction of the true displacement, hence the true δrot1, is dominated by the ground
//!   truth's own jitter.
//!
//! # Why the window
//! The odometry model treats the noise of successive intervals as independent. Real command
//! errors are correlated over seconds (a wheel slips for a while); fitted over one-frame
//! intervals the α then predict too little spread over the seconds between informative
//! detections. Merging intervals to `window` seconds fits the α to the spread over that horizon
//! (the linear law makes α comparable across interval lengths).
//!
//! # Multi-horizon (composite) likelihood (`horizons`, `--horizons 1,2,5,10,20,40`)
//! A second answer to the same problem, which keeps the frame intervals. Besides each frame
//! interval's residual, the likelihood takes, for every horizon `h` and from every interval,
//! the residual summed over the shortest run of consecutive intervals lasting at least `h`
//! (overlapping spans; `horizon_spans`). Under the model the interval errors are
//! independent, so a span's residual is Gaussian with the *sum* of its intervals' covariances
//! (still linear in the α). The fit maximises the sum of all these log-densities: a
//! *composite* likelihood (Lindsay 1988; Varin, Reid & Firth 2011), which treats its terms
//! as independent although they are not. It is a standard estimator when the joint model is
//! misspecified in its correlation, as here: the parameters are fitted to the spread at every
//! horizon at once, not only at the shortest. Its value is not a likelihood of the data, so it
//! is comparable only between fits with the same horizons, and its likelihood-ratio (or BIC)
//! is not χ²-calibrated: a choice by it needs a margin well beyond the penalty. With horizons
//! the translation residual is signed (`span_rows`). The estimate assumes the commands do
//! not react to the true errors within a span (open-loop driving, or steering from the
//! robot's own odometry); a controller steering from the true pose biases it (see the test
//! `multi_horizon_fit_recovers_simulated_alphas`).

use super::config::{Growth, MotionKind, RangeKind, RunConfig};
use mcl_data::{CommandIntegrator, Controls, Dataset, GroundTruthTrack, VelocityCommand};
use mcl_geometry::{DMat3, DVec3, Pose2, angle_diff};
use mcl_sampling::{OdometryControl, VelocityControl, VelocityModel, VelocityNoise};
use serde::Serialize;
use std::fmt;

/// Ground-truth gaps longer than this (s) are not interpolated over for a residual.
const TRUTH_MAX_GAP: f64 = 0.5;

/// Options of a calibration.
#[derive(Clone, Debug, PartialEq)]
pub struct CalibrateOptions {
    /// Fit the sensor latency (else keep the base config's).
    pub fit_latency: bool,
    /// Fit the sensor mounting pose (else keep the base config's).
    pub fit_mount: bool,
    /// Fit the odometry scale `(k_v, k_ω)` (else keep the base config's).
    pub fit_scale: bool,
    /// Fit a separate `k_ω` for right turns (`motion.scale_right_turn`); needs `fit_scale`.
    pub fit_turn_asymmetry: bool,
    /// Fit the time constant of a first-order lag between the velocity commands and the
    /// motion (`motion.command_lag`), jointly with the scale; needs `fit_scale` and velocity
    /// commands. Else the base config's lag is kept.
    pub fit_command_lag: bool,
    /// Shortest motion interval (s): consecutive frame intervals are merged until at least
    /// this long. 0 = one interval per frame.
    pub window: f64,
    /// Which motion model to fit and put in the config.
    pub motion_model: MotionChoice,
    /// Horizons (s) of the multi-horizon (composite) motion likelihood (`--horizons`): besides
    /// the frame intervals, the residuals summed over the overlapping spans of consecutive
    /// intervals that first reach each horizon enter the likelihood (see `horizon_spans`).
    /// Empty = the frame intervals only (today's fit, bit for bit). Each must be finite and
    /// above 0.
    pub horizons: Vec<f64>,
    /// Also fit a bearing error common to the detections of a frame (`--common-bearing`):
    /// after the geometry fit, `(σ_φ, τ)` of the model `e_i = c + n_i`, `c ~ N(0, τ²)` shared
    /// by a frame's detections, `n_i ~ N(0, σ_φ²)` independent, by maximum likelihood of the
    /// bearing residuals grouped by frame (see [`CommonBearingFit`]); they go into
    /// `measurement.sigma_bearing` and `measurement.common_bearing`. Needs the base config's
    /// `measurement.robust = 0`. When false (the default) the fit is today's, bit for bit, and
    /// the config's `measurement.common_bearing` is set to 0: the fitted σ_φ is then the
    /// whole bearing noise of the independent model.
    pub fit_common_bearing: bool,
}

/// Which motion model `mcl calibrate` fits (`--motion-model`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum MotionChoice {
    /// The odometry model over the commanded increments (the default, today's behaviour).
    #[default]
    Odometry,
    /// The velocity model over the held commands (needs velocity commands).
    Velocity,
    /// Fit both (with velocity commands) and keep the one with the higher likelihood of the
    /// residuals. Both have the same number of free parameters, so this is also the BIC choice.
    Best,
}

impl Default for CalibrateOptions {
    fn default() -> Self {
        Self {
            fit_latency: true,
            fit_mount: true,
            fit_scale: true,
            fit_turn_asymmetry: false,
            fit_command_lag: false,
            window: 0.0,
            motion_model: MotionChoice::Odometry,
            horizons: Vec::new(),
            fit_common_bearing: false,
        }
    }
}

/// The fitted measurement model.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MeasurementFit {
    /// Detections used.
    pub detections: usize,
    /// σ_r (m).
    pub sigma_range: f64,
    /// σ_φ (rad): of the chosen bearing model, i.e. with
    /// [`CalibrateOptions::fit_common_bearing`] the independent part
    /// ([`CommonBearingFit::sigma_bearing`]), else the whole bearing noise.
    pub sigma_bearing: f64,
    /// Range bias b (m), subtracted from measured ranges.
    pub range_bias: f64,
    /// Latency L (s).
    pub latency: f64,
    /// `robot_from_sensor` `(x, y, θ)`.
    pub robot_from_sensor: [f64; 3],
    /// Mean log-likelihood per detection at the optimum, in the model's own space (for
    /// `range_kind = "depth"` the density of the converted distance `(d − b) / cos φ`), under
    /// the chosen bearing model: with [`CalibrateOptions::fit_common_bearing`] the common
    /// model's (the frames' joint bearing densities, summed, divided by the detections), else
    /// the independent model's. The independent model's figure is then in
    /// [`CommonBearingFit::independent_mean_log_likelihood`].
    pub mean_log_likelihood: f64,
    /// Mean log-density per detection of the readings as recorded, `(range, bearing)`: the
    /// figure to compare range kinds by. It equals [`MeasurementFit::mean_log_likelihood`]
    /// (the same bearing model) except for `range_kind = "depth"`, whose distance density is
    /// taken back to the depth reading by the Jacobian `|∂r/∂d| = 1 / cos φ`:
    /// `+ mean(−ln cos φ)`.
    pub readings_log_likelihood: f64,
    /// The common bearing error's fit, with [`CalibrateOptions::fit_common_bearing`]; else
    /// `None`.
    pub common_bearing: Option<CommonBearingFit>,
    /// Quantiles 5, 25, 50, 75, 95 % of the range residual `r − b − r̂` (m) at the optimum (in
    /// the model's space: for `"depth_exact"` the depth residual `d − b − r̂ cos φ̂`).
    pub range_residual_quantiles: [f64; 5],
    /// The same for the bearing residual (rad).
    pub bearing_residual_quantiles: [f64; 5],
}

/// The fit of a bearing error common to a frame (`--common-bearing`), at the geometry
/// (latency, mount) of the independent fit.
///
/// Within a frame the bearing residuals are `e_i = c + n_i`, `c ~ N(0, τ²)` shared by the
/// frame's `k` detections and `n_i ~ N(0, σ²)` independent. Marginalising `c`, with
/// `S1 = Σ e_i` and `S2 = Σ e_i²`, a frame's joint log-density is
/// ```text
/// ln p = −(k/2) ln(2πσ²) − ½ ln(1 + kτ²/σ²) − (S2 − τ² S1² / (σ² + kτ²)) / (2σ²)
/// ```
/// For a fixed ratio `ρ = τ²/σ²` the ML `σ²` is `Q(ρ) / n`, `Q(ρ) = Σ_f (S2 − ρ S1² / (1 +
/// kρ))` and `n` the detections, so the fit is a 1-D search over `ρ ≥ 0` (a log grid, refined
/// by golden section, and `ρ = 0` itself: an optimum on the boundary gives `τ = 0` exactly,
/// the independent model). The two models are nested (`τ = 0`), one parameter apart: under
/// the independent model `2 ×` [`CommonBearingFit::log_likelihood_ratio`] is asymptotically
/// `½ χ²₀ + ½ χ²₁` (the boundary), so 2.71 is its 5 % point and 9.55 its 0.1 % point.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CommonBearingFit {
    /// Frames with at least one residual (the groups of the likelihood).
    pub frames: usize,
    /// Frames with two or more residuals: only these separate τ from σ.
    pub multi_detection_frames: usize,
    /// σ (rad): the bearing noise independent between a frame's detections.
    pub sigma_bearing: f64,
    /// τ (rad): the bearing error common to a frame's detections; 0 if the optimum is at the
    /// boundary.
    pub common_bearing: f64,
    /// σ_φ (rad) of the independent model at the same geometry (the RMS bearing residual).
    pub independent_sigma_bearing: f64,
    /// Mean log-likelihood per detection under the independent bearing model (range term
    /// included, as [`MeasurementFit::mean_log_likelihood`]), at the same geometry.
    pub independent_mean_log_likelihood: f64,
    /// The log-likelihood ratio, common over independent model, in nats summed over all the
    /// detections: `detections × (mean_log_likelihood − independent_mean_log_likelihood)`,
    /// ≥ 0. Only the bearing term differs.
    pub log_likelihood_ratio: f64,
}

/// The fitted motion model.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MotionFit {
    /// The model fitted.
    pub model: MotionKind,
    /// Intervals used.
    pub intervals: usize,
    /// Free parameters of the fit (α, scales, lag), for a BIC comparison.
    pub parameters: usize,
    /// α1..α4 for the growth law of the base config (odometry), or α1..α6 (velocity; α5 =
    /// α6 = 0, see [`calibrate`]).
    pub alphas: Vec<f64>,
    /// `(k_v, k_ω)`.
    pub scale: [f64; 2],
    /// `k_ω` for right turns, if fitted separately.
    pub scale_right_turn: Option<f64>,
    /// The command lag's time constant (s): fitted, or the base config's.
    pub command_lag: f64,
    /// Mean log-likelihood per interval at the optimum. With horizons it is the composite
    /// likelihood's mean per term (every interval and every span counted once), and
    /// [`MotionFit::horizons`] has it per horizon.
    pub mean_log_likelihood: f64,
    /// The composite likelihood per horizon at the optimum: the frame intervals first, then
    /// each of [`CalibrateOptions::horizons`]. Empty without horizons.
    pub horizons: Vec<HorizonFit>,
}

/// One horizon's part of the composite motion likelihood at the optimum.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct HorizonFit {
    /// The horizon (s); 0 for the frame intervals themselves.
    pub horizon: f64,
    /// Spans (residuals) of this horizon.
    pub spans: usize,
    /// Mean log-likelihood per span.
    pub mean_log_likelihood: f64,
    /// Mean of `e_t² / var e_t` and of `e_θ² / var e_θ` over the spans (the model's variances,
    /// floored as in the likelihood): both 1 if the model's spread is right at this horizon.
    /// A ratio that grows with the horizon is error with memory, which the sum of
    /// independent interval variances cannot follow.
    pub mean_squared_z: [f64; 2],
}

/// A calibration: the fits and the config built from them.
#[derive(Clone, Debug, PartialEq)]
pub struct Calibration {
    /// The measurement fit.
    pub measurement: MeasurementFit,
    /// The motion fit that went into the config.
    pub motion: MotionFit,
    /// Every motion model fitted, the chosen one included (two with [`MotionChoice::Best`]).
    pub motion_candidates: Vec<MotionFit>,
    /// The base config with the fitted values in place.
    pub config: RunConfig,
}

/// Why a calibration failed.
#[derive(Debug)]
#[non_exhaustive]
pub enum CalibrateError {
    /// The dataset has no ground truth.
    NoGroundTruth,
    /// Too few residuals of a kind to fit (`what`: "detections" or "intervals").
    TooFew {
        /// What was counted.
        what: &'static str,
        /// How many there were.
        found: usize,
        /// How many are needed.
        needed: usize,
    },
    /// The options or base config are unusable.
    Config {
        /// The option or config key.
        key: String,
        /// What is wrong.
        message: String,
    },
    /// The dataset is invalid.
    Data(mcl_data::Error),
}

impl fmt::Display for CalibrateError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::NoGroundTruth => write!(
                f,
                "the dataset has no ground truth: calibration fits residuals against it"
            ),
            Self::TooFew {
                what,
                found,
                needed,
            } => write!(
                f,
                "only {found} {what} with ground truth; at least {needed} are needed"
            ),
            Self::Config { key, message } => write!(f, "{key}: {message}"),
            Self::Data(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for CalibrateError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Self::Data(e) => Some(e),
            _ => None,
        }
    }
}

/// Fewest detections for the measurement fit (7 parameters).
pub const MIN_DETECTIONS: usize = 30;
/// Fewest motion intervals for the motion fit (6 parameters).
pub const MIN_INTERVALS: usize = 30;
/// Fewest frames with two or more detections for the common bearing fit
/// ([`CalibrateOptions::fit_common_bearing`]): only these separate τ from σ.
pub const MIN_MULTI_DETECTION_FRAMES: usize = 10;

/// Calibrates `dataset` (which must have ground truth), starting from `base`.
///
/// # Errors
/// [`CalibrateError`]: no ground truth, too few residuals, an invalid dataset or option.
pub fn calibrate(
    dataset: &Dataset,
    base: &RunConfig,
    options: &CalibrateOptions,
) -> Result<Calibration, CalibrateError> {
    base.validate().map_err(|e| CalibrateError::Config {
        key: e.key,
        message: e.message,
    })?;
    if !(options.window.is_finite() && options.window >= 0.0) {
        return Err(CalibrateError::Config {
            key: "--window".into(),
            message: format!("{}; must be finite and ≥ 0 (s)", options.window),
        });
    }
    if let Some(h) = options
        .horizons
        .iter()
        .find(|h| !(h.is_finite() && **h > 0.0))
    {
        return Err(CalibrateError::Config {
            key: "--horizons".into(),
            message: format!("{h}; every horizon must be a finite number of seconds > 0"),
        });
    }
    if options.fit_common_bearing && base.measurement.robust > 0.0 {
        return Err(CalibrateError::Config {
            key: "--common-bearing".into(),
            message: format!(
                "needs measurement.robust = 0 in the base config (it is {}): a common bearing \
                 error cannot be combined with the robust mixture",
                base.measurement.robust
            ),
        });
    }
    dataset.validate().map_err(CalibrateError::Data)?;
    let truth = match &dataset.ground_truth {
        Some(gt) if !gt.is_empty() => {
            GroundTruthTrack::new(gt, TRUTH_MAX_GAP).map_err(CalibrateError::Data)?
        }
        _ => return Err(CalibrateError::NoGroundTruth),
    };
    let measurement = fit_measurement(dataset, &truth, base, options)?;
    let kinds: &[MotionKind] = match (options.motion_model, &dataset.controls) {
        (MotionChoice::Odometry, _) => &[MotionKind::Odometry],
        (MotionChoice::Velocity, Controls::Velocity(_)) => &[MotionKind::Velocity],
        (MotionChoice::Velocity, _) => {
            return Err(CalibrateError::Config {
                key: "--motion-model".into(),
                message:
                    "the velocity model needs velocity commands; this dataset has odometry poses"
                        .into(),
            });
        }
        (MotionChoice::Best, Controls::Velocity(_)) => {
            &[MotionKind::Odometry, MotionKind::Velocity]
        }
        (MotionChoice::Best, _) => &[MotionKind::Odometry],
    };
    let mut motion_candidates = Vec::new();
    for &kind in kinds {
        motion_candidates.push(fit_motion(
            dataset,
            &truth,
            base,
            options,
            measurement.latency,
            kind,
        )?);
    }
    // Equal parameter counts (checked): the higher likelihood is also the lower BIC.
    let motion = motion_candidates
        .iter()
        .max_by(|a, b| {
            (a.mean_log_likelihood - bic_penalty(a))
                .total_cmp(&(b.mean_log_likelihood - bic_penalty(b)))
        })
        .cloned()
        .ok_or(CalibrateError::NoGroundTruth)?;
    let mut config = base.clone();
    config.measurement.sigma_range = measurement.sigma_range;
    config.measurement.sigma_bearing = measurement.sigma_bearing;
    config.measurement.common_bearing = measurement
        .common_bearing
        .as_ref()
        .map_or(0.0, |c| c.common_bearing);
    config.measurement.range_bias = measurement.range_bias;
    config.measurement.latency = measurement.latency;
    config.measurement.robot_from_sensor = measurement.robot_from_sensor;
    config.motion.model = motion.model;
    config.motion.alphas = motion.alphas.clone();
    config.motion.scale = motion.scale;
    config.motion.scale_right_turn = motion.scale_right_turn;
    config.motion.command_lag = motion.command_lag;
    config.validate().map_err(|e| CalibrateError::Config {
        key: e.key,
        message: format!("the fitted value is unusable: {}", e.message),
    })?;
    Ok(Calibration {
        measurement,
        motion,
        motion_candidates,
        config,
    })
}

/// BIC's penalty per interval, `k ln n / (2 n)`, on the scale of a mean log-likelihood.
pub fn bic_penalty(fit: &MotionFit) -> f64 {
    let n = fit.intervals.max(1) as f64;
    fit.parameters as f64 * n.ln() / (2.0 * n)
}

/// One detection of a known landmark: frame index and time, landmark position, measurement.
struct Obs {
    frame: usize,
    t: f64,
    lx: f64,
    ly: f64,
    r: f64,
    phi: f64,
}

/// Residuals `(r − r̂, φ − φ̂)` (no bias) for latency `lat` and mount `m`; `None` where the
/// truth is unknown at the time. With `frames`, the frame index of each residual is written
/// there too, in the same order.
fn residuals(
    obs: &[Obs],
    truth: &GroundTruthTrack,
    lat: f64,
    m: &Pose2,
    kind: RangeKind,
    out: &mut Vec<[f64; 3]>,
    mut frames: Option<&mut Vec<usize>>,
) {
    out.clear();
    if let Some(f) = frames.as_deref_mut() {
        f.clear();
    }
    for o in obs {
        let Some(g) = truth.at(o.t - lat) else {
            continue;
        };
        if g.flagged {
            continue;
        }
        let s = g.pose.compose(m);
        let (dx, dy) = (o.lx - s.x(), o.ly - s.y());
        let r_hat = dx.hypot(dy);
        // The filter's range is (r − b) / c with c = cos φ for a "depth" reading, 1 otherwise
        // (pipeline::model_range): its residual is (r / c − r̂) − b / c, so the third entry
        // is w = 1 / c, the bias's coefficient. A "depth_exact" reading is compared with the
        // predicted depth r̂ cos φ̂ = dx cos θ + dy sin θ, bias coefficient 1.
        let (w, predicted) = match kind {
            RangeKind::Euclidean => (1.0, r_hat),
            RangeKind::Depth => (1.0 / o.phi.cos().max(0.1), r_hat),
            RangeKind::DepthExact => {
                let (sn, c) = s.theta().sin_cos();
                (1.0, dx * c + dy * sn)
            }
        };
        out.push([
            o.r * w - predicted,
            angle_diff(o.phi, angle_diff(dy.atan2(dx), s.theta())),
            w,
        ]);
        if let Some(f) = frames.as_deref_mut() {
            f.push(o.frame);
        }
    }
}

/// One frame's bearing residuals, summarised: count `k`, `S1 = Σ e_i`, `S2 = Σ e_i²`.
#[derive(Clone, Copy, Debug, PartialEq)]
struct FrameBearings {
    k: usize,
    s1: f64,
    s2: f64,
}

/// Groups the bearing residuals `res[j][1]` by their frame `frames[j]` (consecutive runs of
/// one index: the residuals come in frame order).
fn frame_bearings(res: &[[f64; 3]], frames: &[usize]) -> Vec<FrameBearings> {
    let mut out: Vec<FrameBearings> = Vec::new();
    let mut last = None;
    for (r, &f) in res.iter().zip(frames) {
        let e = r[1];
        match out.last_mut() {
            Some(g) if last == Some(f) => {
                g.k += 1;
                g.s1 += e;
                g.s2 += e * e;
            }
            _ => out.push(FrameBearings {
                k: 1,
                s1: e,
                s2: e * e,
            }),
        }
        last = Some(f);
    }
    out
}

/// One frame's joint log-density of its bearing residuals under the common-error model
/// (independent σ, common τ; see [`CommonBearingFit`]):
/// `−(k/2) ln(2πσ²) − ½ ln(1 + kτ²/σ²) − (S2 − τ² S1² / (σ² + kτ²)) / (2σ²)`.
fn frame_bearing_log_likelihood(g: &FrameBearings, sigma: f64, tau: f64) -> f64 {
    let (s2, t2, k) = (sigma * sigma, tau * tau, g.k as f64);
    -0.5 * k * (std::f64::consts::TAU * s2).ln()
        - 0.5 * (k * t2 / s2).ln_1p()
        - (g.s2 - t2 * g.s1 * g.s1 / (s2 + k * t2)) / (2.0 * s2)
}

/// `Q(ρ) = Σ_f (S2 − ρ S1² / (1 + kρ))`: `n σ̂²` at the ratio `ρ = τ²/σ²`.
fn common_q(groups: &[FrameBearings], rho: f64) -> f64 {
    groups
        .iter()
        .map(|g| g.s2 - rho * g.s1 * g.s1 / (1.0 + g.k as f64 * rho))
        .sum()
}

/// The profile log-likelihood of the bearings at the ratio `ρ = τ²/σ²`, σ² at its ML value
/// `Q(ρ) / n`: `−(n/2) (ln(2π Q/n) + 1) − ½ Σ_f ln(1 + kρ)`.
fn common_profile(groups: &[FrameBearings], n: usize, rho: f64) -> f64 {
    let n = n as f64;
    let q = (common_q(groups, rho) / n).max(f64::MIN_POSITIVE);
    -0.5 * n * ((std::f64::consts::TAU * q).ln() + 1.0)
        - 0.5
            * groups
                .iter()
                .map(|g| (g.k as f64 * rho).ln_1p())
                .sum::<f64>()
}

/// The ML `(σ, τ)` of the common-error model over `groups` (`n` residuals in all): the ratio
/// `ρ = τ²/σ²` on a log grid from 1e-6 to 1e6 (steps of 0.1 in ln ρ), the best point refined by
/// golden section between its neighbours, against `ρ = 0` (τ = 0, the independent model),
/// which is kept unless beaten. Returns `(σ, τ, log-likelihood of the bearings)`.
fn fit_common(groups: &[FrameBearings], n: usize) -> (f64, f64, f64) {
    let f = |lr: f64| common_profile(groups, n, lr.exp());
    let (lo, hi, h) = (1e-6f64.ln(), 1e6f64.ln(), 0.1);
    let steps = ((hi - lo) / h).ceil() as usize;
    let grid: Vec<f64> = (0..=steps).map(|i| lo + i as f64 * h).collect();
    let vals: Vec<f64> = grid.iter().map(|&x| f(x)).collect();
    let i = (0..vals.len())
        .max_by(|&a, &b| vals[a].total_cmp(&vals[b]))
        .unwrap_or(0);
    // Golden section for the maximum on [a, b].
    let (mut a, mut b) = (grid[i.saturating_sub(1)], grid[(i + 1).min(steps)]);
    let r = 0.5 * (5f64.sqrt() - 1.0);
    let (mut c, mut d) = (b - r * (b - a), a + r * (b - a));
    let (mut fc, mut fd) = (f(c), f(d));
    while b - a > 1e-10 {
        if fc > fd {
            (b, d, fd) = (d, c, fc);
            c = b - r * (b - a);
            fc = f(c);
        } else {
            (a, c, fc) = (c, d, fd);
            d = a + r * (b - a);
            fd = f(d);
        }
    }
    let (mut rho, mut best) = (0.0, common_profile(groups, n, 0.0));
    for (x, v) in [(grid[i], vals[i]), (c, fc), (d, fd)] {
        if v > best {
            (rho, best) = (x.exp(), v);
        }
    }
    let s2 = (common_q(groups, rho) / n as f64).max(f64::MIN_POSITIVE);
    (s2.sqrt(), (rho * s2).sqrt(), best)
}

/// `(mean, variance)` of a slice.
fn mean_var(v: impl Iterator<Item = f64> + Clone) -> (f64, f64) {
    let (mut n, mut s) = (0usize, 0.0);
    for x in v.clone() {
        n += 1;
        s += x;
    }
    let mean = s / n.max(1) as f64;
    let var = v.map(|x| (x - mean) * (x - mean)).sum::<f64>() / n.max(1) as f64;
    (mean, var)
}

fn quantiles(mut v: Vec<f64>) -> [f64; 5] {
    v.sort_by(f64::total_cmp);
    let q = |p: f64| {
        if v.is_empty() {
            f64::NAN
        } else {
            v[((v.len() - 1) as f64 * p).round() as usize]
        }
    };
    [q(0.05), q(0.25), q(0.5), q(0.75), q(0.95)]
}

/// −ln N per residual pair for the profile (ML bias and σ for this geometry): with
/// σ² = mean squared deviation, the mean −ln L is ln(2π σ_r σ_φ) + 1. For Euclidean ranges
/// and exact depths (w = 1) the bias is the mean residual; for `"depth"` readings the
/// residual is `u − b w`, and least squares gives `b = Σ u w / Σ w²`.
fn profile_nll(res: &[[f64; 3]], kind: RangeKind) -> (f64, f64, f64, f64) {
    let (b, vr) = match kind {
        RangeKind::Euclidean | RangeKind::DepthExact => mean_var(res.iter().map(|p| p[0])),
        RangeKind::Depth => {
            let (uw, ww) = res
                .iter()
                .fold((0.0, 0.0), |(a, c), p| (a + p[0] * p[2], c + p[2] * p[2]));
            let b = uw / ww.max(f64::MIN_POSITIVE);
            let v = res
                .iter()
                .map(|p| (p[0] - b * p[2]) * (p[0] - b * p[2]))
                .sum::<f64>()
                / res.len().max(1) as f64;
            (b, v)
        }
    };
    // The bearing residual has no bias term in the model (a yaw offset is the mount's θ).
    let vb = res.iter().map(|p| p[1] * p[1]).sum::<f64>() / res.len().max(1) as f64;
    let (sr, sb) = (vr.sqrt().max(1e-9), vb.sqrt().max(1e-9));
    ((std::f64::consts::TAU * sr * sb).ln() + 1.0, b, sr, sb)
}

fn fit_measurement(
    dataset: &Dataset,
    truth: &GroundTruthTrack,
    base: &RunConfig,
    options: &CalibrateOptions,
) -> Result<MeasurementFit, CalibrateError> {
    let mut obs = Vec::new();
    for (frame, f) in dataset.frames.iter().enumerate() {
        for d in &f.detections {
            let Some(id) = d.landmark_id else { continue };
            let Some(l) = dataset.landmarks.iter().find(|l| l.id == id) else {
                continue;
            };
            obs.push(Obs {
                frame,
                t: f.t,
                lx: l.x,
                ly: l.y,
                r: d.range,
                phi: d.bearing,
            });
        }
    }
    let m0 = base.measurement.robot_from_sensor;
    let kind = base.measurement.range_kind;
    let lat0 = base.measurement.latency;
    let mut res = Vec::with_capacity(obs.len());
    // Parameters: [latency, m_x, m_y, m_θ]; the bias and σ are profiled out in closed form.
    let unpack = |p: &[f64]| -> (f64, Pose2) {
        let lat = if options.fit_latency { p[0] } else { lat0 };
        let m = if options.fit_mount {
            [p[1], p[2], p[3]]
        } else {
            m0
        };
        (lat, Pose2::new_unchecked(m[0], m[1], m[2]))
    };
    let n_all = obs.len();
    let mut objective = |p: &[f64]| -> f64 {
        let (lat, m) = unpack(p);
        let penalty = if lat < 0.0 { 1e3 * lat * lat } else { 0.0 };
        residuals(&obs, truth, lat.max(0.0), &m, kind, &mut res, None);
        // Fewer usable residuals at a larger latency must not look better: require most.
        if res.len() < MIN_DETECTIONS || res.len() * 10 < n_all * 9 {
            return f64::INFINITY;
        }
        profile_nll(&res, kind).0 + penalty
    };
    let start = [lat0.max(0.02), m0[0], m0[1], m0[2]];
    let step = [0.03, 0.05, 0.05, 0.02];
    let best = if options.fit_latency || options.fit_mount {
        nelder_mead(&mut objective, &start, &step, 1e-10, 2000)
    } else {
        start.to_vec()
    };
    let (lat, m) = unpack(&best);
    let lat = lat.max(0.0);
    let mut frames = Vec::with_capacity(obs.len());
    residuals(&obs, truth, lat, &m, kind, &mut res, Some(&mut frames));
    if res.len() < MIN_DETECTIONS {
        return Err(CalibrateError::TooFew {
            what: "detections of known landmarks",
            found: res.len(),
            needed: MIN_DETECTIONS,
        });
    }
    let (nll, b, sr, sb) = profile_nll(&res, kind);
    // ln |∂r/∂d| = ln w: 0 unless the reading was converted (w = 1 / cos φ).
    let jacobian = res.iter().map(|p| p[2].ln()).sum::<f64>() / res.len() as f64;
    let n = res.len();
    let (mut sigma_bearing, mut ll, mut common_bearing) = (sb, -nll, None);
    if options.fit_common_bearing {
        let groups = frame_bearings(&res, &frames);
        let multi = groups.iter().filter(|g| g.k >= 2).count();
        if multi < MIN_MULTI_DETECTION_FRAMES {
            return Err(CalibrateError::TooFew {
                what: "frames with two or more detections of known landmarks (--common-bearing)",
                found: multi,
                needed: MIN_MULTI_DETECTION_FRAMES,
            });
        }
        let (sigma, tau, _) = fit_common(&groups, n);
        // The bearing term per detection: the independent model's is −(½ ln(2π σ_φ²) + ½)
        // at its ML σ_φ (part of the profile's nll); the common model's is the sum of the
        // frames' joint densities, by the formula, over the detections.
        let sigma = sigma.max(1e-9);
        let bearing_indep = -(0.5 * (std::f64::consts::TAU * sb * sb).ln() + 0.5);
        let bearing_common = groups
            .iter()
            .map(|g| frame_bearing_log_likelihood(g, sigma, tau))
            .sum::<f64>()
            / n as f64;
        let independent = -nll;
        ll = independent - bearing_indep + bearing_common;
        sigma_bearing = sigma;
        common_bearing = Some(CommonBearingFit {
            frames: groups.len(),
            multi_detection_frames: multi,
            sigma_bearing: sigma,
            common_bearing: tau,
            independent_sigma_bearing: sb,
            independent_mean_log_likelihood: independent,
            log_likelihood_ratio: n as f64 * (ll - independent),
        });
    }
    Ok(MeasurementFit {
        detections: n,
        sigma_range: sr,
        sigma_bearing,
        range_bias: b,
        latency: lat,
        robot_from_sensor: [m.x(), m.y(), m.theta()],
        mean_log_likelihood: ll,
        readings_log_likelihood: ll + jacobian,
        range_residual_quantiles: quantiles(res.iter().map(|p| p[0] - b * p[2]).collect()),
        bearing_residual_quantiles: quantiles(res.iter().map(|p| p[1]).collect()),
        common_bearing,
    })
}

/// One motion interval: the true increment's `(δtrans, Δθ)` and displacement `(x, y)` in
/// the frame of its start.
struct Interval {
    t_a: f64,
    t_b: f64,
    true_trans: f64,
    true_dtheta: f64,
    true_xy: (f64, f64),
}

/// Where the commanded increments come from.
enum Source {
    Commands,
    Poses(GroundTruthTrack),
}

fn growth(g: Growth, x: f64) -> f64 {
    match g {
        Growth::Linear => x.abs(),
        Growth::Quadratic => x * x,
    }
}

/// `−ln N(e; 0, v)`.
#[cfg(test)]
fn nll_normal(e: f64, v: f64) -> f64 {
    0.5 * ((std::f64::consts::TAU * v).ln() + e * e / v)
}

/// Variance floor of a motion residual (m² or rad²): a zero commanded motion still has the
/// truth's own jitter (0.1 mm², (1e-4 rad)²).
const MOTION_VARIANCE_FLOOR: f64 = 1e-8;

/// `−ln N(e; 0, S)` for the residual `e = (e_t, e_θ)` and `S = [[s_tt, s_tθ], [s_tθ, s_θθ]]`
/// given as `[s_tt, s_tθ, s_θθ]`. The variances are floored at [`MOTION_VARIANCE_FLOOR`] and
/// the correlation is kept within ±0.99. With `s_tθ = 0` it is the sum of the two scalar
/// `−ln N` (the odometry model's residuals are independent).
fn nll_normal2(e: [f64; 2], s: [f64; 3]) -> f64 {
    let a = s[0].max(MOTION_VARIANCE_FLOOR);
    let c = s[2].max(MOTION_VARIANCE_FLOOR);
    let lim = 0.99 * (a * c).sqrt();
    let b = s[1].clamp(-lim, lim);
    let det = a * c - b * b;
    let quad = (c * e[0] * e[0] - 2.0 * b * e[0] * e[1] + a * e[1] * e[1]) / det;
    (std::f64::consts::TAU).ln() + 0.5 * det.ln() + 0.5 * quad
}

/// The residual covariance of one interval is linear in the α: `S(α) = Σ_k α_k B_k`. This
/// holds the residual `(e_t, e_θ)` and the four `B_k` as `[s_tt, s_tθ, s_θθ]`. A span of
/// consecutive intervals has the same form: its residual and its `B_k` are the sums of its
/// intervals' (`span_rows`).
type IntervalBasis = [f64; 14];

/// The odometry model's `B_k` for one commanded increment `u`, as `[s_tt, s_tθ, s_θθ]`:
/// `var e_t = α3 g(δtrans) + α4 (g(δrot1) + g(δrot2))`, `var e_θ = α1 (g(δrot1) + g(δrot2))
/// + 2 α2 g(δtrans)`, independent.
fn odometry_basis(g: Growth, u: &OdometryControl) -> [[f64; 3]; 4] {
    let (r1, r2) = u.noise_rotations();
    let (gr, gt) = (growth(g, r1) + growth(g, r2), growth(g, u.trans()));
    [
        [0.0, 0.0, gr],
        [0.0, 0.0, 2.0 * gt],
        [gt, 0.0, 0.0],
        [gr, 0.0, 0.0],
    ]
}

/// The spans of the multi-horizon likelihood: for each horizon `h` (s), from every interval
/// `i`, the shortest run `[i, j)` of consecutive, contiguous intervals (each starting where
/// the previous ended, so no truth gap inside) that lasts at least `h`. Starts whose run ends
/// before reaching `h` have no span. `intervals` are `(t_a, t_b)`; returns the index ranges
/// per horizon, in the order of `horizons`.
///
/// The spans of one horizon overlap (one per start), and those of different horizons nest.
/// The likelihood summed over them is a *composite* likelihood (Lindsay 1988; Varin, Reid &
/// Firth 2011): each term is a correct marginal density under the model, their dependence is
/// ignored. Maximising it is a consistent estimator when the model holds, and under a
/// misspecified correlation (the real command errors are correlated over seconds, the model's
/// are not) it fits the α and the scale to the spread at every horizon at once instead of
/// only the shortest.
fn horizon_spans(intervals: &[(f64, f64)], horizons: &[f64]) -> Vec<Vec<(usize, usize)>> {
    // End (exclusive) of the contiguous run that holds each interval.
    let n = intervals.len();
    let mut run_end = vec![n; n];
    for i in (0..n.saturating_sub(1)).rev() {
        let contiguous = (intervals[i + 1].0 - intervals[i].1).abs() <= 1e-9;
        run_end[i] = if contiguous { run_end[i + 1] } else { i + 1 };
    }
    horizons
        .iter()
        .map(|&h| {
            let mut spans = Vec::new();
            let mut j = 0;
            for i in 0..n {
                // j only moves forward with i within a run; restart it at a new run.
                j = j.max(i + 1).min(run_end[i]);
                while j < run_end[i] && intervals[j - 1].1 - intervals[i].0 < h {
                    j += 1;
                }
                if intervals[j - 1].1 - intervals[i].0 >= h {
                    spans.push((i, j));
                }
            }
            spans
        })
        .collect()
}

/// The translation residual of a span is the sum of its intervals' *signed* residuals (the
/// true displacement projected on the commanded direction, minus the commanded δtrans), which
/// has mean 0 under the model even for moves smaller than the noise; with horizons the
/// frame intervals use it too. (The frame-to-frame fit without horizons keeps the chord's
/// length, as before.)
///
/// The rows of `spans` over the interval rows `rows`: each the sum of its intervals' residuals
/// and covariance bases, the odometry model's (or velocity model's) variance of a sum of
/// independent interval errors. By prefix sums.
fn span_rows(rows: &[IntervalBasis], spans: &[(usize, usize)], out: &mut Vec<IntervalBasis>) {
    let mut prefix = Vec::with_capacity(rows.len() + 1);
    let mut acc = [0.0; 14];
    prefix.push(acc);
    for r in rows {
        for (a, v) in acc.iter_mut().zip(r) {
            *a += v;
        }
        prefix.push(acc);
    }
    for &(i, j) in spans {
        let mut row = [0.0; 14];
        for (k, v) in row.iter_mut().enumerate() {
            *v = prefix[j][k] - prefix[i][k];
        }
        out.push(row);
    }
}

/// The velocity model's `B_k` for the controls of one interval, by the linearised
/// propagation `Σ' = G Σ Gᵀ + V M Vᵀ` (`VelocityModel::jacobians`) from a zero covariance at
/// the identity, with `M_k` the noise variances of `α = e_k`: `M_1 = diag(v², 0, 0)`, `M_2 =
/// diag(ω², 0, 0)`, `M_3 = diag(0, v², 0)`, `M_4 = diag(0, ω², 0)`. The pose covariance is
/// projected on `(δtrans, Δθ)` with the Jacobian `[[u_x, u_y, 0], [0, 0, 1]]`, `u` the unit
/// chord. Returns `[s_tt, s_tθ, s_θθ]` for `k = 1..4`.
///
/// γ̂ (α5, α6) is not fitted: over one held command (15 ms for MRCLAM) γ̂Δt and ε_ω Δt move
/// the heading identically and the position by less than a micrometre apart, so from these
/// residuals (and in the filter) α5 is α3 and α6 is α4; fitting both would leave a ridge.
fn velocity_basis(controls: &[VelocityControl]) -> [[f64; 3]; 4] {
    // All α zero: only the Jacobians are used, never the model's own M.
    let Ok(model) = VelocityModel::new([0.0; 6]) else {
        return [[0.0; 3]; 4];
    };
    let mut pose = Pose2::identity();
    let mut cov = [DMat3::ZERO; 4];
    for u in controls {
        let (g, jv, _) = model.jacobians(&pose, u);
        let (c0, c1) = (jv.col(0), jv.col(1));
        let (v2, w2) = (u.v() * u.v(), u.omega() * u.omega());
        let outer =
            |c: DVec3, f: f64| DMat3::from_cols(c * (c.x * f), c * (c.y * f), c * (c.z * f));
        let add = [outer(c0, v2), outer(c0, w2), outer(c1, v2), outer(c1, w2)];
        for (s, m) in cov.iter_mut().zip(add) {
            *s = g * *s * g.transpose() + m;
        }
        let noise = VelocityNoise {
            v_hat: u.v(),
            omega_hat: u.omega(),
            gamma_hat: 0.0,
        };
        pose = VelocityModel::apply(&pose, &noise, u.dt());
    }
    let d = pose.x().hypot(pose.y());
    // No displacement: the translation residual's direction is the heading's.
    let (ux, uy) = if d > 1e-12 {
        (pose.x() / d, pose.y() / d)
    } else {
        let (sin, cos) = (pose.theta() * 0.5).sin_cos();
        (cos, sin)
    };
    cov.map(|s| {
        let e = |r: usize, c: usize| s.col(c)[r];
        [
            ux * ux * e(0, 0) + 2.0 * ux * uy * e(0, 1) + uy * uy * e(1, 1),
            ux * e(0, 2) + uy * e(1, 2),
            e(2, 2),
        ]
    })
}

fn fit_motion(
    dataset: &Dataset,
    truth: &GroundTruthTrack,
    base: &RunConfig,
    options: &CalibrateOptions,
    latency: f64,
    kind: MotionKind,
) -> Result<MotionFit, CalibrateError> {
    let source = match &dataset.controls {
        Controls::Velocity(_) => Source::Commands,
        Controls::Odometry(p) => {
            Source::Poses(GroundTruthTrack::new(p, f64::INFINITY).map_err(CalibrateError::Data)?)
        }
        other => {
            return Err(CalibrateError::Config {
                key: "controls".into(),
                message: format!("unsupported control stream {}", other.kind_name()),
            });
        }
    };
    if options.fit_command_lag && !(options.fit_scale && matches!(source, Source::Commands)) {
        return Err(CalibrateError::Config {
            key: "--command-lag".into(),
            message: "fitting a command lag needs velocity commands and the scale fit".into(),
        });
    }
    let t_start = dataset.controls.time(0).unwrap_or(0.0);
    let mut times = vec![t_start];
    for f in &dataset.frames {
        let t = f.t - latency;
        if t > times[times.len() - 1] + options.window.max(0.0) {
            times.push(t);
        }
    }
    let mut intervals = Vec::new();
    for w in times.windows(2) {
        let (Some(a), Some(b)) = (truth.at(w[0]), truth.at(w[1])) else {
            continue;
        };
        if a.flagged || b.flagged {
            continue;
        }
        let inc = a.pose.between(&b.pose);
        intervals.push(Interval {
            t_a: w[0],
            t_b: w[1],
            true_trans: inc.x().hypot(inc.y()),
            true_dtheta: inc.theta(),
            true_xy: (inc.x(), inc.y()),
        });
    }
    if intervals.len() < MIN_INTERVALS {
        return Err(CalibrateError::TooFew {
            what: "motion intervals",
            found: intervals.len(),
            needed: MIN_INTERVALS,
        });
    }
    let bounds: Vec<(f64, f64)> = intervals.iter().map(|iv| (iv.t_a, iv.t_b)).collect();
    let spans = horizon_spans(&bounds, &options.horizons);
    if let Some((h, _)) = options
        .horizons
        .iter()
        .zip(&spans)
        .find(|(_, s)| s.len() < MIN_INTERVALS)
    {
        return Err(CalibrateError::Config {
            key: "--horizons".into(),
            message: format!(
                "{h}: fewer than {MIN_INTERVALS} spans of consecutive intervals reach it"
            ),
        });
    }
    let g = base.motion.growth;
    let commands: &[VelocityCommand] = match &dataset.controls {
        Controls::Velocity(c) => c,
        _ => &[],
    };
    let mut scaled: Vec<VelocityCommand> = commands.to_vec();
    let mut held = Vec::new();
    // Commanded (trans, Δθ) and the residual covariance's basis (`IntervalBasis`) for a scale.
    // k = [k_v, k_ω (left turns, ω ≥ 0), k_ω for right turns, command lag (s)]: the lag acts
    // first, then the scale, as in the pipeline.
    let mut decompose = |k: [f64; 4], out: &mut Vec<IntervalBasis>| {
        let k_w = |w: f64| if w < 0.0 { k[2] } else { k[1] };
        let lagged = super::pipeline::lag_commands(commands, k[3]);
        for (s, c) in scaled.iter_mut().zip(&lagged) {
            s.v = k[0] * c.v;
            s.omega = k_w(c.omega) * c.omega;
        }
        out.clear();
        // `scaled` was checked by the dataset's validation (finite, increasing).
        let integ = match &source {
            Source::Commands => CommandIntegrator::new(&scaled).ok(),
            Source::Poses(_) => None,
        };
        for iv in &intervals {
            let inc = match (&source, &integ) {
                (Source::Commands, Some(i)) => i.increment(iv.t_a, iv.t_b).unwrap_or_default(),
                (Source::Poses(track), _) => match (track.at(iv.t_a), track.at(iv.t_b)) {
                    (Some(pa), Some(pb)) => {
                        let inc = pa.pose.between(&pb.pose);
                        Pose2::new_unchecked(
                            k[0] * inc.x(),
                            k[0] * inc.y(),
                            k_w(inc.theta()) * inc.theta(),
                        )
                    }
                    _ => Pose2::identity(),
                },
                _ => Pose2::identity(),
            };
            let u = OdometryControl::from_poses(&Pose2::identity(), &inc);
            let basis = match kind {
                // var e_t = α3 g(δtrans) + α4 (g(δrot1) + g(δrot2)),
                // var e_θ = α1 (g(δrot1) + g(δrot2)) + 2 α2 g(δtrans), independent.
                MotionKind::Odometry => odometry_basis(g, &u),
                MotionKind::Velocity => {
                    held.clear();
                    // The scaled commands were validated with the dataset (finite).
                    let _ = super::pipeline::held_commands(&scaled, iv.t_a, iv.t_b, &mut held);
                    velocity_basis(&held)
                }
            };
            let mut row = [0.0; 14];
            row[0] = if spans.is_empty() {
                iv.true_trans - u.trans()
            } else {
                // Signed: the true displacement along the commanded direction δrot1. The
                // chord's length |·| folds a noisy near-zero move to a positive residual,
                // which a sum over a span would accumulate into a bias.
                let (s, c) = u.rot1().sin_cos();
                iv.true_xy.0 * c + iv.true_xy.1 * s - u.trans()
            };
            row[1] = angle_diff(iv.true_dtheta, inc.theta());
            for (j, b) in basis.iter().enumerate() {
                row[2 + 3 * j..5 + 3 * j].copy_from_slice(b);
            }
            out.push(row);
        }
        // The spans' rows follow the intervals', horizon by horizon.
        let n = out.len();
        let mut extra = Vec::new();
        for sp in &spans {
            span_rows(&out[..n], sp, &mut extra);
        }
        out.extend(extra);
    };
    // `a` = α1..α4; the mean −ln N over the rows (intervals, then spans).
    let nll_alphas = |d: &[IntervalBasis], a: &[f64]| -> f64 {
        let mut s = 0.0;
        for u in d {
            let mut cov = [0.0; 3];
            for (j, ak) in a.iter().enumerate() {
                for (c, b) in cov.iter_mut().zip(&u[2 + 3 * j..5 + 3 * j]) {
                    *c += ak * b;
                }
            }
            s += nll_normal2([u[0], u[1]], cov);
        }
        s / d.len() as f64
    };
    let k0 = [
        base.motion.scale[0],
        base.motion.scale[1],
        base.motion.scale_right_turn.unwrap_or(base.motion.scale[1]),
        base.motion.command_lag,
    ];
    let mut d = Vec::with_capacity(intervals.len());
    // Outer: the scale (2-D, each evaluation integrates the commands); inner: the α.
    // The velocity model's α multiply (Δt v)² per 15 ms command, so they are larger.
    let a0 = match kind {
        MotionKind::Odometry => [1e-2, 1e-3, 1e-3, 1e-3],
        MotionKind::Velocity => [1e-1; 4],
    };
    let a_start: Vec<f64> = a0.iter().map(|v: &f64| v.ln()).collect();
    let a_step = [1.0; 4];
    let fit_alphas = |d: &[IntervalBasis]| -> (Vec<f64>, f64) {
        let mut f = |p: &[f64]| {
            let a: Vec<f64> = p.iter().map(|v| v.exp()).collect();
            nll_alphas(d, &a)
        };
        let best = nelder_mead(&mut f, &a_start, &a_step, 1e-12, 3000);
        let v = f(&best);
        (best, v)
    };
    let k = if options.fit_scale {
        // The free parameters, in order: k_v, k_ω, [k_right], [lag].
        let unpack = |p: &[f64]| -> [f64; 4] {
            let mut i = 2;
            let mut next = |on: bool, default: f64| {
                if on {
                    i += 1;
                    p[i - 1]
                } else {
                    default
                }
            };
            let right = next(options.fit_turn_asymmetry, p[1]);
            let lag = next(options.fit_command_lag, k0[3]);
            [p[0], p[1], right, lag]
        };
        let mut outer = |p: &[f64]| -> f64 {
            let k = unpack(p);
            // A lag beyond 2 s is no drive response; below 0 it is meaningless.
            if k[..3].iter().any(|k| !(*k > 0.05 && *k < 20.0)) || !(0.0..2.0).contains(&k[3]) {
                return f64::INFINITY;
            }
            decompose(k, &mut d);
            fit_alphas(&d).1
        };
        let mut start = vec![k0[0], k0[1]];
        let mut step = vec![0.05, 0.05];
        if options.fit_turn_asymmetry {
            start.push(k0[2]);
            step.push(0.05);
        }
        if options.fit_command_lag {
            // Start inside the feasible region with a step of the order of a drive's response.
            start.push(k0[3].max(0.05));
            step.push(0.05);
        }
        let best = nelder_mead(&mut outer, &start, &step, 1e-9, 300);
        unpack(&best)
    } else {
        k0
    };
    decompose(k, &mut d);
    let (p, nll) = fit_alphas(&d);
    let mut alphas: Vec<f64> = p.iter().map(|v| v.exp()).collect();
    // The composite likelihood's parts: the frame intervals, then each horizon's spans.
    let horizons = if options.horizons.is_empty() {
        Vec::new()
    } else {
        let mut parts = vec![(0.0, intervals.len())];
        parts.extend(
            options
                .horizons
                .iter()
                .zip(&spans)
                .map(|(h, s)| (*h, s.len())),
        );
        let mut at = 0;
        parts
            .into_iter()
            .map(|(horizon, n)| {
                let part = &d[at..at + n];
                at += n;
                let mut z2 = [0.0; 2];
                for u in part {
                    let var = |c: usize| {
                        let v: f64 = (0..4).map(|j| alphas[j] * u[2 + 3 * j + c]).sum();
                        v.max(MOTION_VARIANCE_FLOOR)
                    };
                    z2[0] += u[0] * u[0] / var(0) / n as f64;
                    z2[1] += u[1] * u[1] / var(2) / n as f64;
                }
                HorizonFit {
                    horizon,
                    spans: n,
                    mean_log_likelihood: -nll_alphas(part, &alphas[..4]),
                    mean_squared_z: z2,
                }
            })
            .collect()
    };
    if kind == MotionKind::Velocity {
        alphas.extend([0.0, 0.0]);
    }
    let parameters = p.len()
        + usize::from(options.fit_scale) * 2
        + usize::from(options.fit_scale && options.fit_turn_asymmetry)
        + usize::from(options.fit_scale && options.fit_command_lag);
    Ok(MotionFit {
        model: kind,
        intervals: intervals.len(),
        parameters,
        alphas,
        scale: [k[0], k[1]],
        scale_right_turn: (options.fit_turn_asymmetry || base.motion.scale_right_turn.is_some())
            .then_some(k[2]),
        command_lag: k[3],
        mean_log_likelihood: -nll,
        horizons,
    })
}

/// Nelder–Mead simplex minimisation (standard coefficients 1, 2, ½, ½) from `start` with
/// initial steps `step`, until the spread of the simplex values is below `tol` or `max_iter`.
fn nelder_mead(
    f: &mut dyn FnMut(&[f64]) -> f64,
    start: &[f64],
    step: &[f64],
    tol: f64,
    max_iter: usize,
) -> Vec<f64> {
    let n = start.len();
    let mut pts: Vec<Vec<f64>> = vec![start.to_vec()];
    for i in 0..n {
        let mut p = start.to_vec();
        p[i] += step[i];
        pts.push(p);
    }
    let mut vals: Vec<f64> = pts.iter().map(|p| f(p)).collect();
    for _ in 0..max_iter {
        let mut idx: Vec<usize> = (0..=n).collect();
        idx.sort_by(|&a, &b| vals[a].total_cmp(&vals[b]));
        pts = idx.iter().map(|&i| pts[i].clone()).collect();
        vals = idx.iter().map(|&i| vals[i]).collect();
        if (vals[n] - vals[0]).abs() <= tol * (1.0 + vals[0].abs()) {
            break;
        }
        let centroid: Vec<f64> = (0..n)
            .map(|j| pts[..n].iter().map(|p| p[j]).sum::<f64>() / n as f64)
            .collect();
        let along = |t: f64| -> Vec<f64> {
            (0..n)
                .map(|j| centroid[j] + t * (pts[n][j] - centroid[j]))
                .collect()
        };
        let xr = along(-1.0);
        let fr = f(&xr);
        if fr < vals[0] {
            let xe = along(-2.0);
            let fe = f(&xe);
            if fe < fr {
                (pts[n], vals[n]) = (xe, fe);
            } else {
                (pts[n], vals[n]) = (xr, fr);
            }
        } else if fr < vals[n - 1] {
            (pts[n], vals[n]) = (xr, fr);
        } else {
            let xc = if fr < vals[n] {
                along(-0.5)
            } else {
                along(0.5)
            };
            let fc = f(&xc);
            if fc < vals[n].min(fr) {
                (pts[n], vals[n]) = (xc, fc);
            } else {
                for i in 1..=n {
                    let p: Vec<f64> = (0..n)
                        .map(|j| pts[0][j] + 0.5 * (pts[i][j] - pts[0][j]))
                        .collect();
                    vals[i] = f(&p);
                    pts[i] = p;
                }
            }
        }
    }
    let best = (0..=n)
        .min_by(|&a, &b| vals[a].total_cmp(&vals[b]))
        .unwrap_or(0);
    pts.swap_remove(best)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Nelder–Mead finds the minimum of a shifted, scaled quadratic (Rosenbrock-free sanity).
    #[test]
    fn nelder_mead_finds_a_quadratic_minimum() {
        let mut f = |p: &[f64]| (p[0] - 1.5).powi(2) + 10.0 * (p[1] + 0.25).powi(2);
        let x = nelder_mead(&mut f, &[0.0, 0.0], &[0.5, 0.5], 1e-14, 5000);
        assert!(
            (x[0] - 1.5).abs() < 1e-4 && (x[1] + 0.25).abs() < 1e-4,
            "{x:?}"
        );
    }

    /// The profile: bias = mean range residual, σ = RMS deviations, by hand.
    #[test]
    fn profile_is_the_closed_form_ml() {
        let res = [[0.1, 0.02, 1.0], [0.3, -0.02, 1.0]];
        let (nll, b, sr, sb) = profile_nll(&res, RangeKind::Euclidean);
        assert!((b - 0.2).abs() < 1e-15);
        assert!((sr - 0.1).abs() < 1e-15);
        assert!((sb - 0.02).abs() < 1e-15);
        let direct = res
            .iter()
            .map(|p| nll_normal(p[0] - b, sr * sr) + nll_normal(p[1], sb * sb))
            .sum::<f64>()
            / 2.0;
        assert!((nll - direct).abs() < 1e-12, "{nll} vs {direct}");
    }

    /// The bivariate residual density by hand. With no correlation it is the sum of the two
    /// scalar densities; with S = [[1, 0.5], [0.5, 1]] and e = (1, 1): det = 0.75, eᵀS⁻¹e =
    /// (1 − 1 + 1) / 0.75 · … = 2 / 1.5 = 4/3, so −ln N = ln 2π + ½ ln 0.75 + 2/3. (Dropping
    /// the cross term would give 1 instead of 4/3 and fail.) Variances are floored.
    #[test]
    fn bivariate_residual_density_by_hand() {
        let a = nll_normal2([0.3, -0.1], [0.04, 0.0, 0.01]);
        let b = nll_normal(0.3, 0.04) + nll_normal(-0.1, 0.01);
        // 1e-14: a few roundings of numbers of order 1.
        assert!((a - b).abs() < 1e-14, "{a} vs {b}");
        let c = nll_normal2([1.0, 1.0], [1.0, 0.5, 1.0]);
        let want = std::f64::consts::TAU.ln() + 0.5 * 0.75f64.ln() + 2.0 / 3.0;
        assert!((c - want).abs() < 1e-14, "{c} vs {want}");
        let f = nll_normal2([0.0, 0.0], [0.0, 0.0, 0.0]);
        assert!(f.is_finite());
    }

    /// `n` independent draws from `N(0, sd²)`, seeded (Xoshiro256++, rand_distr's normal).
    pub(super) fn normal_draws(seed: u64, sd: f64, n: usize) -> Vec<f64> {
        use rand::SeedableRng;
        use rand_distr::Distribution;
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(seed);
        let normal = rand_distr::Normal::new(0.0, sd).unwrap();
        (0..n).map(|_| normal.sample(&mut rng)).collect()
    }

    /// A frame's joint bearing density by hand, against the explicit bivariate Gaussian.
    /// σ = 0.02, τ = 0.03, residuals e = (0.01, 0.05): the covariance is S = [[σ² + τ², τ²],
    /// [τ², σ² + τ²]] = [[a, b], [b, a]] with a = 0.0013, b = 0.0009; det S = a² − b² =
    /// 8.8e-7, S⁻¹ = [[a, −b], [−b, a]] / det, eᵀS⁻¹e = (a (e₁² + e₂²) − 2 b e₁ e₂) / det =
    /// (3.38e-6 − 0.9e-6) / 8.8e-7 = 2.8181…, ln p = −ln 2π − ½ ln det − ½ eᵀS⁻¹e. Dropping
    /// the ½ ln(1 + kτ²/σ²) term, or the sign of the S1² term, fails. Then one detection:
    /// N(0, σ² + τ²); τ = 0: the sum of the independent densities; and the grouping by
    /// frame index.
    #[test]
    fn common_bearing_frame_density_by_hand() {
        let (sigma, tau) = (0.02f64, 0.03f64);
        let e = [0.01, 0.05];
        let (a, b) = (sigma * sigma + tau * tau, tau * tau);
        let det = a * a - b * b;
        let inv = [[a / det, -b / det], [-b / det, a / det]];
        let quad = e[0] * (inv[0][0] * e[0] + inv[0][1] * e[1])
            + e[1] * (inv[1][0] * e[0] + inv[1][1] * e[1]);
        // 1e-20, 1e-12: the hand values above, to a few roundings.
        assert!((det - 8.8e-7).abs() < 1e-20, "{det}");
        assert!((quad - 2.48 / 0.88).abs() < 1e-12, "{quad}");
        let want = -std::f64::consts::TAU.ln() - 0.5 * det.ln() - 0.5 * quad;
        let res = [[0.0, e[0], 1.0], [0.0, e[1], 1.0], [0.0, -0.02, 1.0]];
        let g = frame_bearings(&res, &[3, 3, 4]);
        assert_eq!(g.len(), 2, "{g:?}");
        assert_eq!(g[0].k, 2);
        assert_eq!(g[1].k, 1);
        // 1e-15: two additions of numbers below 0.1.
        assert!((g[0].s1 - 0.06).abs() < 1e-15 && (g[0].s2 - 0.0026).abs() < 1e-15);
        // 1e-12: the formula and the explicit form, a few roundings of numbers of order 10.
        let got = frame_bearing_log_likelihood(&g[0], sigma, tau);
        assert!((got - want).abs() < 1e-12, "{got} vs {want}");
        let one = frame_bearing_log_likelihood(&g[1], sigma, tau);
        let want1 = -nll_normal(-0.02, sigma * sigma + tau * tau);
        assert!((one - want1).abs() < 1e-12, "{one} vs {want1}");
        let indep = frame_bearing_log_likelihood(&g[0], sigma, 0.0);
        let want0 = -nll_normal(e[0], sigma * sigma) - nll_normal(e[1], sigma * sigma);
        assert!((indep - want0).abs() < 1e-12, "{indep} vs {want0}");
    }

    /// The fit of (σ, τ) by the 1-D profile over ρ = τ²/σ² is the 2-D maximum: on 400
    /// synthetic frames of 1–4 detections (σ = 0.01, τ = 0.02, seeded), Nelder–Mead on
    /// (ln σ, ln τ) of the summed frame formula, from the independent σ, finds the same (σ, τ)
    /// to 1e-4 relative and no higher value; the fit's value is the formula's sum at its
    /// (σ, τ). Frames whose residuals cancel (S1 = 0 in every frame) have their optimum on the
    /// boundary: τ = 0 exactly, σ the RMS.
    #[test]
    fn common_bearing_profile_fit_is_the_2d_maximum() {
        let frames = 400;
        let c = normal_draws(3, 0.02, frames);
        let noise = normal_draws(4, 0.01, 4 * frames);
        let (mut res, mut idx) = (Vec::new(), Vec::new());
        for f in 0..frames {
            for j in 0..=(f % 4) {
                res.push([0.0, c[f] + noise[4 * f + j], 1.0]);
                idx.push(f);
            }
        }
        let g = frame_bearings(&res, &idx);
        assert_eq!(g.len(), frames);
        let n = res.len();
        let (sigma, tau, ll) = fit_common(&g, n);
        let total = |s: f64, t: f64| {
            g.iter()
                .map(|x| frame_bearing_log_likelihood(x, s, t))
                .sum::<f64>()
        };
        // 1e-9 relative: the profile and the formula agree to roundings over 1000 terms.
        assert!((ll - total(sigma, tau)).abs() < 1e-9 * ll.abs(), "{ll}");
        let s0 = (res.iter().map(|r| r[1] * r[1]).sum::<f64>() / n as f64).sqrt();
        let mut f = |p: &[f64]| -total(p[0].exp(), p[1].exp());
        let p = nelder_mead(&mut f, &[s0.ln(), s0.ln()], &[0.3, 0.3], 1e-14, 10_000);
        let (s2, t2) = (p[0].exp(), p[1].exp());
        assert!((s2 / sigma - 1.0).abs() < 1e-4, "{s2} vs {sigma}");
        assert!((t2 / tau - 1.0).abs() < 1e-4, "{t2} vs {tau}");
        assert!(
            total(s2, t2) <= ll + 1e-9 * ll.abs(),
            "{} vs {ll}",
            total(s2, t2)
        );
        // The sanity of the sample: σ within 10 %, τ within 20 % of the truth (sd about 3 %
        // and 6 % here).
        assert!((sigma / 0.01 - 1.0).abs() < 0.1 && (tau / 0.02 - 1.0).abs() < 0.2);
        // Cancelling pairs: Q(ρ) is constant, the profile falls with ρ from 0.
        let res: Vec<[f64; 3]> = (0..20)
            .map(|i| [0.0, if i % 2 == 0 { 0.01 } else { -0.01 }, 1.0])
            .collect();
        let idx: Vec<usize> = (0..20).map(|i| i / 2).collect();
        let (sigma, tau, _) = fit_common(&frame_bearings(&res, &idx), 20);
        assert_eq!(tau, 0.0);
        // 1e-15: the RMS of ±0.01.
        assert!((sigma - 0.01).abs() < 1e-15, "{sigma}");
    }

    /// The velocity basis against the closed form of one straight held command: v = 0.5 m/s,
    /// ω = 0, Δt = 0.2 s. Then δtrans = v̂Δt exactly, so B_1 = (Δt² v², 0, 0); ω̂ turns the
    /// heading by ε_ω Δt, B_3's θθ entry is Δt² v², and its coupling to δtrans is 0 (the
    /// chord's length is even in ε_ω). Two such commands: the θθ entries add, and B_3's tt
    /// entry stays 0 to first order. α2/α4 multiply ω² = 0.
    #[test]
    fn velocity_basis_of_a_straight_command() {
        let u = VelocityControl::new(0.5, 0.0, 0.2).unwrap();
        let b = velocity_basis(&[u]);
        let q = 0.2f64.powi(2) * 0.25;
        // 1e-15: a few roundings.
        assert!(
            (b[0][0] - q).abs() < 1e-15 && b[0][1].abs() < 1e-15,
            "{b:?}"
        );
        assert!(
            (b[2][2] - q).abs() < 1e-15 && b[2][1].abs() < 1e-15,
            "{b:?}"
        );
        assert_eq!(b[1], [0.0; 3]);
        assert_eq!(b[3], [0.0; 3]);
        let b2 = velocity_basis(&[u, u]);
        // 1e-15: sums of a few products of numbers below 1, each rounded once.
        assert!((b2[0][0] - 2.0 * q).abs() < 1e-15, "{b2:?}");
        assert!((b2[2][2] - 2.0 * q).abs() < 1e-15, "{b2:?}");
        // The first command's ε_ω turns the second's displacement sideways: no first-order
        // change of the chord's length, but a lateral one that couples to the heading.
        assert!(b2[2][0].abs() < 1e-15, "{b2:?}");
    }

    /// The spans by hand: intervals [0, 0.5], [0.5, 1], [1, 1.5] and, after a truth gap,
    /// [2, 2.5]. A 1 s horizon gives [0, 2) and [1, 3) only (from interval 2 the run ends
    /// after 0.5 s; the gap is not crossed); 0.4 s gives every interval alone; 1.5 s only
    /// [0, 3). Then the span's variance is the sum of its intervals' odometry variances: with
    /// linear growth, interval 0 (δrot1 0.1, δtrans 0.2, δrot2 −0.05: g_rot 0.15, g_trans 0.2)
    /// and interval 1 (0.2, 0.3, 0: 0.2, 0.3), α = (0.1, 0.01, 0.02, 0.001):
    /// var e_θ = 0.1 · 0.35 + 2 · 0.01 · 0.5 = 0.045, var e_t = 0.02 · 0.5 + 0.001 · 0.35 =
    /// 0.01035, and the span's residual is the sum (0.01 + 0.04, −0.03 − 0.07).
    #[test]
    fn span_variance_is_the_sum_of_the_intervals_by_hand() {
        let iv = [(0.0, 0.5), (0.5, 1.0), (1.0, 1.5), (2.0, 2.5)];
        assert_eq!(horizon_spans(&iv, &[1.0]), vec![vec![(0, 2), (1, 3)]]);
        assert_eq!(
            horizon_spans(&iv, &[0.4, 1.5]),
            vec![vec![(0, 1), (1, 2), (2, 3), (3, 4)], vec![(0, 3)]]
        );
        let row = |u: OdometryControl, e: [f64; 2]| {
            let mut r = [0.0; 14];
            r[..2].copy_from_slice(&e);
            for (j, b) in odometry_basis(Growth::Linear, &u).iter().enumerate() {
                r[2 + 3 * j..5 + 3 * j].copy_from_slice(b);
            }
            r
        };
        let rows = [
            row(
                OdometryControl::from_increments(0.1, 0.2, -0.05).unwrap(),
                [0.01, -0.03],
            ),
            row(
                OdometryControl::from_increments(0.2, 0.3, 0.0).unwrap(),
                [0.04, -0.07],
            ),
        ];
        let mut out = Vec::new();
        span_rows(&rows, &[(0, 2), (1, 2)], &mut out);
        assert_eq!(out.len(), 2);
        assert_eq!(out[1], rows[1]);
        let a = [0.1, 0.01, 0.02, 0.001];
        let mut cov = [0.0; 3];
        for (j, ak) in a.iter().enumerate() {
            for (c, b) in cov.iter_mut().zip(&out[0][2 + 3 * j..5 + 3 * j]) {
                *c += ak * b;
            }
        }
        // 1e-15: sums and products of a few numbers below 1.
        assert!((cov[0] - 0.01035).abs() < 1e-15, "{cov:?}");
        assert_eq!(cov[1], 0.0);
        assert!((cov[2] - 0.045).abs() < 1e-15, "{cov:?}");
        assert!((out[0][0] - 0.05).abs() < 1e-15 && (out[0][1] + 0.1).abs() < 1e-15);
        let nll = nll_normal2([out[0][0], out[0][1]], cov);
        let want = nll_normal(0.05, 0.01035) + nll_normal(-0.1, 0.045);
        assert!((nll - want).abs() < 1e-13, "{nll} vs {want}");
    }

    /// Depth readings: residual u − b w with w = 1 / cos φ. By hand: u = (0.1, 0.5),
    /// w = (1, 2) give b = (0.1 + 1.0) / (1 + 4) = 0.22, deviations (−0.12, 0.06), σ² =
    /// (0.0144 + 0.0036) / 2 = 0.009. (The plain mean, 0.3, would fail the first check.)
    #[test]
    fn depth_profile_weighs_the_bias_by_the_secant() {
        let res = [[0.1, 0.0, 1.0], [0.5, 0.0, 2.0]];
        let (_, b, sr, _) = profile_nll(&res, RangeKind::Depth);
        // 1e-15: a weighted mean of two numbers of order 1, a few roundings.
        assert!((b - 0.22).abs() < 1e-15, "{b}");
        assert!((sr * sr - 0.009).abs() < 1e-15, "{sr}");
    }

    /// The first-order lag by hand: a unit step in v (and −2 in ω) at t = 0, records at 0,
    /// 0.1, 0.2 s, T = 0.1 s. Interval means: e⁻¹ (state 1 − e⁻¹ at 0.1 s), then
    /// 1 − e⁻¹ + e⁻²; the last record passes through. The integral over [0, 0.2] is then
    /// 0.1 (1 + e⁻²), the exact ∫ (1 − e^{−t/T}) dt = 0.2 − T (1 − e⁻²). A lag applied as a
    /// plain delay, or with Δ/T in place of T/Δ, fails the first check.
    #[test]
    fn the_command_lag_is_the_first_order_response() {
        use mcl_data::VelocityCommand as C;
        let c = [
            C {
                t: 0.0,
                v: 1.0,
                omega: -2.0,
            },
            C {
                t: 0.1,
                v: 1.0,
                omega: -2.0,
            },
            C {
                t: 0.2,
                v: 1.0,
                omega: -2.0,
            },
        ];
        let l = crate::run::pipeline::lag_commands(&c, 0.1);
        let e1 = (-1.0f64).exp();
        // 1e-15: a few roundings of numbers of order 1.
        assert!((l[0].v - e1).abs() < 1e-15, "{l:?}");
        assert!((l[0].omega + 2.0 * e1).abs() < 1e-15, "{l:?}");
        assert!((l[1].v - (1.0 - e1 + e1 * e1)).abs() < 1e-15, "{l:?}");
        assert_eq!((l[2].t, l[2].v, l[2].omega), (0.2, 1.0, -2.0));
        let integral = 0.1 * (l[0].v + l[1].v);
        assert!((integral - (0.2 - 0.1 * (1.0 - e1 * e1))).abs() < 1e-15);
        // No lag: the commands unchanged.
        assert_eq!(crate::run::pipeline::lag_commands(&c, 0.0), c.to_vec());
    }

    /// The pipeline's conversion: a depth d at bearing φ is the distance (d − b) / cos φ; a
    /// reading behind the sensor is an error naming the bearing, not a huge range.
    #[test]
    fn depth_readings_become_distances() {
        let r = crate::run::pipeline::model_range(RangeKind::Depth, 2.1, 0.5, 0.1);
        // 1e-15: the same two operations as the conversion, up to 1-ulp differences in `cos`.
        assert!((r.unwrap() - 2.0 / 0.5f64.cos()).abs() < 1e-15);
        let r = crate::run::pipeline::model_range(RangeKind::Euclidean, 2.1, 0.5, 0.1);
        assert_eq!(r, Ok(2.1 - 0.1));
        let e = crate::run::pipeline::model_range(RangeKind::Depth, 2.0, 1.5, 0.0);
        assert!(e.unwrap_err().contains("1.5"));
        // The exact kind keeps the depth (the model predicts depths), and rejects the same
        // readings, naming its kind.
        let r = crate::run::pipeline::model_range(RangeKind::DepthExact, 2.1, 0.5, 0.1);
        assert_eq!(r, Ok(2.1 - 0.1));
        let e = crate::run::pipeline::model_range(RangeKind::DepthExact, 2.0, -1.5, 0.0);
        let e = e.unwrap_err();
        assert!(e.contains("-1.5") && e.contains("depth_exact"), "{e}");
    }

    /// The exact depth residual by hand: truth (0, 0, 0.5) (two poses 0.4 s apart, within the
    /// gap limit), no mount, landmark (3, 4), reading
    /// 4.6 at bearing 0.4: d̂ = 3 cos 0.5 + 4 sin 0.5 = 4.55044984008793, residual
    /// 0.04955015991206935 with bias coefficient 1; the "depth" kind's is 4.6 / cos 0.4 − 5.
    #[test]
    fn exact_depth_residual_by_hand() {
        let track = GroundTruthTrack::new(
            &[
                mcl_data::TimedPose {
                    t: 0.0,
                    x: 0.0,
                    y: 0.0,
                    theta: 0.5,
                },
                mcl_data::TimedPose {
                    t: 0.4,
                    x: 0.0,
                    y: 0.0,
                    theta: 0.5,
                },
            ],
            TRUTH_MAX_GAP,
        )
        .unwrap();
        let obs = [Obs {
            frame: 0,
            t: 0.2,
            lx: 3.0,
            ly: 4.0,
            r: 4.6,
            phi: 0.4,
        }];
        let mut out = Vec::new();
        residuals(
            &obs,
            &track,
            0.0,
            &Pose2::IDENTITY,
            RangeKind::DepthExact,
            &mut out,
            None,
        );
        // 1e-14: a few operations on numbers of order 5.
        assert!(
            (out[0][0] - 0.049_550_159_912_069_35).abs() < 1e-14,
            "{out:?}"
        );
        assert!(
            (out[0][1] - (0.9 - 4f64.atan2(3.0))).abs() < 1e-14,
            "{out:?}"
        );
        assert_eq!(out[0][2], 1.0);
        residuals(
            &obs,
            &track,
            0.0,
            &Pose2::IDENTITY,
            RangeKind::Depth,
            &mut out,
            None,
        );
        assert!(
            (out[0][0] - (4.6 / 0.4f64.cos() - 5.0)).abs() < 1e-14,
            "{out:?}"
        );
    }
}

#[cfg(test)]
mod sim_tests {
    use super::*;
    use mcl_data::TimedPose;

    /// The default scenario with odometry motion (quadratic growth, α known), frames at the
    /// control rate (so the filter's frame intervals are the simulator's steps), no clutter.
    fn simulated() -> Dataset {
        let scenario = mcl_sim::Scenario::from_toml_str(SIMULATED).unwrap();
        mcl_sim::simulate(&scenario).unwrap()
    }

    /// The scenario of [`simulated`].
    const SIMULATED: &str = r#"
name = "calib"
seed = 7
duration = 240.0
control_rate = 5.0
measurement_rate = 5.0
[map]
random = { count = 25, x = [-10.0, 10.0], y = [-10.0, 10.0], first_id = 1 }
[trajectory]
start = [-6.0, -6.0, 0.0]
waypoints = [[6.0, -6.0], [6.0, 6.0], [-6.0, 6.0], [-6.0, -6.0]]
speed = 0.5
max_turn_rate = 0.8
tolerance = 0.25
repeat = true
[motion]
model = "odometry"
alpha = [0.02, 0.01, 0.01, 0.002]
[sensor]
max_range = 8.0
field_of_view = 3.141592653589793
sigma_range = 0.1
sigma_bearing = 0.05
"#;

    /// Exact depth readings (`range_kind = "depth_exact"`). The scenario of [`simulated`] with
    /// a camera-like field of view of 1.2 rad, σ_φ = 0.02 and σ = 0.03 m; each detection's
    /// range noise (the simulated distance minus the true distance) is moved onto the true
    /// depth r̂ cos φ̂, plus a depth bias of +0.07 m. Then the mount (0.12, −0.04, 0.03) and the
    /// latency 0.05 s of [`recovers_simulated_parameters`] are applied. The fit must recover
    /// σ_d, σ_φ, b, the mount and the latency; and the readings' likelihood must prefer the
    /// exact model to the `"depth"` conversion on these data.
    #[test]
    fn recovers_simulated_depth_parameters() {
        let text = SIMULATED
            .replace("field_of_view = 3.141592653589793", "field_of_view = 1.2")
            .replace("sigma_range = 0.1\n", "sigma_range = 0.03\n")
            .replace("sigma_bearing = 0.05\n", "sigma_bearing = 0.02\n");
        assert!(text.contains("field_of_view = 1.2") && text.contains("sigma_range = 0.03"));
        assert!(text.contains("sigma_bearing = 0.02"));
        let mut d = mcl_sim::simulate(&mcl_sim::Scenario::from_toml_str(&text).unwrap()).unwrap();
        let truth = GroundTruthTrack::new(d.ground_truth.as_ref().unwrap(), TRUTH_MAX_GAP).unwrap();
        let landmarks = d.landmarks.clone();
        let mut n = 0usize;
        for f in &mut d.frames {
            // The simulator's sensor sits at the robot origin; the truth has a pose at every
            // frame time.
            let s = truth.at(f.t).unwrap().pose;
            let (sn, c) = s.theta().sin_cos();
            for det in &mut f.detections {
                let Some(id) = det.landmark_id else { continue };
                let l = landmarks.iter().find(|l| l.id == id).unwrap();
                let (dx, dy) = (l.x - s.x(), l.y - s.y());
                let noise = det.range - dx.hypot(dy);
                det.range = dx * c + dy * sn + noise + 0.07;
                n += 1;
            }
        }
        assert!(n > 1000, "{n} detections");
        mount_and_delay(&mut d);
        let mut base = RunConfig::default();
        base.motion.growth = Growth::Quadratic;
        base.measurement.range_kind = RangeKind::DepthExact;
        let c = calibrate(&d, &base, &CalibrateOptions::default()).unwrap();
        assert_eq!(c.config.measurement.range_kind, RangeKind::DepthExact);
        let m = &c.measurement;
        let n = m.detections as f64;
        // As in recovers_simulated_parameters: 5 sd of σ̂ plus 2 % for the geometry.
        let tol_rel = 5.0 / (2.0 * n).sqrt() + 0.02;
        assert!((m.sigma_range / 0.03 - 1.0).abs() < tol_rel, "{m:?}");
        assert!((m.sigma_bearing / 0.02 - 1.0).abs() < tol_rel, "{m:?}");
        // Moving the camera back along its axis adds the same amount to every depth, exactly
        // as a bias does: the ranges fix only b − m_x (sd σ_d/√n ≈ 0.6 mm; 5 mm is > 5 sd).
        // m_x itself comes from the bearings (φ̂ moves by about m_x sin φ̂ / r̂: sd ≈ σ_φ /
        // (√n · rms(sin φ̂ / r̂)) ≈ 4 mm here); 2 cm is 5 of those.
        let [mx, my, mt] = m.robot_from_sensor;
        assert!(((m.range_bias - mx) - (0.07 - 0.12)).abs() < 0.005, "{m:?}");
        assert!((m.range_bias - 0.07).abs() < 0.02, "{m:?}");
        assert!((mx - 0.12).abs() < 0.02, "{m:?}");
        assert!((my + 0.04).abs() < 0.015, "{m:?}");
        assert!((mt - 0.03).abs() < 0.005, "{m:?}");
        assert!((m.latency - 0.05).abs() < 0.01, "{m:?}");
        // No conversion, no Jacobian.
        assert_eq!(m.readings_log_likelihood, m.mean_log_likelihood);
        // The "depth" conversion on the same readings: its distance residual carries the
        // bearing noise (r̂ tan φ σ_φ, about σ_d here) and its depth noise varies as σ_r cos φ.
        // By the readings' likelihood it must lose clearly.
        base.measurement.range_kind = RangeKind::Depth;
        let a = calibrate(&d, &base, &CalibrateOptions::default())
            .unwrap()
            .measurement;
        assert!(
            a.readings_log_likelihood > a.mean_log_likelihood,
            "the Jacobian −ln cos φ is > 0: {a:?}"
        );
        assert!(
            m.readings_log_likelihood > a.readings_log_likelihood + 0.05,
            "exact {} vs converted {}",
            m.readings_log_likelihood,
            a.readings_log_likelihood
        );
    }

    /// `calibrate` of `d` with `--common-bearing` and the simulated scenario's quadratic
    /// variance growth (the base config of the common-bearing tests).
    fn calibrate_common(d: &Dataset) -> Calibration {
        let mut base = RunConfig::default();
        base.motion.growth = Growth::Quadratic;
        let opts = CalibrateOptions {
            fit_common_bearing: true,
            ..CalibrateOptions::default()
        };
        calibrate(d, &base, &opts).unwrap()
    }

    /// Per frame of `d`, the number of detections of known landmarks (all of which have a
    /// truth pose in the simulation).
    fn known_per_frame(d: &Dataset) -> Vec<f64> {
        d.frames
            .iter()
            .map(|f| {
                f.detections
                    .iter()
                    .filter(|x| x.landmark_id.is_some())
                    .count() as f64
            })
            .filter(|&k| k > 0.0)
            .collect()
    }

    /// A bearing error common to a frame: the scenario of [`simulated`] with σ_φ = 0.01 and,
    /// added to every detection of frame f, the same c_f ~ N(0, 0.03²) (seeded; bearings
    /// wrapped). `--common-bearing` must recover σ and τ, put them in the config, and the
    /// common model's likelihood must beat the independent one's by about the expected
    /// margin.
    #[test]
    fn recovers_a_simulated_common_bearing_error() {
        let text = SIMULATED.replace("sigma_bearing = 0.05\n", "sigma_bearing = 0.01\n");
        assert!(text.contains("sigma_bearing = 0.01"));
        let mut d = mcl_sim::simulate(&mcl_sim::Scenario::from_toml_str(&text).unwrap()).unwrap();
        let (sigma, tau) = (0.01, 0.03);
        let c = super::tests::normal_draws(2026, tau, d.frames.len());
        for (f, c) in d.frames.iter_mut().zip(&c) {
            for det in &mut f.detections {
                det.bearing = mcl_geometry::wrap_angle(det.bearing + c);
            }
        }
        let ks = known_per_frame(&d);
        let cal = calibrate_common(&d);
        let m = &cal.measurement;
        let cb = m.common_bearing.as_ref().unwrap();
        let n = m.detections as f64;
        // A frame at the truth's very start may lose its pose at the fitted latency.
        assert!(n <= ks.iter().sum::<f64>() && n > 0.99 * ks.iter().sum::<f64>());
        assert!(cb.frames <= ks.len() && cb.frames + 5 > ks.len(), "{cb:?}");
        // σ comes from the within-frame spread: n − F degrees of freedom, sd(σ̂)/σ ≈
        // 1/√(2(n − F)) (≈ 1 % here); 5 sd plus 2 % for the geometry, as in
        // recovers_simulated_parameters.
        let frames = ks.len() as f64;
        let tol_sigma = 5.0 / (2.0 * (n - frames)).sqrt() + 0.02;
        assert!((cb.sigma_bearing / sigma - 1.0).abs() < tol_sigma, "{cb:?}");
        // τ² comes from the spread of the frame means, var_f = τ² + σ²/k_f: its information is
        // Σ 1 / (2 var_f²), so sd(τ̂) = sd(τ̂²) / (2τ), about τ/√(2F) (≈ 2 % of τ here, the
        // frames holding ~5 detections); 5 sd plus 2 % for the geometry (a latency or mount
        // error moves a frame's bearings together).
        let info: f64 = ks
            .iter()
            .map(|k| 0.5 / (tau * tau + sigma * sigma / k).powi(2))
            .sum();
        let sd_tau = 1.0 / info.sqrt() / (2.0 * tau);
        assert!(sd_tau / tau < 0.04, "{sd_tau}");
        assert!(
            (cb.common_bearing - tau).abs() < 5.0 * sd_tau + 0.02 * tau,
            "{cb:?}, sd {sd_tau}"
        );
        // The independent model sees the sum: σ_φ ≈ √(σ² + τ²) (loosely: 10 %).
        let total = (sigma * sigma + tau * tau).sqrt();
        assert!(
            (cb.independent_sigma_bearing / total - 1.0).abs() < 0.1,
            "{cb:?}"
        );
        // The chosen model's figures, in the fit and in the config.
        assert_eq!(m.sigma_bearing, cb.sigma_bearing);
        assert_eq!(cal.config.measurement.sigma_bearing, cb.sigma_bearing);
        assert_eq!(cal.config.measurement.common_bearing, cb.common_bearing);
        assert_eq!(m.readings_log_likelihood, m.mean_log_likelihood);
        // 1e-9: the same sums, rounded differently.
        assert!(
            (cb.log_likelihood_ratio
                - n * (m.mean_log_likelihood - cb.independent_mean_log_likelihood))
                .abs()
                < 1e-9 * n,
            "{cb:?}"
        );
        // The expected ratio is the Kullback–Leibler divergence of the independent model
        // from the truth, per frame ½ (k ln(1 + ρ) − ln(1 + kρ)), ρ = τ²/σ² = 9 (≈ 3.8 nats
        // for k = 5; thousands in all). Its sampling sd is of order √F nats: half the
        // expectation is a wide margin, and 2 × ratio is far beyond χ²₁'s 10.8 (0.1 %).
        let rho = tau * tau / (sigma * sigma);
        let expected: f64 = ks
            .iter()
            .map(|k| 0.5 * (k * rho.ln_1p() - (k * rho).ln_1p()))
            .sum();
        assert!(
            cb.log_likelihood_ratio > 0.5 * expected,
            "{} vs expected {expected}",
            cb.log_likelihood_ratio
        );
        // Today's fit, with the flag off, is unchanged by the new code path: the same
        // geometry and the whole bearing noise in σ_φ.
        let mut base = RunConfig::default();
        base.motion.growth = Growth::Quadratic;
        let off = calibrate(&d, &base, &CalibrateOptions::default()).unwrap();
        assert!(off.measurement.common_bearing.is_none());
        assert_eq!(off.config.measurement.common_bearing, 0.0);
        assert_eq!(off.measurement.sigma_bearing, cb.independent_sigma_bearing);
        assert_eq!(
            off.measurement.mean_log_likelihood,
            cb.independent_mean_log_likelihood
        );
        assert_eq!(off.measurement.latency, m.latency);
        assert_eq!(off.measurement.robot_from_sensor, m.robot_from_sensor);
    }

    /// No common error (the unmodified simulation: independent bearings, σ_φ = 0.05, τ = 0):
    /// the fit must not invent one. At τ = 0 the ratio ρ̂ = τ̂²/σ̂² is about max(0, N(0,
    /// s²)) with s² = 1 / I, I = ½ Σ_f k_f (k_f − 1) the profile's information at ρ = 0
    /// (only frames of 2+ detections count): ρ̂ < 5 s, i.e. τ̂ < σ̂ √(5 s) (about 0.2 σ here:
    /// a variance component near 0 is resolved only in its square). And 2 × the
    /// log-likelihood ratio is ½ χ²₀ + ½ χ²₁ at the boundary: below 15.1 but for 5e-5, so
    /// the ratio stays below 7.6 nats.
    #[test]
    fn finds_no_common_bearing_error_in_independent_bearings() {
        let d = simulated();
        let ks = known_per_frame(&d);
        let m = calibrate_common(&d).measurement;
        let cb = m.common_bearing.as_ref().unwrap();
        let info = 0.5 * ks.iter().map(|k| k * (k - 1.0)).sum::<f64>();
        let s = 1.0 / info.sqrt();
        let rho = (cb.common_bearing / cb.sigma_bearing).powi(2);
        assert!(rho < 5.0 * s, "ρ̂ {rho}, s {s}: {cb:?}");
        assert!(
            cb.common_bearing < cb.sigma_bearing * (5.0 * s).sqrt(),
            "{cb:?}"
        );
        // (−1e-9: at τ = 0 exactly the two figures are the same sums, rounded differently.)
        assert!((-1e-9..7.6).contains(&cb.log_likelihood_ratio), "{cb:?}");
        // σ is then the independent σ_φ, as in recovers_simulated_parameters.
        let tol_rel = 5.0 / (2.0 * m.detections as f64).sqrt() + 0.02;
        assert!((cb.sigma_bearing / 0.05 - 1.0).abs() < tol_rel, "{cb:?}");
    }

    /// `--common-bearing` with the robust mixture in the base config is refused, naming the
    /// option.
    #[test]
    fn common_bearing_with_the_robust_mixture_is_refused() {
        let mut base = RunConfig::default();
        base.measurement.robust = 0.1;
        base.measurement.max_range = 10.0;
        let opts = CalibrateOptions {
            fit_common_bearing: true,
            ..CalibrateOptions::default()
        };
        let e = calibrate(&simulated(), &base, &opts)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("--common-bearing") && e.contains("robust"),
            "{e}"
        );
    }

    /// The known mount and latency of the recovery tests, applied to simulated data: the
    /// ground truth re-expressed as the robot whose sensor the simulator moved, with the
    /// sensor at `robot_from_sensor` (0.12, −0.04, 0.03), and every frame stamped 0.05 s late.
    fn mount_and_delay(d: &mut Dataset) {
        let inv = Pose2::new(0.12, -0.04, 0.03).unwrap().inverse();
        for g in d.ground_truth.as_mut().unwrap() {
            let p = Pose2::new_unchecked(g.x, g.y, g.theta).compose(&inv);
            *g = TimedPose {
                t: g.t,
                x: p.x(),
                y: p.y(),
                theta: p.theta(),
            };
        }
        for f in &mut d.frames {
            f.t += 0.05;
        }
    }

    /// Known truth: mount (0.12, −0.04, 0.03), range bias +0.07 m, latency 0.05 s, applied to
    /// the simulated data (ground truth re-expressed as the robot whose sensor the simulator
    /// moved; ranges shifted; frame stamps delayed).
    #[test]
    fn recovers_simulated_parameters() {
        let mut d = simulated();
        mount_and_delay(&mut d);
        for f in &mut d.frames {
            for det in &mut f.detections {
                det.range += 0.07;
            }
        }
        let mut base = RunConfig::default();
        base.motion.growth = Growth::Quadratic;
        // Fit the measurement on the modified data, the motion on the unmodified (the
        // simulator's odometry is in the sensor frame, which the mount change would distort).
        let c = calibrate(&d, &base, &CalibrateOptions::default()).unwrap();
        let m = &c.measurement;
        let n = m.detections as f64;
        // σ̂ of n Gaussian residuals has sd σ/√(2n); 5 sd (alpha ≈ 6e-7 per check) plus the
        // geometry's own estimation error, taken as another 2 % (measured: see docs/accuracy.md).
        let tol_rel = 5.0 / (2.0 * n).sqrt() + 0.02;
        assert!((m.sigma_range / 0.1 - 1.0).abs() < tol_rel, "{m:?}");
        assert!((m.sigma_bearing / 0.05 - 1.0).abs() < tol_rel, "{m:?}");
        // The bias and mount x are correlated (both shift the range of landmarks ahead): the
        // standard error of b is σ_r/√n inflated; 1 cm and 1.5 cm are ≥ 5 of those here.
        assert!((m.range_bias - 0.07).abs() < 0.01, "{m:?}");
        assert!((m.robot_from_sensor[0] - 0.12).abs() < 0.015, "{m:?}");
        assert!((m.robot_from_sensor[1] + 0.04).abs() < 0.015, "{m:?}");
        assert!((m.robot_from_sensor[2] - 0.03).abs() < 0.005, "{m:?}");
        // At 0.5 m/s a 10 ms latency error moves the truth 5 mm: well resolved.
        assert!((m.latency - 0.05).abs() < 0.01, "{m:?}");

        let d0 = simulated();
        let opts = CalibrateOptions {
            fit_latency: false,
            fit_mount: false,
            ..CalibrateOptions::default()
        };
        let c0 = calibrate(&d0, &base, &opts).unwrap();
        let mo = &c0.motion;
        // The simulator's odometry is unscaled. Per interval the translation error has relative
        // sd √α3 = 0.1, over ~1200 intervals sd(k̂_v) ≈ 0.003: 0.015 is 5 sd. The rotation error
        // has relative sd √α1 ≈ 0.14 on the ~20 % of intervals that turn: sd(k̂_ω) ≈ 0.009,
        // 0.05 is > 5 sd.
        assert!((mo.scale[0] - 1.0).abs() < 0.015, "{mo:?}");
        assert!((mo.scale[1] - 1.0).abs() < 0.05, "{mo:?}");
        // α3 (translation from translation) dominates e_t over ~1200 residuals: relative sd ≈
        // √(2/n) ≈ 4 %, 20 % = 5 sd. α1 dominates e_θ only on the ~240 turning intervals:
        // relative sd ≈ 9 %, 45 % = 5 sd. α2 and α4 ride on the others' terms and are only
        // resolved to a factor of 2. Power: α = σ (e.g. α3 = 0.1) fails all of these.
        let a = &mo.alphas;
        assert!((a[0] / 0.02 - 1.0).abs() < 0.45, "{a:?}");
        assert!((a[2] / 0.01 - 1.0).abs() < 0.2, "{a:?}");
        assert!(a[1] > 0.005 && a[1] < 0.02, "{a:?}");
        assert!(a[3] > 0.001 && a[3] < 0.004, "{a:?}");
    }

    /// The default scenario as a bow-tie instead of the square, so the robot turns both ways,
    /// with commands overstating v by 1/0.95 and right turns by 1/0.8.
    fn bow_tie_overstated() -> Dataset {
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("data/scenarios/default.toml");
        let text = std::fs::read_to_string(path).unwrap().replace(
            "waypoints = [[6.0, -6.0], [6.0, 6.0], [-6.0, 6.0], [-6.0, -6.0]]",
            "waypoints = [[6.0, -6.0], [6.0, 6.0], [-6.0, -6.0], [-6.0, 6.0]]",
        );
        assert!(text.contains("[-6.0, -6.0], [-6.0, 6.0]]"));
        let mut d = mcl_sim::simulate(&mcl_sim::Scenario::from_toml_str(&text).unwrap()).unwrap();
        let Controls::Velocity(c) = &mut d.controls else {
            panic!("the default scenario records velocity commands")
        };
        for r in c.iter_mut() {
            r.v /= 0.95;
            if r.omega < 0.0 {
                r.omega /= 0.8;
            }
        }
        d
    }

    /// Velocity commands that overstate the true motion: the bundled default scenario
    /// (velocity model, driven as a bow-tie) with its recorded commands divided by k_v = 0.95 and, for right turns,
    /// by k_right = 0.8. The fit must find (0.95, 1.0, 0.8), and without the asymmetry option
    /// a single k_ω in between.
    #[test]
    fn recovers_an_asymmetric_turn_scale() {
        let d = bow_tie_overstated();
        let opts = CalibrateOptions {
            fit_latency: false,
            fit_mount: false,
            fit_turn_asymmetry: true,
            ..CalibrateOptions::default()
        };
        let c = calibrate(&d, &RunConfig::default(), &opts).unwrap();
        let mo = &c.motion;
        // 240 half-second intervals, per-command sd of v and ω about 10 %: the sd of each
        // scale is below 0.01; 0.03 is > 3 sd, and a swapped left/right (0.8 vs 1.0) fails.
        assert!((mo.scale[0] - 0.95).abs() < 0.03, "{mo:?}");
        assert!((mo.scale[1] - 1.0).abs() < 0.03, "{mo:?}");
        let right = mo.scale_right_turn.unwrap();
        assert!((right - 0.8).abs() < 0.03, "{mo:?}");
        assert_eq!(c.config.motion.scale_right_turn, Some(right));
        let sym = calibrate(
            &d,
            &RunConfig::default(),
            &CalibrateOptions {
                fit_turn_asymmetry: false,
                ..opts
            },
        )
        .unwrap();
        assert!(sym.motion.scale_right_turn.is_none());
        assert!(
            sym.motion.scale[1] > 0.81 && sym.motion.scale[1] < 0.99,
            "{:?}",
            sym.motion
        );
        // The extra parameter must raise the likelihood clearly (a likelihood-ratio check).
        assert!(
            mo.mean_log_likelihood > sym.motion.mean_log_likelihood,
            "{mo:?} {:?}",
            sym.motion
        );
    }

    /// The pipeline applies `motion.scale` to odometry poses: overstating the motion by 30 %
    /// makes the estimate run ahead of the truth (forward bias up by centimetres), and
    /// `scale_right_turn = scale[1]` is the same run bit for bit as leaving it absent.
    #[test]
    fn the_pipeline_applies_the_scale_to_odometry_poses() {
        let d = simulated();
        let mut c = RunConfig::default();
        c.filter.particles = 300;
        c.threads = 1;
        let run = |c: &RunConfig| {
            crate::run::run(&d, c, &mut |_, _| {})
                .unwrap()
                .summary
                .accuracy
                .unwrap()
        };
        let plain = run(&c);
        c.motion.scale_right_turn = Some(1.0);
        assert_eq!(run(&c), plain);
        c.motion.scale = [1.3, 1.0];
        let ahead = run(&c);
        assert!(
            ahead.forward_bias > plain.forward_bias + 0.01,
            "{ahead:?} vs {plain:?}"
        );
    }

    /// `motion.command_lag` needs velocity commands: with odometry poses the run and the
    /// calibration both refuse it, naming the key or the option.
    #[test]
    fn a_command_lag_needs_velocity_commands() {
        let d = simulated();
        let mut c = RunConfig::default();
        c.motion.command_lag = 0.2;
        let e = crate::run::run(&d, &c, &mut |_, _| {}).unwrap_err();
        assert!(e.to_string().contains("motion.command_lag"), "{e}");
        let opts = CalibrateOptions {
            fit_command_lag: true,
            ..CalibrateOptions::default()
        };
        let e = calibrate(&d, &RunConfig::default(), &opts).unwrap_err();
        assert!(e.to_string().contains("--command-lag"), "{e}");
    }

    /// The velocity-model fit on data the velocity model made: the bundled default scenario
    /// (commands at 10 Hz, frames at 2 Hz, α = (0.01, 0.001, 0.001, 0.01, 0.0005, 0.0005)).
    /// The fit folds γ̂ into ω̂, so it must find α1 = 0.01, α3 = 0.001 + 0.0005 and α4 = 0.01 +
    /// 0.0005; `Best` must prefer it to the odometry model, and `Velocity` on odometry poses
    /// is an error naming the option.
    #[test]
    fn recovers_simulated_velocity_model_parameters() {
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("data/scenarios/default.toml");
        let text = std::fs::read_to_string(path).unwrap();
        let d = mcl_sim::simulate(&mcl_sim::Scenario::from_toml_str(&text).unwrap()).unwrap();
        let opts = CalibrateOptions {
            fit_latency: false,
            fit_mount: false,
            motion_model: MotionChoice::Best,
            ..CalibrateOptions::default()
        };
        let c = calibrate(&d, &RunConfig::default(), &opts).unwrap();
        assert_eq!(c.motion_candidates.len(), 2);
        let (odo, vel) = (&c.motion_candidates[0], &c.motion_candidates[1]);
        assert_eq!(
            (odo.model, vel.model),
            (MotionKind::Odometry, MotionKind::Velocity)
        );
        assert_eq!(odo.parameters, vel.parameters);
        // `Best` keeps the higher likelihood. This scenario drives at a constant 0.5 m/s, where
        // the two models' variances are nearly proportional, so which one wins is not a test
        // here (measured: within 2.2 nats over the 240 intervals); only the rule is checked.
        let best = if vel.mean_log_likelihood > odo.mean_log_likelihood {
            vel
        } else {
            odo
        };
        assert_eq!(&c.motion, best);
        assert_eq!(c.config.motion.model, best.model);
        let a = &vel.alphas;
        assert_eq!(a.len(), 6);
        assert_eq!((a[4], a[5]), (0.0, 0.0));
        // 240 intervals of 0.5 s. α1 sets the translation residual's variance on all of them:
        // relative sd of a variance estimate √(2/n) ≈ 9 %, so 40 % is > 4 sd. α4 + α6 sets
        // the heading residual on the ~25 % of intervals that turn (√(2/60) ≈ 18 %): 75 % is
        // 4 sd. α3 + α5 (heading from translation) is resolved to a factor of 2. Power: σ in
        // place of a variance (α1 = 0.1) or γ̂ left out of the heading (α4 = 0.01 vs 0.0105
        // cannot be told apart here, so that is not claimed) fails the first check.
        assert!((a[0] / 0.01 - 1.0).abs() < 0.4, "{a:?}");
        assert!((a[3] / 0.0105 - 1.0).abs() < 0.75, "{a:?}");
        assert!(a[2] > 0.00075 && a[2] < 0.003, "{a:?}");
        // The simulator's commands are the truth's: the scale is 1 (sd below 0.01 as in
        // `recovers_an_asymmetric_turn_scale`).
        assert!((vel.scale[0] - 1.0).abs() < 0.03 && (vel.scale[1] - 1.0).abs() < 0.03);

        let e = calibrate(
            &simulated(),
            &RunConfig::default(),
            &CalibrateOptions {
                motion_model: MotionChoice::Velocity,
                ..CalibrateOptions::default()
            },
        )
        .unwrap_err();
        assert!(e.to_string().contains("--motion-model"), "{e}");
    }

    /// The multi-horizon fit on data whose model it is (independent odometry noise per
    /// interval, quadratic growth, α = (0.02, 0.01, 0.01, 0.002), unscaled odometry):
    /// horizons of 1, 2, 5 and 10 s over the 0.2 s intervals must recover the α and the scale
    /// as the frame-to-frame fit does, the composite likelihood being consistent when the
    /// model holds. Bad horizons are errors naming the option.
    ///
    /// The robot is driven open loop (a control script, as `simulated()` but without the
    /// waypoint controller). Under the controller, which steers from the true pose, a heading
    /// error is followed by corrective turns: over a span the commands then depend on the
    /// span's own residual, and the composite estimates are biased (measured on `simulated()`
    /// with these horizons: α1 0.046 against 0.02, k_ω 0.95 against 1; docs/accuracy.md).
    /// Here the fit gives α = (0.0195, 0.0112, 0.0090, 0.0020) and scale (1.003, 0.999); the
    /// frame-to-frame fit of the same data (0.0184, 0.0103, 0.0091, 0.0020), (1.003, 1.003).
    #[test]
    fn multi_horizon_fit_recovers_simulated_alphas() {
        // A 10 s cycle of straight runs, turns both ways at several speeds and a turn on the
        // spot, 24 times.
        let cycle = "{ duration = 3.0, v = 0.5, omega = 0.0 }, \
                     { duration = 2.0, v = 0.3, omega = 0.6 }, \
                     { duration = 2.0, v = 0.2, omega = -0.5 }, \
                     { duration = 2.0, v = 0.0, omega = 0.8 }, \
                     { duration = 1.0, v = 0.4, omega = 0.2 }";
        let script = vec![cycle; 24].join(", ");
        let text = format!(
            r#"
name = "calib-open-loop"
seed = 7
duration = 240.0
control_rate = 5.0
measurement_rate = 5.0
[map]
random = {{ count = 25, x = [-10.0, 10.0], y = [-10.0, 10.0], first_id = 1 }}
[trajectory]
start = [0.0, 0.0, 0.0]
script = [{script}]
[motion]
model = "odometry"
alpha = [0.02, 0.01, 0.01, 0.002]
[sensor]
max_range = 8.0
field_of_view = 3.141592653589793
sigma_range = 0.1
sigma_bearing = 0.05
"#
        );
        let d = mcl_sim::simulate(&mcl_sim::Scenario::from_toml_str(&text).unwrap()).unwrap();
        let mut base = RunConfig::default();
        base.motion.growth = Growth::Quadratic;
        let opts = CalibrateOptions {
            fit_latency: false,
            fit_mount: false,
            horizons: vec![1.0, 2.0, 5.0, 10.0],
            ..CalibrateOptions::default()
        };
        let c = calibrate(&d, &base, &opts).unwrap();
        let mo = &c.motion;
        let h: Vec<f64> = mo.horizons.iter().map(|h| h.horizon).collect();
        assert_eq!(h, [0.0, 1.0, 2.0, 5.0, 10.0]);
        assert_eq!(mo.horizons[0].spans, mo.intervals);
        assert!(mo.horizons.iter().all(|h| h.spans > 1000), "{mo:?}");
        // The bounds of `recovers_simulated_parameters`, 5 sd of the frame-to-frame estimator
        // for the same 1,200 intervals (this script turns more, so α1 and α4 are, if anything,
        // better resolved). The composite estimator uses the same data, its overlapping spans
        // add no information, so it is not claimed to be tighter.
        assert!((mo.scale[0] - 1.0).abs() < 0.015, "{mo:?}");
        assert!((mo.scale[1] - 1.0).abs() < 0.05, "{mo:?}");
        let a = &mo.alphas;
        assert!((a[0] / 0.02 - 1.0).abs() < 0.45, "{a:?}");
        assert!((a[2] / 0.01 - 1.0).abs() < 0.2, "{a:?}");
        assert!(a[1] > 0.005 && a[1] < 0.02, "{a:?}");
        assert!(a[3] > 0.001 && a[3] < 0.004, "{a:?}");

        for bad in [0.0, -1.0, f64::NAN, f64::INFINITY, 1e6] {
            let o = CalibrateOptions {
                horizons: vec![1.0, bad],
                ..opts.clone()
            };
            let e = calibrate(&d, &base, &o).unwrap_err().to_string();
            assert!(
                e.contains("--horizons") && e.contains(&bad.to_string()),
                "{e}"
            );
        }
    }

    /// The multi-horizon fit recovers an injected scale: the bow-tie of
    /// `recovers_an_asymmetric_turn_scale` (commands overstating v by 1/0.95 and right turns
    /// by 1/0.8), horizons 1, 2, 5, 10 s.
    #[test]
    fn multi_horizon_fit_recovers_an_injected_scale() {
        let d = bow_tie_overstated();
        let opts = CalibrateOptions {
            fit_latency: false,
            fit_mount: false,
            fit_turn_asymmetry: true,
            horizons: vec![1.0, 2.0, 5.0, 10.0],
            ..CalibrateOptions::default()
        };
        let mo = calibrate(&d, &RunConfig::default(), &opts).unwrap().motion;
        // The bounds of `recovers_an_asymmetric_turn_scale` (> 3 sd of the frame-to-frame
        // estimator); a swapped left/right (0.8 vs 1.0) fails.
        assert!((mo.scale[0] - 0.95).abs() < 0.03, "{mo:?}");
        assert!((mo.scale[1] - 1.0).abs() < 0.03, "{mo:?}");
        assert!((mo.scale_right_turn.unwrap() - 0.8).abs() < 0.03, "{mo:?}");
    }

    #[test]
    fn no_ground_truth_is_a_clear_error() {
        let mut d = simulated();
        d.ground_truth = None;
        let e = calibrate(&d, &RunConfig::default(), &CalibrateOptions::default()).unwrap_err();
        assert!(matches!(e, CalibrateError::NoGroundTruth));
        assert!(e.to_string().contains("no ground truth"), "{e}");
    }
}
