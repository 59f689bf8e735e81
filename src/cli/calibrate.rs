//! `mcl calibrate`: fit the noise, range bias, latency, sensor mount and odometry scale to a
//! dataset with ground truth and print a config to start from.

use anyhow::Context;
use mcl::run::calibrate::{CalibrateOptions, MotionChoice, bic_penalty, calibrate};
use std::path::PathBuf;

/// Fit a `mcl run` configuration to a dataset with ground truth (maximum likelihood of the
/// residuals) and print it as TOML.
#[derive(Debug, clap::Args)]
pub(crate) struct CalibrateArgs {
    /// The dataset, which must have ground truth.
    #[command(flatten)]
    input: super::args::DatasetArgs,
    /// A base TOML configuration: its unfitted keys (particles, growth law, ...) are kept.
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Merge consecutive frame intervals to at least this many seconds for the motion fit.
    #[arg(long, value_name = "SECONDS", default_value_t = 0.0)]
    window: f64,
    /// Keep the base config's latency instead of fitting it.
    #[arg(long)]
    no_latency: bool,
    /// Keep the base config's robot_from_sensor instead of fitting it.
    #[arg(long)]
    no_mount: bool,
    /// Keep the base config's motion.scale instead of fitting it.
    #[arg(long)]
    no_scale: bool,
    /// Also fit a separate turn-rate scale for right turns (motion.scale_right_turn).
    #[arg(long)]
    turn_asymmetry: bool,
    /// Also fit the time constant of a first-order lag between the velocity commands and the
    /// motion (motion.command_lag).
    #[arg(long)]
    command_lag: bool,
    /// The ranges are depths along the sensor's axis (sets measurement.range_kind = "depth"
    /// before the fit; a camera ranging by apparent size measures depth).
    #[arg(long)]
    depth_ranges: bool,
    /// The ranges are depths along the sensor's axis, modelled exactly (sets
    /// measurement.range_kind = "depth_exact": the model predicts the depth r̂ cos φ̂, and
    /// sigma_range and range_bias are fitted in depth).
    #[arg(long, conflicts_with = "depth_ranges")]
    depth_exact: bool,
    /// The motion model to fit: `odometry`, `velocity` (needs velocity commands), or `best`
    /// (fit both and keep the higher likelihood of the residuals).
    #[arg(long, value_enum, default_value_t = MotionArg::Odometry)]
    motion_model: MotionArg,
    /// Fit the motion model by a multi-horizon (composite) likelihood: besides the frame
    /// intervals, the residuals summed over the overlapping spans of consecutive intervals
    /// that last at least each of these horizons (seconds, comma-separated, each finite and
    /// above 0; e.g. `1,2,5,10,20,40`). Each span's variance is the sum of its intervals'.
    /// For command errors correlated over seconds, which a frame-to-frame fit sizes for the
    /// shortest horizon only, not for the long stretches of dead reckoning.
    #[arg(long, value_name = "SECONDS,...", value_delimiter = ',')]
    horizons: Vec<f64>,
    /// Also fit a bearing error common to the detections of a frame: after the geometry fit,
    /// the bearing noise is split into an independent part (measurement.sigma_bearing) and a
    /// part τ shared by a frame's detections (measurement.common_bearing), by maximum
    /// likelihood of the bearing residuals grouped by frame. Needs measurement.robust = 0.
    #[arg(long)]
    common_bearing: bool,
    /// Write the config here (atomically) instead of stdout.
    #[arg(long, value_name = "FILE")]
    out: Option<PathBuf>,
}

/// `--motion-model`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum MotionArg {
    Odometry,
    Velocity,
    Best,
}

/// Runs `mcl calibrate`.
pub(crate) fn run(a: CalibrateArgs) -> anyhow::Result<()> {
    let mut base = super::args::load_run_config(a.config.as_deref())?;
    if a.depth_ranges {
        base.measurement.range_kind = mcl::run::RangeKind::Depth;
    }
    if a.depth_exact {
        base.measurement.range_kind = mcl::run::RangeKind::DepthExact;
    }
    if !(a.window.is_finite() && a.window >= 0.0) {
        anyhow::bail!(
            "--window {}: must be a finite number of seconds ≥ 0",
            a.window
        );
    }
    if let Some(h) = a.horizons.iter().find(|h| !(h.is_finite() && **h > 0.0)) {
        anyhow::bail!("--horizons {h}: every horizon must be a finite number of seconds > 0");
    }
    let (dataset, source) = a
        .input
        .load()?
        .context("give a DATASET folder or --mrclam DIR --robot R")?;
    let options = CalibrateOptions {
        fit_latency: !a.no_latency,
        fit_mount: !a.no_mount,
        fit_scale: !a.no_scale,
        fit_turn_asymmetry: a.turn_asymmetry,
        fit_command_lag: a.command_lag,
        window: a.window,
        horizons: a.horizons.clone(),
        fit_common_bearing: a.common_bearing,
        motion_model: match a.motion_model {
            MotionArg::Odometry => MotionChoice::Odometry,
            MotionArg::Velocity => MotionChoice::Velocity,
            MotionArg::Best => MotionChoice::Best,
        },
    };
    let c = calibrate(&dataset, &base, &options)
        .with_context(|| format!("mcl calibrate on {}", dataset.name))?;
    let m = &c.measurement;
    let mo = &c.motion;
    let mut text = String::new();
    let mut line = |s: String| {
        text.push_str("# ");
        text.push_str(&s);
        text.push('\n');
    };
    line(format!(
        "Fitted by `mcl calibrate {source} --window {}{}{}{}{}{}{}{}` on {}",
        a.window,
        match a.motion_model {
            MotionArg::Odometry => "",
            MotionArg::Velocity => " --motion-model velocity",
            MotionArg::Best => " --motion-model best",
        },
        if a.depth_ranges {
            " --depth-ranges"
        } else {
            ""
        },
        if a.depth_exact { " --depth-exact" } else { "" },
        if a.turn_asymmetry {
            " --turn-asymmetry"
        } else {
            ""
        },
        if a.command_lag { " --command-lag" } else { "" },
        if a.horizons.is_empty() {
            String::new()
        } else {
            let h: Vec<String> = a.horizons.iter().map(f64::to_string).collect();
            format!(" --horizons {}", h.join(","))
        },
        if a.common_bearing {
            " --common-bearing"
        } else {
            ""
        },
        dataset.name
    ));
    line(format!(
        "measurement: {} detections, mean log-likelihood {:.4}{}",
        m.detections,
        m.mean_log_likelihood,
        if m.common_bearing.is_some() {
            " (common bearing model)"
        } else {
            ""
        }
    ));
    if base.measurement.range_kind == mcl::run::RangeKind::Depth {
        line(format!(
            "  of the readings as recorded (depth, bearing; with the Jacobian of the conversion): {:.4}",
            m.readings_log_likelihood
        ));
    }
    if let Some(cb) = &m.common_bearing {
        line(format!(
            "  common bearing: σ_φ {:.4} rad independent, τ {:.4} rad common to a frame \
             ({} frames, {} with 2+ detections)",
            cb.sigma_bearing, cb.common_bearing, cb.frames, cb.multi_detection_frames
        ));
        line(format!(
            "  independent bearings (σ_φ {:.4} rad): mean log-likelihood {:.4}; \
             log-likelihood ratio common / independent {:.1} nats (1 parameter)",
            cb.independent_sigma_bearing,
            cb.independent_mean_log_likelihood,
            cb.log_likelihood_ratio
        ));
    }
    line(format!(
        "  range residual quantiles 5/25/50/75/95 % (m): {}",
        fmt5(&m.range_residual_quantiles)
    ));
    line(format!(
        "  bearing residual quantiles 5/25/50/75/95 % (rad): {}",
        fmt5(&m.bearing_residual_quantiles)
    ));
    for f in &c.motion_candidates {
        line(format!(
            "motion ({:?}): {} intervals, {} parameters, mean log-likelihood {:.4}, BIC / 2n {:.4}{}",
            f.model,
            f.intervals,
            f.parameters,
            f.mean_log_likelihood,
            bic_penalty(f) - f.mean_log_likelihood,
            if f == mo && c.motion_candidates.len() > 1 {
                " (chosen)"
            } else {
                ""
            }
        ));
        for h in &f.horizons {
            line(format!(
                "  horizon {} s: {} spans, mean log-likelihood {:.4}, mean z² (e_t, e_θ) {:.2}, {:.2}",
                h.horizon, h.spans, h.mean_log_likelihood, h.mean_squared_z[0], h.mean_squared_z[1]
            ));
        }
    }
    text.push_str(&c.config.to_toml());
    match &a.out {
        Some(p) => mcl_data::write_atomically(p, text.as_bytes())
            .with_context(|| format!("--out {}", p.display()))?,
        None => out!("{text}"),
    }
    Ok(())
}

fn fmt5(q: &[f64; 5]) -> String {
    q.iter()
        .map(|v| format!("{v:+.4}"))
        .collect::<Vec<_>>()
        .join(" ")
}
