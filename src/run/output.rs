//! The run's outputs as text: the track CSV, the printed summary and its JSON form.

use super::pipeline::{RunSummary, TrackRow};
use std::fmt::Write;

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
