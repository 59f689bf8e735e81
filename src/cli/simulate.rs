//! `mcl simulate SCENARIO.toml --out DIR [--seed S]`: a scenario becomes a native dataset.

use anyhow::Context;
use std::path::PathBuf;

/// Simulate a scenario into a dataset folder (native format, with ground truth).
#[derive(Debug, clap::Args)]
pub(crate) struct SimulateArgs {
    /// The scenario file (TOML; see the mcl-sim documentation for the format).
    #[arg(value_name = "SCENARIO.toml")]
    scenario: PathBuf,
    /// The output folder (created if missing; its dataset files are replaced).
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// Override the scenario's seed.
    #[arg(long, value_name = "S")]
    seed: Option<u64>,
}

/// Runs `mcl simulate`. The whole dataset is simulated in memory first and each file is then
/// written to a temporary name and renamed, so a failure leaves nothing half-written.
pub(crate) fn run(args: SimulateArgs) -> anyhow::Result<()> {
    let text = std::fs::read_to_string(&args.scenario)
        .with_context(|| format!("SCENARIO {}: cannot read it", args.scenario.display()))?;
    let mut scenario = mcl_sim::Scenario::from_toml_str(&text)
        .with_context(|| format!("SCENARIO {}", args.scenario.display()))?;
    if let Some(seed) = args.seed {
        scenario = scenario.with_seed(seed);
    }
    let dataset = mcl_sim::simulate(&scenario)
        .with_context(|| format!("SCENARIO {}", args.scenario.display()))?;
    mcl_data::write_native(&dataset, &args.out)
        .with_context(|| format!("--out {}: cannot write the dataset", args.out.display()))?;
    let s = dataset.summary();
    outln!(
        "wrote {} (seed {}): {} landmarks, {} {} controls, {} frames with {} detections, {} ground-truth poses, {:.1} s",
        args.out.display(),
        scenario.seed,
        s.landmarks,
        s.controls.count,
        s.controls_kind,
        s.frames.count,
        s.detections,
        s.ground_truth.map_or(0, |g| g.count),
        scenario.duration,
    );
    Ok(())
}
