//! The mechanics of holding, sliding and drooping a long object in a soft
//! two-finger grasp with its far end on the table. One module, so that the graph
//! (which edges exist) and the motion level (how the object moves) agree.
//!
//! Symbols: `m` object mass, `g = 9.81 m/s²`, `F` grip force (per pad, the pads
//! squeeze with `F` each), `μ_p` pad friction, `γ` pad torsional friction (m: the
//! torque one pad resists about its normal per newton of normal force), `μ_t`
//! table friction.
//!
//! * **Gravity torque about the jaw axis** `ŷ` at grasp point `G`, any pose:
//!   `τ_g = ((p_com − p_G) × m·g) · ŷ` ([`gravity_torque`]). The paper's Eq. 1
//!   ([`paper_eq1`]) is the same torque for its parametrisation, per pad.
//! * **Soft-finger capacities** of the two pads: torsional `τ_max = 2 γ F`
//!   ([`Grip::torsional_capacity`]), tangential `f_max = 2 μ_p F`.
//! * **Will hold** (a lifted transfer): `|τ_g| · s ≤ 2 γ F_max` and
//!   `m g · s ≤ 2 μ_p F_max`, with safety factor `s`, and the payload `m + m_gripper`
//!   within the arm's rating ([`Mechanics::holds_lifted`]).
//! * **Constrained drooping** in the vertical plane of the object: table contact
//!   `C` at the origin, grasp point `G = (G_x, G_z)` with `G_x > 0` towards the
//!   hand, COM at horizontal position `x_m`. Moments about `G` with the hand torque
//!   at its slipping value `τ_f = 2 γ F_soft` opposing the in-hand rotation, and
//!   the table's sliding friction `μ_t N` opposing the contact's motion:
//!   - *up* (G rises, the object droops, C slides towards G):
//!     `N = (m g (G_x − x_m) − τ_f) / (G_x + μ_t G_z)`; it droops only if `N > 0`,
//!     i.e. the gravity lever beats the pads (stalls as `θ → 90°`, and never starts
//!     with the grasp within `τ_f / m g` of the COM);
//!   - *down* (G descends, the table pushes the object back, C slides away):
//!     `N = (m g (G_x − x_m) + τ_f) / (G_x − μ_t G_z)`; it jams when
//!     `G_x ≤ μ_t G_z`, i.e. `tan θ ≥ 1 / μ_t`.
//!   The hand carries `H = (μ_t N ∓, m g − N)`, which the pads must transmit.
//! * **Transition criterion** (Eq. 2, and Eq. 3 with its bracket put right): with
//!   `l = |C G|` and `θ` the angle of the line `C → G` above the table, changing the
//!   in-hand angle by `Δ` moves `G` up by `l (sin(θ+Δ) − sin θ)` or down by
//!   `l (sin θ − sin(θ−Δ))` ([`droop_height_change`]). These are exact only with
//!   that `θ` and `l`, not the object axis' angle and length along it.
//! * Drooping needs the jaw axis near horizontal: `|ŷ · ẑ| ≤ sin(max_jaw_tilt)`.

use serde::{Deserialize, Serialize};

use crate::cell::{Cell, ObjectSection};
use crate::math::{Pt3, Vec3};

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

/// Settings of the mechanical model.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MechanicsSettings {
    /// Safety factor on holding (torque and weight) in lifted transfers: 2, since
    /// pad friction and torsional friction are estimates good to some 30 %.
    pub hold_safety: f64,
    /// Grip force during drooping, N (the gripper's minimum: the softest grip).
    pub droop_force: f64,
    /// Largest tilt of the jaw axis from horizontal for drooping, degrees.
    pub max_jaw_tilt_deg: f64,
    /// Drooping down must keep `tan θ` below `jam_margin / μ_t`.
    pub jam_margin: f64,
    /// Drooping up must keep the table load `N` above this share of the weight.
    pub droop_margin: f64,
}

impl Default for MechanicsSettings {
    fn default() -> Self {
        MechanicsSettings {
            hold_safety: 2.0,
            droop_force: 20.0,
            max_jaw_tilt_deg: 10.0,
            jam_margin: 0.9,
            droop_margin: 0.02,
        }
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

/// The mechanics of one object in one cell.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mechanics {
    pub mass: f64,
    pub gripper_mass: f64,
    pub payload: f64,
    pub table_friction: f64,
    pub soft: Grip,
    pub firm: Grip,
    pub settings: MechanicsSettings,
}

impl Mechanics {
    pub fn new(cell: &Cell, object: &ObjectSection, settings: MechanicsSettings) -> Mechanics {
        let g = &cell.spec.gripper;
        let grip = |force| Grip {
            force,
            pad_friction: g.pad_friction,
            torsional_friction: g.pad_torsional_friction,
        };
        Mechanics {
            mass: object.mass,
            gripper_mass: g.mass,
            payload: cell.spec.robot.payload,
            // Sliding friction between the object and the table: the smaller surface
            // coefficient of the two (a common, conservative choice).
            table_friction: cell.spec.table.friction.min(object.friction),
            soft: grip(settings.droop_force.max(g.grip_force[0])),
            firm: grip(g.grip_force[1]),
            settings,
        }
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
    /// (no drooping, no slipping), with the safety factor.
    pub fn holds_lifted(&self, com: &Pt3, grasp: &Pt3, jaw: &Vec3) -> bool {
        let s = self.settings.hold_safety;
        self.within_payload()
            && gravity_torque(com, grasp, jaw, self.mass).abs() * s <= self.firm.torsional_capacity()
            && self.weight() * s <= self.firm.tangential_capacity()
    }

    /// Whether a soft grasp droops when lifted free (gravity beats the pads).
    pub fn droops_free(&self, com: &Pt3, grasp: &Pt3, jaw: &Vec3) -> bool {
        gravity_torque(com, grasp, jaw, self.mass).abs() > self.soft.torsional_capacity()
    }

    /// Whether the jaw axis is level enough for drooping.
    pub fn jaw_level(&self, jaw: &Vec3) -> bool {
        jaw.z.abs() <= self.settings.max_jaw_tilt_deg.to_radians().sin()
    }

    /// The forces of drooping `up` or down at one instant, in the object's vertical
    /// plane: grasp at `(gx, gz)` from the table contact, COM at horizontal `xm`.
    /// `None` when the motion is impossible there: up without enough gravity lever
    /// (the far end would lift off), down past the jamming angle.
    pub fn droop_state(&self, gx: f64, gz: f64, xm: f64, up: bool) -> Option<DroopState> {
        let (w, mu, tf) = (self.weight(), self.table_friction, self.soft.torsional_capacity());
        let n = if up {
            (w * (gx - xm) - tf) / (gx + mu * gz)
        } else {
            if gx <= mu * gz / self.settings.jam_margin {
                return None;
            }
            (w * (gx - xm) + tf) / (gx - mu * gz)
        };
        if !(n > self.settings.droop_margin * w) {
            return None;
        }
        let hand_load = w - n;
        let hand_force = hand_load.hypot(mu * n);
        (hand_force <= self.soft.tangential_capacity()).then_some(DroopState {
            table_load: n,
            hand_load,
            hand_force,
        })
    }

    /// Whether a whole droop from line angle `theta0` to `theta1` (contact→grasp
    /// distance `l`, COM at distance `d` along the same line from the contact — for
    /// a straight object the COM's horizontal position is `d cos θ`) is possible,
    /// checked at `steps + 1` angles.
    pub fn droop_possible(&self, l: f64, d: f64, theta0: f64, theta1: f64, steps: usize) -> bool {
        let up = theta1 > theta0;
        (0..=steps).all(|k| {
            let t = theta0 + (theta1 - theta0) * k as f64 / steps.max(1) as f64;
            self.droop_state(l * t.cos(), l * t.sin(), d * t.cos(), up).is_some()
        })
    }

    /// Whether sliding the object on the table with a firm grasp is within the
    /// pads' tangential capacity (the table carries the weight; the hand drags).
    pub fn slide_possible(&self) -> bool {
        self.table_friction * self.weight() * self.settings.hold_safety <= self.firm.tangential_capacity()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stick() -> Mechanics {
        let cell = Cell::builtin();
        let o = cell.object("stick").unwrap().clone();
        Mechanics::new(&cell, &o, MechanicsSettings::default())
    }

    #[test]
    fn vector_torque_is_weight_times_horizontal_lever() {
        // COM 0.3 m from the grasp along x, jaw along y: τ = m g 0.3 about +y... sign:
        // (0.3,0,0) × (0,0,−mg) = (0, 0.3 mg, 0).
        let t = gravity_torque(&Pt3::new(0.3, 0.0, 0.1), &Pt3::origin(), &Vec3::y(), 0.28);
        assert!((t - 0.3 * 0.28 * G).abs() < 1e-12);
        // About an axis along the lever: no torque.
        assert!(gravity_torque(&Pt3::new(0.3, 0.0, 0.0), &Pt3::origin(), &Vec3::x(), 0.28).abs() < 1e-12);
    }

    #[test]
    fn eq1_per_pad_matches_the_vector_form_for_a_straight_grasp() {
        // φ = 0, no end-effector length: Eq. 1 is half of m g L sin θ.
        let (m, l, th) = (0.28, 0.3, 0.7f64);
        let vector =
            gravity_torque(&Pt3::new(l * th.sin(), 0.0, -l * th.cos()), &Pt3::origin(), &Vec3::y(), m);
        assert!((2.0 * paper_eq1(m, th, 0.0, l, 0.0) - vector).abs() < 1e-12);
    }

    #[test]
    fn eq2_and_eq3_are_the_geometry_and_the_printed_eq3_is_not() {
        // Line contact→grasp of length l at θ: raising it to θ + Δ lifts the grasp
        // by exactly l(sin(θ+Δ) − sin θ).
        let (l, th, d) = (0.5f64, 20f64.to_radians(), 30f64.to_radians());
        let up = droop_height_change(l, th, d, true);
        assert!((up - (l * (th + d).sin() - l * th.sin())).abs() < 1e-15);
        let down = droop_height_change(l, th + d, d, false);
        assert!((down - up).abs() < 1e-15, "down from θ+Δ undoes up from θ");
        assert!((paper_eq3_as_printed(l, th + d, d) - down).abs() > 0.01);
    }

    #[test]
    fn axis_angle_and_length_are_off_by_millimetres_on_the_stick() {
        // The stick (r 16 mm) rests on the rim of its end; grasp on the axis 0.6 m
        // along it. From 20° to 50° of axis pitch, Eq. 2 with the axis angle and
        // the along-axis length misses the true rise of the grasp point.
        let (r, s) = (0.016f64, 0.6f64);
        let (a0, a1) = (20f64.to_radians(), 50f64.to_radians());
        // Grasp point height above the table for axis pitch a (contact at the rim).
        let height = |a: f64| s * a.sin() + r * a.cos();
        let truth = height(a1) - height(a0);
        let naive = droop_height_change(s, a0, a1 - a0, true);
        let (l, t0) = ((s * s + r * r).sqrt(), a0 + (r / s).atan());
        let exact = droop_height_change(l, t0, a1 - a0, true);
        assert!((exact - truth).abs() < 1e-12);
        assert!((naive - truth).abs() > 0.004, "naive error {:.4} m", naive - truth);
    }

    #[test]
    fn drooping_up_needs_lever_and_stalls_high_down_jams() {
        let m = stick();
        // Grasp near the COM: no droop.
        assert!(!m.droop_possible(0.35, 0.328, 0.3, 0.5, 8));
        // Grasp at the far end: droops up from 20° to 50°.
        assert!(m.droop_possible(0.63, 0.328, 20f64.to_radians(), 50f64.to_radians(), 8));
        // ...but stalls before 90°.
        let stall = (0..900)
            .map(|k| k as f64 * 0.1f64.to_radians())
            .find(|&t| m.droop_state(0.63 * t.cos(), 0.63 * t.sin(), 0.328 * t.cos(), true).is_none())
            .unwrap();
        assert!(
            stall.to_degrees() > 60.0 && stall.to_degrees() < 89.0,
            "stalls at {:.1}°",
            stall.to_degrees()
        );
        // Down jams once tan θ exceeds 1/μ_t (μ_t 0.4: 68.2°).
        let jam = (1f64 / m.table_friction).atan();
        assert!(
            m.droop_state(
                0.63 * (jam - 0.1).cos(),
                0.63 * (jam - 0.1).sin(),
                0.328 * (jam - 0.1).cos(),
                false
            )
            .is_some()
        );
        assert!(
            m.droop_state(
                0.63 * (jam + 0.01).cos(),
                0.63 * (jam + 0.01).sin(),
                0.328 * (jam + 0.01).cos(),
                false
            )
            .is_none()
        );
    }

    #[test]
    fn holding_depends_on_the_lever() {
        let m = stick();
        let jaw = Vec3::y();
        // Near the COM: holds firmly, and a soft grasp does not droop.
        assert!(m.holds_lifted(&Pt3::new(0.02, 0.0, 0.0), &Pt3::origin(), &jaw));
        assert!(!m.droops_free(&Pt3::new(0.02, 0.0, 0.0), &Pt3::origin(), &jaw));
        // At the end, horizontal: 0.82 N·m × 2 (safety) against 1.41 N·m firm
        // capacity does not hold; 0.1 m from the COM (0.27 N·m) does; a soft grip
        // (0.12 N·m) droops at the end.
        assert!(!m.holds_lifted(&Pt3::new(0.30, 0.0, 0.0), &Pt3::origin(), &jaw));
        assert!(m.holds_lifted(&Pt3::new(0.10, 0.0, 0.0), &Pt3::origin(), &jaw));
        assert!(m.droops_free(&Pt3::new(0.30, 0.0, 0.0), &Pt3::origin(), &jaw));
        // The duck-board held at an end does not hold.
        let cell = Cell::builtin();
        let board = Mechanics::new(&cell, cell.object("duckboard").unwrap(), MechanicsSettings::default());
        assert!(!board.holds_lifted(&Pt3::new(0.35, 0.0, 0.0), &Pt3::origin(), &jaw));
        assert!(board.slide_possible() && m.slide_possible());
    }
}
