//! The mechanics of holding, sliding and drooping a long object in a two-finger
//! grasp with its far end on the table: **the one authority** that the graph (which
//! edges exist) and the motion level (what it executes, re-checked along the path)
//! both ask, for every kind of edge.
//!
//! Symbols: `m` object mass, `W = m g`, `F` grip force (each pad presses with
//! `F`), `μ_p` pad friction, `r` the pads' torsion lever ([`contact`]: between
//! the uniform-pressure figure and the cap of the pads' real contact), `μ_t` the
//! object–table friction coefficient.
//!
//! **Every criterion holds at its worst corner** of the cell's box of uncertain
//! figures ([`uncertainty`], `[mechanics.uncertainty]`), with `min_margin` of its
//! capacity to spare: its [`Margin`] is `1 − demand / capacity` there. With the box
//! collapsed ([`Uncertainty::NOMINAL`]) the same checks are the nominal ones.
//!
//! * **Gravity torque about the jaw axis** `ŷ` at grasp point `G`, any pose:
//!   `τ_g = ((p_com − p_G) × W) · ŷ` ([`gravity_torque`]). The paper's Eq. 1
//!   ([`paper_eq1`]) is the same torque for its parametrisation, per pad.
//! * **Soft-finger capacities** of the two pads: torsional `τ_max = 2 μ_p F r`,
//!   tangential `f_max = 2 μ_p F`, combined on the elliptic limit surface
//!   `(f_t / f_max)² + (τ_n / τ_max)² ≤ 1`; a moment about an axis in the pad plane
//!   is carried by the pads' pressure shifting across their contact, up to `2 F e`
//!   with `e` the contact's half extent across that axis (a face: half the pad; a
//!   cylinder's line: its rubber strip).
//! * **Holds lifted** ([`Mechanics::hold_margin`]): at the weakest grip (least
//!   `μ_p`, `F`, `r`; most mass), the gravity and inertial load `m (g + a)` times
//!   the whole lever within `τ_max`, the load within `f_max`, object + gripper
//!   within the payload.
//! * **Droops** ([`drooping`]), in the vertical plane through the table contact
//!   `C` (origin) and the grasp point `G = (G_x, G_z)`, COM at horizontal `x_m`,
//!   the pads slipping at `τ` against the in-hand rotation and the contact sliding
//!   with `μ_t`:
//!   - *up* (G rises, C slides towards G): `N = (W (G_x − x_m) − τ) / (G_x + μ_t G_z)`;
//!     it droops while `τ < W (G_x − x_m)`: checked at the stiffest pads;
//!   - *down* (G descends, C slides away): `N = (W (G_x − x_m) + τ) / (G_x − μ_t G_z)`,
//!     jamming once `μ_t tan θ ≥ 1`: checked at the most table friction;
//!   - at every corner the pads carry the hand's share `H = |(μ_t N, W − N)|`
//!     within `2 μ_p F`, and the arm within its payload.
//!
//!   The soft force is chosen within the soft range to maximise the worst margin.
//!   The jaw axis must be within `max_jaw_tilt_deg` of horizontal.
//! * **Slides, tilted slides and pivots** ([`Mechanics::slide_assess`]): the table
//!   carries `N` (all the weight when the object lies flat; with one end on the
//!   table, the share that needs no torque from the hand about the jaw axis), and
//!   drags `μ_t N` in the *worst* horizontal direction (36 directions tried). The
//!   firm grip's weakest corner must carry the resulting wrench about `G`.
//! * **Transition criterion** (Eq. 2, and Eq. 3 with its bracket put right): with
//!   `l = |C G|` and `θ` the angle of the line `C → G` above the table, changing the
//!   in-hand angle by `Δ` moves `G` up by `l (sin(θ+Δ) − sin θ)` or down by
//!   `l (sin θ − sin(θ−Δ))` ([`droop_height_change`]). These are exact only with
//!   that `θ` and `l`, not the object axis' angle and length along it.

pub mod contact;
pub mod drooping;
pub mod uncertainty;

use serde::{Deserialize, Serialize};

use crate::cell::{Cell, ObjectSection};
use crate::math::{Pt3, Rot, Vec3};
pub use contact::{PadContact, PadTorsion};
pub use drooping::{DroopForce, DroopSample, DroopState};
pub use uncertainty::{Corner, Criterion, Margin, Uncertainty};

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

/// Settings of the mechanical model that are not properties of the cell.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MechanicsSettings {
    /// Largest tilt of the jaw axis from horizontal for drooping, degrees.
    pub max_jaw_tilt_deg: f64,
    /// Soft forces a droop may be commanded at are tried in steps of this, N.
    pub force_step: f64,
    /// The acceleration a lifted transfer may give the object, m/s², on top of
    /// gravity: the motion's timing keeps the held object's within it.
    pub transfer_acceleration: f64,
}

impl Default for MechanicsSettings {
    fn default() -> Self {
        MechanicsSettings { max_jaw_tilt_deg: 10.0, force_step: 1.0, transfer_acceleration: 2.0 }
    }
}

/// Why the mechanics refuse a motion: what a failure explanation quotes. Each names
/// the corner of the uncertainty box it fails at.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MechanicsFailure {
    #[error(
        "a droop needs {pads:.2} N·m of gravity torque about the jaws to turn the pads at their stiffest \
         ({force:.0} N commanded, {theta_deg:.0}°); the grasp gives {gravity:.2} N·m: the far end would lift"
    )]
    WouldNotDroop { theta_deg: f64, gravity: f64, pads: f64, force: f64 },
    #[error(
        "drooping down at {theta_deg:.0}° the object would tip towards the hand: the pads resist {pads:.2} N·m \
         at their weakest ({force:.0} N commanded), {need:.2} N·m needed"
    )]
    Tips { theta_deg: f64, pads: f64, need: f64, force: f64 },
    #[error(
        "drooping down jams at {theta_deg:.0}° at the highest table friction {mu:.2} (limit {limit_deg:.0}°)"
    )]
    Jams { theta_deg: f64, limit_deg: f64, mu: f64 },
    #[error(
        "the soft grip slips out at {theta_deg:.0}°: {need:.1} N to carry, {capacity:.1} N at the weakest corner \
         ({force:.0} N commanded)"
    )]
    SlipsOut { theta_deg: f64, need: f64, capacity: f64, force: f64 },
    #[error("the jaw axis is tilted {tilt_deg:.1}° from horizontal (at most {limit_deg:.0}° to droop)")]
    JawTilted { tilt_deg: f64, limit_deg: f64 },
    #[error("the firm grip slips while sliding: {utilisation:.2}× its capacity at the weakest corner")]
    SlideSlips { utilisation: f64 },
    #[error("the arm would carry {load:.2} kg, beyond its {payload:.2} kg payload")]
    Payload { load: f64, payload: f64 },
    #[error(
        "the grip cannot hold it lifted: {torque:.2} N·m about the jaws, {capacity:.2} N·m capacity at the weakest \
         corner"
    )]
    WouldNotHold { torque: f64, capacity: f64 },
    #[error("{why} (margin {margin:.2} at the worst corner, {floor:.2} required)")]
    Marginal { why: Box<MechanicsFailure>, margin: f64, floor: f64 },
}

/// The mechanics of one object in one cell, over one box of uncertain figures.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mechanics {
    pub mass: f64,
    pub gripper_mass: f64,
    pub payload: f64,
    /// The object–table pair's nominal friction coefficient.
    pub table_friction: f64,
    /// The pads' nominal friction on the object.
    pub pad_friction: f64,
    /// The pad's `[width along TCP x, length along TCP z]`, m: the levers of the
    /// pads' pressure.
    pub pad_size: [f64; 2],
    /// The firm grip's commanded force (full force), N.
    pub firm_force: f64,
    /// The soft forces a droop may be commanded at, N.
    pub soft_range: [f64; 2],
    /// The box every criterion must hold over.
    pub uncertainty: Uncertainty,
    /// The share of its capacity each criterion keeps to spare at its worst corner.
    pub min_margin: f64,
    pub settings: MechanicsSettings,
}

/// A criterion's margin, and why it fails when it does.
pub type Assessed = (Margin, Option<MechanicsFailure>);

impl Mechanics {
    /// The cell's mechanics of `object` over the cell's uncertainty box.
    pub fn new(cell: &Cell, object: &ObjectSection, settings: MechanicsSettings) -> Mechanics {
        let g = &cell.spec.gripper;
        let m = &cell.spec.mechanics;
        Mechanics {
            mass: object.mass,
            gripper_mass: g.mass,
            payload: cell.spec.robot.payload,
            table_friction: cell.table_friction(object),
            pad_friction: g.pad_friction,
            pad_size: g.pad_size,
            firm_force: g.grip_force[1],
            soft_range: m.soft_force.unwrap_or(g.grip_force),
            uncertainty: m.uncertainty,
            min_margin: m.min_margin,
            settings,
        }
    }

    /// The same mechanics at the nominal figures only (no box).
    pub fn nominal(&self) -> Mechanics {
        Mechanics { uncertainty: Uncertainty::NOMINAL, ..*self }
    }

    /// Weight at the nominal mass, N.
    pub fn weight(&self) -> f64 {
        self.mass * G
    }

    /// The pads' torsion lever at a corner: the cap when stiff, else the low end of
    /// the uniform-pressure figure (both the uniform figure at the nominal point).
    pub fn torsion_lever(&self, t: &PadTorsion, c: &Corner) -> f64 {
        let u = &self.uncertainty;
        if c.stiff_torsion && !u.is_nominal() { t.cap } else { u.pad_torsion_low * t.uniform }
    }

    /// An assessment against the floor: its margin, or why it falls short.
    pub fn judge(&self, (margin, why): Assessed) -> Result<Margin, MechanicsFailure> {
        if margin.value >= self.min_margin {
            return Ok(margin);
        }
        let why = why.expect("a margin below the floor has its failure");
        Err(if margin.value < 0.0 {
            why
        } else {
            MechanicsFailure::Marginal { why: Box::new(why), margin: margin.value, floor: self.min_margin }
        })
    }

    /// Whether a firm grasp holds the object lifted at *any* orientation (the whole
    /// `lever` from the grasp point to the COM, m) at the weakest grip, with the
    /// transfer's acceleration on top of gravity.
    pub fn hold_margin(&self, lever: f64, torsion: &PadTorsion) -> Result<Margin, MechanicsFailure> {
        self.judge(self.hold_assess(lever, torsion, self.settings.transfer_acceleration))
    }

    /// [`Mechanics::hold_margin`]'s margin, with acceleration `accel` (m/s²).
    pub fn hold_assess(&self, lever: f64, torsion: &PadTorsion, accel: f64) -> Assessed {
        let c = self.uncertainty.weakest_grip();
        let load_kg = self.mass * c.mass + self.gripper_mass;
        let payload = Margin { value: 1.0 - load_kg / self.payload, criterion: Criterion::Payload };
        let load = self.mass * c.mass * (G + accel);
        let (mu, f) = (self.pad_friction * c.pad_friction, self.firm_force * c.grip_force);
        let capacity = 2.0 * mu * f * self.torsion_lever(torsion, &c);
        let torque = load * lever;
        let use_ = (torque / capacity).max(load / (2.0 * mu * f));
        let hold = Margin { value: 1.0 - use_, criterion: Criterion::LiftedHold };
        if payload.value < hold.value {
            (payload, Some(MechanicsFailure::Payload { load: load_kg, payload: self.payload }))
        } else {
            (hold, Some(MechanicsFailure::WouldNotHold { torque, capacity }))
        }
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

    /// Whether the firm grip at `grasp` (TCP orientation `tcp`: jaw axis its y)
    /// slides the object with its COM at `com` over the table, at the weakest grip
    /// and the most and least table friction. `contact`: the object's lowest point;
    /// `flat`: it lies on a face (the table then carries all of it, the pressure
    /// centred under the COM), else it rests on one end.
    ///
    /// Why one grip corner: every capacity (tangential, torsion, tilt) grows with
    /// `μ_p`, `F` and `r`, and every load is proportional to the weight, so the
    /// least grip and the most mass are worst; the drag's direction is swept, and
    /// both table frictions are tried because the table's share shifts with it.
    /// Judged by [`Mechanics::judge`] (as `World::slide_mechanics` does).
    pub fn slide_assess(
        &self,
        grasp: &Pt3,
        tcp: &Rot,
        com: &Pt3,
        contact: &Pt3,
        flat: bool,
        torsion: &PadTorsion,
    ) -> Assessed {
        let (pad_x, jaw, pad_z) = (tcp * Vec3::x(), tcp * Vec3::y(), tcp * Vec3::z());
        let jaw = &jaw;
        let weakest = self.uncertainty.weakest_grip();
        let w = self.weight() * weakest.mass;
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
        let payload = Margin { value: 1.0 - carried / self.payload, criterion: Criterion::Payload };
        let force = self.firm_force * weakest.grip_force;
        let mu_p = self.pad_friction * weakest.pad_friction;
        let (f_max, t_max) = (2.0 * mu_p * force, 2.0 * mu_p * force * self.torsion_lever(torsion, &weakest));
        // A moment about the pad's x is carried by the pressure shifting along z
        // across the contact, one about its z by shifting along x: as far as the
        // contact reaches, the pad's length for a face, the rubber strip across a
        // cylinder's line.
        let (tilt_x, tilt_z) = (2.0 * force * torsion.extent[1], 2.0 * force * torsion.extent[0]);
        let mut worst: f64 = 0.0;
        for mu_t in self.uncertainty.table_friction.map(|k| k * self.table_friction) {
            for k in 0..36 {
                let phi = k as f64 * std::f64::consts::TAU / 36.0;
                let drag = Vec3::new(phi.cos(), phi.sin(), 0.0) * (mu_t * n);
                let f = Vec3::new(0.0, 0.0, n - w) + drag;
                let moment = (com - grasp).cross(&Vec3::new(0.0, 0.0, -w))
                    + (c - grasp).cross(&(Vec3::z() * n + drag));
                let f_t = (f - jaw * f.dot(jaw)).norm();
                let u = (f_t / f_max).hypot(moment.dot(jaw) / t_max);
                let tilt = (moment.dot(&pad_x) / tilt_x).hypot(moment.dot(&pad_z) / tilt_z);
                worst = worst.max(u).max(tilt);
            }
        }
        let slide = Margin { value: 1.0 - worst, criterion: Criterion::FirmSlide };
        if payload.value < slide.value {
            (payload, Some(MechanicsFailure::Payload { load: carried, payload: self.payload }))
        } else {
            (slide, Some(MechanicsFailure::SlideSlips { utilisation: worst }))
        }
    }
}

#[cfg(test)]
mod tests;
