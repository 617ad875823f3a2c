//! Constrained drooping's statics over the uncertainty box: whether a droop
//! droops, holds, and does not jam at every corner, at every sampled angle, and the
//! soft force that leaves the most margin.
//!
//! Per sample and corner `c` (its `μ_p`, `r`, `F`, `μ_t`, `W`), the pads slip at
//! `τ = 2 μ_p F r` against the in-hand turn and the table carries `N`:
//!
//! * **droops** (up): `1 − τ / (W (G_x − x_m))`, worst at the stiffest pads. Zero is
//!   `N = 0`: the far end leaves the table and the object turns with the hand;
//! * **droops** (down, the COM beyond the grasp): `1 − W (x_m − G_x) / τ`, worst at
//!   the weakest pads: below it the object tips onto the hand's side;
//! * **no jam** (down): `1 − μ_t tan θ`, worst at the most table friction;
//! * **soft hold**: `1 − H / (2 μ_p F)`, `H = |(μ_t N, W − N)|` the hand's share;
//! * **payload**: `1 − (H_z / g + m_gripper) / payload`.
//!
//! The margin of a force is the least over all of them; [`Mechanics::droop_force`]
//! scans the soft range (coarsely, then finely around the best) for the force whose
//! margin is greatest, the softest of those within a hundredth of it. Stiffer pads
//! (more force) droop less surely and hold more surely, so that force is where the
//! two meet.

use super::{Assessed, Corner, Criterion, G, Margin, Mechanics, MechanicsFailure, PadTorsion};
use crate::math::Pt3;

/// Margins this close are equally good ([`Mechanics::droop_best`]).
const TIE: f64 = 0.01;

/// One instant of a droop in its vertical plane: the grasp point at `(gx, gz)`
/// from the table contact, the COM at horizontal `xm`, and the pads' torsion there
/// (it changes with the in-hand angle).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DroopSample {
    pub gx: f64,
    pub gz: f64,
    pub xm: f64,
    pub torsion: PadTorsion,
}

impl DroopSample {
    /// The sample of world points: table contact, grasp point, COM. `None` when
    /// the grasp point is straight above the contact (no vertical plane).
    pub fn at(contact: &Pt3, grasp: &Pt3, com: &Pt3, torsion: PadTorsion) -> Option<DroopSample> {
        let h = crate::math::Vec3::new(grasp.x - contact.x, grasp.y - contact.y, 0.0).try_normalize(1e-9)?;
        Some(DroopSample {
            gx: (grasp - contact).dot(&h),
            gz: grasp.z - contact.z,
            xm: (com - contact).dot(&h),
            torsion,
        })
    }

    /// Angle of the line contact → grasp above the table, radians.
    pub fn theta(&self) -> f64 {
        self.gz.atan2(self.gx)
    }
}

/// Forces during one instant of constrained drooping.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DroopState {
    /// Table normal force, N (the table's share of the weight).
    pub table_load: f64,
    /// Vertical force the hand carries, N (`W − N`).
    pub hand_load: f64,
    /// Magnitude of the force the pads transmit, N.
    pub hand_force: f64,
}

/// The force a droop is commanded at, and its margin over the box there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DroopForce {
    pub force: f64,
    pub margin: Margin,
}

impl Mechanics {
    /// The forces of drooping `up` or down at one instant with weight `w`, table
    /// friction `mu`, the pads resisting the in-hand turn with torque `resisting`.
    /// `None` when the contact would have to pull (`N ≤ 0`) or down past jamming.
    pub fn droop_state(p: &DroopSample, up: bool, w: f64, mu: f64, resisting: f64) -> Option<DroopState> {
        let n = if up {
            (w * (p.gx - p.xm) - resisting) / (p.gx + mu * p.gz)
        } else {
            if p.gx <= mu * p.gz {
                return None;
            }
            (w * (p.gx - p.xm) + resisting) / (p.gx - mu * p.gz)
        };
        (n > 0.0).then(|| {
            let hand_load = w - n;
            DroopState { table_load: n, hand_load, hand_force: hand_load.hypot(mu * n) }
        })
    }

    /// The least margin of drooping through `samples` at commanded force `force`
    /// over the box, and why it fails where it is below zero.
    pub fn droop_margin(&self, samples: &[DroopSample], up: bool, force: f64) -> Assessed {
        let [friction, payload] = self.droop_margins(samples, up, force);
        if payload.0.value < friction.0.value { payload } else { friction }
    }

    /// [`Mechanics::droop_margin`] apart: the friction criteria (droops, soft hold,
    /// no jam), and the payload.
    pub fn droop_margins(&self, samples: &[DroopSample], up: bool, force: f64) -> [Assessed; 2] {
        let all = self.uncertainty.corners();
        let corners = if self.uncertainty.is_nominal() { &all[..1] } else { &all[..] };
        let mut worst: [Assessed; 2] = [(Margin::FREE, None), (Margin::FREE, None)];
        let mut take = |m: Margin, why: &dyn Fn() -> MechanicsFailure| {
            let slot = &mut worst[usize::from(m.criterion == Criterion::Payload)];
            if m.value < slot.0.value {
                *slot = (m, Some(why()));
            }
        };
        for p in samples {
            let theta_deg = p.theta().to_degrees();
            for c in corners {
                self.droop_margin_at(p, c, up, force, theta_deg, &mut take);
            }
        }
        worst
    }

    fn droop_margin_at(
        &self,
        p: &DroopSample,
        c: &Corner,
        up: bool,
        force: f64,
        theta_deg: f64,
        take: &mut impl FnMut(Margin, &dyn Fn() -> MechanicsFailure),
    ) {
        let w = self.weight() * c.mass;
        let mu_t = self.table_friction * c.table_friction;
        let mu_p = self.pad_friction * c.pad_friction;
        let f = force * c.grip_force;
        let tau = 2.0 * mu_p * f * self.torsion_lever(&p.torsion, c);
        let gravity = w * (p.gx - p.xm);
        if up {
            let value = if gravity > 0.0 { 1.0 - tau / gravity } else { -1.0 };
            take(Margin { value, criterion: Criterion::Droops }, &|| MechanicsFailure::WouldNotDroop {
                theta_deg,
                gravity: gravity.max(0.0),
                pads: tau,
                force,
            });
        } else {
            let tan = p.gz / p.gx.max(1e-12);
            take(Margin { value: 1.0 - mu_t * tan, criterion: Criterion::NoJam }, &|| {
                MechanicsFailure::Jams { theta_deg, limit_deg: (1.0 / mu_t).atan().to_degrees(), mu: mu_t }
            });
            if gravity < 0.0 {
                let value = if tau > 0.0 { 1.0 + gravity / tau } else { -1.0 };
                take(Margin { value, criterion: Criterion::Droops }, &|| MechanicsFailure::Tips {
                    theta_deg,
                    pads: tau,
                    need: -gravity,
                    force,
                });
            }
        }
        // Where the table would have to pull, the object turns with the hand
        // instead (the failure above): the hand then carries all of it.
        let lifted = DroopState { table_load: 0.0, hand_load: w, hand_force: w };
        let Some(state) = Mechanics::droop_state(p, up, w, mu_t, tau).or(up.then_some(lifted)) else {
            return;
        };
        let capacity = 2.0 * mu_p * f;
        take(Margin { value: 1.0 - state.hand_force / capacity, criterion: Criterion::SoftHold }, &|| {
            MechanicsFailure::SlipsOut { theta_deg, need: state.hand_force, capacity, force }
        });
        let carried = state.hand_load.max(0.0) / G + self.gripper_mass;
        take(Margin { value: 1.0 - carried / self.payload, criterion: Criterion::Payload }, &|| {
            MechanicsFailure::Payload { load: carried, payload: self.payload }
        });
    }

    /// The soft force in the soft range whose margin over the box is greatest, if
    /// that margin reaches `min_margin`; else why the best force falls short.
    pub fn droop_force(&self, samples: &[DroopSample], up: bool) -> Result<DroopForce, MechanicsFailure> {
        let (force, assessed) = self.droop_best(samples, up);
        self.judge(assessed).map(|margin| DroopForce { force, margin })
    }

    /// The soft force whose margin over the box is greatest, and that margin. The
    /// payload is a floor, not part of what is maximised: the force trades how
    /// surely the object turns against how surely it stays in the jaws.
    pub fn droop_best(&self, samples: &[DroopSample], up: bool) -> (f64, Assessed) {
        let [lo, hi] = self.soft_range;
        let step = self.settings.force_step.max(1e-3);
        let at = |f: f64| {
            let [friction, payload] = self.droop_margins(samples, up, f);
            let score = if payload.0.value >= self.min_margin {
                friction.0.value
            } else {
                friction.0.value.min(payload.0.value) - 2.0
            };
            let assessed = if payload.0.value < friction.0.value { payload } else { friction };
            (f, score, assessed)
        };
        // Scores within a hundredth are a tie, which the softer force wins: a soft
        // grip is what lets the object turn, and it locks the least load into the
        // table contact (a down droop's margin, its jam, does not depend on it).
        let better = |a: (f64, f64, Assessed), b: (f64, f64, Assessed)| {
            if b.1 > a.1 + TIE || (b.1 > a.1 - TIE && b.0 < a.0) { b } else { a }
        };
        // Coarse: ten steps apart (at most 25 forces), then every step around the best.
        let coarse = (step * 10.0).max((hi - lo) / 24.0);
        let n = ((hi - lo) / coarse).ceil().max(0.0) as usize;
        let mut best = at(lo);
        for k in 1..=n {
            best = better(best, at((lo + coarse * k as f64).min(hi)));
        }
        let centre = best.0;
        let fine = (coarse / step).ceil() as i64;
        for k in -fine..=fine {
            let f = centre + step * k as f64;
            if k != 0 && f > lo + 1e-9 && f < hi - 1e-9 {
                best = better(best, at(f));
            }
        }
        (best.0, best.2)
    }

    /// Whether a whole droop of a straight object from line angle `theta0` to
    /// `theta1` (contact→grasp distance `l`, COM at distance `d` along the same
    /// line, pads of torsion `torsion` throughout), checked at `steps + 1` angles,
    /// works at some soft force.
    pub fn droop_possible(
        &self,
        l: f64,
        d: f64,
        (theta0, theta1): (f64, f64),
        steps: usize,
        torsion: PadTorsion,
    ) -> bool {
        let samples: Vec<DroopSample> = (0..=steps)
            .map(|k| {
                let t = theta0 + (theta1 - theta0) * k as f64 / steps.max(1) as f64;
                DroopSample { gx: l * t.cos(), gz: l * t.sin(), xm: d * t.cos(), torsion }
            })
            .collect();
        self.droop_force(&samples, theta1 > theta0).is_ok()
    }
}
