//! `mcl data info`: what a dataset holds (counts, time spans, rates) and what a reader skipped.

use anyhow::Context;
use mcl_data::{Dataset, MrclamReport, StreamStats, Summary};
use std::fmt::Write as _;
use std::path::PathBuf;

/// Inspect datasets.
#[derive(Debug, clap::Args)]
pub(crate) struct DataArgs {
    #[command(subcommand)]
    command: DataCommand,
}

#[derive(Debug, clap::Subcommand)]
enum DataCommand {
    /// Print counts, time spans, rates and what was skipped and why.
    ///
    /// `mcl data info DIR` reads a native dataset folder (manifest.toml + CSV files);
    /// `mcl data info --mrclam DIR --robot R` reads robot R of an MRCLAM dataset folder.
    Info(InfoArgs),
}

#[derive(Debug, clap::Args)]
struct InfoArgs {
    /// A native dataset folder (with manifest.toml).
    #[arg(
        value_name = "DIR",
        required_unless_present = "mrclam",
        conflicts_with = "mrclam"
    )]
    dir: Option<PathBuf>,
    /// An MRCLAM dataset folder (e.g. .../MRCLAM_Dataset7); needs --robot.
    #[arg(long, value_name = "DIR", requires = "robot")]
    mrclam: Option<PathBuf>,
    /// Which robot of the MRCLAM folder to read (1 to 5).
    #[arg(long, value_name = "R", requires = "mrclam", value_parser = clap::value_parser!(u8).range(1..=5))]
    robot: Option<u8>,
}

/// Runs `mcl data ...`.
pub(crate) fn run(args: DataArgs) -> anyhow::Result<()> {
    match args.command {
        DataCommand::Info(a) => info(a),
    }
}

fn info(a: InfoArgs) -> anyhow::Result<()> {
    let text = match (a.mrclam, a.dir) {
        (Some(dir), _) => {
            let robot = a.robot.context("--mrclam needs --robot R (1 to 5)")?;
            let (d, report) = mcl_data::read_mrclam(&dir, robot).with_context(|| {
                format!("--mrclam {}: cannot read robot {robot}", dir.display())
            })?;
            describe(&d, Some(&report))
        }
        (None, Some(dir)) => {
            if let Some(r) = a.robot {
                anyhow::bail!(
                    "--robot {r} applies only with --mrclam DIR; DIR {} is a native folder, \
                     which holds one robot",
                    dir.display()
                );
            }
            let d = mcl_data::read_native(&dir)
                .with_context(|| format!("DIR {}: cannot read the dataset", dir.display()))?;
            describe(&d, None)
        }
        (None, None) => anyhow::bail!("give a dataset folder DIR, or --mrclam DIR --robot R"),
    };
    out!("{text}");
    Ok(())
}

fn stream_line(out: &mut String, label: &str, s: &StreamStats, unit: &str) {
    let _ = write!(out, "{label}: {} {unit}", s.count);
    if let (Some(first), Some(last), Some(span)) = (s.first, s.last, s.span()) {
        let _ = write!(out, ", t {first:.3} .. {last:.3} s (span {span:.3} s)");
    }
    if let Some(rate) = s.mean_rate() {
        let _ = write!(out, ", mean rate {rate:.2} Hz");
    }
    if let (Some(median), Some(max)) = (s.median_step, s.max_step) {
        let _ = write!(out, ", median step {median:.3} s, longest step {max:.3} s");
    }
    out.push('\n');
}

/// The report `mcl data info` prints.
fn describe(d: &Dataset, report: Option<&MrclamReport>) -> String {
    let s: Summary = d.summary();
    let mut out = String::new();
    let _ = writeln!(out, "dataset: {}", d.name);
    let _ = writeln!(
        out,
        "t0: {} s (absolute; the times below are relative to it)",
        d.t0
    );
    let _ = writeln!(out, "landmarks: {}", s.landmarks);
    stream_line(
        &mut out,
        &format!("controls ({})", s.controls_kind),
        &s.controls,
        "records",
    );
    stream_line(&mut out, "measurement frames", &s.frames, "frames");
    let _ = writeln!(
        out,
        "detections: {} ({} frames without any)",
        s.detections, s.empty_frames
    );
    match &s.ground_truth {
        Some(g) => stream_line(&mut out, "ground truth", g, "poses"),
        None => out.push_str("ground truth: none\n"),
    }
    match report {
        Some(r) => {
            out.push_str("MRCLAM reader:\n");
            for line in r.to_string().lines().skip(1) {
                out.push_str(line);
                out.push('\n');
            }
        }
        None => out.push_str(
            "skipped: nothing (the native reader skips nothing; any anomaly is an error)\n",
        ),
    }
    out
}
