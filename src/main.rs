//! The `mcl` command-line tool.
//!
//! Each subcommand lives in its own module under `src/cli/`. Every error, whether clap rejects a
//! flag or a subcommand rejects a value or a file, is printed to stderr with what was wrong and
//! where, and the process exits with code 2.

mod cli;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// Monte Carlo localization for 2-D wheeled robots among point landmarks.
#[derive(Debug, Parser)]
#[command(name = "mcl", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Localise a robot over a dataset: `mcl run [DATASET | --mrclam DIR --robot R] [--config FILE]`.
    /// With no arguments (and with no subcommand at all) it runs the bundled default scenario.
    Run(cli::run::RunArgs),
    /// Log-likelihood of one landmark measurement: `mcl likelihood --pose 0,0,0 --landmark 3,4
    /// --measurement 5,0.93 --sigmas 0.1,0.05` (sigmas are standard deviations).
    Likelihood(cli::likelihood::LikelihoodArgs),
    /// Draw from the models: `mcl sample motion --model velocity|odometry|... ` (CSV or JSON).
    Sample(cli::sample::SampleArgs),
    /// Inspect datasets: `mcl data info DIR`, `mcl data info --mrclam DIR --robot R`.
    Data(cli::data::DataArgs),
    /// Simulate a scenario into a dataset: `mcl simulate SCENARIO.toml --out DIR [--seed S]`.
    Simulate(cli::simulate::SimulateArgs),
    /// Resample a weight vector: `mcl resample --scheme systematic --weights 0.2,0.5,0.3 --trials 5`.
    Resample(cli::resample::ResampleArgs),
    /// Fit a run config to a dataset with ground truth: `mcl calibrate --mrclam DIR --robot R`.
    Calibrate(cli::calibrate::CalibrateArgs),
    /// Time the full MCL step on synthetic data: `mcl bench [--particles 1000,1000000]
    /// [--landmarks 6] [--threads 1,2] [--steps 20] [--rounds 1] [--json]`.
    Bench(cli::bench::BenchArgs),
}

fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Some(Command::Likelihood(args)) => cli::likelihood::run(&args),
        Some(Command::Sample(args)) => cli::sample::run(args),
        // `mcl` alone runs the main job on the bundled default scenario.
        None => cli::run::run(cli::run::RunArgs::default()),
        Some(Command::Run(args)) => cli::run::run(args),
        Some(Command::Data(args)) => cli::data::run(args),
        Some(Command::Simulate(args)) => cli::simulate::run(args),
        Some(Command::Resample(args)) => cli::resample::run(args),
        Some(Command::Calibrate(args)) => cli::calibrate::run(args),
        Some(Command::Bench(args)) => cli::bench::run(args),
    }
}

fn main() -> ExitCode {
    // A closed stdout (`mcl resample … | head -1`) ends the process quietly, as it does every
    // Unix tool, instead of the panic of a `print!` whose write failed with a broken pipe.
    #[cfg(unix)]
    // SAFETY: called first, before any thread is started; SIG_DFL is a valid action for
    // SIGPIPE, and nothing in this program installs a handler of its own.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            // clap prints --help and --version to stdout (exit 0); usage errors to stderr (exit 2).
            let _ = e.print();
            return ExitCode::from(if e.use_stderr() { 2 } else { 0 });
        }
    };
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(2)
        }
    }
}
