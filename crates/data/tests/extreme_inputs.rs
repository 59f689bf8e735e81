//! Extreme but type-valid inputs to the data crate's library entry points (the third
//! adversarial pass): readers fed from memory, the ground-truth track and the command
//! integrator built programmatically.

use mcl_data::{
    CommandIntegrator, Controls, Dataset, ErrorKind, GroundTruthTrack, MeasurementFrame,
    MrclamFlavor, MrclamSource, NativeFiles, SourceFile, TimedPose, VelocityCommand, native,
    parse_mrclam, parse_native,
};
use mcl_geometry::Pose2;

const BARCODES: &str = "1 5\n6 63\n7 81\n";
const LANDMARKS: &str = "6 0.5 -4.2 0.0001 0.0001\n7 1.5 2.5 0.0001 0.0001\n";
const ODOMETRY: &str =
    "1248446188.323 0.086 -0.398\n1248446188.882 0.086 -0.398\n1248446189.903 0.085 -0.395\n";
const MEASUREMENTS: &str = "1248446189.249 63 1.682 0.032\n1248446189.708 81 1.613 0.045\n";
const GROUND_TRUTH: &str = "1248446182.116 2.2 4.2 -1.7\n1248446190.132 2.2 4.2 3.1\n";

fn parse(
    files: &[String; 5],
    csv: bool,
) -> Result<(Dataset, mcl_data::MrclamReport), mcl_data::Error> {
    let ext = if csv { "csv" } else { "dat" };
    let names = [
        format!("Barcodes.{ext}"),
        format!("Landmark_Groundtruth.{ext}"),
        format!("Robot1_Odometry.{ext}"),
        format!("Robot1_Measurement.{ext}"),
        format!("Robot1_Groundtruth.{ext}"),
    ];
    let f = |i: usize| SourceFile {
        name: &names[i],
        bytes: files[i].as_bytes(),
        flavor: MrclamFlavor::from_name(&names[i]),
    };
    parse_mrclam(
        &MrclamSource {
            barcodes: f(0),
            landmarks: f(1),
            odometry: f(2),
            measurements: f(3),
            ground_truth: Some(f(4)),
        },
        1,
        "probe",
    )
}

fn base(csv: bool) -> [String; 5] {
    [BARCODES, LANDMARKS, ODOMETRY, MEASUREMENTS, GROUND_TRUTH].map(|t| {
        if csv {
            t.lines()
                .map(|l| l.split_whitespace().collect::<Vec<_>>().join(",") + "\n")
                .collect()
        } else {
            t.to_string()
        }
    })
}

/// Catches: in the MRCLAM CSV layout, a first line whose first field was not a number was taken
/// for a header and dropped, so a file starting with a UTF-8 byte-order mark (as Windows tools
/// write) or with a damaged first time stamp silently lost its first data row; in the `.dat`
/// layout the byte-order mark made the first row an error ("found \u{feff}1").
#[test]
fn mrclam_byte_order_mark_and_damaged_first_rows_are_not_headers() {
    let (want, _) = parse(&base(false), false).unwrap();
    for csv in [false, true] {
        for i in 0..5 {
            let mut files = base(csv);
            files[i] = format!("\u{feff}{}", files[i]);
            let (d, r) = parse(&files, csv).unwrap_or_else(|e| panic!("csv {csv}, file {i}: {e}"));
            assert_eq!(d, want, "csv {csv}, file {i}");
            assert!(
                r.files.iter().all(|f| f.header.is_none()),
                "csv {csv}, file {i}"
            );
        }
    }
    // A damaged first row is an error at its line and column, not a skipped header.
    for (bad, col) in [("1248446188.32x", 1), ("", 1)] {
        let mut files = base(true);
        files[2] = files[2].replacen("1248446188.323", bad, 1);
        let e = parse(&files, true).unwrap_err();
        assert_eq!(
            (e.file(), e.line(), e.column()),
            (Some("Robot1_Odometry.csv"), Some(1), Some(col)),
            "{e}"
        );
    }
    // A real header (with a byte-order mark, too) is still skipped and reported.
    let mut files = base(true);
    files[2] = format!("\u{feff}time,v,w\n{}", files[2]);
    let (d, r) = parse(&files, true).unwrap();
    assert_eq!(d, want);
    assert_eq!(r.files[2].header.as_deref(), Some("time,v,w"));
}

/// [`tiny`] driven by one straight command of speed `v` from t = 0, and one empty frame at `t`.
fn driven(v: f64, t: f64) -> Dataset {
    let mut d = tiny();
    d.controls = Controls::Velocity(vec![VelocityCommand {
        t: 0.0,
        v,
        omega: 0.0,
    }]);
    d.frames = vec![MeasurementFrame {
        t,
        detections: vec![],
    }];
    d
}

fn tiny() -> Dataset {
    Dataset {
        name: "x".into(),
        t0: 0.0,
        landmarks: vec![],
        controls: Controls::Velocity(vec![
            VelocityCommand {
                t: 0.0,
                v: 0.1,
                omega: 0.0,
            },
            VelocityCommand {
                t: 1.0,
                v: 0.1,
                omega: 0.2,
            },
        ]),
        frames: vec![MeasurementFrame {
            t: 0.5,
            detections: vec![],
        }],
        ground_truth: Some(vec![TimedPose {
            t: 0.0,
            x: 0.0,
            y: 0.0,
            theta: 0.0,
        }]),
    }
}

/// Catches: `parse_native` given ground-truth bytes while the manifest says
/// `ground_truth = false` returned the dataset without them, silently.
#[test]
fn native_ground_truth_against_the_manifest_is_an_error() {
    let mut d = tiny();
    let with_gt = native::to_native_files(&d).unwrap();
    d.ground_truth = None;
    let without = native::to_native_files(&d).unwrap();
    let get =
        |files: &[(&str, Vec<u8>)], n: &str| files.iter().find(|f| f.0 == n).map(|f| f.1.clone());
    let nf = |gt: Option<&[u8]>| {
        parse_native(&NativeFiles {
            manifest: &get(&without, native::MANIFEST).unwrap(),
            landmarks: &get(&without, native::LANDMARKS).unwrap(),
            controls: &get(&without, native::CONTROLS).unwrap(),
            measurements: &get(&without, native::MEASUREMENTS).unwrap(),
            ground_truth: gt,
        })
    };
    assert_eq!(nf(None).unwrap(), d);
    let gt = get(&with_gt, native::GROUND_TRUTH).unwrap();
    let e = nf(Some(&gt)).unwrap_err();
    assert_eq!(e.file(), Some(native::GROUND_TRUTH), "{e}");
    assert!(matches!(e.kind(), ErrorKind::Invalid { .. }), "{e}");
    assert!(e.to_string().contains("ground_truth = false"), "{e}");
}

/// Catches: `GroundTruthTrack::new` accepted finite values beyond the dataset bounds, and
/// `at` then returned infinite poses (x from 1e308 to −1e308: the difference overflows) or an
/// infinite interval (times ±1e308).
#[test]
fn ground_truth_track_refuses_values_beyond_the_bounds() {
    let p = |t: f64, x: f64, theta: f64| TimedPose {
        t,
        x,
        y: 0.0,
        theta,
    };
    for (samples, what) in [
        ([p(0.0, 1e308, 0.0), p(1.0, -1e308, 0.0)], "x"),
        ([p(-1e308, 0.0, 0.0), p(1e308, 1.0, 0.0)], "t"),
        ([p(0.0, 0.0, 1e300), p(1.0, 0.0, -1e300)], "theta"),
    ] {
        let e = GroundTruthTrack::new(&samples, 1.0).unwrap_err();
        assert!(e.to_string().contains(&format!("{what} within")), "{e}");
        assert_eq!(e.file(), Some("ground_truth"));
    }
    // At the bounds: finite everywhere.
    let track = GroundTruthTrack::new(&[p(-1e11, 1e6, 1e6), p(1e11, -1e6, -1e6)], 1.0).unwrap();
    let at = track.at(0.0).unwrap();
    assert!(at.pose.is_finite() && at.interval.is_finite(), "{at:?}");
}

/// Catches: the command integrator returned NaN and infinite poses as `Ok`: an increment over
/// a span whose length overflows (from −1e308 to 1.5e308 s), a speed of 1e308
/// integrated over 1e300 s, and `Dataset::with_integrated_odometry` returned such poses, or
/// poses beyond `MAX_ABS_COORDINATE` (100 m/s for 1e11 s), in a dataset that fails
/// `validate`.
#[test]
fn integration_never_returns_non_finite_or_out_of_bound_poses() {
    let c = [VelocityCommand {
        t: -1e308,
        v: 1.0,
        omega: 0.0,
    }];
    let integ = CommandIntegrator::new(&c).unwrap();
    let e = integ.increment(-1e308, 1.5e308).unwrap_err();
    assert!(e.to_string().contains("finite"), "{e}");
    // Ordinary spans are unchanged.
    let inc = integ.increment(-1.0, 2.0).unwrap();
    assert!(inc.is_finite());
    let c = [VelocityCommand {
        t: 0.0,
        v: 1e308,
        omega: 0.0,
    }];
    let integ = CommandIntegrator::new(&c).unwrap();
    assert!(integ.increment(0.0, 1e300).is_err());
    assert!(
        integ
            .odometry_poses(&[0.0, 1e300], Pose2::identity())
            .is_err()
    );
    let big = Pose2::new(f64::MAX, 0.0, 0.0).unwrap();
    let c = [VelocityCommand {
        t: 0.0,
        v: 1e290,
        omega: 0.0,
    }];
    let integ = CommandIntegrator::new(&c).unwrap();
    assert!(integ.increment(0.0, 1e10).unwrap().is_finite());
    let e = integ.odometry_poses(&[0.0, 1e10], big).unwrap_err();
    assert!(e.to_string().contains("finite odometry poses"), "{e}");

    assert!(
        driven(1e308, 1e300)
            .with_integrated_odometry(Pose2::identity())
            .is_err()
    );
    let d = driven(100.0, 1e11);
    d.validate().unwrap();
    let e = d.with_integrated_odometry(Pose2::identity()).unwrap_err();
    assert!(e.to_string().contains("MAX_ABS_COORDINATE"), "{e}");
    let e = tiny()
        .with_integrated_odometry(Pose2::new(1e300, 0.0, 0.0).unwrap())
        .unwrap_err();
    assert!(e.to_string().contains("MAX_ABS_COORDINATE"), "{e}");
    // An ordinary dataset converts, to a valid one.
    tiny()
        .with_integrated_odometry(Pose2::identity())
        .unwrap()
        .validate()
        .unwrap();
}

/// Catches: an MRCLAM time stamp more than `MAX_ABS_TIME` after the earliest one (each stamp
/// is read, up to 2^52 s) was only caught by the final validation, whose error named the
/// stream and record ("controls: … at record 1") but not the file and line.
#[test]
fn mrclam_stamps_too_far_apart_are_errors_at_their_row() {
    for (i, text, line) in [
        (2, "# h\n1248446188.0 0 0\n4000000000000000 0 0\n", 3),
        (
            3,
            "1248446189.249 63 1.682 0.032\n200000000000 63 1.0 0.0\n",
            2,
        ),
        (
            4,
            "1248446182.116 2.2 4.2 -1.7\n300000000000.5 2.2 4.2 3.1\n",
            2,
        ),
    ] {
        let mut files = base(false);
        files[i] = text.to_string();
        let e = parse(&files, false).unwrap_err();
        let names = [
            "",
            "",
            "Robot1_Odometry.dat",
            "Robot1_Measurement.dat",
            "Robot1_Groundtruth.dat",
        ];
        assert_eq!(
            (e.file(), e.line(), e.column()),
            (Some(names[i]), Some(line), Some(1)),
            "{e}"
        );
        assert!(e.to_string().contains("MAX_ABS_TIME"), "{e}");
    }
}
