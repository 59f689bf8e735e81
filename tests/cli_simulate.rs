//! `mcl simulate SCENARIO.toml --out DIR [--seed S]`: the real binary.

mod common;

use common::{mcl, scratch};

use std::path::PathBuf;

fn scenario(name: &str) -> String {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("data/scenarios")
        .join(format!("{name}.toml"))
        .to_string_lossy()
        .into_owned()
}

#[test]
fn simulate_writes_the_bundled_dataset_and_honours_seed() {
    let s = scratch("mcl-cli-sim-");
    let out = s.path().join("default");
    let o = mcl(&[
        "simulate",
        &scenario("default"),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains("25 landmarks, 1200 velocity controls, 240 frames"),
        "{stdout}"
    );
    // Byte for byte the bundled dataset.
    let bundled = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("data/datasets/default");
    for f in [
        "manifest.toml",
        "landmarks.csv",
        "controls.csv",
        "measurements.csv",
        "ground_truth.csv",
    ] {
        assert_eq!(
            std::fs::read(out.join(f)).unwrap(),
            std::fs::read(bundled.join(f)).unwrap(),
            "{f}"
        );
    }
    // No temporary files are left.
    assert!(
        std::fs::read_dir(&out).unwrap().all(|e| !e
            .unwrap()
            .file_name()
            .to_string_lossy()
            .contains(".tmp"))
    );
    // --seed changes the data and the info command reads it back.
    let out2 = s.path().join("seeded");
    let o = mcl(&[
        "simulate",
        &scenario("default"),
        "--out",
        out2.to_str().unwrap(),
        "--seed",
        "5",
    ]);
    assert!(o.status.success());
    assert!(String::from_utf8_lossy(&o.stdout).contains("(seed 5)"));
    assert_ne!(
        std::fs::read(out2.join("ground_truth.csv")).unwrap(),
        std::fs::read(out.join("ground_truth.csv")).unwrap()
    );
    let o = mcl(&["data", "info", out2.to_str().unwrap()]);
    assert!(o.status.success());
    assert!(String::from_utf8_lossy(&o.stdout).contains("ground truth: 1201 poses"));
}

#[test]
fn simulate_errors_exit_2_and_write_nothing() {
    let s = scratch("mcl-cli-sim-");
    let bad = s.path().join("bad.toml");
    let text = std::fs::read_to_string(scenario("default"))
        .unwrap()
        .replace("sigma_range = 0.1 ", "sigma_range = -0.1 ");
    std::fs::write(&bad, text).unwrap();
    let out = s.path().join("never");
    let o = mcl(&[
        "simulate",
        bad.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("sigma_range") && err.contains("-0.1"), "{err}");
    assert!(!out.exists());
    // Malformed TOML: the message names line and column.
    std::fs::write(&bad, "name = \"x\"\nseed = \n").unwrap();
    let o = mcl(&[
        "simulate",
        bad.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("scenario:2:"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    // Missing file, missing --out, bad seed.
    assert_eq!(
        mcl(&["simulate", "nope.toml", "--out", "x"]).status.code(),
        Some(2)
    );
    assert_eq!(
        mcl(&["simulate", &scenario("default")]).status.code(),
        Some(2)
    );
    assert_eq!(
        mcl(&[
            "simulate",
            &scenario("default"),
            "--out",
            "x",
            "--seed",
            "-1"
        ])
        .status
        .code(),
        Some(2)
    );
    assert!(!PathBuf::from("x").exists());
}

/// The 5-second base scenario of the robustness tests with `extra` appended (the last table is
/// `[sensor]`) and the lines starting with a key in `drop` removed.
fn small_scenario(dir: &std::path::Path, drop: &[&str], extra: &str) -> String {
    let base = include_str!("../crates/sim/tests/data/small.toml");
    let mut text: String = base
        .lines()
        .filter(|l| !drop.iter().any(|d| l.starts_with(d)))
        .map(|l| format!("{l}\n"))
        .collect();
    text.push_str(extra);
    let path = dir.join("s.toml");
    std::fs::write(&path, text).unwrap();
    path.to_string_lossy().into_owned()
}

/// Values that aborted on allocation, gave NaN data, were silently ignored or truncated: each
/// exits 2 naming the parameter, and writes nothing.
#[test]
fn absurd_scenarios_exit_2_naming_the_parameter() {
    let s = scratch("mcl-cli-sim-bad-");
    let out = s.path().join("out");
    let out = out.to_str().unwrap();
    for (drop, extra, needle) in [
        (
            &["landmarks"][..],
            "",
            "", // replaced below: a [map] with a random table
        ),
        (
            &["false_detection_rate"][..],
            "false_detection_rate = 1e15\n",
            "sensor.false_detection_rate",
        ),
        (
            &["sigma_bearing"][..],
            "sigma_bearing = 1e308\n",
            "sensor.sigma_bearing",
        ),
        (&[][..], "common_bearing = 1e308\n", "sensor.common_bearing"),
        (&["speed"][..], "", "trajectory.speed"),
        (&["start"][..], "", "trajectory.start"),
        (&["waypoints"][..], "", "trajectory.waypoints"),
        (
            &[][..],
            "[[kidnap]]\nat = -5.0\nto = [1.0, 1.0, 0.0]\n",
            "kidnap[0].at",
        ),
        (
            &[][..],
            "[[kidnap]]\nat = 500.0\nto = [1.0, 1.0, 0.0]\n",
            "kidnap[0].at",
        ),
    ] {
        let path = small_scenario(s.path(), drop, extra);
        let mut text = std::fs::read_to_string(&path).unwrap();
        let needle = match (drop, needle) {
            (["landmarks"], _) => {
                text = text.replace(
                    "[map]\n",
                    "[map]\nrandom = { count = 4294967295, x = [0.0, 1.0], y = [0.0, 1.0] }\n",
                );
                "map.random.count"
            }
            (["speed"], _) => {
                text = text.replace("[motion]", "speed = 1e308\n[motion]");
                "trajectory.speed"
            }
            (["start"], _) => {
                text = text.replace(
                    "[trajectory]\n",
                    "[trajectory]\nstart = [0.0, 0.0, 0.0, 9.0]\n",
                );
                "trajectory.start"
            }
            (["waypoints"], _) => {
                text = text.replace(
                    "[trajectory]\n",
                    "[trajectory]\nwaypoints = [[5.0, 0.0, 3.0, 4.0, \"x\"]]\n",
                );
                "trajectory.waypoints"
            }
            _ => needle,
        };
        std::fs::write(&path, &text).unwrap();
        common::fails_with(&["simulate", &path, "--out", out], needle);
        assert!(
            !std::path::Path::new(out).exists(),
            "{needle}: nothing written"
        );
    }
}
