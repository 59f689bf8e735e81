//! `mcl data info`: the real binary on fixtures written by the tests.

mod common;

use common::{mcl, scratch};

use mcl::data::{
    Controls, Dataset, Detection, Landmark, MeasurementFrame, TimedPose, VelocityCommand,
};
use std::path::Path;

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

fn dataset() -> Dataset {
    Dataset {
        name: "fixture".into(),
        t0: 100.0,
        landmarks: vec![
            Landmark {
                id: 1,
                x: 0.0,
                y: 0.0,
                signature: None,
            },
            Landmark {
                id: 2,
                x: 3.0,
                y: 1.0,
                signature: None,
            },
        ],
        controls: Controls::Velocity(
            (0..11)
                .map(|i| VelocityCommand {
                    t: i as f64 * 0.1,
                    v: 0.2,
                    omega: 0.0,
                })
                .collect(),
        ),
        frames: vec![
            MeasurementFrame {
                t: 0.5,
                detections: vec![
                    Detection {
                        landmark_id: Some(1),
                        range: 1.0,
                        bearing: 0.1,
                        signature: None,
                    },
                    Detection {
                        landmark_id: Some(2),
                        range: 2.0,
                        bearing: -0.1,
                        signature: None,
                    },
                ],
            },
            MeasurementFrame {
                t: 1.0,
                detections: vec![],
            },
        ],
        ground_truth: Some(vec![
            TimedPose {
                t: 0.0,
                x: 0.0,
                y: 0.0,
                theta: 0.0,
            },
            TimedPose {
                t: 1.0,
                x: 0.2,
                y: 0.0,
                theta: 0.0,
            },
        ]),
    }
}

#[test]
fn info_on_a_native_dataset() {
    let s = scratch("mcl-cli-data-");
    let dir = s.path().join("ds");
    mcl::data::write_native(&dataset(), &dir).unwrap();
    let out = mcl(&["data", "info", dir.to_str().unwrap()]);
    let stdout = text(&out.stdout);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(stdout.contains("dataset: fixture"), "{stdout}");
    assert!(stdout.contains("landmarks: 2"), "{stdout}");
    // 11 commands over 1 s: 10 steps per second.
    assert!(
        stdout.contains(
            "controls (velocity): 11 records, t 0.000 .. 1.000 s (span 1.000 s), mean rate 10.00 Hz"
        ),
        "{stdout}"
    );
    assert!(stdout.contains("measurement frames: 2 frames"), "{stdout}");
    assert!(
        stdout.contains("detections: 2 (1 frames without any)"),
        "{stdout}"
    );
    assert!(stdout.contains("ground truth: 2 poses"), "{stdout}");
    assert!(stdout.contains("skipped: nothing"), "{stdout}");
}

#[test]
fn errors_name_the_file_and_exit_2() {
    let s = scratch("mcl-cli-data-");
    let dir = s.path().join("ds");
    mcl::data::write_native(&dataset(), &dir).unwrap();
    std::fs::write(
        dir.join("measurements.csv"),
        "t,landmark_id,range,bearing,signature\n0.5,1,1.0,0.1,\n0.4,1,x,0.1,\n",
    )
    .unwrap();
    let out = mcl(&["data", "info", dir.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    let err = text(&out.stderr);
    assert!(
        err.contains("measurements.csv:3:1: expected measurement time stamps in increasing order"),
        "{err}"
    );
    // A folder that is not a dataset.
    let out = mcl(&["data", "info", s.path().join("missing").to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("manifest.toml"));
    // Usage errors exit 2 too.
    assert_eq!(
        mcl(&["data", "info", "--mrclam", "x"]).status.code(),
        Some(2)
    );
    assert_eq!(
        mcl(&["data", "info", "--mrclam", "x", "--robot", "7"])
            .status
            .code(),
        Some(2)
    );
    assert_eq!(mcl(&["data", "info"]).status.code(), Some(2));
}

fn write_mrclam(dir: &Path) {
    let h = "# a\r\n# b\r\n# c\r\n# d\r\n";
    let files = [
        (
            "Barcodes.dat",
            "  1 \t   5 \r\n  2 \t  14 \r\n  6 \t  63 \r\n",
        ),
        (
            "Landmark_Groundtruth.dat",
            "  6 \t 1.0 \t 2.0 \t 0.0001 \t 0.0002 \r\n",
        ),
        (
            "Robot1_Odometry.dat",
            "1000.000 \t 0.1 \t 0.0 \r\n1000.010 \t 0.1 \t 0.0 \r\n1000.020 \t 0.1 \t 0.0 \r\n",
        ),
        (
            "Robot1_Measurement.dat",
            "1000.005 \t 63 \t 2.0 \t 0.1 \r\n1000.005 \t 14 \t 1.0 \t 0.0 \r\n1000.015 \t 77 \t 1.0 \t 0.0 \r\n",
        ),
    ];
    for (name, body) in files {
        std::fs::write(dir.join(name), format!("{h}{body}")).unwrap();
    }
}

#[test]
fn info_on_an_mrclam_folder_reports_skips() {
    let s = scratch("mcl-cli-data-");
    write_mrclam(s.path());
    let out = mcl(&[
        "data",
        "info",
        "--mrclam",
        s.path().to_str().unwrap(),
        "--robot",
        "1",
    ]);
    let stdout = text(&out.stdout);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(
        stdout.contains("controls (velocity): 3 records"),
        "{stdout}"
    );
    assert!(stdout.contains("ground truth: none"), "{stdout}");
    assert!(stdout.contains("1 x sighting of robot 2"), "{stdout}");
    assert!(
        stdout.contains("1 x barcode 77 not in the barcode table"),
        "{stdout}"
    );
    assert!(
        stdout.contains("3 rows, 1 landmark detections, 2 frames (1 without landmarks)"),
        "{stdout}"
    );
    // Robot 2 has no files: a clear error naming the file.
    let out = mcl(&[
        "data",
        "info",
        "--mrclam",
        s.path().to_str().unwrap(),
        "--robot",
        "2",
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("Robot2_Odometry.dat"));
}

#[test]
fn info_on_mrclam_dataset7_robot1() {
    let Some(dir) = mcl::data::mrclam_dir_from_env(7) else {
        eprintln!("SKIPPED: MCL_DATA_DIR not set");
        return;
    };
    let out = mcl(&[
        "data",
        "info",
        "--mrclam",
        dir.to_str().unwrap(),
        "--robot",
        "1",
    ]);
    let stdout = text(&out.stdout);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(stdout.contains("landmarks: 15"), "{stdout}");
    assert!(
        stdout.contains("controls (velocity): 58598 records"),
        "{stdout}"
    );
    assert!(
        stdout.contains("measurement frames: 2032 frames"),
        "{stdout}"
    );
    assert!(stdout.contains("ground truth: 58389 poses"), "{stdout}");
    assert!(
        stdout.contains("3228 rows, 2578 landmark detections"),
        "{stdout}"
    );
    // 650 robot sightings: 175 + 176 + 148 + 151 over robots 2..5.
    for (n, robot) in [(175, 2), (176, 3), (148, 4), (151, 5)] {
        assert!(
            stdout.contains(&format!("{n} x sighting of robot {robot}")),
            "{stdout}"
        );
    }
}

/// A landmark subject that is a robot (its sightings would become landmark detections) or has
/// no barcode, a zero range and an absurd velocity: errors naming the file and line.
#[test]
fn bad_mrclam_values_exit_2_naming_file_and_line() {
    let h = "# a\r\n# b\r\n# c\r\n# d\r\n";
    for (file, body, needle) in [
        (
            "Landmark_Groundtruth.dat",
            "  6 \t 1.0 \t 2.0 \t 0.0001 \t 0.0002 \r\n  2 \t 1.0 \t 2.0 \t 0.0001 \t 0.0002 \r\n",
            "Landmark_Groundtruth.dat:6:1: expected a landmark subject id, not a robot's",
        ),
        (
            "Landmark_Groundtruth.dat",
            "  6 \t 1.0 \t 2.0 \t 0.0001 \t 0.0002 \r\n 77 \t 1.0 \t 2.0 \t 0.0001 \t 0.0002 \r\n",
            "Landmark_Groundtruth.dat:6:1: expected a landmark subject listed in the barcode table, found 77",
        ),
        (
            "Robot1_Measurement.dat",
            "1000.005 \t 63 \t 0 \t 0.1 \r\n",
            "Robot1_Measurement.dat:5:3: expected range within 0 < range",
        ),
        (
            "Robot1_Odometry.dat",
            "1000.000 \t 0.1 \t 0.0 \r\n1000.010 \t 1e308 \t 0.0 \r\n",
            "Robot1_Odometry.dat:6:2: expected forward velocity v within |v| ≤ 100 m/s",
        ),
    ] {
        let s = scratch("mcl-cli-data-bad-");
        write_mrclam(s.path());
        std::fs::write(s.path().join(file), format!("{h}{body}")).unwrap();
        common::fails_with(
            &[
                "data",
                "info",
                "--mrclam",
                s.path().to_str().unwrap(),
                "--robot",
                "1",
            ],
            needle,
        );
    }
}

/// `--robot` with a native folder was silently ignored (`mcl data info DIR --robot 3`, and
/// `mcl run DATASET --robot 3`): an error naming both, exit 2.
#[test]
fn robot_applies_only_to_mrclam() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/data/datasets/default");
    for args in [
        ["data", "info", dir, "--robot", "3"].as_slice(),
        ["run", dir, "-q", "--robot", "3"].as_slice(),
    ] {
        let o = mcl(args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(
            err.contains("--robot 3 applies only with --mrclam DIR"),
            "{args:?}: {err}"
        );
        assert!(o.stdout.is_empty(), "{args:?}");
    }
}
