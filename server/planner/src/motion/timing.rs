//! Time parameterisation of one segment: a trapezoidal profile along the path.
//!
//! The path parameter `s` is the time the path takes at full (scaled) speed, so
//! `|dq_i/ds| ≤ scale · v_max_i` on every piece; running `s` with `ṡ ≤ 1` keeps
//! every joint within its velocity limit, and `s̈ ≤ min_i a_max_i / (scale · v_max_i)`
//! keeps the tangential acceleration of every joint within its limit. The
//! profile starts and ends at rest (each segment does: a primitive changes there).

use crate::robot::Joints;

/// Times (from 0) of the points `q` of one segment.
pub fn time_path(q: &[Joints], v_max: &Joints, a_max: &Joints, scale: f64) -> Vec<f64> {
    let mut s = vec![0.0];
    for w in q.windows(2) {
        let ds = (0..6).map(|i| (w[1][i] - w[0][i]).abs() / (scale * v_max[i])).fold(0.0, f64::max);
        s.push(s.last().expect("non-empty") + ds);
    }
    let total = *s.last().expect("non-empty");
    let a = (0..6).map(|i| a_max[i] / (scale * v_max[i])).fold(f64::INFINITY, f64::min);
    let (t_acc, s_acc) = (1.0 / a, 0.5 / a);
    let t_of = |x: f64| -> f64 {
        if total >= 2.0 * s_acc {
            // Accelerate to full speed, cruise, decelerate.
            let cruise = total - 2.0 * s_acc;
            if x < s_acc {
                (2.0 * x / a).sqrt()
            } else if x <= s_acc + cruise {
                t_acc + (x - s_acc)
            } else {
                2.0 * t_acc + cruise - (2.0 * (total - x).max(0.0) / a).sqrt()
            }
        } else {
            // Never reaches full speed: accelerate to the middle, decelerate.
            let half_t = (total / a).sqrt();
            if x <= total / 2.0 {
                (2.0 * x / a).sqrt()
            } else {
                2.0 * half_t - (2.0 * (total - x).max(0.0) / a).sqrt()
            }
        }
    };
    let mut t: Vec<f64> = s.iter().map(|&x| t_of(x)).collect();
    // Strictly increasing times even where the arm does not move.
    for k in 1..t.len() {
        if t[k] <= t[k - 1] {
            t[k] = t[k - 1] + 1e-3;
        }
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Along a straight joint path the profile starts and ends at rest, never
    /// exceeds the velocity limits, and its mean accelerations between points
    /// stay within the limits; a short path never reaches full speed.
    #[test]
    fn trapezoid_respects_velocity_and_acceleration() {
        let v = [3.14, 3.14, 3.14, 6.28, 6.28, 6.28];
        let a = [2.0; 6];
        for (len, scale) in [(2.0, 0.5), (0.05, 0.5), (1.0, 0.1)] {
            let q: Vec<Joints> = (0..=400)
                .map(|k| [len * k as f64 / 400.0, -0.5 * len * k as f64 / 400.0, 0.0, 0.0, 0.0, 0.0])
                .collect();
            let t = time_path(&q, &v, &a, scale);
            let speed: Vec<(f64, f64)> = q
                .windows(2)
                .zip(t.windows(2))
                .map(|(w, tt)| (0.5 * (tt[0] + tt[1]), (w[1][0] - w[0][0]) / (tt[1] - tt[0])))
                .collect();
            let peak = speed.iter().map(|s| s.1).fold(0.0, f64::max);
            assert!(peak <= scale * v[0] * (1.0 + 1e-9), "peak {peak}");
            for w in speed.windows(2) {
                let acc = (w[1].1 - w[0].1).abs() / (w[1].0 - w[0].0);
                assert!(acc <= a[0] * 1.05, "acceleration {acc} for a {len} rad path");
            }
            // Starts and ends slowly: the first and last pieces are the slowest.
            assert!(speed[0].1 < 0.2 * peak && speed.last().unwrap().1 < 0.2 * peak);
            // Long enough paths cruise at the scaled limit; short ones do not reach it.
            let a_s = (0..6).map(|i| a[i] / (scale * v[i])).fold(f64::INFINITY, f64::min);
            let cruise = len / (scale * v[0]) > 1.0 / a_s;
            assert_eq!(peak > 0.99 * scale * v[0], cruise, "len {len}: peak {peak}");
        }
    }
}
