//! The configuration of `mcl run`: one TOML document, every field with a default.

use serde::{Deserialize, Serialize};
use std::fmt;

/// Most worker threads (`threads`, `--threads`), as `mcl bench` allows: more only cost time
/// spawning and scheduling threads.
pub const MAX_THREADS: usize = 1024;
/// Most particles (`filter.particles`, `filter.kld.min_particles`, `filter.kld.max_particles`):
/// 10⁸ particles hold 6 GB of filter buffers (60 bytes each; 84 with KLD-sampling).
pub const MAX_PARTICLES: usize = 100_000_000;
/// Largest `measurement.latency` (s): a camera's frame is not ten seconds old.
pub const MAX_LATENCY: f64 = 10.0;
/// Largest `motion.command_lag` (s).
pub const MAX_COMMAND_LAG: f64 = 10.0;
/// Largest coefficient of `motion.alphas` (a variance per squared motion: 10³ is a standard
/// deviation of some 30 times the motion itself).
pub const MAX_ALPHA: f64 = 1e3;
/// Largest factor of `motion.scale` and `motion.scale_right_turn`.
pub const MAX_SCALE: f64 = 100.0;
/// Largest `measurement.sigma_bearing` and `measurement.common_bearing` (rad): a full turn.
pub const MAX_SIGMA_BEARING: f64 = std::f64::consts::TAU;

/// Which motion model drives the prediction.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MotionKind {
    /// `sample_motion_model_odometry` over odometry increments between frames (velocity
    /// commands are integrated exactly into increments first).
    Odometry,
    /// `sample_motion_model_velocity`, one prediction per held command interval.
    Velocity,
}

/// How the odometry model's variance grows with the motion.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Growth {
    /// The book's variance ∝ step² (depends on the update rate).
    Quadratic,
    /// Variance ∝ step length: the same path gives the same spread at any update rate.
    Linear,
}

/// The motion model section.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MotionConfig {
    /// `"odometry"` or `"velocity"`.
    pub model: MotionKind,
    /// α1..α4 (odometry) or α1..α6 (velocity): coefficients of variances.
    pub alphas: Vec<f64>,
    /// Odometry variance growth (`"linear"` or `"quadratic"`).
    pub growth: Growth,
    /// `[k_v, k_ω]`: the velocity commands (or the odometry increments' translation and
    /// rotations) are multiplied by these before the motion model sees them: a calibrated
    /// odometry scale (`mcl calibrate` fits it). `[1, 1]` = use the commands as given.
    #[serde(deserialize_with = "mcl_data::exact::array")]
    pub scale: [f64; 2],
    /// `k_ω` for right turns (ω < 0) when the robot turns unequally well both ways (unequal
    /// wheels, a differential drive's classic systematic error); absent = `scale[1]` for both.
    pub scale_right_turn: Option<f64>,
    /// Time constant `T` (s) of a first-order lag between the velocity commands and the
    /// robot's motion: the robot's `(v, ω)` follows the command as `ẋ = (u − x) / T` (a drive's
    /// acceleration response), applied before `scale`. 0 (the default) = the commands act at
    /// once. Only for velocity commands; `mcl calibrate --command-lag` fits it.
    pub command_lag: f64,
    /// The precision of the filter's prediction loop: `"double"` (the default) or `"single"`
    /// (the motion model's noise samples and heading `sin_cos` in `f32`, the poses in `f64`;
    /// see `mcl_sampling::OdometryModel::with_precision` and `VelocityModel::with_precision`).
    pub precision: PrecisionKind,
}

impl Default for MotionConfig {
    fn default() -> Self {
        Self {
            model: MotionKind::Odometry,
            alphas: vec![0.03, 0.002, 0.002, 0.001],
            growth: Growth::Linear,
            scale: [1.0, 1.0],
            scale_right_turn: None,
            command_lag: 0.0,
            precision: PrecisionKind::Double,
        }
    }
}

/// What a detection's range measures.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RangeKind {
    /// The Euclidean distance from the sensor to the landmark.
    Euclidean,
    /// The distance along the sensor's optical axis, `r cos φ` (a camera that ranges by a
    /// landmark's apparent size measures depth, not distance). `mcl run` turns it into a
    /// distance, `(range − range_bias) / cos(bearing)`, before the model sees it: an
    /// approximation (the noise is constant in distance, and the measured bearing converts).
    Depth,
    /// `"depth_exact"`: the same reading as [`RangeKind::Depth`], modelled exactly: the model
    /// predicts the depth, `range − range_bias ~ N(r̂ cos φ̂, sigma_range²)` with r̂ and φ̂ the
    /// predicted distance and bearing in the sensor frame, so `sigma_range` is the depth
    /// noise. The bearing term is unchanged.
    #[serde(rename = "depth_exact")]
    DepthExact,
}

impl RangeKind {
    /// Whether the ranges are depths along the sensor's axis (either depth kind).
    pub fn is_depth(self) -> bool {
        matches!(self, Self::Depth | Self::DepthExact)
    }
}

/// The measurement model section.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MeasurementConfig {
    /// Range noise standard deviation (m): of the distance, or with `range_kind =
    /// "depth_exact"` of the depth.
    pub sigma_range: f64,
    /// Bearing noise standard deviation (rad). With `common_bearing > 0` it is the part of
    /// the bearing noise that is independent between the detections of one frame.
    pub sigma_bearing: f64,
    /// Standard deviation τ (rad) of a bearing error common to all the detections of one
    /// frame (a heading offset between the camera and the robot that the frame's bearings
    /// share), on top of the independent `sigma_bearing`; 0 = off (the default: bearings
    /// independent). Needs `robust = 0`. See `mcl_likelihood::LandmarkModel::with_common_bearing`.
    pub common_bearing: f64,
    /// Signature noise standard deviation (unitless), if signatures are used.
    pub sigma_signature: Option<f64>,
    /// Subtracted from every measured range (m): a calibrated range bias.
    pub range_bias: f64,
    /// What the ranges measure: `"euclidean"` (the default), `"depth"` (along the sensor's
    /// axis, converted to a distance; see [`RangeKind::Depth`]) or `"depth_exact"` (the same,
    /// modelled as a depth; see [`RangeKind::DepthExact`]).
    pub range_kind: RangeKind,
    /// Sensor latency (s): a frame stamped `t` is the scene at `t − latency`.
    pub latency: f64,
    /// Robust mixture weight `z_rand` of a uniform outlier density, 0 = off.
    pub robust: f64,
    /// Sensor maximum range (m); needed for the robust option, the support of its uniform
    /// outlier density, and without `robust > 0` it has no effect (the likelihood does not gate
    /// detections). `inf` = unbounded.
    pub max_range: f64,
    /// Sensor field of view (rad, full width, ≤ 2π): like `max_range`, it bounds the robust
    /// mixture's uniform density and has no effect without `robust > 0`.
    pub field_of_view: f64,
    /// Sensor mounting pose on the robot `(x, y, θ)`.
    #[serde(deserialize_with = "mcl_data::exact::array")]
    pub robot_from_sensor: [f64; 3],
    /// The precision of the filter's likelihood loop: `"double"` (the default) or
    /// `"single"` (each (particle, detection) pair computed in `f32`, the log-weights in
    /// `f64`: about 1.7× faster on that loop, within the bound documented on
    /// `mcl_likelihood::LandmarkModel::with_precision`; and the log-weights' exponentials by
    /// `mcl_math::exp_single`, relative error below 1.1e-8: `FilterConfig::weight_precision`).
    pub precision: PrecisionKind,
}

/// The precision of a model's batch loop (`mcl_math::Precision`): `measurement.precision` and
/// `motion.precision`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PrecisionKind {
    /// Every operation in `f64`.
    #[default]
    Double,
    /// The loop's arithmetic in `f32`, the state in `f64`.
    Single,
}

impl Default for MeasurementConfig {
    fn default() -> Self {
        Self {
            sigma_range: 0.1,
            sigma_bearing: 0.03,
            common_bearing: 0.0,
            sigma_signature: None,
            range_bias: 0.0,
            range_kind: RangeKind::Euclidean,
            latency: 0.0,
            robust: 0.0,
            max_range: f64::INFINITY,
            field_of_view: std::f64::consts::TAU,
            robot_from_sensor: [0.0; 3],
            precision: PrecisionKind::Double,
        }
    }
}

/// KLD-sampling settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct KldSection {
    /// ε, the KL bound.
    pub epsilon: f64,
    /// 1 − δ.
    pub confidence: f64,
    /// Minimum particle count.
    pub min_particles: usize,
    /// Maximum particle count.
    pub max_particles: usize,
}

impl Default for KldSection {
    fn default() -> Self {
        Self {
            epsilon: 0.05,
            confidence: 0.99,
            min_particles: 200,
            max_particles: 50_000,
        }
    }
}

/// Where Augmented MCL draws injected particles.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum InjectionKind {
    /// Uniform over the arena.
    Uniform,
    /// From the current frame (sensor resetting), the arena as fallback.
    Sensor,
}

/// Augmented MCL settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AugmentedSection {
    /// Long-term rate.
    pub alpha_slow: f64,
    /// Short-term rate.
    pub alpha_fast: f64,
    /// Where injected particles come from.
    pub injection: InjectionKind,
}

impl Default for AugmentedSection {
    fn default() -> Self {
        Self {
            alpha_slow: 0.001,
            alpha_fast: 0.1,
            injection: InjectionKind::Sensor,
        }
    }
}

/// The filter section.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FilterSection {
    /// Particle count (the initial count with KLD-sampling).
    pub particles: usize,
    /// `"multinomial"`, `"stratified"`, `"systematic"` or `"residual"`.
    pub resampler: String,
    /// Resample when ESS < threshold · N.
    pub resample_threshold: f64,
    /// KLD-sampling, if present.
    pub kld: Option<KldSection>,
    /// Augmented MCL, if present.
    pub augmented: Option<AugmentedSection>,
}

impl Default for FilterSection {
    fn default() -> Self {
        Self {
            particles: 2000,
            resampler: "systematic".into(),
            resample_threshold: 0.5,
            kld: None,
            augmented: None,
        }
    }
}

/// How the particles start.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum InitMode {
    /// Around a known pose (`pose`, or the first ground-truth pose).
    Tracking,
    /// Uniform over `region` (or the landmarks' bounding box with a margin).
    Global,
}

/// The initialisation section.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct InitConfig {
    /// `"tracking"` or `"global"`.
    pub mode: InitMode,
    /// Start pose `(x, y, θ)` for tracking; the ground truth at the start time if absent.
    #[serde(deserialize_with = "mcl_data::exact::optional")]
    pub pose: Option<[f64; 3]>,
    /// Standard deviations `(σx, σy, σθ)` of the tracking prior.
    #[serde(deserialize_with = "mcl_data::exact::array")]
    pub sigma: [f64; 3],
    /// `[x_min, x_max, y_min, y_max]` for global localisation and uniform injection; the
    /// landmarks' bounding box grown by 1 m if absent.
    #[serde(deserialize_with = "mcl_data::exact::optional")]
    pub region: Option<[f64; 4]>,
}

impl Default for InitConfig {
    fn default() -> Self {
        Self {
            mode: InitMode::Tracking,
            pose: None,
            sigma: [0.05, 0.05, 0.02],
            region: None,
        }
    }
}

/// The whole configuration of `mcl run`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RunConfig {
    /// Seed of every random stream.
    pub seed: u64,
    /// Worker threads; 0 = one per core.
    pub threads: usize,
    /// Motion model.
    pub motion: MotionConfig,
    /// Measurement model.
    pub measurement: MeasurementConfig,
    /// Filter.
    pub filter: FilterSection,
    /// Initialisation.
    pub init: InitConfig,
}

impl Default for RunConfig {
    fn default() -> Self {
        Self {
            seed: 1,
            threads: 0,
            motion: MotionConfig::default(),
            measurement: MeasurementConfig::default(),
            filter: FilterSection::default(),
            init: InitConfig::default(),
        }
    }
}

/// A configuration that cannot be used, naming the key and the value.
#[derive(Clone, Debug, PartialEq)]
pub struct ConfigError {
    /// The TOML key, e.g. `measurement.sigma_range`.
    pub key: String,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "config key `{}`: {}", self.key, self.message)
    }
}

impl std::error::Error for ConfigError {}

fn bad(key: &str, message: impl Into<String>) -> ConfigError {
    ConfigError {
        key: key.into(),
        message: message.into(),
    }
}

/// The dotted key (`table.name`) of the `name = value` line that holds byte `at` of a TOML
/// document, for an error message; `None` when that line is not a plain assignment (a table
/// header, a continuation line of a multi-line array).
fn key_at(text: &str, at: usize) -> Option<String> {
    let before = text.get(..at)?;
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    let line_end = text.get(at..)?.find('\n').map_or(text.len(), |i| at + i);
    let line = text.get(line_start..line_end)?.trim();
    let (name, _) = line.split_once('=')?;
    let name = name.trim();
    if name.is_empty() || name.starts_with('#') || name.starts_with('[') {
        return None;
    }
    let table = text[..line_start]
        .lines()
        .rev()
        .map(str::trim)
        .find(|l| l.starts_with('['))
        .and_then(|l| l.trim_start_matches('[').split(']').next())
        .map(str::trim)
        .unwrap_or("");
    Some(if table.is_empty() {
        name.to_string()
    } else {
        format!("{table}.{name}")
    })
}

/// What [`pose_within`] requires, for an error message.
const POSE_BOUNDS: &str = "x and y must be finite with |value| ≤ 1e6 m \
     (mcl_data::MAX_ABS_COORDINATE), θ with |θ| ≤ 1e6 rad (mcl_data::MAX_ABS_ANGLE)";

/// Whether `(x, y, θ)` is finite and within the dataset bounds.
fn pose_within(p: &[f64; 3]) -> bool {
    p[0].abs() <= mcl_data::MAX_ABS_COORDINATE
        && p[1].abs() <= mcl_data::MAX_ABS_COORDINATE
        && p[2].abs() <= mcl_data::MAX_ABS_ANGLE
}

impl RunConfig {
    /// Parses a TOML document; unknown keys are errors, absent keys take their defaults.
    ///
    /// # Errors
    /// A [`ConfigError`] naming the key (toml's message carries the line and column).
    pub fn from_toml(text: &str) -> Result<Self, ConfigError> {
        let config: RunConfig = toml::from_str(text).map_err(|e| {
            let key = e.span().map_or_else(String::new, |s| {
                key_at(text, s.start).unwrap_or_else(|| format!("at bytes {}..{}", s.start, s.end))
            });
            bad(&key, e.message().to_string())
        })?;
        config.validate()?;
        Ok(config)
    }

    /// The configuration as TOML.
    pub fn to_toml(&self) -> String {
        // Every field is a plain number, string, array or table: serialisation cannot fail.
        toml::to_string(self).unwrap_or_else(|e| format!("# cannot print the config: {e}\n"))
    }

    /// Checks every value's range.
    ///
    /// # Errors
    /// The first [`ConfigError`] found.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if self.threads > MAX_THREADS {
            return Err(bad(
                "threads",
                format!(
                    "{}; must be at most {MAX_THREADS} (0 = one per core)",
                    self.threads
                ),
            ));
        }
        let m = &self.motion;
        let want = match m.model {
            MotionKind::Odometry => 4,
            MotionKind::Velocity => 6,
        };
        if m.alphas.len() != want {
            return Err(bad(
                "motion.alphas",
                format!(
                    "the {:?} model takes {want} alphas, got {}",
                    m.model,
                    m.alphas.len()
                ),
            ));
        }
        for (i, a) in m.alphas.iter().enumerate() {
            if !(a.is_finite() && (0.0..=MAX_ALPHA).contains(a)) {
                return Err(bad(
                    "motion.alphas",
                    format!(
                        "alpha{} = {a:?}; must be finite, ≥ 0 and at most {MAX_ALPHA}",
                        i + 1
                    ),
                ));
            }
        }
        if m.scale
            .iter()
            .any(|k| !(k.is_finite() && *k > 0.0 && *k <= MAX_SCALE))
        {
            return Err(bad(
                "motion.scale",
                format!(
                    "{:?}; both factors must be finite, > 0 and at most {MAX_SCALE}",
                    m.scale
                ),
            ));
        }
        if let Some(k) = m.scale_right_turn
            && !(k.is_finite() && k > 0.0 && k <= MAX_SCALE)
        {
            return Err(bad(
                "motion.scale_right_turn",
                format!("{k:?}; must be finite, > 0 and at most {MAX_SCALE}"),
            ));
        }
        if !(m.command_lag.is_finite() && (0.0..=MAX_COMMAND_LAG).contains(&m.command_lag)) {
            return Err(bad(
                "motion.command_lag",
                format!(
                    "{:?}; must be finite, ≥ 0 and at most {MAX_COMMAND_LAG} (s)",
                    m.command_lag
                ),
            ));
        }
        let s = &self.measurement;
        for (key, v) in [
            ("measurement.sigma_range", s.sigma_range),
            ("measurement.sigma_bearing", s.sigma_bearing),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(bad(
                    key,
                    format!("{v:?}; a standard deviation must be finite and > 0"),
                ));
            }
        }
        if s.sigma_range > mcl_data::MAX_RANGE {
            return Err(bad(
                "measurement.sigma_range",
                format!(
                    "{:?}; must be at most {:e} m (mcl_data::MAX_RANGE)",
                    s.sigma_range,
                    mcl_data::MAX_RANGE
                ),
            ));
        }
        for (key, v) in [
            ("measurement.sigma_bearing", s.sigma_bearing),
            ("measurement.common_bearing", s.common_bearing),
        ] {
            if v > MAX_SIGMA_BEARING {
                return Err(bad(
                    key,
                    format!("{v:?}; must be at most 2π = {MAX_SIGMA_BEARING} rad"),
                ));
            }
        }
        if !(s.range_bias.is_finite() && s.range_bias.abs() <= mcl_data::MAX_RANGE) {
            return Err(bad(
                "measurement.range_bias",
                format!(
                    "{:?}; must be finite with |bias| ≤ {:e} m (mcl_data::MAX_RANGE)",
                    s.range_bias,
                    mcl_data::MAX_RANGE
                ),
            ));
        }
        if !(s.latency.is_finite() && (0.0..=MAX_LATENCY).contains(&s.latency)) {
            return Err(bad(
                "measurement.latency",
                format!(
                    "{:?}; must be finite, ≥ 0 and at most {MAX_LATENCY} (s)",
                    s.latency
                ),
            ));
        }
        if !(0.0..1.0).contains(&s.robust) {
            return Err(bad(
                "measurement.robust",
                format!("{}; must lie in [0, 1)", s.robust),
            ));
        }
        if !(s.common_bearing.is_finite() && s.common_bearing >= 0.0) {
            return Err(bad(
                "measurement.common_bearing",
                format!(
                    "{}; a standard deviation must be finite and ≥ 0 (0 = off)",
                    s.common_bearing
                ),
            ));
        }
        if s.common_bearing > 0.0 && s.robust > 0.0 {
            return Err(bad(
                "measurement.common_bearing",
                "a common bearing error cannot be combined with the robust mixture \
                 (measurement.robust > 0): the frame's joint density has no closed form then",
            ));
        }
        if s.robust > 0.0 && !s.max_range.is_finite() {
            return Err(bad(
                "measurement.max_range",
                "the robust option needs a finite max_range",
            ));
        }
        if !pose_within(&s.robot_from_sensor) {
            return Err(bad(
                "measurement.robot_from_sensor",
                format!("{:?}; {POSE_BOUNDS}", s.robot_from_sensor),
            ));
        }
        let f = &self.filter;
        if f.particles == 0 {
            return Err(bad("filter.particles", "must be ≥ 1"));
        }
        if f.particles > MAX_PARTICLES {
            return Err(bad(
                "filter.particles",
                format!("{}; must be at most {MAX_PARTICLES}", f.particles),
            ));
        }
        if f.resampler.parse::<mcl_resample::Scheme>().is_err() {
            return Err(bad(
                "filter.resampler",
                format!(
                    "{:?}; one of multinomial, stratified, systematic, residual",
                    f.resampler
                ),
            ));
        }
        if !(f.resample_threshold > 0.0 && f.resample_threshold <= 1.0) {
            return Err(bad(
                "filter.resample_threshold",
                format!("{}; must lie in (0, 1]", f.resample_threshold),
            ));
        }
        if let Some(k) = &f.kld {
            for (key, n) in [
                ("filter.kld.min_particles", k.min_particles),
                ("filter.kld.max_particles", k.max_particles),
            ] {
                if n > MAX_PARTICLES {
                    return Err(bad(key, format!("{n}; must be at most {MAX_PARTICLES}")));
                }
            }
            mcl_filter::KldConfig::new(k.epsilon, k.min_particles, k.max_particles)
                .and_then(|c| c.with_confidence(k.confidence))
                .map_err(|e| bad("filter.kld", e.to_string()))?;
        }
        if let Some(a) = &f.augmented {
            mcl_filter::RecoveryEstimator::new(a.alpha_slow, a.alpha_fast)
                .map_err(|e| bad("filter.augmented", e.to_string()))?;
        }
        let i = &self.init;
        if i.sigma.iter().any(|v| !(v.is_finite() && *v >= 0.0)) || !pose_within(&i.sigma) {
            return Err(bad(
                "init.sigma",
                format!(
                    "{:?}; standard deviations must be finite and ≥ 0, {POSE_BOUNDS}",
                    i.sigma
                ),
            ));
        }
        if let Some(p) = i.pose
            && !pose_within(&p)
        {
            return Err(bad("init.pose", format!("{p:?}; {POSE_BOUNDS}")));
        }
        if let Some(r) = i.region
            && !r
                .iter()
                .all(|v| v.is_finite() && v.abs() <= mcl_data::MAX_ABS_COORDINATE)
        {
            return Err(bad(
                "init.region",
                format!(
                    "{r:?}; every bound must be finite with |value| ≤ {:e} m \
                     (mcl_data::MAX_ABS_COORDINATE)",
                    mcl_data::MAX_ABS_COORDINATE
                ),
            ));
        }
        if let Some([x0, x1, y0, y1]) = i.region {
            mcl_filter::Region::new(x0, x1, y0, y1)
                .map_err(|e| bad("init.region", e.to_string()))?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_round_trip_through_toml() {
        let c = RunConfig::default();
        let text = c.to_toml();
        assert_eq!(RunConfig::from_toml(&text).unwrap(), c);
    }

    #[test]
    fn unknown_keys_and_bad_values_are_named() {
        let e = RunConfig::from_toml("[filter]\nparticlez = 3\n").unwrap_err();
        assert!(e.to_string().contains("particlez"), "{e}");
        let e = RunConfig::from_toml("[measurement]\nsigma_range = -1.0\n").unwrap_err();
        assert_eq!(e.key, "measurement.sigma_range");
        let e = RunConfig::from_toml("[motion]\nalphas = [0.1, 0.1]\n").unwrap_err();
        assert_eq!(e.key, "motion.alphas");
        let e = RunConfig::from_toml("[filter]\nresampler = \"bogus\"\n").unwrap_err();
        assert_eq!(e.key, "filter.resampler");
        let e = RunConfig::from_toml("[motion]\nscale = [0.0, 1.0]\n").unwrap_err();
        assert_eq!(e.key, "motion.scale");
        let c = RunConfig::from_toml("[motion]\nscale = [0.95, 0.86]\n").unwrap();
        assert_eq!(c.motion.scale, [0.95, 0.86]);
        let e = RunConfig::from_toml("[motion]\nscale_right_turn = -1.0\n").unwrap_err();
        assert_eq!(e.key, "motion.scale_right_turn");
        let e = RunConfig::from_toml("[motion]\ncommand_lag = -0.1\n").unwrap_err();
        assert_eq!(e.key, "motion.command_lag");
        assert!(e.to_string().contains("-0.1"), "{e}");
        let e = RunConfig::from_toml("[motion]\ncommand_lag = nan\n").unwrap_err();
        assert_eq!(e.key, "motion.command_lag");
        let c = RunConfig::from_toml("[motion]\nprecision = \"single\"\n").unwrap();
        assert_eq!(c.motion.precision, PrecisionKind::Single);
        let text = "[motion]\nmodel = \"velocity\"\nalphas = [0.1, 0.1, 0.1, 0.1, 0.1, 0.1]\nprecision = \"single\"\n";
        let c = RunConfig::from_toml(text).unwrap();
        assert_eq!(c.motion.precision, PrecisionKind::Single);
        let e = RunConfig::from_toml("[motion]\nprecision = \"quad\"\n").unwrap_err();
        assert_eq!(e.key, "motion.precision", "{e}");
        let e = RunConfig::from_toml("[measurement]\nprecision = \"half\"\n").unwrap_err();
        assert_eq!(e.key, "measurement.precision", "{e}");
        let c = RunConfig::from_toml("[measurement]\nprecision = \"single\"\n").unwrap();
        assert_eq!(c.measurement.precision, PrecisionKind::Single);
        for v in ["-0.01", "nan", "inf"] {
            let text = format!("[measurement]\ncommon_bearing = {v}\n");
            let e = RunConfig::from_toml(&text).unwrap_err();
            assert_eq!(e.key, "measurement.common_bearing", "{e}");
        }
        let text = "[measurement]\ncommon_bearing = 0.02\nrobust = 0.1\nmax_range = 10.0\n";
        let e = RunConfig::from_toml(text).unwrap_err();
        assert_eq!(e.key, "measurement.common_bearing", "{e}");
        assert!(e.to_string().contains("robust"), "{e}");
        let c = RunConfig::from_toml("[measurement]\ncommon_bearing = 0.02\n").unwrap();
        assert_eq!(c.measurement.common_bearing, 0.02);
        assert!(
            c.to_toml().contains("common_bearing = 0.02"),
            "{}",
            c.to_toml()
        );
        let e = RunConfig::from_toml("[measurement]\nrange_kind = \"tof\"\n").unwrap_err();
        assert!(e.to_string().contains("tof"), "{e}");
        assert_eq!(e.key, "measurement.range_kind", "{e}");
        let c = RunConfig::from_toml("[measurement]\nrange_kind = \"depth\"\n").unwrap();
        assert_eq!(c.measurement.range_kind, RangeKind::Depth);
        let c = RunConfig::from_toml("[measurement]\nrange_kind = \"depth_exact\"\n").unwrap();
        assert_eq!(c.measurement.range_kind, RangeKind::DepthExact);
        assert!(c.measurement.range_kind.is_depth() && RangeKind::Depth.is_depth());
        assert!(!RangeKind::Euclidean.is_depth());
        // The name as written round-trips.
        assert!(
            c.to_toml().contains("range_kind = \"depth_exact\""),
            "{}",
            c.to_toml()
        );
        assert_eq!(RunConfig::from_toml(&c.to_toml()).unwrap(), c);
        // The other spellings are errors naming the key and the value.
        for v in ["depthexact", "depth-exact", "exact"] {
            let text =
                format!("seed = 2\n[measurement]\nsigma_range = 0.1\nrange_kind = \"{v}\"\n");
            let e = RunConfig::from_toml(&text).unwrap_err();
            assert_eq!(e.key, "measurement.range_kind", "{e}");
            assert!(e.to_string().contains(v), "{e}");
        }
        // A σ of the depth model that is not a standard deviation.
        let e = RunConfig::from_toml(
            "[measurement]\nrange_kind = \"depth_exact\"\nsigma_range = 0.0\n",
        )
        .unwrap_err();
        assert_eq!(e.key, "measurement.sigma_range");
    }

    /// Too many elements in a fixed-length array are an error naming the key and the length
    /// (serde's arrays would ignore them).
    #[test]
    fn fixed_length_arrays_take_exactly_their_length() {
        for (text, key, n) in [
            (
                "[init]\nsigma = [0.05, 0.05, 0.02, \"junk\"]\n",
                "init.sigma",
                None,
            ),
            (
                "[init]\nsigma = [0.05, 0.05, 0.02, 0.1]\n",
                "init.sigma",
                Some(3),
            ),
            (
                "[init]\npose = [0.0, 0.0, 0.0, 1.0]\n",
                "init.pose",
                Some(3),
            ),
            (
                "[init]\nregion = [0.0, 1.0, 0.0, 1.0, 2.0]\n",
                "init.region",
                Some(4),
            ),
            (
                "[motion]\nscale = [1.0, 1.0, 1.0]\n",
                "motion.scale",
                Some(2),
            ),
            (
                "[measurement]\nrobot_from_sensor = [0.0, 0.0, 0.0, 0.0]\n",
                "measurement.robot_from_sensor",
                Some(3),
            ),
            ("[init]\npose = [0.0, 0.0]\n", "init.pose", Some(3)),
        ] {
            let e = RunConfig::from_toml(text).unwrap_err();
            assert_eq!(e.key, key, "{e}");
            if let Some(n) = n {
                assert!(e.message.contains(&format!("exactly {n} numbers")), "{e}");
            }
        }
        let c =
            RunConfig::from_toml("[init]\npose = [1.0, 2.0, 0.5]\nregion = [0.0, 1.0, 0.0, 1.0]\n")
                .unwrap();
        assert_eq!(c.init.pose, Some([1.0, 2.0, 0.5]));
        assert_eq!(c.init.region, Some([0.0, 1.0, 0.0, 1.0]));
        assert_eq!(RunConfig::from_toml(&c.to_toml()).unwrap(), c);
    }

    /// Finite but absurd values are rejected up front, naming the key (they used to give NaN
    /// tracks, internal errors or allocation failures).
    #[test]
    fn values_beyond_the_bounds_are_named() {
        for (text, key) in [
            ("threads = 100000\n", "threads"),
            ("[filter]\nparticles = 10000000000\n", "filter.particles"),
            (
                "[filter.kld]\nmax_particles = 1000000000\n",
                "filter.kld.max_particles",
            ),
            ("[measurement]\nlatency = 1e308\n", "measurement.latency"),
            ("[measurement]\nlatency = 10.5\n", "measurement.latency"),
            (
                "[measurement]\nsigma_range = 1e308\n",
                "measurement.sigma_range",
            ),
            (
                "[measurement]\nsigma_bearing = 1e308\n",
                "measurement.sigma_bearing",
            ),
            (
                "[measurement]\ncommon_bearing = 1e308\n",
                "measurement.common_bearing",
            ),
            (
                "[measurement]\nrange_bias = 1e308\n",
                "measurement.range_bias",
            ),
            (
                "[measurement]\nrobot_from_sensor = [1e308, 0.0, 0.0]\n",
                "measurement.robot_from_sensor",
            ),
            ("[motion]\ncommand_lag = 1e308\n", "motion.command_lag"),
            (
                "[motion]\nalphas = [1e308, 0.002, 0.002, 0.001]\n",
                "motion.alphas",
            ),
            ("[motion]\nscale = [1e308, 1.0]\n", "motion.scale"),
            (
                "[motion]\nscale_right_turn = 1e308\n",
                "motion.scale_right_turn",
            ),
            ("[init]\npose = [1e308, -6.0, 0.0]\n", "init.pose"),
            ("[init]\npose = [0.0, -6.0, 1e300]\n", "init.pose"),
            ("[init]\nsigma = [1e308, 0.1, 0.1]\n", "init.sigma"),
            (
                "[init]\nmode = \"global\"\nregion = [-1e308, 1e308, -10.0, 10.0]\n",
                "init.region",
            ),
        ] {
            let e = RunConfig::from_toml(text).unwrap_err();
            assert_eq!(e.key, key, "{text}: {e}");
            assert!(
                e.message.contains("at most") || e.message.contains("≤"),
                "{e}"
            );
        }
        RunConfig::from_toml("threads = 1024\n[measurement]\nlatency = 10.0\n").unwrap();
        RunConfig::from_toml("[filter]\nparticles = 100000000\n").unwrap();
    }

    /// The key of an assignment line, with its table; none for other lines.
    #[test]
    fn key_at_names_the_assignment() {
        let text = "seed = 1\n[filter.kld]\nepsilon = 2\n[init]\nsigma = [\n  1,\n]\n";
        assert_eq!(key_at(text, 3).as_deref(), Some("seed"));
        let at = text.find("2").unwrap();
        assert_eq!(key_at(text, at).as_deref(), Some("filter.kld.epsilon"));
        let at = text.find("  1").unwrap();
        assert_eq!(key_at(text, at), None);
        assert_eq!(key_at(text, 10_000), None);
    }
}
