//! The object poses the graph is built on: stable placements at grid points and
//! yaws (the regrasp component), and bouquets (the drooping component): at each
//! grid point, the object pivoted about its end's table contact from flat up to
//! `max_pitch` in steps, each turned about the vertical through the contact.
//!
//! A bouquet's flat member is a stable placement too: it is a *connecting pose*,
//! where both components meet.

use serde::{Deserialize, Serialize};

use super::GraphSettings;
use crate::cell::{Cell, ObjectSection};
use crate::math::{Iso, Pt3, Rot, Vec3, iso_from_wire};
use crate::placement::{Placement, Support};

/// What kind of pose, and in which family.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum PoseKind {
    /// Resting on stable placement `placement`.
    Flat { placement: u16 },
    /// A bouquet member: placement `base` pivoted by `pitch` steps (0 = flat, a
    /// connecting pose) about the contact at its −x end.
    Bouquet { base: u16, pitch: u16 },
}

/// One object pose of the graph.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ObjectPose {
    pub kind: PoseKind,
    /// Grid point index.
    pub point: u16,
    /// Yaw index.
    pub yaw: u16,
    /// World pose of the object.
    pub world: [f64; 7],
    /// For bouquets: the table contact (world) the object pivots about.
    pub contact: [f64; 3],
}

impl ObjectPose {
    pub fn iso(&self) -> Iso {
        let w = self.world;
        crate::math::iso_from_wire(&repose_proto::Pose { p: [w[0], w[1], w[2]], q: [w[3], w[4], w[5], w[6]] })
    }

    pub fn is_flat(&self) -> bool {
        matches!(self.kind, PoseKind::Flat { .. } | PoseKind::Bouquet { pitch: 0, .. })
    }
}

pub(super) fn pack(iso: &Iso) -> [f64; 7] {
    let w = crate::math::iso_to_wire(iso);
    [w.p[0], w.p[1], w.p[2], w.q[0], w.q[1], w.q[2], w.q[3]]
}

/// Grid points on the table within the arm's reach band.
pub fn grid_points(cell: &Cell, s: &GraphSettings) -> Vec<[f64; 2]> {
    let t = &cell.spec.table;
    let base = iso_from_wire(&cell.spec.robot.base).translation.vector;
    let (x0, x1) = (t.center[0] - t.size[0] / 2.0, t.center[0] + t.size[0] / 2.0);
    let (y0, y1) = (t.center[1] - t.size[1] / 2.0, t.center[1] + t.size[1] / 2.0);
    let mut out = Vec::new();
    let n = (s.reach[1] / s.grid_spacing).ceil() as i64;
    for i in -n..=n {
        for j in -n..=n {
            let (x, y) = (base.x + i as f64 * s.grid_spacing, base.y + j as f64 * s.grid_spacing);
            let r = (x - base.x).hypot(y - base.y);
            if r >= s.reach[0]
                && r <= s.reach[1]
                && x >= x0
                && x <= x1
                && y >= y0
                && y <= y1
                && x >= base.x + s.min_forward
            {
                out.push([x, y]);
            }
        }
    }
    out
}

/// The contact at the object's −x end when resting in `placement` (contact frame),
/// and the long axis direction (contact frame, horizontal).
fn pivot(object: &ObjectSection, placement: &Placement) -> (Pt3, Vec3) {
    let pose = iso_from_wire(&placement.pose);
    let u = pose.rotation * Vec3::x();
    // The lowest point of the −x end face: end-face points all have x = −half.
    let half = half_length(object);
    let down = pose.rotation.inverse() * -Vec3::z();
    let end_point = match &object.shape {
        crate::cell::ShapeSpec::Cylinder { radius, .. } => {
            let r = Vec3::new(0.0, down.y, down.z);
            let r = if r.norm() > 1e-12 { r.normalize() * *radius } else { Vec3::zeros() };
            Pt3::new(-half, r.y, r.z)
        }
        crate::cell::ShapeSpec::Box { size } => {
            Pt3::new(-half, (size[1] / 2.0).copysign(down.y), (size[2] / 2.0).copysign(down.z))
        }
        _ => Pt3::new(-half, 0.0, 0.0),
    };
    (pose * end_point, u)
}

/// Half the object's extent along its long axis x.
pub fn half_length(object: &ObjectSection) -> f64 {
    match &object.shape {
        crate::cell::ShapeSpec::Cylinder { length, .. } => length / 2.0,
        crate::cell::ShapeSpec::Box { size } => size[0] / 2.0,
        crate::cell::ShapeSpec::Sphere { radius } => *radius,
        crate::cell::ShapeSpec::Mesh { .. } => 0.0,
    }
}

/// The world pose of `placement` with its COM over `(x, y)` turned by `yaw`.
pub fn placement_pose(cell: &Cell, placement: &Placement, x: f64, y: f64, yaw: f64) -> Iso {
    Iso::from_parts(
        nalgebra::Translation3::new(x, y, cell.spec.table.top_z),
        Rot::from_axis_angle(&Vec3::z_axis(), yaw),
    ) * iso_from_wire(&placement.pose)
}

/// The world pose of `placement` pivoted by `pitch` about the table contact of its
/// −x end, that contact at `(x, y)`, turned by `yaw` about the vertical through it.
pub fn bouquet_pose(
    cell: &Cell,
    object: &ObjectSection,
    placement: &Placement,
    pitch: f64,
    x: f64,
    y: f64,
    yaw: f64,
) -> (Iso, Pt3) {
    let (c, u) = pivot(object, placement);
    let axis = nalgebra::Unit::new_normalize(u.cross(&Vec3::z()));
    let local = Iso::from_parts(nalgebra::Translation3::from(c.coords), Rot::from_axis_angle(&axis, pitch))
        * Iso::translation(-c.x, -c.y, -c.z)
        * iso_from_wire(&placement.pose);
    let contact_at = Iso::from_parts(
        nalgebra::Translation3::new(x, y, cell.spec.table.top_z),
        Rot::from_axis_angle(&Vec3::z_axis(), yaw),
    ) * Iso::translation(-c.x, -c.y, 0.0);
    (contact_at * local, contact_at * c)
}

/// Half extents of the object's bounding box in its own frame.
pub fn half_extents(object: &ObjectSection) -> Vec3 {
    match &object.shape {
        crate::cell::ShapeSpec::Cylinder { radius, length } => Vec3::new(length / 2.0, *radius, *radius),
        crate::cell::ShapeSpec::Box { size } => Vec3::from(*size) / 2.0,
        crate::cell::ShapeSpec::Sphere { radius } => Vec3::repeat(*radius),
        crate::cell::ShapeSpec::Mesh { .. } => Vec3::zeros(),
    }
}

/// Whether the object at `world` lies entirely over the table top (its bounding
/// box's corners within the table's x–y extent): a pose hanging over the edge is
/// not supported the way the graph assumes.
pub fn over_table(cell: &Cell, half: &Vec3, world: &Iso) -> bool {
    let t = &cell.spec.table;
    (0..8).all(|k| {
        let c = world
            * Pt3::new(
                if k & 1 != 0 { half.x } else { -half.x },
                if k & 2 != 0 { half.y } else { -half.y },
                if k & 4 != 0 { half.z } else { -half.z },
            );
        (c.x - t.center[0]).abs() <= t.size[0] / 2.0 && (c.y - t.center[1]).abs() <= t.size[1] / 2.0
    })
}

/// All object poses of the graph. `flat` are the placements of the regrasp
/// component, `bouquet_bases` those the bouquets pivot from (by index in `placements`).
pub fn object_poses(
    cell: &Cell,
    object: &ObjectSection,
    placements: &[Placement],
    bouquet_bases: &[usize],
    s: &GraphSettings,
) -> (Vec<[f64; 2]>, Vec<ObjectPose>) {
    let points = grid_points(cell, s);
    let half = half_extents(object);
    let mut poses = Vec::new();
    for (pi, p) in points.iter().enumerate() {
        for yi in 0..s.yaw_steps {
            let yaw = yi as f64 * std::f64::consts::TAU / s.yaw_steps as f64;
            for (k, pl) in placements.iter().enumerate() {
                let world = placement_pose(cell, pl, p[0], p[1], yaw);
                if s.include_flat && over_table(cell, &half, &world) {
                    poses.push(ObjectPose {
                        kind: PoseKind::Flat { placement: k as u16 },
                        point: pi as u16,
                        yaw: yi as u16,
                        world: pack(&world),
                        // The point of the table under the COM.
                        contact: [p[0], p[1], cell.spec.table.top_z],
                    });
                }
                if !bouquet_bases.contains(&k) || !matches!(pl.support, Support::Facet(_) | Support::Roll(_))
                {
                    continue;
                }
                for step in 0..=s.pitch_steps() {
                    let pitch = step as f64 * s.pitch_step_deg.to_radians();
                    let (world, cw) = bouquet_pose(cell, object, pl, pitch, p[0], p[1], yaw);
                    if !over_table(cell, &half, &world) {
                        continue;
                    }
                    poses.push(ObjectPose {
                        kind: PoseKind::Bouquet { base: k as u16, pitch: step as u16 },
                        point: pi as u16,
                        yaw: yi as u16,
                        world: pack(&world),
                        contact: cw.coords.into(),
                    });
                }
            }
        }
    }
    (points, poses)
}
