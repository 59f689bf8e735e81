//! On a linear-Gaussian problem (free point, position measurements) the particle filter's mean
//! and covariance converge to the Kalman filter's, which is exact there.

use mcl_filter::{FilterConfig, Initialization, ParticleFilter, ResamplePolicy};
use mcl_geometry::{Pose2, PoseGaussian};
use mcl_likelihood::MeasurementModel;
use mcl_sampling::{FreePoint2, PointControl};

/// Direct position measurements `z = (x, y) + N(0, diag(q))`.
struct PositionSensor {
    q: [f64; 2],
}

impl PositionSensor {
    fn log_lik(&self, x: f64, y: f64, z: &[f64; 2]) -> f64 {
        let ln2pi = (2.0 * std::f64::consts::PI).ln();
        let (dx, dy) = (z[0] - x, z[1] - y);
        -0.5 * (dx * dx / self.q[0]
            + dy * dy / self.q[1]
            + 2.0 * ln2pi
            + (self.q[0] * self.q[1]).ln())
    }
}

impl MeasurementModel for PositionSensor {
    type Frame = [f64; 2];
    type Map = ();
    type Error = std::convert::Infallible;

    fn log_likelihood(&self, pose: &Pose2, z: &[f64; 2], _: &()) -> Result<f64, Self::Error> {
        Ok(self.log_lik(pose.x(), pose.y(), z))
    }

    fn accumulate_log_likelihood(
        &self,
        z: &[f64; 2],
        _: &(),
        x: &[f64],
        y: &[f64],
        _theta: &[f64],
        log_weights: &mut [f64],
    ) -> Result<(), Self::Error> {
        for i in 0..x.len() {
            log_weights[i] += self.log_lik(x[i], y[i], z);
        }
        Ok(())
    }

    fn sample_pose<R: rand::Rng + ?Sized>(&self, _: &[f64; 2], _: &(), _: &mut R) -> Option<Pose2> {
        None
    }
}

/// A diagonal Kalman filter per axis (the problem separates: R and Q are diagonal).
#[derive(Clone, Copy)]
struct Kf {
    mean: [f64; 2],
    var: [f64; 2],
}

impl Kf {
    fn predict(&mut self, u: [f64; 2], r: [f64; 2]) {
        for i in 0..2 {
            self.mean[i] += u[i];
            self.var[i] += r[i];
        }
    }
    fn update(&mut self, z: [f64; 2], q: [f64; 2]) {
        for i in 0..2 {
            let k = self.var[i] / (self.var[i] + q[i]);
            self.mean[i] += k * (z[i] - self.mean[i]);
            self.var[i] *= 1.0 - k;
        }
    }
}

fn run(n: usize, q_filter: [f64; 2]) -> (Vec<[f64; 4]>, Vec<Kf>) {
    let r = [0.04, 0.09];
    let q_true = [0.25, 0.16];
    let u = PointControl::new(1.0, 0.5, 1.0).expect("finite control");
    let zs: [[f64; 2]; 8] = [
        [1.3, 0.2],
        [1.8, 1.4],
        [3.2, 1.3],
        [4.1, 2.2],
        [4.7, 2.4],
        [6.3, 3.1],
        [7.0, 3.3],
        [7.8, 4.4],
    ];
    let prior = PoseGaussian::from_variances(Pose2::identity(), [1.0, 1.0, 0.0]).expect("prior");
    let mut config = FilterConfig::new(n, 77);
    config.policy = ResamplePolicy::always();
    let mut pf = ParticleFilter::new(
        FreePoint2::with_state_noise(r).expect("valid R"),
        PositionSensor { q: q_filter },
        config,
        Initialization::Gaussian(prior),
    )
    .expect("valid filter");
    let mut kf = Kf {
        mean: [0.0, 0.0],
        var: [1.0, 1.0],
    };
    let (mut pf_out, mut kf_out) = (Vec::new(), Vec::new());
    for z in zs {
        pf.predict(&u);
        pf.update(&z, &()).expect("infallible");
        // Compare after the update, before resampling adds its own noise.
        let e = pf.estimate().expect("defined");
        pf_out.push([e.mean.x(), e.mean.y(), e.cov.col(0)[0], e.cov.col(1)[1]]);
        pf.resample();
        kf.predict([1.0, 0.5], r);
        kf.update(z, q_true);
        kf_out.push(kf);
    }
    (pf_out, kf_out)
}

#[test]
fn particle_filter_matches_kalman_filter() {
    let n = 200_000;
    let (pf, kf) = run(n, [0.25, 0.16]);
    let worst = pf
        .iter()
        .zip(&kf)
        .flat_map(|(p, k)| (0..2).map(move |i| (p[2 + i] - k.var[i]).abs() / k.var[i]))
        .fold(0.0, f64::max);
    eprintln!("worst relative variance error {worst:.4}");
    for (t, (p, k)) in pf.iter().zip(&kf).enumerate() {
        for i in 0..2 {
            // Monte Carlo error of a weighted mean: σ/√ESS; after a resample every step the
            // set's effective size is below N; 6σ at an effective N/4 allows for that and for
            // the 16 comparisons.
            let tol = 6.0 * (k.var[i] / (n as f64 / 4.0)).sqrt();
            let err = (p[i] - k.mean[i]).abs();
            assert!(
                err < tol,
                "step {t} axis {i}: mean {} vs KF {} (tolerance {tol:e})",
                p[i],
                k.mean[i]
            );
            // A sample variance's relative SE is √(2/ESS) ≈ 0.6 % at an effective N/4; 4 %
            // leaves room for resampling's extra variance over 8 steps.
            let rel = (p[2 + i] - k.var[i]).abs() / k.var[i];
            assert!(
                rel < 0.04,
                "step {t} axis {i}: var {} vs KF {} ({rel:.4})",
                p[2 + i],
                k.var[i]
            );
        }
    }
}

#[test]
fn a_wrong_measurement_noise_is_detected() {
    // Power: the same comparison fails when the filter uses Q doubled.
    let (pf, kf) = run(50_000, [0.5, 0.32]);
    let last = pf.len() - 1;
    let rel = (pf[last][2] - kf[last].var[0]).abs() / kf[last].var[0];
    assert!(rel > 0.04, "a doubled Q went unnoticed ({rel:.4})");
}
