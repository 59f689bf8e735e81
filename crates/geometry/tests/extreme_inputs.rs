//! Extreme but type-valid inputs to the geometry helpers (the third adversarial pass).

use mcl_geometry::{DMat3, DVec3, FromMatrixError, Pose2, weighted_circular_mean};

/// Catches: `weighted_circular_mean` with weights whose sum overflows (two weights of 1e308)
/// returned `Ok` with a NaN mean (`inf / inf`, and `NaN.min(1.0)` hid it in the resultant
/// length as 1), and with subnormal weights it returned a wrong mean (0.4636 for the equal-weight
/// mean of 0 and 1 rad, not 0.5) because the products `w·cos θ` lost their digits. Ordinary
/// weights must give the same bits as before.
#[test]
fn circular_mean_takes_weights_across_the_whole_f64_range() {
    let exact = weighted_circular_mean(&[0.0, 1.0], &[1.0, 1.0]).unwrap();
    assert_eq!(exact.mean, 0.5);
    for w in [1e308, f64::MAX, 5e-324, 1e-310, 1e-300] {
        let m = weighted_circular_mean(&[0.0, 1.0], &[w, w]).unwrap();
        // 1e-15: an atan2 and a hypot of sums of two terms, a few ulps of 0.5 and of R.
        assert!(
            (m.mean - 0.5).abs() < 1e-15,
            "weights {w:e}: mean {}",
            m.mean
        );
        assert!(
            (m.resultant_length - exact.resultant_length).abs() < 1e-15,
            "weights {w:e}: R {}",
            m.resultant_length
        );
    }
    // Unequal huge weights keep their ratio: 3:1 as with 3 and 1.
    let want = weighted_circular_mean(&[0.0, 1.0], &[3.0, 1.0]).unwrap();
    let got = weighted_circular_mean(&[0.0, 1.0], &[1.5e308, 0.5e308]).unwrap();
    assert_eq!(got.mean.to_bits(), want.mean.to_bits());
    // Ordinary weights: the same bits as the formula computed directly.
    let (a, w) = ([0.3, -2.0, 3.1], [0.2, 0.7, 0.1]);
    let m = weighted_circular_mean(&a, &w).unwrap();
    let (mut c, mut s, mut t) = (0.0, 0.0, 0.0);
    for i in 0..3 {
        let (sa, ca) = f64::sin_cos(a[i]);
        c += w[i] * ca;
        s += w[i] * sa;
        t += w[i];
    }
    assert_eq!(m.mean.to_bits(), (s / t).atan2(c / t).to_bits());
}

/// Catches: `Pose2::from_matrix_with_tolerance` with a NaN tolerance accepted any matrix (every
/// `deviation > NaN` is false), so a scaling matrix became a pose; a negative tolerance rejected
/// even the identity, blaming its bottom row `[0, 0, 1]`.
#[test]
fn from_matrix_rejects_a_tolerance_that_is_not_one() {
    let scaling = DMat3::from_cols(
        DVec3::new(2.0, 0.0, 0.0),
        DVec3::new(0.0, 2.0, 0.0),
        DVec3::new(1.0, 1.0, 1.0),
    );
    let identity = Pose2::identity().to_matrix();
    for t in [f64::NAN, -1.0, f64::INFINITY, f64::NEG_INFINITY] {
        for m in [&scaling, &identity] {
            let e = Pose2::from_matrix_with_tolerance(m, t).unwrap_err();
            assert!(
                matches!(e, FromMatrixError::InvalidTolerance { tolerance } if tolerance.to_bits() == t.to_bits()),
                "{t}: {e:?}"
            );
            assert!(e.to_string().contains("tolerance"), "{e}");
        }
    }
    assert!(Pose2::from_matrix_with_tolerance(&identity, 0.0).is_ok());
    assert!(matches!(
        Pose2::from_matrix_with_tolerance(&scaling, 1e-9),
        Err(FromMatrixError::NotOrthonormal { .. })
    ));
}

/// Catches: `PoseGaussian::new` accepted a covariance that is not positive semi-definite
/// (subnormal variances with an off-diagonal entry of 1e150), because its Cholesky
/// factorisation overflowed to `inf · 0 = NaN` and `NaN <= 0` let the NaN pivot through; the
/// Mahalanobis distance was then `Ok(NaN)`.
#[test]
fn a_nan_cholesky_pivot_is_not_positive_definite() {
    use mcl_geometry::{GaussianError, PoseGaussian};
    let cov = DMat3::from_cols(
        DVec3::new(5e-324, 0.0, 1e150),
        DVec3::new(0.0, 5e-324, 0.0),
        DVec3::new(1e150, 0.0, 5e-324),
    );
    assert_eq!(
        PoseGaussian::new(Pose2::identity(), cov),
        Err(GaussianError::NotPositiveSemiDefinite)
    );
    // Built directly (the fields are public), the distance is an error, not NaN.
    let g = PoseGaussian {
        mean: Pose2::identity(),
        cov,
    };
    assert_eq!(
        g.mahalanobis(&Pose2::new(1.0, 0.0, 0.0).unwrap()),
        Err(GaussianError::Singular)
    );
    // Subnormal variances alone are a valid (if extreme) Gaussian.
    let tiny = DMat3::from_diagonal(DVec3::splat(5e-324));
    PoseGaussian::new(Pose2::identity(), tiny).unwrap();
}

/// Catches: `wrap_angle` (and so `Pose2::new`) returned values outside its documented range
/// (−π, π] for huge finite angles (1e18 rad gave 121.7), where the rounding of its floor form
/// exceeds the one ±2π fix-up; from 2⁵⁴ up it now reduces exactly, through sin and cos.
/// Below 2⁵⁴ the bits are those of the floor form.
#[test]
fn wrap_angle_stays_in_range_for_every_finite_angle() {
    use mcl_geometry::{angle_diff, wrap_angle};
    use std::f64::consts::{PI, TAU};
    let mut a = 2f64.powi(54);
    while a.is_finite() {
        for v in [a, -a, a * 1.37, -a * 1.37, f64::MAX, -f64::MAX] {
            let w = wrap_angle(v);
            assert!(w > -PI && w <= PI, "wrap_angle({v:e}) = {w}");
            // The true remainder, as libm's exactly reduced sin and cos give it.
            let want = v.sin().atan2(v.cos());
            // 1e-15: both sides are a remainder in (−π, π] rounded once or twice (a few ulps of
            // π = 4.4e-16 each); a wrong reduction is off by up to π.
            assert!(angle_diff(w, want).abs() < 1e-15, "{v:e}: {w} vs {want}");
            let p = Pose2::new(0.0, 0.0, v).unwrap();
            assert!(p.theta() > -PI && p.theta() <= PI, "{v:e}: {p}");
        }
        a *= 3.7;
    }
    assert_eq!(wrap_angle(1e18), 1e18f64.sin().atan2(1e18f64.cos()));
    // Below the switch: the floor form, bit for bit.
    for v in [2f64.powi(54) * (1.0 - f64::EPSILON), 1e16, 1e6, -7.5, 4.0] {
        let floor_form = {
            let mut r = v - TAU * ((v + PI) / TAU).floor();
            if r <= -PI {
                r += TAU;
            }
            if r > PI {
                r -= TAU;
            }
            r
        };
        assert_eq!(wrap_angle(v).to_bits(), floor_form.to_bits(), "{v:e}");
    }
    assert!(wrap_angle(f64::INFINITY).is_nan() && wrap_angle(f64::NAN).is_nan());
}
