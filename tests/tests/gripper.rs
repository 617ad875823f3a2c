//! The cell's finger boxes and gripper capsule against the official Robotiq 2F-85
//! description, across the stroke.

use repose_planner::math::{Iso, Pt3};
use repose_planner::robot::{Chain, fit};
use repose_tests::{default_cell, shared_assets};

/// Finger links of one side in the official assembly.
const LEFT: [&str; 5] = [
    "left_outer_knuckle",
    "left_outer_finger",
    "left_inner_finger",
    "left_inner_finger_pad",
    "left_inner_knuckle",
];
const RIGHT: [&str; 5] = [
    "right_outer_knuckle",
    "right_outer_finger",
    "right_inner_finger",
    "right_inner_finger_pad",
    "right_inner_knuckle",
];

struct Official {
    chain: Chain,
    tool0: usize,
    finger_var: usize,
}

fn official() -> Official {
    let chain = Chain::load(&shared_assets().join("assembly/ur3_robotiq_2f85.pick.urdf"))
        .expect("official assembly loads");
    let tool0 = chain.link_index("tool0").unwrap();
    let finger_var = chain.variable_index("finger_joint").unwrap();
    Official { chain, tool0, finger_var }
}

impl Official {
    /// Hull points of the links of `side`, in the cell's TCP frame, at finger angle `a`.
    fn points(&self, links: &[&str], a: f64, flange_from_tcp: &Iso) -> Vec<Pt3> {
        let mut q = vec![0.0; self.chain.variables.len()];
        q[self.finger_var] = a;
        let mut poses = Vec::new();
        self.chain.forward(&q, &mut poses);
        let tcp_inv = (poses[self.tool0] * flange_from_tcp).inverse();
        let mut out = Vec::new();
        for l in links {
            let li = self.chain.link_index(l).unwrap();
            let rel = tcp_inv * poses[li];
            out.extend(fit::collision_points(&self.chain, l).unwrap().iter().map(|p| rel * p));
        }
        out
    }

    /// Jaw width at finger angle `a`: the gap between the two pads' inner faces,
    /// along the TCP's y.
    fn width(&self, a: f64, flange_from_tcp: &Iso) -> f64 {
        let l = self.points(&LEFT[3..4], a, flange_from_tcp);
        let r = self.points(&RIGHT[3..4], a, flange_from_tcp);
        let (lmin, lmax) =
            l.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(p.y), b.max(p.y)));
        let (rmin, rmax) =
            r.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(p.y), b.max(p.y)));
        if lmin > 0.0 { lmin - rmax } else { rmin - lmax }
    }
}

/// The `gripper_body` capsule of the project's URDF, in the flange frame.
fn palm_capsule() -> repose_planner::bounding::CapsuleFit {
    let cell = default_cell();
    let chain = Chain::parse(&cell.urdf_text, &cell.label, &cell.urdf_dir).unwrap();
    let link = chain.urdf.links.iter().find(|l| l.name == "gripper_body").unwrap();
    let c = &link.collision[0];
    let urdf_rs::Geometry::Capsule { radius, length } = c.geometry else {
        panic!("gripper_body is a capsule")
    };
    let pose = repose_planner::math::iso_from_xyz_rpy(*c.origin.xyz, *c.origin.rpy);
    repose_planner::bounding::CapsuleFit {
        a: pose * Pt3::new(0.0, 0.0, -length / 2.0),
        b: pose * Pt3::new(0.0, 0.0, length / 2.0),
        radius,
    }
}

#[test]
fn palm_capsule_encloses_coupling_base_and_upper_linkage() {
    let off = official();
    let palm = palm_capsule();
    let body = fit::group_points(
        &off.chain,
        &["robotiq_coupling", "gripper_base_link", "gripper_base_link_inertia"],
        "tool0",
    )
    .unwrap();
    assert!(body.len() > 100);
    for p in &body {
        assert!(palm.contains(p, 0.0), "coupling/base point {p:?} outside the palm capsule");
    }
}

#[test]
fn finger_boxes_enclose_the_official_fingers_over_the_stroke() {
    let cell = default_cell();
    let g = &cell.spec.gripper;
    let tcp = repose_planner::math::iso_from_wire(&g.tcp);
    let off = official();
    let f = g.finger;
    let flange_from_tcp = tcp;
    let palm = palm_capsule();
    let mut checked = 0;
    let mut widths = Vec::new();
    // Needed: thickness, width, z_min, z_max, and the innermost y beyond w/2.
    let mut need = [0.0f64, 0.0, f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY];
    let mut all_inside = true;
    for k in 0..=40 {
        let a = 0.8 * k as f64 / 40.0;
        let w = off.width(a, &tcp);
        widths.push(w);
        if w < g.stroke[0] - 1e-3 || w > g.stroke[1] + 1e-3 {
            continue;
        }
        for links in [&LEFT, &RIGHT] {
            let pad = off.points(&links[3..4], a, &tcp);
            let side = pad.iter().map(|p| p.y).sum::<f64>().signum();
            for p in off.points(links, a, &tcp) {
                need[0] = need[0].max(side * p.y - w / 2.0);
                need[1] = need[1].max(2.0 * p.x.abs());
                need[2] = need[2].min(p.z);
                need[3] = need[3].max(p.z);
                need[4] = need[4].min(side * p.y - w / 2.0);
                // Each side's links must lie inside that side's box at this width.
                let y = side * p.y;
                // Points far behind the TCP belong to the palm capsule instead.
                if palm.contains(&(flange_from_tcp * p), 0.0) && p.z < f.z_min {
                    continue;
                }
                let inside = y >= w / 2.0 - 1e-4
                    && y <= w / 2.0 + f.thickness
                    && p.x.abs() <= f.width / 2.0
                    && p.z >= f.z_min
                    && p.z <= f.z_max;
                all_inside &= inside;
            }
            checked += 1;
        }
    }
    assert!(
        all_inside,
        "the official fingers need a box of thickness {:.4}, width {:.4}, z in [{:.4}, {:.4}] (innermost point {:.5} beyond w/2); the cell has {f:?}",
        need[0], need[1], need[2], need[3], need[4]
    );
    assert!(checked >= 30, "only {checked} finger poses fell within the stroke: widths {widths:?}");
}

#[test]
fn tcp_is_the_pad_centre_at_a_stick_sized_grasp() {
    let cell = default_cell();
    let tcp = repose_planner::math::iso_from_wire(&cell.spec.gripper.tcp);
    let off = official();
    // Find the finger angle closing the jaws to the stick's 32 mm (bisection: the
    // width falls monotonically with the angle).
    let (mut lo, mut hi) = (0.0, 0.8);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if off.width(mid, &tcp) > 0.032 { lo = mid } else { hi = mid }
    }
    let pads = off.points(&LEFT[3..4], lo, &tcp);
    let c = pads.iter().fold(nalgebra::Vector3::zeros(), |s, p| s + p.coords) / pads.len() as f64;
    // The pad centre sits on the TCP's approach axis height within 1 mm, centred in x.
    assert!(c.z.abs() < 1e-3, "pad centre z = {:.4} m in the TCP frame", c.z);
    assert!(c.x.abs() < 1e-3, "pad centre x = {:.4} m in the TCP frame", c.x);
}
