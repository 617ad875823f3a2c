//! The mechanics of holding, sliding and drooping a long object in a two-finger
//! grasp with its far end on the table: **the one authority** that the graph (which
//! edges exist) and the motion level (what it executes, re-checked along the path)
//! both ask, for every kind of edge.
//!
//! Symbols: `m` object mass, `W = m g`, `F` grip force (each pad presses with
//! `F`), `μ_p` pad friction, `γ` pad torsional friction (m: the torque one pad
//! resists about its normal per newton of normal force), `μ_t` the object–table
//! friction coefficient, `s` the cell's safety factor (`[mechanics] safety`,
//! default 2: pad friction and torsion are estimates, so every check holds with
//! the capacity divided or the resisting torque multiplied by `s`).
//!
//! * **Gravity torque about the jaw axis** `ŷ` at grasp point `G`, any pose:
//!   `τ_g = ((p_com − p_G) × W) · ŷ` ([`gravity_torque`]). The paper's Eq. 1
//!   ([`paper_eq1`]) is the same torque for its parametrisation, per pad.
//! * **Soft-finger capacities** of the two pads: torsional `τ_max = 2 γ F`,
//!   tangential `f_max = 2 μ_p F` ([`Grip`]), combined on the elliptic limit
//!   surface `(f_t / f_max)² + (τ_n / τ_max)² ≤ 1`; a moment about an axis in the
//!   pad plane is carried by the pads' pressure shifting across them, up to
//!   `F · a` with `a` the pad's width (flat pads, opposite shifts on the two).
//! * **Holds** (a lifted transfer, [`Mechanics::holds_lifted_anywhere`]): at full
//!   force, `W · |p_com − p_G| · s ≤ 2 γ F_max` (the whole lever: any orientation
//!   on the way), `W s ≤ 2 μ_p F_max`, and object + gripper within the payload.
//!   The stick holds by grasps within 0.26 m of its COM; no duck-board grasp holds.
//! * **Droops** ([`Mechanics::droop_force`]), in the vertical plane through the
//!   table contact `C` (origin) and the grasp point `G = (G_x, G_z)`, COM at
//!   horizontal `x_m`, the pads slipping at `τ_f` against the in-hand rotation and
//!   the contact sliding with `μ_t`:
//!   - *up* (G rises, C slides towards G): `N = (W (G_x − x_m) − τ_f) / (G_x + μ_t G_z)`;
//!     it droops only while `N > 0`;
//!   - *down* (G descends, C slides away): `N = (W (G_x − x_m) + τ_f) / (G_x − μ_t G_z)`,
//!     jamming once `tan θ ≥ 1/μ_t` (kept below `jam_margin` of it).
//!
//!   A droop is valid at soft force `F` when it still droops with pads `s` times
//!   stiffer (`τ_f = s · 2γF`: `N` above `droop_margin · W`, so the far end keeps
//!   touching the table) and the pads still carry the hand's share
//!   `H = |(μ_t N, W − N)|` with `s` to spare at either torsion (`2γF / s` and
//!   `s · 2γF`): `s H ≤ 2 μ_p F`. The softest such `F` in the cell's soft range is
//!   the droop's commanded force (softer droops more surely). Also the jaw axis
//!   must be within `max_jaw_tilt_deg` of horizontal.
//! * **Slides, tilted slides and pivots** ([`Mechanics::slide_check`]): the table
//!   carries `N` (all the weight when the object lies flat; with one end on the
//!   table, the share that needs no torque from the hand about the jaw axis), and
//!   drags `μ_t N` in the *worst* horizontal direction (36 directions tried). The
//!   firm grip must carry the resulting wrench about `G` (gravity, table normal
//!   and drag) within its capacities divided by `s`, and the hand's vertical share
//!   must be within the payload.
//! * **Transition criterion** (Eq. 2, and Eq. 3 with its bracket put right): with
//!   `l = |C G|` and `θ` the angle of the line `C → G` above the table, changing the
//!   in-hand angle by `Δ` moves `G` up by `l (sin(θ+Δ) − sin θ)` or down by
//!   `l (sin θ − sin(θ−Δ))` ([`droop_height_change`]). These are exact only with
//!   that `θ` and `l`, not the object axis' angle and length along it.
//!
//! `μ_t` is the object–table pair's coefficient (`objects[].table_friction`, by
//! default the larger of the two surface figures): friction resists every motion
//! the planner makes in contact (drag, droop-up load, jamming), so a larger
//! coefficient is the conservative side; the smaller of the two is not.

use serde::{Deserialize, Serialize};

use crate::cell::{Cell, ObjectSection, ShapeSpec};
use crate::grasp::Grasp;
use crate::math::{Pt3, Rot, Vec3};

/// Standard gravity, m/s².
pub const G: f64 = 9.81;

/// `((p_com − p_grasp) × m g) · ŷ`: gravity's torque about the jaw axis through
/// the grasp point (world frame, z up), N·m. Positive is a right-handed rotation
/// about `jaw`.
pub fn gravity_torque(com: &Pt3, grasp: &Pt3, jaw: &Vec3, mass: f64) -> f64 {
    (com - grasp).cross(&Vec3::new(0.0, 0.0, -mass * G)).dot(jaw)
}

/// The paper's Eq. 1 as printed: gravity torque per pad for a gripper inclined by
/// `theta` with the object at angle `phi` to it, COM at `com_from_ee` along the
/// object from the end effector and `ee_length` of end effector.
pub fn paper_eq1(mass: f64, theta: f64, phi: f64, com_from_ee: f64, ee_length: f64) -> f64 {
    let w = mass * G / 2.0;
    w * theta.sin() * phi.sin() * (com_from_ee * phi.sin())
        + w * theta.sin() * phi.cos() * (ee_length + com_from_ee * phi.cos())
}

/// Eq. 2 (`up`) and Eq. 3 corrected (`down`): the grasp point's height change that
/// turns the line contact→grasp from `theta` by `delta` (radians; `l` metres).
pub fn droop_height_change(l: f64, theta: f64, delta: f64, up: bool) -> f64 {
    if up { l * ((theta + delta).sin() - theta.sin()) } else { l * (theta.sin() - (theta - delta).sin()) }
}

/// The paper's Eq. 3 exactly as printed, `l [sin(θ − sin(θ − Δ))]`, kept to show
/// how far the misplaced bracket is from the geometry.
pub fn paper_eq3_as_printed(l: f64, theta: f64, delta: f64) -> f64 {
    l * (theta - (theta - delta).sin()).sin()
}

/// The torsional friction per newton of grip (m) of grasp `g`'s pads on
/// `object`, the mean of its two pads. On a flat face of a box a flat pad
/// presses with its whole patch, the pad rectangle clipped to the face: under
/// uniform pressure the patch resists `μ_p r̄` per newton, `r̄` the mean distance
/// of the patch from its centroid (11.6 mm for a whole 22 × 37.5 mm pad). On
/// curved surfaces and meshes: the cell's `pad_torsional_friction`, an estimate
/// for a small patch (see the cell file).
pub fn pad_torsion(cell: &Cell, object: &ObjectSection, g: &Grasp) -> f64 {
    let gr = &cell.spec.gripper;
    let ShapeSpec::Box { size } = object.shape else { return gr.pad_torsional_friction };
    let tcp = g.object_from_tcp();
    let (along_x, along_z) = (tcp.rotation * Vec3::x(), tcp.rotation * Vec3::z());
    let [a, b] = gr.pad_size;
    let (nu, nv) = (12, 20);
    let per_pad = |side: f64, normal: &Vec3| {
        // The face this pad presses on: the box axis of the contact normal.
        let axis = (0..3).max_by(|&i, &j| normal[i].abs().total_cmp(&normal[j].abs())).expect("three axes");
        let centre = tcp * Pt3::new(0.0, side * g.width / 2.0, 0.0);
        let patch: Vec<Pt3> = (0..nu)
            .flat_map(|i| (0..nv).map(move |j| (i, j)))
            .map(|(i, j)| {
                let cell = |k: usize, n: usize| (k as f64 + 0.5) / n as f64 - 0.5;
                let (u, v) = (a * cell(i, nu), b * cell(j, nv));
                centre + along_x * u + along_z * v
            })
            .filter(|q| (0..3).all(|k| k == axis || q[k].abs() <= size[k] / 2.0 + 1e-9))
            .collect();
        if patch.len() < 2 {
            return gr.pad_torsional_friction;
        }
        let c = patch.iter().fold(Vec3::zeros(), |acc, q| acc + q.coords) / patch.len() as f64;
        let mean = patch.iter().map(|q| (q.coords - c).norm()).sum::<f64>() / patch.len() as f64;
        gr.pad_friction * mean
    };
    let normals = g.normals.map(Vec3::from);
    0.5 * (per_pad(-1.0, &normals[0]) + per_pad(1.0, &normals[1]))
}

/// Grip capacities at one grip force.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grip {
    pub force: f64,
    pub pad_friction: f64,
    pub torsional_friction: f64,
}

impl Grip {
    /// Torque both pads resist about the jaw axis before slipping, N·m.
    pub fn torsional_capacity(&self) -> f64 {
        2.0 * self.torsional_friction * self.force
    }
    /// Force both pads transmit along their faces before slipping, N.
    pub fn tangential_capacity(&self) -> f64 {
        2.0 * self.pad_friction * self.force
    }
}

/// Settings of the mechanical model that are not properties of the cell.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MechanicsSettings {
    /// Largest tilt of the jaw axis from horizontal for drooping, degrees.
    pub max_jaw_tilt_deg: f64,
    /// Drooping down must keep `tan θ` below `jam_margin / μ_t`.
    pub jam_margin: f64,
    /// Drooping up must keep the table load `N` above this share of the weight.
    pub droop_margin: f64,
    /// Soft forces a droop may be commanded at are tried in steps of this, N.
    pub force_step: f64,
}

impl Default for MechanicsSettings {
    fn default() -> Self {
        MechanicsSettings { max_jaw_tilt_deg: 10.0, jam_margin: 0.9, droop_margin: 0.02, force_step: 1.0 }
    }
}

/// Forces during one instant of constrained drooping.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DroopState {
    /// Table normal force, N (the table's share of the weight).
    pub table_load: f64,
    /// Vertical force the hand carries, N (`m g − N`).
    pub hand_load: f64,
    /// Magnitude of the force the pads transmit, N.
    pub hand_force: f64,
}

/// One instant of a droop in its vertical plane: the grasp point at `(gx, gz)`
/// from the table contact, the COM at horizontal `xm`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DroopSample {
    pub gx: f64,
    pub gz: f64,
    pub xm: f64,
}

impl DroopSample {
    /// The sample of world points: table contact, grasp point, COM. `None` when
    /// the grasp point is straight above the contact (no vertical plane).
    pub fn at(contact: &Pt3, grasp: &Pt3, com: &Pt3) -> Option<DroopSample> {
        let h = Vec3::new(grasp.x - contact.x, grasp.y - contact.y, 0.0).try_normalize(1e-9)?;
        Some(DroopSample {
            gx: (grasp - contact).dot(&h),
            gz: grasp.z - contact.z,
            xm: (com - contact).dot(&h),
        })
    }

    /// Angle of the line contact → grasp above the table, radians.
    pub fn theta(&self) -> f64 {
        self.gz.atan2(self.gx)
    }
}

/// Why the mechanics refuse a motion: what a failure explanation quotes.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MechanicsFailure {
    #[error(
        "the pads would not let it droop at {theta_deg:.0}°: the gravity lever leaves {load:.2} N on the table with \
         pads {safety}× stiffer than estimated at {force:.0} N"
    )]
    WouldNotDroop { theta_deg: f64, load: f64, force: f64, safety: f64 },
    #[error("drooping down jams at {theta_deg:.0}° (limit {limit_deg:.0}°)")]
    Jams { theta_deg: f64, limit_deg: f64 },
    #[error(
        "the soft grip slips out at {theta_deg:.0}°: {need:.1} N to carry, {capacity:.1} N at {force:.0} N"
    )]
    SlipsOut { theta_deg: f64, need: f64, capacity: f64, force: f64 },
    #[error("the jaw axis is tilted {tilt_deg:.1}° from horizontal (at most {limit_deg:.0}° to droop)")]
    JawTilted { tilt_deg: f64, limit_deg: f64 },
    #[error("the firm grip slips while sliding: {utilisation:.2}× its capacity with the safety factor")]
    SlideSlips { utilisation: f64 },
    #[error("the arm would carry {load:.2} kg, beyond its {payload:.2} kg payload")]
    Payload { load: f64, payload: f64 },
    #[error(
        "the grip cannot hold it lifted: {torque:.2} N·m about the jaws × {safety}, {capacity:.2} N·m capacity"
    )]
    WouldNotHold { torque: f64, capacity: f64, safety: f64 },
}

/// The mechanics of one object in one cell.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mechanics {
    pub mass: f64,
    pub gripper_mass: f64,
    pub payload: f64,
    /// The object–table pair's friction coefficient.
    pub table_friction: f64,
    /// Loads × `safety` ≤ capacities.
    pub safety: f64,
    /// The pad's `[width along TCP x, length along TCP z]`, m: the levers of the
    /// pads' pressure.
    pub pad_size: [f64; 2],
    /// The firm grip (full force).
    pub firm: Grip,
    /// The soft forces a droop may be commanded at, N.
    pub soft_range: [f64; 2],
    pub settings: MechanicsSettings,
}

impl Mechanics {
    pub fn new(cell: &Cell, object: &ObjectSection, settings: MechanicsSettings) -> Mechanics {
        let g = &cell.spec.gripper;
        let m = &cell.spec.mechanics;
        Mechanics {
            mass: object.mass,
            gripper_mass: g.mass,
            payload: cell.spec.robot.payload,
            table_friction: cell.table_friction(object),
            safety: m.safety,
            pad_size: g.pad_size,
            firm: Grip {
                force: g.grip_force[1],
                pad_friction: g.pad_friction,
                torsional_friction: g.pad_torsional_friction,
            },
            soft_range: m.soft_force.unwrap_or(g.grip_force),
            settings,
        }
    }

    /// The grip at force `force` with pads of torsional friction `gamma` (m per
    /// newton: [`pad_torsion`] of the grasp).
    pub fn grip(&self, force: f64, gamma: f64) -> Grip {
        Grip { force, torsional_friction: gamma, ..self.firm }
    }

    /// Weight, N.
    pub fn weight(&self) -> f64 {
        self.mass * G
    }

    /// Whether the arm may carry the object at all.
    pub fn within_payload(&self) -> bool {
        self.mass + self.gripper_mass <= self.payload
    }

    /// Whether a firm grasp at `grasp` with jaw axis `jaw` holds the object lifted
    /// at this orientation (no drooping, no slipping), with the safety factor.
    pub fn holds_lifted(
        &self,
        com: &Pt3,
        grasp: &Pt3,
        jaw: &Vec3,
        gamma: f64,
    ) -> Result<(), MechanicsFailure> {
        self.holds_with_torque(gravity_torque(com, grasp, jaw, self.mass).abs(), gamma)
    }

    /// Whether a firm grasp holds the object lifted at *any* orientation (the
    /// whole lever): the test of a graph's lift and place edges.
    pub fn holds_lifted_anywhere(&self, com: &Pt3, grasp: &Pt3, gamma: f64) -> Result<(), MechanicsFailure> {
        self.holds_with_torque(self.weight() * (com - grasp).norm(), gamma)
    }

    fn holds_with_torque(&self, torque: f64, gamma: f64) -> Result<(), MechanicsFailure> {
        let firm = self.grip(self.firm.force, gamma);
        if !self.within_payload() {
            return Err(MechanicsFailure::Payload {
                load: self.mass + self.gripper_mass,
                payload: self.payload,
            });
        }
        let s = self.safety;
        if torque * s > firm.torsional_capacity() || self.weight() * s > firm.tangential_capacity() {
            return Err(MechanicsFailure::WouldNotHold {
                torque,
                capacity: firm.torsional_capacity(),
                safety: s,
            });
        }
        Ok(())
    }

    /// Whether a soft grasp at force `force` droops when lifted free (gravity
    /// beats the pads).
    pub fn droops_free(&self, com: &Pt3, grasp: &Pt3, jaw: &Vec3, force: f64, gamma: f64) -> bool {
        gravity_torque(com, grasp, jaw, self.mass).abs() > self.grip(force, gamma).torsional_capacity()
    }

    /// Whether the jaw axis is level enough for drooping.
    pub fn jaw_level(&self, jaw: &Vec3) -> Result<(), MechanicsFailure> {
        let limit = self.settings.max_jaw_tilt_deg;
        if jaw.z.abs() <= limit.to_radians().sin() {
            Ok(())
        } else {
            Err(MechanicsFailure::JawTilted { tilt_deg: jaw.z.abs().asin().to_degrees(), limit_deg: limit })
        }
    }

    /// The forces of drooping `up` or down at one instant with the pads resisting
    /// the in-hand turn with torque `resisting`. `None` when the motion is
    /// impossible there: down past the jamming angle, or a table load `N ≤ 0`.
    pub fn droop_state(&self, p: &DroopSample, up: bool, resisting: f64) -> Option<DroopState> {
        let (w, mu) = (self.weight(), self.table_friction);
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

    /// Whether drooping through `samples` works at soft force `force`, with the
    /// safety factor (see the module documentation).
    pub fn droop_at(
        &self,
        samples: &[DroopSample],
        up: bool,
        force: f64,
        gamma: f64,
    ) -> Result<(), MechanicsFailure> {
        let (s, w) = (self.safety, self.weight());
        let grip = self.grip(force, gamma);
        let tau = grip.torsional_capacity();
        let jam = (self.settings.jam_margin / self.table_friction).atan();
        for p in samples {
            let theta_deg = p.theta().to_degrees();
            if !up && p.theta() >= jam {
                return Err(MechanicsFailure::Jams { theta_deg, limit_deg: jam.to_degrees() });
            }
            let stiff = self.droop_state(p, up, s * tau);
            let load = stiff.map_or(0.0, |d| d.table_load);
            if up && load <= self.settings.droop_margin * w {
                return Err(MechanicsFailure::WouldNotDroop { theta_deg, load, force, safety: s });
            }
            for state in [stiff, self.droop_state(p, up, tau / s)] {
                let Some(state) = state else {
                    return Err(MechanicsFailure::WouldNotDroop { theta_deg, load: 0.0, force, safety: s });
                };
                if s * state.hand_force > grip.tangential_capacity() {
                    return Err(MechanicsFailure::SlipsOut {
                        theta_deg,
                        need: s * state.hand_force,
                        capacity: grip.tangential_capacity(),
                        force,
                    });
                }
                let carried = state.hand_load.max(0.0) / G + self.gripper_mass;
                if carried > self.payload {
                    return Err(MechanicsFailure::Payload { load: carried, payload: self.payload });
                }
            }
        }
        Ok(())
    }

    /// The softest force in the soft range at which drooping through `samples`
    /// works ([`Mechanics::droop_at`]); else why the softest fails.
    pub fn droop_force(
        &self,
        samples: &[DroopSample],
        up: bool,
        gamma: f64,
    ) -> Result<f64, MechanicsFailure> {
        let [lo, hi] = self.soft_range;
        let step = self.settings.force_step.max(1e-3);
        let mut first = None;
        let mut f = lo;
        while f <= hi + 1e-9 {
            match self.droop_at(samples, up, f, gamma) {
                Ok(()) => return Ok(f),
                // A jam does not depend on the force; going up, stiffer pads only
                // make "would not droop" worse (going down a larger force raises
                // the table's load, so the search goes on).
                Err(e @ MechanicsFailure::Jams { .. }) => return Err(first.unwrap_or(e)),
                Err(e @ MechanicsFailure::WouldNotDroop { .. }) if up => return Err(first.unwrap_or(e)),
                Err(e) => {
                    first.get_or_insert(e);
                }
            }
            f += step;
        }
        Err(first.expect("the soft range is not empty"))
    }

    /// Whether a whole droop of a straight object from line angle `theta0` to
    /// `theta1` (contact→grasp distance `l`, COM at distance `d` along the same
    /// line), checked at `steps + 1` angles, works at some soft force.
    pub fn droop_possible(&self, l: f64, d: f64, theta0: f64, theta1: f64, steps: usize) -> bool {
        let samples: Vec<DroopSample> = (0..=steps)
            .map(|k| {
                let t = theta0 + (theta1 - theta0) * k as f64 / steps.max(1) as f64;
                DroopSample { gx: l * t.cos(), gz: l * t.sin(), xm: d * t.cos() }
            })
            .collect();
        self.droop_force(&samples, theta1 > theta0, self.firm.torsional_friction).is_ok()
    }

    /// Whether the firm grip at `grasp` (TCP orientation `tcp`: jaw axis its y)
    /// slides the object with
    /// its COM at `com` over the table with the safety factor. `contact`: the
    /// object's lowest point; `flat`: it lies on a face (the table then carries
    /// all of it, the pressure centred under the COM), else it rests on one end.
    pub fn slide_check(
        &self,
        grasp: &Pt3,
        tcp: &Rot,
        com: &Pt3,
        contact: &Pt3,
        flat: bool,
        gamma: f64,
    ) -> Result<(), MechanicsFailure> {
        let (pad_x, jaw, pad_z) = (tcp * Vec3::x(), tcp * Vec3::y(), tcp * Vec3::z());
        let jaw = &jaw;
        let w = self.weight();
        let (c, n) = if flat {
            (Pt3::new(com.x, com.y, contact.z), w)
        } else {
            // The share that needs no hand torque about the jaw axis: the
            // moments about it of gravity and of N ẑ at the contact cancel.
            let arm_n = (contact - grasp).cross(&Vec3::z()).dot(jaw);
            let arm_w = (com - grasp).cross(&Vec3::z()).dot(jaw);
            let n = if arm_n.abs() > 1e-9 { (w * arm_w / arm_n).clamp(0.0, w) } else { w };
            (*contact, n)
        };
        let carried = (w - n) / G + self.gripper_mass;
        if carried > self.payload {
            return Err(MechanicsFailure::Payload { load: carried, payload: self.payload });
        }
        let s = self.safety;
        let firm = self.grip(self.firm.force, gamma);
        let (f_max, t_max) = (firm.tangential_capacity(), firm.torsional_capacity());
        // A moment about the pad's x is carried by the pressure shifting along its
        // length (z), one about its z by shifting across its width (x).
        let [width, length] = self.pad_size;
        let (tilt_x, tilt_z) = (self.firm.force * length, self.firm.force * width);
        let mut worst: f64 = 0.0;
        for k in 0..36 {
            let phi = k as f64 * std::f64::consts::TAU / 36.0;
            let drag = Vec3::new(phi.cos(), phi.sin(), 0.0) * (self.table_friction * n);
            let force = Vec3::new(0.0, 0.0, n - w) + drag;
            let moment =
                (com - grasp).cross(&Vec3::new(0.0, 0.0, -w)) + (c - grasp).cross(&(Vec3::z() * n + drag));
            let f_t = (force - jaw * force.dot(jaw)).norm();
            let m_n = moment.dot(jaw);
            let u = s * (f_t / f_max).hypot(m_n / t_max);
            let tilt = s * (moment.dot(&pad_x) / tilt_x).hypot(moment.dot(&pad_z) / tilt_z);
            worst = worst.max(u).max(tilt);
        }
        if worst > 1.0 { Err(MechanicsFailure::SlideSlips { utilisation: worst }) } else { Ok(()) }
    }
}

#[cfg(test)]
mod tests;
