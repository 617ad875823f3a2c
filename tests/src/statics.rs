//! Quasi-static checks written from first principles, independent of the
//! planner's `mechanics` module, so that tests hold the planner to physics rather
//! than to its own predicates. Vector form in the world frame (z up), moments
//! about the jaw axis through the grasp point; the planner writes the same
//! balance as 2D formulas in the object's vertical plane.

use repose_planner::Cell;
use repose_planner::math::{Pt3, Vec3};

pub const G: f64 = 9.81;

/// The object's and the cell's figures that the statics need, and the box of
/// their uncertainty (`[mechanics.uncertainty]`, read from the cell file's fields).
#[derive(Debug, Clone)]
pub struct Figures {
    pub weight: f64,
    /// Object–table friction coefficient.
    pub mu_table: f64,
    pub mu_pad: f64,
    pub force_range: [f64; 2],
    pub payload: f64,
    pub mass: f64,
    pub gripper_mass: f64,
    /// `[low, high]` factors of the box.
    pub pad_friction_box: [f64; 2],
    pub force_box: [f64; 2],
    pub table_friction_box: [f64; 2],
    pub mass_box: [f64; 2],
    /// The weakest torsion lever, × the uniform-pressure figure.
    pub torsion_low: f64,
    pub min_margin: f64,
    pub shape: repose_planner::cell::ShapeSpec,
    pub pad_size: [f64; 2],
    pub compliance: f64,
}

impl Figures {
    /// Read straight from the cell file's fields (the pair's friction coefficient
    /// is the object's own when given, else the larger surface figure).
    pub fn of(cell: &Cell, object: &str) -> Figures {
        let o = cell.object(object).expect("object in the cell");
        let s = &cell.spec;
        let u = &s.mechanics.uncertainty;
        Figures {
            weight: o.mass * G,
            mu_table: o.table_friction.unwrap_or(o.friction.max(s.table.friction)),
            mu_pad: s.gripper.pad_friction,
            force_range: s.gripper.grip_force,
            payload: s.robot.payload,
            mass: o.mass,
            gripper_mass: s.gripper.mass,
            pad_friction_box: u.pad_friction,
            force_box: u.grip_force,
            table_friction_box: u.table_friction,
            mass_box: u.mass,
            torsion_low: u.pad_torsion_low,
            min_margin: s.mechanics.min_margin,
            shape: o.shape.clone(),
            pad_size: s.gripper.pad_size,
            compliance: s.gripper.pad_compliance,
        }
    }

    /// The pads' torsion levers `(uniform, cap)` of a hand at `object_from_tcp`
    /// (object frame) closed to `width`, by this module's own sampling: a cylinder's
    /// axis sampled every 0.05 mm and kept where it lies over the pad (a line; the
    /// cap adds the rubber's strip, `√(2 R δ)`), a box's face sampled on a 0.5 mm
    /// grid over the pad.
    pub fn torsion(&self, object_from_tcp: &repose_planner::math::Iso, width: f64) -> (f64, f64) {
        use repose_planner::cell::ShapeSpec;
        let tcp_from_object = object_from_tcp.inverse();
        let [hw, hl] = self.pad_size.map(|x| x / 2.0);
        let on_pad = |p: &Pt3| p.x.abs() <= hw && p.z.abs() <= hl;
        match &self.shape {
            ShapeSpec::Cylinder { radius, length } => {
                let step = 5e-5;
                let n = (length / step) as i64;
                let inside: Vec<f64> = (0..=n)
                    .map(|k| -length / 2.0 + k as f64 * step)
                    .filter(|&x| on_pad(&(tcp_from_object * Pt3::new(x, 0.0, 0.0))))
                    .collect();
                let axis = tcp_from_object.rotation * Vec3::x();
                let l = (inside.len().max(1) - 1) as f64 * step * axis.x.hypot(axis.z);
                (l / 4.0, (l / 2.0).hypot((2.0 * radius * self.compliance).sqrt()))
            }
            ShapeSpec::Box { size } => {
                let jaw = object_from_tcp.rotation * Vec3::y();
                let k = (0..3).max_by(|&i, &j| jaw[i].abs().total_cmp(&jaw[j].abs())).unwrap();
                let mut sums = (0.0, 0.0);
                for side in [-1.0, 1.0] {
                    let step = 5e-4;
                    let pts: Vec<(f64, f64)> = (0..=(2.0 * hw / step) as i64)
                        .flat_map(|i| (0..=(2.0 * hl / step) as i64).map(move |j| (i, j)))
                        .map(|(i, j)| (-hw + (i as f64 + 0.5) * step, -hl + (j as f64 + 0.5) * step))
                        .filter(|&(u, v)| u.abs() <= hw && v.abs() <= hl)
                        .filter(|&(u, v)| {
                            let q = object_from_tcp * Pt3::new(u, side * width / 2.0, v);
                            (0..3).all(|i| i == k || q[i].abs() <= size[i] / 2.0)
                        })
                        .collect();
                    let n = pts.len() as f64;
                    let c = pts.iter().fold((0.0, 0.0), |a, p| (a.0 + p.0 / n, a.1 + p.1 / n));
                    let d = |p: &(f64, f64)| (p.0 - c.0).hypot(p.1 - c.1);
                    sums.0 += pts.iter().map(d).sum::<f64>() / n / 2.0;
                    sums.1 += pts.iter().map(d).fold(0.0, f64::max) / 2.0;
                }
                sums
            }
            _ => panic!("the statics know cylinders and boxes"),
        }
    }

    /// The stiffest the pads resist a soft grip's turn at commanded `force` over the
    /// box, N·m: the most pad friction and force, all pressure at the rim.
    pub fn stiffest_torque(&self, cap: f64, force: f64) -> f64 {
        2.0 * self.mu_pad * self.pad_friction_box[1] * force * self.force_box[1] * cap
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
    /// orientation at the weakest corner of the box (least pad friction, force and
    /// torsion, the heaviest object) with `accel` m/s² on top of gravity: the whole
    /// lever. `uniform`: the pads' uniform-pressure torsion lever.
    pub fn holds_lifted(&self, com: &Pt3, grasp: &Pt3, uniform: f64, accel: f64) -> bool {
        let f = self.force_range[1] * self.force_box[0];
        let mu = self.mu_pad * self.pad_friction_box[0];
        let mass = self.mass * self.mass_box[1];
        let load = mass * (G + accel);
        let lever = (com - grasp).norm();
        mass + self.gripper_mass <= self.payload
            && load * lever <= 2.0 * mu * f * self.torsion_low * uniform
            && load <= 2.0 * mu * f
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
