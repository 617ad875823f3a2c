//! An independent test of the open hand against a resting object: the two
//! finger boxes of the cell file (`[gripper.finger]`, placed at the frame's jaw
//! width) sampled on their surfaces every millimetre or so, each sample's depth
//! inside the object's exact shape (cylinder or box, from the cell's own
//! numbers) measured analytically. Shares no code with the collision model.

use repose_planner::Cell;
use repose_planner::cell::ShapeSpec;
use repose_planner::math::{Iso, Pt3};

/// Depth of the object-frame point `p` inside `shape` (negative: outside).
pub fn depth_inside(shape: &ShapeSpec, p: &Pt3) -> f64 {
    match shape {
        ShapeSpec::Cylinder { radius, length } => (radius - p.y.hypot(p.z)).min(length / 2.0 - p.x.abs()),
        ShapeSpec::Box { size } => (0..3).map(|i| size[i] / 2.0 - p[i].abs()).fold(f64::INFINITY, f64::min),
        ShapeSpec::Sphere { radius } => radius - p.coords.norm(),
        ShapeSpec::Mesh { .. } => panic!("the clearance test knows primitives only"),
    }
}

/// Points on the surface of the box `[-h, h]` (its own frame), at most `step`
/// apart along each face.
fn box_surface(h: [f64; 3], step: f64) -> Vec<Pt3> {
    let n = |len: f64| ((2.0 * len / step).ceil() as usize).max(1);
    let mut out = Vec::new();
    for axis in 0..3 {
        let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
        for side in [-1.0, 1.0] {
            for i in 0..=n(h[u]) {
                for j in 0..=n(h[v]) {
                    let mut p = [0.0; 3];
                    p[axis] = side * h[axis];
                    p[u] = -h[u] + 2.0 * h[u] * i as f64 / n(h[u]) as f64;
                    p[v] = -h[v] + 2.0 * h[v] * j as f64 / n(h[v]) as f64;
                    out.push(Pt3::new(p[0], p[1], p[2]));
                }
            }
        }
    }
    out
}

/// The deepest any sample of either finger box reaches into the object, metres
/// (negative: the fingers clear it by at least that much, at the samples).
pub fn finger_penetration(cell: &Cell, object: &str, tcp: &Iso, width: f64, object_pose: &Iso) -> f64 {
    let f = &cell.spec.gripper.finger;
    let shape = &cell.object(object).expect("object in the cell").shape;
    let half = [f.width / 2.0, f.thickness / 2.0, (f.z_max - f.z_min) / 2.0];
    let samples = box_surface(half, 1.5e-3);
    let to_object = object_pose.inverse() * tcp;
    [-1.0, 1.0]
        .into_iter()
        .flat_map(|side| {
            // The finger's inner face is at y = ±w/2, its box reaching outward.
            let centre =
                Iso::translation(0.0, side * (width / 2.0 + f.thickness / 2.0), (f.z_min + f.z_max) / 2.0);
            let frame = to_object * centre;
            samples.iter().map(move |p| depth_inside(shape, &(frame * p))).collect::<Vec<_>>()
        })
        .fold(f64::NEG_INFINITY, f64::max)
}
