//! `UnicycleEuler`: the first-order (Euler) kinematic unicycle of the course notes (eq. 15–20).

use crate::error::check_noise;
use crate::{
    DensityVariant, MotionModel, NoiseLocation, ParameterError, VelocityControl, check_lengths,
    log_normal,
};
use mcl_geometry::{DMat3, DVec3, Pose2, PoseGaussian, angle_diff, wrap_angle};
use rand_distr::{Distribution, StandardNormal};

/// The kinematic unicycle integrated with one Euler step.
///
/// # Algorithm
/// Course notes §4, eq. 15 (transition), eq. 17 (G), eq. 18 (V), eq. 19–20 (state noise) and
/// eq. 22 (action noise, `Σ' = G Σ Gᵀ + V M Vᵀ`). Eq. 20 prints `G Σᵀ + R`; that is a typo for
/// `G Σ Gᵀ + R` (`probrob.md` §8).
///
/// # Formula
/// ```text
/// action noise:  v̂ = v + ε_v, ω̂ = ω + ε_ω,  (ε_v, ε_ω) ~ N(0, diag(M))
///                x' = x + Δt v̂ cos θ,  y' = y + Δt v̂ sin θ,  θ' = wrap(θ + Δt ω̂)
/// state noise:   (x', y', θ') = g(x, u) + ε,   ε ~ N(0, diag(R))
/// G = [[1, 0, −Δt v sin θ], [0, 1, Δt v cos θ], [0, 0, 1]],
/// V = [[Δt cos θ, 0], [Δt sin θ, 0], [0, Δt]]     (at the prior mean θ)
/// ```
///
/// # Parameters
/// `M` = `[m_v, m_ω]` ((m/s)², (rad/s)²) or `R` = `[r_x, r_y, r_θ]` (m², m², rad² per step):
/// **variances**, finite and ≥ 0. The control is a [`VelocityControl`] `(v, ω, Δt)`.
///
/// # Example
/// ```
/// use mcl_geometry::{Pose2, PoseGaussian};
/// use mcl_sampling::{MotionModel, UnicycleEuler, VelocityControl};
/// let model = UnicycleEuler::with_action_noise([0.01, 0.01])?;
/// let u = VelocityControl::new(1.0, 0.0, 1.0)?;
/// let g = model.propagate(&PoseGaussian::from_variances(Pose2::identity(), [0.0; 3])?, &u);
/// assert!((g.mean.x() - 1.0).abs() < 1e-15 && g.cov.col(1)[1].abs() < 1e-15);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
///
/// # Notes
/// With action noise the successor lies on the 2-D set `{lateral displacement = 0}` (two noise
/// dimensions, three pose dimensions), so it has no density with respect to `dx dy dθ`. There
/// `PoseSpace` is the density with respect to (displacement along the heading, θ'), which is the
/// noise density divided by `Δt²`, and it is `−∞` off that set (lateral offset > 1e-9 m·max(1,
/// |x|, |y|)). `NoiseSpace` omits the `Δt²`. With state noise both are the Gaussian in pose
/// space (θ residual wrapped). There is no book table, so `BookLiteral` equals `NoiseSpace`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UnicycleEuler {
    location: NoiseLocation,
    var: [f64; 3],
}

impl UnicycleEuler {
    /// Action-space noise `M = diag(m_v, m_ω)`.
    ///
    /// # Errors
    /// [`ParameterError::InvalidNoise`] naming `M[i]`.
    pub fn with_action_noise(m: [f64; 2]) -> Result<Self, ParameterError> {
        let [a, b] = check_noise(["M[0]", "M[1]"], m)?;
        Ok(Self {
            location: NoiseLocation::Action,
            var: [a, b, 0.0],
        })
    }

    /// State-space noise `R = diag(r_x, r_y, r_θ)`.
    ///
    /// # Errors
    /// [`ParameterError::InvalidNoise`] naming `R[i]`.
    pub fn with_state_noise(r: [f64; 3]) -> Result<Self, ParameterError> {
        Ok(Self {
            location: NoiseLocation::State,
            var: check_noise(["R[0]", "R[1]", "R[2]"], r)?,
        })
    }

    /// Where the noise is added.
    pub const fn noise_location(&self) -> NoiseLocation {
        self.location
    }

    /// `(G, V, M)` at the prior mean: eq. 17, eq. 18 padded with a zero third column, and
    /// `M = diag(m_v, m_ω, 0)` (for state noise `M` is zero and `R` is added instead).
    pub fn jacobians(&self, mean: &Pose2, control: &VelocityControl) -> (DMat3, DMat3, DMat3) {
        let (s, c) = mean.theta().sin_cos();
        let (v, dt) = (control.v(), control.dt());
        let g = DMat3::from_cols(DVec3::X, DVec3::Y, DVec3::new(-dt * v * s, dt * v * c, 1.0));
        let jv = DMat3::from_cols(
            DVec3::new(dt * c, dt * s, 0.0),
            DVec3::new(0.0, 0.0, dt),
            DVec3::ZERO,
        );
        let m = match self.location {
            NoiseLocation::Action => {
                DMat3::from_diagonal(DVec3::new(self.var[0], self.var[1], 0.0))
            }
            NoiseLocation::State => DMat3::ZERO,
        };
        (g, jv, m)
    }

    /// `log p(to | from, control)` in the chosen variant (see the type's notes).
    pub fn log_density_variant(
        &self,
        variant: DensityVariant,
        from: &Pose2,
        control: &VelocityControl,
        to: &Pose2,
    ) -> f64 {
        let (s, c) = from.theta().sin_cos();
        let (dx, dy) = (to.x() - from.x(), to.y() - from.y());
        let dt = control.dt();
        match self.location {
            NoiseLocation::State => {
                let v = control.v();
                let e = [
                    dx - dt * v * c,
                    dy - dt * v * s,
                    angle_diff(to.theta(), from.theta() + dt * control.omega()),
                ];
                (0..3).map(|i| log_normal(e[i], self.var[i])).sum()
            }
            NoiseLocation::Action => {
                let lateral = -dx * s + dy * c;
                let scale = 1f64.max(from.x().abs()).max(from.y().abs());
                if lateral.abs() > 1e-9 * scale {
                    return f64::NEG_INFINITY;
                }
                let v_hat = (dx * c + dy * s) / dt;
                let w_hat = angle_diff(to.theta(), from.theta()) / dt;
                let p = log_normal(v_hat - control.v(), self.var[0])
                    + log_normal(w_hat - control.omega(), self.var[1]);
                match variant {
                    DensityVariant::PoseSpace => p - 2.0 * dt.ln(),
                    _ => p,
                }
            }
        }
    }
}

impl MotionModel for UnicycleEuler {
    type Control = VelocityControl;

    fn sample<R: rand::Rng + ?Sized>(
        &self,
        pose: &Pose2,
        control: &VelocityControl,
        rng: &mut R,
    ) -> Pose2 {
        let s = self.var.map(f64::sqrt);
        let (x, y, t) = draw(
            self.location,
            pose.x(),
            pose.y(),
            pose.theta(),
            control,
            s,
            rng,
        );
        Pose2::new_unchecked(x, y, t)
    }

    fn sample_batch<R: rand::Rng + ?Sized>(
        &self,
        control: &VelocityControl,
        x: &mut [f64],
        y: &mut [f64],
        theta: &mut [f64],
        rng: &mut R,
    ) {
        check_lengths(x, y, theta);
        let s = self.var.map(f64::sqrt);
        for i in 0..x.len() {
            (x[i], y[i], theta[i]) = draw(self.location, x[i], y[i], theta[i], control, s, rng);
        }
    }

    fn log_density(&self, from: &Pose2, control: &VelocityControl, to: &Pose2) -> f64 {
        self.log_density_variant(DensityVariant::PoseSpace, from, control, to)
    }

    fn propagate(&self, prior: &PoseGaussian, control: &VelocityControl) -> PoseGaussian {
        let (g, jv, m) = self.jacobians(&prior.mean, control);
        let p = &prior.mean;
        let (s, c) = p.theta().sin_cos();
        let (v, dt) = (control.v(), control.dt());
        let mean = Pose2::new_unchecked(
            p.x() + dt * v * c,
            p.y() + dt * v * s,
            p.theta() + dt * control.omega(),
        );
        let q = match self.location {
            NoiseLocation::Action => jv * m * jv.transpose(),
            NoiseLocation::State => DMat3::from_diagonal(DVec3::from_array(self.var)),
        };
        prior.propagate(mean, &g, &q)
    }
}

/// One noisy step. Action noise: normals for v, ω; state noise: normals for x, y, θ.
#[inline(always)]
fn draw<R: rand::Rng + ?Sized>(
    location: NoiseLocation,
    x: f64,
    y: f64,
    t: f64,
    u: &VelocityControl,
    s: [f64; 3],
    rng: &mut R,
) -> (f64, f64, f64) {
    let (st, ct) = t.sin_cos();
    let dt = u.dt();
    match location {
        NoiseLocation::Action => {
            let zv: f64 = StandardNormal.sample(rng);
            let zw: f64 = StandardNormal.sample(rng);
            let v = u.v() + s[0] * zv;
            let w = u.omega() + s[1] * zw;
            (x + dt * v * ct, y + dt * v * st, wrap_angle(t + dt * w))
        }
        NoiseLocation::State => {
            let z0: f64 = StandardNormal.sample(rng);
            let z1: f64 = StandardNormal.sample(rng);
            let z2: f64 = StandardNormal.sample(rng);
            (
                x + dt * u.v() * ct + s[0] * z0,
                y + dt * u.v() * st + s[1] * z1,
                wrap_angle(t + dt * u.omega() + s[2] * z2),
            )
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_xoshiro::Xoshiro256PlusPlus;

    #[test]
    fn noise_free_step_and_jacobians() {
        let m = UnicycleEuler::with_action_noise([0.0, 0.0]).unwrap();
        let u = VelocityControl::new(2.0, 1.0, 0.5).unwrap();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(0);
        let p = m.sample(
            &Pose2::new(1.0, 0.0, std::f64::consts::FRAC_PI_2).unwrap(),
            &u,
            &mut rng,
        );
        // x' = 1 + 0.5·2·cos(π/2) = 1, y' = 1; 1e-15: cos(π/2) ≈ 6e-17.
        assert!(p.abs_diff_eq(
            &Pose2::new(1.0, 1.0, std::f64::consts::FRAC_PI_2 + 0.5).unwrap(),
            1e-15
        ));
        let (g, v, _) = m.jacobians(&Pose2::new(0.0, 0.0, 0.3).unwrap(), &u);
        // eq. 17/18 by hand: G[0,2] = −Δt v sin θ, V[:,0] = Δt (cos θ, sin θ, 0).
        assert!((g.col(2)[0] + 0.5 * 2.0 * 0.3f64.sin()).abs() < 1e-15);
        assert!((v.col(0)[1] - 0.5 * 0.3f64.sin()).abs() < 1e-15);
        assert_eq!(v.col(1)[2], 0.5);
    }

    #[test]
    fn action_density_lives_on_the_heading_line() {
        let m = UnicycleEuler::with_action_noise([0.04, 0.01]).unwrap();
        let u = VelocityControl::new(1.0, 0.2, 0.5).unwrap();
        let from = Pose2::new(0.0, 0.0, 0.0).unwrap();
        let on = Pose2::new(0.55, 0.0, 0.12).unwrap();
        // v̂ = 1.1, ω̂ = 0.24; density (ln N(0.1; 0.04) + ln N(0.04; 0.01)) − 2 ln 0.5.
        let want = log_normal(0.1, 0.04) + log_normal(0.04, 0.01) - 2.0 * 0.5f64.ln();
        assert!((m.log_density(&from, &u, &on) - want).abs() < 1e-12);
        let off = Pose2::new(0.55, 0.01, 0.12).unwrap();
        assert_eq!(m.log_density(&from, &u, &off), f64::NEG_INFINITY);
    }
}
