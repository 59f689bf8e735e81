//! The run itself: a dataset and a configuration in, an estimate track and its accuracy out.

use super::config::{
    Growth, InitMode, InjectionKind, MotionKind, PrecisionKind, RangeKind, RunConfig,
};
use mcl_data::{CommandIntegrator, Controls, Dataset, GroundTruthTrack};
use mcl_filter::{
    AugmentedConfig, Estimate, FilterConfig, FilterError, Initialization, Injection, KldConfig,
    ParticleFilter, Region, ResamplePolicy, UpdateStatus,
};
use mcl_geometry::{Pose2, PoseGaussian, angle_diff};
use mcl_likelihood::{
    Detection, Landmark, LandmarkMap, LandmarkModel, Precision, RangeBearing, RangeMeasure,
    SensorSpec,
};
use mcl_sampling::{
    MotionModel, OdometryControl, OdometryModel, VarianceGrowth, VelocityControl, VelocityModel,
};
use serde::Serialize;
use std::fmt;
use std::time::Instant;

/// Ground-truth gaps longer than this (s) are flagged by the interpolation.
const TRUTH_MAX_GAP: f64 = 0.5;

/// Smallest `cos φ` a depth reading may have (|φ| ≤ 84°): a depth is measured ahead of the
/// sensor, and dividing by a cosine near 0 would turn noise into kilometres.
const DEPTH_MIN_COS: f64 = 0.1;

/// A detection's range as the model expects it (`measurement.range_kind`): the Euclidean
/// distance `range − bias`; for a `"depth"` reading the distance `(range − bias) / cos φ`; for
/// a `"depth_exact"` reading the depth `range − bias` itself (the model predicts depths).
///
/// # Errors
/// A depth reading (either kind) with `cos φ` < [`DEPTH_MIN_COS`]: both depth kinds accept
/// the same readings.
pub(crate) fn model_range(
    kind: RangeKind,
    range: f64,
    bearing: f64,
    bias: f64,
) -> Result<f64, String> {
    if kind.is_depth() {
        let c = bearing.cos();
        if c < DEPTH_MIN_COS {
            let name = match kind {
                RangeKind::DepthExact => "depth_exact",
                _ => "depth",
            };
            return Err(format!(
                "\"{name}\": a detection at bearing {bearing} rad is not ahead of the sensor"
            ));
        }
        if kind == RangeKind::Depth {
            return Ok((range - bias) / c);
        }
    }
    Ok(range - bias)
}

/// The velocity commands as the robot executes them through a first-order lag of time
/// constant `lag` (s): the executed `(v, ω)` obeys `ẋ = (u − x) / T` with `u` the held command
/// and `x = 0` before the first command (the robot starts at rest).
///
/// # Formula
/// ```text
/// over [t_k, t_k+1), Δ = t_k+1 − t_k, command u_k, state x_k at t_k:
///   x(t)   = u_k + (x_k − u_k) e^{−(t − t_k)/T}
///   x_k+1  = u_k + (x_k − u_k) e^{−Δ/T}
///   output = u_k + (x_k − u_k) (T/Δ) (1 − e^{−Δ/T})   (the mean of x over the interval)
/// ```
/// Each record is replaced by its interval mean, so the integral of the executed motion over
/// every whole command interval is exact; within an interval (15 ms for MRCLAM) it is held.
/// The last record (no end) is passed through. `lag = 0` returns the commands unchanged.
pub(crate) fn lag_commands(
    commands: &[mcl_data::VelocityCommand],
    lag: f64,
) -> Vec<mcl_data::VelocityCommand> {
    if lag <= 0.0 {
        return commands.to_vec();
    }
    let (mut xv, mut xw) = (0.0, 0.0);
    let mut out = Vec::with_capacity(commands.len());
    for (k, c) in commands.iter().enumerate() {
        let Some(next) = commands.get(k + 1) else {
            out.push(*c);
            break;
        };
        let dt = next.t - c.t;
        let e = (-dt / lag).exp();
        // (T/Δ)(1 − e^{−Δ/T}) → 1 as Δ → 0: a zero-length interval outputs the state.
        let f = if dt > 0.0 {
            lag / dt * -(-dt / lag).exp_m1()
        } else {
            1.0
        };
        out.push(mcl_data::VelocityCommand {
            t: c.t,
            v: c.v + (xv - c.v) * f,
            omega: c.omega + (xw - c.omega) * f,
        });
        xv = c.v + (xv - c.v) * e;
        xw = c.omega + (xw - c.omega) * e;
    }
    out
}

/// χ²₂ at 0.95: the 95 % position ellipse.
const CHI2_2_95: f64 = 5.991_464_547_107_979;

/// One row of the estimate track: the estimate after a frame's update.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct TrackRow {
    /// Time of the estimate (s, relative to the dataset's `t0`): the frame's stamp minus the
    /// configured latency.
    pub t: f64,
    /// Estimated x (m).
    pub x: f64,
    /// Estimated y (m).
    pub y: f64,
    /// Estimated heading (rad).
    pub theta: f64,
    /// Covariance entries `xx, xy, xθ, yy, yθ, θθ`.
    pub cov: [f64; 6],
    /// ESS after the update, before any resample.
    pub ess: f64,
    /// Particle count after the step.
    pub particles: usize,
}

/// Accuracy against ground truth.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Accuracy {
    /// Frames that had ground truth at their time.
    pub frames: usize,
    /// Root-mean-square position error (m).
    pub position_rmse: f64,
    /// Root-mean-square heading error (rad).
    pub heading_rmse: f64,
    /// Largest position error (m).
    pub max_position_error: f64,
    /// Fraction of frames whose true position lies inside the estimate's 95 % ellipse.
    pub inside_95: f64,
    /// Mean position error along the true heading (m): positive when the estimate runs ahead.
    pub forward_bias: f64,
}

/// What a run did.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RunSummary {
    /// The dataset's name.
    pub dataset: String,
    /// Measurement frames processed.
    pub frames: usize,
    /// Particles after the last step.
    pub particles: usize,
    /// Mean particle count over the steps.
    pub mean_particles: f64,
    /// Wall-clock time of the filter loop (s).
    pub run_time_s: f64,
    /// Updates that were degenerate (weights reset to uniform).
    pub degenerate_updates: usize,
    /// Accuracy, when the dataset has ground truth.
    pub accuracy: Option<Accuracy>,
}

/// A snapshot of the particle cloud, for the plot.
#[derive(Clone, Debug, PartialEq)]
pub struct Cloud {
    /// Time of the snapshot (s).
    pub t: f64,
    /// Particle positions (a subsample of at most [`CLOUD_POINTS`]).
    pub points: Vec<(f64, f64)>,
}

/// Most particles kept per cloud snapshot.
pub const CLOUD_POINTS: usize = 400;
/// Cloud snapshots kept per run.
pub const CLOUDS: usize = 6;

/// Everything a run produces.
#[derive(Clone, Debug, PartialEq)]
pub struct RunOutput {
    /// One row per frame.
    pub track: Vec<TrackRow>,
    /// The summary.
    pub summary: RunSummary,
    /// A few particle clouds.
    pub clouds: Vec<Cloud>,
    /// The ground truth at each row's time, where known.
    pub truth: Vec<Option<Pose2>>,
}

/// Why a run failed.
#[derive(Debug)]
#[non_exhaustive]
pub enum RunError {
    /// The configuration cannot be used with this dataset.
    Config {
        /// The config key.
        key: String,
        /// What is wrong.
        message: String,
    },
    /// The dataset is invalid.
    Data(mcl_data::Error),
    /// The filter failed at a frame.
    Filter {
        /// Index of the frame.
        frame: usize,
        /// The error.
        source: FilterError,
    },
    /// No estimate could be formed at a frame.
    Estimate {
        /// Index of the frame.
        frame: usize,
        /// The error.
        source: mcl_filter::EstimateError,
    },
    /// A number the run would report is not finite ([`super::check_finite`]'s message: the
    /// first frame whose estimate or ground truth is NaN or infinite, or the accuracy figure).
    NonFinite(String),
}

impl fmt::Display for RunError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Config { key, message } => write!(f, "config key `{key}`: {message}"),
            Self::Data(e) => write!(f, "{e}"),
            Self::Filter { frame, source } => write!(f, "frame {frame}: {source}"),
            Self::Estimate { frame, source } => write!(f, "frame {frame}: {source}"),
            Self::NonFinite(message) => f.write_str(message),
        }
    }
}

/// The message of every variant already holds its cause's text (and the cause is in the
/// variant's fields), so `source` returns none: with both, a report that walks the chain
/// (`anyhow`'s `{:#}`) printed the cause twice.
impl std::error::Error for RunError {}

fn config_error(key: &str, message: impl fmt::Display) -> RunError {
    RunError::Config {
        key: key.into(),
        message: message.to_string(),
    }
}

/// The landmarks' bounding box grown by 1 m, the default arena.
fn arena(dataset: &Dataset) -> Result<Region, RunError> {
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for l in &dataset.landmarks {
        (x0, x1, y0, y1) = (x0.min(l.x), x1.max(l.x), y0.min(l.y), y1.max(l.y));
    }
    Region::new(x0 - 1.0, x1 + 1.0, y0 - 1.0, y1 + 1.0).map_err(|e| {
        config_error(
            "init.region",
            format!("no region given and {e} from the landmarks"),
        )
    })
}

/// The per-frame motion: the controls that move the particles from one frame time to the next.
trait Motion {
    type Model: MotionModel;
    fn controls(
        &mut self,
        t_a: f64,
        t_b: f64,
        out: &mut Vec<<Self::Model as MotionModel>::Control>,
    ) -> Result<(), RunError>;
}

/// Odometry increments between frame times, from velocity commands or odometry poses.
enum OdometrySource<'a> {
    Commands(CommandIntegrator<'a>),
    Poses(GroundTruthTrack),
}

struct OdometryMotion<'a> {
    source: OdometrySource<'a>,
    /// `[k_v, k_ω, k_ω for right turns]` (`motion.scale`, `motion.scale_right_turn`) for
    /// odometry poses (commands are scaled before integration).
    scale: [f64; 3],
}

impl Motion for OdometryMotion<'_> {
    type Model = OdometryModel;
    fn controls(
        &mut self,
        t_a: f64,
        t_b: f64,
        out: &mut Vec<OdometryControl>,
    ) -> Result<(), RunError> {
        let inc = match &self.source {
            OdometrySource::Commands(c) => c.increment(t_a, t_b).map_err(RunError::Data)?,
            OdometrySource::Poses(track) => match (track.at(t_a), track.at(t_b)) {
                (Some(a), Some(b)) => {
                    let inc = a.pose.between(&b.pose);
                    let [k_v, k_w, k_right] = self.scale;
                    let k_w = if inc.theta() < 0.0 { k_right } else { k_w };
                    Pose2::new_unchecked(k_v * inc.x(), k_v * inc.y(), k_w * inc.theta())
                }
                // Outside the odometry's span the robot is taken to be at rest.
                _ => Pose2::identity(),
            },
        };
        out.push(OdometryControl::from_poses(&Pose2::identity(), &inc));
        Ok(())
    }
}

/// The velocity commands held over `[t_a, t_b]`, one control per command interval.
struct VelocityMotion<'a> {
    commands: &'a [mcl_data::VelocityCommand],
}

impl Motion for VelocityMotion<'_> {
    type Model = VelocityModel;
    fn controls(
        &mut self,
        t_a: f64,
        t_b: f64,
        out: &mut Vec<VelocityControl>,
    ) -> Result<(), RunError> {
        held_commands(self.commands, t_a, t_b, out).map_err(|e| config_error("controls", e))
    }
}

/// Appends to `out` the velocity commands held over `[t_a, t_b]`, one control per command
/// interval, cut at `t_a` and `t_b`: the controls the velocity model predicts with (and that
/// `mcl calibrate` fits it over).
///
/// # Errors
/// A command that is not finite.
pub(crate) fn held_commands(
    c: &[mcl_data::VelocityCommand],
    t_a: f64,
    t_b: f64,
    out: &mut Vec<VelocityControl>,
) -> Result<(), mcl_sampling::ParameterError> {
    let mut k = c.partition_point(|r| r.t <= t_a).saturating_sub(1);
    while k < c.len() && c[k].t < t_b {
        let start = c[k].t.max(t_a);
        let end = c.get(k + 1).map_or(t_b, |n| n.t.min(t_b));
        if end > start {
            out.push(VelocityControl::new(c[k].v, c[k].omega, end - start)?);
        }
        k += 1;
    }
    Ok(())
}

/// Runs the filter over every frame of `dataset`.
///
/// `progress(done, total)` is called after each frame.
///
/// # Errors
/// [`RunError`] naming the config key, the dataset problem, or the frame that failed; and
/// [`RunError::NonFinite`] if a reported number (an estimate, its covariance, the ground truth
/// at a frame, an accuracy figure) would be NaN or infinite.
pub fn run(
    dataset: &Dataset,
    config: &RunConfig,
    progress: &mut (dyn FnMut(usize, usize) + Send),
) -> Result<RunOutput, RunError> {
    config.validate().map_err(|e| RunError::Config {
        key: e.key,
        message: e.message,
    })?;
    dataset.validate().map_err(RunError::Data)?;
    let pool = {
        let mut b = rayon::ThreadPoolBuilder::new();
        if config.threads > 0 {
            b = b.num_threads(config.threads);
        }
        b.build().map_err(|e| config_error("threads", e))?
    };
    // `motion.scale`: velocity commands are scaled before they are integrated (odometry poses
    // are scaled per increment by `OdometryMotion`). [1, 1] leaves the dataset's own stream.
    // `motion.command_lag` acts first (the drive's response to the command), then the scale
    // (the wheels' calibration, by the sign of the executed turn).
    let scaled;
    let controls = match &dataset.controls {
        Controls::Odometry(_) if config.motion.command_lag > 0.0 => {
            return Err(config_error(
                "motion.command_lag",
                "a command lag needs velocity commands; this dataset has odometry poses",
            ));
        }
        Controls::Velocity(c)
            if config.motion.scale != [1.0, 1.0]
                || config.motion.scale_right_turn.is_some()
                || config.motion.command_lag > 0.0 =>
        {
            let [k_v, k_w] = config.motion.scale;
            let k_right = config.motion.scale_right_turn.unwrap_or(k_w);
            scaled = Controls::Velocity(
                lag_commands(c, config.motion.command_lag)
                    .iter()
                    .map(|r| mcl_data::VelocityCommand {
                        t: r.t,
                        v: k_v * r.v,
                        omega: if r.omega < 0.0 { k_right } else { k_w } * r.omega,
                    })
                    .collect(),
            );
            &scaled
        }
        other => other,
    };
    pool.install(|| match (config.motion.model, controls) {
        (MotionKind::Odometry, Controls::Velocity(commands)) => {
            let integ = CommandIntegrator::new(commands).map_err(RunError::Data)?;
            run_with(
                dataset,
                config,
                OdometryMotion {
                    source: OdometrySource::Commands(integ),
                    scale: [1.0; 3],
                },
                progress,
            )
        }
        (MotionKind::Odometry, Controls::Odometry(poses)) => {
            let track = GroundTruthTrack::new(poses, f64::INFINITY).map_err(RunError::Data)?;
            run_with(
                dataset,
                config,
                OdometryMotion {
                    source: OdometrySource::Poses(track),
                    scale: [
                        config.motion.scale[0],
                        config.motion.scale[1],
                        config
                            .motion
                            .scale_right_turn
                            .unwrap_or(config.motion.scale[1]),
                    ],
                },
                progress,
            )
        }
        (MotionKind::Velocity, Controls::Velocity(commands)) => {
            run_with(dataset, config, VelocityMotion { commands }, progress)
        }
        (MotionKind::Velocity, _) => Err(config_error(
            "motion.model",
            "the velocity model needs velocity commands; this dataset has odometry poses",
        )),
        (_, other) => Err(config_error(
            "motion.model",
            format!("unsupported control stream {}", other.kind_name()),
        )),
    })
}

trait BuildModel: MotionModel + Sized {
    fn build(config: &RunConfig) -> Result<Self, RunError>;
}

impl BuildModel for OdometryModel {
    fn build(config: &RunConfig) -> Result<Self, RunError> {
        let a = &config.motion.alphas;
        let growth = match config.motion.growth {
            Growth::Quadratic => VarianceGrowth::Quadratic,
            Growth::Linear => VarianceGrowth::Linear,
        };
        OdometryModel::with_growth([a[0], a[1], a[2], a[3]], growth)
            .map(|m| m.with_precision(precision(config.motion.precision)))
            .map_err(|e| config_error("motion.alphas", e))
    }
}

impl BuildModel for VelocityModel {
    fn build(config: &RunConfig) -> Result<Self, RunError> {
        let a = &config.motion.alphas;
        VelocityModel::new([a[0], a[1], a[2], a[3], a[4], a[5]])
            .map(|m| m.with_precision(precision(config.motion.precision)))
            .map_err(|e| config_error("motion.alphas", e))
    }
}

/// A config's precision setting as the models take it.
fn precision(kind: PrecisionKind) -> Precision {
    match kind {
        PrecisionKind::Double => Precision::Double,
        PrecisionKind::Single => Precision::Single,
    }
}

fn sensor_model(config: &RunConfig) -> Result<LandmarkModel, RunError> {
    let m = &config.measurement;
    let mut model = LandmarkModel::new(m.sigma_range, m.sigma_bearing)
        .map_err(|e| config_error("measurement", e))?;
    if let Some(s) = m.sigma_signature {
        model = model
            .with_sigma_signature(s)
            .map_err(|e| config_error("measurement.sigma_signature", e))?;
    }
    let rate = 0.0;
    let spec = SensorSpec::new(m.max_range, m.field_of_view, rate)
        .map_err(|e| config_error("measurement", e))?;
    model = model
        .with_sensor(spec)
        .map_err(|e| config_error("measurement", e))?;
    if m.robust > 0.0 {
        model = model
            .with_robust(m.robust)
            .map_err(|e| config_error("measurement.robust", e))?;
    }
    if m.common_bearing > 0.0 {
        model = model
            .with_common_bearing(m.common_bearing)
            .map_err(|e| config_error("measurement.common_bearing", e))?;
    }
    if m.range_kind == RangeKind::DepthExact {
        model = model.with_range_measure(RangeMeasure::Depth);
    }
    model = model.with_precision(precision(m.precision));
    let [x, y, t] = m.robot_from_sensor;
    let mount =
        Pose2::new(x, y, t).map_err(|e| config_error("measurement.robot_from_sensor", e))?;
    model
        .with_robot_from_sensor(mount)
        .map_err(|e| config_error("measurement.robot_from_sensor", e))
}

fn row(t: f64, e: &Estimate, ess: f64, particles: usize) -> TrackRow {
    let c = |r: usize, k: usize| e.cov.col(k)[r];
    TrackRow {
        t,
        x: e.mean.x(),
        y: e.mean.y(),
        theta: e.mean.theta(),
        cov: [c(0, 0), c(0, 1), c(0, 2), c(1, 1), c(1, 2), c(2, 2)],
        ess,
        particles,
    }
}

fn run_with<D: Motion>(
    dataset: &Dataset,
    config: &RunConfig,
    mut motion: D,
    progress: &mut (dyn FnMut(usize, usize) + Send),
) -> Result<RunOutput, RunError>
where
    D::Model: BuildModel,
{
    let model = D::Model::build(config)?;
    let sensor = sensor_model(config)?;
    let map = LandmarkMap::new(
        dataset
            .landmarks
            .iter()
            .map(|l| {
                let lm = Landmark::new(l.id, l.x, l.y);
                match l.signature {
                    Some(s) => lm.with_signature(s),
                    None => lm,
                }
            })
            .collect(),
    )
    .map_err(|e| config_error("landmarks", e))?;
    let truth = match &dataset.ground_truth {
        Some(gt) if !gt.is_empty() => {
            Some(GroundTruthTrack::new(gt, TRUTH_MAX_GAP).map_err(RunError::Data)?)
        }
        _ => None,
    };
    let latency = config.measurement.latency;
    let bias = config.measurement.range_bias;
    let range_kind = config.measurement.range_kind;
    let t_start = dataset.controls.time(0).unwrap_or(0.0);
    let region = match config.init.region {
        Some([x0, x1, y0, y1]) => {
            Region::new(x0, x1, y0, y1).map_err(|e| config_error("init.region", e))?
        }
        None => arena(dataset)?,
    };
    let init = match config.init.mode {
        InitMode::Global => Initialization::Uniform(region),
        InitMode::Tracking => {
            let pose = match (config.init.pose, &truth) {
                (Some([x, y, t]), _) => Pose2::new_unchecked(x, y, t),
                (None, Some(track)) => {
                    let t0 = dataset
                        .frames
                        .first()
                        .map_or(t_start, |f| (f.t - latency).min(t_start));
                    track
                        .at(t0.max(track.span().0))
                        .map(|g| g.pose)
                        .ok_or_else(|| {
                            config_error(
                                "init.pose",
                                "no start pose given and no ground truth at the start time",
                            )
                        })?
                }
                (None, None) => {
                    return Err(config_error(
                        "init.pose",
                        "tracking needs a start pose: the dataset has no ground truth",
                    ));
                }
            };
            let s = config.init.sigma;
            let prior = PoseGaussian::from_variances(pose, [s[0] * s[0], s[1] * s[1], s[2] * s[2]])
                .map_err(|e| config_error("init.sigma", e))?;
            Initialization::Gaussian(prior)
        }
    };
    let f = &config.filter;
    let mut fc = FilterConfig::new(f.particles, config.seed);
    // The weights' exponentials follow the likelihood's precision.
    fc.weight_precision = precision(config.measurement.precision);
    fc.scheme = f
        .resampler
        .parse()
        .map_err(|e| config_error("filter.resampler", e))?;
    fc.policy = ResamplePolicy::ess_below(f.resample_threshold)
        .map_err(|e| config_error("filter.resample_threshold", e))?;
    if let Some(k) = &f.kld {
        fc.kld = Some(
            KldConfig::new(k.epsilon, k.min_particles, k.max_particles)
                .and_then(|c| c.with_confidence(k.confidence))
                .map_err(|e| config_error("filter.kld", e))?,
        );
    }
    if let Some(a) = &f.augmented {
        let injection = match a.injection {
            InjectionKind::Uniform => Injection::Uniform(region),
            InjectionKind::Sensor => Injection::SensorResetting { fallback: region },
        };
        fc.augmented = Some(AugmentedConfig {
            alpha_slow: a.alpha_slow,
            alpha_fast: a.alpha_fast,
            reset_on_positive_probability: true,
            injection,
        });
    }
    let mut filter =
        ParticleFilter::new(model, sensor, fc, init).map_err(|e| RunError::Filter {
            frame: 0,
            source: e,
        })?;

    let n_frames = dataset.frames.len();
    let snapshot_every = (n_frames / CLOUDS).max(1);
    let mut track = Vec::with_capacity(n_frames);
    let mut truth_rows = Vec::with_capacity(n_frames);
    let mut clouds = Vec::new();
    let mut controls = Vec::new();
    let mut detections: Vec<Detection> = Vec::new();
    let mut degenerate = 0;
    let mut particle_sum = 0.0;
    let mut t_prev = t_start;
    let started = Instant::now();
    for (i, frame) in dataset.frames.iter().enumerate() {
        let t = frame.t - latency;
        controls.clear();
        if t > t_prev {
            motion.controls(t_prev, t, &mut controls)?;
            t_prev = t;
        }
        detections.clear();
        for d in &frame.detections {
            let range = model_range(range_kind, d.range, d.bearing, bias)
                .map_err(|e| config_error("measurement.range_kind", format!("frame {i}: {e}")))?;
            let mut m = RangeBearing::new(range, d.bearing);
            if let Some(s) = d.signature {
                m = m.with_signature(s);
            }
            detections.push(match d.landmark_id {
                Some(id) => Detection::known(id, m),
                None => Detection::unknown(m),
            });
        }
        let report = filter
            .step_controls(&controls, &detections, &map)
            .map_err(|e| RunError::Filter {
                frame: i,
                source: e,
            })?;
        if matches!(report.update, UpdateStatus::Degenerate(_)) {
            degenerate += 1;
        }
        let estimate = match filter.best_estimate() {
            Ok((e, _)) => e,
            Err(_) => filter.estimate().map_err(|e| RunError::Estimate {
                frame: i,
                source: e,
            })?,
        };
        particle_sum += report.particles as f64;
        track.push(row(t, &estimate, report.ess, report.particles));
        truth_rows.push(truth.as_ref().and_then(|g| g.at(t)).map(|g| g.pose));
        if i % snapshot_every == 0 && clouds.len() < CLOUDS {
            let p = filter.particles();
            let stride = p.len().div_ceil(CLOUD_POINTS).max(1);
            clouds.push(Cloud {
                t,
                points: (0..p.len())
                    .step_by(stride)
                    .map(|j| (p.x[j], p.y[j]))
                    .collect(),
            });
        }
        progress(i + 1, n_frames);
    }
    let run_time_s = started.elapsed().as_secs_f64();
    let accuracy = accuracy(&track, &truth_rows);
    let summary = RunSummary {
        dataset: dataset.name.clone(),
        frames: n_frames,
        particles: filter.len(),
        mean_particles: if n_frames > 0 {
            particle_sum / n_frames as f64
        } else {
            filter.len() as f64
        },
        run_time_s,
        degenerate_updates: degenerate,
        accuracy,
    };
    let output = RunOutput {
        track,
        summary,
        clouds,
        truth: truth_rows,
    };
    // Never a NaN or an infinity reported as a result.
    super::check_finite(&output).map_err(RunError::NonFinite)?;
    Ok(output)
}

/// Accuracy of a track against the ground truth at its rows' times.
pub fn accuracy(track: &[TrackRow], truth: &[Option<Pose2>]) -> Option<Accuracy> {
    let (mut n, mut se, mut she, mut max, mut inside, mut fwd) =
        (0usize, 0.0, 0.0, 0.0f64, 0usize, 0.0);
    for (r, g) in track.iter().zip(truth) {
        let Some(g) = g else { continue };
        let (dx, dy) = (r.x - g.x(), r.y - g.y());
        let e2 = dx * dx + dy * dy;
        let he = angle_diff(r.theta, g.theta());
        n += 1;
        se += e2;
        she += he * he;
        // Not `max.max(e)`, which skips a NaN: a NaN error makes the maximum NaN.
        let e = e2.sqrt();
        if e.is_nan() || e > max {
            max = e;
        }
        fwd += dx * g.theta().cos() + dy * g.theta().sin();
        let (a, b, c) = (r.cov[0], r.cov[1], r.cov[3]);
        let det = a * c - b * b;
        if det > 0.0 && (c * dx * dx - 2.0 * b * dx * dy + a * dy * dy) / det <= CHI2_2_95 {
            inside += 1;
        }
    }
    (n > 0).then(|| Accuracy {
        frames: n,
        position_rmse: (se / n as f64).sqrt(),
        heading_rmse: (she / n as f64).sqrt(),
        max_position_error: max,
        inside_95: inside as f64 / n as f64,
        forward_bias: fwd / n as f64,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn track_row(x: f64) -> TrackRow {
        TrackRow {
            t: 0.0,
            x,
            y: 0.0,
            theta: 0.0,
            cov: [1.0, 0.0, 0.0, 1.0, 0.0, 1.0],
            ess: 1.0,
            particles: 1,
        }
    }

    #[test]
    fn the_maximum_error_does_not_skip_a_nan() {
        let truth = vec![Some(Pose2::new_unchecked(0.0, 0.0, 0.0)); 3];
        // Errors 3, NaN, 1: `f64::max` would report 3.
        let track = [track_row(3.0), track_row(f64::NAN), track_row(1.0)];
        let a = accuracy(&track, &truth).expect("ground truth at every row");
        assert!(a.max_position_error.is_nan(), "{a:?}");
        let track = [track_row(3.0), track_row(-4.0), track_row(1.0)];
        assert_eq!(accuracy(&track, &truth).unwrap().max_position_error, 4.0);
    }
}
