//! Reader for one robot of a UTIAS MRCLAM dataset folder (`.dat` files, or the CSV re-export).
//!
//! # Files
//! `Barcodes`, `Landmark_Groundtruth`, `Robot{R}_Odometry`, `Robot{R}_Measurement` and, optional,
//! `Robot{R}_Groundtruth`, each as `NAME.dat` (the original layout: `#` comment lines, fields
//! separated by runs of whitespace, CRLF, trailing spaces) or else `NAME.csv` (the re-export some
//! users have: commas, an optional header line (a first line none of whose fields is a number),
//! the same columns). A leading UTF-8 byte-order mark is ignored in either layout.
//!
//! # What becomes what
//! * Landmarks: the rows of `Landmark_Groundtruth` (subject id, x, y; the two survey standard
//!   deviations are checked but not kept). No signature.
//! * Controls: the odometry rows as [`Controls::Velocity`] (they are commands `(v, ω)`).
//! * Frames: measurement rows with the same time stamp form one frame. Column 2 is a *barcode*:
//!   `Barcodes` maps it to a subject. A subject of the map is a landmark detection; subjects 1..=5
//!   are the other robots; anything else is not in the map. Frames whose detections were all
//!   dropped stay, empty (the camera did take the frame), so the frame count is the number of
//!   distinct measurement times.
//! * Ground truth: `Robot{R}_Groundtruth` rows, θ as given (wrapped to (−π, π]).
//! * `t0` is the earliest time stamp of the three time-stamped files.
//!
//! See the crate documentation for which anomalies are errors and which are counted skips.

use crate::dataset::{
    Controls, Dataset, Detection, Landmark, MeasurementFrame, Quantity, TimedPose, VelocityCommand,
};
use crate::error::{Error, ErrorKind, excerpt};
use crate::text::{Row, Separator, Split, Stamp, split};
use std::collections::{BTreeMap, HashMap};
use std::fmt;
use std::path::Path;

/// The layout of an MRCLAM file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum MrclamFlavor {
    /// The original `.dat`: `#` comments, whitespace-separated, CRLF.
    Dat,
    /// The CSV re-export: commas, optional header line.
    Csv,
}

impl MrclamFlavor {
    /// The flavour a file name implies: `.csv` (any case) is [`MrclamFlavor::Csv`], else `Dat`.
    pub fn from_name(name: &str) -> Self {
        if name.to_ascii_lowercase().ends_with(".csv") {
            MrclamFlavor::Csv
        } else {
            MrclamFlavor::Dat
        }
    }

    fn separator(self) -> Separator {
        match self {
            MrclamFlavor::Dat => Separator::Whitespace,
            MrclamFlavor::Csv => Separator::Comma,
        }
    }
}

/// One input file held in memory: its name (for error messages), bytes and layout.
#[derive(Clone, Copy, Debug)]
pub struct SourceFile<'a> {
    /// File name as errors should print it.
    pub name: &'a str,
    /// The file's bytes.
    pub bytes: &'a [u8],
    /// Its layout.
    pub flavor: MrclamFlavor,
}

/// The files of one robot, in memory (what [`read_mrclam`] loads; handy for tests).
#[derive(Clone, Copy, Debug)]
pub struct MrclamSource<'a> {
    /// `Barcodes`.
    pub barcodes: SourceFile<'a>,
    /// `Landmark_Groundtruth`.
    pub landmarks: SourceFile<'a>,
    /// `Robot{R}_Odometry`.
    pub odometry: SourceFile<'a>,
    /// `Robot{R}_Measurement`.
    pub measurements: SourceFile<'a>,
    /// `Robot{R}_Groundtruth`, if present.
    pub ground_truth: Option<SourceFile<'a>>,
}

/// Why a row was left out of the dataset.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
#[non_exhaustive]
pub enum SkipReason {
    /// A detection of another robot (subject 1..=5): a moving obstacle, not in the map.
    RobotSighting {
        /// The robot's subject id.
        subject: u32,
    },
    /// A barcode missing from `Barcodes`: clutter.
    UnknownBarcode {
        /// The barcode number.
        barcode: u32,
    },
    /// A barcode of a subject that is neither a robot nor in `Landmark_Groundtruth`.
    SubjectNotInMap {
        /// The subject id.
        subject: u32,
    },
    /// A second odometry row with the same time stamp: the later command replaces the earlier.
    DuplicateOdometryTime,
    /// A second ground-truth row with the same time stamp: the later pose replaces the earlier.
    DuplicateGroundTruthTime,
}

impl fmt::Display for SkipReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SkipReason::RobotSighting { subject } => {
                write!(
                    f,
                    "sighting of robot {subject} (moving obstacle, not in the map)"
                )
            }
            SkipReason::UnknownBarcode { barcode } => {
                write!(f, "barcode {barcode} not in the barcode table (clutter)")
            }
            SkipReason::SubjectNotInMap { subject } => {
                write!(f, "subject {subject} is neither a robot nor a map landmark")
            }
            SkipReason::DuplicateOdometryTime => {
                f.write_str("odometry time stamp repeated (later command kept)")
            }
            SkipReason::DuplicateGroundTruthTime => {
                f.write_str("ground-truth time stamp repeated (later pose kept)")
            }
        }
    }
}

/// How many rows were skipped for one reason, and where the first one was.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SkipCount {
    /// Rows skipped.
    pub count: usize,
    /// 1-based line of the first skipped row.
    pub first_line: u64,
}

/// Per-file bookkeeping of the reader.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FileReport {
    /// The file name.
    pub name: String,
    /// Data rows read.
    pub rows: usize,
    /// `#` comment lines.
    pub comment_lines: usize,
    /// Blank lines.
    pub blank_lines: usize,
    /// The CSV header line skipped, if any.
    pub header: Option<String>,
}

/// What the MRCLAM reader read and what it skipped, and why.
#[derive(Clone, Debug, PartialEq)]
pub struct MrclamReport {
    /// The robot read (1..=5 in MRCLAM).
    pub robot: u8,
    /// One entry per file read, in the order barcodes, landmarks, odometry, measurements, ground
    /// truth.
    pub files: Vec<FileReport>,
    /// Rows of the barcode table.
    pub barcodes: usize,
    /// Measurement rows read (before skipping).
    pub measurement_rows: usize,
    /// Measurement rows kept as landmark detections.
    pub landmark_detections: usize,
    /// Kept detections per landmark (subject) id.
    pub detections_per_landmark: BTreeMap<u32, usize>,
    /// Distinct measurement times (= frames).
    pub frames: usize,
    /// Frames left with no landmark detection.
    pub frames_without_landmarks: usize,
    /// Rows left out, by reason.
    pub skipped: BTreeMap<SkipReason, SkipCount>,
    /// Largest survey standard deviation of a landmark (x or y) (m).
    pub max_landmark_std: f64,
}

impl MrclamReport {
    /// Total rows skipped for any reason matching `pred`.
    pub fn skipped_where(&self, pred: impl Fn(&SkipReason) -> bool) -> usize {
        self.skipped
            .iter()
            .filter(|(r, _)| pred(r))
            .map(|(_, c)| c.count)
            .sum()
    }

    /// Measurement rows dropped as sightings of other robots.
    pub fn robot_sightings(&self) -> usize {
        self.skipped_where(|r| matches!(r, SkipReason::RobotSighting { .. }))
    }

    /// Measurement rows dropped because their barcode is not in the table.
    pub fn unknown_barcodes(&self) -> usize {
        self.skipped_where(|r| matches!(r, SkipReason::UnknownBarcode { .. }))
    }

    /// Measurement rows dropped because their subject is not a map landmark nor a robot.
    pub fn subjects_not_in_map(&self) -> usize {
        self.skipped_where(|r| matches!(r, SkipReason::SubjectNotInMap { .. }))
    }

    fn skip(&mut self, reason: SkipReason, line: u64) {
        self.skipped
            .entry(reason)
            .or_insert(SkipCount {
                count: 0,
                first_line: line,
            })
            .count += 1;
    }

    fn file(&mut self, name: &str, s: &Split<'_>) {
        self.files.push(FileReport {
            name: name.to_owned(),
            rows: s.rows.len(),
            comment_lines: s.comment_lines,
            blank_lines: s.blank_lines,
            header: s.header.map(|(_, h)| excerpt(h)),
        });
    }
}

impl fmt::Display for MrclamReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "robot {}", self.robot)?;
        for file in &self.files {
            write!(
                f,
                "  {}: {} data rows, {} comment lines",
                file.name, file.rows, file.comment_lines
            )?;
            if file.blank_lines > 0 {
                write!(f, ", {} blank lines", file.blank_lines)?;
            }
            if let Some(h) = &file.header {
                write!(f, ", header {h:?} skipped")?;
            }
            writeln!(f)?;
        }
        writeln!(
            f,
            "  measurements: {} rows, {} landmark detections, {} frames ({} without landmarks)",
            self.measurement_rows,
            self.landmark_detections,
            self.frames,
            self.frames_without_landmarks
        )?;
        if self.skipped.is_empty() {
            writeln!(f, "  skipped: nothing")?;
        } else {
            writeln!(f, "  skipped:")?;
            for (reason, c) in &self.skipped {
                writeln!(
                    f,
                    "    {:>6} x {reason} (first at line {})",
                    c.count, c.first_line
                )?;
            }
        }
        Ok(())
    }
}

/// The subject ids of the robots (MRCLAM: 1..=5): never landmarks.
const ROBOTS: std::ops::RangeInclusive<u32> = 1..=5;

/// The environment variable naming the folder that holds `utias-mrclam/` (the real data is
/// not redistributed with `mcl`; the project's real-data tests read it from there).
pub const DATA_DIR_ENV: &str = "MCL_DATA_DIR";

/// `$MCL_DATA_DIR/utias-mrclam/MRCLAM_Dataset<dataset>`, or `None` when [`DATA_DIR_ENV`] is not
/// set. The folder is not checked; [`read_mrclam`] says what is missing.
///
/// # Example
/// ```
/// if let Some(dir) = mcl_data::mrclam_dir_from_env(7) {
///     assert!(dir.ends_with("utias-mrclam/MRCLAM_Dataset7"));
/// }
/// ```
pub fn mrclam_dir_from_env(dataset: u32) -> Option<std::path::PathBuf> {
    let root = std::env::var_os(DATA_DIR_ENV)?;
    Some(
        std::path::PathBuf::from(root)
            .join("utias-mrclam")
            .join(format!("MRCLAM_Dataset{dataset}")),
    )
}

/// Reads robot `robot` of the MRCLAM folder `dir` (e.g. `.../MRCLAM_Dataset7`).
///
/// Each file is looked for as `NAME.dat`, then as `NAME.csv`. The ground-truth file is optional.
///
/// # Errors
/// An [`Error`] naming the file, line and column: I/O, a malformed row, a decreasing time stamp,
/// an empty file, a duplicate id (see the crate documentation for the full policy).
pub fn read_mrclam(dir: &Path, robot: u8) -> Result<(Dataset, MrclamReport), Error> {
    let load = |stem: &str, required: bool| -> Result<Option<(String, Vec<u8>)>, Error> {
        for ext in ["dat", "csv"] {
            let name = format!("{stem}.{ext}");
            let path = dir.join(&name);
            match std::fs::read(&path) {
                Ok(bytes) => return Ok(Some((name, bytes))),
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => continue,
                Err(e) => return Err(Error::io(path.display(), &e)),
            }
        }
        if required {
            let path = dir.join(format!("{stem}.dat"));
            Err(Error::new(ErrorKind::Io {
                message: format!("no such file (also looked for {stem}.csv)"),
            })
            .with_file(path.display().to_string()))
        } else {
            Ok(None)
        }
    };
    let req = |stem: &str| -> Result<(String, Vec<u8>), Error> {
        load(stem, true)?.ok_or_else(|| {
            Error::new(ErrorKind::Io {
                message: "no such file".into(),
            })
            .with_file(stem.to_owned())
        })
    };
    let barcodes = req("Barcodes")?;
    let landmarks = req("Landmark_Groundtruth")?;
    let odometry = req(&format!("Robot{robot}_Odometry"))?;
    let measurements = req(&format!("Robot{robot}_Measurement"))?;
    let ground_truth = load(&format!("Robot{robot}_Groundtruth"), false)?;
    fn file((name, bytes): &(String, Vec<u8>)) -> SourceFile<'_> {
        SourceFile {
            name: name.as_str(),
            bytes: bytes.as_slice(),
            flavor: MrclamFlavor::from_name(name),
        }
    }
    let source = MrclamSource {
        barcodes: file(&barcodes),
        landmarks: file(&landmarks),
        odometry: file(&odometry),
        measurements: file(&measurements),
        ground_truth: ground_truth.as_ref().map(file),
    };
    let name = dir
        .file_name()
        .map_or_else(|| "MRCLAM".to_owned(), |n| n.to_string_lossy().into_owned());
    parse_mrclam(&source, robot, &format!("{name} robot {robot}"))
}

fn split_file<'a>(f: &SourceFile<'a>, expected: &'static str) -> Result<Split<'a>, Error> {
    let s = split(f.name, f.bytes, f.flavor.separator())?;
    if s.rows.is_empty() {
        return Err(Error::new(ErrorKind::Empty { expected }).with_file(f.name));
    }
    Ok(s)
}

/// Time stamp of `row` (column 1), checked against the previous one: decreasing is an error,
/// equal is reported as `Ok(true)`.
fn stamp_in_order(
    file: &str,
    stream: &'static str,
    row: &Row<'_>,
    prev: &mut Option<(Stamp, String)>,
) -> Result<(Stamp, bool), Error> {
    let s = row.stamp(file, 0, "time [s] as a finite number")?;
    let mut same = false;
    if let Some((p, ptext)) = prev.as_ref() {
        if s < *p {
            return Err(row.err(
                file,
                0,
                ErrorKind::NonMonotonic {
                    stream,
                    previous: ptext.clone(),
                    found: excerpt(row.fields[0]),
                },
            ));
        }
        same = s == *p;
    }
    *prev = Some((s, excerpt(row.fields[0])));
    Ok((s, same))
}

/// Parses the files of one robot held in memory. `name` becomes [`Dataset::name`].
///
/// # Errors
/// As [`read_mrclam`], without the I/O errors.
pub fn parse_mrclam(
    source: &MrclamSource<'_>,
    robot: u8,
    name: &str,
) -> Result<(Dataset, MrclamReport), Error> {
    let mut report = MrclamReport {
        robot,
        files: Vec::new(),
        barcodes: 0,
        measurement_rows: 0,
        landmark_detections: 0,
        detections_per_landmark: BTreeMap::new(),
        frames: 0,
        frames_without_landmarks: 0,
        skipped: BTreeMap::new(),
        max_landmark_std: 0.0,
    };

    // Barcodes: subject -> barcode, both unique.
    let f = &source.barcodes;
    let s = split_file(f, "barcode table rows (subject, barcode)")?;
    report.file(f.name, &s);
    let mut subject_of_barcode: HashMap<u32, u32> = HashMap::new();
    let mut subjects = HashMap::new();
    for row in &s.rows {
        let subject = row.u32(f.name, 0, "subject id as an unsigned integer")?;
        let barcode = row.u32(f.name, 1, "barcode number as an unsigned integer")?;
        row.expect_len(f.name, 2)?;
        if subjects.insert(subject, ()).is_some() {
            return Err(row.err(
                f.name,
                0,
                ErrorKind::DuplicateId {
                    table: "barcode table",
                    id: subject.to_string(),
                },
            ));
        }
        if subject_of_barcode.insert(barcode, subject).is_some() {
            return Err(row.err(
                f.name,
                1,
                ErrorKind::DuplicateId {
                    table: "barcode table",
                    id: barcode.to_string(),
                },
            ));
        }
    }
    report.barcodes = s.rows.len();

    // Landmarks.
    let f = &source.landmarks;
    let s = split_file(f, "landmark rows (subject, x, y, std x, std y)")?;
    report.file(f.name, &s);
    let mut landmarks = Vec::with_capacity(s.rows.len());
    for row in &s.rows {
        let id = row.u32(f.name, 0, "landmark subject id as an unsigned integer")?;
        let x = row.bounded(
            f.name,
            1,
            "landmark x [m] as a finite number",
            "landmark x",
            Quantity::Coordinate,
        )?;
        let y = row.bounded(
            f.name,
            2,
            "landmark y [m] as a finite number",
            "landmark y",
            Quantity::Coordinate,
        )?;
        for (col, what) in [
            (3, "std x [m] as a finite number"),
            (4, "std y [m] as a finite number"),
        ] {
            if row.fields.len() > col {
                let sd = row.f64(f.name, col, what)?;
                report.max_landmark_std = report.max_landmark_std.max(sd.abs());
            }
        }
        row.expect_len(f.name, 5)?;
        if ROBOTS.contains(&id) {
            return Err(row.err(
                f.name,
                0,
                ErrorKind::Invalid {
                    expected: "a landmark subject id, not a robot's (1..=5)".into(),
                    found: id.to_string(),
                },
            ));
        }
        if !subjects.contains_key(&id) {
            return Err(row.err(
                f.name,
                0,
                ErrorKind::UnknownId {
                    expected: "a landmark subject listed in the barcode table",
                    id: id.to_string(),
                },
            ));
        }
        if landmarks.iter().any(|l: &Landmark| l.id == id) {
            return Err(row.err(
                f.name,
                0,
                ErrorKind::DuplicateId {
                    table: "landmark table",
                    id: id.to_string(),
                },
            ));
        }
        landmarks.push(Landmark {
            id,
            x,
            y,
            signature: None,
        });
    }

    // Odometry (commands), stamps kept until t0 is known.
    let f = &source.odometry;
    let s = split_file(f, "odometry rows (time, v, w)")?;
    report.file(f.name, &s);
    let mut odo: Vec<(Stamp, f64, f64)> = Vec::with_capacity(s.rows.len());
    // The line of each kept row, for an error found once t0 is known.
    let mut odo_lines: Vec<u64> = Vec::with_capacity(s.rows.len());
    let mut prev = None;
    for row in &s.rows {
        let (t, same) = stamp_in_order(f.name, "odometry", row, &mut prev)?;
        let v = row.bounded(
            f.name,
            1,
            "forward velocity v [m/s] as a finite number",
            "forward velocity v",
            Quantity::Speed,
        )?;
        let w = row.bounded(
            f.name,
            2,
            "angular velocity w [rad/s] as a finite number",
            "angular velocity w",
            Quantity::TurnRate,
        )?;
        row.expect_len(f.name, 3)?;
        if same {
            report.skip(SkipReason::DuplicateOdometryTime, row.line);
            odo.pop();
            odo_lines.pop();
        }
        odo.push((t, v, w));
        odo_lines.push(row.line);
    }

    // Measurements.
    let f = &source.measurements;
    let s = split_file(f, "measurement rows (time, barcode, range, bearing)")?;
    report.file(f.name, &s);
    report.measurement_rows = s.rows.len();
    let mut frames: Vec<(Stamp, Vec<Detection>)> = Vec::new();
    let mut frame_lines: Vec<u64> = Vec::new();
    let mut prev = None;
    for row in &s.rows {
        let (t, same) = stamp_in_order(f.name, "measurement", row, &mut prev)?;
        let barcode = row.u32(f.name, 1, "barcode number as an unsigned integer")?;
        let range = row.bounded(
            f.name,
            2,
            "range [m] as a finite number",
            "range",
            Quantity::Range,
        )?;
        let bearing = row.bounded(
            f.name,
            3,
            "bearing [rad] as a finite number",
            "bearing",
            Quantity::Angle,
        )?;
        row.expect_len(f.name, 4)?;
        if !same {
            frames.push((t, Vec::new()));
            frame_lines.push(row.line);
        }
        let detections = match frames.last_mut() {
            Some((_, d)) => d,
            None => continue, // unreachable: a frame was pushed above when `same` is false
        };
        match subject_of_barcode.get(&barcode) {
            None => report.skip(SkipReason::UnknownBarcode { barcode }, row.line),
            Some(&subject) if landmarks.iter().any(|l| l.id == subject) => {
                *report.detections_per_landmark.entry(subject).or_insert(0) += 1;
                detections.push(Detection {
                    landmark_id: Some(subject),
                    range,
                    bearing,
                    signature: None,
                });
            }
            Some(&subject) if ROBOTS.contains(&subject) => {
                report.skip(SkipReason::RobotSighting { subject }, row.line)
            }
            Some(&subject) => report.skip(SkipReason::SubjectNotInMap { subject }, row.line),
        }
    }
    report.frames = frames.len();
    report.frames_without_landmarks = frames.iter().filter(|(_, d)| d.is_empty()).count();
    report.landmark_detections = frames.iter().map(|(_, d)| d.len()).sum();

    // Ground truth.
    let mut gt: Option<Vec<(Stamp, f64, f64, f64)>> = None;
    let mut gt_lines: Vec<u64> = Vec::new();
    if let Some(f) = &source.ground_truth {
        let s = split_file(f, "ground-truth rows (time, x, y, theta)")?;
        report.file(f.name, &s);
        let mut rows = Vec::with_capacity(s.rows.len());
        let mut prev = None;
        for row in &s.rows {
            let (t, same) = stamp_in_order(f.name, "ground-truth", row, &mut prev)?;
            let x = row.bounded(
                f.name,
                1,
                "x [m] as a finite number",
                "x",
                Quantity::Coordinate,
            )?;
            let y = row.bounded(
                f.name,
                2,
                "y [m] as a finite number",
                "y",
                Quantity::Coordinate,
            )?;
            let th = row.bounded(
                f.name,
                3,
                "orientation theta [rad] as a finite number",
                "orientation theta",
                Quantity::Angle,
            )?;
            row.expect_len(f.name, 4)?;
            if same {
                report.skip(SkipReason::DuplicateGroundTruthTime, row.line);
                rows.pop();
                gt_lines.pop();
            }
            rows.push((t, x, y, th));
            gt_lines.push(row.line);
        }
        gt = Some(rows);
    }

    // t0: the earliest stamp; every stream is non-empty here except possibly the ground truth.
    let mut t0 = odo[0].0;
    if let Some((t, _)) = frames.first()
        && *t < t0
    {
        t0 = *t;
    }
    if let Some(first) = gt.as_ref().and_then(|g| g.first())
        && first.0 < t0
    {
        t0 = first.0;
    }
    // Every stamp is at or after t0; the first one too far after it is an error at its row.
    let stamps_within = |file: Option<&SourceFile<'_>>,
                         stamps: &mut dyn Iterator<Item = Stamp>,
                         lines: &[u64]|
     -> Result<(), Error> {
        let Some(file) = file else { return Ok(()) };
        for (i, t) in stamps.enumerate() {
            let rel = t.since(&t0);
            if let Err(expected) = Quantity::Time.check("time", rel) {
                return Err(Error::new(ErrorKind::Invalid {
                    expected: format!("{expected} after the earliest stamp of the files"),
                    found: format!("{rel} s after it"),
                })
                .with_file(file.name)
                .with_line(lines[i])
                .with_column(1));
            }
        }
        Ok(())
    };
    stamps_within(
        Some(&source.odometry),
        &mut odo.iter().map(|r| r.0),
        &odo_lines,
    )?;
    stamps_within(
        Some(&source.measurements),
        &mut frames.iter().map(|r| r.0),
        &frame_lines,
    )?;
    if let Some(g) = &gt {
        stamps_within(
            source.ground_truth.as_ref(),
            &mut g.iter().map(|r| r.0),
            &gt_lines,
        )?;
    }
    let controls = Controls::Velocity(
        odo.iter()
            .map(|&(t, v, omega)| VelocityCommand {
                t: t.since(&t0),
                v,
                omega,
            })
            .collect(),
    );
    let frames = frames
        .into_iter()
        .map(|(t, detections)| MeasurementFrame {
            t: t.since(&t0),
            detections,
        })
        .collect();
    let ground_truth = gt.map(|g| {
        g.iter()
            .map(|&(t, x, y, theta)| TimedPose {
                t: t.since(&t0),
                x,
                y,
                theta,
            })
            .collect()
    });
    let dataset = Dataset {
        name: name.to_owned(),
        t0: t0.to_f64(),
        landmarks,
        controls,
        frames,
        ground_truth,
    };
    // Distinct stamps map to distinct relative times (|t| < 2^52 s, millisecond-scale digits),
    // but validate anyway: a dataset out of this reader always satisfies the invariants.
    dataset.validate()?;
    Ok((dataset, report))
}

#[cfg(test)]
mod tests {
    use super::*;

    const BARCODES: &str = "# h\r\n# h\r\n# h\r\n# Subject #    Barcode #\r\n  1 \t   5 \r\n  6 \t  63 \r\n  7 \t  81 \r\n  9 \t  70 \r\n";
    const LANDMARKS: &str = "# h\r\n  6 \t 0.58842660 \t -4.28209684 \t 0.00003949 \t 0.00059654 \r\n  7 \t 1.5 \t 2.5 \t 0.0001 \t 0.00065 \r\n";
    const ODOMETRY: &str = "# h\r\n1248446188.323 \t  0.086 \t -0.398 \r\n1248446188.882 \t  0.086 \t -0.398 \r\n1248446188.882 \t  0.080 \t 0.000 \r\n1248446189.903 \t  0.085 \t -0.395 \r\n";
    const MEASUREMENTS: &str = "# h\r\n1248446189.249 \t  63 \t  1.682 \t  0.032 \r\n1248446189.249 \t  5 \t  2.0 \t  0.1 \r\n1248446189.479 \t  99 \t  1.648 \t  0.133 \r\n1248446189.708 \t  81 \t  1.613 \t  0.045 \r\n1248446189.708 \t  70 \t  1.6 \t  0.0 \r\n";
    const GROUND_TRUTH: &str = "# h\r\n1248446182.116 \t 2.21390910 \t 4.22886590 \t -1.76340000 \r\n1248446190.132 \t 2.21386730 \t 4.22891460 \t 3.14159 \r\n";

    fn source<'a>(files: [&'a str; 5]) -> MrclamSource<'a> {
        let f = |name: &'a str, text: &'a str| SourceFile {
            name,
            bytes: text.as_bytes(),
            flavor: MrclamFlavor::from_name(name),
        };
        MrclamSource {
            barcodes: f("Barcodes.dat", files[0]),
            landmarks: f("Landmark_Groundtruth.dat", files[1]),
            odometry: f("Robot1_Odometry.dat", files[2]),
            measurements: f("Robot1_Measurement.dat", files[3]),
            ground_truth: Some(f("Robot1_Groundtruth.dat", files[4])),
        }
    }

    #[test]
    fn reads_every_quirk_and_counts_skips() {
        let (d, r) = parse_mrclam(
            &source([BARCODES, LANDMARKS, ODOMETRY, MEASUREMENTS, GROUND_TRUTH]),
            1,
            "t",
        )
        .unwrap();
        assert_eq!(d.landmarks.len(), 2);
        assert_eq!(d.landmarks[0].x, 0.5884266);
        assert_eq!(r.max_landmark_std, 0.00065);
        // t0 = first ground-truth stamp.
        assert_eq!(d.t0, 1248446182.116);
        let Controls::Velocity(c) = &d.controls else {
            panic!("velocity expected")
        };
        // The duplicate stamp replaced the earlier command.
        assert_eq!(c.len(), 3);
        assert_eq!((c[1].v, c[1].omega), (0.080, 0.0));
        assert!((c[0].t - 6.207).abs() < 1e-12);
        assert_eq!(r.skipped[&SkipReason::DuplicateOdometryTime].count, 1);
        // Three distinct measurement times; the middle frame holds only clutter.
        assert_eq!(d.frames.len(), 3);
        assert_eq!(r.frames, 3);
        assert_eq!(r.frames_without_landmarks, 1);
        assert_eq!(d.frames[0].detections.len(), 1);
        assert_eq!(d.frames[0].detections[0].landmark_id, Some(6));
        assert_eq!(d.frames[2].detections[0].landmark_id, Some(7));
        assert_eq!(r.robot_sightings(), 1);
        assert_eq!(r.unknown_barcodes(), 1);
        assert_eq!(r.subjects_not_in_map(), 1);
        assert_eq!(r.landmark_detections, 2);
        assert_eq!(r.measurement_rows, 5);
        assert_eq!(
            r.skipped[&SkipReason::UnknownBarcode { barcode: 99 }],
            SkipCount {
                count: 1,
                first_line: 4
            }
        );
        let gt = d.ground_truth.as_ref().unwrap();
        assert_eq!(gt.len(), 2);
        assert_eq!(gt[0].t, 0.0);
        let text = r.to_string();
        assert!(
            text.contains("barcode 99 not in the barcode table"),
            "{text}"
        );
    }

    #[test]
    fn csv_reexport_reads_the_same() {
        let to_csv = |s: &str, header: &str| {
            let mut out = format!("{header}\n");
            for line in s.lines().filter(|l| !l.starts_with('#')) {
                let fields: Vec<&str> = line.split_whitespace().collect();
                out.push_str(&fields.join(","));
                out.push('\n');
            }
            out
        };
        let files = [
            to_csv(BARCODES, "subject,barcode"),
            to_csv(LANDMARKS, "subject,x,y,sx,sy"),
            to_csv(ODOMETRY, "time,v,w"),
            to_csv(MEASUREMENTS, "time,barcode,range,bearing"),
            to_csv(GROUND_TRUTH, "time,x,y,theta"),
        ];
        let g = |name: &'static str, text: &'_ String| (name, text.clone());
        let names = [
            g("Barcodes.csv", &files[0]),
            g("Landmark_Groundtruth.csv", &files[1]),
            g("Robot1_Odometry.csv", &files[2]),
            g("Robot1_Measurement.csv", &files[3]),
            g("Robot1_Groundtruth.csv", &files[4]),
        ];
        let sf = |i: usize| SourceFile {
            name: names[i].0,
            bytes: names[i].1.as_bytes(),
            flavor: MrclamFlavor::from_name(names[i].0),
        };
        let src = MrclamSource {
            barcodes: sf(0),
            landmarks: sf(1),
            odometry: sf(2),
            measurements: sf(3),
            ground_truth: Some(sf(4)),
        };
        let (d_csv, r_csv) = parse_mrclam(&src, 1, "t").unwrap();
        let (d_dat, r_dat) = parse_mrclam(
            &source([BARCODES, LANDMARKS, ODOMETRY, MEASUREMENTS, GROUND_TRUTH]),
            1,
            "t",
        )
        .unwrap();
        assert_eq!(d_csv, d_dat);
        assert_eq!(r_csv.skipped, r_dat.skipped);
        assert_eq!(r_csv.files[2].header.as_deref(), Some("time,v,w"));
    }

    #[test]
    fn errors_name_file_line_column_and_expectation() {
        let bad_odo =
            "# h\r\n1248446188.323 \t 0.086 \t -0.398 \r\n1248446188.000 \t 0.1 \t 0 \r\n";
        let e = parse_mrclam(
            &source([BARCODES, LANDMARKS, bad_odo, MEASUREMENTS, GROUND_TRUTH]),
            1,
            "t",
        )
        .unwrap_err();
        assert_eq!(
            e.to_string(),
            "Robot1_Odometry.dat:3:1: expected odometry time stamps in increasing order, \
             found 1248446188.000 after 1248446188.323"
        );
        let nan = "1248446188.323 \t NaN \t -0.398 \r\n";
        let e = parse_mrclam(
            &source([BARCODES, LANDMARKS, nan, MEASUREMENTS, GROUND_TRUTH]),
            1,
            "t",
        )
        .unwrap_err();
        assert_eq!((e.line(), e.column()), (Some(1), Some(2)));
        assert!(
            e.to_string().contains("finite number, found \"NaN\""),
            "{e}"
        );
        let short = "# h\r\n1248446189.249 \t 63 \t 1.682 \r\n";
        let e = parse_mrclam(
            &source([BARCODES, LANDMARKS, ODOMETRY, short, GROUND_TRUTH]),
            1,
            "t",
        )
        .unwrap_err();
        assert_eq!(
            e.to_string(),
            "Robot1_Measurement.dat:2:4: expected bearing [rad] as a finite number, found end of row"
        );
        let e = parse_mrclam(
            &source([BARCODES, "# only\r\n", ODOMETRY, MEASUREMENTS, GROUND_TRUTH]),
            1,
            "t",
        )
        .unwrap_err();
        assert!(matches!(e.kind(), ErrorKind::Empty { .. }), "{e}");
        assert_eq!(e.file(), Some("Landmark_Groundtruth.dat"));
        let dup = "1 5\n2 5\n";
        let e = parse_mrclam(
            &source([dup, LANDMARKS, ODOMETRY, MEASUREMENTS, GROUND_TRUTH]),
            1,
            "t",
        )
        .unwrap_err();
        assert_eq!((e.line(), e.column()), (Some(2), Some(2)));
        let neg = "1248446189.249 63 -1.0 0.0\n";
        let e = parse_mrclam(
            &source([BARCODES, LANDMARKS, ODOMETRY, neg, GROUND_TRUTH]),
            1,
            "t",
        )
        .unwrap_err();
        assert!(e.to_string().contains("0 < range"), "{e}");
        let extra = "1248446189.249 63 1.0 0.0 7\n";
        let e = parse_mrclam(
            &source([BARCODES, LANDMARKS, ODOMETRY, extra, GROUND_TRUTH]),
            1,
            "t",
        )
        .unwrap_err();
        assert_eq!(e.column(), Some(5));
    }

    /// Finite but absurd values, a zero range and landmark subjects that cannot be landmarks
    /// are errors at their file, line and column.
    #[test]
    fn values_beyond_the_bounds_and_bad_landmark_subjects_are_errors() {
        let fast = "# h\r\n1248446188.323 \t 0.086 \t -0.398 \r\n1248446188.882 \t 1e308 \t 0 \r\n";
        let e = parse_mrclam(
            &source([BARCODES, LANDMARKS, fast, MEASUREMENTS, GROUND_TRUTH]),
            1,
            "t",
        )
        .unwrap_err();
        assert_eq!(
            e.to_string(),
            "Robot1_Odometry.dat:3:2: expected forward velocity v within |v| ≤ 100 m/s \
             (MAX_SPEED), found 1e308"
        );
        for range in ["0", "0.000", "1e308"] {
            let m =
                format!("# h\r\n1248446189.249 63 1.0 0.0\r\n1248446189.479 63 {range} 0.0\r\n");
            let e = parse_mrclam(
                &source([BARCODES, LANDMARKS, ODOMETRY, &m, GROUND_TRUTH]),
                1,
                "t",
            )
            .unwrap_err();
            assert_eq!(
                (e.file(), e.line(), e.column()),
                (Some("Robot1_Measurement.dat"), Some(3), Some(3))
            );
            assert!(
                e.to_string().contains("0 < range ≤ 1e7 m (MAX_RANGE)"),
                "{e}"
            );
        }
        let gt = "1248446182.116 1e300 4.2 0.0\n";
        let e = parse_mrclam(
            &source([BARCODES, LANDMARKS, ODOMETRY, MEASUREMENTS, gt]),
            1,
            "t",
        )
        .unwrap_err();
        assert!(e.to_string().contains("MAX_ABS_COORDINATE"), "{e}");
        // Subject 2 is a robot: its sightings must not become landmark detections.
        let robot = format!("{LANDMARKS}  2 \t 1.0 \t 2.0 \t 0.0001 \t 0.0001 \r\n");
        let e = parse_mrclam(
            &source([BARCODES, &robot, ODOMETRY, MEASUREMENTS, GROUND_TRUTH]),
            1,
            "t",
        )
        .unwrap_err();
        assert_eq!(
            e.to_string(),
            "Landmark_Groundtruth.dat:4:1: expected a landmark subject id, not a robot's \
             (1..=5), found 2"
        );
        // Subject 77 has no barcode: it could never be seen.
        let orphan = format!("{LANDMARKS}  77 \t 1.0 \t 2.0 \t 0.0001 \t 0.0001 \r\n");
        let e = parse_mrclam(
            &source([BARCODES, &orphan, ODOMETRY, MEASUREMENTS, GROUND_TRUTH]),
            1,
            "t",
        )
        .unwrap_err();
        assert_eq!(
            e.to_string(),
            "Landmark_Groundtruth.dat:4:1: expected a landmark subject listed in the barcode \
             table, found 77"
        );
    }

    #[test]
    fn ground_truth_is_optional() {
        let mut src = source([BARCODES, LANDMARKS, ODOMETRY, MEASUREMENTS, GROUND_TRUTH]);
        src.ground_truth = None;
        let (d, r) = parse_mrclam(&src, 1, "t").unwrap();
        assert!(d.ground_truth.is_none());
        assert_eq!(r.files.len(), 4);
        // t0 is now the first odometry stamp.
        assert_eq!(d.t0, 1248446188.323);
        let Controls::Velocity(c) = &d.controls else {
            panic!()
        };
        assert_eq!(c[0].t, 0.0);
    }
}
