//! Ground truth at any time: linear interpolation with θ unwrapped first, gaps flagged.

use crate::dataset::{Quantity, TimedPose};
use crate::error::Error;
use mcl_geometry::{Pose2, angle_diff};

/// A ground-truth track that answers "where was the robot at time `t`?".
///
/// # Algorithm
/// θ is unwrapped once at construction (`θ̃_0 = θ_0`, `θ̃_i = θ̃_{i−1} + angle_diff(θ_i, θ_{i−1})`),
/// so a heading crossing ±π interpolates through the short way. At time `t` in `[t_i, t_{i+1}]`
/// with `s = (t − t_i) / (t_{i+1} − t_i)`:
/// ```text
/// x = x_i + s (x_{i+1} − x_i),  y likewise,  θ = wrap(θ̃_i + s (θ̃_{i+1} − θ̃_i))
/// ```
/// The interval `t_{i+1} − t_i` is reported, and flagged when it is longer than `max_gap`: the
/// robot may have done anything the straight line does not show.
///
/// # Notes
/// Unwrapping assumes consecutive samples differ by less than π in heading (true of MRCLAM: at
/// most 0.32 s between samples and |ω| < 0.5 rad/s).
///
/// # Example
/// ```
/// use mcl_data::{GroundTruthTrack, TimedPose};
/// let samples = [
///     TimedPose { t: 0.0, x: 0.0, y: 0.0, theta: 3.0 },
///     TimedPose { t: 1.0, x: 1.0, y: 0.0, theta: -3.0 },
/// ];
/// let track = GroundTruthTrack::new(&samples, 0.5)?;
/// let at = track.at(0.5).ok_or("outside")?;
/// assert!((at.pose.x() - 0.5).abs() < 1e-12);
/// // Through ±π, not through 0.
/// assert!(at.pose.theta().abs() > 3.1);
/// assert!(at.flagged); // the 1 s interval is longer than the 0.5 s limit
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Debug)]
pub struct GroundTruthTrack {
    t: Vec<f64>,
    x: Vec<f64>,
    y: Vec<f64>,
    theta_unwrapped: Vec<f64>,
    max_gap: f64,
}

/// The interpolated ground truth at one time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GroundTruthAt {
    /// The pose, θ wrapped to (−π, π].
    pub pose: Pose2,
    /// Length of the sample interval that brackets the time (s) (0 at an exact sample time that
    /// is the first or last sample).
    pub interval: f64,
    /// Whether `interval` exceeds the track's `max_gap`.
    pub flagged: bool,
}

impl GroundTruthTrack {
    /// Builds the track; `max_gap` (s) is the longest interval interpolated without a flag.
    ///
    /// # Errors
    /// No samples, a non-finite value, a value beyond the dataset bounds ([`MAX_ABS_TIME`],
    /// [`MAX_ABS_COORDINATE`], [`MAX_ABS_ANGLE`], which keep every interpolation finite), times
    /// not strictly increasing, or `max_gap` not `> 0`.
    ///
    /// [`MAX_ABS_TIME`]: crate::MAX_ABS_TIME
    /// [`MAX_ABS_COORDINATE`]: crate::MAX_ABS_COORDINATE
    /// [`MAX_ABS_ANGLE`]: crate::MAX_ABS_ANGLE
    pub fn new(samples: &[TimedPose], max_gap: f64) -> Result<Self, Error> {
        if max_gap.is_nan() || max_gap <= 0.0 {
            return Err(Error::invalid(
                "ground_truth",
                "max_gap > 0 [s]",
                max_gap.to_string(),
            ));
        }
        if samples.is_empty() {
            return Err(Error::invalid(
                "ground_truth",
                "at least one sample",
                "none",
            ));
        }
        let mut t = Vec::with_capacity(samples.len());
        let mut x = Vec::with_capacity(samples.len());
        let mut y = Vec::with_capacity(samples.len());
        let mut th = Vec::with_capacity(samples.len());
        for (i, s) in samples.iter().enumerate() {
            if !(s.t.is_finite() && s.x.is_finite() && s.y.is_finite() && s.theta.is_finite()) {
                return Err(Error::invalid(
                    "ground_truth",
                    "finite t, x, y, theta",
                    format!("{s:?} at record {i}"),
                ));
            }
            for (what, q, v) in [
                ("t", Quantity::Time, s.t),
                ("x", Quantity::Coordinate, s.x),
                ("y", Quantity::Coordinate, s.y),
                ("theta", Quantity::Angle, s.theta),
            ] {
                if let Err(expected) = q.check(what, v) {
                    return Err(Error::invalid(
                        "ground_truth",
                        expected,
                        format!("{v} at record {i}"),
                    ));
                }
            }
            if let Some(&prev) = t.last()
                && s.t <= prev
            {
                return Err(Error::invalid(
                    "ground_truth",
                    "strictly increasing time stamps",
                    format!("t = {} after {prev} at record {i}", s.t),
                ));
            }
            let unwrapped = match (th.last(), samples.get(i.wrapping_sub(1))) {
                (Some(&prev_u), Some(prev)) => prev_u + angle_diff(s.theta, prev.theta),
                _ => s.theta,
            };
            t.push(s.t);
            x.push(s.x);
            y.push(s.y);
            th.push(unwrapped);
        }
        Ok(GroundTruthTrack {
            t,
            x,
            y,
            theta_unwrapped: th,
            max_gap,
        })
    }

    /// First and last sample time (s).
    pub fn span(&self) -> (f64, f64) {
        (self.t[0], self.t[self.t.len() - 1])
    }

    /// The gap limit (s).
    pub fn max_gap(&self) -> f64 {
        self.max_gap
    }

    /// The sample intervals longer than the gap limit, as `(start, end)` times.
    pub fn gaps(&self) -> Vec<(f64, f64)> {
        self.t
            .windows(2)
            .filter(|w| w[1] - w[0] > self.max_gap)
            .map(|w| (w[0], w[1]))
            .collect()
    }

    /// The interpolated pose at `t`, or `None` if `t` is outside the span (or not finite).
    pub fn at(&self, t: f64) -> Option<GroundTruthAt> {
        let (first, last) = self.span();
        if !(t >= first && t <= last) {
            return None;
        }
        let n = self.t.len();
        // Index of the first sample with time > t; the bracket is [j − 1, j].
        let j = self.t.partition_point(|&ti| ti <= t);
        if j == n {
            // t == last sample time.
            let i = n - 1;
            let interval = if n > 1 {
                self.t[i] - self.t[i - 1]
            } else {
                0.0
            };
            return Some(GroundTruthAt {
                pose: Pose2::new_unchecked(self.x[i], self.y[i], self.theta_unwrapped[i]),
                interval,
                flagged: interval > self.max_gap,
            });
        }
        let i = j - 1; // j >= 1 because t >= first
        let interval = self.t[j] - self.t[i];
        let s = (t - self.t[i]) / interval;
        let lerp = |a: &[f64]| a[i] + s * (a[j] - a[i]);
        Some(GroundTruthAt {
            pose: Pose2::new_unchecked(lerp(&self.x), lerp(&self.y), lerp(&self.theta_unwrapped)),
            interval,
            flagged: interval > self.max_gap,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn p(t: f64, x: f64, y: f64, theta: f64) -> TimedPose {
        TimedPose { t, x, y, theta }
    }

    #[test]
    fn interpolates_linearly_and_through_the_wrap() {
        let track = GroundTruthTrack::new(
            &[
                p(0.0, 0.0, 0.0, PI - 0.1),
                p(0.1, 1.0, 2.0, -PI + 0.1),
                p(0.4, 4.0, -1.0, -PI + 0.4),
            ],
            0.2,
        )
        .unwrap();
        let a = track.at(0.05).unwrap();
        assert!((a.pose.x() - 0.5).abs() < 1e-12);
        assert!((a.pose.y() - 1.0).abs() < 1e-12);
        // Halfway from π − 0.1 to −π + 0.1 the short way is ±π (not 0, which naive lerp gives).
        assert!((angle_diff(a.pose.theta(), PI)).abs() < 1e-12);
        assert_eq!(a.interval, 0.1);
        assert!(!a.flagged);
        let b = track.at(0.3).unwrap();
        // s = 2/3 of the way from (1, 2) to (4, −1); 1e-12: a few ops of round-off.
        assert!((b.pose.x() - 3.0).abs() < 1e-12);
        assert!((b.pose.y() - 0.0).abs() < 1e-12);
        assert!((angle_diff(b.pose.theta(), -PI + 0.3)).abs() < 1e-12);
        assert!(b.flagged);
        assert!((b.interval - 0.3).abs() < 1e-15);
        assert_eq!(track.gaps(), vec![(0.1, 0.4)]);
        // Exact sample times give the samples back.
        let c = track.at(0.1).unwrap();
        assert_eq!((c.pose.x(), c.pose.y()), (1.0, 2.0));
        let d = track.at(0.4).unwrap();
        assert_eq!((d.pose.x(), d.pose.y()), (4.0, -1.0));
        assert!(track.at(-0.01).is_none());
        assert!(track.at(0.41).is_none());
        assert!(track.at(f64::NAN).is_none());
    }

    #[test]
    fn unwraps_many_turns() {
        // Heading increasing 1 rad per sample for 20 samples, given wrapped.
        let samples: Vec<TimedPose> = (0..20)
            .map(|i| p(i as f64, 0.0, 0.0, mcl_geometry::wrap_angle(i as f64)))
            .collect();
        let track = GroundTruthTrack::new(&samples, 2.0).unwrap();
        for i in 0..19 {
            let at = track.at(i as f64 + 0.5).unwrap();
            let want = mcl_geometry::wrap_angle(i as f64 + 0.5);
            // 1e-12: unwrapping accumulates ~20 additions of round-off.
            assert!(angle_diff(at.pose.theta(), want).abs() < 1e-12, "{i}");
        }
    }

    #[test]
    fn rejects_bad_tracks() {
        assert!(GroundTruthTrack::new(&[], 1.0).is_err());
        assert!(GroundTruthTrack::new(&[p(0.0, 0.0, 0.0, 0.0)], 0.0).is_err());
        assert!(
            GroundTruthTrack::new(&[p(0.0, 0.0, 0.0, 0.0), p(0.0, 1.0, 0.0, 0.0)], 1.0).is_err()
        );
        assert!(GroundTruthTrack::new(&[p(0.0, f64::NAN, 0.0, 0.0)], 1.0).is_err());
        let one = GroundTruthTrack::new(&[p(2.0, 1.0, 0.0, 0.0)], 1.0).unwrap();
        assert_eq!(one.at(2.0).unwrap().interval, 0.0);
    }
}
