//! Real data: `mcl run` with `data/configs/mrclam.toml` on UTIAS MRCLAM Dataset 7, Robot 1, read
//! through `MCL_DATA_DIR` (the folder that holds `utias-mrclam/MRCLAM_Dataset7`). Without it
//! each test prints `SKIPPED: MCL_DATA_DIR not set` and returns.
//!
//! The targets are position RMSE ≤ 0.13 m, heading RMSE ≤ 0.05 rad, max ≤ 0.45 m
//! (mean over seeds 1–5). With the calibrated config (depth ranges, turn asymmetry, a bearing
//! error common to a frame; docs/accuracy.md) seeds 1–5 give a mean of 0.0851 m and
//! 0.0494 rad, max 0.433–0.459 m (mean 0.445): all three targets hold, and the bounds below
//! are the targets (the position bound tighter).

use mcl::run::RunConfig;
use std::path::PathBuf;

fn dataset() -> Option<mcl_data::Dataset> {
    let Some(dir) = mcl_data::mrclam_dir_from_env(7) else {
        eprintln!("SKIPPED: MCL_DATA_DIR not set");
        return None;
    };
    Some(
        mcl_data::read_mrclam(&dir, 1)
            .expect("MRCLAM Dataset 7 robot 1")
            .0,
    )
}

fn config_file(name: &str) -> RunConfig {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("data/configs")
        .join(name);
    RunConfig::from_toml(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn config() -> RunConfig {
    config_file("mrclam.toml")
}

/// The global config is the tracking one (the calibrated models, copied) plus the global
/// start and KLD-sampling, with independent bearings (the same calibration without
/// `--common-bearing`: only σ_φ differs, and τ is 0; the header explains why): the copies
/// must not drift apart. Needs no data.
#[test]
fn the_global_config_shares_the_calibrated_models() {
    let (tracking, global) = (config(), config_file("mrclam_global.toml"));
    assert_eq!(global.motion, tracking.motion);
    assert_eq!(global.measurement.common_bearing, 0.0);
    assert!(tracking.measurement.common_bearing > 0.0);
    let mut shared = tracking.measurement.clone();
    shared.sigma_bearing = global.measurement.sigma_bearing;
    shared.common_bearing = 0.0;
    assert_eq!(global.measurement, shared);
    // The independent σ_φ is the common model's marginal within 5 % (0.0256 against
    // √(0.0051² + 0.0262²) = 0.0267): the same residuals, fitted two ways.
    let m = &tracking.measurement;
    let marginal = m.sigma_bearing.hypot(m.common_bearing);
    assert!(
        (global.measurement.sigma_bearing / marginal - 1.0).abs() < 0.05,
        "{} vs {marginal}",
        global.measurement.sigma_bearing
    );
    assert_eq!(global.init.mode, mcl::run::InitMode::Global);
    assert!(global.filter.kld.is_some());
}

#[test]
fn tracking_accuracy_with_the_calibrated_config() {
    let Some(d) = dataset() else { return };
    let (mut pos, mut head, mut max) = (0.0, 0.0, 0.0);
    for seed in 1..=5 {
        let mut c = config();
        assert_eq!(c.filter.particles, 2000);
        c.seed = seed;
        let out = mcl::run::run(&d, &c, &mut |_, _| {}).unwrap();
        let a = out.summary.accuracy.unwrap();
        eprintln!("seed {seed}: {a:?}");
        // One seed's max is a tail statistic: over seeds 11–40, 4 of 30 lie above 0.45 m (3 of
        // 30 with the random streams before the eighteenth session's small chunks, which made
        // seeds 1–5 0.429–0.442 m); a diverging filter is metres off. So the target is checked
        // on the mean, and each seed against a bound a divergence cannot meet.
        assert!(a.max_position_error <= 0.5, "seed {seed}: {a:?}");
        pos += a.position_rmse / 5.0;
        head += a.heading_rmse / 5.0;
        max += a.max_position_error / 5.0;
    }
    // Seeds 1–5: max 0.433–0.459 m, mean 0.445 (seeds 11–40: mean 0.440; docs/accuracy.md).
    assert!(max <= 0.45, "mean max position error {max}");
    // Means 0.0851 m and 0.0494 rad (seeds 0.0484–0.0507 rad; seeds 11–40: 0.0824 m and
    // 0.0492 rad); before the small chunks 0.0823 m and 0.0491 rad; with independent bearings
    // (the previous config) 0.0854 m and 0.0504 rad, with Euclidean ranges 0.139 m and
    // 0.0555 rad. The position bound is the target with room for nothing else to slip
    // past; the heading bound is the target.
    assert!(pos <= 0.10, "mean position RMSE {pos}");
    assert!(head <= 0.05, "mean heading RMSE {head}");
}

/// Global localisation with `data/configs/mrclam_global.toml` (a uniform start over the
/// landmarks' bounding box grown by 1 m, KLD-sampling between 2,000 and 100,000 particles),
/// seeds 1–5. "Settled" = within 0.3 m of the truth at every frame of the next 10 s (so not a
/// passing crossing). The issue asks for < 0.3 m within 60 s: seeds 1–20 all settle within
/// 11.8 s (seeds 1–5: 1.3, 1.6, 11.8, 1.3, 1.3 s; docs/accuracy.md). So this checks every seed
/// of 1–5, with the bound.
#[test]
fn global_localisation_converges_within_60_s() {
    let Some(d) = dataset() else { return };
    let t_start = d.controls.time(0).unwrap();
    for seed in 1..=5 {
        let mut c = config_file("mrclam_global.toml");
        c.seed = seed;
        let out = mcl::run::run(&d, &c, &mut |_, _| {}).unwrap();
        let err: Vec<Option<f64>> = (0..out.track.len())
            .map(|i| {
                let r = &out.track[i];
                out.truth[i].map(|g| (r.x - g.x()).hypot(r.y - g.y()))
            })
            .collect();
        let t = |i: usize| out.track[i].t - t_start;
        // First frame from which every frame of the next 10 s is within 0.3 m.
        let settled = (0..out.track.len()).find(|&i| {
            (i..out.track.len())
                .take_while(|&j| t(j) <= t(i) + 10.0)
                .all(|j| err[j].is_some_and(|e| e < 0.3))
        });
        let t_conv = settled.map(t);
        eprintln!("global seed {seed}: within 0.3 m for 10 s from {t_conv:?} s into the run");
        let tc = t_conv.unwrap_or(f64::INFINITY);
        assert!(tc <= 60.0, "seed {seed}: not settled by 60 s ({t_conv:?})");
    }
}
