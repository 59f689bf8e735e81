//! The run's outputs as text: the track CSV, the printed summary and its JSON form.

use super::pipeline::{RunOutput, RunSummary, TrackRow};
use std::fmt::Write;

/// Checks that every number a run reports is finite: each track row's estimate, covariance and
/// ESS, the ground truth at its time, and the accuracy figures. `mcl run` calls it before it
/// writes or prints anything, so a NaN or an infinity is never reported as a result.
///
/// # Errors
/// A message naming the first frame (index and time) whose estimate or ground truth is not
/// finite, or the accuracy figure that is not.
pub fn check_finite(output: &RunOutput) -> Result<(), String> {
    for (i, r) in output.track.iter().enumerate() {
        let numbers = [r.x, r.y, r.theta, r.ess].into_iter().chain(r.cov);
        if numbers.into_iter().any(|v| !v.is_finite()) {
            return Err(format!(
                "frame {i} (t = {} s): the filter produced a non-finite estimate \
                 (x = {}, y = {}, theta = {}, covariance {:?}, ESS {}); \
                 check the controls and measurements up to this frame and the motion and \
                 measurement settings",
                r.t, r.x, r.y, r.theta, r.cov, r.ess
            ));
        }
    }
    for (i, g) in output.truth.iter().enumerate() {
        if let Some(g) = g
            && ![g.x(), g.y(), g.theta()].iter().all(|v| v.is_finite())
        {
            return Err(format!(
                "frame {i}: the ground truth at t = {} s is not finite ({g:?})",
                output.track.get(i).map_or(f64::NAN, |r| r.t)
            ));
        }
    }
    if let Some(a) = &output.summary.accuracy {
        for (name, v) in [
            ("position RMSE", a.position_rmse),
            ("heading RMSE", a.heading_rmse),
            ("max position error", a.max_position_error),
            ("inside 95% ellipse", a.inside_95),
            ("forward bias", a.forward_bias),
        ] {
            if !v.is_finite() {
                return Err(format!(
                    "the {name} against ground truth is not finite ({v}) over {} frames",
                    a.frames
                ));
            }
        }
    }
    Ok(())
}

/// The header line of the track CSV.
pub const TRACK_HEADER: &str =
    "t,x,y,theta,cov_xx,cov_xy,cov_xt,cov_yy,cov_yt,cov_tt,ess,particles";

/// The track as CSV: [`TRACK_HEADER`], then one row per frame. Numbers are printed with
/// Rust's shortest round-trip formatting, so the file reproduces the values exactly.
pub fn track_csv(track: &[TrackRow]) -> String {
    let mut s = String::with_capacity(64 + 160 * track.len());
    s.push_str(TRACK_HEADER);
    s.push('\n');
    for r in track {
        // Writing to a String cannot fail.
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{},{},{},{},{},{}",
            r.t,
            r.x,
            r.y,
            r.theta,
            r.cov[0],
            r.cov[1],
            r.cov[2],
            r.cov[3],
            r.cov[4],
            r.cov[5],
            r.ess,
            r.particles
        );
    }
    s
}

/// The summary as the lines `mcl run` prints.
pub fn summary_text(s: &RunSummary) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "dataset           {}", s.dataset);
    let _ = writeln!(out, "frames            {}", s.frames);
    let _ = writeln!(
        out,
        "particles         {} (mean {:.0})",
        s.particles, s.mean_particles
    );
    let _ = writeln!(out, "run time          {:.3} s", s.run_time_s);
    if s.degenerate_updates > 0 {
        let _ = writeln!(out, "degenerate updates {}", s.degenerate_updates);
    }
    match &s.accuracy {
        Some(a) => {
            let _ = writeln!(out, "frames with truth {}", a.frames);
            let _ = writeln!(out, "position RMSE     {:.4} m", a.position_rmse);
            let _ = writeln!(out, "heading RMSE      {:.4} rad", a.heading_rmse);
            let _ = writeln!(out, "max position err  {:.4} m", a.max_position_error);
            let _ = writeln!(out, "inside 95% ellipse {:.1} %", 100.0 * a.inside_95);
            let _ = writeln!(out, "forward bias      {:+.4} m", a.forward_bias);
        }
        None => {
            let _ = writeln!(out, "accuracy          (no ground truth)");
        }
    }
    out
}

/// The summary as pretty-printed JSON.
pub fn summary_json(s: &RunSummary) -> String {
    // Plain numbers and strings: serialisation cannot fail; NaN would print as null.
    serde_json::to_string_pretty(s).unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"))
}
