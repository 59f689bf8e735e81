//! `mcl sample …`: draw from the project's models.
//!
//! `mcl sample motion` samples one motion step of any of the five motion models (CSV
//! `x,y,theta`), or with `--linearized` prints the propagated Gaussian as JSON. The group is
//! built so that a sibling (`measurement`, `pose`) is one more variant of [`SampleCommand`], one
//! more arm in [`run`] and its own function, like [`motion`].
//!
//! Every number is range-checked up front (lengths, speeds, times, coefficients and variances
//! |v| ≤ [`crate::cli::args::MAX_MAGNITUDE`], angles and ω·Δt |v| ≤ [`crate::cli::args::MAX_ANGLE`] rad), and the
//! output is checked to be finite before anything is printed; an option that does not apply to
//! the chosen model is an error.

use crate::cli::args::{FloatList, Quantity, check_value, num};
use crate::cli::sample_measurement::{check_n, pose_named};
use anyhow::{Context, bail};
use mcl_geometry::{DMat3, DVec3, Pose2, PoseGaussian};
use mcl_sampling::{
    FreePoint2, MotionModel, OdometryControl, OdometryModel, OmniControl, OmniPose, PointControl,
    UnicycleEuler, VarianceGrowth, VelocityControl, VelocityModel,
};
use std::fmt::Write as _;
use std::path::PathBuf;

/// Draw samples from the project's models.
#[derive(Debug, clap::Args)]
pub(crate) struct SampleArgs {
    #[command(subcommand)]
    command: SampleCommand,
}

/// The `mcl sample` subcommands; add a sibling as one more variant here and one arm in [`run`].
#[derive(Debug, clap::Subcommand)]
enum SampleCommand {
    /// Sample one motion step: CSV `x,y,theta` on stdout, or the linearised Gaussian as JSON.
    ///
    /// Examples:
    ///   mcl sample motion --model velocity --alphas 0.01,0.01,0.01,0.01,0.01,0.01
    ///       --pose 0,0,0 --control 1,0.5 --dt 1 -n 1000 --seed 1 --plot cloud.svg
    ///   mcl sample motion --model odometry --alphas 0.01,0.01,0.01,0.01
    ///       --odom-from 0,0,0 --odom-to 0.3,0.1,0.4 --linearized --cov 1e-4,1e-4,1e-4
    Motion(MotionArgs),
    /// Sample range-bearing measurements of a landmark: CSV `range,bearing[,signature]`.
    ///
    /// The range is r̂ + N(0, σ_r²), as in the book, not truncated: a landmark within a few σ_r
    /// of the sensor gives some negative ranges. A landmark at the sensor's position has no
    /// bearing and is an error.
    ///
    /// Example:
    ///   mcl sample measurement --pose 0,0,0 --landmark 3,4 --sigmas 0.1,0.05 -n 1000 --seed 1
    Measurement(crate::cli::sample_measurement::MeasurementArgs),
    /// Sample robot poses from one landmark measurement (Table 6.5): CSV `x,y,theta`.
    ///
    /// Example:
    ///   mcl sample pose --landmark 3,4 --measurement 5,0.3 --sigmas 0.1,0.05 -n 1000 --seed 1
    Pose(crate::cli::sample_measurement::PoseArgs),
}

/// Runs `mcl sample …`.
pub(crate) fn run(args: SampleArgs) -> anyhow::Result<()> {
    match args.command {
        SampleCommand::Motion(a) => motion(a),
        SampleCommand::Measurement(a) => crate::cli::sample_measurement::run_measurement(&a),
        SampleCommand::Pose(a) => crate::cli::sample_measurement::run_pose(&a),
    }
}

/// The five motion models.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum ModelKind {
    /// Free 2-D point, eq. 7–10: --control vx,vy; --noise state --R rx,ry or action --M mx,my.
    Point,
    /// Omnidirectional pose, eq. 11: --control vx,vy,omega; --R or --M with 3 values.
    Omni,
    /// Euler unicycle, eq. 15: --control v,omega; --M mv,mw (action) or --R rx,ry,rt (state).
    Euler,
    /// Velocity (arc) model, Table 5.3: --control v,omega; --alphas a1,…,a6.
    Velocity,
    /// Odometry model, Table 5.6: --odom-from, --odom-to; --alphas a1,…,a4.
    Odometry,
}

/// Where additive Gaussian noise enters (point, omni, euler).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum NoiseKind {
    /// In the state: give the diagonal of R with --R.
    State,
    /// In the action (control): give the diagonal of M with --M.
    Action,
}

/// Variance growth of the odometry model.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum GrowthKind {
    /// The book's variance ∝ step² (default).
    Quadratic,
    /// Variance ∝ step length (update-rate invariant).
    Linear,
}

/// The options of `mcl sample motion`.
///
/// Accepted ranges: positions, speeds, --dt, alphas and variances |v| ≤ 1e9; angles, and the
/// heading change ω·Δt of a control, |v| ≤ 1e6 rad.
#[derive(Debug, clap::Args)]
struct MotionArgs {
    /// Which motion model.
    #[arg(long, value_enum)]
    model: ModelKind,
    /// Noise coefficients of variances: 6 for velocity (α1..α6), 4 for odometry (α1..α4);
    /// each in [0, 1e9].
    #[arg(long, value_name = "A1,A2,...", allow_hyphen_values = true)]
    alphas: Option<FloatList>,
    /// Start pose (m, m, rad); |x|, |y| ≤ 1e9, |θ| ≤ 1e6.
    #[arg(
        long,
        value_name = "X,Y,THETA",
        default_value = "0,0,0",
        allow_hyphen_values = true
    )]
    pose: FloatList,
    /// Control: v,omega (velocity, euler), vx,vy,omega (omni), vx,vy (point); each |v| ≤ 1e9
    /// and the heading change |omega·dt| ≤ 1e6 rad.
    #[arg(long, value_name = "U1,U2[,U3]", allow_hyphen_values = true)]
    control: Option<FloatList>,
    /// Previous odometry pose (odometry model); |x|, |y| ≤ 1e9, |θ| ≤ 1e6.
    #[arg(long, value_name = "X,Y,THETA", allow_hyphen_values = true)]
    odom_from: Option<FloatList>,
    /// Current odometry pose (odometry model); |x|, |y| ≤ 1e9, |θ| ≤ 1e6.
    #[arg(long, value_name = "X,Y,THETA", allow_hyphen_values = true)]
    odom_to: Option<FloatList>,
    /// Time step (s), in (0, 1e9]; default 1. Not for the odometry model (an error there).
    #[arg(long, allow_hyphen_values = true)]
    dt: Option<f64>,
    /// Number of samples, 1 to 10,000,000 (not with --linearized, which draws none).
    #[arg(short = 'n', default_value_t = 1000, conflicts_with = "linearized")]
    n: usize,
    /// RNG seed (Xoshiro256++); the same seed gives the same samples (not with --linearized).
    #[arg(long, default_value_t = 0, conflicts_with = "linearized")]
    seed: u64,
    /// Where the noise enters (point, omni, euler; default action).
    #[arg(long, value_enum)]
    noise: Option<NoiseKind>,
    /// Diagonal of the state noise covariance R (variances, each in [0, 1e9]), with --noise
    /// state.
    #[arg(long = "R", value_name = "R1,R2[,R3]", allow_hyphen_values = true)]
    r: Option<FloatList>,
    /// Diagonal of the action noise covariance M (variances, each in [0, 1e9]), with --noise
    /// action.
    #[arg(long = "M", value_name = "M1,M2[,M3]", allow_hyphen_values = true)]
    m: Option<FloatList>,
    /// Odometry variance growth (odometry model only; default quadratic).
    #[arg(long, value_enum)]
    growth: Option<GrowthKind>,
    /// Print the linearised propagation `{"mean":[x,y,theta],"cov":[[…],[…],[…]]}` instead of
    /// samples.
    #[arg(long)]
    linearized: bool,
    /// Diagonal of the start covariance for --linearized (variances, each in [0, 1e9]; default
    /// zero).
    #[arg(
        long,
        value_name = "VX,VY,VT",
        requires = "linearized",
        allow_hyphen_values = true
    )]
    cov: Option<FloatList>,
    /// Also draw the sample cloud over the start pose as an SVG file (the name must end in
    /// `.svg`; no other format is written).
    #[arg(long, value_name = "FILE.svg", conflicts_with = "linearized")]
    plot: Option<PathBuf>,
}

/// `mcl sample motion`.
fn motion(a: MotionArgs) -> anyhow::Result<()> {
    let start = pose_named(&a.pose, "--pose")?;
    if !a.linearized {
        check_n(a.n)?;
    }
    reject_unused(&a)?;
    let dt = a.dt.unwrap_or(1.0);
    if let Some(dt) = a.dt {
        check_value("--dt", dt, Quantity::Magnitude)?;
    }
    match a.model {
        ModelKind::Velocity => {
            let alpha = alphas::<6>(&a)?;
            let model = VelocityModel::new(alpha).with_context(|| flag("--alphas", &a.alphas))?;
            let [v, w] = control::<2>(&a, "v,omega")?;
            let u = velocity_control(v, w, dt)?;
            emit(&model, &u, start, &a)
        }
        ModelKind::Odometry => {
            let alpha = alphas::<4>(&a)?;
            let growth = match a.growth.unwrap_or(GrowthKind::Quadratic) {
                GrowthKind::Quadratic => VarianceGrowth::Quadratic,
                GrowthKind::Linear => VarianceGrowth::Linear,
            };
            let model = OdometryModel::with_growth(alpha, growth)
                .with_context(|| flag("--alphas", &a.alphas))?;
            let from = odom_pose(&a.odom_from, "--odom-from")?;
            let to = odom_pose(&a.odom_to, "--odom-to")?;
            emit(&model, &OdometryControl::from_poses(&from, &to), start, &a)
        }
        ModelKind::Euler => {
            let model = match a.noise.unwrap_or(NoiseKind::Action) {
                NoiseKind::Action => UnicycleEuler::with_action_noise(diag::<2>(&a.m, "--M")?),
                NoiseKind::State => UnicycleEuler::with_state_noise(diag::<3>(&a.r, "--R")?),
            }
            .context("noise")?;
            let [v, w] = control::<2>(&a, "v,omega")?;
            emit(&model, &velocity_control(v, w, dt)?, start, &a)
        }
        ModelKind::Omni => {
            let model = match a.noise.unwrap_or(NoiseKind::Action) {
                NoiseKind::Action => OmniPose::with_action_noise(diag::<3>(&a.m, "--M")?),
                NoiseKind::State => OmniPose::with_state_noise(diag::<3>(&a.r, "--R")?),
            }
            .context("noise")?;
            let [vx, vy, w] = control::<3>(&a, "vx,vy,omega")?;
            let u = OmniControl::new(vx, vy, w, dt).map_err(|e| control_error(e, &a))?;
            emit(&model, &u, start, &a)
        }
        ModelKind::Point => {
            let model = match a.noise.unwrap_or(NoiseKind::Action) {
                NoiseKind::Action => FreePoint2::with_action_noise(diag::<2>(&a.m, "--M")?),
                NoiseKind::State => FreePoint2::with_state_noise(diag::<2>(&a.r, "--R")?),
            }
            .context("noise")?;
            let [vx, vy] = control::<2>(&a, "vx,vy")?;
            let u = PointControl::new(vx, vy, dt).map_err(|e| control_error(e, &a))?;
            emit(&model, &u, start, &a)
        }
    }
}

/// Flags that do not apply to the chosen model are errors, not silently ignored.
fn reject_unused(a: &MotionArgs) -> anyhow::Result<()> {
    let uses_alphas = matches!(a.model, ModelKind::Velocity | ModelKind::Odometry);
    let name = format!("{:?}", a.model).to_lowercase();
    if uses_alphas && a.noise.is_some() {
        bail!(
            "--noise does not apply to --model {name} (its noise is set by --alphas; --noise is \
             for point, omni and euler)"
        );
    }
    if a.growth.is_some() && a.model != ModelKind::Odometry {
        bail!(
            "--growth applies only to --model odometry (the variance growth of its odometry \
             increments), not to --model {name}"
        );
    }
    if a.dt.is_some() && a.model == ModelKind::Odometry {
        bail!(
            "--dt does not apply to --model odometry (its control is the pose pair \
             --odom-from/--odom-to, with no time step)"
        );
    }
    if let Some(path) = &a.plot {
        let svg = path
            .extension()
            .and_then(|e| e.to_str())
            .is_some_and(|e| e.eq_ignore_ascii_case("svg"));
        if !svg {
            bail!(
                "--plot {}: the cloud is written as SVG only; give a file name ending in .svg",
                path.display()
            );
        }
    }
    if uses_alphas {
        for (given, f) in [(a.r.is_some(), "--R"), (a.m.is_some(), "--M")] {
            if given {
                bail!("{f} does not apply to --model {name} (it takes --alphas)");
            }
        }
    } else if a.alphas.is_some() {
        bail!("--alphas does not apply to --model {name} (it takes --noise with --R or --M)");
    }
    if a.model == ModelKind::Odometry {
        if a.control.is_some() {
            bail!(
                "--control does not apply to --model odometry (it takes --odom-from and --odom-to)"
            );
        }
    } else if a.odom_from.is_some() || a.odom_to.is_some() {
        bail!("--odom-from/--odom-to apply only to --model odometry");
    }
    match a.noise.unwrap_or(NoiseKind::Action) {
        NoiseKind::State if a.m.is_some() => bail!("--M needs --noise action (got --noise state)"),
        NoiseKind::Action if a.r.is_some() => bail!("--R needs --noise state (got --noise action)"),
        _ => Ok(()),
    }
}

fn flag(name: &str, value: &Option<FloatList>) -> String {
    match value {
        Some(v) => format!("{name} {v}"),
        None => name.to_string(),
    }
}

fn alphas<const N: usize>(a: &MotionArgs) -> anyhow::Result<[f64; N]> {
    let name = format!("{:?}", a.model).to_lowercase();
    let list = a
        .alphas
        .as_ref()
        .with_context(|| format!("--model {name} needs --alphas with {N} values"))?;
    let v = list.exactly::<N>("--alphas")?;
    let names = ["alpha1", "alpha2", "alpha3", "alpha4", "alpha5", "alpha6"];
    list.check("--alphas", &names.map(|n| (n, Quantity::Magnitude)))?;
    Ok(v)
}

fn control<const N: usize>(a: &MotionArgs, names: &str) -> anyhow::Result<[f64; N]> {
    let name = format!("{:?}", a.model).to_lowercase();
    let list = a
        .control
        .as_ref()
        .with_context(|| format!("--model {name} needs --control {names}"))?;
    let v = list.exactly::<N>(&format!("--control ({names})"))?;
    let items: Vec<(&str, Quantity)> = names.split(',').map(|n| (n, Quantity::Magnitude)).collect();
    list.check("--control", &items)?;
    // The heading change ω·Δt is an angle: bounded so that wrapping it stays exact.
    if names.ends_with("omega") {
        let dt = a.dt.unwrap_or(1.0);
        let turn = v[N - 1] * dt;
        if turn.abs() > crate::cli::args::MAX_ANGLE {
            bail!(
                "--control {list} with --dt {}: the heading change omega·dt = {} is out of range: \
                 |omega·dt| must be at most {} rad",
                num(dt),
                num(turn),
                num(crate::cli::args::MAX_ANGLE)
            );
        }
    }
    Ok(v)
}

fn diag<const N: usize>(list: &Option<FloatList>, name: &str) -> anyhow::Result<[f64; N]> {
    let list = list
        .as_ref()
        .with_context(|| format!("this noise setting needs {name} with {N} variances"))?;
    let d = list.exactly::<N>(name)?;
    if let Some(v) = d.iter().find(|v| **v < 0.0) {
        bail!("{name} {list}: variance {v} is negative");
    }
    check_variances(list, name)?;
    Ok(d)
}

/// Checks each variance of `list` against [`crate::cli::args::MAX_MAGNITUDE`]; `name` names the option.
fn check_variances(list: &FloatList, name: &str) -> anyhow::Result<()> {
    let items = ["variance 1", "variance 2", "variance 3"].map(|n| (n, Quantity::Magnitude));
    list.check(name, &items)
}

fn velocity_control(v: f64, w: f64, dt: f64) -> anyhow::Result<VelocityControl> {
    VelocityControl::new(v, w, dt).map_err(|e| anyhow::anyhow!("--dt {dt} / --control: {e}"))
}

fn control_error(e: mcl_sampling::ParameterError, a: &MotionArgs) -> anyhow::Error {
    anyhow::anyhow!(
        "--dt {} / --control {}: {e}",
        num(a.dt.unwrap_or(1.0)),
        flag("", &a.control).trim()
    )
}

fn odom_pose(list: &Option<FloatList>, name: &str) -> anyhow::Result<Pose2> {
    let list = list
        .as_ref()
        .with_context(|| format!("--model odometry needs {name} x,y,theta"))?;
    pose_named(list, name)
}

/// Prints samples (CSV) or the linearised Gaussian (JSON) for any motion model.
fn emit<M: MotionModel>(
    model: &M,
    control: &M::Control,
    start: Pose2,
    a: &MotionArgs,
) -> anyhow::Result<()> {
    if a.linearized {
        let var = match &a.cov {
            Some(c) => {
                let v = c.exactly::<3>("--cov")?;
                check_variances(c, "--cov")?;
                v
            }
            None => [0.0; 3],
        };
        let cov = DMat3::from_diagonal(DVec3::from_array(var));
        let prior = PoseGaussian::new(start, cov)
            .map_err(|e| anyhow::anyhow!("--cov {}: {e}", flag("", &a.cov).trim()))?;
        let out = model.propagate(&prior, control);
        let finite = out.mean.is_finite() && out.cov.to_cols_array().iter().all(|v| v.is_finite());
        if !finite {
            bail!(
                "the linearised Gaussian overflowed (not finite) for {}",
                inputs(a)
            );
        }
        outln!("{}", gaussian_json(&out));
        return Ok(());
    }
    let (mut x, mut y, mut t) = (
        vec![start.x(); a.n],
        vec![start.y(); a.n],
        vec![start.theta(); a.n],
    );
    let mut rng = mcl_sampling::seeded_rng(a.seed);
    model.sample_batch(control, &mut x, &mut y, &mut t, &mut rng);
    if [&x, &y, &t]
        .iter()
        .any(|v| v.iter().any(|q| !q.is_finite()))
    {
        bail!(
            "the sampled poses overflowed (not finite) for {}",
            inputs(a)
        );
    }
    let mut csv = String::with_capacity(a.n * 48);
    csv.push_str("x,y,theta\n");
    for i in 0..a.n {
        let _ = writeln!(csv, "{},{},{}", x[i], y[i], t[i]);
    }
    out!("{csv}");
    if let Some(path) = &a.plot {
        std::fs::write(path, cloud_svg(&x, &y, &start))
            .with_context(|| format!("--plot {}: cannot write the file", path.display()))?;
    }
    Ok(())
}

/// The options that determine a motion result, for an overflow message.
fn inputs(a: &MotionArgs) -> String {
    let mut s = format!("--pose {}", a.pose);
    for (name, v) in [
        ("--control", &a.control),
        ("--odom-from", &a.odom_from),
        ("--odom-to", &a.odom_to),
        ("--alphas", &a.alphas),
        ("--R", &a.r),
        ("--M", &a.m),
        ("--cov", &a.cov),
    ] {
        if let Some(v) = v {
            let _ = write!(s, " {name} {v}");
        }
    }
    if let Some(dt) = a.dt {
        let _ = write!(s, " --dt {}", num(dt));
    }
    s
}

/// `{"mean":[x,y,theta],"cov":[[…],[…],[…]]}`; f64 `Debug` prints round-trip numbers that are
/// valid JSON (finite by construction).
fn gaussian_json(g: &PoseGaussian) -> String {
    let m = g.mean;
    let row = |r: usize| {
        format!(
            "[{:?},{:?},{:?}]",
            g.cov.col(0)[r],
            g.cov.col(1)[r],
            g.cov.col(2)[r]
        )
    };
    format!(
        "{{\"mean\":[{:?},{:?},{:?}],\"cov\":[{},{},{}]}}",
        m.x(),
        m.y(),
        m.theta(),
        row(0),
        row(1),
        row(2)
    )
}

/// A small hand-written SVG: the sample positions as dots, the start pose as a red dot with a
/// heading arrow, equal axis scales, the extent printed underneath.
fn cloud_svg(x: &[f64], y: &[f64], start: &Pose2) -> String {
    const SIZE: f64 = 600.0;
    const MARGIN: f64 = 30.0;
    let fold = |v: &[f64], s: f64| v.iter().fold((s, s), |(lo, hi), &q| (lo.min(q), hi.max(q)));
    let (x0, x1) = fold(x, start.x());
    let (y0, y1) = fold(y, start.y());
    let span = (x1 - x0).max(y1 - y0).max(1e-9) * 1.1;
    let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
    let scale = (SIZE - 2.0 * MARGIN) / span;
    let px = |v: f64| MARGIN + (v - cx + span / 2.0) * scale;
    let py = |v: f64| SIZE - MARGIN - (v - cy + span / 2.0) * scale;
    let mut s = String::with_capacity(64 * x.len() + 512);
    let _ = writeln!(
        s,
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{SIZE}\" height=\"{}\" viewBox=\"0 0 {SIZE} {}\">",
        SIZE + 20.0,
        SIZE + 20.0
    );
    let _ = writeln!(s, "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>");
    let _ = writeln!(s, "<g fill=\"#1f77b4\" fill-opacity=\"0.35\">");
    for i in 0..x.len() {
        let _ = writeln!(
            s,
            "<circle cx=\"{:.2}\" cy=\"{:.2}\" r=\"1.2\"/>",
            px(x[i]),
            py(y[i])
        );
    }
    let _ = writeln!(s, "</g>");
    let (sx, sy) = (px(start.x()), py(start.y()));
    let len = 0.08 * (SIZE - 2.0 * MARGIN);
    let _ = writeln!(
        s,
        "<line x1=\"{sx:.2}\" y1=\"{sy:.2}\" x2=\"{:.2}\" y2=\"{:.2}\" stroke=\"#d62728\" stroke-width=\"2\"/>",
        sx + len * start.theta().cos(),
        sy - len * start.theta().sin()
    );
    let _ = writeln!(
        s,
        "<circle cx=\"{sx:.2}\" cy=\"{sy:.2}\" r=\"4\" fill=\"#d62728\"/>"
    );
    let _ = writeln!(
        s,
        "<text x=\"{MARGIN}\" y=\"{}\" font-family=\"sans-serif\" font-size=\"12\">x {:.4} .. {:.4} m, y {:.4} .. {:.4} m, {} samples; red: start pose</text>",
        SIZE + 10.0,
        cx - span / 2.0,
        cx + span / 2.0,
        cy - span / 2.0,
        cy + span / 2.0,
        x.len()
    );
    s.push_str("</svg>\n");
    s
}
