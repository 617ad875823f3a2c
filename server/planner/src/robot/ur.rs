//! Closed-form kinematics of UR-type arms (6R, three parallel middle axes, spherical
//! wrist offsets), from their Denavit–Hartenberg parameters.
//!
//! Frames follow UR's controller: frame 0 is the official description's `base`
//! link, frame 6 is `tool0` (the flange). The DH convention is standard:
//! `A_i = Rz(θ_i) · Tz(d_i) · Tx(a_i) · Rx(α_i)` with α = (π/2, 0, 0, π/2, −π/2, 0).
//!
//! The inverse solves the eight branches (shoulder left/right × wrist up/down × elbow
//! up/down) in closed form; the derivation is written next to each step.

use std::f64::consts::{FRAC_PI_2, PI, TAU};

use nalgebra::{Matrix3, Rotation3, Translation3, UnitQuaternion};

use crate::cell::UrDh;
use crate::math::{Iso, Vec3};

#[cfg(test)]
/// Twist angles α_i of the UR DH table.
const ALPHA: [f64; 6] = [FRAC_PI_2, 0.0, 0.0, FRAC_PI_2, -FRAC_PI_2, 0.0];

/// sin and cos of [`ALPHA`], exact.
const ALPHA_SIN: [f64; 6] = [1.0, 0.0, 0.0, 1.0, -1.0, 0.0];
const ALPHA_COS: [f64; 6] = [0.0, 1.0, 1.0, 0.0, 0.0, 1.0];

/// Numerical slack when an `acos` argument leaves [-1, 1] by rounding only.
const ACOS_SLACK: f64 = 1e-10;
/// Below this `|sin θ5|` the wrist is singular: θ6 is then taken from the hint.
const WRIST_SINGULAR: f64 = 1e-9;

/// A joint configuration of the arm, radians, base to wrist.
pub type Joints = [f64; 6];

/// Up to eight inverse-kinematics solutions, without allocation.
#[derive(Debug, Clone, Copy, Default)]
pub struct IkSolutions {
    pub q: [Joints; 8],
    pub len: usize,
}

impl IkSolutions {
    pub fn as_slice(&self) -> &[Joints] {
        &self.q[..self.len]
    }
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
    fn push(&mut self, q: Joints) {
        self.q[self.len] = q;
        self.len += 1;
    }
}

/// The DH link transform `Rz(θ) Tz(d) Tx(a) Rx(α)`, composed literally: the
/// reference the written-out product in [`UrKinematics::forward`] is tested against.
#[cfg(test)]
fn dh(theta: f64, d: f64, a: f64, alpha: f64) -> Iso {
    let (s, c) = theta.sin_cos();
    let rot = UnitQuaternion::from_axis_angle(&Vec3::z_axis(), theta)
        * UnitQuaternion::from_axis_angle(&Vec3::x_axis(), alpha);
    Iso::from_parts(Translation3::new(a * c, a * s, d), rot)
}

#[inline]
fn acos_clamped(x: f64) -> Option<f64> {
    if x.abs() > 1.0 + ACOS_SLACK { None } else { Some(x.clamp(-1.0, 1.0).acos()) }
}

/// Wraps an angle to (−π, π]. Branch angles are sums of a few `atan2`/`acos`
/// values, so a couple of conditional turns suffice (no `fmod` on the hot path).
#[inline]
pub fn wrap(a: f64) -> f64 {
    let mut w = a;
    if w.is_nan() || w.abs() > 4.0 * TAU {
        w %= TAU;
    }
    while w > PI {
        w -= TAU;
    }
    while w <= -PI {
        w += TAU;
    }
    w
}

/// A UR arm's closed-form kinematics.
#[derive(Debug, Clone, Copy)]
pub struct UrKinematics {
    d: [f64; 6],
    a: [f64; 6],
}

impl UrKinematics {
    pub fn new(dh: &UrDh) -> Self {
        UrKinematics { d: [dh.d1, 0.0, 0.0, dh.d4, dh.d5, dh.d6], a: [0.0, dh.a2, dh.a3, 0.0, 0.0, 0.0] }
    }

    /// `tool0` in `base`: the DH product with each link's rotation written out,
    /// `R_i = Rz(θ)Rx(α)` and `t_i = (a cos θ, a sin θ, d)`, α ∈ {0, ±π/2}.
    #[inline]
    pub fn forward(&self, q: &Joints) -> Iso {
        let mut r = Matrix3::identity();
        let mut t = Vec3::zeros();
        for i in 0..6 {
            let (s, c) = q[i].sin_cos();
            // Rz(θ)Rx(α) for sin α = sa, cos α = ca (exact 0/±1 for the UR table).
            let (sa, ca) = (ALPHA_SIN[i], ALPHA_COS[i]);
            let ri = Matrix3::new(c, -s * ca, s * sa, s, c * ca, -c * sa, 0.0, sa, ca);
            t += r * Vec3::new(self.a[i] * c, self.a[i] * s, self.d[i]);
            r *= ri;
        }
        Iso::from_parts(
            Translation3::from(t),
            UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r)),
        )
    }

    /// All solutions for `tool0` at `target` (in `base`), each angle wrapped to
    /// (−π, π]. `theta6_hint` is used at a wrist singularity (sin θ5 = 0), where θ6 and
    /// θ4 only matter through their sum.
    pub fn inverse(&self, target: &Iso, theta6_hint: f64) -> IkSolutions {
        let [d1, _, _, d4, d5, d6] = self.d;
        let (a2, a3) = (self.a[1], self.a[2]);
        let r = target.rotation.to_rotation_matrix();
        let r = r.matrix();
        let (xa, ya, za) = (r.column(0), r.column(1), r.column(2));
        let p = target.translation.vector;
        let mut out = IkSolutions::default();

        // θ1: the wrist point p5 = p − d6·z6 lies in the plane at distance d4 from the
        // base axis along z1 = (s1, −c1, 0): p5·z1 = d4.
        let p5 = p - za * d6;
        let rho = p5.x.hypot(p5.y);
        let Some(phi) = (if rho > 0.0 { acos_clamped(d4 / rho) } else { None }) else {
            return out;
        };
        let psi = p5.y.atan2(p5.x);
        for t1 in [psi + phi + FRAC_PI_2, psi - phi + FRAC_PI_2] {
            let (s1, c1) = t1.sin_cos();
            // θ5: p·z1 = d4 + d6·cos θ5. Its sine follows from the cosine (no trig).
            let c5 = (p.x * s1 - p.y * c1 - d4) / d6;
            let Some(t5) = acos_clamped(c5) else { continue };
            let c5 = c5.clamp(-1.0, 1.0);
            let s5_abs = (1.0 - c5 * c5).sqrt();
            // θ6: the third row of R16 = Rz(θ234)Rx(π/2)Rz(θ5)Rx(−π/2)Rz(θ6) is
            // (s5·c6, −s5·s6, c5), i.e. z1·x6 = s5c6 and z1·y6 = −s5s6.
            let zx = xa.x * s1 - xa.y * c1;
            let zy = ya.x * s1 - ya.y * c1;
            for (t5, s5) in [(t5, s5_abs), (-t5, -s5_abs)] {
                let (t6, s6, c6) = if s5.abs() < WRIST_SINGULAR {
                    let (s6, c6) = theta6_hint.sin_cos();
                    (theta6_hint, s6, c6)
                } else {
                    let (y, x) = (-zy / s5, zx / s5);
                    let n = x.hypot(y);
                    (y.atan2(x), y / n, x / n)
                };
                // Frame 4 in base: T04 = T06 · (A5·A6)⁻¹, which works out to
                // p04 = p + d5 (s6 X + c6 Y) − d6 Z and x4 = c5c6 X − c5s6 Y − s5 Z
                // (X, Y, Z the columns of R06). Joints 2–4 are planar in frame 1:
                // p14 = (a2c2 + a3c23, a2s2 + a3s23, ·), and x4 in frame 1 is
                // (c234, s234, 0).
                let p04 = p + (xa * s6 + ya * c6) * d5 - za * d6;
                let x4 = xa * (c5 * c6) - ya * (c5 * s6) - za * s5;
                let (px, py) = (c1 * p04.x + s1 * p04.y, p04.z - d1);
                let c3 = (px * px + py * py - a2 * a2 - a3 * a3) / (2.0 * a2 * a3);
                let Some(t3) = acos_clamped(c3) else { continue };
                let s3_abs = (1.0 - c3.clamp(-1.0, 1.0).powi(2)).sqrt();
                let t234 = x4.z.atan2(c1 * x4.x + s1 * x4.y);
                let base = py.atan2(px);
                for (t3, s3) in [(t3, s3_abs), (-t3, -s3_abs)] {
                    let t2 = base - (a3 * s3).atan2(a2 + a3 * c3);
                    let t4 = t234 - t2 - t3;
                    out.push([wrap(t1), wrap(t2), t3, wrap(t4), t5, wrap(t6)]);
                }
            }
        }
        out
    }
}

/// Joint limits of the arm, radians.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointLimits {
    pub lower: Joints,
    pub upper: Joints,
}

impl JointLimits {
    pub fn contains(&self, q: &Joints) -> bool {
        (0..6).all(|i| q[i] >= self.lower[i] && q[i] <= self.upper[i])
    }

    /// Moves each angle by whole turns to the representative within limits closest
    /// to `reference[i]`; `None` if some joint has no representative within limits.
    pub fn unwrap_near(&self, q: &Joints, reference: &Joints) -> Option<Joints> {
        let mut out = *q;
        for i in 0..6 {
            let (lo, hi) = (self.lower[i], self.upper[i]);
            // Common case: already within limits and within half a turn of the reference.
            if q[i] >= lo && q[i] <= hi && (q[i] - reference[i]).abs() <= PI {
                continue;
            }
            // The turn count k that puts q + 2πk nearest the reference...
            let k = ((reference[i] - q[i]) / TAU).round();
            let mut best: Option<f64> = None;
            // ...or its neighbours, when that one leaves the limits.
            for dk in [0.0, -1.0, 1.0, -2.0, 2.0] {
                let v = q[i] + (k + dk) * TAU;
                if v >= lo
                    && v <= hi
                    && best.is_none_or(|b| (v - reference[i]).abs() < (b - reference[i]).abs())
                {
                    best = Some(v);
                }
            }
            out[i] = best?;
        }
        Some(out)
    }
}

/// Squared joint-space distance, the metric for "nearest to a seed".
#[inline]
pub fn joint_distance2(a: &Joints, b: &Joints) -> f64 {
    (0..6).map(|i| (a[i] - b[i]).powi(2)).sum()
}

/// Which side of its singular plane the wrist is on: the sign of sin(wrist 2).
/// The two IK branches of one shoulder and elbow differ in it; a joint path
/// between them turns wrist 2 through 0 or π, swinging the hand over.
#[inline]
pub fn wrist_side(q: &Joints) -> bool {
    q[4].sin() >= 0.0
}

/// The largest change of any joint between `a` and `b`, radians.
pub fn max_joint_change(a: &Joints, b: &Joints) -> f64 {
    (0..6).map(|i| (a[i] - b[i]).abs()).fold(0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;

    const UR3: UrDh = UrDh { d1: 0.1519, a2: -0.24365, a3: -0.21325, d4: 0.11235, d5: 0.08535, d6: 0.0819 };

    #[test]
    fn zero_configuration_matches_the_dh_table() {
        // At q = 0 the arm is stretched along −x of base: tool0 at
        // (a2 + a3, −(d4 + d6), d1 − d5).
        let t = UrKinematics::new(&UR3).forward(&[0.0; 6]);
        let p = t.translation.vector;
        let expect = Vec3::new(UR3.a2 + UR3.a3, -(UR3.d4 + UR3.d6), UR3.d1 - UR3.d5);
        assert!((p - expect).norm() < 1e-12, "{p:?}");
    }

    #[test]
    fn written_out_forward_equals_the_literal_dh_product() {
        let k = UrKinematics::new(&UR3);
        for n in 0..200 {
            let q: Joints = std::array::from_fn(|i| ((n * 7 + i * 13) as f64 * 0.731).sin() * 3.0);
            let mut t = Iso::identity();
            for i in 0..6 {
                t *= dh(q[i], k.d[i], k.a[i], ALPHA[i]);
            }
            let f = k.forward(&q);
            assert!((f.translation.vector - t.translation.vector).norm() < 1e-14);
            assert!(f.rotation.angle_to(&t.rotation) < 1e-12);
        }
    }

    #[test]
    fn inverse_contains_the_configuration_it_came_from() {
        let k = UrKinematics::new(&UR3);
        let q = [0.3, -1.1, 1.4, -0.6, 1.2, -2.0];
        let sols = k.inverse(&k.forward(&q), 0.0);
        assert_eq!(sols.len, 8);
        assert!(sols.as_slice().iter().any(|s| joint_distance2(s, &q) < 1e-18));
    }

    /// The eight branches at one tool pose split four and four by wrist side:
    /// for each of the two shoulder pan angles, two elbows with the wrist on
    /// each side. (The two sides of one shoulder are wrist 2 = ±acos(…), so
    /// they turn through 0 or π into each other.)
    #[test]
    fn each_shoulder_reaches_a_pose_with_the_wrist_on_either_side() {
        let k = UrKinematics::new(&UR3);
        let mut checked = 0;
        for n in 0..50 {
            let q: Joints = std::array::from_fn(|i| ((n * 5 + i * 11) as f64 * 0.917).sin() * 2.5);
            let target = k.forward(&q);
            let sols = k.inverse(&target, 0.0);
            if sols.len != 8 {
                continue;
            }
            let mut shoulders: Vec<(f64, Vec<bool>)> = Vec::new();
            for s in sols.as_slice() {
                let f = k.forward(s);
                assert!((f.translation.vector - target.translation.vector).norm() < 1e-9);
                assert!(f.rotation.angle_to(&target.rotation) < 1e-9);
                let pan = |a: f64| (s[0] - a).sin().abs() < 1e-9 && (s[0] - a).cos() > 0.0;
                match shoulders.iter_mut().find(|(a, _)| pan(*a)) {
                    Some((_, sides)) => sides.push(wrist_side(s)),
                    None => shoulders.push((s[0], vec![wrist_side(s)])),
                }
            }
            assert_eq!(shoulders.len(), 2, "configuration {q:?}");
            for (_, sides) in &shoulders {
                let mut sides = sides.clone();
                sides.sort_unstable();
                assert_eq!(sides, [false, false, true, true], "configuration {q:?}");
            }
            checked += 1;
        }
        assert!(checked > 30, "{checked} poses with eight branches");
    }

    #[test]
    fn unwrap_respects_limits_and_picks_nearest_turn() {
        let lim = JointLimits { lower: [-TAU; 6], upper: [TAU; 6] };
        let q = [3.0, 0.0, 0.0, 0.0, 0.0, -3.0];
        let near = lim.unwrap_near(&q, &[-3.0, 0.0, 0.0, 0.0, 0.0, 3.0]).unwrap();
        assert!((near[0] - (3.0 - TAU)).abs() < 1e-12);
        assert!((near[5] - (TAU - 3.0)).abs() < 1e-12);
        let tight = JointLimits { lower: [-1.0; 6], upper: [1.0; 6] };
        assert!(tight.unwrap_near(&q, &[0.0; 6]).is_none());
    }
}
