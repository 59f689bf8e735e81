//! Real data: `mcl run` with `data/configs/mrclam.toml` on UTIAS MRCLAM Dataset 7, Robot 1, read
//! through `MCL_DATA_DIR` (the folder that holds `utias-mrclam/MRCLAM_Dataset7`). Without it
//! each test prints `SKIPPED: MCL_DATA_DIR not set` and returns.
//!
//! The targets are position RMSE ≤ 0.13 m, heading RMSE ≤ 0.05 rad, max ≤ 0.45 m.
//! The calibrated config does NOT reach them (docs/accuracy.md: 0.134–0.142 m, 0.055–0.057
//! rad, 0.47–0.52 m over seeds 1–5); the bounds below pin what it does reach, with margin
//! for seed-to-seed spread, so a regression (or a model change that helps) shows.

use mcl::run::RunConfig;
use std::path::PathBuf;

fn dataset() -> Option<mcl_data::Dataset> {
    let Some(root) = std::env::var_os("MCL_DATA_DIR") else {
        eprintln!("SKIPPED: MCL_DATA_DIR not set");
        return None;
    };
    let dir = PathBuf::from(root)
        .join("utias-mrclam")
        .join("MRCLAM_Dataset7");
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
/// start and KLD-sampling: the copies must not drift apart. Needs no data.
#[test]
fn the_global_config_shares_the_calibrated_models() {
    let (tracking, global) = (config(), config_file("mrclam_global.toml"));
    assert_eq!(global.motion, tracking.motion);
    assert_eq!(global.measurement, tracking.measurement);
    assert_eq!(global.init.mode, mcl::run::InitMode::Global);
    assert!(global.filter.kld.is_some());
}

#[test]
fn tracking_accuracy_with_the_calibrated_config() {
    let Some(d) = dataset() else { return };
    let c = config();
    assert_eq!(c.filter.particles, 2000);
    let out = mcl::run::run(&d, &c, &mut |_, _| {}).unwrap();
    let a = out.summary.accuracy.unwrap();
    eprintln!("{a:?}");
    // Seeds 1–5 gave RMSE 0.134–0.142 m, heading 0.055–0.057 rad, max 0.47–0.52 m
    // (docs/accuracy.md); the default config gives 0.154 m, 0.071 rad, 0.487 m.
    assert!(a.position_rmse <= 0.145, "{a:?}");
    assert!(a.heading_rmse <= 0.06, "{a:?}");
    assert!(a.max_position_error <= 0.55, "{a:?}");
}

/// Global localisation with `data/configs/mrclam_global.toml` (a uniform start over the
/// landmarks' bounding box grown by 1 m, KLD-sampling between 2,000 and 100,000 particles),
/// seeds 1–5. "Settled" = within 0.3 m of the truth at every frame of the next 10 s (so not a
/// passing crossing). The issue asks for < 0.3 m within 60 s: seeds 1–5 settle at 49.1, 1.3,
/// 10.1, 11.8 and 1.3 s, and seeds 6–20 all by 49.1 s (docs/accuracy.md). 49.1 s is when the
/// first far landmarks come into view after a 32 s stretch without detections, so the bound
/// has no slack to give: every seed must settle within 60 s.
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
