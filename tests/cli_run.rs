//! `mcl run` as a user runs it: the real binary on the bundled dataset and on bad input.

mod common;

use common::stderr;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn mcl(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_mcl"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("the binary runs")
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn default_run_writes_track_summary_and_plot() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let track = tmp.path().join("track.csv");
    let json = tmp.path().join("summary.json");
    let svg = tmp.path().join("run.svg");
    let o = mcl(
        &[
            "run",
            "--quiet",
            "--out",
            track.to_str().expect("utf-8"),
            "--summary-json",
            json.to_str().expect("utf-8"),
            "--plot",
            svg.to_str().expect("utf-8"),
        ],
        &root(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let stdout = String::from_utf8_lossy(&o.stdout);
    for key in [
        "frames",
        "particles",
        "run time",
        "position RMSE",
        "heading RMSE",
        "max position err",
        "inside 95% ellipse",
    ] {
        assert!(stdout.contains(key), "summary lacks {key:?}:\n{stdout}");
    }
    let csv = std::fs::read_to_string(&track).expect("track written");
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some(mcl::run::TRACK_HEADER));
    let rows: Vec<&str> = lines.collect();
    let frames = mcl::data::read_native(&root().join("data/datasets/default"))
        .expect("dataset")
        .frames
        .len();
    assert_eq!(rows.len(), frames, "one row per frame");
    assert!(rows.iter().all(|r| r.split(',').count() == 12));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).expect("json written"))
            .expect("valid JSON");
    assert!(
        summary["accuracy"]["position_rmse"]
            .as_f64()
            .is_some_and(|v| v > 0.0 && v < 0.1),
        "{summary}"
    );
    let plot = std::fs::read_to_string(&svg).expect("plot written");
    assert!(plot.starts_with("<svg") && plot.contains("ground truth"));
}

#[test]
fn print_config_round_trips() {
    let o = mcl(
        &["run", "--print-config", "--particles", "123", "--seed", "9"],
        &root(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    let c = mcl::run::RunConfig::from_toml(&text).expect("printed config parses");
    assert_eq!((c.filter.particles, c.seed), (123, 9));
}

fn assert_fails(args: &[&str], dir: &Path, needle: &str) {
    let o = mcl(args, dir);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains(needle),
        "{args:?}: message {e:?} lacks {needle:?}"
    );
}

#[test]
fn bad_input_exits_2_naming_it_and_leaves_no_output() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let out = tmp.path().join("never.csv");
    let out_s = out.to_str().expect("utf-8");
    let d = root();
    assert_fails(
        &["run", "/no/such/folder", "--out", out_s],
        &d,
        "/no/such/folder",
    );
    assert_fails(
        &[
            "run",
            "--mrclam",
            "/no/such/folder",
            "--robot",
            "1",
            "--out",
            out_s,
        ],
        &d,
        "/no/such/folder",
    );
    assert_fails(
        &["run", "--mrclam", "x", "--robot", "9", "--out", out_s],
        &d,
        "--robot",
    );
    // A config file with `text`, run: exit 2 and a message containing `needle`.
    let config_fails = |name: &str, text: &str, needle: &str| {
        let path = tmp.path().join(name);
        std::fs::write(&path, text).expect("write");
        let path = path.to_str().expect("utf-8");
        assert_fails(&["run", "--config", path, "--out", out_s], &d, needle);
    };
    config_fails("bad_key.toml", "[filter]\nparticlez = 10\n", "particlez");
    config_fails(
        "bad_value.toml",
        "[measurement]\nsigma_range = -0.1\n",
        "measurement.sigma_range",
    );
    // A misspelt range kind names the key and the value.
    let bad_kind = "[measurement]\nrange_kind = \"depth-exact\"\n";
    config_fails("bad_kind.toml", bad_kind, "measurement.range_kind");
    config_fails("bad_kind.toml", bad_kind, "depth-exact");
    // The bundled dataset's sensor sees 180°: some of its readings are at |φ| > 84°, which
    // no depth reading can be; the run says so, naming the key.
    config_fails(
        "exact.toml",
        "[measurement]\nrange_kind = \"depth_exact\"\n",
        "measurement.range_kind",
    );
    assert_fails(
        &["run", "--resampler", "bogus", "--out", out_s],
        &d,
        "filter.resampler",
    );
    assert_fails(
        &["run", "--plot", "x.gif", "--out", out_s],
        &d,
        ".svg or .png",
    );
    assert!(!out.exists(), "a failed run left {} behind", out.display());
    let leftovers: Vec<_> = std::fs::read_dir(tmp.path())
        .expect("list")
        .flatten()
        .map(|e| e.file_name())
        .collect();
    assert_eq!(
        leftovers.len(),
        4,
        "only the four config files: {leftovers:?}"
    );
}

#[test]
fn runs_at_one_and_two_threads_are_byte_identical() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let a = tmp.path().join("a.csv");
    let b = tmp.path().join("b.csv");
    for (t, p) in [("1", &a), ("2", &b)] {
        let o = mcl(
            &[
                "run",
                "--quiet",
                "--threads",
                t,
                "--out",
                p.to_str().expect("utf-8"),
            ],
            &root(),
        );
        assert!(o.status.success(), "{}", stderr(&o));
    }
    assert_eq!(std::fs::read(&a).expect("a"), std::fs::read(&b).expect("b"));
}
