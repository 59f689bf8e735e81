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
/// tolerance = 0.25              # m: a waypoint counts as reached within this distance
/// repeat = true                 # start over after the last waypoint (else stop there)
/// # ... or a control script, each step held for its duration (then the robot stops):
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
/// at = 60.0
/// to = [3.0, -4.0, 1.0]
/// ```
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
    pub x: [f64; 2],
    /// `[y0, y1]` (m).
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
    pub start: [f64; 3],
    /// Waypoints `[x, y]` to visit in order.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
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
        /// α1..α6 (coefficients of variances, spec §1).
        alpha: [f64; 6],
    },
    /// `OdometryModel` with α1..α4; the dataset's controls are noise-free odometry poses.
    Odometry {
        /// α1..α4 (coefficients of variances, spec §3).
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
    /// Time (s).
    pub at: f64,
    /// New pose `[x, y, θ]`.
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

fn finite(name: &str, v: &[f64]) -> Result<(), ScenarioError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(invalid(name, v, "finite"))
    }
}

/// Most control steps a scenario may ask for (10⁸: about 10 GB of output).
pub const MAX_STEPS: f64 = 1e8;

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
            ScenarioError::Toml {
                line,
                column,
                message: e.message().to_owned(),
            }
        })?;
        s.validate()?;
        Ok(s)
    }

    /// The scenario as TOML (what [`Scenario::from_toml_str`] reads back).
    ///
    /// # Errors
    /// [`ScenarioError::Toml`] if serialisation fails (non-finite numbers).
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
        for (i, l) in self.map.landmarks.iter().enumerate() {
            finite(
                &format!("map.landmarks[{i}]"),
                &[l.x, l.y, l.signature.unwrap_or(0.0)],
            )?;
        }
        if let Some(r) = &self.map.random {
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
        finite("trajectory.start", &t.start)?;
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
                    finite(&format!("trajectory.waypoints[{i}]"), w)?;
                }
                let speed = t.speed.ok_or_else(|| {
                    invalid("trajectory.speed", "missing", "given (m/s) with waypoints")
                })?;
                positive("trajectory.speed", speed)?;
                let w = t.max_turn_rate.ok_or_else(|| {
                    invalid(
                        "trajectory.max_turn_rate",
                        "missing",
                        "given (rad/s) with waypoints",
                    )
                })?;
                positive("trajectory.max_turn_rate", w)?;
                positive(
                    "trajectory.tolerance",
                    t.tolerance.unwrap_or(DEFAULT_TOLERANCE),
                )?;
            }
            (true, false) => {
                for (i, s) in t.script.iter().enumerate() {
                    positive(&format!("trajectory.script[{i}].duration"), s.duration)?;
                    finite(&format!("trajectory.script[{i}]"), &[s.v, s.omega])?;
                }
            }
        }
        for (i, k) in self.kidnap.iter().enumerate() {
            finite(&format!("kidnap[{i}].at"), &[k.at])?;
            finite(&format!("kidnap[{i}].to"), &k.to)?;
        }
        Ok(())
    }
}

/// Default waypoint tolerance (m).
pub const DEFAULT_TOLERANCE: f64 = 0.25;
