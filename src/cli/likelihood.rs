//! `mcl likelihood`: the landmark model's log-likelihood of one measurement at one pose.

use crate::cli::args::{FloatList, MAX_MAGNITUDE, Quantity, check_value, num};
use crate::cli::sample_measurement::pose_from;
use anyhow::{Context, bail};
use mcl_likelihood::{Landmark, LandmarkModel, RangeBearing, SensorSpec};

/// Print ln p(z | pose, landmark) of the range-bearing(-signature) model (Table 6.4 in log
/// space, natural log) as one number.
///
/// Accepted ranges, so that the result is always finite: positions, ranges and signatures
/// |v| ≤ 1e9; angles (θ, φ) |v| ≤ 1e6 rad; sigmas in [1e-100, 1e9].
///
/// Example: mcl likelihood --pose 0,0,0 --landmark 3,4 --measurement 5,0.93 --sigmas 0.1,0.05
#[derive(Debug, clap::Args)]
pub(crate) struct LikelihoodArgs {
    /// Robot (= sensor) pose (m, m, rad); |x|, |y| ≤ 1e9, |θ| ≤ 1e6.
    #[arg(long, value_name = "X,Y,THETA", allow_hyphen_values = true)]
    pose: FloatList,
    /// Landmark position (m), optionally with a signature; each |v| ≤ 1e9.
    #[arg(long, value_name = "X,Y[,S]", allow_hyphen_values = true)]
    landmark: FloatList,
    /// The measurement: range (m), bearing (rad)[, signature]; |r|, |s| ≤ 1e9, |φ| ≤ 1e6.
    #[arg(long, value_name = "R,PHI[,S]", allow_hyphen_values = true)]
    measurement: FloatList,
    /// Noise STANDARD DEVIATIONS σ_r (m), σ_φ (rad)[, σ_s], each in [1e-100, 1e9]; σ_s turns
    /// the signature term on (used when both --landmark and --measurement carry a signature).
    #[arg(long, value_name = "SR,SPHI[,SS]", allow_hyphen_values = true)]
    sigmas: FloatList,
    /// Robust option: outlier weight z_rand in [0, 1), mixed with the uniform density over
    /// --max-range × --fov.
    #[arg(
        long,
        value_name = "Z_RAND",
        requires = "max_range",
        allow_negative_numbers = true
    )]
    robust: Option<f64>,
    /// Sensor maximum range (m), in (0, 1e9]; needed by --robust and used only by it (the
    /// outlier density is uniform over the range × the field of view).
    #[arg(long, value_name = "M", allow_negative_numbers = true)]
    max_range: Option<f64>,
    /// Sensor field of view (rad) in (0, 2π], centred ahead; default 2π. Used only by
    /// --robust.
    #[arg(long, value_name = "RAD", allow_negative_numbers = true)]
    fov: Option<f64>,
}

/// The smallest σ accepted: its square, and 1e9² / σ², stay normal finite numbers.
const MIN_SIGMA: f64 = 1e-100;

/// Runs `mcl likelihood`.
pub(crate) fn run(a: &LikelihoodArgs) -> anyhow::Result<()> {
    use Quantity::{Angle, Magnitude};
    let pose = pose_from(&a.pose)?;
    let lm = a.landmark.between("--landmark", 2, 3)?;
    a.landmark.check(
        "--landmark",
        &[("x", Magnitude), ("y", Magnitude), ("signature", Magnitude)],
    )?;
    let z = a.measurement.between("--measurement", 2, 3)?;
    a.measurement.check(
        "--measurement",
        &[
            ("range", Magnitude),
            ("bearing", Angle),
            ("signature", Magnitude),
        ],
    )?;
    let s = a.sigmas.between("--sigmas", 2, 3)?;
    for (&v, name) in s
        .iter()
        .zip(["sigma_range", "sigma_bearing", "sigma_signature"])
    {
        if !(MIN_SIGMA..=MAX_MAGNITUDE).contains(&v) {
            bail!(
                "--sigmas {}: {name} = {} is out of range: each sigma must be in [{}, {}] \
                 (smaller ones underflow when squared)",
                a.sigmas,
                num(v),
                num(MIN_SIGMA),
                num(MAX_MAGNITUDE)
            );
        }
    }
    let mut model =
        LandmarkModel::new(s[0], s[1]).with_context(|| format!("--sigmas {}", a.sigmas))?;
    if let Some(&ss) = s.get(2) {
        model = model
            .with_sigma_signature(ss)
            .with_context(|| format!("--sigmas {}", a.sigmas))?;
    }
    if a.robust.is_none() {
        for (given, flag) in [
            (a.max_range.is_some(), "--max-range"),
            (a.fov.is_some(), "--fov"),
        ] {
            if given {
                bail!(
                    "{flag} applies only with --robust (it bounds the uniform outlier density); \
                     without --robust it has no effect"
                );
            }
        }
    }
    if let Some(r) = a.max_range {
        check_value("--max-range", r, Magnitude)?;
    }
    if a.max_range.is_some() || a.fov.is_some() {
        let range = a.max_range.unwrap_or(f64::INFINITY);
        let fov = a.fov.unwrap_or(std::f64::consts::TAU);
        let sensor = SensorSpec::new(range, fov, 0.0)
            .with_context(|| format!("--max-range {} --fov {}", num(range), num(fov)))?;
        model = model.with_sensor(sensor).context("--max-range")?;
    }
    if let Some(zr) = a.robust {
        model = model
            .with_robust(zr)
            .with_context(|| format!("--robust {}", num(zr)))?;
    }
    let mut landmark = Landmark::new(0, lm[0], lm[1]);
    if let Some(&sig) = lm.get(2) {
        landmark = landmark.with_signature(sig);
    }
    let mut m = RangeBearing::new(z[0], z[1]);
    if let Some(&sig) = z.get(2) {
        m = m.with_signature(sig);
    }
    if s.len() == 3 && (lm.len() == 2 || z.len() == 2) {
        bail!(
            "--sigmas gives σ_s but the signature term needs a signature in both --landmark and --measurement"
        );
    }
    if s.len() == 2 && (lm.len() == 3 || z.len() == 3) {
        bail!(
            "--landmark or --measurement gives a signature but --sigmas has no σ_s (a third \
             value): the signature would be ignored"
        );
    }
    let ll = model.log_likelihood_known(&pose, &m, &landmark);
    if !ll.is_finite() {
        // The range checks above keep every term finite; this guards the sensor terms.
        bail!(
            "the log-likelihood overflowed ({ll}) for --pose {} --landmark {} --measurement {} \
             --sigmas {}{}{}{}",
            a.pose,
            a.landmark,
            a.measurement,
            a.sigmas,
            opt(" --robust", a.robust),
            opt(" --max-range", a.max_range),
            opt(" --fov", a.fov)
        );
    }
    outln!("{ll}");
    Ok(())
}

/// ` --flag value` for a given option, nothing otherwise.
fn opt(flag: &str, v: Option<f64>) -> String {
    v.map_or(String::new(), |v| format!("{flag} {}", num(v)))
}
