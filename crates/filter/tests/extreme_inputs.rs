//! Accepted but extreme inputs (an adversarial probe found each): far-away or finely binned
//! particles in the clusters and KLD bins, a region too wide for its width to be a number,
//! weights and positions whose products over- or underflow in the estimate, a KLD bound that
//! overflows, and a recovery state that is not a log-average. Each must give the right answer
//! or an error naming what is wrong: never a panic, a NaN, an infinity or a wrong result.

mod common;

use common::{motion_model, sensor_model};
use mcl_filter::{
    ClusterWorkspace, CovarianceEstimator, FilterConfig, Initialization, KldConfig, ParticleFilter,
    RecoveryError, RecoveryEstimator, Region, clusters, estimate,
};
use mcl_geometry::Pose2;

const BIASED: CovarianceEstimator = CovarianceEstimator::Biased;
const UNBIASED: CovarianceEstimator = CovarianceEstimator::Unbiased;

/// The number of clusters of particles at `xs` (y = 0, θ = 0, equal weights) with `bins`.
fn cluster_count(xs: &[f64], bins: &KldConfig) -> usize {
    let n = xs.len();
    let mut ws = ClusterWorkspace::default();
    clusters(
        xs,
        &vec![0.0; n],
        &vec![0.0; n],
        &vec![1.0; n],
        bins,
        BIASED,
        &mut ws,
    )
    .expect("defined clusters")
    .len()
}

fn default_bins() -> KldConfig {
    KldConfig::new(0.01, 1, 10).expect("valid")
}

/// Catches the neighbour arithmetic wrapping around i64 (release) or panicking with "attempt to
/// add with overflow" (overflow checks on): the bins of x = ±1e19 saturated to i64::MAX and
/// i64::MIN, and MAX + 1 wrapped to MIN, so the two particles, 2e19 m apart, were one cluster.
#[test]
fn clusters_at_opposite_far_ends_stay_apart() {
    assert_eq!(cluster_count(&[1e19, -1e19], &default_bins()), 2);
}

/// Catches bin indices saturating at i64::MAX: x = 5e18 and 6e18 m (1e18 m apart) are 1e19 and
/// 1.2e19 bins of 0.5 m from the origin, and both fell into the edge bin, one cluster.
#[test]
fn clusters_beyond_the_i64_range_of_bins_stay_apart() {
    assert_eq!(cluster_count(&[5e18, 6e18], &default_bins()), 2);
    // The same with ordinary positions and tiny bins: 10 m and 20 m are 1e19 and 2e19 bins of
    // 1e-18 m.
    let tiny = default_bins()
        .with_bin_size(1e-18, 1e-18, 0.1)
        .expect("valid");
    assert_eq!(cluster_count(&[10.0, 20.0], &tiny), 2);
}

/// Guards the ordinary adjacency (it must not change): touching bins join, a gap splits, and
/// the bins on either side of x = 0 touch; near 2⁵³ bins, where the indices are still exact
/// integers, bins 2⁵³ − 1 and 2⁵³ touch.
#[test]
fn ordinary_adjacency_is_unchanged() {
    let bins = default_bins();
    assert_eq!(cluster_count(&[0.1, 0.6], &bins), 1);
    assert_eq!(cluster_count(&[0.1, 1.1], &bins), 2);
    assert_eq!(cluster_count(&[-0.1, 0.1], &bins), 1);
    assert_eq!(cluster_count(&[-0.0, 0.0, 0.4], &bins), 1);
    let edge = 2f64.powi(53);
    assert_eq!(cluster_count(&[(edge - 1.0) * 0.5, edge * 0.5], &bins), 1);
}

/// Catches the KLD count merging far-apart bins: with i64 indices every pose beyond 2⁶³ bins
/// (4.6e18 m with 0.5 m bins) had the same key, so KLD-sampling counted k = 1 there.
#[test]
fn kld_bins_beyond_the_i64_range_are_distinct() {
    let bins = default_bins();
    assert_ne!(bins.bin(5e18, 0.0, 0.0), bins.bin(6e18, 0.0, 0.0));
    assert_ne!(bins.bin(0.0, -5e18, 0.0), bins.bin(0.0, -6e18, 0.0));
    // Ordinary keys: equal within a bin, −0 and +0 alike.
    assert_eq!(bins.bin(0.1, 0.2, 0.0), bins.bin(0.4, 0.3, 0.01));
    assert_eq!(bins.bin(-0.0, -0.0, 0.0), bins.bin(0.0, 0.0, 0.0));
}

fn filter_with(
    poses: &[Pose2],
    kld: Option<KldConfig>,
) -> ParticleFilter<mcl_sampling::OdometryModel, mcl_likelihood::LandmarkModel> {
    let mut cfg = FilterConfig::new(poses.len(), 1);
    cfg.kld = kld;
    ParticleFilter::new(
        motion_model(),
        sensor_model(),
        cfg,
        Initialization::Particles(poses.to_vec()),
    )
    .expect("valid filter")
}

/// Catches the panic "attempt to add with overflow" inside `best_estimate()` (with overflow
/// checks; a silent wrap without them) for one particle at (1e30, 1e30), and inside
/// `clusters()` for a KLD filter with particles near 1e19 m.
#[test]
fn far_away_filters_cluster_without_overflow() {
    let far = Pose2::new(1e30, 1e30, 0.5).expect("finite");
    let mut f = filter_with(&[far], None);
    let (e, n) = f.best_estimate().expect("defined estimate");
    assert_eq!(n, 1);
    assert_eq!((e.mean.x(), e.mean.y()), (1e30, 1e30));
    assert!(close(e.mean.theta(), 0.5, 1e-15), "{e:?}");

    let kld = KldConfig::new(0.01, 1, 100).expect("valid");
    let poses: Vec<Pose2> = (0..10)
        .map(|i| Pose2::new(1e19 + f64::from(i) * 1e6, -1e19, 0.0).expect("finite"))
        .collect();
    let mut f = filter_with(&poses, Some(kld));
    let cl = f.clusters().expect("defined clusters");
    // 1e6 m apart, 2e6 bins: ten clusters of one particle each.
    assert_eq!(cl.len(), 10, "{cl:?}");
    assert!(
        cl.iter()
            .all(|c| c.particles == 1 && close(c.weight, 0.1, 1e-14)),
        "{cl:?}"
    );
}

/// Catches `Region::new` accepting bounds whose width `max − min` overflows: `sample()` then
/// gave x = +∞ for every particle of `Initialization::Uniform` and `Injection::Uniform`.
#[test]
fn a_region_too_wide_for_its_width_is_refused() {
    let e = Region::new(-1e308, 1e308, -1.0, 1.0).expect_err("width overflows");
    let msg = e.to_string();
    assert!(
        msg.contains("region x range [-1e308, 1e308]") && msg.contains("width"),
        "{msg}"
    );
    let e = Region::new(0.0, 1.0, -f64::MAX, f64::MAX).expect_err("width overflows");
    assert!(e.to_string().contains("region y range"), "{e}");
    // The widest region whose width is a number is still accepted, and samples finite poses.
    let r = Region::new(-f64::MAX / 2.0, f64::MAX / 2.0, -1.0, 1.0).expect("finite width");
    let mut rng = mcl_filter::stream_rng(1, 0, mcl_filter::Stage::Init, 0);
    for _ in 0..100 {
        assert!(r.sample(&mut rng).is_finite());
    }
}

/// |a − b| ≤ rel·max(|a|, |b|). The tolerances used: 1e-15 and 1e-14 for means and shares of
/// a few equal terms (one or two roundings, a few ulps: an atan2 of a mean of sines and
/// cosines, a sum of ten 0.1s), 1e-12 for the 5000-particle sums (blocks summed in order,
/// round-off up to about n·ε ≈ 1e-12).
fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * a.abs().max(b.abs())
}

/// Catches `w * w` overflowing in the ESS and covariance: weights [1e200, 1e200] gave ess = NaN
/// and a covariance of exactly 0; weights [1e-200, 1e-200] (`w * w` underflows to 0) gave
/// ess = NaN too. The estimate does not depend on the weights' scale.
#[test]
fn weights_whose_squares_leave_f64_give_the_right_ess_and_covariance() {
    for scale in [1e200, 1e-200, f64::MAX, 5e-324] {
        let w = [scale, scale];
        let b = estimate(&[0.0, 2.0], &[1.0, 1.0], &[0.0, 0.0], &w, BIASED).expect("defined");
        assert_eq!(b.ess, 2.0, "scale {scale}");
        assert_eq!(b.mean.x(), 1.0, "scale {scale}");
        assert_eq!(b.cov.col(0)[0], 1.0, "scale {scale}");
        let u = estimate(&[0.0, 2.0], &[1.0, 1.0], &[0.0, 0.0], &w, UNBIASED).expect("defined");
        assert_eq!(u.cov.col(0)[0], 2.0, "scale {scale}");
    }
}

/// Catches `w * x` overflowing: weight 1e300 at x = 1e10 gave a mean of +∞.
#[test]
fn a_huge_weight_gives_the_right_mean() {
    let e = estimate(
        &[1e10, 1e10],
        &[-3.0, -3.0],
        &[0.2, 0.2],
        &[1e300, 1e300],
        BIASED,
    )
    .expect("defined");
    assert_eq!((e.mean.x(), e.mean.y()), (1e10, -3.0));
    assert!(close(e.mean.theta(), 0.2, 1e-15), "{e:?}");
    assert_eq!(e.ess, 2.0);
    let e = estimate(&[1e10], &[0.0], &[0.0], &[1e300], UNBIASED).expect("defined");
    assert_eq!(e.mean.x(), 1e10);
}

/// Catches the weighted sum of positions overflowing although the mean is representable:
/// x = [1e308, 1e308] with weights [1, 1] gave a mean of +∞.
#[test]
fn huge_positions_give_the_right_mean() {
    let e = estimate(
        &[1e308, 1e308],
        &[-f64::MAX, -f64::MAX],
        &[0.0, 0.0],
        &[1.0, 1.0],
        BIASED,
    )
    .expect("defined");
    assert_eq!((e.mean.x(), e.mean.y()), (1e308, -f64::MAX));
    assert_eq!(e.cov.col(0)[0], 0.0);
    assert!(e.cov.to_cols_array().iter().all(|v| v.is_finite()), "{e:?}");
    // y at f64::MAX is rescaled; x keeps its spread: mean 1.5, variance 0.25·1.5² + 0.75·0.5².
    let e = estimate(
        &[0.0, 2.0],
        &[f64::MAX, f64::MAX],
        &[0.1, 0.3],
        &[1.0, 3.0],
        BIASED,
    )
    .expect("defined");
    assert_eq!((e.mean.x(), e.mean.y()), (1.5, f64::MAX));
    assert!(close(e.cov.col(0)[0], 0.75, 1e-15), "{e:?}");
    assert_eq!((e.cov.col(1)[1], e.cov.col(0)[1]), (0.0, 0.0));
    assert!(close(e.ess, 1.6, 1e-15), "{e:?}");
}

/// Catches a covariance beyond f64's range reported as +∞ (x = ±1e200 has a variance of
/// 1e400): it is an error naming the covariance, never an infinity.
#[test]
fn a_covariance_beyond_f64_is_an_error() {
    match estimate(&[1e200, -1e200], &[0.0; 2], &[0.0; 2], &[1.0; 2], BIASED) {
        Ok(e) => panic!("an estimate with an unrepresentable covariance: {e:?}"),
        Err(err) => assert!(err.to_string().contains("covariance"), "{err}"),
    }
}

/// Catches a NaN or infinite pose giving a NaN or infinite estimate: it is an error naming the
/// particle.
#[test]
fn a_non_finite_pose_is_an_error() {
    for (x, t) in [(f64::NAN, 0.0), (f64::INFINITY, 0.0), (0.0, f64::INFINITY)] {
        match estimate(&[0.0, x], &[0.0; 2], &[0.0, t], &[1.0; 2], BIASED) {
            Ok(e) => panic!("an estimate of a non-finite pose: {e:?}"),
            Err(err) => assert!(err.to_string().contains("particle 1"), "{err}"),
        }
    }
}

/// The rescaled path agrees with the ordinary one: the same particles with their weights
/// multiplied by 1e250 (outside the ordinary range) give the same estimate to 1e-12.
#[test]
fn rescaled_weights_agree_with_ordinary_ones() {
    let n = 5000;
    let x: Vec<f64> = (0..n)
        .map(|i| (f64::from(i) * 0.37).sin() * 3.0 + 7.0)
        .collect();
    let y: Vec<f64> = (0..n)
        .map(|i| (f64::from(i) * 0.11).cos() * 2.0 - 1.0)
        .collect();
    let t: Vec<f64> = (0..n).map(|i| (f64::from(i) * 0.05).sin() * 0.3).collect();
    let w: Vec<f64> = (0..n).map(|i| 1.0 + (f64::from(i) * 0.7).sin()).collect();
    let big: Vec<f64> = w.iter().map(|v| v * 1e250).collect();
    let a = estimate(&x, &y, &t, &w, UNBIASED).expect("defined");
    let b = estimate(&x, &y, &t, &big, UNBIASED).expect("defined");
    assert!(close(a.mean.x(), b.mean.x(), 1e-12));
    assert!(close(a.mean.y(), b.mean.y(), 1e-12));
    assert!(close(a.mean.theta(), b.mean.theta(), 1e-12));
    assert!(close(a.ess, b.ess, 1e-12));
    for (p, q) in a.cov.to_cols_array().iter().zip(b.cov.to_cols_array()) {
        assert!((p - q).abs() <= 1e-12 * a.cov.col(0)[0], "{a:?} vs {b:?}");
    }
}

/// Catches the clusters' weights going NaN or 0 when the total weight overflows: two clusters of
/// weight 1e308 each have weights 0.5 and 0.5.
#[test]
fn cluster_weights_survive_an_overflowing_total() {
    let mut ws = ClusterWorkspace::default();
    let cl = clusters(
        &[0.0, 10.0],
        &[0.0, 0.0],
        &[0.0, 0.0],
        &[1e308, 1e308],
        &default_bins(),
        BIASED,
        &mut ws,
    )
    .expect("defined clusters");
    assert_eq!(cl.len(), 2);
    for c in &cl {
        assert_eq!(c.weight, 0.5, "{cl:?}");
        assert_eq!(c.estimate.ess, 1.0, "{cl:?}");
    }
}

/// Catches an infinite Wilson–Hilferty count mapped to 0 and so clamped to the minimum: ε =
/// 1e-300 gave the maximum, but the accepted ε = 1e-310 and 1e-320 (m = +∞) gave the minimum,
/// and so did `with_raw_z(1e200)`.
#[test]
fn an_infinite_kld_bound_is_the_maximum() {
    for eps in [1e-300, 1e-310, 1e-320, 5e-324] {
        let k = KldConfig::new(eps, 100, 100_000).expect("valid");
        assert_eq!(k.bound(10), 100_000, "ε = {eps}");
        assert_eq!(k.chi_bound(10), Some(usize::MAX), "ε = {eps}");
    }
    let k = KldConfig::new(0.01, 100, 100_000)
        .and_then(|k| k.with_raw_z(1e200))
        .expect("valid");
    assert_eq!(k.bound(10), 100_000);
    // A hugely negative z (b < 0) still gives the minimum, and ordinary values are unchanged.
    let k = KldConfig::new(0.01, 100, 100_000)
        .and_then(|k| k.with_raw_z(-1e200))
        .expect("valid");
    assert_eq!(k.bound(10), 100);
    assert_eq!(
        KldConfig::new(0.01, 1, usize::MAX)
            .expect("valid")
            .bound(10),
        1085
    );
}

/// Catches `with_state` accepting a NaN log-average, after which `probability()` was NaN (and
/// a +∞ one, whose `ℓ_fast − ℓ_slow` is NaN too): an error naming the average and the value.
#[test]
fn a_nan_recovery_state_is_refused() {
    let r = RecoveryEstimator::new(0.001, 0.1).expect("valid");
    for (state, name) in [
        ((f64::NAN, 0.0), "l_slow = NaN"),
        ((0.0, f64::NAN), "l_fast = NaN"),
        ((f64::INFINITY, 0.0), "l_slow = inf"),
        ((0.0, f64::INFINITY), "l_fast = inf"),
    ] {
        let e = r
            .clone()
            .with_state(Some(state))
            .expect_err("not a log-average");
        assert!(
            matches!(e, RecoveryError::InvalidState { .. }) && e.to_string().contains(name),
            "{e}"
        );
    }
    // Any number, or −∞ (an average of 0), is a log-average; `None` is unset.
    for state in [
        (0.0, 0.0),
        (f64::NEG_INFINITY, 0.0),
        (-1e300, f64::NEG_INFINITY),
    ] {
        let p = r
            .clone()
            .with_state(Some(state))
            .expect("valid")
            .probability();
        assert!((0.0..=1.0).contains(&p), "{state:?}: {p}");
    }
    assert_eq!(r.clone().with_state(None).expect("unset").state(), None);
}
