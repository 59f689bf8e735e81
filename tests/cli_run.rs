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

/// A copy of the bundled dataset in `dir` with `file`'s 1-based line `line` replaced.
fn corrupted_copy(dir: &Path, file: &str, line: usize, text: &str) -> PathBuf {
    let src = root().join("data/datasets/default");
    let dst = dir.join("ds");
    std::fs::create_dir_all(&dst).unwrap();
    for f in [
        "manifest.toml",
        "landmarks.csv",
        "controls.csv",
        "measurements.csv",
        "ground_truth.csv",
    ] {
        let mut body = std::fs::read_to_string(src.join(f)).unwrap();
        if f == file {
            let mut lines: Vec<&str> = body.lines().collect();
            lines[line - 1] = text;
            body = lines.join("\n") + "\n";
        }
        std::fs::write(dst.join(f), body).unwrap();
    }
    dst
}

/// `mcl run ARGS` in the repository exits 2 with every needle on stderr, nothing on stdout,
/// and the message printed once.
fn run_fails(args: &[&str], needles: &[&str]) {
    let o = mcl(args, &root());
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
    for n in needles {
        assert!(err.contains(n), "{args:?}: stderr lacks {n:?}: {err}");
    }
    assert_eq!(err.lines().count(), 1, "{args:?}: printed once: {err}");
    assert!(o.stdout.is_empty(), "{args:?}: stdout {:?}", stderr(&o));
}

/// Finite but absurd values in the dataset used to give NaN or inf tracks with exit 0: now the
/// reader names the file, line and column.
#[test]
fn absurd_dataset_values_exit_2_naming_file_and_line() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("t.csv");
    let out = out.to_str().unwrap();
    for (file, line, text, needles) in [
        (
            "controls.csv",
            6,
            "0.4,1e308,0",
            &["controls.csv:6:2", "MAX_SPEED", "1e308"][..],
        ),
        (
            "ground_truth.csv",
            2,
            "0.0,1e308,-6,0",
            &["ground_truth.csv:2:2", "MAX_ABS_COORDINATE"][..],
        ),
        (
            "measurements.csv",
            3,
            "0.5,11,-0.99,1.37,",
            &["measurements.csv:3:3", "0 < range", "-0.99"][..],
        ),
        (
            "measurements.csv",
            3,
            "0.5,11,0,1.37,",
            &["measurements.csv:3:3", "0 < range"][..],
        ),
    ] {
        let dir = corrupted_copy(tmp.path(), file, line, text);
        run_fails(&["run", dir.to_str().unwrap(), "-q", "--out", out], needles);
        assert!(!Path::new(out).exists(), "no track is written");
    }
}

/// Config values without a natural bound are rejected up front, naming the key (they gave
/// NaN tracks, internal errors printed twice, or allocation failures).
#[test]
fn absurd_config_values_exit_2_naming_the_key() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tmp.path().join("c.toml");
    let out = tmp.path().join("t.csv");
    for (text, key) in [
        ("[init]\npose = [1e308, -6.0, 0.0]\n", "init.pose"),
        (
            "[init]\nmode = \"global\"\nregion = [-1e308, 1e308, -10.0, 10.0]\n",
            "init.region",
        ),
        (
            "[motion]\nalphas = [1e308, 0.002, 0.002, 0.001]\n",
            "motion.alphas",
        ),
        ("[motion]\nscale = [1e308, 1.0]\n", "motion.scale"),
        ("[motion]\ncommand_lag = 1e308\n", "motion.command_lag"),
        ("[measurement]\nlatency = 1e308\n", "measurement.latency"),
        ("[filter]\nparticles = 10000000000\n", "filter.particles"),
        (
            "[init]\nsigma = [0.05, 0.05, 0.02, \"junk\"]\n",
            "init.sigma",
        ),
        ("[init]\nsigma = [0.05, 0.05, 0.02, 0.1]\n", "init.sigma"),
        ("[motion]\nscale = [1.0, 1.0, 1.0]\n", "motion.scale"),
        ("threads = 100000\n", "threads"),
    ] {
        std::fs::write(&cfg, text).unwrap();
        let needle = format!("config key `{key}`");
        run_fails(
            &[
                "run",
                "-q",
                "--config",
                cfg.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
            ],
            &[&needle],
        );
        // --print-config refuses it too (it used to print the truncated array).
        let o = mcl(
            &["run", "--config", cfg.to_str().unwrap(), "--print-config"],
            &root(),
        );
        assert_eq!(o.status.code(), Some(2), "{text}");
    }
}

/// `--threads` is capped as in `mcl bench` (100000 threads hung), and `--particles` at
/// `filter.particles`' bound.
#[test]
fn thread_and_particle_flags_are_capped() {
    run_fails(
        &["run", "-q", "--particles", "100", "--threads", "100000"],
        &["--threads 100000", "0..=1024"],
    );
    run_fails(
        &["run", "-q", "--particles", "10000000000"],
        &["--particles 10000000000", "100000000"],
    );
}

/// A non-finite estimate is an error naming the frame, never a NaN accuracy with exit 0.
#[test]
fn a_non_finite_track_is_an_error() {
    use mcl::run::{RunConfig, check_finite, run};
    let d = mcl::data::read_native(&root().join("data/datasets/default")).unwrap();
    let mut c = RunConfig::default();
    c.filter.particles = 50;
    let mut out = run(&d, &c, &mut |_, _| {}).unwrap();
    check_finite(&out).unwrap();
    out.track[7].x = f64::NAN;
    let e = check_finite(&out).unwrap_err();
    assert!(e.contains("frame 7") && e.contains("non-finite"), "{e}");
    out.track[7].x = 0.0;
    if let Some(a) = &mut out.summary.accuracy {
        a.max_position_error = f64::INFINITY;
    }
    let e = check_finite(&out).unwrap_err();
    assert!(e.contains("max position error"), "{e}");
}

/// Two outputs at one path: the later write replaced the earlier without a word.
#[test]
fn two_outputs_at_one_path_are_an_error() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let p = tmp.path().join("o.csv");
    let p = p.to_str().expect("utf-8 path");
    run_fails(
        &["run", "-q", "--out", p, "--summary-json", p],
        &["--out and --summary-json name the same file"],
    );
    assert!(!Path::new(p).exists(), "nothing written");
}
