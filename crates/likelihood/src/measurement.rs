//! Range-bearing(-signature) features, detections, the measurement function h (course notes
//! eq. 30) and its Jacobian H.

use crate::map::LandmarkId;
use mcl_geometry::{DMat3, DVec2, DVec3, Pose2, angle_diff};

/// One feature `f = (r, φ, s)`: range (metres, ≥ 0 for a real detection), bearing (radians,
/// counter-clockwise from the sensor's +x axis) and an optional signature (unitless).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RangeBearing {
    /// Range r, metres.
    pub range: f64,
    /// Bearing φ, radians, relative to the sensor heading.
    pub bearing: f64,
    /// Signature s, if the sensor reports one.
    pub signature: Option<f64>,
}

impl RangeBearing {
    /// A feature without a signature.
    pub fn new(range: f64, bearing: f64) -> Self {
        Self {
            range,
            bearing,
            signature: None,
        }
    }

    /// The same feature with a signature.
    pub fn with_signature(mut self, signature: f64) -> Self {
        self.signature = Some(signature);
        self
    }
}

/// What the range component of a measurement measures ([`crate::LandmarkModel::with_range_measure`]).
///
/// The range noise σ_r of the model is the noise of that quantity: metres of distance for
/// [`RangeMeasure::Distance`], metres of depth for [`RangeMeasure::Depth`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[non_exhaustive]
pub enum RangeMeasure {
    /// The Euclidean distance from the sensor to the landmark, `r̂ = |m − t|` (the book's model
    /// and the default).
    #[default]
    Distance,
    /// The depth along the sensor's optical axis, `d̂ = r̂ cos φ̂ = (m − t) · (cos θ, sin θ)` for
    /// the sensor pose `(t, θ)` (a camera that ranges by a landmark's apparent size). Negative
    /// for a landmark behind the sensor.
    Depth,
}

/// The part of the single-precision bearing error bound that does not scale with the angles
/// ([`crate::LandmarkModel::with_precision`]), in radians: `mcl_math::atan2_f32`'s absolute
/// error (measured at most 2.14e-7 rad over 2.7e7 inputs, see its docs; 2.4e-7 taken here)
/// plus the effect of rounding `Δx`, `Δy` to `f32` (each a relative 2⁻²⁴, which moves the
/// angle by at most 2⁻²⁴ ≈ 6e-8 rad).
pub const SINGLE_BEARING_ERROR: f64 = 3.0e-7;

/// One detection of a frame: a feature and, for known correspondence, the landmark it is of.
///
/// `id: Some(j)` is the main mode (known correspondence: the sensor identifies the landmark,
/// as MRCLAM's barcodes do). `id: None` asks the model to associate the feature itself by
/// maximum likelihood with a Mahalanobis gate (see [`crate::LandmarkModel`]). A frame may mix
/// both.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Detection {
    /// The landmark this feature is of, if known.
    pub id: Option<LandmarkId>,
    /// The measured feature.
    pub measurement: RangeBearing,
}

impl Detection {
    /// A detection of a known landmark.
    pub fn known(id: impl Into<LandmarkId>, measurement: RangeBearing) -> Self {
        Self {
            id: Some(id.into()),
            measurement,
        }
    }

    /// A detection whose landmark is unknown (to be associated by the model).
    pub fn unknown(measurement: RangeBearing) -> Self {
        Self {
            id: None,
            measurement,
        }
    }
}

/// The noise-free measurement h of a landmark seen from a sensor pose (course notes eq. 30,
/// `probrob.md` §7.1): `r̂ = |m − t|`, `φ̂ = angle_diff(atan2(m_y − y, m_x − x), θ)`, wrapped to
/// (−π, π]. The signature is not part of the geometry; callers copy the landmark's.
///
/// At r̂ = 0 the bearing is undefined; this returns φ̂ = `angle_diff(0, θ)` (atan2(0, 0) = 0)
/// and the likelihood skips the bearing term there. Where `|m − t|²` overflows (beyond
/// ≈ 1.3e154 m) both are computed from the halved difference; r̂ is ∞ only beyond `f64::MAX`.
///
/// # Example
/// ```
/// use mcl_likelihood::predict;
/// use mcl_geometry::{DVec2, Pose2, PoseError};
/// let world_from_sensor = Pose2::new(1.0, 1.0, std::f64::consts::FRAC_PI_2)?;
/// let (r, phi) = predict(&world_from_sensor, DVec2::new(1.0, 3.0));
/// assert!((r - 2.0).abs() < 1e-12 && phi.abs() < 1e-12); // straight ahead
/// # Ok::<(), PoseError>(())
/// ```
#[inline]
pub fn predict(world_from_sensor: &Pose2, landmark_in_world: DVec2) -> (f64, f64) {
    let (dx, dy, r, _) = delta(
        landmark_in_world,
        world_from_sensor.x(),
        world_from_sensor.y(),
    );
    (r, angle_diff(dy.atan2(dx), world_from_sensor.theta()))
}

/// The difference `(Δx, Δy)` from the sensor at `(sx, sy)` to `landmark_in_world`, the distance
/// `r̂ = |Δ|` and a scale: `(Δx, Δy, √(Δx² + Δy²), 1)`, or where the squares (or a difference)
/// overflow, for |Δ| beyond ≈ 1.3e154 m, the halved differences `Δ/2` (exact), `r̂ = 2·hypot(Δ/2)`
/// and the scale 2 (r̂ is ∞ only beyond f64::MAX). `scale·(Δx, Δy)` is the difference; its
/// direction is that of `(Δx, Δy)`. The first form's bits are those of every ordinary input.
#[inline]
pub(crate) fn delta(landmark_in_world: DVec2, sx: f64, sy: f64) -> (f64, f64, f64, f64) {
    let (lx, ly) = (landmark_in_world.x, landmark_in_world.y);
    let (dx, dy) = (lx - sx, ly - sy);
    let r2 = dx * dx + dy * dy;
    if r2 == f64::INFINITY {
        let (hx, hy) = (lx * 0.5 - sx * 0.5, ly * 0.5 - sy * 0.5);
        (hx, hy, 2.0 * hx.hypot(hy), 2.0)
    } else {
        (dx, dy, r2.sqrt(), 1.0)
    }
}

/// The Jacobian H = ∂h/∂(x, y, θ) of `(r̂, φ̂, ŝ)` with respect to the **robot** pose, where the
/// sensor sits at `robot_from_sensor` on the robot (`probrob.md` §8.1, Table 7.2).
///
/// # Formula
/// With `d = m − t_sensor`, `q = |d|²`, and the sensor at the robot origin
/// (`robot_from_sensor` = identity):
/// ```text
/// H = [[−d_x/√q, −d_y/√q,  0],
///      [ d_y/q,  −d_x/q,  −1],
///      [ 0,       0,       0]]      (third row: the signature does not depend on the pose)
/// ```
/// With a mounting offset `(a, b, α)`, `t_sensor = t + R(θ)(a, b)`, so the θ column gains
/// `H[:, 0..2] · ∂t_sensor/∂θ = H[:, 0..2] · (−a sin θ − b cos θ, a cos θ − b sin θ)`.
/// Entry (row, col) is `h.col(col)[row]` (glam is column-major).
///
/// Returns `None` when the landmark coincides with the sensor (d = 0), where h is not
/// differentiable, or when an entry is not a finite number (|d| below ≈ 5.6e-309 m, where
/// 1/|d| overflows, or a non-finite `d`). Where `q` itself under- or overflows (|d| below
/// ≈ 1.5e-154 m or beyond ≈ 1.3e154 m) `d` is scaled by a power of two first.
pub fn measurement_jacobian(
    world_from_robot: &Pose2,
    robot_from_sensor: &Pose2,
    landmark_in_world: DVec2,
) -> Option<DMat3> {
    let world_from_sensor = world_from_robot.compose(robot_from_sensor);
    let d = landmark_in_world - world_from_sensor.translation();
    let q = d.length_squared();
    let (s, c) = world_from_robot.theta().sin_cos();
    let (a, b) = (robot_from_sensor.x(), robot_from_sensor.y());
    // ∂t_sensor/∂θ.
    let dt = DVec2::new(-a * s - b * c, a * c - b * s);
    let (dr, dphi) = if q.is_normal() {
        let sq = q.sqrt();
        (
            DVec2::new(-d.x / sq, -d.y / sq),
            DVec2::new(d.y / q, -d.x / q),
        )
    } else {
        // q under- or overflowed (a subnormal q also lost digits: 5 % off at |d| = 3e-162).
        // With d = 2ᵏ·u, |u| ≈ 1: ∂r̂ = −u/|u| and ∂φ̂ = (u_y, −u_x)/(|u|²·2ᵏ).
        let m = d.abs().max_element();
        if m == 0.0 || !m.is_finite() {
            return None;
        }
        let (p1, p2) = mcl_geometry::unit_scale(m);
        let u = d * p1 * p2;
        let (uq, usq) = (u.length_squared(), u.length());
        (
            DVec2::new(-u.x / usq, -u.y / usq),
            DVec2::new(u.y / uq, -u.x / uq) * p1 * p2,
        )
    };
    let h = DMat3::from_cols(
        DVec3::new(dr.x, dphi.x, 0.0),
        DVec3::new(dr.y, dphi.y, 0.0),
        DVec3::new(dr.dot(dt), dphi.dot(dt) - 1.0, 0.0),
    );
    h.is_finite().then_some(h)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol
    }

    /// Hand-computed h: each case states the geometry.
    #[test]
    fn predict_hand_computed() {
        // 1e-12: a handful of f64 operations on O(1) numbers.
        let tol = 1e-12;
        // Landmark at (4, 3) from the origin facing +x: r = 5, φ = atan2(3, 4) = 0.6435011087932844.
        let (r, phi) = predict(&Pose2::IDENTITY, DVec2::new(4.0, 3.0));
        assert!(close(r, 5.0, tol) && close(phi, 0.643_501_108_793_284_4, tol));
        // Same, robot facing +y: φ = 0.6435 − π/2 = −0.9272952180016122.
        let p = Pose2::new(0.0, 0.0, FRAC_PI_2).unwrap();
        let (_, phi) = predict(&p, DVec2::new(4.0, 3.0));
        assert!(close(phi, -0.927_295_218_001_612_2, tol));
        // Robot at (1, 1) facing π/4, landmark at (2, 2): dead ahead, r = √2.
        let p = Pose2::new(1.0, 1.0, FRAC_PI_4).unwrap();
        let (r, phi) = predict(&p, DVec2::new(2.0, 2.0));
        assert!(close(r, 2f64.sqrt(), tol) && close(phi, 0.0, tol));
        // Landmark behind a robot facing +x, slightly to the left: atan2(0.01, −1) = π − 0.0099997
        // → φ̂ = 3.131592986903128 (no wrap needed).
        let (_, phi) = predict(&Pose2::IDENTITY, DVec2::new(-1.0, 0.01));
        assert!(close(phi, PI - 0.009_999_666_686_665_238, tol), "{phi}");
        // Across ±π: robot facing −3 rad, landmark direction +3 rad: 3 − (−3) = 6 wraps to
        // 6 − 2π = −0.28318530717958623.
        let p = Pose2::new(0.0, 0.0, -3.0).unwrap();
        let lm = DVec2::new(3f64.cos(), 3f64.sin()) * 2.0;
        let (r, phi) = predict(&p, lm);
        assert!(
            close(r, 2.0, tol) && close(phi, 6.0 - 2.0 * PI, tol),
            "{phi}"
        );
        // Robot facing +3.13, landmark at world direction −3.13: φ̂ = −6.26 + 2π = 0.02318530717958623.
        let p = Pose2::new(0.0, 0.0, 3.13).unwrap();
        let (_, phi) = predict(&p, DVec2::new((-3.13f64).cos(), (-3.13f64).sin()));
        assert!(close(phi, 2.0 * PI - 6.26, tol), "{phi}");
        // Landmark exactly behind a robot facing +x: φ̂ = π (the wrapped range is (−π, π]).
        let (_, phi) = predict(&Pose2::IDENTITY, DVec2::new(-2.0, 0.0));
        assert_eq!(phi, PI);
    }

    fn fd_jacobian(pose: &Pose2, mount: &Pose2, lm: DVec2) -> [[f64; 3]; 2] {
        // Central differences, step 1e-6: truncation O(h²·|h'''|) ≈ 1e-12, round-off ≈ 1e-10.
        let h = 1e-6;
        let mut out = [[0.0; 3]; 2];
        for k in 0..3 {
            let mut plus = pose.to_vec3();
            let mut minus = pose.to_vec3();
            plus[k] += h;
            minus[k] -= h;
            let fp = predict(
                &Pose2::new_unchecked(plus.x, plus.y, plus.z).compose(mount),
                lm,
            );
            let fm = predict(
                &Pose2::new_unchecked(minus.x, minus.y, minus.z).compose(mount),
                lm,
            );
            out[0][k] = (fp.0 - fm.0) / (2.0 * h);
            out[1][k] = angle_diff(fp.1, fm.1) / (2.0 * h);
        }
        out
    }

    /// H against central finite differences, with and without a sensor mount, including a
    /// landmark behind the robot (bearing across ±π).
    #[test]
    fn jacobian_matches_finite_differences() {
        let mounts = [
            Pose2::IDENTITY,
            Pose2::new(0.3, -0.1, 0.2).unwrap(),
            Pose2::new(0.0, 0.0, PI).unwrap(),
        ];
        let poses = [
            Pose2::new(0.5, -1.0, 0.3).unwrap(),
            Pose2::new(-2.0, 4.0, 3.1).unwrap(),
            Pose2::new(1.0, 1.0, -PI + 1e-3).unwrap(),
        ];
        let lms = [
            DVec2::new(4.0, 3.0),
            DVec2::new(-5.0, 0.02),
            DVec2::new(1.0, -6.0),
        ];
        for mount in &mounts {
            for pose in &poses {
                for &lm in &lms {
                    let h = measurement_jacobian(pose, mount, lm).unwrap();
                    let fd = fd_jacobian(pose, mount, lm);
                    for row in 0..2 {
                        for col in 0..3 {
                            // 1e-6: the FD error bound above, with margin.
                            assert!(
                                close(h.col(col)[row], fd[row][col], 1e-6),
                                "({row},{col}) {} vs {} at {pose:?} {mount:?} {lm}",
                                h.col(col)[row],
                                fd[row][col]
                            );
                        }
                    }
                    for col in 0..3 {
                        assert_eq!(h.col(col)[2], 0.0);
                    }
                }
            }
        }
        // The spec's closed form at identity mount, hand-evaluated: d = (3, 4), q = 25.
        let h = measurement_jacobian(
            &Pose2::new(1.0, -1.0, 0.7).unwrap(),
            &Pose2::IDENTITY,
            DVec2::new(4.0, 3.0),
        )
        .unwrap();
        let want = [[-0.6, -0.8, 0.0], [0.16, -0.12, -1.0]];
        for row in 0..2 {
            for col in 0..3 {
                assert!(close(h.col(col)[row], want[row][col], 1e-15));
            }
        }
        assert!(measurement_jacobian(&Pose2::IDENTITY, &Pose2::IDENTITY, DVec2::ZERO).is_none());
    }
}
