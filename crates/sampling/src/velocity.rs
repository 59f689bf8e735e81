//! `VelocityModel`: the velocity (arc) motion model, `sample_motion_model_velocity`.

use crate::error::{check_control, check_dt, check_noise};
use crate::{
    DensityVariant, MotionModel, ParameterError, check_lengths, log_normal, sinc, sinc_derivative,
};
use mcl_geometry::{DMat3, DVec3, Pose2, PoseGaussian, angle_diff, wrap_angle};
use mcl_math::Precision;
use rand_distr::{Distribution, StandardNormal};

/// A velocity control `(v, ω)` held for `dt` seconds.
///
/// `dt` lives here rather than in the model because real data arrives at irregular intervals:
/// one model serves every step, and each step's control carries its own `dt`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VelocityControl {
    v: f64,
    omega: f64,
    dt: f64,
}

impl VelocityControl {
    /// A control of translational velocity `v` (m/s, any sign), rotational velocity `omega`
    /// (rad/s, counter-clockwise positive) held for `dt` (s).
    ///
    /// # Errors
    /// [`ParameterError::NonFiniteControl`] for a non-finite `v` or `omega`,
    /// [`ParameterError::ControlTooLarge`] for one above [`crate::MAX_CONTROL`] (1e15) in
    /// magnitude; [`ParameterError::InvalidDt`] unless `dt` is finite, > 0 and ≤ 1e15 s.
    pub fn new(v: f64, omega: f64, dt: f64) -> Result<Self, ParameterError> {
        check_control(["v", "omega"], [v, omega])?;
        let dt = check_dt(dt)?;
        Ok(Self { v, omega, dt })
    }

    /// Translational velocity (m/s).
    #[inline]
    pub const fn v(&self) -> f64 {
        self.v
    }

    /// Rotational velocity (rad/s).
    #[inline]
    pub const fn omega(&self) -> f64 {
        self.omega
    }

    /// Time step (s).
    #[inline]
    pub const fn dt(&self) -> f64 {
        self.dt
    }
}

/// The noisy velocities `(v̂, ω̂, γ̂)` that explain a pose change (the signed inverse of
/// `probrob.md` §2.1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VelocityNoise {
    /// v̂, m/s.
    pub v_hat: f64,
    /// ω̂, rad/s.
    pub omega_hat: f64,
    /// γ̂, rad/s: the extra final rotation rate.
    pub gamma_hat: f64,
}

/// The velocity motion model of *Probabilistic Robotics* §5.3, in the exact chord/sinc form.
///
/// # Algorithm
/// `sample_motion_model_velocity` (Table 5.3; course notes eq. 21–22), the density
/// `motion_model_velocity` (Table 5.1) with the sign erratum and the pose-space Jacobian fixed,
/// and the EKF linearisation of Table 7.2 with a third, γ̂, column in `V`.
///
/// # Formula
/// ```text
/// v̂ = v + ε_v,  ε_v ~ N(0, α1 v² + α2 ω²)
/// ω̂ = ω + ε_ω,  ε_ω ~ N(0, α3 v² + α4 ω²)
/// γ̂ =     ε_γ,  ε_γ ~ N(0, α5 v² + α6 ω²)
/// h = ω̂Δt/2,  d = v̂Δt·sinc(h)                    (chord length; sinc h = sin h / h)
/// x' = x + d cos(θ + h),  y' = y + d sin(θ + h),  θ' = wrap(θ + ω̂Δt + γ̂Δt)
/// ```
/// This is the book's `x' = x − (v̂/ω̂) sin θ + (v̂/ω̂) sin(θ + ω̂Δt)` (and likewise `y'`)
/// rewritten without the 0/0 at ω̂ = 0 (`probrob.md` §1.1).
///
/// # Parameters
/// `alpha = [α1, …, α6]`, finite and ≥ 0, coefficients of **variances** (not standard
/// deviations): α1, α4, α6 dimensionless; α2 in m²/rad²; α3, α5 in rad²/m².
///
/// # Example
/// ```
/// use mcl_geometry::Pose2;
/// use mcl_sampling::{MotionModel, VelocityControl, VelocityModel};
/// use rand::SeedableRng;
/// use rand_xoshiro::Xoshiro256PlusPlus;
///
/// let model = VelocityModel::new([0.0; 6])?; // noise-free
/// let u = VelocityControl::new(1.0, 0.5, 0.5)?;
/// let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
/// let p = model.sample(&Pose2::new(1.0, 2.0, 0.3)?, &u, &mut rng);
/// assert!((p.x() - 1.4543340445).abs() < 1e-9 && (p.y() - 2.2056239341).abs() < 1e-9);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
///
/// # Notes
/// * v = ω = 0 gives zero noise (a "perfect stop"), as in the book.
/// * The density inverts with the **signed** chord (`probrob.md` §2.1): the book's unsigned r*
///   returns the wrong v̂ sign for (+v, −ω) and (−v, +ω); that form survives only as
///   [`DensityVariant::BookLiteral`]. The inverse assumes |ω̂Δt| < π (an arc beyond a half turn
///   cannot be told from the complementary reverse arc).
/// * [`MotionModel::log_density`] divides by `|det J| = |v̂|Δt⁴ sinc²(h)/2`, so it integrates
///   to 1 over pose space (`probrob.md` §2.2). At `(x', y') = (x, y)` exactly the noise is not
///   identifiable; the density there is the convention of §2.1 (v̂ = 0, marginal over the ω/γ
///   split) with `|det J|` floored at `1e-12·Δt⁴/2` (the value at |v̂| = 1e-12 m/s); it is a
///   point of measure zero.
/// * Densities floor every variance at [`DENSITY_VARIANCE_FLOOR`](crate::DENSITY_VARIANCE_FLOOR).
/// * [`MotionModel::propagate`] uses `V` with three columns `(∂/∂v̂, ∂/∂ω̂, ∂/∂γ̂)` and
///   `M = diag(σ_v², σ_ω², σ_γ²)`, so it describes the same distribution as the sampler; the
///   book's 2-column `V` leaves `Δt²σ_γ²` out of `Σ_θθ` (`probrob.md` §8.1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VelocityModel {
    alpha: [f64; 6],
    precision: Precision,
}

impl VelocityModel {
    /// A model with noise coefficients `[α1, …, α6]` (variance coefficients).
    ///
    /// # Errors
    /// [`ParameterError::InvalidNoise`] naming the first α that is negative, non-finite or above
    /// [`crate::MAX_NOISE`] (1e30).
    pub fn new(alpha: [f64; 6]) -> Result<Self, ParameterError> {
        let alpha = check_noise(
            ["alpha1", "alpha2", "alpha3", "alpha4", "alpha5", "alpha6"],
            alpha,
        )?;
        Ok(Self {
            alpha,
            precision: Precision::Double,
        })
    }

    /// The same model with its batch sampler ([`MotionModel::sample_batch`], the filter's
    /// predict) in `precision` ([`Precision::Double`] by default). The scalar methods
    /// (`sample`, `log_density`, `propagate`) always run in `f64`.
    ///
    /// With [`Precision::Single`], as for the odometry model
    /// ([`OdometryModel::with_precision`](crate::OdometryModel::with_precision)): `f32`
    /// normals (`mcl_math::LaneRng::normal_block_f32`), the noisy `v̂`, `ω̂`, `γ̂`, the chord
    /// length `v̂Δt·sinc(ω̂Δt/2)`, the heading's `sin_cos(θ + ω̂Δt/2)` and the heading increment
    /// `(ω̂ + γ̂)Δt` in `f32` (the heading reduced to [−π, π] in `f64` and rounded), the pose
    /// update in `f64`. The statistical tests of the batch sampler run in both precisions
    /// (`tests/velocity_stats.rs`); the same bits at every thread count and vector level.
    /// About 2× faster on the sampler (`sampling/velocity-single`, docs/performance.md).
    pub fn with_precision(mut self, precision: Precision) -> Self {
        self.precision = precision;
        self
    }

    /// The precision of the batch sampler ([`VelocityModel::with_precision`]).
    pub fn precision(&self) -> Precision {
        self.precision
    }

    /// The coefficients `[α1, …, α6]`.
    #[inline]
    pub const fn alpha(&self) -> [f64; 6] {
        self.alpha
    }

    /// The noise variances `(σ_v², σ_ω², σ_γ²)` for a control: `(α1 v² + α2 ω², α3 v² + α4 ω²,
    /// α5 v² + α6 ω²)`, in (m/s)², (rad/s)², (rad/s)².
    #[inline]
    pub fn variances(&self, control: &VelocityControl) -> [f64; 3] {
        let [a1, a2, a3, a4, a5, a6] = self.alpha;
        let (v2, w2) = (control.v * control.v, control.omega * control.omega);
        [a1 * v2 + a2 * w2, a3 * v2 + a4 * w2, a5 * v2 + a6 * w2]
    }

    /// The deterministic map `(pose, v̂, ω̂, γ̂, Δt) → pose'` of the sampler (chord form).
    pub fn apply(pose: &Pose2, noise: &VelocityNoise, dt: f64) -> Pose2 {
        let (x, y, t) = step(
            pose.x(),
            pose.y(),
            pose.theta(),
            noise.v_hat,
            noise.omega_hat,
            noise.gamma_hat,
            dt,
        );
        Pose2::new_unchecked(x, y, t)
    }

    /// The signed inverse of `probrob.md` §2.1: the `(v̂, ω̂, γ̂)` that take `from` to `to` in
    /// `dt`. Exact in all four sign quadrants and through ω̂ = 0, for |ω̂Δt| < π. When
    /// `(x', y') = (x, y)` it returns `v̂ = 0, ω̂ = 0, γ̂ = angle_diff(θ', θ)/Δt` (only the sum
    /// ω̂ + γ̂ is identifiable there).
    pub fn invert(from: &Pose2, to: &Pose2, dt: f64) -> VelocityNoise {
        let (s, c) = from.theta().sin_cos();
        let (dx, dy) = (to.x() - from.x(), to.y() - from.y());
        let a = dx * c + dy * s;
        let b = -dx * s + dy * c;
        let dtheta = wrap_angle(2.0 * b.atan2(a));
        let h = 0.5 * dtheta;
        let sign = if a * h.cos() + b * h.sin() < 0.0 {
            -1.0
        } else {
            1.0
        };
        let v_hat = sign * a.hypot(b) / (dt * sinc(h));
        VelocityNoise {
            v_hat,
            omega_hat: dtheta / dt,
            gamma_hat: angle_diff(to.theta() - from.theta(), dtheta) / dt,
        }
    }

    /// `log p(to | from, control)` in the chosen variant (`probrob.md` §2.2).
    ///
    /// * [`DensityVariant::PoseSpace`] (what [`MotionModel::log_density`] returns): signed
    ///   inverse, noise density divided by `|det J|`.
    /// * [`DensityVariant::NoiseSpace`]: signed inverse, no Jacobian.
    /// * [`DensityVariant::BookLiteral`]: Table 5.1 as printed (unsigned r*, no Jacobian), with
    ///   the angle differences wrapped. Where the printed formula is 0/0 (a straight chord,
    ///   `(y−y') cos θ = (x−x') sin θ`), it takes the straight-line limit ω̂ = 0,
    ///   v̂ = |chord|/Δt; at `(x', y') = (x, y)` it uses the convention of `PoseSpace`.
    pub fn log_density_variant(
        &self,
        variant: DensityVariant,
        from: &Pose2,
        control: &VelocityControl,
        to: &Pose2,
    ) -> f64 {
        let [var_v, var_w, var_g] = self.variances(control);
        let dt = control.dt;
        let (dx, dy) = (to.x() - from.x(), to.y() - from.y());
        if dx == 0.0 && dy == 0.0 {
            // §2.1: v̂ = 0; marginalise over the ω/γ split of the total turn rate.
            let rate = angle_diff(to.theta(), from.theta()) / dt;
            let p = log_normal(control.v, var_v) + log_normal(rate - control.omega, var_w + var_g);
            return match variant {
                DensityVariant::PoseSpace => {
                    p - ln_dt4_times(1e-12 / 2.0, 1e-12 * dt.powi(4) / 2.0, dt)
                }
                _ => p,
            };
        }
        let noise = match variant {
            DensityVariant::BookLiteral => book_inverse(from, to, dt),
            _ => Self::invert(from, to, dt),
        };
        let p = log_normal(control.v - noise.v_hat, var_v)
            + log_normal(control.omega - noise.omega_hat, var_w)
            + log_normal(noise.gamma_hat, var_g);
        match variant {
            DensityVariant::PoseSpace => {
                let s = sinc(0.5 * noise.omega_hat * dt);
                let det =
                    (noise.v_hat.abs() * dt.powi(4) * s * s / 2.0).max(1e-12 * dt.powi(4) / 2.0);
                let c = (noise.v_hat.abs() * s * s / 2.0).max(1e-12 / 2.0);
                p - ln_dt4_times(c, det, dt)
            }
            _ => p,
        }
    }

    /// The Jacobians of the chord form at `(mean, control)` with zero noise, and `M`:
    /// `(G, V, M)` of `probrob.md` §8.1 (sinc form, exact through ω → 0). `V`'s columns are
    /// `∂/∂v̂, ∂/∂ω̂, ∂/∂γ̂`; `M = diag(σ_v², σ_ω², σ_γ²)`.
    pub fn jacobians(&self, mean: &Pose2, control: &VelocityControl) -> (DMat3, DMat3, DMat3) {
        let (v, w, dt) = (control.v, control.omega, control.dt);
        let h = 0.5 * w * dt;
        let s = sinc(h);
        let sp = sinc_derivative(h);
        let (sphi, cphi) = (mean.theta() + h).sin_cos();
        let g = DMat3::from_cols(
            DVec3::X,
            DVec3::Y,
            DVec3::new(-v * dt * s * sphi, v * dt * s * cphi, 1.0),
        );
        let k = 0.5 * v * dt * dt;
        let jv = DMat3::from_cols(
            DVec3::new(dt * s * cphi, dt * s * sphi, 0.0),
            DVec3::new(k * (sp * cphi - s * sphi), k * (sp * sphi + s * cphi), dt),
            DVec3::new(0.0, 0.0, dt),
        );
        let m = DMat3::from_diagonal(DVec3::from_array(self.variances(control)));
        (g, jv, m)
    }
}

/// The sampler's deterministic map in the chord form; shared by `sample` and `sample_batch` so
/// the two agree bit for bit.
#[inline(always)]
fn step(x: f64, y: f64, theta: f64, v: f64, w: f64, g: f64, dt: f64) -> (f64, f64, f64) {
    let h = 0.5 * w * dt;
    let d = v * dt * sinc(h);
    let (s, c) = (theta + h).sin_cos();
    (x + d * c, y + d * s, wrap_angle(theta + w * dt + g * dt))
}

/// Table 5.1's inverse exactly as printed (unsigned r*), with wrapped angle differences.
fn book_inverse(from: &Pose2, to: &Pose2, dt: f64) -> VelocityNoise {
    let (x, y, th) = (from.x(), from.y(), from.theta());
    let (xp, yp) = (to.x(), to.y());
    let (s, c) = th.sin_cos();
    let num = (x - xp) * c + (y - yp) * s;
    let den = (y - yp) * c - (x - xp) * s;
    let mu = 0.5 * num / den;
    if den == 0.0 || !mu.is_finite() {
        // Straight chord: the printed formula is 0/0; its limit has ω̂ = 0 and the unsigned
        // speed.
        return VelocityNoise {
            v_hat: (xp - x).hypot(yp - y) / dt,
            omega_hat: 0.0,
            gamma_hat: angle_diff(to.theta(), th) / dt,
        };
    }
    let xs = 0.5 * (x + xp) + mu * (y - yp);
    let ys = 0.5 * (y + yp) + mu * (xp - x);
    let r = (x - xs).hypot(y - ys);
    let dtheta = angle_diff((yp - ys).atan2(xp - xs), (y - ys).atan2(x - xs));
    let omega_hat = dtheta / dt;
    VelocityNoise {
        v_hat: omega_hat * r,
        omega_hat,
        gamma_hat: angle_diff(to.theta(), th) / dt - omega_hat,
    }
}

impl MotionModel for VelocityModel {
    type Control = VelocityControl;

    fn sample<R: rand::Rng + ?Sized>(
        &self,
        pose: &Pose2,
        control: &VelocityControl,
        rng: &mut R,
    ) -> Pose2 {
        let [sv, sw, sg] = self.variances(control).map(f64::sqrt);
        let (x, y, t) = draw(pose.x(), pose.y(), pose.theta(), control, [sv, sw, sg], rng);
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
        let sigma = self.variances(control).map(f64::sqrt);
        let u = [control.v, control.omega, control.dt];
        match self.precision {
            Precision::Single => crate::kernel::velocity_batch_single(u, sigma, x, y, theta, rng),
            _ => crate::kernel::velocity_batch(u, sigma, x, y, theta, rng),
        }
    }

    fn log_density(&self, from: &Pose2, control: &VelocityControl, to: &Pose2) -> f64 {
        self.log_density_variant(DensityVariant::PoseSpace, from, control, to)
    }

    fn propagate(&self, prior: &PoseGaussian, control: &VelocityControl) -> PoseGaussian {
        let (g, jv, m) = self.jacobians(&prior.mean, control);
        let (x, y, t) = step(
            prior.mean.x(),
            prior.mean.y(),
            prior.mean.theta(),
            control.v,
            control.omega,
            0.0,
            control.dt,
        );
        let q = jv * m * jv.transpose();
        prior.propagate(Pose2::new_unchecked(x, y, t), &g, &q)
    }
}

/// One noisy step: three standard normals in the order v, ω, γ, then the chord map.
#[inline(always)]
fn draw<R: rand::Rng + ?Sized>(
    x: f64,
    y: f64,
    theta: f64,
    u: &VelocityControl,
    sigma: [f64; 3],
    rng: &mut R,
) -> (f64, f64, f64) {
    let zv: f64 = StandardNormal.sample(rng);
    let zw: f64 = StandardNormal.sample(rng);
    let zg: f64 = StandardNormal.sample(rng);
    step(
        x,
        y,
        theta,
        u.v + sigma[0] * zv,
        u.omega + sigma[1] * zw,
        sigma[2] * zg,
        u.dt,
    )
}

/// `ln(v)` for `v = c·dt⁴` (`c > 0`) as the density computes it: `v.ln()` where `v` is a
/// normal number (ordinary steps keep their bits), else `ln c + 4 ln dt`, for the steps where
/// `dt⁴` underflows (below about 1e-77 s; the density came out +∞) or `v` overflows.
fn ln_dt4_times(c: f64, v: f64, dt: f64) -> f64 {
    if v.is_normal() {
        v.ln()
    } else {
        c.ln() + 4.0 * dt.ln()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_xoshiro::Xoshiro256PlusPlus;

    fn pose(x: f64, y: f64, t: f64) -> Pose2 {
        Pose2::new(x, y, t).unwrap()
    }

    fn at(m: &DMat3, r: usize, c: usize) -> f64 {
        m.col(c)[r]
    }

    #[test]
    fn rejects_bad_parameters() {
        let e = VelocityModel::new([0.1, 0.1, -0.1, 0.0, 0.0, 0.0]).unwrap_err();
        assert_eq!(
            e,
            ParameterError::InvalidNoise {
                name: "alpha3",
                value: -0.1
            }
        );
        assert!(VelocityModel::new([f64::NAN, 0.0, 0.0, 0.0, 0.0, 0.0]).is_err());
        assert!(VelocityControl::new(1.0, 0.0, 0.0).is_err());
        assert!(VelocityControl::new(f64::INFINITY, 0.0, 1.0).is_err());
    }

    #[test]
    fn noise_free_golden_vectors() {
        // probrob.md §1.3 test 1; tolerance 1e-9 as given there (the vectors have 10 digits).
        let model = VelocityModel::new([0.0; 6]).unwrap();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(0);
        let start = pose(1.0, 2.0, 0.3);
        for (v, w, want) in [
            (1.0, 0.5, [1.4543340445, 2.2056239341, 0.55]),
            (1.0, -0.5, [1.4910820748, 2.0868275425, 0.05]),
            (-1.0, 0.5, [0.5456659555, 1.7943760659, 0.55]),
            (1.0, 0.0, [1.4776682446, 2.1477601033, 0.3]),
        ] {
            let u = VelocityControl::new(v, w, 0.5).unwrap();
            let p = model.sample(&start, &u, &mut rng);
            assert!(
                p.abs_diff_eq(&pose(want[0], want[1], want[2]), 1e-9),
                "{v} {w}: {p}"
            );
            // The batch kernel (its own sin_cos, ≤ 1 ulp) agrees to 1e-15.
            let (mut x, mut y, mut t) = ([1.0], [2.0], [0.3]);
            model.sample_batch(&u, &mut x, &mut y, &mut t, &mut rng);
            assert!(pose(x[0], y[0], t[0]).abs_diff_eq(&p, 1e-15));
        }
    }

    #[test]
    fn chord_form_matches_book_form_and_is_continuous() {
        // The book's closed form, for |ω| ≥ 1e-3; 1e-12: round-off of a few ops on 10 m values.
        let book = |p: &Pose2, v: f64, w: f64, dt: f64| {
            let r = v / w;
            let t = p.theta();
            [
                p.x() - r * t.sin() + r * (t + w * dt).sin(),
                p.y() + r * t.cos() - r * (t + w * dt).cos(),
            ]
        };
        for (x, y, t, v, w, dt) in [
            (10.0, -3.0, 2.0, 1.3, 0.7, 0.5),
            (-5.0, 8.0, -2.9, -0.4, -1.9, 1.0),
            (0.0, 0.0, 3.1, 2.0, 1e-3, 0.1),
        ] {
            let p = pose(x, y, t);
            let n = VelocityNoise {
                v_hat: v,
                omega_hat: w,
                gamma_hat: 0.0,
            };
            let q = VelocityModel::apply(&p, &n, dt);
            let b = book(&p, v, w, dt);
            assert!((q.x() - b[0]).abs() < 1e-12 && (q.y() - b[1]).abs() < 1e-12);
        }
        // Continuity through ω = 0 (§1.3 test 2): |f(1e-9) − f(0)| < 1e-8.
        let p = pose(1.0, 2.0, 0.3);
        let f = |w: f64| {
            VelocityModel::apply(
                &p,
                &VelocityNoise {
                    v_hat: 1.0,
                    omega_hat: w,
                    gamma_hat: 0.0,
                },
                0.5,
            )
        };
        let (a, b) = (f(1e-9), f(0.0));
        assert!((a.to_vec3() - b.to_vec3()).abs().max_element() < 1e-8);
    }

    #[test]
    fn signed_inverse_round_trips_in_all_quadrants() {
        // probrob.md §2.3: grid of v, ω, Δt; recovered noise equals the drawn noise to 1e-9.
        for &v in &[1.0, -1.0, 0.5, -0.5] {
            for &w in &[1.0, -1.0, 0.5, -0.5, 1e-7, -1e-7] {
                for &dt in &[0.1, 0.5] {
                    for (x, y, t) in [(0.0, 0.0, 0.0), (10.0, -10.0, 2.5), (-7.0, 3.0, -3.1)] {
                        let n = VelocityNoise {
                            v_hat: v,
                            omega_hat: w,
                            gamma_hat: 0.2,
                        };
                        let p = pose(x, y, t);
                        let q = VelocityModel::apply(&p, &n, dt);
                        let r = VelocityModel::invert(&p, &q, dt);
                        assert!((r.v_hat - v).abs() < 1e-9, "{v} {w} {dt}: {r:?}");
                        assert!((r.omega_hat - w).abs() < 1e-9, "{v} {w} {dt}: {r:?}");
                        assert!((r.gamma_hat - 0.2).abs() < 1e-9, "{v} {w} {dt}: {r:?}");
                    }
                }
            }
        }
    }

    #[test]
    fn book_literal_gets_the_sign_wrong_where_the_erratum_says() {
        // §2.1: (+1, −0.5) comes back as v̂ = −1 through the literal inverse.
        let p = pose(1.0, 2.0, 0.3);
        let n = VelocityNoise {
            v_hat: 1.0,
            omega_hat: -0.5,
            gamma_hat: 0.0,
        };
        let q = VelocityModel::apply(&p, &n, 0.5);
        let lit = book_inverse(&p, &q, 0.5);
        assert!((lit.v_hat + 1.0).abs() < 1e-9, "{lit:?}");
        // And in the (+, +) quadrant the two inverses agree.
        let n = VelocityNoise {
            v_hat: 1.0,
            omega_hat: 0.5,
            gamma_hat: 0.1,
        };
        let q = VelocityModel::apply(&p, &n, 0.5);
        let lit = book_inverse(&p, &q, 0.5);
        assert!((lit.v_hat - 1.0).abs() < 1e-9 && (lit.gamma_hat - 0.1).abs() < 1e-9);
    }

    #[test]
    fn density_variants_differ_by_the_jacobian() {
        let model = VelocityModel::new([0.01; 6]).unwrap();
        let u = VelocityControl::new(1.0, 0.7, 0.5).unwrap();
        let p = pose(0.0, 0.0, 0.2);
        let q = VelocityModel::apply(
            &p,
            &VelocityNoise {
                v_hat: 1.05,
                omega_hat: 0.6,
                gamma_hat: 0.01,
            },
            0.5,
        );
        let ps = model.log_density(&p, &u, &q);
        let ns = model.log_density_variant(DensityVariant::NoiseSpace, &p, &u, &q);
        let s = sinc(0.5 * 0.6 * 0.5);
        let det: f64 = 1.05 * 0.5f64.powi(4) * s * s / 2.0;
        // 1e-9: the inverse recovers v̂, ω̂ to ~1e-13, ln|det J| is smooth.
        assert!((ns - ps - det.ln()).abs() < 1e-9);
        // By hand: the noise-space density at the known noise.
        let [vv, vw, vg] = model.variances(&u);
        let want = log_normal(-0.05, vv) + log_normal(0.1, vw) + log_normal(0.01, vg);
        assert!((ns - want).abs() < 1e-9);
        // Pure rotation: the §2.1 convention, finite.
        let r = pose(0.0, 0.0, 0.5);
        assert!(model.log_density(&p, &u, &r).is_finite());
    }

    #[test]
    fn jacobians_golden_and_finite_difference() {
        // probrob.md §8.1 test vector; 1e-9: ten printed digits.
        let model = VelocityModel::new([0.0; 6]).unwrap();
        let u = VelocityControl::new(1.0, 0.6, 0.5).unwrap();
        let (g, v, _) = model.jacobians(&pose(0.0, 0.0, 0.4), &u);
        assert!((at(&g, 0, 2) + 0.2603646779).abs() < 1e-9);
        assert!((at(&g, 1, 2) - 0.4246655749).abs() < 1e-9);
        let want = [
            [0.4246655749, -0.0704074687, 0.0],
            [0.2603646779, 0.1029069429, 0.0],
            [0.0, 0.5, 0.5],
        ];
        for r in 0..3 {
            for c in 0..3 {
                assert!((at(&v, r, c) - want[r][c]).abs() < 1e-9, "V[{r}][{c}]");
            }
        }
        // Central differences of the chord form (h = 1e-6, tolerance 1e-6, §8.3), ω down to
        // 1e-12, at the PRIOR heading.
        for &(t, vv, w, dt) in &[
            (0.4, 1.0, 0.6, 0.5),
            (-2.0, -1.5, 2.0, 0.3),
            (3.0, 0.7, 1e-12, 1.0),
            (1.0, 2.0, -1e-5, 0.5),
        ] {
            let u = VelocityControl::new(vv, w, dt).unwrap();
            let (g, jv, _) = model.jacobians(&pose(1.0, -2.0, t), &u);
            let e = 1e-6;
            let f = |th: f64, a: f64, b: f64, c: f64| {
                let (x, y, tt) = step(1.0, -2.0, th, a, b, c, dt);
                DVec3::new(x, y, tt)
            };
            let dth = (f(t + e, vv, w, 0.0) - f(t - e, vv, w, 0.0)) / (2.0 * e);
            let dv = (f(t, vv + e, w, 0.0) - f(t, vv - e, w, 0.0)) / (2.0 * e);
            let dw = (f(t, vv, w + e, 0.0) - f(t, vv, w - e, 0.0)) / (2.0 * e);
            let dg = (f(t, vv, w, e) - f(t, vv, w, -e)) / (2.0 * e);
            assert!((g.col(2) - dth).abs().max_element() < 1e-6);
            assert!((jv.col(0) - dv).abs().max_element() < 1e-6);
            assert!((jv.col(1) - dw).abs().max_element() < 1e-6);
            assert!((jv.col(2) - dg).abs().max_element() < 1e-6);
        }
    }

    #[test]
    fn sinc_jacobians_match_closed_form_and_limits() {
        let model = VelocityModel::new([0.0; 6]).unwrap();
        let (th, v, dt) = (0.4, 1.0, 0.5);
        // Closed form of §8.1 at |ω| ≥ 0.1; 1e-12: round-off (no cancellation at this ω).
        for w in [0.1, -0.7, 2.5] {
            let u = VelocityControl::new(v, w, dt).unwrap();
            let (g, jv, _) = model.jacobians(&pose(0.0, 0.0, th), &u);
            let (s0, c0) = f64::sin_cos(th);
            let (s1, c1) = f64::sin_cos(th + w * dt);
            assert!((at(&g, 0, 2) - (v / w) * (-c0 + c1)).abs() < 1e-12);
            assert!((at(&g, 1, 2) - (v / w) * (-s0 + s1)).abs() < 1e-12);
            assert!((at(&jv, 0, 0) - (-s0 + s1) / w).abs() < 1e-12);
            assert!((at(&jv, 1, 0) - (c0 - c1) / w).abs() < 1e-12);
            let v01 = v * (s0 - s1) / (w * w) + v * c1 * dt / w;
            let v11 = -v * (c0 - c1) / (w * w) + v * s1 * dt / w;
            assert!((at(&jv, 0, 1) - v01).abs() < 1e-12);
            assert!((at(&jv, 1, 1) - v11).abs() < 1e-12);
        }
        // Limits at ω = 0 (1e-15) and ω = 1e-9 (1e-8: the limits are off by ≈ |v|Δt²|ω|/2).
        for (w, tol) in [(0.0, 1e-15), (1e-9, 1e-8)] {
            let u = VelocityControl::new(v, w, dt).unwrap();
            let (g, jv, _) = model.jacobians(&pose(0.0, 0.0, th), &u);
            let (s0, c0) = f64::sin_cos(th);
            assert!((at(&g, 0, 2) + v * dt * s0).abs() < tol);
            assert!((at(&g, 1, 2) - v * dt * c0).abs() < tol);
            assert!((at(&jv, 0, 0) - dt * c0).abs() < tol);
            assert!((at(&jv, 1, 0) - dt * s0).abs() < tol);
            assert!((at(&jv, 0, 1) + 0.5 * v * dt * dt * s0).abs() < tol);
            assert!((at(&jv, 1, 1) - 0.5 * v * dt * dt * c0).abs() < tol);
        }
    }

    #[test]
    fn propagate_is_symmetric_psd_and_uses_prior_heading() {
        let model = VelocityModel::new([1e-3; 6]).unwrap();
        let u = VelocityControl::new(1.0, 0.6, 0.5).unwrap();
        let prior = PoseGaussian::from_variances(pose(0.0, 0.0, 0.4), [1e-3, 2e-3, 1e-3]).unwrap();
        let out = model.propagate(&prior, &u);
        let (g, jv, m) = model.jacobians(&prior.mean, &u);
        let want = g * prior.cov * g.transpose() + jv * m * jv.transpose();
        // 1e-15: round-off of two 3×3 products of entries ≤ 1e-2.
        assert!(
            (out.cov - want)
                .to_cols_array()
                .iter()
                .all(|d| d.abs() < 1e-15)
        );
        assert!(PoseGaussian::new(out.mean, out.cov).is_ok()); // symmetric and PSD
        assert!((out.mean.theta() - 0.7).abs() < 1e-15);
    }
}
