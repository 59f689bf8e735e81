//! `FreePoint2`: the free-moving 2-D point of the course notes (eq. 7–10).

use crate::error::{check_control, check_dt, check_noise};
use crate::{
    DensityVariant, MotionModel, NoiseLocation, ParameterError, check_lengths, log_normal,
};
use mcl_geometry::{DMat3, DVec3, Pose2, PoseGaussian, angle_diff};
use rand_distr::{Distribution, StandardNormal};

/// A world-frame velocity `(vx, vy)` (m/s) held for `dt` (s). `dt` lives in the control so one
/// model serves steps of any length.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointControl {
    vx: f64,
    vy: f64,
    dt: f64,
}

impl PointControl {
    /// A control `(vx, vy)` in m/s held for `dt` s.
    ///
    /// # Errors
    /// [`ParameterError::NonFiniteControl`], [`ParameterError::ControlTooLarge`] (above
    /// [`crate::MAX_CONTROL`] = 1e15 in magnitude) or [`ParameterError::InvalidDt`].
    pub fn new(vx: f64, vy: f64, dt: f64) -> Result<Self, ParameterError> {
        check_control(["vx", "vy"], [vx, vy])?;
        Ok(Self {
            vx,
            vy,
            dt: check_dt(dt)?,
        })
    }

    /// `vx` (m/s).
    pub const fn vx(&self) -> f64 {
        self.vx
    }

    /// `vy` (m/s).
    pub const fn vy(&self) -> f64 {
        self.vy
    }

    /// Time step (s).
    pub const fn dt(&self) -> f64 {
        self.dt
    }
}

/// The free 2-D point: position only, driven by a world-frame velocity.
///
/// # Algorithm
/// Course notes §2, eq. 7–10 (the Euler step of `ẋ = u`).
///
/// # Formula
/// ```text
/// state noise:   p' = p + Δt·u + ε,      ε  ~ N(0, R),  R = diag(r_x, r_y)            (eq. 8–9)
/// action noise:  p' = p + Δt·(u + ε'),   ε' ~ N(0, M),  so p' ~ N(p + Δt u, B M Bᵀ = Δt² M)  (eq. 10)
/// θ' = θ        (a point has no heading; the pose's θ rides along unchanged)
/// ```
///
/// # Parameters
/// `R` = `[r_x, r_y]` in m² per step, or `M` = `[m_x, m_y]` in (m/s)²: **variances**, finite
/// and ≥ 0. (Eq. 9's velocity-dependent `R = diag(α1 vx² + α2 vy², α3 vx² + α4 vy²)` is one
/// such diagonal, computed per step by the caller.)
///
/// # Example
/// ```
/// use mcl_geometry::Pose2;
/// use mcl_sampling::{FreePoint2, MotionModel, PointControl};
/// let model = FreePoint2::with_action_noise([0.01, 0.01])?;
/// let u = PointControl::new(1.0, 0.0, 0.5)?;
/// let g = model.propagate(&mcl_geometry::PoseGaussian::from_variances(Pose2::identity(), [0.0; 3])?, &u);
/// assert!((g.mean.x() - 0.5).abs() < 1e-15 && (g.cov.col(0)[0] - 0.0025).abs() < 1e-15);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
///
/// # Notes
/// The model acts on [`Pose2`] so that it fits [`MotionModel`]; θ is carried unchanged, and the
/// density is the 2-D density of `(x', y')` when θ' equals θ (to 1e-12 rad) and `−∞`
/// otherwise (a delta in θ). `propagate` leaves the θ row and column of Σ as they were.
/// `NoiseSpace` is the density of the noise vector (`ε` or `ε'`): for action noise it is the
/// pose density × Δt². There is no book table for this model, so `BookLiteral` equals
/// `NoiseSpace`. Densities floor variances at
/// [`DENSITY_VARIANCE_FLOOR`](crate::DENSITY_VARIANCE_FLOOR).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FreePoint2 {
    location: NoiseLocation,
    var: [f64; 2],
}

impl FreePoint2 {
    /// State-space noise `R = diag(r)` (m² per step).
    ///
    /// # Errors
    /// [`ParameterError::InvalidNoise`] naming `R[i]`.
    pub fn with_state_noise(r: [f64; 2]) -> Result<Self, ParameterError> {
        Ok(Self {
            location: NoiseLocation::State,
            var: check_noise(["R[0]", "R[1]"], r)?,
        })
    }

    /// Action-space noise `M = diag(m)` ((m/s)²).
    ///
    /// # Errors
    /// [`ParameterError::InvalidNoise`] naming `M[i]`.
    pub fn with_action_noise(m: [f64; 2]) -> Result<Self, ParameterError> {
        Ok(Self {
            location: NoiseLocation::Action,
            var: check_noise(["M[0]", "M[1]"], m)?,
        })
    }

    /// Where the noise is added.
    pub const fn noise_location(&self) -> NoiseLocation {
        self.location
    }

    /// The diagonal of `R` or `M`.
    pub const fn noise_variances(&self) -> [f64; 2] {
        self.var
    }

    /// The per-step position variances `(var_x, var_y)`: `R`, or `Δt²·M`.
    pub fn position_variances(&self, control: &PointControl) -> [f64; 2] {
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
        control: &PointControl,
        to: &Pose2,
    ) -> f64 {
        if angle_diff(to.theta(), from.theta()).abs() > 1e-12 {
            return f64::NEG_INFINITY;
        }
        let ex = to.x() - from.x() - control.dt * control.vx;
        let ey = to.y() - from.y() - control.dt * control.vy;
        let [vx, vy] = self.position_variances(control);
        let pose = log_normal(ex, vx) + log_normal(ey, vy);
        match (variant, self.location) {
            (DensityVariant::PoseSpace, _) | (_, NoiseLocation::State) => pose,
            (_, NoiseLocation::Action) => pose + 2.0 * control.dt.ln(),
        }
    }
}

impl MotionModel for FreePoint2 {
    type Control = PointControl;

    fn sample<R: rand::Rng + ?Sized>(
        &self,
        pose: &Pose2,
        control: &PointControl,
        rng: &mut R,
    ) -> Pose2 {
        let s = self.position_variances(control).map(f64::sqrt);
        let (x, y) = draw(pose.x(), pose.y(), control, s, rng);
        Pose2::new_unchecked(x, y, pose.theta())
    }

    fn sample_batch<R: rand::Rng + ?Sized>(
        &self,
        control: &PointControl,
        x: &mut [f64],
        y: &mut [f64],
        theta: &mut [f64],
        rng: &mut R,
    ) {
        check_lengths(x, y, theta);
        let s = self.position_variances(control).map(f64::sqrt);
        for i in 0..x.len() {
            (x[i], y[i]) = draw(x[i], y[i], control, s, rng);
        }
    }

    fn log_density(&self, from: &Pose2, control: &PointControl, to: &Pose2) -> f64 {
        self.log_density_variant(DensityVariant::PoseSpace, from, control, to)
    }

    fn propagate(&self, prior: &PoseGaussian, control: &PointControl) -> PoseGaussian {
        let [vx, vy] = self.position_variances(control);
        let m = &prior.mean;
        let mean = Pose2::new_unchecked(
            m.x() + control.dt * control.vx,
            m.y() + control.dt * control.vy,
            m.theta(),
        );
        prior.propagate(
            mean,
            &DMat3::IDENTITY,
            &DMat3::from_diagonal(DVec3::new(vx, vy, 0.0)),
        )
    }
}

/// One noisy step: normals in the order x, y.
#[inline(always)]
fn draw<R: rand::Rng + ?Sized>(
    x: f64,
    y: f64,
    u: &PointControl,
    s: [f64; 2],
    rng: &mut R,
) -> (f64, f64) {
    let zx: f64 = StandardNormal.sample(rng);
    let zy: f64 = StandardNormal.sample(rng);
    (x + u.dt * u.vx + s[0] * zx, y + u.dt * u.vy + s[1] * zy)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_xoshiro::Xoshiro256PlusPlus;

    #[test]
    fn validates_and_steps() {
        assert!(FreePoint2::with_state_noise([-1.0, 0.0]).is_err());
        assert!(PointControl::new(1.0, f64::NAN, 1.0).is_err());
        let m = FreePoint2::with_state_noise([0.0, 0.0]).unwrap();
        let u = PointControl::new(1.0, -2.0, 0.5).unwrap();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(0);
        let p = m.sample(&Pose2::new(1.0, 1.0, 0.3).unwrap(), &u, &mut rng);
        assert_eq!((p.x(), p.y(), p.theta()), (1.5, 0.0, 0.3));
    }

    #[test]
    fn state_and_action_noise_densities() {
        let u = PointControl::new(1.0, 0.0, 0.5).unwrap();
        let from = Pose2::identity();
        let to = Pose2::new(0.6, -0.1, 0.0).unwrap();
        let s = FreePoint2::with_state_noise([0.04, 0.01]).unwrap();
        let a = FreePoint2::with_action_noise([0.16, 0.04]).unwrap(); // Δt² M = (0.04, 0.01)
        let want = log_normal(0.1, 0.04) + log_normal(-0.1, 0.01);
        // 1e-14: a few roundings. Same pose density: B M Bᵀ = R here.
        assert!((s.log_density(&from, &u, &to) - want).abs() < 1e-14);
        assert!((a.log_density(&from, &u, &to) - want).abs() < 1e-14);
        let ns = a.log_density_variant(DensityVariant::NoiseSpace, &from, &u, &to);
        assert!((ns - (want + 2.0 * 0.5f64.ln())).abs() < 1e-14);
        // A changed heading has no density under a point model.
        let turned = Pose2::new(0.6, -0.1, 0.1).unwrap();
        assert_eq!(s.log_density(&from, &u, &turned), f64::NEG_INFINITY);
    }
}
