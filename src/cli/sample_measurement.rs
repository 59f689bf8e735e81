//! `mcl sample measurement` and `mcl sample pose`: the landmark model's two samplers (members of
//! the `mcl sample` group, wired in `src/cli/sample.rs`).

use crate::cli::args::{FloatList, Quantity, num};
use anyhow::{Context, bail};
use mcl_geometry::{DVec2, Pose2};
use mcl_likelihood::{RangeBearing, RangeBearingNoise};
use std::fmt::Write as _;

/// Sample noisy range-bearing(-signature) measurements of one landmark from one pose.
///
/// Prints CSV `range,bearing[,signature]` (m, rad wrapped to (−π, π], unitless).
///
/// The range is r̂ + N(0, σ_r²) as in the book's model (course notes eq. 30–31), not truncated:
/// for a landmark within a few σ_r of the sensor some sampled ranges are negative. A landmark
/// at the sensor's position has no bearing and is an error.
#[derive(Debug, clap::Args)]
pub(crate) struct MeasurementArgs {
    /// Robot (= sensor) pose (m, m, rad); |x|, |y| ≤ 1e9, |θ| ≤ 1e6.
    #[arg(long, value_name = "X,Y,THETA", allow_hyphen_values = true)]
    pose: FloatList,
    /// Landmark position (m), optionally with a signature; each |v| ≤ 1e9; not at the pose.
    #[arg(long, value_name = "X,Y[,S]", allow_hyphen_values = true)]
    landmark: FloatList,
    /// Noise STANDARD DEVIATIONS σ_r (m), σ_φ (rad)[, σ_s], each in [0, 1e9]; σ_s only with a
    /// signature.
    #[arg(long, value_name = "SR,SPHI[,SS]", allow_hyphen_values = true)]
    sigmas: FloatList,
    /// Number of samples, 1 to 10,000,000.
    #[arg(short = 'n', default_value_t = 1000)]
    n: usize,
    /// RNG seed (Xoshiro256++); the same seed gives the same samples.
    #[arg(long, default_value_t = 0)]
    seed: u64,
}

/// Sample robot poses consistent with one range-bearing measurement of a landmark
/// (Table 6.5, with r̂ ≤ 0 redrawn).
///
/// Prints CSV `x,y,theta` (m, m, rad).
#[derive(Debug, clap::Args)]
pub(crate) struct PoseArgs {
    /// Landmark position (m); |x|, |y| ≤ 1e9.
    #[arg(long, value_name = "X,Y", allow_hyphen_values = true)]
    landmark: FloatList,
    /// The measurement: range (m, in (0, 1e9]), bearing (rad, |φ| ≤ 1e6).
    #[arg(long, value_name = "R,PHI", allow_hyphen_values = true)]
    measurement: FloatList,
    /// Noise STANDARD DEVIATIONS σ_r (m), σ_φ (rad), each in [0, 1e9].
    #[arg(long, value_name = "SR,SPHI", allow_hyphen_values = true)]
    sigmas: FloatList,
    /// Number of samples, 1 to 10,000,000.
    #[arg(short = 'n', default_value_t = 1000)]
    n: usize,
    /// RNG seed (Xoshiro256++); the same seed gives the same samples.
    #[arg(long, default_value_t = 0)]
    seed: u64,
}

/// The noise from `--sigmas`; `with_signature` says whether a third value is expected.
pub(crate) fn noise_from(
    sigmas: &FloatList,
    with_signature: bool,
) -> anyhow::Result<RangeBearingNoise> {
    let v = if with_signature {
        sigmas
            .exactly::<3>("--sigmas")
            .context("a landmark with a signature needs σ_r,σ_φ,σ_s")?
            .to_vec()
    } else {
        sigmas
            .exactly::<2>("--sigmas")
            .context("σ_s is only given with a landmark signature")?
            .to_vec()
    };
    // The CLI's own range check first: it names the flag's bound.
    sigmas.check(
        "--sigmas",
        &[
            ("sigma_range", Quantity::Magnitude),
            ("sigma_bearing", Quantity::Magnitude),
            ("sigma_signature", Quantity::Magnitude),
        ],
    )?;
    let mut noise =
        RangeBearingNoise::new(v[0], v[1]).with_context(|| format!("--sigmas {sigmas}"))?;
    if with_signature {
        noise = noise
            .with_sigma_signature(v[2])
            .with_context(|| format!("--sigmas {sigmas}"))?;
    }
    Ok(noise)
}

/// A pose from `--pose`: |x|, |y| ≤ [`crate::cli::args::MAX_MAGNITUDE`] m, |θ| ≤
/// [`crate::cli::args::MAX_ANGLE`] rad.
pub(crate) fn pose_from(list: &FloatList) -> anyhow::Result<Pose2> {
    pose_named(list, "--pose")
}

/// A pose from the option `flag` (`--pose`, `--odom-from`, …), range-checked as [`pose_from`].
pub(crate) fn pose_named(list: &FloatList, flag: &str) -> anyhow::Result<Pose2> {
    let [x, y, t] = list.exactly::<3>(flag)?;
    list.check(
        flag,
        &[
            ("x", Quantity::Magnitude),
            ("y", Quantity::Magnitude),
            ("theta", Quantity::Angle),
        ],
    )?;
    Pose2::new(x, y, t).with_context(|| format!("{flag} {list}"))
}

/// The most samples `-n` may ask for (each takes about 50 bytes of output).
pub(crate) const MAX_SAMPLES: usize = 10_000_000;

/// Checks `-n`: 1 to [`MAX_SAMPLES`].
pub(crate) fn check_n(n: usize) -> anyhow::Result<()> {
    if n == 0 {
        bail!("-n must be at least 1, got 0");
    }
    if n > MAX_SAMPLES {
        bail!("-n {n} is too large: at most {MAX_SAMPLES} samples");
    }
    Ok(())
}

/// Runs `mcl sample measurement`.
pub(crate) fn run_measurement(a: &MeasurementArgs) -> anyhow::Result<()> {
    check_n(a.n)?;
    let pose = pose_from(&a.pose)?;
    let lm = a.landmark.between("--landmark", 2, 3)?;
    a.landmark.check(
        "--landmark",
        &[
            ("x", Quantity::Magnitude),
            ("y", Quantity::Magnitude),
            ("signature", Quantity::Magnitude),
        ],
    )?;
    let signature = lm.get(2).copied();
    let noise = noise_from(&a.sigmas, signature.is_some())?;
    let landmark = DVec2::new(lm[0], lm[1]);
    if landmark.x == pose.x() && landmark.y == pose.y() {
        bail!(
            "--landmark {} is at the sensor's position (--pose {}): a landmark there has no bearing",
            a.landmark,
            a.pose
        );
    }
    let mut rng = mcl_sampling::seeded_rng(a.seed);
    let mut csv = String::with_capacity(a.n * 48);
    csv.push_str(if signature.is_some() {
        "range,bearing,signature\n"
    } else {
        "range,bearing\n"
    });
    for _ in 0..a.n {
        let z = noise.sample_measurement(&pose, landmark, signature, &mut rng);
        let finite = z.range.is_finite() && z.bearing.is_finite();
        if !finite || z.signature.is_some_and(|s| !s.is_finite()) {
            // Unreachable within the range checks; a guard against printing a non-finite number.
            bail!(
                "the sampled measurement overflowed for --pose {} --landmark {} --sigmas {}",
                a.pose,
                a.landmark,
                a.sigmas
            );
        }
        match z.signature {
            Some(s) => writeln!(csv, "{},{},{}", z.range, z.bearing, s)?,
            None => writeln!(csv, "{},{}", z.range, z.bearing)?,
        }
    }
    out!("{csv}");
    Ok(())
}

/// Runs `mcl sample pose`.
pub(crate) fn run_pose(a: &PoseArgs) -> anyhow::Result<()> {
    check_n(a.n)?;
    let [lx, ly] = a.landmark.exactly::<2>("--landmark")?;
    a.landmark.check(
        "--landmark",
        &[("x", Quantity::Magnitude), ("y", Quantity::Magnitude)],
    )?;
    let [r, phi] = a.measurement.exactly::<2>("--measurement")?;
    if r <= 0.0 {
        bail!(
            "--measurement {}: the range must be > 0, got {}",
            a.measurement,
            num(r)
        );
    }
    a.measurement.check(
        "--measurement",
        &[("range", Quantity::Magnitude), ("bearing", Quantity::Angle)],
    )?;
    let noise = noise_from(&a.sigmas, false)?;
    let mut rng = mcl_sampling::seeded_rng(a.seed);
    let z = RangeBearing::new(r, phi);
    let mut csv = String::with_capacity(a.n * 48);
    csv.push_str("x,y,theta\n");
    for _ in 0..a.n {
        let p = noise
            .sample_sensor_pose(DVec2::new(lx, ly), &z, &mut rng)
            .with_context(|| format!("--measurement {}", a.measurement))?;
        if !p.is_finite() {
            // Unreachable within the range checks; a guard against printing a non-finite number.
            bail!(
                "the sampled pose overflowed for --landmark {} --measurement {} --sigmas {}",
                a.landmark,
                a.measurement,
                a.sigmas
            );
        }
        writeln!(csv, "{},{},{}", p.x(), p.y(), p.theta())?;
    }
    out!("{csv}");
    Ok(())
}
