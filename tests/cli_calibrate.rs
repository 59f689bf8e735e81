//! `mcl calibrate`: the real binary on the bundled simulated dataset.

mod common;

use common::mcl;

use std::path::PathBuf;

/// `mcl ARGS`, which must succeed (else the test fails with its stderr): its stdout.
fn stdout_ok(args: &[&str]) -> String {
    let out = mcl(args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

fn bundled() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("data/datasets/default")
}

/// The printed config parses as a `RunConfig` and carries the simulator's sensor noise
/// (σ_r = 0.1 m, σ_φ = 0.05 rad in data/scenarios/default.toml). The default dataset has
/// about 900 detections of known landmarks: sd(σ̂)/σ ≈ 1/√1800 ≈ 2.4 %; 15 % allows the
/// unmodelled 0.2/frame clutter being skipped and the geometry fit, and still fails a
/// variance printed where a standard deviation belongs (0.01 for 0.1).
#[test]
fn prints_a_config_that_parses_and_fits_the_simulated_sensor() {
    let dir = bundled();
    let text = stdout_ok(&["calibrate", dir.to_str().unwrap()]);
    assert!(text.starts_with("# Fitted by `mcl calibrate"), "{text}");
    let c = mcl::run::RunConfig::from_toml(&text).unwrap();
    assert!(
        (c.measurement.sigma_range / 0.1 - 1.0).abs() < 0.15,
        "{text}"
    );
    assert!(
        (c.measurement.sigma_bearing / 0.05 - 1.0).abs() < 0.15,
        "{text}"
    );
    // No bias, no mount, no latency in the simulation: 2 cm, 3 cm, 0.03 rad, 50 ms are
    // several standard errors at this sample size.
    assert!(c.measurement.range_bias.abs() < 0.02, "{text}");
    let m = c.measurement.robot_from_sensor;
    assert!(
        m[0].abs() < 0.03 && m[1].abs() < 0.03 && m[2].abs() < 0.03,
        "{text}"
    );
    assert!(c.measurement.latency < 0.05, "{text}");
}

#[test]
fn writes_the_config_to_out() {
    let dir = bundled();
    let tmp = tempfile::tempdir().unwrap();
    let path = tmp.path().join("c.toml");
    let out = mcl(&[
        "calibrate",
        dir.to_str().unwrap(),
        "--window",
        "1",
        "--out",
        path.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&path).unwrap();
    mcl::run::RunConfig::from_toml(&text).unwrap();
}

#[test]
fn a_dataset_without_ground_truth_is_refused_with_exit_2() {
    let tmp = tempfile::tempdir().unwrap();
    let src = bundled();
    for f in ["controls.csv", "landmarks.csv", "measurements.csv"] {
        std::fs::copy(src.join(f), tmp.path().join(f)).unwrap();
    }
    let manifest = std::fs::read_to_string(src.join("manifest.toml")).unwrap();
    std::fs::write(
        tmp.path().join("manifest.toml"),
        manifest.replace("ground_truth = true", "ground_truth = false"),
    )
    .unwrap();
    let out = mcl(&["calibrate", tmp.path().to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("no ground truth"), "{err}");
}

#[test]
fn bad_flags_exit_2_naming_them() {
    let dir = bundled();
    let out = mcl(&["calibrate", dir.to_str().unwrap(), "--window=-1"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--window"));
    let out = mcl(&["calibrate"]);
    assert_eq!(out.status.code(), Some(2));
    let out = mcl(&["calibrate", "/nonexistent/folder"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("/nonexistent/folder"));
}

/// `--horizons`: a good list adds one header line per horizon (frame intervals first) and
/// names itself in the command line of the header; a bad value (non-numeric, ≤ 0,
/// non-finite, or longer than the run allows) exits 2 naming the option and the value.
#[test]
fn horizons_are_reported_and_bad_ones_exit_2_naming_them() {
    let dir = bundled();
    let d = dir.to_str().unwrap();
    let text = stdout_ok(&["calibrate", d, "--horizons", "1,2.5"]);
    assert!(text.contains("--horizons 1,2.5`"), "{text}");
    for h in ["horizon 0 s:", "horizon 1 s:", "horizon 2.5 s:"] {
        assert!(text.contains(h), "{h}: {text}");
    }
    mcl::run::RunConfig::from_toml(&text).unwrap();
    // (given, what the message must show): clap names a value it cannot parse; the checks
    // print the parsed number.
    for (bad, shown) in [
        ("abc", "abc"),
        ("1,0", "0"),
        ("-1", "-1"),
        ("inf", "inf"),
        ("NaN", "NaN"),
        ("1,,2", "''"),
        ("1000", "1000"),
    ] {
        let out = mcl(&["calibrate", d, &format!("--horizons={bad}")]);
        assert_eq!(out.status.code(), Some(2), "{bad}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("--horizons"), "{bad}: {err}");
        assert!(err.contains(shown), "{bad}: {err}");
    }
}

/// `--depth-exact`: the header names it, the config says `range_kind = "depth_exact"` and
/// parses; `--depth-ranges` prints the readings' log-likelihood (with the conversion's
/// Jacobian) to compare by; the two flags together exit 2 naming both.
#[test]
fn depth_exact_is_reported_and_excludes_depth_ranges() {
    let dir = bundled();
    let d = dir.to_str().unwrap();
    let text = stdout_ok(&["calibrate", d, "--depth-exact"]);
    assert!(text.contains(" --depth-exact`"), "{text}");
    assert!(text.contains("range_kind = \"depth_exact\""), "{text}");
    assert!(!text.contains("of the readings as recorded"), "{text}");
    let c = mcl::run::RunConfig::from_toml(&text).unwrap();
    assert_eq!(c.measurement.range_kind, mcl::run::RangeKind::DepthExact);
    let text = stdout_ok(&["calibrate", d, "--depth-ranges"]);
    assert!(text.contains("of the readings as recorded"), "{text}");
    let out = mcl(&["calibrate", d, "--depth-ranges", "--depth-exact"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("--depth-ranges") && err.contains("--depth-exact"),
        "{err}"
    );
}

/// `--common-bearing`: on a copy of the bundled dataset whose every frame's bearings share an
/// added offset c(t) = 0.04 sin(7.3 t) (deterministic, RMS 0.028 rad over the frames, on top
/// of the simulated σ_φ = 0.05), the header names the flag and prints the fit (σ_φ, τ, both
/// models' log-likelihoods and their ratio), and the config carries `common_bearing` = a τ
/// well above 0. With 240 frames of about 4.4 detections, sd(τ̂) ≈ (τ² + σ²/k) / (τ √(2F))
/// ≈ 0.002; this copy gives 0.024, and [0.016, 0.040] is 6 sd either side of the truth
/// (the unmodified dataset gives 0.004, outside). Without the flag the config's
/// `common_bearing` is 0. With the robust mixture in the base config the flag exits 2
/// naming itself.
#[test]
fn common_bearing_is_fitted_reported_and_checked() {
    let tmp = tempfile::tempdir().unwrap();
    let src = bundled();
    for f in [
        "controls.csv",
        "landmarks.csv",
        "ground_truth.csv",
        "manifest.toml",
    ] {
        std::fs::copy(src.join(f), tmp.path().join(f)).unwrap();
    }
    let csv = std::fs::read_to_string(src.join("measurements.csv")).unwrap();
    let mut out_csv = String::new();
    for (i, line) in csv.lines().enumerate() {
        if i == 0 {
            out_csv.push_str(line);
        } else {
            let mut cols: Vec<String> = line.split(',').map(str::to_string).collect();
            let t: f64 = cols[0].parse().unwrap();
            let b: f64 = cols[3].parse().unwrap();
            cols[3] = (b + 0.04 * (7.3 * t).sin()).to_string();
            out_csv.push_str(&cols.join(","));
        }
        out_csv.push('\n');
    }
    std::fs::write(tmp.path().join("measurements.csv"), out_csv).unwrap();
    let d = tmp.path().to_str().unwrap();
    let text = stdout_ok(&["calibrate", d, "--common-bearing"]);
    assert!(text.contains(" --common-bearing`"), "{text}");
    assert!(text.contains("(common bearing model)"), "{text}");
    assert!(text.contains("#   common bearing: σ_φ "), "{text}");
    assert!(text.contains("log-likelihood ratio"), "{text}");
    assert!(text.contains("common_bearing = "), "{text}");
    let c = mcl::run::RunConfig::from_toml(&text).unwrap();
    let tau = c.measurement.common_bearing;
    assert!(tau > 0.016 && tau < 0.04, "{text}");
    let text = stdout_ok(&["calibrate", d]);
    assert!(!text.contains("common bearing"), "{text}");
    let c = mcl::run::RunConfig::from_toml(&text).unwrap();
    assert_eq!(c.measurement.common_bearing, 0.0);
    let base = tmp.path().join("robust.toml");
    std::fs::write(&base, "[measurement]\nrobust = 0.1\nmax_range = 10.0\n").unwrap();
    let out = mcl(&[
        "calibrate",
        d,
        "--common-bearing",
        "--config",
        base.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--common-bearing"), "{err}");
}

/// An absurd range in an MRCLAM file is the reader's error naming the file and line, not an
/// unusable fitted σ_r.
#[test]
fn an_absurd_range_is_named_with_file_and_line() {
    let s = common::scratch("mcl-cli-cal-bad-");
    let h = "# a\r\n# b\r\n# c\r\n# d\r\n";
    for (name, body) in [
        ("Barcodes.dat", "  1 \t   5 \r\n  6 \t  63 \r\n"),
        (
            "Landmark_Groundtruth.dat",
            "  6 \t 1.0 \t 2.0 \t 0.0001 \t 0.0002 \r\n",
        ),
        (
            "Robot1_Odometry.dat",
            "1000.000 \t 0.1 \t 0.0 \r\n1000.010 \t 0.1 \t 0.0 \r\n",
        ),
        (
            "Robot1_Measurement.dat",
            "1000.005 \t 63 \t 1e308 \t 0.1 \r\n",
        ),
        (
            "Robot1_Groundtruth.dat",
            "1000.000 \t 0.0 \t 0.0 \t 0.0 \r\n1000.010 \t 0.001 \t 0.0 \t 0.0 \r\n",
        ),
    ] {
        std::fs::write(s.path().join(name), format!("{h}{body}")).unwrap();
    }
    common::fails_with(
        &[
            "calibrate",
            "--mrclam",
            s.path().to_str().unwrap(),
            "--robot",
            "1",
        ],
        "Robot1_Measurement.dat:5:3: expected range within 0 < range ≤ 1e7 m (MAX_RANGE), found 1e308",
    );
}
