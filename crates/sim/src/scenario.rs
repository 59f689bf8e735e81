//! The scenario file: a TOML description of a world, a trajectory, noise and rates.

use serde::{Deserialize, Serialize};
use std::fmt;

/// A simulation scenario, read from TOML with [`Scenario::from_toml_str`].
///
/// # Format
/// ```toml
/// name = "default"
/// seed = 7                      # u64; `mcl simulate --seed S` overrides it
/// duration = 120.0              # s
/// control_rate = 10.0           # Hz: one control (and one ground-truth pose) per 1/rate s
/// measurement_rate = 2.0        # Hz: control_rate must be an integer multiple of it
///
/// [map]                         # either a list ...
/// landmarks = [ { id = 1, x = 2.0, y = 3.0 }, { id = 2, x = -1.0, y = 4.0, signature = 0.5 } ]
/// # ... or random landmarks drawn from the seed:
/// # random = { count = 20, x = [-10.0, 10.0], y = [-10.0, 10.0], first_id = 1 }
///
/// [trajectory]
/// start = [0.0, 0.0, 0.0]       # x (m), y (m), theta (rad)
/// waypoints = [[5.0, 0.0], [5.0, 5.0]]   # either waypoints, followed by a steering law ...
/// speed = 0.5                   # m/s (waypoints only)
/// max_turn_rate = 0.6           # rad/s (waypoints only)
/// tolerance = 0.25              # m: a waypoint counts as reached within this distance (w. only)
/// repeat = true                 # start over after the last waypoint (else stop there) (w. only)
/// # ... or a control script, each step held for its duration (then the robot stops); the four
/// # keys above are then errors (a script would ignore them):
/// # script = [ { duration = 10.0, v = 0.5, omega = 0.0 }, { duration = 5.0, v = 0.3, omega = 0.2 } ]
///
/// [motion]                      # the true motion's noise, after the book's models
/// model = "velocity"            # alpha = [a1..a6] (variances, spec §1) ...
/// alpha = [0.01, 0.001, 0.001, 0.01, 0.0001, 0.0001]
/// # model = "odometry"          # ... or alpha = [a1..a4] (spec §3); controls become odometry
///
/// [sensor]
/// max_range = 6.0               # m
/// field_of_view = 3.14159       # rad, centred ahead
/// sigma_range = 0.1             # m   (standard deviation)
/// sigma_bearing = 0.05          # rad (standard deviation)
/// false_detection_rate = 0.1    # expected false detections per frame (Poisson)
/// # sigma_signature = 0.1       # optional, for landmarks with signatures
/// # common_bearing = 0.02       # optional, rad: a bearing error shared by a frame's detections
///
/// [[kidnap]]                    # optional, any number: the robot is carried away at time `at`
/// at = 60.0                     # s, in (0, duration]
/// to = [3.0, -4.0, 1.0]
/// ```
///
/// # Bounds
/// Every fixed-length array must have exactly its length. Positions (landmarks, start,
/// waypoints, kidnappings, the random map's rectangle) lie within `mcl_data::MAX_ABS_COORDINATE`,
/// speeds and turn rates within `mcl_data::MAX_SPEED` and `mcl_data::MAX_TURN_RATE`, the
/// duration within `mcl_data::MAX_ABS_TIME`; the noise and sizes within [`MAX_ALPHA`],
/// [`MAX_SIGMA_RANGE`], [`MAX_SIGMA_BEARING`], [`MAX_SIGNATURE`], [`MAX_LANDMARKS`],
/// [`MAX_FALSE_DETECTION_RATE`], [`MAX_FALSE_DETECTIONS`] and [`MAX_STEPS`]: the dataset a
/// scenario gives is then within the bounds every reader checks.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Name, copied into the dataset.
    pub name: String,
    /// Seed of every random draw (map, motion, sensor).
    pub seed: u64,
    /// Simulated time (s).
    pub duration: f64,
    /// Control (and ground-truth) rate (Hz).
    pub control_rate: f64,
    /// Measurement frame rate (Hz).
    pub measurement_rate: f64,
    /// The landmark map.
    pub map: MapSpec,
    /// How the robot moves.
    pub trajectory: TrajectorySpec,
    /// The motion model and its noise.
    pub motion: MotionSpec,
    /// The sensor.
    pub sensor: SensorParams,
    /// Kidnappings, in any order.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub kidnap: Vec<Kidnap>,
}

/// The map: given landmarks, or random ones.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MapSpec {
    /// Landmarks listed in the file.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub landmarks: Vec<LandmarkSpec>,
    /// Random landmarks (uniform over a rectangle), drawn from the scenario seed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub random: Option<RandomMap>,
}

/// One listed landmark.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LandmarkSpec {
    /// Id.
    pub id: u32,
    /// x (m).
    pub x: f64,
    /// y (m).
    pub y: f64,
    /// Optional signature.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub signature: Option<f64>,
}

/// Random landmarks, uniform over `[x0, x1] × [y0, y1]`, ids `first_id, first_id + 1, …`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RandomMap {
    /// How many.
    pub count: u32,
    /// `[x0, x1]` (m).
    #[serde(deserialize_with = "mcl_data::exact::array")]
    pub x: [f64; 2],
    /// `[y0, y1]` (m).
    #[serde(deserialize_with = "mcl_data::exact::array")]
    pub y: [f64; 2],
    /// The first id (default 1).
    #[serde(default = "one")]
    pub first_id: u32,
}

fn one() -> u32 {
    1
}

/// The trajectory: waypoints with a steering law, or a control script.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrajectorySpec {
    /// Start pose `[x, y, θ]`.
    #[serde(deserialize_with = "mcl_data::exact::array")]
    pub start: [f64; 3],
    /// Waypoints `[x, y]` to visit in order.
    #[serde(
        default,
        skip_serializing_if = "Vec::is_empty",
        deserialize_with = "mcl_data::exact::list"
    )]
    pub waypoints: Vec<[f64; 2]>,
    /// Cruise speed (m/s) (waypoints).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speed: Option<f64>,
    /// Largest |ω| (rad/s) (waypoints).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_turn_rate: Option<f64>,
    /// Distance (m) at which a waypoint counts as reached (default 0.25).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tolerance: Option<f64>,
    /// Start over after the last waypoint.
    #[serde(default)]
    pub repeat: bool,
    /// Control script: steps of constant `(v, ω)`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub script: Vec<ScriptStep>,
}

/// One step of a control script.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScriptStep {
    /// How long (s).
    pub duration: f64,
    /// Forward velocity (m/s).
    pub v: f64,
    /// Angular velocity (rad/s).
    pub omega: f64,
}

/// The motion model of the true motion.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "model", rename_all = "lowercase", deny_unknown_fields)]
#[non_exhaustive]
pub enum MotionSpec {
    /// `VelocityModel` with α1..α6; the dataset's controls are the velocity commands.
    Velocity {
        /// α1..α6 (coefficients of variances, spec §1), each at most [`MAX_ALPHA`].
        #[serde(deserialize_with = "mcl_data::exact::array")]
        alpha: [f64; 6],
    },
    /// `OdometryModel` with α1..α4; the dataset's controls are noise-free odometry poses.
    Odometry {
        /// α1..α4 (coefficients of variances, spec §3), each at most [`MAX_ALPHA`].
        #[serde(deserialize_with = "mcl_data::exact::array")]
        alpha: [f64; 4],
    },
}

/// The sensor's parameters.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorParams {
    /// Maximum range (m).
    pub max_range: f64,
    /// Field of view (rad), centred ahead.
    pub field_of_view: f64,
    /// Range noise, a standard deviation (m).
    pub sigma_range: f64,
    /// Bearing noise, a standard deviation (rad).
    pub sigma_bearing: f64,
    /// Expected false detections per frame.
    #[serde(default)]
    pub false_detection_rate: f64,
    /// Signature noise, a standard deviation.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sigma_signature: Option<f64>,
    /// Standard deviation (rad) of a bearing error common to all detections of one frame,
    /// on top of `sigma_bearing` (`mcl_likelihood::LandmarkModel::with_common_bearing`);
    /// 0 (the default) = none, and the random stream is the one without it.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub common_bearing: f64,
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

/// The robot is carried to `to` at time `at` (the controls do not show it).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Kidnap {
    /// Time (s), in `(0, duration]` (a kidnapping at 0 would be the start pose).
    pub at: f64,
    /// New pose `[x, y, θ]`.
    #[serde(deserialize_with = "mcl_data::exact::array")]
    pub to: [f64; 3],
}

/// Why a scenario could not be read, checked or simulated.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum ScenarioError {
    /// The TOML is malformed or does not match the format (unknown key, wrong type).
    Toml {
        /// 1-based line, if known.
        line: Option<u64>,
        /// 1-based column (character), if known.
        column: Option<u64>,
        /// The parser's message.
        message: String,
    },
    /// A parameter is out of range.
    Invalid {
        /// The parameter, e.g. `sensor.max_range`.
        parameter: String,
        /// The value given.
        value: String,
        /// What it must be.
        expected: &'static str,
    },
    /// The motion model rejected a parameter.
    Motion(mcl_sampling::ParameterError),
    /// The sensor model rejected a parameter.
    Sensor(mcl_likelihood::ModelError),
    /// The map was rejected.
    Map(mcl_likelihood::MapError),
    /// The simulated dataset failed validation (a bug if it ever happens).
    Data(mcl_data::Error),
    /// The true pose left the dataset bounds (`mcl_data::MAX_ABS_COORDINATE`,
    /// `mcl_data::MAX_ABS_ANGLE`): the trajectory (speed × duration, or a start or kidnapping
    /// near the bounds) or the motion noise carries the robot out.
    Diverged {
        /// Time (s) of the first pose out of bounds.
        t: f64,
        /// That pose `[x, y, θ]`.
        pose: [f64; 3],
    },
    /// The noise-free odometry pose (the recorded control of the odometry model) left
    /// `mcl_data::MAX_ABS_COORDINATE` while the true pose had not, e.g. after a kidnapping
    /// brought the robot back: the trajectory is too long for the dataset bounds.
    OdometryDiverged {
        /// Time (s) of the first odometry pose out of bounds.
        t: f64,
        /// That pose `[x, y, θ]`.
        pose: [f64; 3],
    },
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Toml {
                line,
                column,
                message,
            } => {
                f.write_str("scenario")?;
                if let Some(l) = line {
                    write!(f, ":{l}")?;
                    if let Some(c) = column {
                        write!(f, ":{c}")?;
                    }
                }
                write!(f, ": {message}")
            }
            Self::Invalid {
                parameter,
                value,
                expected,
            } => write!(f, "{parameter} is {value}; it must be {expected}"),
            Self::Motion(e) => write!(f, "motion: {e}"),
            Self::Sensor(e) => write!(f, "sensor: {e}"),
            Self::Map(e) => write!(f, "map: {e}"),
            Self::Data(e) => write!(f, "simulated dataset: {e}"),
            Self::Diverged { t, pose } => write!(
                f,
                "the true pose {pose:?} at t = {t} s leaves the dataset bounds (|x|, |y| ≤ 1e6 m, \
                 |θ| ≤ 1e6 rad): the trajectory, or motion.alpha's noise, carries the robot out"
            ),
            Self::OdometryDiverged { t, pose } => write!(
                f,
                "the odometry pose {pose:?} at t = {t} s leaves the dataset bounds (|x|, |y| ≤ \
                 1e6 m): the trajectory is too long for them (a kidnapping moves only the true pose)"
            ),
        }
    }
}

impl std::error::Error for ScenarioError {}

fn invalid(
    parameter: impl Into<String>,
    value: impl fmt::Debug,
    expected: &'static str,
) -> ScenarioError {
    ScenarioError::Invalid {
        parameter: parameter.into(),
        value: format!("{value:?}"),
        expected,
    }
}

fn positive(name: &str, v: f64) -> Result<(), ScenarioError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(invalid(name, v, "finite and > 0"))
    }
}

/// Most control steps a scenario may ask for (10⁸: about 10 GB of output).
pub const MAX_STEPS: f64 = 1e8;

/// Most landmarks a scenario may list or draw (`map.random.count`): 10⁶, some 50 MB of map.
pub const MAX_LANDMARKS: u32 = 1_000_000;

/// Largest `sensor.false_detection_rate` (expected false detections per frame).
pub const MAX_FALSE_DETECTION_RATE: f64 = 1e4;

/// Most false detections a scenario may expect in all (frames × `false_detection_rate`):
/// 10⁸, about 5 GB of measurements.
pub const MAX_FALSE_DETECTIONS: f64 = 1e8;

/// Largest `sensor.sigma_range` (m): with the map within `mcl_data::MAX_ABS_COORDINATE`, every
/// drawn range stays below `mcl_data::MAX_RANGE`.
pub const MAX_SIGMA_RANGE: f64 = 1e5;

/// Largest `sensor.sigma_bearing` and `sensor.common_bearing` (rad): a full turn, beyond which
/// a bearing carries no information.
pub const MAX_SIGMA_BEARING: f64 = std::f64::consts::TAU;

/// Largest signature, and `sensor.sigma_signature` (unitless).
pub const MAX_SIGNATURE: f64 = 1e6;

/// Largest coefficient `motion.alpha` (a variance per squared motion: α = 10³ is a standard
/// deviation of some 30 times the motion itself).
pub const MAX_ALPHA: f64 = 1e3;

/// Checks `v` finite with |v| ≤ `max`.
fn within(name: &str, v: &[f64], max: f64, expected: &'static str) -> Result<(), ScenarioError> {
    if v.iter().all(|x| x.is_finite() && x.abs() <= max) {
        Ok(())
    } else if let [one] = v {
        Err(invalid(name, one, expected))
    } else {
        Err(invalid(name, v, expected))
    }
}

/// Checks a pose `[x, y, θ]` within the dataset bounds.
fn pose_within(name: &str, p: &[f64; 3]) -> Result<(), ScenarioError> {
    within(name, &p[..2], mcl_data::MAX_ABS_COORDINATE, XY_BOUND)?;
    within(
        name,
        &p[2..],
        mcl_data::MAX_ABS_ANGLE,
        "a heading with |θ| ≤ 1e6 rad",
    )
}

const XY_BOUND: &str = "finite, with |x|, |y| ≤ 1e6 m (mcl_data::MAX_ABS_COORDINATE)";

/// The dotted key (`table.name`) of the `name = value` line that holds byte `at` of a TOML
/// document, or the table of a `[table]` header line (an error in a tagged table such as
/// `[motion]` points there), for an error message; `None` for other lines.
fn key_at(text: &str, at: usize) -> Option<String> {
    let before = text.get(..at)?;
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    let line_end = text.get(at..)?.find('\n').map_or(text.len(), |i| at + i);
    let line = text.get(line_start..line_end)?.trim();
    if line.starts_with('[') {
        let table = line.trim_matches(|c| c == '[' || c == ']').trim();
        return (!table.is_empty()).then(|| table.to_string());
    }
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
        .map(|l| {
            l.trim_start_matches('[')
                .split(']')
                .next()
                .unwrap_or("")
                .trim()
        })
        .unwrap_or("");
    Some(if table.is_empty() {
        name.to_string()
    } else {
        format!("{table}.{name}")
    })
}

impl Scenario {
    /// Parses and checks a scenario.
    ///
    /// # Errors
    /// [`ScenarioError::Toml`] with line and column, or [`ScenarioError::Invalid`] naming the
    /// parameter (see [`Scenario::validate`]).
    pub fn from_toml_str(text: &str) -> Result<Scenario, ScenarioError> {
        let s: Scenario = toml::from_str(text).map_err(|e| {
            let (line, column) = match e.span() {
                Some(span) => {
                    let before = &text.as_bytes()[..span.start.min(text.len())];
                    let line = before.iter().filter(|&&b| b == b'\n').count() as u64 + 1;
                    let col = String::from_utf8_lossy(
                        &before[before
                            .iter()
                            .rposition(|&b| b == b'\n')
                            .map_or(0, |i| i + 1)..],
                    )
                    .chars()
                    .count() as u64
                        + 1;
                    (Some(line), Some(col))
                }
                None => (None, None),
            };
            let key = e.span().and_then(|span| key_at(text, span.start));
            ScenarioError::Toml {
                line,
                column,
                message: match key {
                    Some(k) => format!("`{k}`: {}", e.message()),
                    None => e.message().to_owned(),
                },
            }
        })?;
        s.validate()?;
        Ok(s)
    }

    /// The scenario as TOML (what [`Scenario::from_toml_str`] reads back).
    ///
    /// The scenario is not checked: an invalid one (e.g. a NaN duration, written `nan`) is
    /// written as it is, and [`Scenario::from_toml_str`] then rejects it.
    ///
    /// # Errors
    /// [`ScenarioError::Toml`] if the TOML serialiser fails.
    pub fn to_toml_string(&self) -> Result<String, ScenarioError> {
        toml::to_string(self).map_err(|e| ScenarioError::Toml {
            line: None,
            column: None,
            message: e.to_string(),
        })
    }

    /// The same scenario with another seed.
    pub fn with_seed(mut self, seed: u64) -> Scenario {
        self.seed = seed;
        self
    }

    /// Checks every parameter the TOML types do not already constrain.
    ///
    /// # Errors
    /// [`ScenarioError::Invalid`] naming the first bad parameter and its value; the motion and
    /// sensor models' own checks run in [`crate::simulate`].
    pub fn validate(&self) -> Result<(), ScenarioError> {
        positive("duration", self.duration)?;
        positive("control_rate", self.control_rate)?;
        positive("measurement_rate", self.measurement_rate)?;
        within(
            "duration",
            &[self.duration],
            mcl_data::MAX_ABS_TIME,
            "at most 1e11 s (mcl_data::MAX_ABS_TIME)",
        )?;
        if self.duration * self.control_rate < 1.0 {
            return Err(invalid(
                "duration",
                self.duration,
                "at least one control step (1 / control_rate s): a shorter run was written as one \
                 whole step",
            ));
        }
        if self.duration * self.control_rate > MAX_STEPS {
            return Err(invalid(
                "duration * control_rate",
                self.duration * self.control_rate,
                "at most 1e8 control steps",
            ));
        }
        let ratio = self.control_rate / self.measurement_rate;
        if ratio < 1.0 - 1e-9 || (ratio - ratio.round()).abs() > 1e-9 * ratio {
            return Err(invalid(
                "control_rate / measurement_rate",
                ratio,
                "a whole number >= 1 (frames fall on control steps)",
            ));
        }
        match (&self.map.landmarks.is_empty(), &self.map.random) {
            (false, Some(_)) => {
                return Err(invalid(
                    "map",
                    "both `landmarks` and `random`",
                    "exactly one of `landmarks` and `random`",
                ));
            }
            (true, None) => {
                return Err(invalid(
                    "map",
                    "neither `landmarks` nor `random`",
                    "exactly one of `landmarks` and `random`",
                ));
            }
            _ => {}
        }
        if self.map.landmarks.len() > MAX_LANDMARKS as usize {
            return Err(invalid(
                "map.landmarks",
                self.map.landmarks.len(),
                "at most 1e6 landmarks (MAX_LANDMARKS)",
            ));
        }
        for (i, l) in self.map.landmarks.iter().enumerate() {
            within(
                &format!("map.landmarks[{i}]"),
                &[l.x, l.y],
                mcl_data::MAX_ABS_COORDINATE,
                XY_BOUND,
            )?;
            within(
                &format!("map.landmarks[{i}].signature"),
                &[l.signature.unwrap_or(0.0)],
                MAX_SIGNATURE,
                "finite, with |signature| ≤ 1e6 (MAX_SIGNATURE)",
            )?;
        }
        if let Some(r) = &self.map.random {
            if r.count > MAX_LANDMARKS {
                return Err(invalid(
                    "map.random.count",
                    r.count,
                    "at most 1e6 landmarks (MAX_LANDMARKS)",
                ));
            }
            within("map.random.x", &r.x, mcl_data::MAX_ABS_COORDINATE, XY_BOUND)?;
            within("map.random.y", &r.y, mcl_data::MAX_ABS_COORDINATE, XY_BOUND)?;
            if !(r.x[0].is_finite() && r.x[1].is_finite() && r.x[0] <= r.x[1]) {
                return Err(invalid(
                    "map.random.x",
                    r.x,
                    "finite [x0, x1] with x0 <= x1",
                ));
            }
            if !(r.y[0].is_finite() && r.y[1].is_finite() && r.y[0] <= r.y[1]) {
                return Err(invalid(
                    "map.random.y",
                    r.y,
                    "finite [y0, y1] with y0 <= y1",
                ));
            }
            if u64::from(r.first_id) + u64::from(r.count) > u64::from(u32::MAX) + 1 {
                return Err(invalid(
                    "map.random.first_id + count",
                    u64::from(r.first_id) + u64::from(r.count),
                    "at most 2^32 (ids are u32)",
                ));
            }
        }
        let t = &self.trajectory;
        pose_within("trajectory.start", &t.start)?;
        match (t.waypoints.is_empty(), t.script.is_empty()) {
            (false, false) => {
                return Err(invalid(
                    "trajectory",
                    "both `waypoints` and `script`",
                    "exactly one of `waypoints` and `script`",
                ));
            }
            (true, true) => {
                return Err(invalid(
                    "trajectory",
                    "neither `waypoints` nor `script`",
                    "exactly one of `waypoints` and `script`",
                ));
            }
            (false, true) => {
                for (i, w) in t.waypoints.iter().enumerate() {
                    within(
                        &format!("trajectory.waypoints[{i}]"),
                        w,
                        mcl_data::MAX_ABS_COORDINATE,
                        XY_BOUND,
                    )?;
                }
                let speed = t.speed.ok_or_else(|| {
                    invalid("trajectory.speed", "missing", "given (m/s) with waypoints")
                })?;
                positive("trajectory.speed", speed)?;
                within(
                    "trajectory.speed",
                    &[speed],
                    mcl_data::MAX_SPEED,
                    "at most 100 m/s (mcl_data::MAX_SPEED)",
                )?;
                let w = t.max_turn_rate.ok_or_else(|| {
                    invalid(
                        "trajectory.max_turn_rate",
                        "missing",
                        "given (rad/s) with waypoints",
                    )
                })?;
                positive("trajectory.max_turn_rate", w)?;
                within(
                    "trajectory.max_turn_rate",
                    &[w],
                    mcl_data::MAX_TURN_RATE,
                    "at most 100 rad/s (mcl_data::MAX_TURN_RATE)",
                )?;
                positive(
                    "trajectory.tolerance",
                    t.tolerance.unwrap_or(DEFAULT_TOLERANCE),
                )?;
            }
            (true, false) => {
                // The steering law's keys mean nothing to a script: an error, not ignored.
                for (key, given) in [
                    ("trajectory.speed", t.speed.map(|v| format!("{v:?}"))),
                    (
                        "trajectory.max_turn_rate",
                        t.max_turn_rate.map(|v| format!("{v:?}")),
                    ),
                    (
                        "trajectory.tolerance",
                        t.tolerance.map(|v| format!("{v:?}")),
                    ),
                    ("trajectory.repeat", t.repeat.then(|| "true".to_string())),
                ] {
                    if let Some(value) = given {
                        return Err(ScenarioError::Invalid {
                            parameter: key.to_string(),
                            value,
                            expected: "given only with waypoints (a control script ignores it)",
                        });
                    }
                }
                for (i, s) in t.script.iter().enumerate() {
                    positive(&format!("trajectory.script[{i}].duration"), s.duration)?;
                    within(
                        &format!("trajectory.script[{i}].duration"),
                        &[s.duration],
                        mcl_data::MAX_ABS_TIME,
                        "at most 1e11 s (mcl_data::MAX_ABS_TIME)",
                    )?;
                    within(
                        &format!("trajectory.script[{i}].v"),
                        &[s.v],
                        mcl_data::MAX_SPEED,
                        "finite, with |v| ≤ 100 m/s (mcl_data::MAX_SPEED)",
                    )?;
                    within(
                        &format!("trajectory.script[{i}].omega"),
                        &[s.omega],
                        mcl_data::MAX_TURN_RATE,
                        "finite, with |omega| ≤ 100 rad/s (mcl_data::MAX_TURN_RATE)",
                    )?;
                }
            }
        }
        // The last step ends at round(duration · control_rate) / control_rate.
        let end = (self.duration * self.control_rate).round() / self.control_rate;
        for (i, k) in self.kidnap.iter().enumerate() {
            if !(k.at.is_finite() && k.at > 0.0 && k.at <= end) {
                return Err(ScenarioError::Invalid {
                    parameter: format!("kidnap[{i}].at"),
                    value: format!("{:?}", k.at),
                    expected: if k.at.is_finite() && k.at > 0.0 {
                        "at most the scenario's duration (a kidnapping after the end would never happen)"
                    } else {
                        "> 0 (a kidnapping at 0 is the start pose: set trajectory.start)"
                    },
                });
            }
            pose_within(&format!("kidnap[{i}].to"), &k.to)?;
            if let Some(j) = self.kidnap[..i].iter().position(|e| e.at == k.at) {
                return Err(ScenarioError::Invalid {
                    parameter: format!("kidnap[{i}].at"),
                    value: format!("{:?}", k.at),
                    expected: if j + 1 == i {
                        "a time no other kidnapping has (the one before it has the same)"
                    } else {
                        "a time no other kidnapping has (an earlier one has the same)"
                    },
                });
            }
        }
        let m = match &self.motion {
            MotionSpec::Velocity { alpha } => &alpha[..],
            MotionSpec::Odometry { alpha } => &alpha[..],
        };
        within(
            "motion.alpha",
            m,
            MAX_ALPHA,
            "finite, each at most 1e3 (MAX_ALPHA)",
        )?;
        let s = &self.sensor;
        if s.max_range.is_finite() && s.max_range > mcl_data::MAX_RANGE {
            return Err(invalid(
                "sensor.max_range",
                s.max_range,
                "at most 1e7 m (mcl_data::MAX_RANGE), or inf",
            ));
        }
        within(
            "sensor.sigma_range",
            &[s.sigma_range],
            MAX_SIGMA_RANGE,
            "finite and at most 1e5 m (MAX_SIGMA_RANGE)",
        )?;
        for (key, v) in [
            ("sensor.sigma_bearing", s.sigma_bearing),
            ("sensor.common_bearing", s.common_bearing),
        ] {
            within(
                key,
                &[v],
                MAX_SIGMA_BEARING,
                "finite and at most 2π rad (MAX_SIGMA_BEARING)",
            )?;
        }
        if let Some(sig) = s.sigma_signature {
            within(
                "sensor.sigma_signature",
                &[sig],
                MAX_SIGNATURE,
                "finite and at most 1e6 (MAX_SIGNATURE)",
            )?;
            // Random landmarks have no signatures: the noise would apply to nothing.
            if !self.map.landmarks.iter().any(|l| l.signature.is_some()) {
                return Err(invalid(
                    "sensor.sigma_signature",
                    sig,
                    "given only with a listed landmark that has a signature (no landmark of this \
                     map has one, so it would be ignored)",
                ));
            }
        }
        within(
            "sensor.false_detection_rate",
            &[s.false_detection_rate],
            MAX_FALSE_DETECTION_RATE,
            "finite and at most 1e4 per frame (MAX_FALSE_DETECTION_RATE)",
        )?;
        let frames = (self.duration * self.measurement_rate).round();
        if frames * s.false_detection_rate > MAX_FALSE_DETECTIONS {
            return Err(invalid(
                "sensor.false_detection_rate",
                s.false_detection_rate,
                "at most 1e8 expected false detections over all frames (MAX_FALSE_DETECTIONS)",
            ));
        }
        Ok(())
    }
}

/// Default waypoint tolerance (m).
pub const DEFAULT_TOLERANCE: f64 = 0.25;

#[cfg(test)]
mod tests {
    use super::*;

    /// The small scenario the robustness tests share (with `tests/cli_simulate.rs` and
    /// `tests/extreme_inputs.rs`): 5 s, two landmarks, two waypoints.
    const BASE: &str = include_str!("../tests/data/small.toml");

    /// `BASE` with the line starting `from` replaced by `to`.
    fn with(from: &str, to: &str) -> String {
        BASE.lines()
            .map(|l| if l.starts_with(from) { to } else { l })
            .collect::<Vec<_>>()
            .join("\n")
    }

    fn invalid_parameter(text: &str) -> (String, String) {
        match Scenario::from_toml_str(text).unwrap_err() {
            ScenarioError::Invalid {
                parameter, value, ..
            } => (parameter, value),
            other => panic!("{other}"),
        }
    }

    #[test]
    fn the_base_scenario_is_valid() {
        Scenario::from_toml_str(BASE).unwrap();
    }

    /// Values without a natural bound that used to abort on allocation or give NaN data.
    #[test]
    fn unbounded_values_are_rejected_naming_the_parameter() {
        let text = with(
            "landmarks",
            "random = { count = 4294967295, x = [0.0, 1.0], y = [0.0, 1.0] }",
        );
        assert_eq!(invalid_parameter(&text).0, "map.random.count");
        for (line, key) in [
            ("false_detection_rate", "sensor.false_detection_rate"),
            ("sigma_bearing", "sensor.sigma_bearing"),
            ("sigma_range", "sensor.sigma_range"),
            ("speed", "trajectory.speed"),
            ("max_turn_rate", "trajectory.max_turn_rate"),
            ("start", "trajectory.start"),
            ("waypoints", "trajectory.waypoints[0]"),
            ("alpha", "motion.alpha"),
        ] {
            let value = match line {
                "start" => "start = [1e308, 0.0, 0.0]".to_string(),
                "waypoints" => "waypoints = [[1e308, 0.0]]".to_string(),
                "alpha" => "alpha = [1e308, 0.001, 0.001, 0.01, 0.0001, 0.0001]".to_string(),
                _ => format!("{line} = 1e15"),
            };
            let (p, v) = invalid_parameter(&with(line, &value));
            assert_eq!(p, key, "{value}");
            assert!(v.contains("1000000000000000") || v.contains("e308"), "{v}");
        }
        let text = format!("{BASE}common_bearing = 1e308\n");
        assert_eq!(invalid_parameter(&text).0, "sensor.common_bearing");
        // 10 frames × 1e8 > 1e8 false detections in all.
        let text = with("false_detection_rate", "false_detection_rate = 1e4");
        Scenario::from_toml_str(&text).unwrap();
        let text = with("duration", "duration = 1e5")
            .replace("false_detection_rate = 0.1", "false_detection_rate = 1e4");
        let e = Scenario::from_toml_str(&text).unwrap_err().to_string();
        assert!(
            e.contains("sensor.false_detection_rate") && e.contains("1e8"),
            "{e}"
        );
    }

    /// Inputs that were accepted and then quietly changed or ignored (the second adversarial
    /// pass): a run shorter than one control step (written as one whole step), two kidnappings
    /// at one time, and a signature noise with no signature in the map.
    #[test]
    fn inputs_that_would_be_changed_or_ignored_are_errors() {
        let (p, v) = invalid_parameter(&with("duration", "duration = 0.05"));
        assert_eq!((p.as_str(), v.as_str()), ("duration", "0.05"));
        // One step exactly is fine.
        Scenario::from_toml_str(&with("duration", "duration = 0.1")).unwrap();
        let text = format!(
            "{BASE}\n[[kidnap]]\nat = 2.0\nto = [1.0, 1.0, 0.0]\n\n[[kidnap]]\nat = 2.0\nto = [2.0, 1.0, 0.0]\n"
        );
        let (p, v) = invalid_parameter(&text);
        assert_eq!((p.as_str(), v.as_str()), ("kidnap[1].at", "2.0"));
        let text = format!("{BASE}sigma_signature = 0.1\n");
        assert_eq!(invalid_parameter(&text).0, "sensor.sigma_signature");
        // With a landmark that has a signature it is accepted.
        let text = text.replace(
            "{ id = 1, x = 2.0, y = 3.0 }",
            "{ id = 1, x = 2.0, y = 3.0, signature = 0.5 }",
        );
        Scenario::from_toml_str(&text).unwrap();
    }

    /// A kidnapping outside (0, duration] would never happen: an error, not ignored.
    #[test]
    fn kidnap_times_outside_the_run_are_rejected() {
        for at in ["-5.0", "0.0", "500.0", "5.05"] {
            let text = format!("{BASE}[[kidnap]]\nat = {at}\nto = [1.0, 1.0, 0.0]\n");
            let e = Scenario::from_toml_str(&text).unwrap_err();
            let (p, v) = invalid_parameter(&text);
            assert_eq!(p, "kidnap[0].at", "{e}");
            assert_eq!(v.parse::<f64>().unwrap(), at.parse::<f64>().unwrap());
        }
        let text = format!("{BASE}[[kidnap]]\nat = 5.0\nto = [1.0, 1.0, 0.0]\n");
        Scenario::from_toml_str(&text).unwrap();
    }

    /// Too many elements in a fixed-length array are an error naming the key and the length.
    #[test]
    fn fixed_length_arrays_take_exactly_their_length() {
        for (line, value, key, n) in [
            (
                "start",
                "start = [0.0, 0.0, 0.0, 9.0]",
                "trajectory.start",
                "3",
            ),
            (
                "waypoints",
                "waypoints = [[5.0, 0.0, 3.0]]",
                "trajectory.waypoints",
                "2",
            ),
            (
                "alpha",
                "alpha = [0.01, 0.001, 0.001, 0.01, 0.0001, 0.0001, 0.1]",
                "`motion`",
                "6",
            ),
        ] {
            let e = Scenario::from_toml_str(&with(line, value)).unwrap_err();
            let msg = e.to_string();
            assert!(
                matches!(e, ScenarioError::Toml { line: Some(_), .. }),
                "{msg}"
            );
            assert!(
                msg.contains(key) && msg.contains(&format!("exactly {n}")),
                "{msg}"
            );
        }
        let e =
            Scenario::from_toml_str(&with("waypoints", r#"waypoints = [[5.0,0.0,3.0,4.0,"x"]]"#))
                .unwrap_err()
                .to_string();
        assert!(e.contains("trajectory.waypoints"), "{e}");
        let text = format!("{BASE}[[kidnap]]\nat = 1.0\nto = [1.0, 1.0, 0.0, 2.0]\n");
        let e = Scenario::from_toml_str(&text).unwrap_err().to_string();
        assert!(e.contains("kidnap.to") && e.contains("exactly 3"), "{e}");
        let text = with(
            "landmarks",
            "random = { count = 4, x = [0.0, 1.0, 2.0], y = [0.0, 1.0] }",
        );
        let e = Scenario::from_toml_str(&text).unwrap_err().to_string();
        assert!(e.contains("map.random") && e.contains("exactly 2"), "{e}");
    }
}
