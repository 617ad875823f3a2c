//! Time parameterisation of one segment: a speed profile along the path with
//! velocity and acceleration limits per joint.
//!
//! The path parameter `s` is the time the path takes at full (scaled) speed, so
//! `|dq_i/ds| ≤ scale · v_max_i` on every piece; running `s` with `ṡ ≤ 1` keeps
//! every joint within its velocity limit, and `s̈ ≤ min_i a_max_i / (scale · v_max_i)`
//! keeps the tangential acceleration of every joint within its limit. Where the path
//! bends, the joint velocities turn from one piece's direction to the next's: the
//! speed there is bounded so that this turn, spread over the shorter adjacent piece,
//! also stays within the acceleration limits (otherwise a held object is whipped
//! round a corner at full speed, which a physics replay shows slipping in the hand).
//! A forward and a backward pass make the profile reachable. The profile starts and
//! ends at rest (each segment does: a primitive changes there).

use crate::robot::Joints;

/// Times (from 0) of the points `q` of one segment.
///
/// Each piece `k` runs at a constant path speed `w_k ≤ 1` (a reader interpolates
/// linearly between points, so the joint velocities are constant on a piece and
/// change at the points). Between pieces the change of every joint velocity, over
/// the half pieces either side, stays within `a_max`: the same finite difference
/// a linear-interpolating controller or simulator sees. The segment starts and ends
/// at rest.
pub fn time_path(q: &[Joints], v_max: &Joints, a_max: &Joints, scale: f64) -> Vec<f64> {
    // Piece lengths in s, and joint velocities per unit path speed.
    let ds: Vec<f64> = q
        .windows(2)
        .map(|w| (0..6).map(|i| (w[1][i] - w[0][i]).abs() / (scale * v_max[i])).fold(0.0, f64::max))
        .collect();
    let dir: Vec<Joints> = q
        .windows(2)
        .zip(&ds)
        .map(|(w, &d)| std::array::from_fn(|i| if d > 0.0 { (w[1][i] - w[0][i]) / d } else { 0.0 }))
        .collect();
    let n = ds.len();
    // Pieces that do not move take no part in the profile.
    let moving: Vec<usize> = (0..n).filter(|&k| ds[k] > 0.0).collect();
    let mut w = vec![1.0f64; n];
    // Where the path bends, both pieces at one speed u turn the joint velocities by
    // |Δdir_i| u over the two half pieces, (ds_a + ds_b) / 2u: cap both at the u
    // that keeps this within a_max. At equal speeds below the cap a bend then
    // fits, so the passes below can always settle a pair between their speeds.
    for pair in moving.windows(2) {
        let (a, b) = (pair[0], pair[1]);
        for i in 0..6 {
            let turn = (dir[b][i] - dir[a][i]).abs();
            if turn > 0.0 {
                let cap = (a_max[i] * (ds[a] + ds[b]) / (2.0 * turn)).sqrt();
                w[a] = w[a].min(cap);
                w[b] = w[b].min(cap);
            }
        }
    }
    // Whether piece `b` at speed `wb` follows piece `a` at `wa` within the limits
    // (`None`: a standstill at the segment's start or end).
    let fits = |a: Option<(usize, f64)>, b: Option<(usize, f64)>| {
        let vel = |p: Option<(usize, f64)>, i: usize| p.map_or(0.0, |(k, s)| dir[k][i] * s);
        let half = |p: Option<(usize, f64)>| p.map_or(0.0, |(k, s)| 0.5 * ds[k] / s);
        let dt = half(a) + half(b);
        (0..6).all(|i| (vel(b, i) - vel(a, i)).abs() <= a_max[i] * dt * (1.0 + 1e-9))
    };
    // The fastest speed of `k`, not above its current one, that its neighbour can
    // reach or leave within the limits. Only a piece faster than its neighbour is
    // slowed here (the neighbour's own pass slows it otherwise); between the
    // neighbour's speed, which always fits, and the current one, the fitting
    // speeds form an interval.
    let slowest_fit = |w: &[f64], k: usize, neighbour: Option<usize>, after: bool| {
        let pair = |s: f64| {
            let (me, other) = (Some((k, s)), neighbour.map(|j| (j, w[j])));
            if after { fits(other, me) } else { fits(me, other) }
        };
        let floor = neighbour.map_or(0.0, |j| w[j]);
        if w[k] <= floor || pair(w[k]) {
            return w[k];
        }
        // The boundary in closed form where it is the first one above the
        // standstill; the bisection below where it is not, or where rounding
        // leaves the closed form's speed a hair outside.
        let (v, h) = neighbour.map_or(([0.0; 6], 0.0), |j| (dir[j].map(|d| d * w[j]), 0.5 * ds[j] / w[j]));
        let first = first_fit(&dir[k], &v, h, 0.5 * ds[k], a_max, floor) * (1.0 - 1e-12);
        if first >= floor && first < w[k] && pair(first) {
            return first.max(1e-6);
        }
        let (mut lo, mut hi) = (floor, w[k]);
        // 24 halvings: the speed to 1e-7 of full speed.
        for _ in 0..24 {
            let mid = 0.5 * (lo + hi);
            if pair(mid) { lo = mid } else { hi = mid }
        }
        lo.max(1e-6)
    };
    for _ in 0..moving.len().max(1) {
        let mut changed = false;
        for (m, &k) in moving.iter().enumerate() {
            let before = m.checked_sub(1).map(|j| moving[j]);
            let s = slowest_fit(&w, k, before, true);
            changed |= s < w[k];
            w[k] = s;
        }
        for (m, &k) in moving.iter().enumerate().rev() {
            let after = moving.get(m + 1).copied();
            let s = slowest_fit(&w, k, after, false);
            changed |= s < w[k];
            w[k] = s;
        }
        if !changed {
            break;
        }
    }
    let mut t = vec![0.0];
    for k in 0..n {
        // Strictly increasing times even where the arm does not move.
        let dt = if ds[k] > 0.0 { ds[k] / w[k] } else { 1e-3 };
        t.push(t[k] + dt.max(1e-3));
    }
    t
}

/// The end of the interval of path speeds above `floor` (a speed that fits)
/// at which a piece (joint directions `d` per unit speed, half length `half`
/// in s) follows, or leads, a neighbour moving at joint velocities `v` for `h`
/// seconds of its half within the acceleration limits. For each joint the
/// condition `|d x − v| ≤ a (h + half / x)`, times `x`, is the pair of
/// quadratics `±(d x² − v x) − a h x − a half ≤ 0`: the interval ends at the
/// least of their roots above `floor`.
fn first_fit(d: &Joints, v: &Joints, h: f64, half: f64, a_max: &Joints, floor: f64) -> f64 {
    // The least root of c2 x² + c1 x + c0 above `floor`, if any.
    let root_above = |c2: f64, c1: f64, c0: f64| -> f64 {
        let above = |r: f64| if r > floor { r } else { f64::INFINITY };
        if c2.abs() < 1e-300 {
            return if c1 != 0.0 { above(-c0 / c1) } else { f64::INFINITY };
        }
        let disc = c1 * c1 - 4.0 * c2 * c0;
        if disc < 0.0 {
            return f64::INFINITY;
        }
        // Written so that neither root loses its digits to cancellation.
        let t = -0.5 * (c1 + c1.signum() * disc.sqrt());
        let (r1, r2) = (t / c2, if t != 0.0 { c0 / t } else { t / c2 });
        above(r1).min(above(r2))
    };
    (0..6)
        .map(|i| {
            let (a, c0) = (a_max[i], -a_max[i] * half);
            root_above(d[i], -v[i] - a * h, c0).min(root_above(-d[i], v[i] - a * h, c0))
        })
        .fold(f64::INFINITY, f64::min)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{PI, TAU};

    /// Along a straight joint path the profile starts and ends at rest, never
    /// exceeds the velocity limits, and its mean accelerations between points
    /// stay within the limits; a short path never reaches full speed.
    #[test]
    fn trapezoid_respects_velocity_and_acceleration() {
        // The UR3's limits: 180 °/s on the first three joints, 360 °/s on the wrist.
        let v = [PI, PI, PI, TAU, TAU, TAU];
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
            assert!(
                speed[0].1 < 0.2 * peak && speed.last().unwrap().1 < 0.2 * peak,
                "len {len} scale {scale}: {:?} .. {:?} peak {peak}",
                speed[0],
                speed.last()
            );
            // Long enough paths cruise at the scaled limit; short ones do not reach it.
            // Joint 0 leads (joint 1 moves half as far at the same limits).
            let a_s = a[0] / (scale * v[0]);
            let cruise = len / (scale * v[0]) > 1.0 / a_s;
            assert_eq!(peak > 0.99 * scale * v[0], cruise, "len {len}: peak {peak}");
        }
    }

    /// The closed-form end of the fitting speeds above a fitting floor, held
    /// against a fine scan of the condition itself: every speed from the
    /// floor up to it fits, and the next one beyond it does not.
    #[test]
    fn first_fit_ends_where_the_condition_first_fails() {
        let fits = |d: &Joints, v: &Joints, h: f64, half: f64, a: &Joints, x: f64| {
            (0..6).all(|i| (d[i] * x - v[i]).abs() <= a[i] * (h + half / x) * (1.0 + 1e-9))
        };
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut tried = 0;
        while tried < 300 {
            let d: Joints = std::array::from_fn(|_| 2.0 * next() - 1.0);
            let w = next();
            let v: Joints = std::array::from_fn(|i| if i < 3 { (2.0 * next() - 1.0) * w } else { d[i] * w });
            let (h, half, a) = (0.05 * next(), 0.05 * next() + 1e-3, [2.0; 6]);
            let floor = 0.3 * next();
            if !fits(&d, &v, h, half, &a, floor) {
                continue;
            }
            tried += 1;
            let end = first_fit(&d, &v, h, half, &a, floor);
            // Scan from the floor to 1 (the largest path speed).
            let top = end.min(1.0);
            for k in 0..=2000 {
                let x = floor + (top - floor) * k as f64 / 2000.0;
                assert!(fits(&d, &v, h, half, &a, x * (1.0 - 1e-12)), "{x} below the end {end}");
            }
            if end < 1.0 {
                assert!(!fits(&d, &v, h, half, &a, end * (1.0 + 1e-6)), "the end {end} is not one");
            }
        }
    }

    /// A joint that reverses at a corner slows down to turn: the finite-difference
    /// acceleration of every joint stays within its limit through the bend.
    #[test]
    fn a_bend_is_taken_within_the_acceleration_limits() {
        // The UR3's limits: 180 °/s on the first three joints, 360 °/s on the wrist.
        let v = [PI, PI, PI, TAU, TAU, TAU];
        let a = [2.0; 6];
        let out = (0..=100).map(|k| [0.0, 0.0, 0.0, 0.0, 0.0, 0.8 * k as f64 / 100.0]);
        let back =
            (1..=100).map(|k| [0.0, 0.0, 0.0, 0.4 * k as f64 / 100.0, 0.0, 0.8 - 0.8 * k as f64 / 100.0]);
        let q: Vec<Joints> = out.chain(back).collect();
        let t = time_path(&q, &v, &a, 0.5);
        let vel: Vec<(f64, Joints)> = q
            .windows(2)
            .zip(t.windows(2))
            .map(|(w, tt)| {
                let dt = tt[1] - tt[0];
                (0.5 * (tt[0] + tt[1]), std::array::from_fn(|i| (w[1][i] - w[0][i]) / dt))
            })
            .collect();
        for w in vel.windows(2) {
            for (i, (limit, (v0, v1))) in a.iter().zip(w[0].1.iter().zip(&w[1].1)).enumerate() {
                let acc = (v1 - v0).abs() / (w[1].0 - w[0].0);
                assert!(acc <= limit * 1.05, "joint {i}: {acc} rad/s² at t = {:.2}", w[0].0);
            }
        }
    }
}
