//! `RangeBearingNoise`: the measurement noise as standard deviations, and the two samplers built
//! on it (a measurement given a pose; a pose given a measurement, Table 6.5).

use crate::measurement::{RangeBearing, predict};
use crate::sensor::ModelError;
use mcl_geometry::{DVec2, Pose2, wrap_angle};
use rand::{Rng, RngExt};
use rand_distr::{Distribution, StandardNormal};
use std::f64::consts::{PI, TAU};
use std::fmt;

/// Independent Gaussian noise on range, bearing and signature, given as **standard
/// deviations** (σ_r in metres, σ_φ in radians, σ_s unitless). The book writes the variances
/// σ²; this type takes σ.
///
/// Zero is allowed here (noise-free sampling); the likelihood ([`crate::LandmarkModel`])
/// needs σ > 0. Every σ is at most [`SIGMA_MAX`], so that σ·N(0, 1) is finite.
///
/// # Example
/// ```
/// use mcl_likelihood::{RangeBearing, RangeBearingNoise, ModelError};
/// use mcl_geometry::{DVec2, Pose2};
/// use rand::SeedableRng;
/// use rand_xoshiro::Xoshiro256PlusPlus;
/// let noise = RangeBearingNoise::new(0.0, 0.0)?;
/// let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
/// let z = noise.sample_measurement(&Pose2::IDENTITY, DVec2::new(3.0, 4.0), None, &mut rng);
/// assert!((z.range - 5.0).abs() < 1e-12);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RangeBearingNoise {
    sigma_range: f64,
    sigma_bearing: f64,
    sigma_signature: Option<f64>,
}

/// Why a pose could not be sampled from a measurement.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub enum SamplePoseError {
    /// The measured range is not a finite number > 0 (Table 6.5 needs r > 0; see `probrob.md`
    /// §7.2: with r ≤ 0 the redraw of r̂ ≤ 0 could loop).
    InvalidRange {
        /// The range given.
        range: f64,
    },
    /// The measured bearing is NaN or infinite.
    InvalidBearing {
        /// The bearing given.
        bearing: f64,
    },
    /// The landmark position is NaN or infinite.
    InvalidLandmark,
    /// The inputs are finite but the sampled pose is not: the landmark coordinates plus the
    /// sampled range overflow (near `f64::MAX`), or for a depth the distance `d / cos φ` does.
    PoseOverflow {
        /// The measured range (or depth).
        range: f64,
    },
}

impl fmt::Display for SamplePoseError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::InvalidRange { range } => {
                write!(f, "measured range is {range}; it must be finite and > 0")
            }
            Self::InvalidBearing { bearing } => {
                write!(f, "measured bearing is {bearing}; it must be finite")
            }
            Self::InvalidLandmark => write!(f, "landmark position is not finite"),
            Self::PoseOverflow { range } => write!(
                f,
                "a pose sampled from range {range} is not finite (landmark or range too large)"
            ),
        }
    }
}

impl std::error::Error for SamplePoseError {}

pub(crate) fn check_sigma(
    name: &'static str,
    value: f64,
    allow_zero: bool,
) -> Result<f64, ModelError> {
    let ok = if allow_zero {
        // Bounded too: a σ of 1e308 made σ·N(0, 1) overflow to ∞ in the samplers (found by an
        // adversarial run).
        (0.0..=SIGMA_MAX).contains(&value)
    } else {
        // The density's 1/(2σ²) and ln σ² must be finite normal numbers: a σ of 1e-320 made
        // 1/(2σ²) infinite and an exact match's term ∞·0 = NaN (found by an adversarial run).
        (SIGMA_MIN..=SIGMA_MAX).contains(&value)
    };
    if ok {
        Ok(value)
    } else {
        Err(ModelError::InvalidSigma { name, value })
    }
}

/// The smallest standard deviation the likelihood accepts: 1e-150, so that 1/(2σ²) ≤ 5e299 is
/// finite (the samplers of [`RangeBearingNoise`] accept any σ in [0, [`SIGMA_MAX`]]).
pub const SIGMA_MIN: f64 = 1e-150;
/// The largest standard deviation the likelihood and the samplers accept: 1e150, so that σ² and
/// σ·N(0, 1) are finite.
pub const SIGMA_MAX: f64 = 1e150;

impl RangeBearingNoise {
    /// Noise on range and bearing only; 0 ≤ σ ≤ [`SIGMA_MAX`].
    ///
    /// # Errors
    /// [`ModelError::InvalidSigma`] naming the parameter.
    pub fn new(sigma_range: f64, sigma_bearing: f64) -> Result<Self, ModelError> {
        Ok(Self {
            sigma_range: check_sigma("sigma_range", sigma_range, true)?,
            sigma_bearing: check_sigma("sigma_bearing", sigma_bearing, true)?,
            sigma_signature: None,
        })
    }

    /// The same noise with a signature standard deviation (0 ≤ σ_s ≤ [`SIGMA_MAX`]).
    ///
    /// # Errors
    /// [`ModelError::InvalidSigma`] for `"sigma_signature"`.
    pub fn with_sigma_signature(mut self, sigma_signature: f64) -> Result<Self, ModelError> {
        self.sigma_signature = Some(check_sigma("sigma_signature", sigma_signature, true)?);
        Ok(self)
    }

    /// The same noise with σ_r replaced, without the [`SIGMA_MAX`] bound: for the depth
    /// proposal's σ_r / cos φ ([`crate::LandmarkModel::sample_pose_from`]).
    pub(crate) fn with_sigma_range_unbounded(mut self, sigma_range: f64) -> Self {
        self.sigma_range = sigma_range;
        self
    }

    /// σ_r, metres (a standard deviation).
    pub fn sigma_range(&self) -> f64 {
        self.sigma_range
    }

    /// σ_φ, radians (a standard deviation).
    pub fn sigma_bearing(&self) -> f64 {
        self.sigma_bearing
    }

    /// σ_s (a standard deviation), if signatures are modelled.
    pub fn sigma_signature(&self) -> Option<f64> {
        self.sigma_signature
    }

    /// Draws `f = h(world_from_sensor, m) + δ` (course notes eq. 30–31): range and bearing
    /// with Gaussian noise, the bearing wrapped to (−π, π]. The signature is `s_j + δ_s` when the
    /// landmark has one (`signature`), with σ_s = 0 if none was set.
    ///
    /// The range is not truncated: with σ_r comparable to r̂ it can come out negative, as the
    /// Gaussian model says. Three standard normals are drawn per call when a signature is
    /// given, two otherwise.
    pub fn sample_measurement<R: Rng + ?Sized>(
        &self,
        world_from_sensor: &Pose2,
        landmark_in_world: DVec2,
        signature: Option<f64>,
        rng: &mut R,
    ) -> RangeBearing {
        let (r_hat, phi_hat) = predict(world_from_sensor, landmark_in_world);
        let er: f64 = StandardNormal.sample(rng);
        let eb: f64 = StandardNormal.sample(rng);
        let signature = signature.map(|s| {
            let es: f64 = StandardNormal.sample(rng);
            s + self.sigma_signature.unwrap_or(0.0) * es
        });
        RangeBearing {
            range: r_hat + self.sigma_range * er,
            bearing: wrap_angle(phi_hat + self.sigma_bearing * eb),
            signature,
        }
    }

    /// `sample_landmark_model_known_correspondence` (Table 6.5, `probrob.md` §7.2): a sensor
    /// pose consistent with measuring `measurement` of the landmark at `landmark_in_world`.
    ///
    /// # Algorithm
    /// ```text
    /// γ̂ = rand(0, 2π)
    /// r̂ = r + σ_r·N(0,1)     redrawn while r̂ ≤ 0 (a normal truncated to (0, ∞))
    /// φ̂ = φ + σ_φ·N(0,1)
    /// pose = (m_x + r̂ cos γ̂,  m_y + r̂ sin γ̂,  wrap(γ̂ + π − φ̂))
    /// ```
    /// # Notes
    /// The book does not redraw r̂ ≤ 0; such a point lies on the far side of the landmark and
    /// its bearing is off by π (15.8 % of draws at r = σ_r). The redraw needs r > 0, so r ≤ 0
    /// is rejected; the expected number of draws is 1/Φ(r/σ_r) ≤ 2. The signature plays no part
    /// (it does not constrain the pose). A bearing outside (−π, π] is wrapped first (so that
    /// one of 1e300 rad does not swamp γ̂ in the sum).
    ///
    /// # Errors
    /// [`SamplePoseError::InvalidRange`], [`SamplePoseError::InvalidBearing`],
    /// [`SamplePoseError::InvalidLandmark`] for a range ≤ 0 or non-finite inputs;
    /// [`SamplePoseError::PoseOverflow`] if the sampled pose is not finite.
    pub fn sample_sensor_pose<R: Rng + ?Sized>(
        &self,
        landmark_in_world: DVec2,
        measurement: &RangeBearing,
        rng: &mut R,
    ) -> Result<Pose2, SamplePoseError> {
        let r = measurement.range;
        if !(r > 0.0 && r.is_finite()) {
            return Err(SamplePoseError::InvalidRange { range: r });
        }
        if !measurement.bearing.is_finite() {
            return Err(SamplePoseError::InvalidBearing {
                bearing: measurement.bearing,
            });
        }
        if !landmark_in_world.is_finite() {
            return Err(SamplePoseError::InvalidLandmark);
        }
        let gamma = TAU * rng.random::<f64>();
        let r_hat = loop {
            let e: f64 = StandardNormal.sample(rng);
            let r_hat = r + self.sigma_range * e;
            if r_hat > 0.0 {
                break r_hat;
            }
        };
        let e: f64 = StandardNormal.sample(rng);
        // The identity on (−π, π], so a wrapped bearing keeps its bits.
        let phi_hat = wrap_angle(measurement.bearing) + self.sigma_bearing * e;
        let (s, c) = gamma.sin_cos();
        let pose = Pose2::new_unchecked(
            landmark_in_world.x + r_hat * c,
            landmark_in_world.y + r_hat * s,
            wrap_angle(gamma + PI - phi_hat),
        );
        if pose.is_finite() {
            Ok(pose)
        } else {
            Err(SamplePoseError::PoseOverflow { range: r })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mcl_geometry::angle_diff;
    use rand::SeedableRng;
    use rand_xoshiro::Xoshiro256PlusPlus;

    #[test]
    fn rejects_bad_sigmas() {
        for (r, b) in [
            (-1.0, 0.1),
            (f64::NAN, 0.1),
            (0.1, f64::INFINITY),
            (0.1, -0.0 - 1e-9),
        ] {
            let e = RangeBearingNoise::new(r, b).unwrap_err();
            assert!(matches!(e, ModelError::InvalidSigma { .. }), "{e}");
        }
        assert!(RangeBearingNoise::new(0.0, 0.0).is_ok());
        let e = RangeBearingNoise::new(0.1, 0.1)
            .unwrap()
            .with_sigma_signature(f64::NAN)
            .unwrap_err();
        assert!(e.to_string().contains("sigma_signature is NaN"), "{e}");
    }

    /// Zero noise: the sampled pose reproduces the measurement exactly (to round-off), from
    /// every sampled direction γ̂, including bearings near ±π.
    #[test]
    fn sample_pose_zero_noise_is_exact() {
        let noise = RangeBearingNoise::new(0.0, 0.0).unwrap();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
        let lm = DVec2::new(2.0, -1.0);
        for &(r, phi) in &[(4.0, 0.3), (0.5, -3.1), (10.0, PI), (1.0, -PI + 1e-9)] {
            for _ in 0..200 {
                let z = RangeBearing::new(r, phi);
                let pose = noise.sample_sensor_pose(lm, &z, &mut rng).unwrap();
                let (r_hat, phi_hat) = predict(&pose, lm);
                // 1e-12: a few ops on values of size ≤ 10.
                assert!((r_hat - r).abs() < 1e-12, "{r_hat} vs {r}");
                assert!(angle_diff(phi_hat, phi).abs() < 1e-12, "{phi_hat} vs {phi}");
            }
        }
    }

    #[test]
    fn sample_pose_rejects_bad_input() {
        let noise = RangeBearingNoise::new(0.1, 0.1).unwrap();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
        for r in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            let e = noise
                .sample_sensor_pose(DVec2::ZERO, &RangeBearing::new(r, 0.0), &mut rng)
                .unwrap_err();
            assert!(matches!(e, SamplePoseError::InvalidRange { .. }), "{e}");
        }
        let e = noise
            .sample_sensor_pose(DVec2::ZERO, &RangeBearing::new(1.0, f64::NAN), &mut rng)
            .unwrap_err();
        assert!(matches!(e, SamplePoseError::InvalidBearing { .. }));
        let e = noise
            .sample_sensor_pose(
                DVec2::new(f64::NAN, 0.0),
                &RangeBearing::new(1.0, 0.0),
                &mut rng,
            )
            .unwrap_err();
        assert_eq!(e, SamplePoseError::InvalidLandmark);
    }

    /// Zero noise: the sampled measurement is h exactly; the signature is copied.
    #[test]
    fn sample_measurement_zero_noise() {
        let noise = RangeBearingNoise::new(0.0, 0.0).unwrap();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(9);
        let pose = Pose2::new(1.0, 2.0, -2.5).unwrap();
        let z = noise.sample_measurement(&pose, DVec2::new(-3.0, 0.5), Some(7.0), &mut rng);
        let (r, phi) = predict(&pose, DVec2::new(-3.0, 0.5));
        assert_eq!((z.range, z.bearing, z.signature), (r, phi, Some(7.0)));
    }
}
