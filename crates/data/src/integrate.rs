//! Velocity commands integrated into odometry: exact arcs, the command held over gaps.

use crate::dataset::{Controls, Dataset, TimedPose, VelocityCommand};
use crate::error::Error;
use mcl_geometry::Pose2;

/// The body-frame motion of a constant command `(v, ω)` held for `dt` seconds: an exact arc.
///
/// # Formula
/// The chord form of the velocity model's noise-free motion (spec §1.1), continuous through
/// ω = 0:
/// ```text
/// h = ω dt / 2,   d = v dt sinc(h)   (sinc(h) = sin h / h, 1 − h²/6 when |h| < 1e-4)
/// Δ = (d cos h, d sin h, ω dt)
/// ```
/// Composing `pose ∘ Δ` gives `x' = x + d cos(θ + h)`, `y' = y + d sin(θ + h)`, `θ' = θ + ω dt`,
/// which equals the book's `x − (v/ω) sin θ + (v/ω) sin(θ + ω dt)` for ω ≠ 0. Not Euler: the
/// result is exact for a constant command, whatever `dt`.
///
/// # Example
/// ```
/// use mcl_data::arc_increment;
/// use mcl_geometry::Pose2;
/// let start = Pose2::new(1.0, 2.0, 0.3)?;
/// let end = start.compose(&arc_increment(1.0, 0.5, 0.5));
/// assert!((end.x() - 1.4543340445).abs() < 1e-9);
/// # Ok::<(), mcl_geometry::PoseError>(())
/// ```
pub fn arc_increment(v: f64, omega: f64, dt: f64) -> Pose2 {
    let h = 0.5 * omega * dt;
    // 1 − h²/6 has error h⁴/120 < 1e-18 for |h| < 1e-4, below f64 resolution of 1.
    let sinc = if h.abs() < 1e-4 {
        1.0 - h * h / 6.0
    } else {
        h.sin() / h
    };
    let d = v * dt * sinc;
    Pose2::new_unchecked(d * h.cos(), d * h.sin(), omega * dt)
}

/// Integrates a velocity-command stream between arbitrary times.
///
/// # Semantics
/// Command `k` (time `t_k`) is in force over `[t_k, t_{k+1})`; the last command is held for ever
/// after. However long the gap to the next command, the last command is held over it (MRCLAM has
/// gaps of up to 1 s). Before the first command the robot is at rest.
///
/// # Example
/// ```
/// use mcl_data::{CommandIntegrator, VelocityCommand};
/// let commands = [
///     VelocityCommand { t: 0.0, v: 1.0, omega: 0.0 },
///     VelocityCommand { t: 1.0, v: 0.0, omega: 0.5 },
/// ];
/// let integ = CommandIntegrator::new(&commands)?;
/// let inc = integ.increment(0.5, 2.0)?; // 0.5 m straight, then 0.5 rad on the spot
/// assert!((inc.x() - 0.5).abs() < 1e-12 && (inc.theta() - 0.5).abs() < 1e-12);
/// # Ok::<(), mcl_data::Error>(())
/// ```
#[derive(Clone, Copy, Debug)]
pub struct CommandIntegrator<'a> {
    commands: &'a [VelocityCommand],
}

impl<'a> CommandIntegrator<'a> {
    /// Wraps `commands`.
    ///
    /// # Errors
    /// A non-finite value or times not strictly increasing.
    pub fn new(commands: &'a [VelocityCommand]) -> Result<Self, Error> {
        for (i, c) in commands.iter().enumerate() {
            if !(c.t.is_finite() && c.v.is_finite() && c.omega.is_finite()) {
                return Err(Error::invalid(
                    "controls",
                    "finite t, v, omega",
                    format!("{c:?} at record {i}"),
                ));
            }
            if i > 0 && c.t <= commands[i - 1].t {
                return Err(Error::invalid(
                    "controls",
                    "strictly increasing time stamps",
                    format!("t = {} after {} at record {i}", c.t, commands[i - 1].t),
                ));
            }
        }
        Ok(CommandIntegrator { commands })
    }

    /// The motion from `t_a` to `t_b` in the body frame at `t_a` (the odometry increment
    /// `x̄_{t_a}⁻¹ ∘ x̄_{t_b}`).
    ///
    /// # Errors
    /// `t_a` or `t_b` not finite, or `t_b < t_a`; or the motion overflows f64 (a command or a
    /// time span so large, e.g. |v|·Δt beyond 1e308, that the increment would be infinite or
    /// NaN; never for commands and times within the dataset bounds).
    pub fn increment(&self, t_a: f64, t_b: f64) -> Result<Pose2, Error> {
        if !(t_a.is_finite() && t_b.is_finite() && t_b >= t_a) {
            return Err(Error::invalid(
                "controls",
                "finite times with t_b >= t_a",
                format!("t_a = {t_a}, t_b = {t_b}"),
            ));
        }
        let c = self.commands;
        let mut inc = Pose2::default();
        // First command whose interval can overlap [t_a, t_b]: the last with t_k <= t_a.
        let mut k = c.partition_point(|r| r.t <= t_a).saturating_sub(1);
        while k < c.len() && c[k].t < t_b {
            let start = c[k].t.max(t_a);
            let end = c.get(k + 1).map_or(t_b, |n| n.t.min(t_b));
            if end > start {
                inc = inc.compose(&arc_increment(c[k].v, c[k].omega, end - start));
            }
            k += 1;
        }
        if !inc.is_finite() {
            return Err(Error::invalid(
                "controls",
                "commands whose motion stays finite",
                format!("an increment of {inc} from t_a = {t_a} to t_b = {t_b}"),
            ));
        }
        Ok(inc)
    }

    /// Odometry poses at `times`: `start` at `times[0]`, then each pose composed with the
    /// increment to the next time.
    ///
    /// # Errors
    /// `times` not finite or decreasing, an increment that overflows (see
    /// [`CommandIntegrator::increment`]), or a pose that does (a `start` near `f64::MAX`).
    pub fn odometry_poses(&self, times: &[f64], start: Pose2) -> Result<Vec<TimedPose>, Error> {
        let mut out = Vec::with_capacity(times.len());
        let mut pose = start;
        for (i, &t) in times.iter().enumerate() {
            if i > 0 {
                pose = pose.compose(&self.increment(times[i - 1], t)?);
                if !pose.is_finite() {
                    return Err(Error::invalid(
                        "controls",
                        "finite odometry poses",
                        format!("{pose} at t = {t}, record {i}"),
                    ));
                }
            } else if !t.is_finite() {
                return Err(Error::invalid("controls", "finite times", t.to_string()));
            }
            out.push(TimedPose {
                t,
                x: pose.x(),
                y: pose.y(),
                theta: pose.theta(),
            });
        }
        Ok(out)
    }
}

impl Dataset {
    /// A copy of this dataset whose velocity commands are replaced by odometry poses, so that the
    /// odometry motion model can run on it.
    ///
    /// The poses are sampled at the first command time and at every frame time after it (frames
    /// before the first command see the robot at rest and get no pose of their own); the first
    /// pose is `start` (e.g. the identity for a fresh odometry frame, or the ground truth).
    /// Consecutive poses differ by [`CommandIntegrator::increment`].
    ///
    /// # Errors
    /// The controls are already odometry, or there are none, or the dataset is invalid, or the
    /// result is (an odometry pose beyond [`MAX_ABS_COORDINATE`](crate::MAX_ABS_COORDINATE),
    /// e.g. from a `start` far out or a long run at speed): it is checked with
    /// [`Dataset::validate`] before it is returned.
    pub fn with_integrated_odometry(&self, start: Pose2) -> Result<Dataset, Error> {
        let Controls::Velocity(commands) = &self.controls else {
            return Err(Error::invalid(
                "controls",
                "velocity commands to integrate",
                "odometry poses",
            ));
        };
        let Some(first) = commands.first() else {
            return Err(Error::invalid(
                "controls",
                "at least one velocity command",
                "none",
            ));
        };
        self.validate()?;
        let integ = CommandIntegrator::new(commands)?;
        let mut times = vec![first.t];
        times.extend(self.frames.iter().map(|f| f.t).filter(|&t| t > first.t));
        let poses = integ.odometry_poses(&times, start)?;
        let out = Dataset {
            controls: Controls::Odometry(poses),
            ..self.clone()
        };
        out.validate()?;
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cmd(t: f64, v: f64, omega: f64) -> VelocityCommand {
        VelocityCommand { t, v, omega }
    }

    #[test]
    fn arc_matches_spec_golden_vectors() {
        // Spec §1.3 noise-free vectors: start (1, 2, 0.3), dt = 0.5, tolerance 1e-9 (10 digits given).
        let start = Pose2::new_unchecked(1.0, 2.0, 0.3);
        let cases = [
            ((1.0, 0.5), (1.4543340445, 2.2056239341, 0.55)),
            ((1.0, -0.5), (1.4910820748, 2.0868275425, 0.05)),
            ((-1.0, 0.5), (0.5456659555, 1.7943760659, 0.55)),
            ((1.0, 0.0), (1.4776682446, 2.1477601033, 0.3)),
        ];
        for ((v, w), (x, y, th)) in cases {
            let p = start.compose(&arc_increment(v, w, 0.5));
            assert!(
                (p.x() - x).abs() < 1e-9 && (p.y() - y).abs() < 1e-9,
                "{v} {w} {p}"
            );
            assert!((p.theta() - th).abs() < 1e-9);
        }
        // Continuity through ω = 0 (spec §1.3 item 2).
        let a = arc_increment(1.0, 1e-9, 0.5);
        let b = arc_increment(1.0, 0.0, 0.5);
        assert!((a.x() - b.x()).abs() < 1e-8 && (a.y() - b.y()).abs() < 1e-8);
        // Either side of the sinc series switch (|h| = 1e-4) agrees to 1e-15 relative.
        let lo = arc_increment(1.0, 2e-4 * (1.0 - 1e-9), 1.0);
        let hi = arc_increment(1.0, 2e-4 * (1.0 + 1e-9), 1.0);
        assert!((lo.x() - hi.x()).abs() < 1e-12 && (lo.y() - hi.y()).abs() < 1e-12);
    }

    #[test]
    fn splitting_a_constant_command_changes_nothing() {
        // The same (v, ω) re-issued at irregular times integrates to one exact arc.
        let times = [0.0, 0.013, 0.02, 0.2, 0.21, 0.45];
        let cmds: Vec<_> = times.iter().map(|&t| cmd(t, 1.0, 0.5)).collect();
        let integ = CommandIntegrator::new(&cmds).unwrap();
        let inc = integ.increment(0.0, 0.5).unwrap();
        let one = arc_increment(1.0, 0.5, 0.5);
        // 1e-12: six compositions of round-off.
        assert!(inc.abs_diff_eq(&one, 1e-12), "{inc} vs {one}");
    }

    #[test]
    fn exact_not_euler_and_holds_over_gaps() {
        // Two commands, the second held past the end; compare with fine Euler steps.
        let cmds = [cmd(1.0, 0.3, 0.4), cmd(2.5, 0.1, -0.3)];
        let integ = CommandIntegrator::new(&cmds).unwrap();
        let inc = integ.increment(0.0, 4.0).unwrap();
        let (mut x, mut y, mut th) = (0.0f64, 0.0f64, 0.0f64);
        let n = 400_000;
        let dt = 4.0 / n as f64;
        for i in 0..n {
            let t = (i as f64 + 0.5) * dt;
            let (v, w) = if t < 1.0 {
                (0.0, 0.0) // at rest before the first command
            } else if t < 2.5 {
                (0.3, 0.4)
            } else {
                (0.1, -0.3)
            };
            // Midpoint rule: error O(dt²) ≈ 1e-10 here.
            let thm = th + 0.5 * w * dt;
            x += v * dt * thm.cos();
            y += v * dt * thm.sin();
            th += w * dt;
        }
        // 1e-8: midpoint-rule error bound for dt = 1e-5 over 4 s, with margin.
        assert!(
            (inc.x() - x).abs() < 1e-8 && (inc.y() - y).abs() < 1e-8,
            "{inc} vs {x} {y}"
        );
        assert!((inc.theta() - th).abs() < 1e-10);
        // A single Euler step over the gap would be far off: the test has power.
        assert!((0.3 * 1.5 - inc.x()).abs() > 1e-3);
    }

    #[test]
    fn increments_compose() {
        let cmds = [
            cmd(0.0, 0.2, 0.1),
            cmd(0.7, 0.0, -0.4),
            cmd(1.1, 0.15, 0.25),
        ];
        let integ = CommandIntegrator::new(&cmds).unwrap();
        let ab = integ.increment(0.3, 0.9).unwrap();
        let bc = integ.increment(0.9, 2.0).unwrap();
        let ac = integ.increment(0.3, 2.0).unwrap();
        assert!(ab.compose(&bc).abs_diff_eq(&ac, 1e-12));
        assert_eq!(integ.increment(0.5, 0.5).unwrap(), Pose2::default());
        assert!(integ.increment(1.0, 0.5).is_err());
        assert!(integ.increment(f64::NAN, 0.5).is_err());
        assert!(CommandIntegrator::new(&[cmd(1.0, 0.0, 0.0), cmd(1.0, 0.0, 0.0)]).is_err());
        let poses = integ
            .odometry_poses(&[0.3, 0.9, 2.0], Pose2::new_unchecked(1.0, 1.0, 0.0))
            .unwrap();
        let want = Pose2::new_unchecked(1.0, 1.0, 0.0).compose(&ac);
        assert!((poses[2].x - want.x()).abs() < 1e-12 && (poses[2].y - want.y()).abs() < 1e-12);
    }

    #[test]
    fn dataset_conversion_samples_at_frames() {
        let d = crate::dataset::tests::tiny();
        let o = d.with_integrated_odometry(Pose2::default()).unwrap();
        let Controls::Odometry(p) = &o.controls else {
            panic!()
        };
        let times: Vec<f64> = p.iter().map(|p| p.t).collect();
        assert_eq!(times, vec![0.0, 0.1, 0.2]);
        o.validate().unwrap();
        assert!(o.with_integrated_odometry(Pose2::default()).is_err());
    }
}
