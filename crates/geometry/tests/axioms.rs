//! SE(2) axioms over example poses and over random poses (proptest).
//!
//! The example set covers θ = ±π approached from both sides of the wrap, θ = 1e-9, and
//! translations up to 1e6 m. Tolerances scale with the size of the translations involved: every
//! operation here is a handful of f64 multiply-adds, each exact to 0.5 ulp, so an error of
//! `1e-14 · (1 + Σ|t|)` in position (about 50 ulp of the largest coordinate) and 1e-14 rad in heading
//! leaves ample room for round-off while a wrong formula (a sign, a missing rotation, a
//! transposed matrix) errs by O(1).

use glam::{DMat3, DVec2, DVec3};
use mcl_geometry::{Pose2, angle_diff, wrap_angle};
use proptest::prelude::*;
use std::f64::consts::PI;

const ANGLE_TOL: f64 = 1e-14;

fn pose(x: f64, y: f64, theta: f64) -> Pose2 {
    Pose2::new(x, y, theta).expect("finite example pose")
}

fn examples() -> Vec<Pose2> {
    let eps = 1e-12;
    vec![
        Pose2::identity(),
        pose(1.0, 2.0, 0.3),
        pose(-3.5, 0.25, -2.0),
        pose(0.0, 0.0, PI),
        pose(0.0, 0.0, -PI),
        pose(1.0, -1.0, PI - eps),
        pose(-1.0, 1.0, -PI + eps),
        pose(2.0, 3.0, PI - 1e-16),
        pose(0.5, 0.5, 1e-9),
        pose(0.5, -0.5, -1e-9),
        pose(1e6, -2e6, 0.7),
        pose(-1e6, 1e5, PI - eps),
        pose(3.0, 4.0, std::f64::consts::FRAC_PI_2),
    ]
}

fn scale(poses: &[&Pose2]) -> f64 {
    1.0 + poses.iter().map(|p| p.x().abs() + p.y().abs()).sum::<f64>()
}

fn assert_pose_eq(a: &Pose2, b: &Pose2, pos_tol: f64, what: &str) {
    assert!(
        (a.x() - b.x()).abs() <= pos_tol
            && (a.y() - b.y()).abs() <= pos_tol
            && angle_diff(a.theta(), b.theta()).abs() <= ANGLE_TOL,
        "{what}: {a} vs {b} (position tolerance {pos_tol:e})"
    );
}

fn homogeneous(p: DVec2) -> DVec3 {
    DVec3::new(p.x, p.y, 1.0)
}

fn check_all(a: &Pose2, b: &Pose2, c: &Pose2) {
    let tol = 1e-14 * scale(&[a, b, c]);
    // Associativity.
    assert_pose_eq(
        &a.compose(b).compose(c),
        &a.compose(&b.compose(c)),
        tol,
        "associativity",
    );
    // Identity and inverse.
    assert_pose_eq(&a.compose(&Pose2::identity()), a, tol, "right identity");
    assert_pose_eq(&Pose2::identity().compose(a), a, tol, "left identity");
    assert_pose_eq(&a.compose(&a.inverse()), &Pose2::identity(), tol, "a ∘ a⁻¹");
    assert_pose_eq(&a.inverse().compose(a), &Pose2::identity(), tol, "a⁻¹ ∘ a");
    assert_pose_eq(&a.inverse().inverse(), a, tol, "(a⁻¹)⁻¹");
    // Inverse of a product.
    assert_pose_eq(
        &a.compose(b).inverse(),
        &b.inverse().compose(&a.inverse()),
        tol,
        "(ab)⁻¹",
    );
    // between = a⁻¹ ∘ b, and a ∘ between(a, b) = b.
    assert_pose_eq(&a.between(b), &a.inverse().compose(b), tol, "between");
    assert_pose_eq(&a.compose(&a.between(b)), b, tol, "a ∘ a.between(b)");
    // Matrix round trip and agreement with glam's products.
    let back = Pose2::from_matrix(&a.to_matrix()).expect("a pose's matrix is rigid");
    assert_pose_eq(&back, a, tol, "from_matrix(to_matrix)");
    let m_ab = a.to_matrix() * b.to_matrix();
    let ab = a.compose(b);
    let from_glam = Pose2::from_matrix(&m_ab).expect("product of rigid transforms is rigid");
    assert_pose_eq(
        &from_glam,
        &ab,
        tol,
        "to_matrix(a)·to_matrix(b) = to_matrix(a∘b)",
    );
    assert_pose_eq(
        &Pose2::from_matrix(&a.to_matrix().inverse()).expect("inverse is rigid"),
        &a.inverse(),
        tol,
        "to_matrix(a)⁻¹ = to_matrix(a⁻¹)",
    );
    // The seed's chain: ᵍp = ᵍT_a · ᵃT_b · ᵇp, with a = g_from_a and b = a_from_b.
    let p_in_b = DVec2::new(0.7, -1.3);
    let chain = a.to_matrix() * b.to_matrix() * homogeneous(p_in_b);
    let algebra = a.transform_point(b.transform_point(p_in_b));
    assert!(
        (chain.truncate() - algebra).abs().max_element() <= tol,
        "chain {chain} vs {algebra}"
    );
    assert!(
        (ab.transform_point(p_in_b) - algebra).abs().max_element() <= tol,
        "composed chain"
    );
    assert!(
        (ab * p_in_b - algebra).abs().max_element() <= tol,
        "Mul<DVec2>"
    );
    // Point round trip and the affine form.
    let q = a.inverse_transform_point(a.transform_point(p_in_b));
    assert!(
        (q - p_in_b).abs().max_element() <= tol,
        "point round trip {q}"
    );
    let affine = a.to_affine().transform_point2(p_in_b);
    assert!(
        (affine - a.transform_point(p_in_b)).abs().max_element() <= tol,
        "to_affine"
    );
    assert!(
        (a.inverse_transform_point(p_in_b) - a.inverse().transform_point(p_in_b))
            .abs()
            .max_element()
            <= tol,
        "inverse_transform_point"
    );
    // Headings stay in (−π, π].
    for p in [a.compose(b), a.inverse(), a.between(b)] {
        assert!(
            p.theta() > -PI && p.theta() <= PI,
            "heading {} out of range",
            p.theta()
        );
    }
}

#[test]
fn axioms_on_examples() {
    let ex = examples();
    for a in &ex {
        for b in &ex {
            for c in &ex {
                check_all(a, b, c);
            }
        }
    }
}

#[test]
fn wrapping_at_exactly_pi() {
    // π/2 + π/2 is exactly π in f64, and −π/2 − π/2 exactly −π, which must wrap to +π.
    let half = std::f64::consts::FRAC_PI_2;
    assert_eq!(
        pose(0.0, 0.0, half).compose(&pose(0.0, 0.0, half)).theta(),
        PI
    );
    assert_eq!(
        pose(0.0, 0.0, -half)
            .compose(&pose(0.0, 0.0, -half))
            .theta(),
        PI
    );
    assert_eq!(pose(0.0, 0.0, PI).inverse().theta(), PI);
    assert_eq!(pose(0.0, 0.0, -PI).theta(), PI);
    assert_eq!(wrap_angle(-PI), PI);
    // Both sides of the seam: π − ε stays, −π + ε stays, π + ε wraps to −π + ε.
    let eps = 1e-12;
    assert_eq!(pose(0.0, 0.0, PI - eps).theta(), PI - eps);
    assert_eq!(pose(0.0, 0.0, -PI + eps).theta(), -PI + eps);
    // 1e-15: the wrap subtracts 2π, one rounding at magnitude π.
    assert!((pose(0.0, 0.0, PI + eps).theta() - (-PI + eps)).abs() < 1e-15);
    // Composing across the seam: (π − ε) + 2ε lands just above −π.
    let c = pose(0.0, 0.0, PI - eps).compose(&pose(0.0, 0.0, 2.0 * eps));
    assert!(
        c.theta() < 0.0 && (c.theta() - (-PI + eps)).abs() < 1e-15,
        "{c}"
    );
    // Tiny angles survive composition with no loss.
    let t = pose(0.0, 0.0, 1e-9).compose(&pose(0.0, 0.0, 1e-9));
    assert_eq!(t.theta(), 2e-9);
}

#[test]
fn between_is_the_odometry_increment() {
    // A robot at (1, 1, π/2) drives 1 m forward and turns 0.1 rad left.
    let world_from_prev = pose(1.0, 1.0, std::f64::consts::FRAC_PI_2);
    let world_from_now = pose(1.0, 2.0, std::f64::consts::FRAC_PI_2 + 0.1);
    let prev_from_now = world_from_prev.between(&world_from_now);
    // 1e-15: cos(π/2) ≈ 6e-17 rounding in the rotation.
    assert!(
        prev_from_now.abs_diff_eq(&pose(1.0, 0.0, 0.1), 1e-15),
        "{prev_from_now}"
    );
}

#[test]
fn abs_diff_eq_treats_pi_and_minus_pi_alike() {
    let a = Pose2::new_unchecked(0.0, 0.0, PI);
    let b = Pose2::new_unchecked(0.0, 0.0, -PI + 1e-15);
    assert!(a.abs_diff_eq(&b, 1e-14));
    assert!(!a.abs_diff_eq(&pose(0.0, 0.0, 0.0), 1.0));
}

#[test]
fn matrix_layout_is_eq_28() {
    let m = pose(2.0, 3.0, 0.5).to_matrix();
    let (s, c) = 0.5f64.sin_cos();
    let expected = DMat3::from_cols_array_2d(&[[c, s, 0.0], [-s, c, 0.0], [2.0, 3.0, 1.0]]);
    assert_eq!(m, expected);
    // Row 0 is [cos θ, −sin θ, t_x] as printed in the course notes.
    assert_eq!(m.row(0), DVec3::new(c, -s, 2.0));
}

fn arb_pose() -> impl Strategy<Value = Pose2> {
    (-1e3..1e3f64, -1e3..1e3f64, -10.0..10.0f64).prop_map(|(x, y, t)| pose(x, y, t))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn axioms_on_random_poses(a in arb_pose(), b in arb_pose(), c in arb_pose()) {
        check_all(&a, &b, &c);
    }

    #[test]
    fn angle_diff_range_and_congruence(a in -1e3..1e3f64, b in -1e3..1e3f64) {
        let d = angle_diff(a, b);
        prop_assert!(d > -PI && d <= PI);
        // (d − (a − b)) / 2π is an integer up to rounding: 1e-12·max(1, |a|, |b|) (spec §10.7).
        let k = (d - (a - b)) / (2.0 * PI);
        prop_assert!((k - k.round()).abs() <= 1e-12 * a.abs().max(b.abs()).max(1.0));
    }

    #[test]
    fn wrap_is_idempotent(a in -1e6..1e6f64) {
        let w = wrap_angle(a);
        prop_assert!(w > -PI && w <= PI);
        prop_assert_eq!(wrap_angle(w), w);
    }
}
