//! URScript for a UR controller: one program that replays the trajectory with
//! `servoj` at the plan's own timing, and drives the Robotiq 2F-85 through the
//! Robotiq Gripper URCap's functions (`rq_*`, which the URCap defines on the
//! controller). The header comment says what the plan is.

use std::fmt::Write;

use crate::cell::Cell;
use crate::motion::{Grip, Trajectory};

/// Every command the generated program uses (first word of each statement), for
/// checkers: a generated line is a comment, one of these calls, or `def`/`end`.
pub const COMMANDS: [&str; 9] = [
    "movej",
    "servoj",
    "stopj",
    "sleep",
    "textmsg",
    "rq_activate_and_wait",
    "rq_set_force",
    "rq_move_and_wait_mm",
    "rq_close_and_wait",
];

/// Grip force as the URCap's 0–255 setting, linear over the gripper's force range.
fn force_setting(cell: &Cell, newtons: f64) -> u8 {
    let [lo, hi] = cell.spec.gripper.grip_force;
    (((newtons - lo) / (hi - lo)).clamp(0.0, 1.0) * 255.0).round() as u8
}

/// The program: `description` goes into the header comment.
///
/// The jaws: a grasp sets the frame's force and closes onto the object
/// (`rq_close_and_wait`: the fingers stop at the object and squeeze at the set
/// force); a release opens to the frame's width. The URCap applies a new force
/// only with its next motion command, so a change of force with the jaws closed
/// (firm → soft before a droop, soft → firm after) is `rq_set_force` followed by
/// `rq_close_and_wait`, before the arm moves on.
pub fn program(cell: &Cell, trajectory: &Trajectory, description: &str) -> String {
    let mut s = String::new();
    let pts = &trajectory.points;
    let _ = writeln!(s, "# repose plan: {description}");
    let _ = writeln!(
        s,
        "# {} points over {:.2} s; joint angles in radians, base to wrist ({}).",
        pts.len(),
        trajectory.duration(),
        cell.spec.robot.joints.join(", ")
    );
    let _ = writeln!(s, "# Needs the Robotiq Gripper URCap (rq_* functions). Generated; do not edit.");
    let _ = writeln!(s, "def repose_plan():");
    let _ = writeln!(s, "  textmsg(\"repose: start\")");
    let _ = writeln!(s, "  rq_activate_and_wait()");
    let Some(first) = pts.first() else {
        let _ = writeln!(s, "end");
        return s;
    };
    let mm = |w: f64| w * 1e3;
    let squeeze = |s: &mut String, force: f64| {
        let _ = writeln!(s, "  rq_set_force({})", force_setting(cell, force));
        let _ = writeln!(s, "  rq_close_and_wait()");
    };
    let _ = writeln!(s, "  rq_move_and_wait_mm({:.1})", mm(first.width));
    let _ = write!(s, "  movej([");
    joints(&mut s, &first.joints);
    let _ = writeln!(s, "], a=1.0, v=0.5)");
    let (mut grip, mut force) = (first.grip, first.force);
    for w in pts.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        // The frame `a` starts a motion with its own grip: command it first.
        if a.grip != grip || (a.grip != Grip::Open && (a.force - force).abs() > 1e-9) {
            if a.grip == Grip::Open {
                let _ = writeln!(s, "  rq_move_and_wait_mm({:.1})", mm(a.width));
            } else {
                squeeze(&mut s, a.force);
            }
            (grip, force) = (a.grip, a.force);
        }
        if (b.width - a.width).abs() > 1e-6 {
            // A grasp or a release: the jaws move, the arm stands.
            if b.grip == Grip::Open {
                let _ = writeln!(s, "  rq_move_and_wait_mm({:.1})", mm(b.width));
            } else {
                squeeze(&mut s, b.force);
            }
            (grip, force) = (b.grip, b.force);
            continue;
        }
        s.push_str("  servoj([");
        joints(&mut s, &b.joints);
        s.push_str("], t=");
        fixed(&mut s, (b.t - a.t).max(0.002), 4);
        s.push_str(", lookahead_time=0.1, gain=300)\n");
    }
    let _ = writeln!(s, "  stopj(2.0)");
    let _ = writeln!(s, "  textmsg(\"repose: done\")");
    let _ = writeln!(s, "end");
    let _ = writeln!(s, "repose_plan()");
    s
}

/// The six joint angles, comma-separated, in radians to 6 decimals. Written as
/// integers of micro-radians: std's `{:.6}` took three quarters of the
/// program's time (1.3 ms for a duck-board plan of 1,500 points), and a plan's
/// reply waits for it.
fn joints(s: &mut String, q: &[f64; 6]) {
    for (i, a) in q.iter().enumerate() {
        if i > 0 {
            s.push_str(", ");
        }
        fixed(s, *a, 6);
    }
}

/// `a` to `decimals` decimals (at most 9; the last digit may differ from
/// std's exact decimal rounding by one where `a` is within 1e-9 of a tie).
fn fixed(s: &mut String, a: f64, decimals: u32) {
    let scale = 10u64.pow(decimals);
    let n = (a * scale as f64).round();
    if !n.is_finite() || n.abs() >= 1e15 {
        let _ = write!(s, "{a:.*}", decimals as usize);
        return;
    }
    let n = n as i64;
    if n < 0 {
        s.push('-');
    }
    let u = n.unsigned_abs();
    let _ = write!(s, "{}.{:0w$}", u / scale, u % scale, w = decimals as usize);
}

#[cfg(test)]
mod tests {
    /// The same text as std's `{:.6}` and `{:.4}` on angles and durations
    /// (away from exact ties, which these never hit), negative and small ones
    /// included.
    #[test]
    fn fixed_matches_std() {
        let mut x = 0.123_456_789_f64;
        for k in 0..20_000 {
            // A deterministic spread over ±2π and down to micro-radians.
            x = (x * 7.3 + 0.618).fract();
            let a = (x - 0.5) * 4.0 * std::f64::consts::PI / (1 + k % 7 * 1000) as f64;
            for d in [6, 4] {
                let mut ours = String::new();
                super::fixed(&mut ours, a, d);
                let std = format!("{a:.*}", d as usize);
                // std writes a tiny negative as "-0.000000".
                assert_eq!(ours.trim_start_matches('-'), std.trim_start_matches('-'), "{a}");
                if a.abs() >= 0.5 * 10f64.powi(-(d as i32)) {
                    assert_eq!(ours, std, "{a}");
                }
            }
        }
    }
}
