//! Quasi-static checks written from first principles, independent of the
//! planner's `mechanics` module, so that tests hold the planner to physics rather
//! than to its own predicates. Vector form in the world frame (z up), moments
//! about the jaw axis through the grasp point; the planner writes the same
//! balance as 2D formulas in the object's vertical plane.

use repose_planner::Cell;
use repose_planner::math::{Pt3, Vec3};

pub const G: f64 = 9.81;

/// The object's and the cell's figures that the statics need.
#[derive(Debug, Clone, Copy)]
pub struct Figures {
    pub weight: f64,
    /// Object–table friction coefficient.
    pub mu_table: f64,
    pub mu_pad: f64,
    /// Torsional friction of one pad per newton, m.
    pub gamma: f64,
    pub force_range: [f64; 2],
    pub safety: f64,
    pub payload: f64,
    pub mass: f64,
    pub gripper_mass: f64,
    /// The most torsional friction per newton the pads can have on this object:
    /// on a box's flat face the whole pad patch, `μ_p` times the pad rectangle's
    /// mean radius (closed form); on a cylinder the cell's estimate.
    pub gamma_max: f64,
}

impl Figures {
    /// Read straight from the cell file's fields (the pair's friction coefficient
    /// is the object's own when given, else the larger surface figure).
    pub fn of(cell: &Cell, object: &str) -> Figures {
        let o = cell.object(object).expect("object in the cell");
        let s = &cell.spec;
        let [a, b] = s.gripper.pad_size.map(|x| x / 2.0);
        let d = a.hypot(b);
        let mean_radius = (2.0 * a * b * d + a.powi(3) * ((b + d) / a).ln() + b.powi(3) * ((a + d) / b).ln())
            / (6.0 * a * b);
        let gamma_max = match o.shape {
            repose_planner::cell::ShapeSpec::Box { .. } => s.gripper.pad_friction * mean_radius,
            _ => s.gripper.pad_torsional_friction,
        };
        Figures {
            gamma_max,
            weight: o.mass * G,
            mu_table: o.table_friction.unwrap_or(o.friction.max(s.table.friction)),
            mu_pad: s.gripper.pad_friction,
            gamma: s.gripper.pad_torsional_friction,
            force_range: s.gripper.grip_force,
            safety: s.mechanics.safety,
            payload: s.robot.payload,
            mass: o.mass,
            gripper_mass: s.gripper.mass,
        }
    }

    /// The table's normal force while the object turns in hand about the jaw axis
    /// `jaw` through `grasp`, its lowest point `contact` on the table sliding
    /// (towards the hand when `up`, away when down), the pads resisting the turn
    /// with `resisting` N·m. Moments about the jaw axis balance:
    /// `M_gravity + N ((C − G) × (ẑ + μ f̂)) · â + τ_pads = 0`.
    pub fn droop_table_load(
        &self,
        contact: &Pt3,
        grasp: &Pt3,
        com: &Pt3,
        jaw: &Vec3,
        up: bool,
        resisting: f64,
    ) -> f64 {
        let toward_hand = Vec3::new(grasp.x - contact.x, grasp.y - contact.y, 0.0).normalize();
        // Friction on the object opposes the contact's sliding.
        let friction_dir = if up { -toward_hand } else { toward_hand };
        let m_gravity = (com - grasp).cross(&Vec3::new(0.0, 0.0, -self.weight)).dot(jaw);
        let m_unit_n = (contact - grasp).cross(&(Vec3::z() + friction_dir * self.mu_table)).dot(jaw);
        // Up, the object turns in hand the way gravity turns it (its far end
        // falls relative to the hand); down, the other way. The pads oppose it.
        let sense = m_gravity.signum() * if up { 1.0 } else { -1.0 };
        let pads = -sense * resisting;
        -(m_gravity + pads) / m_unit_n
    }

    /// Whether a firm grip at full force holds the object lifted at any
    /// orientation with the safety factor: the whole lever.
    pub fn holds_lifted(&self, com: &Pt3, grasp: &Pt3) -> bool {
        let f = self.force_range[1];
        let lever = (com - grasp).norm();
        self.mass + self.gripper_mass <= self.payload
            && self.weight * lever * self.safety <= 2.0 * self.gamma * f
            && self.weight * self.safety <= 2.0 * self.mu_pad * f
    }
}

/// Where an object with one end on the table touches it: its lowest point, and
/// where several points are lowest (an edge or a face on the table) the one
/// farthest from the grasp point `grasp` (the pivot a droop turns about).
/// Candidates are the shape's extreme points (a box's corners, a cylinder's end
/// rims at their lowest), from the cell's numbers.
pub fn table_contact(
    shape: &repose_planner::cell::ShapeSpec,
    pose: &repose_planner::math::Iso,
    grasp: &Pt3,
) -> Pt3 {
    use repose_planner::cell::ShapeSpec;
    let candidates: Vec<Pt3> = match shape {
        ShapeSpec::Box { size } => (0..8)
            .map(|k| {
                let s = |i: usize| if k >> i & 1 == 1 { 0.5 } else { -0.5 };
                pose * Pt3::new(s(0) * size[0], s(1) * size[1], s(2) * size[2])
            })
            .collect(),
        ShapeSpec::Cylinder { radius, length } => [-0.5, 0.5]
            .into_iter()
            .map(|e| {
                // The rim's lowest point: the end centre, then radius along the
                // downward direction projected onto the end's plane.
                let axis = pose.rotation * Vec3::x();
                let down = -Vec3::z() + axis * axis.z;
                let down = down.try_normalize(1e-12).unwrap_or_else(Vec3::zeros);
                pose * Pt3::new(e * length, 0.0, 0.0) + down * *radius
            })
            .collect(),
        _ => panic!("the statics know primitives only"),
    };
    let low = candidates.iter().map(|p| p.z).fold(f64::INFINITY, f64::min);
    let flat = |p: &Pt3| Vec3::new(p.x - grasp.x, p.y - grasp.y, 0.0).norm();
    *candidates
        .iter()
        .filter(|p| p.z <= low + 1e-6)
        .max_by(|a, b| flat(a).total_cmp(&flat(b)))
        .expect("a shape has extreme points")
}
