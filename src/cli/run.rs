//! `mcl run`: localise a robot over a recorded or simulated dataset, report the accuracy and
//! draw it.

use anyhow::Context;
use mcl::run::{InitMode, MAX_PARTICLES, MAX_THREADS, MotionKind, RunConfig};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// The bundled default dataset, relative to the repository root.
const DEFAULT_DATASET: &str = "data/datasets/default";

/// Where the track goes without --out.
const DEFAULT_OUT: &str = "out/track.csv";

/// Localise a robot over a dataset and report the estimate track and its accuracy.
///
/// With no arguments it runs the bundled default scenario (`data/datasets/default`).
#[derive(Debug, Default, clap::Args)]
pub(crate) struct RunArgs {
    /// The dataset (default: the bundled scenario).
    #[command(flatten)]
    input: super::args::DatasetArgs,
    /// A TOML configuration (see --print-config for every key and its default).
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Print the full effective configuration as TOML and exit.
    #[arg(long)]
    print_config: bool,
    /// Particle count, 1 to 100,000,000 (overrides filter.particles).
    #[arg(long, value_name = "N")]
    particles: Option<usize>,
    /// Seed (overrides seed).
    #[arg(long, value_name = "S")]
    seed: Option<u64>,
    /// Worker threads, 0 = one per core, at most 1024 (overrides threads).
    #[arg(long, value_name = "T")]
    threads: Option<usize>,
    /// Resampling scheme: multinomial, stratified, systematic or residual.
    #[arg(long, value_name = "SCHEME")]
    resampler: Option<String>,
    /// Motion model: odometry or velocity (overrides motion.model; give matching --config alphas).
    #[arg(long, value_name = "MODEL")]
    motion: Option<String>,
    /// Global localisation from a uniform start (overrides init.mode).
    #[arg(long)]
    global: bool,
    /// Where to write the estimate track CSV [default: out/track.csv].
    #[arg(long, value_name = "FILE")]
    out: Option<PathBuf>,
    /// Also write the summary as JSON.
    #[arg(long, value_name = "FILE")]
    summary_json: Option<PathBuf>,
    /// Draw landmarks, ground truth, the estimate and particle clouds (.svg or .png).
    #[arg(long, value_name = "FILE")]
    plot: Option<PathBuf>,
    /// No progress bar.
    #[arg(long, short)]
    quiet: bool,
}

/// The effective configuration: defaults, then the file, then the flags.
fn effective_config(a: &RunArgs) -> anyhow::Result<RunConfig> {
    let mut c = super::args::load_run_config(a.config.as_deref())?;
    if let Some(n) = a.particles {
        if n == 0 || n > MAX_PARTICLES {
            anyhow::bail!("--particles {n}: must be in 1..={MAX_PARTICLES}");
        }
        c.filter.particles = n;
    }
    if let Some(s) = a.seed {
        c.seed = s;
    }
    if let Some(t) = a.threads {
        if t > MAX_THREADS {
            anyhow::bail!("--threads {t}: must be in 0..={MAX_THREADS} (0 = one per core)");
        }
        c.threads = t;
    }
    if let Some(r) = &a.resampler {
        c.filter.resampler = r.clone();
    }
    if let Some(m) = &a.motion {
        c.motion.model = match m.as_str() {
            "odometry" => MotionKind::Odometry,
            "velocity" => MotionKind::Velocity,
            other => anyhow::bail!("--motion {other:?}: expected odometry or velocity"),
        };
    }
    if a.global {
        c.init.mode = InitMode::Global;
    }
    c.validate()
        .context("the effective configuration (after the flags)")?;
    Ok(c)
}

/// The bundled dataset: under the current directory when run from the repository, else next
/// to the sources this binary was built from.
fn default_dataset() -> PathBuf {
    let here = Path::new(DEFAULT_DATASET);
    if here.join("manifest.toml").is_file() {
        return here.to_path_buf();
    }
    Path::new(env!("CARGO_MANIFEST_DIR")).join(DEFAULT_DATASET)
}

/// Runs `mcl run`.
pub(crate) fn run(a: RunArgs) -> anyhow::Result<()> {
    let config = effective_config(&a)?;
    if a.print_config {
        out!("{}", config.to_toml());
        return Ok(());
    }
    for (flag, path) in [
        ("--plot", a.plot.as_ref()),
        ("--summary-json", a.summary_json.as_ref()),
    ] {
        if let Some(p) = path {
            check_parent(flag, p)?;
        }
    }
    let out = a.out.clone().unwrap_or_else(|| PathBuf::from(DEFAULT_OUT));
    check_parent("--out", &out)?;
    // Two outputs at one path: the later write replaced the earlier one without a word.
    let outputs = [
        ("--out", Some(&out)),
        ("--summary-json", a.summary_json.as_ref()),
        ("--plot", a.plot.as_ref()),
    ];
    for (i, (f1, p1)) in outputs.iter().enumerate() {
        for (f2, p2) in &outputs[i + 1..] {
            if let (Some(p1), Some(p2)) = (p1, p2)
                && p1 == p2
            {
                anyhow::bail!("{f1} and {f2} name the same file {}", p1.display());
            }
        }
    }
    let plot_format = match &a.plot {
        Some(p) => Some(mcl::run::PlotFormat::from_path(p).context("--plot")?),
        None => None,
    };
    let dataset = match a.input.load()? {
        Some((d, _)) => d,
        None => {
            let dir = default_dataset();
            mcl_data::read_native(&dir).with_context(|| {
                format!(
                    "the bundled default dataset {} cannot be read",
                    dir.display()
                )
            })?
        }
    };
    let bar = indicatif::ProgressBar::hidden();
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} frames {elapsed}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let started = Instant::now();
    let quiet = a.quiet;
    let mut shown = false;
    let mut progress = |done: usize, total: usize| {
        if quiet {
            return;
        }
        // Only runs that take longer than a second get a bar.
        if !shown && started.elapsed() > Duration::from_secs(1) {
            bar.set_draw_target(indicatif::ProgressDrawTarget::stderr());
            bar.set_length(total as u64);
            shown = true;
        }
        if shown {
            bar.set_position(done as u64);
        }
    };
    let output = mcl::run::run(&dataset, &config, &mut progress).context("mcl run")?;
    bar.finish_and_clear();
    mcl_data::write_atomically(&out, mcl::run::track_csv(&output.track).as_bytes())
        .with_context(|| format!("--out {}", out.display()))?;
    if let Some(p) = &a.summary_json {
        mcl_data::write_atomically(p, mcl::run::summary_json(&output.summary).as_bytes())
            .with_context(|| format!("--summary-json {}", p.display()))?;
    }
    if let (Some(p), Some(format)) = (&a.plot, plot_format) {
        let bytes = mcl::run::plot(&dataset, &output, format)
            .with_context(|| format!("--plot {}", p.display()))?;
        mcl_data::write_atomically(p, &bytes).with_context(|| format!("--plot {}", p.display()))?;
    }
    out!("{}", mcl::run::summary_text(&output.summary));
    outln!("track             {}", out.display());
    Ok(())
}

/// Creates the parent folder of an output file if needed.
fn check_parent(flag: &str, path: &Path) -> anyhow::Result<()> {
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent).with_context(|| {
            format!(
                "{flag} {}: cannot create {}",
                path.display(),
                parent.display()
            )
        })?;
    }
    Ok(())
}
