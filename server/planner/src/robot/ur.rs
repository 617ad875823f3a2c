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

use nalgebra::{Translation3, UnitQuaternion};

use crate::cell::UrDh;
use crate::math::{Iso, Rot, Vec3};

/// Twist angles α_i of the UR DH table.
const ALPHA: [f64; 6] = [FRAC_PI_2, 0.0, 0.0, FRAC_PI_2, -FRAC_PI_2, 0.0];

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

/// The DH link transform `Rz(θ) Tz(d) Tx(a) Rx(α)`.
#[inline]
fn dh(theta: f64, d: f64, a: f64, alpha: f64) -> Iso {
    let (s, c) = theta.sin_cos();
    let rot = UnitQuaternion::from_axis_angle(&Vec3::z_axis(), theta)
        * UnitQuaternion::from_axis_angle(&Vec3::x_axis(), alpha);
    Iso::from_parts(Translation3::new(a * c, a * s, d), rot)
}

#[inline]
fn acos_clamped(x: f64) -> Option<f64> {
    if x.abs() > 1.0 + ACOS_SLACK {
        None
    } else {
        Some(x.clamp(-1.0, 1.0).acos())
    }
}

/// Wraps an angle to (−π, π].
#[inline]
pub fn wrap(a: f64) -> f64 {
    let mut w = a % TAU;
    if w > PI {
        w -= TAU;
    } else if w <= -PI {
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
        UrKinematics {
            d: [dh.d1, 0.0, 0.0, dh.d4, dh.d5, dh.d6],
            a: [0.0, dh.a2, dh.a3, 0.0, 0.0, 0.0],
        }
    }

    /// `tool0` in `base`.
    pub fn forward(&self, q: &Joints) -> Iso {
        let mut t = Iso::identity();
        for i in 0..6 {
            t *= dh(q[i], self.d[i], self.a[i], ALPHA[i]);
        }
        t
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
        let Some(phi) = (if rho > 0.0 {
            acos_clamped(d4 / rho)
        } else {
            None
        }) else {
            return out;
        };
        let psi = p5.y.atan2(p5.x);
        for t1 in [psi + phi + FRAC_PI_2, psi - phi + FRAC_PI_2] {
            let (s1, c1) = t1.sin_cos();
            // θ5: p·z1 = d4 + d6·cos θ5.
            let Some(t5) = acos_clamped((p.x * s1 - p.y * c1 - d4) / d6) else {
                continue;
            };
            for t5 in [t5, -t5] {
                let s5 = t5.sin();
                // θ6: the third row of R16 = Rz(θ234)Rx(π/2)Rz(θ5)Rx(−π/2)Rz(θ6) is
                // (s5·c6, −s5·s6, c5), i.e. z1·x6 = s5c6 and z1·y6 = −s5s6.
                let t6 = if s5.abs() < WRIST_SINGULAR {
                    theta6_hint
                } else {
                    let zx = xa.x * s1 - xa.y * c1;
                    let zy = ya.x * s1 - ya.y * c1;
                    (-zy / s5).atan2(zx / s5)
                };
                // Frame 4 in frame 1: T14 = A1⁻¹ · T06 · A6⁻¹ · A5⁻¹. Joints 2–4 are
                // planar in frame 1: p14 = (a2c2 + a3c23, a2s2 + a3s23, d4).
                let t14 = dh(t1, d1, 0.0, ALPHA[0]).inverse()
                    * target
                    * dh(t6, d6, 0.0, ALPHA[5]).inverse()
                    * dh(t5, d5, 0.0, ALPHA[4]).inverse();
                let p14 = t14.translation.vector;
                let c3 = (p14.x * p14.x + p14.y * p14.y - a2 * a2 - a3 * a3) / (2.0 * a2 * a3);
                let Some(t3) = acos_clamped(c3) else { continue };
                // R14 = Rz(θ234)·Rx(π/2): x4 in frame 1 is (c234, s234, 0).
                let x4 = t14.rotation * Vec3::x();
                let t234 = x4.y.atan2(x4.x);
                for t3 in [t3, -t3] {
                    let t2 = p14.y.atan2(p14.x) - (a3 * t3.sin()).atan2(a2 + a3 * t3.cos());
                    let t4 = t234 - t2 - t3;
                    out.push([wrap(t1), wrap(t2), wrap(t3), wrap(t4), wrap(t5), wrap(t6)]);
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

/// The rotation `Rz(θ)`; used by callers that turn frames about UR joint axes.
pub fn rot_z(theta: f64) -> Rot {
    Rot::from_axis_angle(&Vec3::z_axis(), theta)
}

#[cfg(test)]
mod tests {
    use super::*;

    const UR3: UrDh = UrDh {
        d1: 0.1519,
        a2: -0.24365,
        a3: -0.21325,
        d4: 0.11235,
        d5: 0.08535,
        d6: 0.0819,
    };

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
    fn inverse_contains_the_configuration_it_came_from() {
        let k = UrKinematics::new(&UR3);
        let q = [0.3, -1.1, 1.4, -0.6, 1.2, -2.0];
        let sols = k.inverse(&k.forward(&q), 0.0);
        assert_eq!(sols.len, 8);
        assert!(
            sols.as_slice()
                .iter()
                .any(|s| joint_distance2(s, &q) < 1e-18)
        );
    }

    #[test]
    fn unwrap_respects_limits_and_picks_nearest_turn() {
        let lim = JointLimits {
            lower: [-TAU; 6],
            upper: [TAU; 6],
        };
        let q = [3.0, 0.0, 0.0, 0.0, 0.0, -3.0];
        let near = lim
            .unwrap_near(&q, &[-3.0, 0.0, 0.0, 0.0, 0.0, 3.0])
            .unwrap();
        assert!((near[0] - (3.0 - TAU)).abs() < 1e-12);
        assert!((near[5] - (TAU - 3.0)).abs() < 1e-12);
        let tight = JointLimits {
            lower: [-1.0; 6],
            upper: [1.0; 6],
        };
        assert!(tight.unwrap_near(&q, &[0.0; 6]).is_none());
    }
}
