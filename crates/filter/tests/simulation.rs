//! The filter in simulation: consistency while tracking, global localisation, kidnapping with
//! and without Augmented MCL, and KLD-sampling's adaptive particle count.

mod common;

use common::{arena, filter, normal_step, position_error, start_pose, world};
use mcl_filter::{AugmentedConfig, FilterConfig, Initialization, Injection, KldConfig};
use mcl_geometry::PoseGaussian;

fn tracking_init() -> Initialization {
    Initialization::Gaussian(
        PoseGaussian::from_variances(start_pose(), [0.1 * 0.1, 0.1 * 0.1, 0.05 * 0.05])
            .expect("valid prior"),
    )
}

#[test]
fn tracking_is_consistent() {
    // The true position lies inside the filter's 95 % position ellipse in ≥ 90 % of steps.
    // χ²₂ at 0.95 is 5.991. A filter whose covariance were too small by a factor 2 (σ off by √2)
    // would cover only P(χ²₂ < 3.0) = 78 % of steps, failing the bound.
    let steps = 150;
    let w = world(11, 10, steps, None);
    let mut f = filter(FilterConfig::new(2000, 7), tracking_init());
    let mut inside = 0;
    for t in 0..steps {
        normal_step(&mut f, &w, t, "tracking");
        let e = f.estimate().expect("defined estimate");
        let g = PoseGaussian {
            mean: e.mean,
            cov: e.cov,
        };
        // Position-only Mahalanobis distance: zero out the heading residual's influence by
        // using the xy block.
        let (a, b, c) = (e.cov.col(0)[0], e.cov.col(1)[0], e.cov.col(1)[1]);
        let d = w.truth[t].translation() - e.mean.translation();
        let det = a * c - b * b;
        let d2 = (c * d.x * d.x - 2.0 * b * d.x * d.y + a * d.y * d.y) / det;
        let _ = g;
        inside += usize::from(d2 <= 5.991);
    }
    let fraction = inside as f64 / steps as f64;
    eprintln!("consistency: inside the 95 % ellipse in {fraction:.3} of steps");
    assert!(
        fraction >= 0.9,
        "true position inside the 95 % ellipse in {fraction:.3} of steps"
    );
}

#[test]
fn global_localisation_converges() {
    // Uniform start over the 20 m × 20 m arena, 10 landmarks: < 0.3 m within 30 steps.
    let steps = 30;
    let w = world(12, 10, steps, None);
    let mut f = filter(
        FilterConfig::new(20_000, 8),
        Initialization::Uniform(arena()),
    );
    let mut first_good = None;
    for t in 0..steps {
        f.step(&w.controls[t], &w.frames[t], &w.map)
            .expect("valid frame");
        let (e, _) = f.best_estimate().expect("defined estimate");
        if position_error(&e.mean, &w.truth[t]) < 0.3 && first_good.is_none() {
            first_good = Some(t);
        }
    }
    let (e, clusters) = f.best_estimate().expect("defined estimate");
    let err = position_error(&e.mean, &w.truth[steps - 1]);
    eprintln!("global: first < 0.3 m at step {first_good:?}, final error {err:.3} m");
    assert!(
        first_good.is_some(),
        "never within 0.3 m; final error {err:.3} m, {clusters} clusters"
    );
    assert!(err < 0.3, "final error {err:.3} m");
}

fn kidnap_errors(augmented: bool) -> Vec<f64> {
    let (kidnap, steps) = (30, 80);
    let w = world(13, 10, steps, Some(kidnap));
    let mut config = FilterConfig::new(1000, 9);
    if augmented {
        config.augmented = Some(AugmentedConfig::new(Injection::SensorResetting {
            fallback: arena(),
        }));
    }
    let mut f = filter(config, tracking_init());
    let mut errors = Vec::new();
    for t in 0..steps {
        f.step(&w.controls[t], &w.frames[t], &w.map)
            .expect("valid frame");
        let (e, _) = f.best_estimate().expect("defined estimate");
        errors.push(position_error(&e.mean, &w.truth[t]));
    }
    assert!(
        errors[kidnap - 1] < 0.3,
        "not tracking before the kidnapping: {:.3}",
        errors[kidnap - 1]
    );
    assert!(
        errors[kidnap] > 2.0,
        "the kidnapping did not move the robot away from the belief"
    );
    errors[kidnap..].to_vec()
}

#[test]
fn augmented_mcl_recovers_from_kidnapping_plain_mcl_does_not() {
    let plain = kidnap_errors(false);
    let augmented = kidnap_errors(true);
    // Plain MCL: the belief never comes back within 50 steps.
    assert!(
        plain.iter().take(50).all(|&e| e > 1.0),
        "plain MCL recovered: {plain:?}"
    );
    // Augmented MCL: back within 0.5 m inside 50 steps, and still there at the end.
    let back = augmented.iter().take(50).position(|&e| e < 0.5);
    eprintln!(
        "kidnap: augmented back after {back:?} steps; plain min error {:.2} m",
        plain.iter().take(50).cloned().fold(f64::INFINITY, f64::min)
    );
    assert!(
        back.is_some(),
        "augmented MCL did not recover: {augmented:?}"
    );
    assert!(
        *augmented.last().expect("steps") < 0.5,
        "augmented MCL lost it again: {augmented:?}"
    );
}

#[test]
fn kld_uses_fewer_particles_when_peaked() {
    let steps = 40;
    let w = world(14, 10, steps, None);
    let kld = KldConfig::new(0.05, 100, 40_000).expect("valid KLD config");
    let mut config = FilterConfig::new(20_000, 10);
    config.kld = Some(kld);
    let mut f = filter(config, Initialization::Uniform(arena()));
    let mut counts = Vec::new();
    for t in 0..steps {
        let r = f
            .step(&w.controls[t], &w.frames[t], &w.map)
            .expect("valid frame");
        counts.push(r.particles);
    }
    let (e, _) = f.best_estimate().expect("defined estimate");
    assert!(
        position_error(&e.mean, &w.truth[steps - 1]) < 0.3,
        "KLD filter did not localise"
    );
    eprintln!("kld counts: {counts:?}");
    let spread = counts[0];
    let peaked = counts[steps - 1];
    assert!(
        spread > 5 * peaked,
        "particles: spread {spread}, peaked {peaked} ({counts:?})"
    );
    assert!(peaked >= 100 && spread <= 40_000);
}
