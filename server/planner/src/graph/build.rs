//! Building the graph: poses, reachable collision-free nodes (in parallel, with
//! cheap rejections before IK), then edges from neighbourhoods, rotation families
//! and the mechanics.

use std::collections::HashMap;

use rayon::prelude::*;

pub use super::GraphError;
use super::poses::{ObjectPose, PoseKind, object_poses};
pub use super::world::{PAD_CLEARANCE, World};
use super::{Edge, Graph, GraphSettings, Node, Primitive};
use crate::cell::Cell;
use crate::collision::{CollisionModel, Scratch};
use crate::grasp::{Grasp, GraspDb};
use crate::math::{Iso, Pt3, Rot, Vec3};
use crate::mechanics::{DroopSample, Mechanics};
use crate::placement::{PlacementSettings, stable_placements};
use crate::robot::{Joints, RobotModel};

/// Builds the graph of `db`'s object in `cell`.
pub fn build(
    cell: &Cell,
    robot: &RobotModel,
    collision: &CollisionModel,
    db: &GraspDb,
    settings: &GraphSettings,
) -> Result<Graph, GraphError> {
    let s = settings;
    let object = cell.object(&db.object).ok_or_else(|| GraphError::UnknownObject(db.object.clone()))?;
    let step = db.settings.rotation_step_deg;
    let k = s.pitch_step_deg / step;
    if (k - k.round()).abs() > 1e-9 || k < 0.5 {
        return Err(GraphError::Settings(format!(
            "pitch step {}° is not a multiple of the grasp rotation step {step}°",
            s.pitch_step_deg
        )));
    }
    let rot_per_pitch = k.round() as i32;
    let rotations = db.settings.rotations() as i32;
    let mechanics = Mechanics::new(cell, object, s.mechanics);
    let placements = stable_placements(
        object,
        &PlacementSettings { roll_step_deg: s.roll_step_deg, ..Default::default() },
    )?;
    // Bouquets pivot from placements whose long axis lies flat and whose pitch
    // axis (horizontal, across the long axis) is the jaw axis of grasps holding the
    // far end: only those can droop. An axisymmetric object needs one roll only.
    let com = Pt3::from(object.com);
    let droopers = |i: usize| {
        let r = crate::math::iso_from_wire(&placements[i].pose).rotation;
        let u = r * Vec3::x();
        if u.z.abs() > 1e-9 {
            return 0;
        }
        let a = r.inverse() * u.cross(&Vec3::z()).normalize();
        db.grasps
            .iter()
            .filter(|g| {
                let y = g.object_from_tcp().rotation * Vec3::y();
                y.dot(&a).abs() > 0.5f64.to_radians().cos() && g.grasp_point().x - com.x >= s.droop_min_lever
            })
            .count()
    };
    let mut bases: Vec<usize> = (0..placements.len()).filter(|&i| droopers(i) > 0).collect();
    let mut placements = placements;
    if object.axisymmetric() && !bases.is_empty() {
        // Every roll of an axisymmetric object is the same state: one placement,
        // the bouquets' base, serves them all (queries turn their poses to its
        // roll, `query::canonical_roll`), and its grasps cover every approach.
        placements = vec![placements[bases[0]].clone()];
        bases = vec![0];
    } else if matches!(object.shape, crate::cell::ShapeSpec::Cylinder { .. }) {
        bases.truncate(1);
    }
    let (points, poses) = object_poses(cell, object, &placements, &bases, s);
    let mut world = World::new(cell, robot, collision, &db.object, &db.grasps, s.home)?;
    world.mechanics = mechanics;

    // Nodes, one pose per task.
    let per_pose: Vec<Vec<(u32, Joints)>> = poses
        .par_iter()
        .map_init(Scratch::default, |scratch, pose| {
            let iso = pose.iso();
            let tilted = matches!(pose.kind, PoseKind::Bouquet { pitch, .. } if pitch > 0);
            db.grasps
                .iter()
                .filter(|g| !tilted || g.grasp_point().x - com.x >= s.droop_min_lever)
                .flat_map(|g| {
                    world.solve_branches(&iso, g, s.max_branches, scratch).into_iter().map(|q| (g.id, q))
                })
                .collect()
        })
        .collect();
    let mut nodes = Vec::new();
    // (pose, grasp) -> its nodes, one per branch.
    let mut index: HashMap<(u32, u32), std::ops::Range<u32>> = HashMap::new();
    let mut pose_offsets = Vec::with_capacity(poses.len() + 1);
    for (p, list) in per_pose.iter().enumerate() {
        pose_offsets.push(nodes.len() as u32);
        for &(g, joints) in list {
            let n = nodes.len() as u32;
            index.entry((p as u32, g)).or_insert(n..n).end = n + 1;
            nodes.push(Node::Held { pose: p as u32, grasp: g, joints });
        }
    }
    pose_offsets.push(nodes.len() as u32);
    // Which held nodes a firm grip can slide from and to (the mechanics with the
    // safety factor, drag in its worst direction).
    let slides: Vec<bool> = nodes
        .par_iter()
        .map(|node| match node {
            Node::Held { pose, grasp, .. } => {
                let p = &poses[*pose as usize];
                world.slide_mechanics(&p.iso(), &db.grasps[*grasp as usize], p.is_flat()).is_ok()
            }
            _ => false,
        })
        .collect();
    // Which held nodes on flat poses the hand can back out of (release / regrasp).
    let backs_out: Vec<bool> = nodes
        .par_iter()
        .map_init(Scratch::default, |scratch, node| match node {
            Node::Held { pose, grasp, joints } => {
                let p = &poses[*pose as usize];
                p.is_flat() && world.backs_out(&p.iso(), &db.grasps[*grasp as usize], joints, s, scratch)
            }
            _ => false,
        })
        .collect();
    // Hubs.
    let mut released = HashMap::new();
    for (p, pose) in poses.iter().enumerate() {
        let first = pose_offsets[p] as usize;
        if pose.is_flat() && backs_out[first..first + per_pose[p].len()].iter().any(|b| *b) {
            released.insert(p as u32, nodes.len() as u32);
            nodes.push(Node::Released { pose: p as u32 });
        }
    }
    let holds: Vec<bool> = db
        .grasps
        .iter()
        .map(|g| mechanics.holds_lifted_anywhere(&com, &g.grasp_point(), world.torsion(g)).is_ok())
        .collect();
    let mut lifted = HashMap::new();
    for (g, h) in holds.iter().enumerate() {
        if *h {
            lifted.insert(g as u32, nodes.len() as u32);
            nodes.push(Node::Lifted { grasp: g as u32 });
        }
    }

    // Pose neighbourhoods: same family, next grid point or next yaw.
    let mut by_key: HashMap<(PoseKind, u16, u16), u32> = HashMap::new();
    for (i, p) in poses.iter().enumerate() {
        by_key.insert((p.kind, p.point, p.yaw), i as u32);
    }
    let near_points: Vec<Vec<u16>> = points
        .iter()
        .map(|a| {
            (0..points.len() as u16)
                .filter(|&j| {
                    let b = points[j as usize];
                    let d = (a[0] - b[0]).hypot(a[1] - b[1]);
                    d > 1e-9 && d <= 1.5 * s.grid_spacing
                })
                .collect()
        })
        .collect();
    let yaws = s.yaw_steps as u16;
    let family_members: HashMap<(u32, u16), u32> =
        db.grasps.iter().map(|g| ((g.family, g.rotation), g.id)).collect();
    let mut nodes_of_grasp: Vec<Vec<u32>> = vec![Vec::new(); db.grasps.len()];
    for (n, node) in nodes.iter().enumerate() {
        if let Node::Held { grasp, .. } = node {
            nodes_of_grasp[*grasp as usize].push(n as u32);
        }
    }
    // Bridges between each bouquet's flat member and the flat grid poses of the
    // same placement and yaw whose COM lies within 1.5 spacings (both directions).
    let mut bridges: HashMap<u32, Vec<u32>> = HashMap::new();
    for (i, a) in poses.iter().enumerate() {
        let PoseKind::Bouquet { base, pitch: 0 } = a.kind else { continue };
        let ca = a.iso().translation.vector;
        for (j, b) in poses.iter().enumerate() {
            if b.kind == (PoseKind::Flat { placement: base }) && b.yaw == a.yaw {
                let d = (b.iso().translation.vector - ca).norm();
                if d <= 1.5 * s.grid_spacing {
                    bridges.entry(i as u32).or_default().push(j as u32);
                    bridges.entry(j as u32).or_default().push(i as u32);
                }
            }
        }
    }
    let c = &s.costs;
    let adjacency: Vec<Vec<Edge>> = (0..nodes.len())
        .into_par_iter()
        .map_init(Scratch::default, |scratch, n| {
            let mut out = Vec::new();
            match nodes[n] {
                Node::Held { pose, grasp, joints } => {
                    let p = &poses[pose as usize];
                    let ia = p.iso();
                    let g = &db.grasps[grasp as usize];
                    // The arm free midway along a slide or pivot to node `to`, or a
                    // droop to `to` held by `g2`.
                    let top = world.collision.table_top;
                    let mut midway = |to: u32, g2: Option<&Grasp>| {
                        let Node::Held { pose: pb, joints: qb, .. } = nodes[to as usize] else {
                            return false;
                        };
                        let ib = poses[pb as usize].iso();
                        let mid = match g2 {
                            None => crate::droop::pivot_centre(&ia, &ib, &world.object).ok().map(|c| {
                                let o = crate::droop::pivot_path(&ia, &ib, c, 0.5);
                                (o * g.object_from_tcp(), o)
                            }),
                            Some(g2) => crate::droop::DroopPath::new(&ia, &ib, g, g2)
                                .and_then(|d| d.at(0.5, &world.object, top)),
                        };
                        mid.is_some_and(|(tcp, o)| {
                            world.midway_free(&tcp, &o, &joints, &qb, g.width, s, scratch)
                        })
                    };
                    let mut neighbours: Vec<u32> = near_points[p.point as usize]
                        .iter()
                        .filter_map(|&q| by_key.get(&(p.kind, q, p.yaw)).copied())
                        .collect();
                    for dy in [1, yaws - 1] {
                        if yaws > 1 {
                            neighbours.extend(by_key.get(&(p.kind, p.point, (p.yaw + dy) % yaws)).copied());
                        }
                    }
                    // Connecting poses: a bouquet's flat member and the grid poses of
                    // its placement are one family, joined by slides.
                    neighbours.extend(bridges.get(&pose).into_iter().flatten().copied());
                    let slides_here = slides[n];
                    for q in neighbours {
                        for to in index.get(&(q, grasp)).cloned().into_iter().flatten() {
                            if !slides_here || !slides[to as usize] || !midway(to, None) {
                                continue;
                            }
                            let d = (p.iso().translation.vector - poses[q as usize].iso().translation.vector)
                                .norm();
                            out.push(Edge {
                                to,
                                cost: (c.slide + c.slide_per_metre * d) as f32,
                                primitive: Primitive::Slide,
                            });
                        }
                    }
                    if let PoseKind::Bouquet { base, pitch } = p.kind {
                        // Translation across pitch: the same grasp, the object turned
                        // rigidly about its table contact (the table shares the load).
                        for next in [pitch as i32 - 1, pitch as i32 + 1] {
                            if next < 0 || next > s.pitch_steps() as i32 {
                                continue;
                            }
                            let Some(&q) =
                                by_key.get(&(PoseKind::Bouquet { base, pitch: next as u16 }, p.point, p.yaw))
                            else {
                                continue;
                            };
                            for to in index.get(&(q, grasp)).cloned().into_iter().flatten() {
                                if slides_here && slides[to as usize] && midway(to, None) {
                                    out.push(Edge { to, cost: c.pivot as f32, primitive: Primitive::Slide });
                                }
                            }
                        }
                        for next in [pitch as i32 - 1, pitch as i32 + 1] {
                            if next < 0 || next > s.pitch_steps() as i32 {
                                continue;
                            }
                            let Some(&q) =
                                by_key.get(&(PoseKind::Bouquet { base, pitch: next as u16 }, p.point, p.yaw))
                            else {
                                continue;
                            };
                            for dr in [-rot_per_pitch, rot_per_pitch] {
                                let r = (g.rotation as i32 + dr).rem_euclid(rotations) as u16;
                                let Some(&g2) = family_members.get(&(g.family, r)) else { continue };
                                let Some(targets) = index.get(&(q, g2)).cloned() else { continue };
                                let gb = &db.grasps[g2 as usize];
                                let gamma = world.torsion(g);
                                if !droop_valid((p, &poses[q as usize]), (g, gb), &com, &mechanics, gamma) {
                                    continue;
                                }
                                for to in targets {
                                    if midway(to, Some(gb)) {
                                        out.push(Edge {
                                            to,
                                            cost: c.droop as f32,
                                            primitive: Primitive::Droop,
                                        });
                                    }
                                }
                            }
                        }
                    }
                    if let Some(&hub) = released.get(&pose)
                        && backs_out[n]
                    {
                        out.push(Edge {
                            to: hub,
                            cost: (c.regrasp / 2.0) as f32,
                            primitive: Primitive::Release,
                        });
                    }
                    if let Some(&hub) = lifted.get(&grasp) {
                        out.push(Edge {
                            to: hub,
                            cost: (c.transfer / 2.0) as f32,
                            primitive: Primitive::Lift,
                        });
                    }
                }
                Node::Released { pose } => {
                    for to in pose_offsets[pose as usize]..pose_offsets[pose as usize + 1] {
                        if !backs_out[to as usize] {
                            continue;
                        }
                        out.push(Edge { to, cost: (c.regrasp / 2.0) as f32, primitive: Primitive::Regrasp });
                    }
                }
                Node::Lifted { grasp } => {
                    // Every node of this grasp (the object may be placed anywhere it reaches).
                    out.extend(nodes_of_grasp[grasp as usize].iter().map(|&to| Edge {
                        to,
                        cost: (c.transfer / 2.0) as f32,
                        primitive: Primitive::Place,
                    }));
                }
            }
            out
        })
        .collect();
    let mut offsets = Vec::with_capacity(nodes.len() + 1);
    let mut edges = Vec::new();
    for list in adjacency {
        offsets.push(edges.len() as u32);
        edges.extend(list);
    }
    offsets.push(edges.len() as u32);

    let digest = graph_digest(cell, &db.digest, &db.object, s)?;
    Ok(Graph {
        object: db.object.clone(),
        digest,
        settings: *s,
        points,
        placements,
        bouquet_bases: bases,
        poses,
        nodes,
        offsets,
        pose_offsets,
        edges,
        index: Default::default(),
    })
}

/// SHA-256 of the graph's inputs: the cell (spec and robot description), the
/// object, the grasp database digest and the settings.
pub fn graph_digest(
    cell: &Cell,
    grasp_digest: &str,
    object: &str,
    s: &GraphSettings,
) -> Result<String, GraphError> {
    let input = (
        "repose-graph/1",
        crate::codec::sha256_hex(&crate::codec::to_bytes(&cell.spec)?),
        crate::codec::sha256_hex(cell.urdf_text.as_bytes()),
        object,
        grasp_digest,
        s,
    );
    Ok(crate::codec::sha256_hex(&crate::codec::to_bytes(&input)?))
}

/// The droop from bouquet pose `a` (grasp `ga`) to `b` (grasp `gb`): the TCP keeps
/// its world orientation, the jaw axis is level, and the mechanics allow the
/// in-hand rotation at every intermediate angle at some soft force
/// ([`Mechanics::droop_force`]).
pub fn droop_valid(
    (a, b): (&ObjectPose, &ObjectPose),
    (ga, gb): (&Grasp, &Grasp),
    com: &Pt3,
    m: &Mechanics,
    gamma: f64,
) -> bool {
    let (ia, ib) = (a.iso(), b.iso());
    let (ta, tb) = (ia * ga.object_from_tcp(), ib * gb.object_from_tcp());
    if ta.rotation.angle_to(&tb.rotation) > 0.5f64.to_radians() {
        return false;
    }
    if m.jaw_level(&(ta.rotation * Vec3::y())).is_err() {
        return false;
    }
    let contact = Pt3::from(a.contact);
    let long = ia.rotation * Vec3::x();
    let axis = long.cross(&Vec3::z());
    let Some(axis) = nalgebra::Unit::try_new(axis, 1e-9) else { return false };
    // Signed pitch from a to b about the bouquet axis.
    let lb = ib.rotation * Vec3::x();
    let delta = long.cross(&lb).dot(&axis).atan2(long.dot(&lb));
    let center = ga.grasp_point();
    let samples: Option<Vec<DroopSample>> = (0..=6)
        .map(|k| {
            let t = delta * k as f64 / 6.0;
            let turn =
                Iso::from_parts(nalgebra::Translation3::from(contact.coords), Rot::from_axis_angle(&axis, t))
                    * Iso::translation(-contact.x, -contact.y, -contact.z);
            let pose = turn * ia;
            DroopSample::at(&contact, &(pose * center), &(pose * com))
        })
        .collect();
    samples.is_some_and(|samples| m.droop_force(&samples, delta > 0.0, gamma).is_ok())
}
