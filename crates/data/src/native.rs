//! The native dataset format: CSV files in a folder plus a small TOML manifest.
//!
//! # Layout
//! ```text
//! DIR/manifest.toml      format, version, name, t0, control kind, whether ground truth exists
//! DIR/landmarks.csv      id,x,y,signature
//! DIR/controls.csv       t,v,omega           (controls = "velocity")
//!                        t,x,y,theta         (controls = "odometry")
//! DIR/measurements.csv   t,landmark_id,range,bearing,signature
//! DIR/ground_truth.csv   t,x,y,theta         (only if ground_truth = true)
//! ```
//! The manifest:
//! ```toml
//! format = "mcl-dataset"
//! version = 1
//! name = "MRCLAM_Dataset7 robot 1"
//! t0 = 1248446182.116          # absolute time of t = 0 (s)
//! controls = "velocity"        # or "odometry"
//! ground_truth = true
//! ```
//! # Rules
//! * Every CSV file starts with exactly the header shown; fields are separated by commas, surrounding
//!   blanks are ignored. Times are seconds relative to `t0`.
//! * Numbers are written with Rust's shortest round-trip formatting (`{:?}` of `f64`), so reading
//!   what was written gives back the same bits: the round trip is exact.
//! * An optional field (`signature`) is empty when absent. An empty `landmark_id` with a range
//!   is a detection of unknown correspondence (e.g. a simulated false detection).
//! * Rows of `measurements.csv` with the same `t` (consecutive) form one frame, in row order. A
//!   frame with no detections is one row with only `t` filled: `12.5,,,,`.
//! * Times strictly increase in `controls.csv` and `ground_truth.csv`, and from frame to frame.
//! * Every number is within its documented bound (`mcl_data::MAX_*`): times, x and y, headings
//!   and bearings, velocities, and ranges, which must be > 0 (as in the MRCLAM reader).
//! * This is our own format, so every anomaly is an error (see the crate documentation).
//!
//! # Writing
//! [`write_native`] validates the dataset, writes each file to a temporary name in `DIR` and
//! renames it into place, the manifest last: a reader never sees a half-written file, and a
//! manifest only once the data files it describes are complete.

use crate::dataset::{
    Controls, Dataset, Detection, Landmark, MeasurementFrame, Quantity, TimedPose, VelocityCommand,
};
use crate::error::{Error, ErrorKind, excerpt};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Name of the manifest file.
pub const MANIFEST: &str = "manifest.toml";
/// Name of the landmark file.
pub const LANDMARKS: &str = "landmarks.csv";
/// Name of the control file.
pub const CONTROLS: &str = "controls.csv";
/// Name of the measurement file.
pub const MEASUREMENTS: &str = "measurements.csv";
/// Name of the ground-truth file.
pub const GROUND_TRUTH: &str = "ground_truth.csv";

/// The `format` value of the manifest.
pub const FORMAT: &str = "mcl-dataset";
/// The `version` this crate reads and writes.
pub const VERSION: u32 = 1;

const H_LANDMARKS: [&str; 4] = ["id", "x", "y", "signature"];
const H_VELOCITY: [&str; 3] = ["t", "v", "omega"];
const H_POSES: [&str; 4] = ["t", "x", "y", "theta"];
const H_MEASUREMENTS: [&str; 5] = ["t", "landmark_id", "range", "bearing", "signature"];

#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Manifest {
    format: String,
    version: u32,
    name: String,
    t0: f64,
    controls: String,
    ground_truth: bool,
}

/// The files of a native dataset, held in memory (what [`read_native`] loads).
#[derive(Clone, Copy, Debug)]
pub struct NativeFiles<'a> {
    /// `manifest.toml`.
    pub manifest: &'a [u8],
    /// `landmarks.csv`.
    pub landmarks: &'a [u8],
    /// `controls.csv`.
    pub controls: &'a [u8],
    /// `measurements.csv`.
    pub measurements: &'a [u8],
    /// `ground_truth.csv`, if and only if the manifest says there is one (`ground_truth =
    /// true`); bytes given against a manifest that says `false` are an error, not ignored.
    pub ground_truth: Option<&'a [u8]>,
}

/// Formats `v` so that parsing it gives back the same bits (shortest round trip).
fn num(v: f64) -> String {
    format!("{v:?}")
}

fn opt(v: Option<f64>) -> String {
    v.map(num).unwrap_or_default()
}

fn csv_bytes<const N: usize>(
    header: [&str; N],
    rows: impl Iterator<Item = [String; N]>,
) -> Result<Vec<u8>, Error> {
    let mut w = csv::WriterBuilder::new()
        .terminator(csv::Terminator::Any(b'\n'))
        .from_writer(Vec::new());
    let fail = |e: csv::Error| {
        Error::new(ErrorKind::Io {
            message: e.to_string(),
        })
    };
    w.write_record(header).map_err(fail)?;
    for r in rows {
        w.write_record(&r).map_err(fail)?;
    }
    w.into_inner().map_err(|e| {
        Error::new(ErrorKind::Io {
            message: e.to_string(),
        })
    })
}

/// The files of `dataset` as bytes: `(file name, contents)`, the manifest last.
///
/// # Errors
/// The dataset fails [`Dataset::validate`].
pub fn to_native_files(dataset: &Dataset) -> Result<Vec<(&'static str, Vec<u8>)>, Error> {
    dataset.validate()?;
    let mut files = Vec::new();
    files.push((
        LANDMARKS,
        csv_bytes(
            H_LANDMARKS,
            dataset
                .landmarks
                .iter()
                .map(|l| [l.id.to_string(), num(l.x), num(l.y), opt(l.signature)]),
        )?,
    ));
    let controls = match &dataset.controls {
        Controls::Velocity(c) => csv_bytes(
            H_VELOCITY,
            c.iter().map(|r| [num(r.t), num(r.v), num(r.omega)]),
        )?,
        Controls::Odometry(c) => csv_bytes(H_POSES, c.iter().map(pose_row))?,
    };
    files.push((CONTROLS, controls));
    let rows = dataset.frames.iter().flat_map(|f| {
        let t = num(f.t);
        let empty = f.detections.is_empty().then(|| {
            [
                t.clone(),
                String::new(),
                String::new(),
                String::new(),
                String::new(),
            ]
        });
        f.detections
            .iter()
            .map(move |d| {
                [
                    num(f.t),
                    d.landmark_id.map(|id| id.to_string()).unwrap_or_default(),
                    num(d.range),
                    num(d.bearing),
                    opt(d.signature),
                ]
            })
            .chain(empty)
    });
    files.push((MEASUREMENTS, csv_bytes(H_MEASUREMENTS, rows)?));
    if let Some(gt) = &dataset.ground_truth {
        files.push((GROUND_TRUTH, csv_bytes(H_POSES, gt.iter().map(pose_row))?));
    }
    let manifest = Manifest {
        format: FORMAT.into(),
        version: VERSION,
        name: dataset.name.clone(),
        t0: dataset.t0,
        controls: dataset.controls.kind_name().into(),
        ground_truth: dataset.ground_truth.is_some(),
    };
    let text = toml::to_string(&manifest).map_err(|e| {
        Error::new(ErrorKind::Manifest {
            message: e.to_string(),
        })
        .with_file(MANIFEST)
    })?;
    files.push((MANIFEST, text.into_bytes()));
    Ok(files)
}

fn pose_row(p: &TimedPose) -> [String; 4] {
    [num(p.t), num(p.x), num(p.y), num(p.theta)]
}

/// Writes `dataset` into the folder `dir` (created if missing) in the native format.
///
/// Each file goes to a temporary name in `dir` first and is renamed into place; the manifest is
/// renamed last. A stale `ground_truth.csv` is removed when the dataset has none.
///
/// # Errors
/// The dataset fails [`Dataset::validate`], or a file cannot be written (the error names it).
pub fn write_native(dataset: &Dataset, dir: &Path) -> Result<(), Error> {
    let files = to_native_files(dataset)?;
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir.display(), &e))?;
    for (name, bytes) in &files {
        write_atomically(&dir.join(name), bytes)?;
    }
    if dataset.ground_truth.is_none() {
        let stale = dir.join(GROUND_TRUTH);
        match std::fs::remove_file(&stale) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => return Err(Error::io(stale.display(), &e)),
        }
    }
    Ok(())
}

/// Writes `bytes` to `path` through a temporary sibling `.NAME.tmp-PID` and a rename.
///
/// # Errors
/// The temporary file cannot be written or renamed (the error names the path).
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), Error> {
    let name = path
        .file_name()
        .map_or_else(|| "out".into(), |n| n.to_string_lossy().into_owned());
    let tmp = path.with_file_name(format!(".{name}.tmp-{}", std::process::id()));
    let result = (|| {
        use std::io::Write;
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    result.map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        Error::io(path.display(), &e)
    })
}

/// Reads the native dataset in the folder `dir`.
///
/// # Errors
/// An [`Error`] naming the file, line and column (see the module documentation for the rules).
pub fn read_native(dir: &Path) -> Result<Dataset, Error> {
    let read = |name: &str| -> Result<Vec<u8>, Error> {
        let path = dir.join(name);
        std::fs::read(&path).map_err(|e| Error::io(path.display(), &e))
    };
    let manifest = read(MANIFEST)?;
    let has_gt = parse_manifest(&manifest)?.ground_truth;
    let landmarks = read(LANDMARKS)?;
    let controls = read(CONTROLS)?;
    let measurements = read(MEASUREMENTS)?;
    let ground_truth = if has_gt {
        Some(read(GROUND_TRUTH)?)
    } else {
        None
    };
    parse_native(&NativeFiles {
        manifest: &manifest,
        landmarks: &landmarks,
        controls: &controls,
        measurements: &measurements,
        ground_truth: ground_truth.as_deref(),
    })
}

fn parse_manifest(bytes: &[u8]) -> Result<Manifest, Error> {
    let text = crate::text::utf8(MANIFEST, bytes)?;
    let m: Manifest = toml::from_str(text).map_err(|e| {
        let mut err = Error::new(ErrorKind::Manifest {
            message: e.message().to_owned(),
        })
        .with_file(MANIFEST);
        if let Some(span) = e.span() {
            let before = &text.as_bytes()[..span.start.min(text.len())];
            let line = before.iter().filter(|&&b| b == b'\n').count() as u64 + 1;
            let col = before.iter().rev().take_while(|&&b| b != b'\n').count() as u64 + 1;
            err = err.with_line(line).with_column(col);
        }
        err
    })?;
    let bad = |expected: &str, found: String| {
        Err(Error::new(ErrorKind::Invalid {
            expected: expected.into(),
            found,
        })
        .with_file(MANIFEST))
    };
    if m.format != FORMAT {
        return bad("format = \"mcl-dataset\"", format!("{:?}", m.format));
    }
    if m.version != VERSION {
        return bad("version = 1", m.version.to_string());
    }
    if m.controls != "velocity" && m.controls != "odometry" {
        return bad(
            "controls = \"velocity\" or \"odometry\"",
            format!("{:?}", m.controls),
        );
    }
    if !m.t0.is_finite() {
        return bad("a finite t0", m.t0.to_string());
    }
    Ok(m)
}

/// A data row of a native CSV file: its line and fields as text.
struct Record {
    line: u64,
    fields: Vec<String>,
}

/// The data rows of `bytes` after checking the header is exactly `header`.
fn records(file: &'static str, bytes: &[u8], header: &[&str]) -> Result<Vec<Record>, Error> {
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .trim(csv::Trim::All)
        .from_reader(bytes);
    let mut out = Vec::new();
    let mut rec = csv::ByteRecord::new();
    let mut first = true;
    loop {
        match rdr.read_byte_record(&mut rec) {
            Ok(false) => break,
            Ok(true) => {}
            Err(e) => {
                let mut err = Error::new(ErrorKind::Io {
                    message: e.to_string(),
                })
                .with_file(file);
                if let Some(p) = e.position() {
                    err = err.with_line(p.line());
                }
                return Err(err);
            }
        }
        let line = rec.position().map_or(0, csv::Position::line);
        let mut fields = Vec::with_capacity(rec.len());
        for (i, f) in rec.iter().enumerate() {
            match std::str::from_utf8(f) {
                Ok(s) => fields.push(s.to_owned()),
                Err(_) => {
                    return Err(Error::new(ErrorKind::NotUtf8)
                        .with_file(file)
                        .with_line(line)
                        .with_column(i as u64 + 1));
                }
            }
        }
        if first {
            first = false;
            if fields.iter().map(String::as_str).ne(header.iter().copied()) {
                return Err(Error::new(ErrorKind::BadHeader {
                    expected: header.join(","),
                    found: excerpt(&fields.join(",")),
                })
                .with_file(file)
                .with_line(line));
            }
            continue;
        }
        // A line holding only blanks reads as one empty field: skip it.
        if fields.len() == 1 && fields[0].is_empty() {
            continue;
        }
        out.push(Record { line, fields });
    }
    if first {
        return Err(Error::new(ErrorKind::Empty {
            expected: "a header line",
        })
        .with_file(file));
    }
    Ok(out)
}

impl Record {
    fn err(&self, file: &'static str, col: usize, kind: ErrorKind) -> Error {
        Error::new(kind)
            .with_file(file)
            .with_line(self.line)
            .with_column(col as u64 + 1)
    }

    fn check_len(&self, file: &'static str, n: usize, names: &[&'static str]) -> Result<(), Error> {
        if self.fields.len() < n {
            let col = self.fields.len();
            return Err(self.err(
                file,
                col,
                ErrorKind::MissingColumn {
                    expected: names[col],
                },
            ));
        }
        if let Some(extra) = self.fields.get(n) {
            return Err(self.err(
                file,
                n,
                ErrorKind::ExtraColumn {
                    found: excerpt(extra),
                },
            ));
        }
        Ok(())
    }

    fn f64(&self, file: &'static str, col: usize, expected: &'static str) -> Result<f64, Error> {
        let s = &self.fields[col];
        match s.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            _ => Err(self.err(
                file,
                col,
                ErrorKind::BadValue {
                    expected,
                    found: excerpt(s),
                },
            )),
        }
    }

    /// Field `col` as a finite `f64` within the documented bound of `q` (named `what` in the
    /// error).
    fn bounded(
        &self,
        file: &'static str,
        col: usize,
        expected: &'static str,
        what: &str,
        q: Quantity,
    ) -> Result<f64, Error> {
        let v = self.f64(file, col, expected)?;
        q.check(what, v).map_err(|expected| {
            self.err(
                file,
                col,
                ErrorKind::Invalid {
                    expected,
                    found: excerpt(&self.fields[col]),
                },
            )
        })?;
        Ok(v)
    }

    fn opt_f64(
        &self,
        file: &'static str,
        col: usize,
        expected: &'static str,
    ) -> Result<Option<f64>, Error> {
        if self.fields[col].is_empty() {
            Ok(None)
        } else {
            self.f64(file, col, expected).map(Some)
        }
    }

    fn u32(&self, file: &'static str, col: usize, expected: &'static str) -> Result<u32, Error> {
        let s = &self.fields[col];
        s.parse::<u32>().map_err(|_| {
            self.err(
                file,
                col,
                ErrorKind::BadValue {
                    expected,
                    found: excerpt(s),
                },
            )
        })
    }
}

/// Checks `t` follows `prev` (strictly if `strict`), with an error at column 1 otherwise.
fn in_order(
    file: &'static str,
    stream: &'static str,
    r: &Record,
    prev: Option<f64>,
    t: f64,
    strict: bool,
) -> Result<(), Error> {
    if let Some(p) = prev
        && (t < p || (strict && t == p))
    {
        return Err(r.err(
            file,
            0,
            ErrorKind::NonMonotonic {
                stream,
                previous: num(p),
                found: excerpt(&r.fields[0]),
            },
        ));
    }
    Ok(())
}

fn poses(file: &'static str, bytes: &[u8], stream: &'static str) -> Result<Vec<TimedPose>, Error> {
    let recs = records(file, bytes, &H_POSES)?;
    let mut out: Vec<TimedPose> = Vec::with_capacity(recs.len());
    for r in &recs {
        r.check_len(file, 4, &H_POSES)?;
        let t = r.bounded(file, 0, "t [s] as a finite number", "t", Quantity::Time)?;
        in_order(file, stream, r, out.last().map(|p| p.t), t, true)?;
        out.push(TimedPose {
            t,
            x: r.bounded(
                file,
                1,
                "x [m] as a finite number",
                "x",
                Quantity::Coordinate,
            )?,
            y: r.bounded(
                file,
                2,
                "y [m] as a finite number",
                "y",
                Quantity::Coordinate,
            )?,
            theta: r.bounded(
                file,
                3,
                "theta [rad] as a finite number",
                "theta",
                Quantity::Angle,
            )?,
        });
    }
    Ok(out)
}

/// Parses a native dataset held in memory.
///
/// # Errors
/// As [`read_native`], without the I/O errors; also [`ErrorKind::Invalid`] naming
/// `ground_truth.csv` when [`NativeFiles::ground_truth`] is given but the manifest says
/// `ground_truth = false`.
pub fn parse_native(files: &NativeFiles<'_>) -> Result<Dataset, Error> {
    let m = parse_manifest(files.manifest)?;

    let recs = records(LANDMARKS, files.landmarks, &H_LANDMARKS)?;
    let mut landmarks: Vec<Landmark> = Vec::with_capacity(recs.len());
    let mut ids = std::collections::BTreeSet::new();
    for r in &recs {
        r.check_len(LANDMARKS, 4, &H_LANDMARKS)?;
        let id = r.u32(LANDMARKS, 0, "landmark id as an unsigned integer")?;
        if !ids.insert(id) {
            return Err(r.err(
                LANDMARKS,
                0,
                ErrorKind::DuplicateId {
                    table: "landmark table",
                    id: id.to_string(),
                },
            ));
        }
        landmarks.push(Landmark {
            id,
            x: r.bounded(
                LANDMARKS,
                1,
                "x [m] as a finite number",
                "x",
                Quantity::Coordinate,
            )?,
            y: r.bounded(
                LANDMARKS,
                2,
                "y [m] as a finite number",
                "y",
                Quantity::Coordinate,
            )?,
            signature: r.opt_f64(LANDMARKS, 3, "signature as a finite number or empty")?,
        });
    }

    let controls = if m.controls == "velocity" {
        let recs = records(CONTROLS, files.controls, &H_VELOCITY)?;
        let mut out: Vec<VelocityCommand> = Vec::with_capacity(recs.len());
        for r in &recs {
            r.check_len(CONTROLS, 3, &H_VELOCITY)?;
            let t = r.bounded(CONTROLS, 0, "t [s] as a finite number", "t", Quantity::Time)?;
            in_order(CONTROLS, "control", r, out.last().map(|c| c.t), t, true)?;
            out.push(VelocityCommand {
                t,
                v: r.bounded(
                    CONTROLS,
                    1,
                    "v [m/s] as a finite number",
                    "v",
                    Quantity::Speed,
                )?,
                omega: r.bounded(
                    CONTROLS,
                    2,
                    "omega [rad/s] as a finite number",
                    "omega",
                    Quantity::TurnRate,
                )?,
            });
        }
        Controls::Velocity(out)
    } else {
        Controls::Odometry(poses(CONTROLS, files.controls, "control")?)
    };

    let recs = records(MEASUREMENTS, files.measurements, &H_MEASUREMENTS)?;
    let mut frames: Vec<MeasurementFrame> = Vec::new();
    // Whether the last frame was declared empty by an empty-frame row.
    let mut last_declared_empty = false;
    for r in &recs {
        r.check_len(MEASUREMENTS, 5, &H_MEASUREMENTS)?;
        let t = r.bounded(
            MEASUREMENTS,
            0,
            "t [s] as a finite number",
            "t",
            Quantity::Time,
        )?;
        let prev = frames.last().map(|f| f.t);
        in_order(MEASUREMENTS, "measurement", r, prev, t, false)?;
        let same = prev == Some(t);
        let empty_row = r.fields[1..].iter().all(String::is_empty);
        if same && (empty_row || last_declared_empty) {
            return Err(r.err(
                MEASUREMENTS,
                1,
                ErrorKind::Invalid {
                    expected: "an empty-frame row (only t filled) to be the only row of its time"
                        .into(),
                    found: format!("another row at t = {}", excerpt(&r.fields[0])),
                },
            ));
        }
        if !same {
            frames.push(MeasurementFrame {
                t,
                detections: Vec::new(),
            });
        }
        last_declared_empty = empty_row;
        if empty_row {
            continue;
        }
        let landmark_id = if r.fields[1].is_empty() {
            None
        } else {
            let id = r.u32(
                MEASUREMENTS,
                1,
                "landmark_id as an unsigned integer or empty",
            )?;
            if !ids.contains(&id) {
                return Err(r.err(
                    MEASUREMENTS,
                    1,
                    ErrorKind::UnknownId {
                        expected: "a landmark id listed in landmarks.csv",
                        id: id.to_string(),
                    },
                ));
            }
            Some(id)
        };
        if r.fields[2].is_empty() {
            return Err(r.err(
                MEASUREMENTS,
                2,
                ErrorKind::MissingColumn {
                    expected: "range [m] (only an empty-frame row leaves it empty)",
                },
            ));
        }
        let range = r.bounded(
            MEASUREMENTS,
            2,
            "range [m] as a finite number",
            "range",
            Quantity::Range,
        )?;
        let bearing = r.bounded(
            MEASUREMENTS,
            3,
            "bearing [rad] as a finite number",
            "bearing",
            Quantity::Angle,
        )?;
        let signature = r.opt_f64(MEASUREMENTS, 4, "signature as a finite number or empty")?;
        if let Some(f) = frames.last_mut() {
            f.detections.push(Detection {
                landmark_id,
                range,
                bearing,
                signature,
            });
        }
    }

    let ground_truth = match (m.ground_truth, files.ground_truth) {
        (true, Some(b)) => Some(poses(GROUND_TRUTH, b, "ground-truth")?),
        (true, None) => {
            return Err(Error::new(ErrorKind::Io {
                message: "manifest says ground_truth = true but the file is missing".into(),
            })
            .with_file(GROUND_TRUTH));
        }
        (false, None) => None,
        (false, Some(_)) => {
            return Err(Error::new(ErrorKind::Invalid {
                expected: "no ground-truth file, as the manifest says ground_truth = false".into(),
                found: "a ground-truth file (it would be ignored)".into(),
            })
            .with_file(GROUND_TRUTH));
        }
    };
    let dataset = Dataset {
        name: m.name,
        t0: m.t0,
        landmarks,
        controls,
        frames,
        ground_truth,
    };
    dataset.validate()?;
    Ok(dataset)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dataset::tests::tiny;

    fn files_of(d: &Dataset) -> Vec<(&'static str, Vec<u8>)> {
        to_native_files(d).unwrap()
    }

    fn get<'a>(files: &'a [(&'static str, Vec<u8>)], name: &str) -> Option<&'a [u8]> {
        files.iter().find(|f| f.0 == name).map(|f| f.1.as_slice())
    }

    fn parse_files(files: &[(&'static str, Vec<u8>)]) -> Result<Dataset, Error> {
        parse_native(&NativeFiles {
            manifest: get(files, MANIFEST).unwrap(),
            landmarks: get(files, LANDMARKS).unwrap(),
            controls: get(files, CONTROLS).unwrap(),
            measurements: get(files, MEASUREMENTS).unwrap(),
            ground_truth: get(files, GROUND_TRUTH),
        })
    }

    #[test]
    fn written_text_is_as_documented() {
        let files = files_of(&tiny());
        let text = |n| String::from_utf8(get(&files, n).unwrap().to_vec()).unwrap();
        assert_eq!(
            text(MEASUREMENTS),
            "t,landmark_id,range,bearing,signature\n0.1,6,1.682,0.032,\n0.1,,1e-300,-0.0,1e-300\n0.2,,,,\n"
        );
        assert_eq!(
            text(LANDMARKS),
            "id,x,y,signature\n6,0.5884266,-4.28209684,\n7,1.0,2.0,0.25\n"
        );
        let m = text(MANIFEST);
        assert!(m.contains("t0 = 1248446182.116"), "{m}");
        assert!(m.contains("controls = \"velocity\""), "{m}");
        assert_eq!(files.last().unwrap().0, MANIFEST);
    }

    #[test]
    fn round_trip_is_exact_including_signed_zero() {
        let d = tiny();
        let back = parse_files(&files_of(&d)).unwrap();
        assert_eq!(back, d);
        // PartialEq treats -0.0 == 0.0: check the bits too.
        assert!(back.frames[0].detections[1].bearing.is_sign_negative());
        let mut d2 = d.clone();
        d2.controls = Controls::Odometry(vec![TimedPose {
            t: 0.0,
            x: 0.1 + 0.2,
            y: -1e-17,
            theta: 7.0,
        }]);
        d2.ground_truth = None;
        assert_eq!(parse_files(&files_of(&d2)).unwrap(), d2);
    }

    #[test]
    fn reader_errors_name_file_line_column() {
        let mut files = files_of(&tiny());
        let set = |files: &mut Vec<(&'static str, Vec<u8>)>, name: &str, text: &str| {
            files.iter_mut().find(|f| f.0 == name).unwrap().1 = text.as_bytes().to_vec();
        };
        set(
            &mut files,
            MEASUREMENTS,
            "t,landmark_id,range,bearing,signature\n0.1,6,1.0,0.0,\n0.05,6,1.0,0.0,\n",
        );
        let e = parse_files(&files).unwrap_err();
        assert_eq!(
            e.to_string(),
            "measurements.csv:3:1: expected measurement time stamps in increasing order, found 0.05 after 0.1"
        );
        set(
            &mut files,
            MEASUREMENTS,
            "t,landmark_id,range,bearing,signature\n0.1,8,1.0,0.0,\n",
        );
        let e = parse_files(&files).unwrap_err();
        assert_eq!(
            e.to_string(),
            "measurements.csv:2:2: expected a landmark id listed in landmarks.csv, found 8"
        );
        set(
            &mut files,
            MEASUREMENTS,
            "t,landmark_id,range,bearing,signature\n0.1,6,NaN,0.0,\n",
        );
        assert_eq!(parse_files(&files).unwrap_err().column(), Some(3));
        set(
            &mut files,
            MEASUREMENTS,
            "t,landmark_id,range,bearing,signature\n0.1,6,1.0\n",
        );
        let e = parse_files(&files).unwrap_err();
        assert!(
            e.to_string()
                .contains(":2:4: expected bearing, found end of row"),
            "{e}"
        );
        set(
            &mut files,
            MEASUREMENTS,
            "t,landmark_id,range,bearing,signature\n0.1,,,,\n0.1,6,1.0,0.0,\n",
        );
        assert!(
            parse_files(&files)
                .unwrap_err()
                .to_string()
                .contains("only row of its time")
        );
        set(&mut files, MEASUREMENTS, "");
        assert!(matches!(
            parse_files(&files).unwrap_err().kind(),
            ErrorKind::Empty { .. }
        ));
        set(&mut files, MEASUREMENTS, "t,id\n");
        assert!(matches!(
            parse_files(&files).unwrap_err().kind(),
            ErrorKind::BadHeader { .. }
        ));
        set(
            &mut files,
            MEASUREMENTS,
            "t,landmark_id,range,bearing,signature\n",
        );
        // A header and no rows is a valid (empty) stream.
        assert!(parse_files(&files).unwrap().frames.is_empty());
        set(&mut files, CONTROLS, "t,v,omega\n1,0,0\n1,0,0\n");
        assert!(matches!(
            parse_files(&files).unwrap_err().kind(),
            ErrorKind::NonMonotonic { .. }
        ));
        set(
            &mut files,
            MANIFEST,
            "format = \"mcl-dataset\"\nversion = 2\n",
        );
        let e = parse_files(&files).unwrap_err();
        assert_eq!(e.file(), Some(MANIFEST));
        set(
            &mut files,
            MANIFEST,
            "format = \"mcl-dataset\"\nversion = 2\nname=\"\"\nt0=0.0\ncontrols=\"velocity\"\nground_truth=false\n",
        );
        assert!(
            parse_files(&files)
                .unwrap_err()
                .to_string()
                .contains("version = 1")
        );
    }

    /// Finite but absurd values are errors at their file, line and column, naming the bound; a
    /// range must be > 0 (as in the MRCLAM reader).
    #[test]
    fn values_beyond_the_bounds_name_file_line_column() {
        let mut files = files_of(&tiny());
        let set = |files: &mut Vec<(&'static str, Vec<u8>)>, name: &str, text: &str| {
            files.iter_mut().find(|f| f.0 == name).unwrap().1 = text.as_bytes().to_vec();
        };
        for (range, col) in [("-0.99", 3), ("0", 3), ("0.0", 3), ("1e308", 3)] {
            set(
                &mut files,
                MEASUREMENTS,
                &format!(
                    "t,landmark_id,range,bearing,signature\n0.1,6,1.0,0.0,\n0.2,6,{range},0.0,\n"
                ),
            );
            let e = parse_files(&files).unwrap_err();
            assert_eq!((e.line(), e.column()), (Some(3), Some(col)), "{e}");
            assert!(e.to_string().contains("0 < range ≤ 1e7 m"), "{e}");
            assert!(e.to_string().starts_with("measurements.csv:3:3:"), "{e}");
        }
        set(
            &mut files,
            MEASUREMENTS,
            "t,landmark_id,range,bearing,signature\n",
        );
        set(&mut files, CONTROLS, "t,v,omega\n0,0.1,0\n0.1,1e308,0\n");
        let e = parse_files(&files).unwrap_err();
        assert_eq!(
            e.to_string(),
            "controls.csv:3:2: expected v within |v| ≤ 100 m/s (MAX_SPEED), found 1e308"
        );
        set(&mut files, CONTROLS, "t,v,omega\n0,0.1,-1e5\n");
        assert!(
            parse_files(&files)
                .unwrap_err()
                .to_string()
                .contains("MAX_TURN_RATE")
        );
        set(&mut files, CONTROLS, "t,v,omega\n1e300,0.1,0\n");
        assert!(
            parse_files(&files)
                .unwrap_err()
                .to_string()
                .contains("MAX_ABS_TIME")
        );
        // Unix time stamps (t0 = 0) are within the bound.
        set(
            &mut files,
            CONTROLS,
            "t,v,omega\n1700000000,0.1,0\n1700000000.5,0.1,0\n",
        );
        let ok = parse_files(&files);
        assert!(ok.is_ok(), "{:?}", ok.err());
        set(&mut files, CONTROLS, "t,v,omega\n0,0.1,0\n");
        set(&mut files, GROUND_TRUTH, "t,x,y,theta\n0.0,1e308,-6,0\n");
        let e = parse_files(&files).unwrap_err();
        assert_eq!(
            (e.file(), e.line(), e.column()),
            (Some(GROUND_TRUTH), Some(2), Some(2))
        );
        assert!(e.to_string().contains("MAX_ABS_COORDINATE"), "{e}");
        set(&mut files, GROUND_TRUTH, "t,x,y,theta\n0.0,1,-6,-1e9\n");
        assert!(
            parse_files(&files)
                .unwrap_err()
                .to_string()
                .contains("MAX_ABS_ANGLE")
        );
        set(&mut files, GROUND_TRUTH, "t,x,y,theta\n0.0,1,-6,0\n");
        set(&mut files, LANDMARKS, "id,x,y,signature\n6,0,-2e6,\n");
        let e = parse_files(&files).unwrap_err();
        assert_eq!(
            (e.file(), e.line(), e.column()),
            (Some(LANDMARKS), Some(2), Some(3))
        );
    }

    #[test]
    fn write_then_read_folder() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("ds");
        let d = tiny();
        write_native(&d, &out).unwrap();
        assert_eq!(read_native(&out).unwrap(), d);
        // Rewriting without ground truth removes the stale file and leaves no temporary.
        let mut d2 = d.clone();
        d2.ground_truth = None;
        write_native(&d2, &out).unwrap();
        assert!(!out.join(GROUND_TRUTH).exists());
        let names: Vec<String> = std::fs::read_dir(&out)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        assert!(names.iter().all(|n| !n.contains(".tmp")), "{names:?}");
        assert_eq!(read_native(&out).unwrap(), d2);
        // An invalid dataset writes nothing.
        let mut bad = d.clone();
        bad.t0 = f64::NAN;
        let out2 = dir.path().join("bad");
        assert!(write_native(&bad, &out2).is_err());
        assert!(!out2.exists());
        // A target that cannot be a folder: the error names it, nothing is left behind.
        let file = dir.path().join("plain-file");
        std::fs::write(&file, b"x").unwrap();
        let e = write_native(&d, &file).unwrap_err();
        assert!(matches!(e.kind(), ErrorKind::Io { .. }), "{e}");
        assert!(e.file().unwrap().contains("plain-file"), "{e}");
        assert_eq!(std::fs::read(&file).unwrap(), b"x");
    }
}
