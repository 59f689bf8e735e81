//! Golden regression of `mcl run`: the default scenario and a one-minute MRCLAM segment, with a
//! fixed seed, reproduce the committed estimate tracks exactly (same platform), their metrics lie
//! within stated tolerances, and 1 and 2 threads give byte-identical output.
//!
//! Regenerate the golden files after a deliberate, value-breaking change with
//! `MCL_BLESS=1 cargo test --test run_golden` and say so in CHANGELOG.md.

use mcl::data::{Controls, Dataset};
use mcl::run::{RunConfig, RunOutput, run, track_csv};
use std::path::PathBuf;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn run_at(dataset: &Dataset, config: &RunConfig, threads: usize) -> RunOutput {
    let mut c = config.clone();
    c.threads = threads;
    run(dataset, &c, &mut |_, _| {}).expect("the run succeeds")
}

/// Golden files are exact only on the platform that wrote them: libm's sin/cos/atan2 may differ
/// in the last bit elsewhere.
const GOLDEN_PLATFORM: bool = cfg!(all(target_arch = "x86_64", target_os = "linux"));

fn check_golden(name: &str, csv: &str) {
    let path = root().join("data/golden").join(name);
    if std::env::var_os("MCL_BLESS").is_some() {
        std::fs::write(&path, csv).expect("write the golden file");
        eprintln!("blessed {}", path.display());
        return;
    }
    if !GOLDEN_PLATFORM {
        eprintln!("SKIPPED: golden comparison of {name} (not the platform that wrote it)");
        return;
    }
    let golden = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("{}: {e} (bless with MCL_BLESS=1)", path.display()));
    if golden != csv {
        let first = golden.lines().zip(csv.lines()).position(|(a, b)| a != b);
        panic!(
            "{name} differs from the golden file (first differing line {first:?}; {} vs {} lines)",
            golden.lines().count(),
            csv.lines().count()
        );
    }
}

#[test]
fn default_scenario_golden_and_thread_invariant() {
    let dataset =
        mcl::data::read_native(&root().join("data/datasets/default")).expect("bundled dataset");
    let config = RunConfig::default();
    let one = run_at(&dataset, &config, 1);
    let two = run_at(&dataset, &config, 2);
    let csv = track_csv(&one.track);
    assert_eq!(csv, track_csv(&two.track), "1 and 2 threads differ");
    check_golden("default_track.csv", &csv);
    let a = one.summary.accuracy.expect("the scenario has ground truth");
    eprintln!("default scenario: {a:?}");
    // Tolerances: the simulated robot follows the filter's own models (σ_r 0.1 m, σ_φ 0.05 rad,
    // 25 landmarks), where the filter tracks to a few centimetres; these bounds are about twice
    // what it achieves, so a regression that doubles the error fails.
    assert!(a.position_rmse < 0.08, "position RMSE {}", a.position_rmse);
    assert!(a.heading_rmse < 0.05, "heading RMSE {}", a.heading_rmse);
    assert!(
        a.max_position_error < 0.3,
        "max error {}",
        a.max_position_error
    );
    assert!(a.inside_95 > 0.8, "95 % ellipse coverage {}", a.inside_95);
    assert_eq!(one.track.len(), dataset.frames.len());
}

/// The default scenario in single precision (`measurement.precision = "single"`,
/// `motion.precision = "single"`): 1 and 2 threads byte-identical, the track not the double-precision one (the
/// setting reached the filter), and the accuracy that of the double-precision run: the
/// particles follow another random path (a weight differs in its last bits, so resampling
/// picks other particles now and then), hence a tolerance rather than equality: within 20 %
/// of the double run's RMSE and inside the golden test's bounds.
#[test]
fn default_scenario_single_precision() {
    let dataset =
        mcl::data::read_native(&root().join("data/datasets/default")).expect("bundled dataset");
    let double = RunConfig::default();
    let mut single = double.clone();
    single.measurement.precision = mcl::run::PrecisionKind::Single;
    single.motion.precision = mcl::run::PrecisionKind::Single;
    let one = run_at(&dataset, &single, 1);
    let two = run_at(&dataset, &single, 2);
    let csv = track_csv(&one.track);
    assert_eq!(csv, track_csv(&two.track), "1 and 2 threads differ");
    let reference = run_at(&dataset, &double, 2);
    assert_ne!(
        csv,
        track_csv(&reference.track),
        "single = double: not applied"
    );
    let a = one.summary.accuracy.expect("ground truth");
    let d = reference.summary.accuracy.expect("ground truth");
    eprintln!("single: {a:?}\ndouble: {d:?}");
    assert!(a.position_rmse < 0.08, "position RMSE {}", a.position_rmse);
    assert!(a.heading_rmse < 0.05, "heading RMSE {}", a.heading_rmse);
    assert!(
        (a.position_rmse - d.position_rmse).abs() < 0.2 * d.position_rmse,
        "position RMSE {} vs {}",
        a.position_rmse,
        d.position_rmse
    );
    assert!(
        (a.heading_rmse - d.heading_rmse).abs() < 0.2 * d.heading_rmse,
        "heading RMSE {} vs {}",
        a.heading_rmse,
        d.heading_rmse
    );
}

/// The first `seconds` of a dataset (controls, frames and ground truth by time).
fn segment(d: &Dataset, seconds: f64) -> Dataset {
    let t_start = d.controls.time(0).unwrap_or(0.0);
    let end = t_start + seconds;
    let mut s = d.clone();
    s.controls = match &d.controls {
        Controls::Velocity(c) => {
            Controls::Velocity(c.iter().copied().filter(|r| r.t <= end).collect())
        }
        Controls::Odometry(c) => {
            Controls::Odometry(c.iter().copied().filter(|r| r.t <= end).collect())
        }
        other => other.clone(),
    };
    s.frames.retain(|f| f.t <= end);
    if let Some(gt) = &mut s.ground_truth {
        gt.retain(|p| p.t <= end + 1.0);
    }
    s
}

fn mrclam_dir() -> Option<PathBuf> {
    mcl_data::mrclam_dir_from_env(7).filter(|d| d.is_dir())
}

/// The first minute of MRCLAM Dataset 7 Robot 1 with `config` at 1 and 2 threads: asserts
/// byte-identical tracks and the golden file `golden`, returns the accuracy. `None` (and says
/// SKIPPED) without the data.
fn mrclam_minute(config: &RunConfig, golden: &str) -> Option<mcl::run::Accuracy> {
    let Some(dir) = mrclam_dir() else {
        eprintln!("SKIPPED: MCL_DATA_DIR not set (or it lacks utias-mrclam/MRCLAM_Dataset7)");
        return None;
    };
    let (full, _) = mcl::data::read_mrclam(&dir, 1).expect("MRCLAM Dataset 7 robot 1");
    let dataset = segment(&full, 60.0);
    let one = run_at(&dataset, config, 1);
    let two = run_at(&dataset, config, 2);
    let csv = track_csv(&one.track);
    assert_eq!(csv, track_csv(&two.track), "1 and 2 threads differ");
    check_golden(golden, &csv);
    Some(one.summary.accuracy.expect("MRCLAM has ground truth"))
}

#[test]
fn mrclam_minute_golden_and_thread_invariant() {
    let Some(a) = mrclam_minute(&RunConfig::default(), "mrclam7_robot1_60s_track.csv") else {
        return;
    };
    eprintln!("MRCLAM minute: {a:?}");
    // Over the first minute the filter tracks within a few decimetres; these bounds leave room
    // for the commands' drift (0.4 m per minute uncorrected, data README) but catch a filter
    // that stops using the measurements.
    assert!(a.position_rmse < 0.3, "position RMSE {}", a.position_rmse);
    assert!(
        a.max_position_error < 0.8,
        "max error {}",
        a.max_position_error
    );
}

/// The same minute with the calibrated config (`data/configs/mrclam.toml`: depth ranges, the
/// sensor mount, a turn asymmetry and the common bearing error), which goes through other
/// kernels than the default config: golden track, and 1 and 2 threads byte-identical.
#[test]
fn mrclam_minute_calibrated_golden_and_thread_invariant() {
    let text = std::fs::read_to_string(root().join("data/configs/mrclam.toml"))
        .expect("data/configs/mrclam.toml");
    let config = RunConfig::from_toml(&text).expect("the calibrated config parses");
    assert!(config.measurement.common_bearing > 0.0);
    let Some(a) = mrclam_minute(&config, "mrclam7_robot1_60s_calibrated_track.csv") else {
        return;
    };
    eprintln!("MRCLAM minute, calibrated config: {a:?}");
    // The whole run reaches ≈ 0.085 m and a 0.44 m max (docs/accuracy.md); a filter that
    // stops using the measurements drifts 0.4 m per minute (data README).
    assert!(a.position_rmse < 0.2, "position RMSE {}", a.position_rmse);
    assert!(
        a.max_position_error < 0.5,
        "max error {}",
        a.max_position_error
    );
}
