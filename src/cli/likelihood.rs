//! `mcl likelihood`: the landmark model's log-likelihood of one measurement at one pose.

use crate::cli::args::FloatList;
use crate::cli::sample_measurement::pose_from;
use anyhow::{Context, bail};
use mcl_likelihood::{Landmark, LandmarkModel, RangeBearing, SensorSpec};

/// Print ln p(z | pose, landmark) of the range-bearing(-signature) model (Table 6.4 in log
/// space, natural log) as one number.
///
/// Example: mcl likelihood --pose 0,0,0 --landmark 3,4 --measurement 5,0.93 --sigmas 0.1,0.05
#[derive(Debug, clap::Args)]
pub(crate) struct LikelihoodArgs {
    /// Robot (= sensor) pose (m, m, rad).
    #[arg(long, value_name = "X,Y,THETA", allow_hyphen_values = true)]
    pose: FloatList,
    /// Landmark position (m), optionally with a signature.
    #[arg(long, value_name = "X,Y[,S]", allow_hyphen_values = true)]
    landmark: FloatList,
    /// The measurement: range (m), bearing (rad)[, signature].
    #[arg(long, value_name = "R,PHI[,S]", allow_hyphen_values = true)]
    measurement: FloatList,
    /// Noise STANDARD DEVIATIONS σ_r (m), σ_φ (rad)[, σ_s], each > 0; σ_s turns the signature
    /// term on (used when both --landmark and --measurement carry a signature).
    #[arg(long, value_name = "SR,SPHI[,SS]", allow_hyphen_values = true)]
    sigmas: FloatList,
    /// Robust option: outlier weight z_rand in [0, 1), mixed with the uniform density over
    /// --max-range × --fov.
    #[arg(long, value_name = "Z_RAND", requires = "max_range")]
    robust: Option<f64>,
    /// Sensor maximum range (m), > 0; needed by --robust.
    #[arg(long, value_name = "M")]
    max_range: Option<f64>,
    /// Sensor field of view (rad) in (0, 2π], centred ahead; default 2π.
    #[arg(long, value_name = "RAD")]
    fov: Option<f64>,
}

/// Runs `mcl likelihood`.
pub(crate) fn run(a: &LikelihoodArgs) -> anyhow::Result<()> {
    let pose = pose_from(&a.pose)?;
    let lm = a.landmark.between("--landmark", 2, 3)?;
    let z = a.measurement.between("--measurement", 2, 3)?;
    let s = a.sigmas.between("--sigmas", 2, 3)?;
    let mut model =
        LandmarkModel::new(s[0], s[1]).with_context(|| format!("--sigmas {}", a.sigmas))?;
    if let Some(&ss) = s.get(2) {
        model = model
            .with_sigma_signature(ss)
            .with_context(|| format!("--sigmas {}", a.sigmas))?;
    }
    if a.max_range.is_some() || a.fov.is_some() {
        let range = a.max_range.unwrap_or(f64::INFINITY);
        let fov = a.fov.unwrap_or(std::f64::consts::TAU);
        let sensor = SensorSpec::new(range, fov, 0.0)
            .with_context(|| format!("--max-range {range} --fov {fov}"))?;
        model = model.with_sensor(sensor).context("--max-range")?;
    }
    if let Some(zr) = a.robust {
        model = model
            .with_robust(zr)
            .with_context(|| format!("--robust {zr}"))?;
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
    let ll = model.log_likelihood_known(&pose, &m, &landmark);
    println!("{ll}");
    Ok(())
}
