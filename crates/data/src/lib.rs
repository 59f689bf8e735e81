//! Datasets for `mcl`: the types, readers and writers (MRCLAM, native CSV + TOML), and ground-truth
//! alignment.
//!
//! A [`Dataset`] holds a landmark map, a time-stamped control stream (velocity commands or
//! odometry poses), time-stamped measurement frames (several range-bearing detections each) and,
//! optionally, ground truth. It is plain data: the model crates convert it to their own types.
//!
//! * [`read_native`] / [`write_native`]: the crate's own folder format ([`native`] documents it);
//!   the round trip is exact to the bit.
//! * [`read_mrclam`]: one robot of a UTIAS MRCLAM dataset folder, `.dat` or the CSV re-export,
//!   with a [`MrclamReport`] of what was read and what was skipped, and why.
//! * [`GroundTruthTrack`]: ground truth at any time (θ unwrapped first; long gaps flagged).
//! * [`CommandIntegrator`], [`Dataset::with_integrated_odometry`]: velocity commands integrated
//!   into odometry (exact arcs, commands held over gaps), so the odometry model can run on MRCLAM.
//!
//! # Time
//! Times are seconds relative to [`Dataset::t0`], which keeps the absolute reference (a Unix
//! time for MRCLAM) as `f64`. The MRCLAM reader subtracts the reference from the time stamp's
//! *digits* (whole seconds as integers, then the fractions), so a relative time such as 6.207 s
//! is good to ~1e-15 s, not to the 2.4e-7 s an absolute `f64` Unix time carries.
//!
//! # Bad input: error or counted skip
//! Every reader error is an [`Error`] naming the file, the 1-based line and the 1-based data
//! column, and what was expected. No reader panics on any input (property-tested with arbitrary
//! bytes and with truncated and garbled copies of real-format text).
//!
//! | anomaly | MRCLAM reader | native reader |
//! |---|---|---|
//! | bytes not UTF-8 | error | error |
//! | file missing | error (ground truth: optional, `None`) | error (ground truth only if the manifest says so) |
//! | empty file / no data rows | error | error if not even the header; a header alone is an empty stream |
//! | missing column, extra column | error | error |
//! | a field that is not a number, NaN, ±inf | error | error |
//! | range ≤ 0 or > [`MAX_RANGE`] | error | error |
//! | a finite value beyond its bound (`MAX_*`: time, x/y, angle, speed, turn rate) | error | error |
//! | landmark subject that is a robot (1..=5) or has no barcode | error | — |
//! | time stamp earlier than the previous row | error | error |
//! | equal time stamps, measurements | one frame (the point of it) | one frame |
//! | equal time stamps, odometry / ground truth | **counted skip**: the later row replaces the earlier | error |
//! | barcode not in `Barcodes` | **counted skip** (clutter) | — |
//! | sighting of another robot (subject 1..=5) | **counted skip** | — |
//! | subject neither robot nor map landmark | **counted skip** | — |
//! | detection of a landmark id not in the map | — | error (an empty id is an unknown correspondence) |
//! | duplicate subject, barcode or landmark id | error | error |
//!
//! Why: an MRCLAM file is a recording, and the skips are what the data's README says to expect
//! of recordings (clutter, other robots). A decreasing time stamp or an unreadable number means
//! the file is damaged, and guessing would hide that. The native format is our own output, so
//! any anomaly in it is a bug or damage: all errors.
//!
//! # Example
//! ```
//! use mcl_data::{Controls, Dataset, Detection, Landmark, MeasurementFrame, VelocityCommand};
//! let dataset = Dataset {
//!     name: "example".into(),
//!     t0: 0.0,
//!     landmarks: vec![Landmark { id: 1, x: 2.0, y: 0.0, signature: None }],
//!     controls: Controls::Velocity(vec![VelocityCommand { t: 0.0, v: 0.1, omega: 0.0 }]),
//!     frames: vec![MeasurementFrame {
//!         t: 0.5,
//!         detections: vec![Detection { landmark_id: Some(1), range: 1.95, bearing: 0.0, signature: None }],
//!     }],
//!     ground_truth: None,
//! };
//! let dir = std::env::temp_dir().join(format!("mcl-data-doctest-{}", std::process::id()));
//! mcl_data::write_native(&dataset, &dir)?;
//! assert_eq!(mcl_data::read_native(&dir)?, dataset);
//! # std::fs::remove_dir_all(&dir).ok();
//! # Ok::<(), mcl_data::Error>(())
//! ```

mod dataset;
mod error;
pub mod exact;
mod ground_truth;
mod integrate;
pub mod mrclam;
pub mod native;
mod text;

pub use dataset::{
    Controls, Dataset, Detection, Landmark, MAX_ABS_ANGLE, MAX_ABS_COORDINATE, MAX_ABS_TIME,
    MAX_RANGE, MAX_SPEED, MAX_TURN_RATE, MeasurementFrame, StreamStats, Summary, TimedPose,
    VelocityCommand,
};
pub use error::{Error, ErrorKind};
pub use ground_truth::{GroundTruthAt, GroundTruthTrack};
pub use integrate::{CommandIntegrator, arc_increment};
pub use mrclam::{
    DATA_DIR_ENV, MrclamFlavor, MrclamReport, MrclamSource, SkipReason, SourceFile,
    mrclam_dir_from_env, parse_mrclam, read_mrclam,
};
pub use native::{NativeFiles, parse_native, read_native, write_atomically, write_native};
