//! The [`Dataset`]: a landmark map, a control stream, measurement frames and optional ground truth.

use crate::error::Error;
use std::collections::BTreeSet;

/// Largest |x| and |y| (m) of a landmark or a pose: 1000 km, beyond any arena a wheeled robot
/// localises in, and small enough that every difference and square stays finite.
pub const MAX_ABS_COORDINATE: f64 = 1e6;
/// Largest |θ| of a pose and |φ| of a bearing (rad): headings may be unwrapped, so this allows
/// some 160,000 turns.
pub const MAX_ABS_ANGLE: f64 = 1e6;
/// Largest |t| (s) of a time stamp relative to [`Dataset::t0`]: about 3,200 years, so a file
/// stamped in Unix time (about 1.7e9 s today) with `t0 = 0` is read; f64 still resolves
/// 1e-5 s there.
pub const MAX_ABS_TIME: f64 = 1e11;
/// Largest |v| (m/s) of a velocity command: 360 km/h, far above any wheeled robot.
pub const MAX_SPEED: f64 = 100.0;
/// Largest |ω| (rad/s) of a velocity command: 16 turns a second.
pub const MAX_TURN_RATE: f64 = 100.0;
/// Largest range (m) of a detection: more than any distance between two points within
/// [`MAX_ABS_COORDINATE`] (2√2 · 10⁶ m). Ranges must also be > 0: a landmark at the sensor has
/// no bearing, and no sensor measures a negative distance.
pub const MAX_RANGE: f64 = 1e7;

/// A physical quantity of a dataset with its documented bounds (the `MAX_*` constants).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Quantity {
    /// A time stamp, |t| ≤ [`MAX_ABS_TIME`].
    Time,
    /// An x or y, |x| ≤ [`MAX_ABS_COORDINATE`].
    Coordinate,
    /// A heading or bearing, |θ| ≤ [`MAX_ABS_ANGLE`].
    Angle,
    /// A forward velocity, |v| ≤ [`MAX_SPEED`].
    Speed,
    /// An angular velocity, |ω| ≤ [`MAX_TURN_RATE`].
    TurnRate,
    /// A range, 0 < r ≤ [`MAX_RANGE`].
    Range,
}

impl Quantity {
    /// `Ok` when `v` is finite and within the bound, else what was expected (for an error).
    pub(crate) fn check(self, what: &str, v: f64) -> Result<(), String> {
        let (ok, bound) = match self {
            Quantity::Time => (v.abs() <= MAX_ABS_TIME, "|t| ≤ 1e11 s (MAX_ABS_TIME)"),
            Quantity::Coordinate => (
                v.abs() <= MAX_ABS_COORDINATE,
                "|value| ≤ 1e6 m (MAX_ABS_COORDINATE)",
            ),
            Quantity::Angle => (
                v.abs() <= MAX_ABS_ANGLE,
                "|angle| ≤ 1e6 rad (MAX_ABS_ANGLE)",
            ),
            Quantity::Speed => (v.abs() <= MAX_SPEED, "|v| ≤ 100 m/s (MAX_SPEED)"),
            Quantity::TurnRate => (
                v.abs() <= MAX_TURN_RATE,
                "|omega| ≤ 100 rad/s (MAX_TURN_RATE)",
            ),
            Quantity::Range => (v > 0.0 && v <= MAX_RANGE, "0 < range ≤ 1e7 m (MAX_RANGE)"),
        };
        // `ok` is false for NaN.
        if ok && v.is_finite() {
            Ok(())
        } else {
            Err(format!("{what} within {bound}"))
        }
    }
}

/// One landmark of the known map, in the world frame.
///
/// Plain data: the likelihood crate has its own map type, and the caller converts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Landmark {
    /// Landmark id, unique within the map (MRCLAM: the subject id, 6..=20).
    pub id: u32,
    /// x in the world frame (m).
    pub x: f64,
    /// y in the world frame (m).
    pub y: f64,
    /// Optional signature (appearance feature), unitless.
    pub signature: Option<f64>,
}

/// A velocity command `(v, ω)` issued at time `t` and held until the next command.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VelocityCommand {
    /// Time (s), relative to [`Dataset::t0`].
    pub t: f64,
    /// Forward velocity along body x (m/s).
    pub v: f64,
    /// Angular velocity about body z, counter-clockwise positive (rad/s).
    pub omega: f64,
}

/// A pose `(x, y, θ)` at time `t`: an odometry reading or a ground-truth sample.
///
/// θ is stored as given (not necessarily wrapped), so a round trip through the native format is
/// exact.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TimedPose {
    /// Time (s), relative to [`Dataset::t0`].
    pub t: f64,
    /// x (m).
    pub x: f64,
    /// y (m).
    pub y: f64,
    /// Heading θ (rad), counter-clockwise from +x.
    pub theta: f64,
}

/// The control stream of a dataset.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum Controls {
    /// Velocity commands (the velocity motion model's `u_t`).
    Velocity(Vec<VelocityCommand>),
    /// Odometry poses in the odometry frame (the odometry motion model takes consecutive pairs).
    Odometry(Vec<TimedPose>),
}

impl Controls {
    /// Number of control records.
    pub fn len(&self) -> usize {
        match self {
            Controls::Velocity(c) => c.len(),
            Controls::Odometry(c) => c.len(),
        }
    }

    /// Whether there are no control records.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Time stamp of record `i`, if it exists.
    pub fn time(&self, i: usize) -> Option<f64> {
        match self {
            Controls::Velocity(c) => c.get(i).map(|r| r.t),
            Controls::Odometry(c) => c.get(i).map(|r| r.t),
        }
    }

    /// `"velocity"` or `"odometry"` (the manifest's spelling).
    pub fn kind_name(&self) -> &'static str {
        match self {
            Controls::Velocity(_) => "velocity",
            Controls::Odometry(_) => "odometry",
        }
    }
}

/// One detection of a landmark in a measurement frame, in the robot (= sensor) frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Detection {
    /// Id of the landmark seen (the correspondence `c^i`), an id of [`Dataset::landmarks`];
    /// `None` when the correspondence is unknown (e.g. a simulated false detection).
    pub landmark_id: Option<u32>,
    /// Range (m), in `(0, MAX_RANGE]`: the readers reject any other range, and the simulator
    /// does not report the non-positive ranges its Gaussian sensor model can draw for a landmark
    /// within a few σ_r.
    pub range: f64,
    /// Bearing (rad) in the robot frame: 0 straight ahead, positive to the left.
    pub bearing: f64,
    /// Optional measured signature.
    pub signature: Option<f64>,
}

/// All detections of one sensor frame, sharing one time stamp (possibly none).
#[derive(Clone, Debug, PartialEq)]
pub struct MeasurementFrame {
    /// Time (s), relative to [`Dataset::t0`].
    pub t: f64,
    /// The detections, in the order the source listed them.
    pub detections: Vec<Detection>,
}

/// A dataset: known map, controls, measurement frames, optional ground truth.
///
/// # Invariants ([`Dataset::validate`])
/// * every number is finite, and within its documented bound: times [`MAX_ABS_TIME`], x and y
///   [`MAX_ABS_COORDINATE`], headings and bearings [`MAX_ABS_ANGLE`], velocity commands
///   [`MAX_SPEED`] and [`MAX_TURN_RATE`], ranges in `(0, MAX_RANGE]`;
/// * control, frame and ground-truth times are strictly increasing within their stream;
/// * landmark ids are unique, and every detection with an id names a landmark of the map.
///
/// # Time
/// All times are seconds relative to `t0`, the absolute reference (for MRCLAM a Unix time, kept
/// as `f64`). Readers subtract `t0` from the time stamps before any other float arithmetic, so
/// relative times keep their millisecond digits.
#[derive(Clone, Debug, PartialEq)]
pub struct Dataset {
    /// Free-form name, e.g. `MRCLAM_Dataset7 robot 1`.
    pub name: String,
    /// Absolute time of `t = 0` (s) (e.g. Unix time); 0 for simulated data.
    pub t0: f64,
    /// The known map.
    pub landmarks: Vec<Landmark>,
    /// The control stream.
    pub controls: Controls,
    /// The measurement frames.
    pub frames: Vec<MeasurementFrame>,
    /// Ground-truth poses, if known.
    pub ground_truth: Option<Vec<TimedPose>>,
}

/// Checks `t` strictly increasing and finite; `stream` names the stream in the error.
fn check_times(stream: &str, times: impl Iterator<Item = f64>) -> Result<(), Error> {
    let mut prev: Option<f64> = None;
    for (i, t) in times.enumerate() {
        if let Err(expected) = Quantity::Time.check("finite time stamps", t) {
            return Err(Error::invalid(
                stream,
                expected,
                format!("t = {t} at record {i}"),
            ));
        }
        if let Some(p) = prev
            && t <= p
        {
            return Err(Error::invalid(
                stream,
                "strictly increasing time stamps",
                format!("t = {t} after {p} at record {i}"),
            ));
        }
        prev = Some(t);
    }
    Ok(())
}

fn check_finite(stream: &str, what: &str, i: usize, v: f64) -> Result<(), Error> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(Error::invalid(
            stream,
            format!("a finite {what}"),
            format!("{v} at record {i}"),
        ))
    }
}

/// Checks `v` finite and within the bound of `q`, naming the stream, the quantity and the record.
fn check_bound(stream: &str, what: &str, q: Quantity, i: usize, v: f64) -> Result<(), Error> {
    check_finite(stream, what, i, v)?;
    q.check(what, v)
        .map_err(|expected| Error::invalid(stream, expected, format!("{v} at record {i}")))
}

fn check_poses(stream: &str, poses: &[TimedPose]) -> Result<(), Error> {
    check_times(stream, poses.iter().map(|p| p.t))?;
    for (i, p) in poses.iter().enumerate() {
        check_bound(stream, "x", Quantity::Coordinate, i, p.x)?;
        check_bound(stream, "y", Quantity::Coordinate, i, p.y)?;
        check_bound(stream, "theta", Quantity::Angle, i, p.theta)?;
    }
    Ok(())
}

impl Dataset {
    /// Checks the invariants listed on [`Dataset`].
    ///
    /// # Errors
    /// [`ErrorKind::Invalid`](crate::ErrorKind::Invalid) naming the stream, the record and the
    /// value.
    pub fn validate(&self) -> Result<(), Error> {
        if !self.t0.is_finite() {
            return Err(Error::invalid(
                "dataset",
                "a finite t0",
                self.t0.to_string(),
            ));
        }
        let mut ids = BTreeSet::new();
        for (i, l) in self.landmarks.iter().enumerate() {
            if !ids.insert(l.id) {
                return Err(Error::invalid(
                    "landmarks",
                    "unique landmark ids",
                    format!("id {} again at record {i}", l.id),
                ));
            }
            check_bound("landmarks", "x", Quantity::Coordinate, i, l.x)?;
            check_bound("landmarks", "y", Quantity::Coordinate, i, l.y)?;
            if let Some(s) = l.signature {
                check_finite("landmarks", "signature", i, s)?;
            }
        }
        match &self.controls {
            Controls::Velocity(c) => {
                check_times("controls", c.iter().map(|r| r.t))?;
                for (i, r) in c.iter().enumerate() {
                    check_bound("controls", "v", Quantity::Speed, i, r.v)?;
                    check_bound("controls", "omega", Quantity::TurnRate, i, r.omega)?;
                }
            }
            Controls::Odometry(c) => check_poses("controls", c)?,
        }
        check_times("measurements", self.frames.iter().map(|f| f.t))?;
        for (i, f) in self.frames.iter().enumerate() {
            for d in &f.detections {
                if let Some(id) = d.landmark_id
                    && !ids.contains(&id)
                {
                    return Err(Error::invalid(
                        "measurements",
                        "a landmark id of the map",
                        format!("id {id} in frame {i}"),
                    ));
                }
                check_bound("measurements", "bearing", Quantity::Angle, i, d.bearing)?;
                check_bound("measurements", "range", Quantity::Range, i, d.range)?;
                if let Some(s) = d.signature {
                    check_finite("measurements", "signature", i, s)?;
                }
            }
        }
        if let Some(gt) = &self.ground_truth {
            check_poses("ground_truth", gt)?;
        }
        Ok(())
    }

    /// Number of detections over all frames.
    pub fn detection_count(&self) -> usize {
        self.frames.iter().map(|f| f.detections.len()).sum()
    }

    /// Counts, spans, rates and gaps of every stream (what `mcl data info` prints).
    pub fn summary(&self) -> Summary {
        let control_times: Vec<f64> = (0..self.controls.len())
            .filter_map(|i| self.controls.time(i))
            .collect();
        let frame_times: Vec<f64> = self.frames.iter().map(|f| f.t).collect();
        let gt_times: Option<Vec<f64>> = self
            .ground_truth
            .as_ref()
            .map(|g| g.iter().map(|p| p.t).collect());
        Summary {
            landmarks: self.landmarks.len(),
            controls_kind: self.controls.kind_name(),
            controls: StreamStats::of(&control_times),
            frames: StreamStats::of(&frame_times),
            detections: self.detection_count(),
            empty_frames: self
                .frames
                .iter()
                .filter(|f| f.detections.is_empty())
                .count(),
            ground_truth: gt_times.as_deref().map(StreamStats::of),
        }
    }
}

/// Counts, span and rate of one time-stamped stream.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StreamStats {
    /// Number of records.
    pub count: usize,
    /// First time (s) (relative), if any record.
    pub first: Option<f64>,
    /// Last time (s) (relative), if any record.
    pub last: Option<f64>,
    /// Median step between consecutive records (s), if at least two.
    pub median_step: Option<f64>,
    /// Longest step between consecutive records (s), if at least two.
    pub max_step: Option<f64>,
}

impl StreamStats {
    /// Statistics of the (sorted) time stamps `times`.
    pub fn of(times: &[f64]) -> StreamStats {
        let mut steps: Vec<f64> = times.windows(2).map(|w| w[1] - w[0]).collect();
        steps.sort_by(f64::total_cmp);
        StreamStats {
            count: times.len(),
            first: times.first().copied(),
            last: times.last().copied(),
            median_step: steps.get(steps.len() / 2).copied(),
            max_step: steps.last().copied(),
        }
    }

    /// `last − first` (s), if any record.
    pub fn span(&self) -> Option<f64> {
        Some(self.last? - self.first?)
    }

    /// Mean rate `(count − 1) / span` (Hz), if the span is positive.
    pub fn mean_rate(&self) -> Option<f64> {
        let span = self.span()?;
        (span > 0.0).then(|| (self.count - 1) as f64 / span)
    }

    /// Number of steps longer than `limit` seconds in `times` (a helper for reports).
    pub fn gaps_longer_than(times: &[f64], limit: f64) -> usize {
        times.windows(2).filter(|w| w[1] - w[0] > limit).count()
    }
}

/// What [`Dataset::summary`] reports.
#[derive(Clone, Debug, PartialEq)]
pub struct Summary {
    /// Number of landmarks in the map.
    pub landmarks: usize,
    /// `"velocity"` or `"odometry"`.
    pub controls_kind: &'static str,
    /// The control stream.
    pub controls: StreamStats,
    /// The measurement frames.
    pub frames: StreamStats,
    /// Detections over all frames.
    pub detections: usize,
    /// Frames with no detection.
    pub empty_frames: usize,
    /// The ground truth, if present.
    pub ground_truth: Option<StreamStats>,
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A small valid dataset used by several test modules.
    pub(crate) fn tiny() -> Dataset {
        Dataset {
            name: "tiny".into(),
            t0: 1248446182.116,
            landmarks: vec![
                Landmark {
                    id: 6,
                    x: 0.5884266,
                    y: -4.28209684,
                    signature: None,
                },
                Landmark {
                    id: 7,
                    x: 1.0,
                    y: 2.0,
                    signature: Some(0.25),
                },
            ],
            controls: Controls::Velocity(vec![
                VelocityCommand {
                    t: 0.0,
                    v: 0.1,
                    omega: -0.398,
                },
                VelocityCommand {
                    t: 0.559,
                    v: 0.086,
                    omega: 0.0,
                },
            ]),
            frames: vec![
                MeasurementFrame {
                    t: 0.1,
                    detections: vec![
                        Detection {
                            landmark_id: Some(6),
                            range: 1.682,
                            bearing: 0.032,
                            signature: None,
                        },
                        Detection {
                            landmark_id: None,
                            range: 1e-300,
                            bearing: -0.0,
                            signature: Some(1e-300),
                        },
                    ],
                },
                MeasurementFrame {
                    t: 0.2,
                    detections: vec![],
                },
            ],
            ground_truth: Some(vec![TimedPose {
                t: -6.207,
                x: 2.2139091,
                y: 4.2288659,
                theta: -1.7634,
            }]),
        }
    }

    #[test]
    fn validate_accepts_tiny_and_names_each_violation() {
        tiny().validate().unwrap();
        let mut d = tiny();
        d.frames[0].detections[0].landmark_id = Some(99);
        let e = d.validate().unwrap_err().to_string();
        assert!(e.contains("measurements") && e.contains("id 99"), "{e}");
        let mut d = tiny();
        d.frames[1].t = 0.1;
        let e = d.validate().unwrap_err().to_string();
        assert!(e.contains("strictly increasing"), "{e}");
        let mut d = tiny();
        d.frames[0].detections[0].range = f64::INFINITY;
        assert!(
            d.validate()
                .unwrap_err()
                .to_string()
                .contains("finite range")
        );
        let mut d = tiny();
        d.landmarks[1].id = 6;
        assert!(
            d.validate()
                .unwrap_err()
                .to_string()
                .contains("unique landmark ids")
        );
        let mut d = tiny();
        if let Controls::Velocity(c) = &mut d.controls {
            c[1].v = f64::NAN;
        }
        assert!(d.validate().unwrap_err().to_string().contains("finite v"));
    }

    /// Finite but absurd values break the documented bounds, named with the stream and record.
    #[test]
    fn validate_rejects_values_beyond_the_bounds() {
        let mut d = tiny();
        if let Controls::Velocity(c) = &mut d.controls {
            c[1].v = 1e308;
        }
        let e = d.validate().unwrap_err().to_string();
        assert!(
            e.contains("controls") && e.contains("MAX_SPEED") && e.contains("record 1"),
            "{e}"
        );
        let mut d = tiny();
        if let Controls::Velocity(c) = &mut d.controls {
            c[0].omega = -101.0;
        }
        assert!(
            d.validate()
                .unwrap_err()
                .to_string()
                .contains("MAX_TURN_RATE")
        );
        let mut d = tiny();
        d.landmarks[0].x = 2e6;
        assert!(
            d.validate()
                .unwrap_err()
                .to_string()
                .contains("MAX_ABS_COORDINATE")
        );
        for r in [0.0, -0.5, 1e8] {
            let mut d = tiny();
            d.frames[0].detections[0].range = r;
            let e = d.validate().unwrap_err().to_string();
            assert!(e.contains("MAX_RANGE") && e.contains("range"), "{e}");
        }
        let mut d = tiny();
        d.ground_truth.as_mut().unwrap()[0].theta = 1e7;
        assert!(
            d.validate()
                .unwrap_err()
                .to_string()
                .contains("MAX_ABS_ANGLE")
        );
        let mut d = tiny();
        d.frames[1].t = 2e11;
        assert!(
            d.validate()
                .unwrap_err()
                .to_string()
                .contains("MAX_ABS_TIME")
        );
    }

    #[test]
    fn summary_counts_spans_and_rates() {
        let s = tiny().summary();
        assert_eq!(s.landmarks, 2);
        assert_eq!(s.detections, 2);
        assert_eq!(s.empty_frames, 1);
        assert_eq!(s.controls.count, 2);
        assert_eq!(s.controls.span(), Some(0.559));
        // 1 step over 0.559 s.
        assert_eq!(s.controls.mean_rate(), Some(1.0 / 0.559));
        let st = StreamStats::of(&[0.0, 1.0, 1.5, 4.0]);
        assert_eq!(st.median_step, Some(1.0));
        assert_eq!(st.max_step, Some(2.5));
        assert_eq!(StreamStats::gaps_longer_than(&[0.0, 1.0, 1.5, 4.0], 0.9), 2);
    }
}
