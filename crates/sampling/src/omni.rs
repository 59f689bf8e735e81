//! `OmniPose`: the omnidirectional pose of the course notes (eq. 11).

use crate::error::{check_control, check_dt, check_noise};
use crate::{
    DensityVariant, MotionModel, NoiseLocation, ParameterError, check_lengths, log_normal,
};
use mcl_geometry::{DMat3, DVec3, Pose2, PoseGaussian, angle_diff, wrap_angle};
use rand_distr::{Distribution, StandardNormal};

/// World-frame velocities `(vx, vy, ω)` (m/s, m/s, rad/s) held for `dt` (s). `dt` lives in the
/// control so one model serves steps of any length.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OmniControl {
    vx: f64,
    vy: f64,
    omega: f64,
    dt: f64,
}

impl OmniControl {
    /// A control `(vx, vy, omega)` held for `dt`.
    ///
    /// # Errors
    /// [`ParameterError::NonFiniteControl`], [`ParameterError::ControlTooLarge`] (above
    /// [`crate::MAX_CONTROL`] = 1e15 in magnitude) or [`ParameterError::InvalidDt`].
    pub fn new(vx: f64, vy: f64, omega: f64, dt: f64) -> Result<Self, ParameterError> {
        check_control(["vx", "vy", "omega"], [vx, vy, omega])?;
        Ok(Self {
            vx,
            vy,
            omega,
            dt: check_dt(dt)?,
        })
    }

    /// `(vx, vy, ω)`.
    pub const fn velocities(&self) -> [f64; 3] {
        [self.vx, self.vy, self.omega]
    }

    /// Time step (s).
    pub const fn dt(&self) -> f64 {
        self.dt
    }
}

/// A pose moved by world-frame velocities: position and heading decoupled.
///
/// # Algorithm
/// Course notes §3, eq. 11 (`x_t = x_{t−1} + Δt·u`), with Gaussian noise in the state or in the
/// action, as for the free point.
///
/// # Formula
/// ```text
/// state noise:   (x', y', θ') = (x, y, θ) + Δt·(vx, vy, ω) + ε,     ε  ~ N(0, diag(R))
/// action noise:  (x', y', θ') = (x, y, θ) + Δt·((vx, vy, ω) + ε'),  ε' ~ N(0, diag(M))
/// θ' wrapped to (−π, π]
/// ```
///
/// # Parameters
/// `R` = `[r_x, r_y, r_θ]` (m², m², rad² per step) or `M` = `[m_vx, m_vy, m_ω]` ((m/s)²,
/// (m/s)², (rad/s)²): **variances**, finite and ≥ 0.
///
/// # Example
/// ```
/// use mcl_geometry::Pose2;
/// use mcl_sampling::{MotionModel, OmniControl, OmniPose};
/// use rand::SeedableRng;
/// let model = OmniPose::with_state_noise([0.0; 3])?;
/// let u = OmniControl::new(1.0, 0.0, 1.0, 0.5)?;
/// let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(0);
/// let p = model.sample(&Pose2::identity(), &u, &mut rng);
/// assert_eq!((p.x(), p.theta()), (0.5, 0.5));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
///
/// # Notes
/// The heading residual in the density goes through `angle_diff`; the density is the wrapped
/// normal's nearest-image term, exact to a relative `exp(−π²/(2σ_θ²))`-sized error (far below
/// round-off for σ_θ < 0.5 rad). `NoiseSpace` is the density of the noise vector: for action
/// noise the pose density × Δt³. There is no book table, so `BookLiteral` equals `NoiseSpace`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OmniPose {
    location: NoiseLocation,
    var: [f64; 3],
}

impl OmniPose {
    /// State-space noise `R = diag(r)`.
    ///
    /// # Errors
    /// [`ParameterError::InvalidNoise`] naming `R[i]`.
    pub fn with_state_noise(r: [f64; 3]) -> Result<Self, ParameterError> {
        Ok(Self {
            location: NoiseLocation::State,
            var: check_noise(["R[0]", "R[1]", "R[2]"], r)?,
        })
    }

    /// Action-space noise `M = diag(m)`.
    ///
    /// # Errors
    /// [`ParameterError::InvalidNoise`] naming `M[i]`.
    pub fn with_action_noise(m: [f64; 3]) -> Result<Self, ParameterError> {
        Ok(Self {
            location: NoiseLocation::Action,
            var: check_noise(["M[0]", "M[1]", "M[2]"], m)?,
        })
    }

    /// Where the noise is added.
    pub const fn noise_location(&self) -> NoiseLocation {
        self.location
    }

    /// The per-step pose variances: `R`, or `Δt²·M`.
    pub fn pose_variances(&self, control: &OmniControl) -> [f64; 3] {
        match self.location {
            NoiseLocation::State => self.var,
            NoiseLocation::Action => self.var.map(|m| m * control.dt * control.dt),
        }
    }

    /// `log p(to | from, control)` in the chosen variant (see the type's notes).
    pub fn log_density_variant(
        &self,
        variant: DensityVariant,
        from: &Pose2,
        control: &OmniControl,
        to: &Pose2,
    ) -> f64 {
        let dt = control.dt;
        let e = [
            to.x() - from.x() - dt * control.vx,
            to.y() - from.y() - dt * control.vy,
            angle_diff(to.theta(), from.theta() + dt * control.omega),
        ];
        let v = self.pose_variances(control);
        let pose: f64 = (0..3).map(|i| log_normal(e[i], v[i])).sum();
        match (variant, self.location) {
            (DensityVariant::PoseSpace, _) | (_, NoiseLocation::State) => pose,
            (_, NoiseLocation::Action) => pose + 3.0 * dt.ln(),
        }
    }
}

impl MotionModel for OmniPose {
    type Control = OmniControl;

    fn sample<R: rand::Rng + ?Sized>(
        &self,
        pose: &Pose2,
        control: &OmniControl,
        rng: &mut R,
    ) -> Pose2 {
        let s = self.pose_variances(control).map(f64::sqrt);
        let (x, y, t) = draw(pose.x(), pose.y(), pose.theta(), control, s, rng);
        Pose2::new_unchecked(x, y, t)
    }

    fn sample_batch<R: rand::Rng + ?Sized>(
        &self,
        control: &OmniControl,
        x: &mut [f64],
        y: &mut [f64],
        theta: &mut [f64],
        rng: &mut R,
    ) {
        check_lengths(x, y, theta);
        let s = self.pose_variances(control).map(f64::sqrt);
        for i in 0..x.len() {
            (x[i], y[i], theta[i]) = draw(x[i], y[i], theta[i], control, s, rng);
        }
    }

    fn log_density(&self, from: &Pose2, control: &OmniControl, to: &Pose2) -> f64 {
        self.log_density_variant(DensityVariant::PoseSpace, from, control, to)
    }

    fn propagate(&self, prior: &PoseGaussian, control: &OmniControl) -> PoseGaussian {
        let m = &prior.mean;
        let dt = control.dt;
        let mean = Pose2::new_unchecked(
            m.x() + dt * control.vx,
            m.y() + dt * control.vy,
            m.theta() + dt * control.omega,
        );
        let q = DMat3::from_diagonal(DVec3::from_array(self.pose_variances(control)));
        prior.propagate(mean, &DMat3::IDENTITY, &q)
    }
}

/// One noisy step: normals in the order x, y, θ.
#[inline(always)]
fn draw<R: rand::Rng + ?Sized>(
    x: f64,
    y: f64,
    t: f64,
    u: &OmniControl,
    s: [f64; 3],
    rng: &mut R,
) -> (f64, f64, f64) {
    let z0: f64 = StandardNormal.sample(rng);
    let z1: f64 = StandardNormal.sample(rng);
    let z2: f64 = StandardNormal.sample(rng);
    (
        x + u.dt * u.vx + s[0] * z0,
        y + u.dt * u.vy + s[1] * z1,
        wrap_angle(t + u.dt * u.omega + s[2] * z2),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn density_by_hand_and_wrapped() {
        let m = OmniPose::with_action_noise([0.04, 0.04, 0.04]).unwrap();
        let u = OmniControl::new(0.0, 0.0, 1.0, 0.5).unwrap();
        // From θ = 3.0, the mean heading is 3.5 → −2.783; a pose at −2.7 is 0.0832 away.
        let from = Pose2::new(0.0, 0.0, 3.0).unwrap();
        let to = Pose2::new(0.0, 0.0, -2.7).unwrap();
        let d = angle_diff(-2.7, 3.5);
        let want = 2.0 * log_normal(0.0, 0.01) + log_normal(d, 0.01);
        // 1e-13: a few roundings of O(1) values.
        assert!((m.log_density(&from, &u, &to) - want).abs() < 1e-13);
        assert!(OmniPose::with_state_noise([0.0, f64::NAN, 0.0]).is_err());
    }
}
