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
use crate::mechanics::{DroopSample, Mechanics, PadContact};
use crate::placement::{PlacementSettings, stable_placements};
use crate::robot::{Joints, RobotModel};

/// Builds the graph of `db`'s object in `cell`, in the paper's order: object
/// poses (placements, bouquets, the grid), held nodes, the release and lift hubs,
/// each pose's neighbourhood, and the edges that the mechanics and a midway check
/// allow.
pub fn build(
    cell: &Cell,
    robot: &RobotModel,
    collision: &CollisionModel,
    db: &GraspDb,
    settings: &GraphSettings,
) -> Result<Graph, GraphError> {
    let s = settings;
    let object = cell.object(&db.object).ok_or_else(|| GraphError::UnknownObject(db.object.clone()))?;
    let rot_per_pitch = rotations_per_pitch(db, s)?;
    let mechanics = Mechanics::new(cell, object, s.mechanics);
    let (placements, bases) = placements_and_bases(object, db, s)?;
    let (points, poses) = object_poses(cell, object, &placements, &bases, s);
    let mut world = World::new(cell, robot, collision, &db.object, &db.grasps, s.home)?;
    world.mechanics = mechanics;
    let com = Pt3::from(object.com);
    let mut held = held_nodes(&world, db, &poses, &com, s);
    let gates = Gates::of(&world, db, &poses, &held.nodes, &com, s);
    let hubs = Hubs::add(&mut held, &gates, db, &poses);
    let near = Neighbourhoods::of(&points, &poses, db, &held.nodes, s);
    let layout = Layout {
        s,
        db,
        com,
        world: &world,
        poses: &poses,
        held: &held,
        gates: &gates,
        hubs: &hubs,
        near: &near,
        rot_per_pitch,
        rotations: db.settings.rotations() as i32,
    };
    let adjacency: Vec<Vec<Edge>> = (0..held.nodes.len())
        .into_par_iter()
        .map_init(Scratch::default, |scratch, n| layout.edges_of(n as u32, scratch))
        .collect();
    let mut offsets = Vec::with_capacity(held.nodes.len() + 1);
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
        nodes: held.nodes,
        offsets,
        pose_offsets: held.pose_offsets,
        edges,
        index: Default::default(),
    }
    .in_huge_pages())
}

/// Grasp rotation steps per bouquet pitch step: a droop by one pitch step turns
/// the grasp by exactly this many of the database's rotation steps.
fn rotations_per_pitch(db: &GraspDb, s: &GraphSettings) -> Result<i32, GraphError> {
    let step = db.settings.rotation_step_deg;
    let k = s.pitch_step_deg / step;
    if (k - k.round()).abs() > 1e-9 || k < 0.5 {
        return Err(GraphError::Settings(format!(
            "pitch step {}° is not a multiple of the grasp rotation step {step}°",
            s.pitch_step_deg
        )));
    }
    Ok(k.round() as i32)
}

/// The object's stable placements, and those bouquets pivot from: placements
/// whose long axis lies flat and whose pitch axis (horizontal, across the long
/// axis) is the jaw axis of grasps holding the far end: only those can droop. An
/// axisymmetric object needs one roll only.
fn placements_and_bases(
    object: &crate::cell::ObjectSection,
    db: &GraspDb,
    s: &GraphSettings,
) -> Result<(Vec<crate::placement::Placement>, Vec<usize>), GraphError> {
    let placements = stable_placements(
        object,
        &PlacementSettings { roll_step_deg: s.roll_step_deg, ..Default::default() },
    )?;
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
        // roll, `symmetry::canonical_roll`), and its grasps cover every approach.
        placements = vec![placements[bases[0]].clone()];
        bases = vec![0];
    } else if matches!(object.shape, crate::cell::ShapeSpec::Cylinder { .. }) {
        bases.truncate(1);
    }
    Ok((placements, bases))
}

/// The graph's nodes so far, and where each pose's and each (pose, grasp)'s are.
struct Nodes {
    nodes: Vec<Node>,
    /// (pose, grasp) -> its held nodes, one per branch.
    index: HashMap<(u32, u32), std::ops::Range<u32>>,
    /// Held nodes of pose `p` are `pose_offsets[p]..pose_offsets[p + 1]`.
    pose_offsets: Vec<u32>,
}

/// A held node per (pose, grasp, free IK branch), in parallel over poses; a
/// tilted pose only with grasps far enough from the COM to droop.
fn held_nodes(world: &World, db: &GraspDb, poses: &[ObjectPose], com: &Pt3, s: &GraphSettings) -> Nodes {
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
    let mut index: HashMap<(u32, u32), std::ops::Range<u32>> = HashMap::new();
    let mut pose_offsets = Vec::with_capacity(poses.len() + 1);
    for (p, list) in per_pose.iter().enumerate() {
        pose_offsets.push(nodes.len() as u32);
        for &(g, joints) in list {
            let n = nodes.len() as u32;
            index.entry((p as u32, g)).or_insert(n..n).end = n + 1;
            nodes.push(Node::Held { pose: p as u32, grasp: g, joints: joints.into() });
        }
    }
    pose_offsets.push(nodes.len() as u32);
    Nodes { nodes, index, pose_offsets }
}

/// Per held node, what its edges need first: whether a firm grip can slide from
/// and to it at the nominal figures (drag in its worst direction), with its margin
/// over the uncertainty box, and whether the hand can back out of it (release /
/// regrasp, flat poses only).
struct Gates {
    /// The margin over the box, where the nominal figures let it slide.
    slides: Vec<Option<f64>>,
    backs_out: Vec<bool>,
    /// Per grasp: a firm grip holds the object lifted at any orientation at the
    /// nominal figures; its margin over the box.
    holds_lifted: Vec<Option<f64>>,
    /// The node's grasp holds lifted, and the arm lifts the object straight up
    /// from the node (and so lowers it onto it): without this a transfer's lift
    /// or descent fails at the motion level, once per place the re-search tries.
    lifts: Vec<bool>,
}

impl Gates {
    fn of(
        world: &World,
        db: &GraspDb,
        poses: &[ObjectPose],
        nodes: &[Node],
        com: &Pt3,
        s: &GraphSettings,
    ) -> Gates {
        let (robust, nominal) = (&world.mechanics, world.mechanics.nominal());
        let slides = nodes
            .par_iter()
            .map(|node| match node {
                Node::Held { pose, grasp, .. } => {
                    let (p, g) = (&poses[*pose as usize], &db.grasps[*grasp as usize]);
                    world.slide_margin(&p.iso(), g, p.is_flat())
                }
                _ => None,
            })
            .collect();
        let backs_out = nodes
            .par_iter()
            .map_init(Scratch::default, |scratch, node| match node {
                Node::Held { pose, grasp, joints } => {
                    let p = &poses[*pose as usize];
                    p.is_flat()
                        && world.backs_out(&p.iso(), &db.grasps[*grasp as usize], &joints.get(), s, scratch)
                }
                _ => false,
            })
            .collect();
        let holds_lifted: Vec<Option<f64>> = db
            .grasps
            .iter()
            .map(|g| {
                let (lever, torsion) = ((com - g.grasp_point()).norm(), world.torsion(g));
                nominal.hold_margin(lever, &torsion).ok()?;
                Some(robust.hold_assess(lever, &torsion, robust.settings.transfer_acceleration).0.value)
            })
            .collect();
        let lifts = nodes
            .par_iter()
            .map_init(Scratch::default, |scratch, node| match node {
                Node::Held { pose, grasp, joints } => {
                    let (p, g) = (&poses[*pose as usize], &db.grasps[*grasp as usize]);
                    holds_lifted[*grasp as usize].is_some()
                        && world.lifts_clear(&p.iso(), g, &joints.get(), s, scratch)
                }
                _ => false,
            })
            .collect();
        Gates { slides, backs_out, holds_lifted, lifts }
    }
}

/// The hubs: a released node per flat pose some held node backs out of, a
/// lifted node per grasp that holds the object lifted anywhere.
struct Hubs {
    released: HashMap<u32, u32>,
    lifted: HashMap<u32, u32>,
}

impl Hubs {
    fn add(held: &mut Nodes, gates: &Gates, db: &GraspDb, poses: &[ObjectPose]) -> Hubs {
        let mut released = HashMap::new();
        for (p, pose) in poses.iter().enumerate() {
            let range = held.pose_offsets[p] as usize..held.pose_offsets[p + 1] as usize;
            if pose.is_flat() && gates.backs_out[range].iter().any(|b| *b) {
                released.insert(p as u32, held.nodes.len() as u32);
                held.nodes.push(Node::Released { pose: p as u32 });
            }
        }
        let mut lifted = HashMap::new();
        for (g, holds) in db.grasps.iter().zip(&gates.holds_lifted) {
            if holds.is_some() {
                lifted.insert(g.id, held.nodes.len() as u32);
                held.nodes.push(Node::Lifted { grasp: g.id });
            }
        }
        Hubs { released, lifted }
    }
}

/// Which poses neighbour which: the same family at the next grid point or the
/// next yaw, each bouquet's flat member bridged to the flat grid poses of its
/// placement and yaw within 1.5 spacings; and which grasp is a family's next
/// rotation.
struct Neighbourhoods {
    by_key: HashMap<(PoseKind, u16, u16), u32>,
    near_points: Vec<Vec<u16>>,
    family_members: HashMap<(u32, u16), u32>,
    bridges: HashMap<u32, Vec<u32>>,
    nodes_of_grasp: Vec<Vec<u32>>,
}

impl Neighbourhoods {
    fn of(
        points: &[[f64; 2]],
        poses: &[ObjectPose],
        db: &GraspDb,
        nodes: &[Node],
        s: &GraphSettings,
    ) -> Neighbourhoods {
        let mut by_key = HashMap::new();
        for (i, p) in poses.iter().enumerate() {
            by_key.insert((p.kind, p.point, p.yaw), i as u32);
        }
        let near_points = points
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
        let family_members = db.grasps.iter().map(|g| ((g.family, g.rotation), g.id)).collect();
        let mut nodes_of_grasp: Vec<Vec<u32>> = vec![Vec::new(); db.grasps.len()];
        for (n, node) in nodes.iter().enumerate() {
            if let Node::Held { grasp, .. } = node {
                nodes_of_grasp[*grasp as usize].push(n as u32);
            }
        }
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
        Neighbourhoods { by_key, near_points, family_members, bridges, nodes_of_grasp }
    }
}

/// Everything the edges of a node are decided from.
struct Layout<'a> {
    s: &'a GraphSettings,
    db: &'a GraspDb,
    com: Pt3,
    world: &'a World<'a>,
    poses: &'a [ObjectPose],
    held: &'a Nodes,
    gates: &'a Gates,
    hubs: &'a Hubs,
    near: &'a Neighbourhoods,
    rot_per_pitch: i32,
    rotations: i32,
}

impl Layout<'_> {
    /// The edges out of node `n`.
    fn edges_of(&self, n: u32, scratch: &mut Scratch) -> Vec<Edge> {
        let c = &self.s.costs;
        let transfer = (c.transfer / 2.0) as f32;
        let regrasp = (c.regrasp / 2.0) as f32;
        match self.held.nodes[n as usize] {
            Node::Held { pose, grasp, joints } => {
                let joints = joints.get();
                let mut out = Vec::new();
                self.slides(n, pose, grasp, &joints, scratch, &mut out);
                if let PoseKind::Bouquet { base, pitch } = self.poses[pose as usize].kind {
                    self.pivots(n, (pose, base, pitch), grasp, &joints, scratch, &mut out);
                    self.droops(pose, (base, pitch), grasp, &joints, scratch, &mut out);
                }
                if let Some(&hub) = self.hubs.released.get(&pose)
                    && self.gates.backs_out[n as usize]
                {
                    out.push(Edge::new(hub, regrasp, Primitive::Release, 1.0));
                }
                if let Some(&hub) = self.hubs.lifted.get(&grasp)
                    && self.gates.lifts[n as usize]
                    && let Some(margin) = self.gates.holds_lifted[grasp as usize]
                {
                    out.push(Edge::new(hub, transfer, Primitive::Lift, margin));
                }
                out
            }
            Node::Released { pose } => (self.held.pose_offsets[pose as usize]
                ..self.held.pose_offsets[pose as usize + 1])
                .filter(|&to| self.gates.backs_out[to as usize])
                .map(|to| Edge::new(to, regrasp, Primitive::Regrasp, 1.0))
                .collect(),
            // Every node of this grasp (the object may be placed anywhere it reaches).
            Node::Lifted { grasp } => self.near.nodes_of_grasp[grasp as usize]
                .iter()
                .filter(|&&to| self.gates.lifts[to as usize])
                .map(|&to| {
                    Edge::new(
                        to,
                        transfer,
                        Primitive::Place,
                        self.gates.holds_lifted[grasp as usize].unwrap_or(-1.0),
                    )
                })
                .collect(),
        }
    }

    /// Whether the arm, at `joints` holding the object at pose `from` by `g`, is
    /// free midway along a slide or pivot to node `to` (`g2` `None`) or a droop to
    /// `to` held by `g2`.
    fn midway(
        &self,
        from: u32,
        g: &Grasp,
        joints: &Joints,
        to: u32,
        g2: Option<&Grasp>,
        scratch: &mut Scratch,
    ) -> bool {
        let Node::Held { pose: pb, joints: qb, .. } = self.held.nodes[to as usize] else {
            return false;
        };
        let qb = qb.get();
        let world = self.world;
        let (ia, ib) = (self.poses[from as usize].iso(), self.poses[pb as usize].iso());
        let mid = match g2 {
            None => crate::droop::pivot_centre(&ia, &ib, &world.object).ok().map(|c| {
                let o = crate::droop::pivot_path(&ia, &ib, c, 0.5);
                (o * g.object_from_tcp(), o)
            }),
            Some(g2) => crate::droop::DroopPath::new(&ia, &ib, g, g2)
                .and_then(|d| d.at(0.5, &world.object, world.collision.table_top)),
        };
        mid.is_some_and(|(tcp, o)| world.midway_free(&tcp, &o, joints, &qb, g.width, self.s, scratch))
    }

    /// Slides with the grasp kept to the neighbouring poses: the next grid point,
    /// the next yaw, and across a bouquet's bridge. Both ends must let a firm grip
    /// slide.
    fn slides(
        &self,
        n: u32,
        pose: u32,
        grasp: u32,
        joints: &Joints,
        scratch: &mut Scratch,
        out: &mut Vec<Edge>,
    ) {
        let (s, near, c) = (self.s, self.near, &self.s.costs);
        let p = &self.poses[pose as usize];
        let mut neighbours: Vec<u32> = near.near_points[p.point as usize]
            .iter()
            .filter_map(|&q| near.by_key.get(&(p.kind, q, p.yaw)).copied())
            .collect();
        let yaws = s.yaw_steps as u16;
        for dy in [1, yaws - 1] {
            if yaws > 1 {
                neighbours.extend(near.by_key.get(&(p.kind, p.point, (p.yaw + dy) % yaws)).copied());
            }
        }
        // Connecting poses: a bouquet's flat member and the grid poses of its
        // placement are one family, joined by slides.
        neighbours.extend(near.bridges.get(&pose).into_iter().flatten().copied());
        let g = &self.db.grasps[grasp as usize];
        let slides = &self.gates.slides;
        for q in neighbours {
            for to in self.held.index.get(&(q, grasp)).cloned().into_iter().flatten() {
                let (Some(ma), Some(mb)) = (slides[n as usize], slides[to as usize]) else { continue };
                if !self.midway(pose, g, joints, to, None, scratch) {
                    continue;
                }
                let d = (p.iso().translation.vector - self.poses[q as usize].iso().translation.vector).norm();
                let cost = (c.slide + c.slide_per_metre * d) as f32;
                out.push(Edge::new(to, cost, Primitive::Slide, ma.min(mb)));
            }
        }
    }

    /// The bouquet pose at the next pitch step either way, same grid point and yaw.
    fn next_pitches(&self, pose: u32, base: u16, pitch: u16) -> impl Iterator<Item = u32> + '_ {
        let p = &self.poses[pose as usize];
        [pitch as i32 - 1, pitch as i32 + 1].into_iter().filter_map(move |next| {
            if next < 0 || next > self.s.pitch_steps() as i32 {
                return None;
            }
            self.near.by_key.get(&(PoseKind::Bouquet { base, pitch: next as u16 }, p.point, p.yaw)).copied()
        })
    }

    /// Translation across pitch: the same grasp, the object turned rigidly about
    /// its table contact (the table shares the load).
    #[allow(clippy::too_many_arguments)]
    fn pivots(
        &self,
        n: u32,
        (pose, base, pitch): (u32, u16, u16),
        grasp: u32,
        joints: &Joints,
        scratch: &mut Scratch,
        out: &mut Vec<Edge>,
    ) {
        let g = &self.db.grasps[grasp as usize];
        let slides = &self.gates.slides;
        for q in self.next_pitches(pose, base, pitch) {
            for to in self.held.index.get(&(q, grasp)).cloned().into_iter().flatten() {
                if let (Some(ma), Some(mb)) = (slides[n as usize], slides[to as usize])
                    && self.midway(pose, g, joints, to, None, scratch)
                {
                    out.push(Edge::new(to, self.s.costs.pivot as f32, Primitive::Slide, ma.min(mb)));
                }
            }
        }
    }

    /// Droops to the next pitch either way: the grasp turned in the hand by one
    /// pitch step (the family's next rotation), where the mechanics let it
    /// ([`droop_valid`]).
    fn droops(
        &self,
        pose: u32,
        (base, pitch): (u16, u16),
        grasp: u32,
        joints: &Joints,
        scratch: &mut Scratch,
        out: &mut Vec<Edge>,
    ) {
        let g = &self.db.grasps[grasp as usize];
        let p = &self.poses[pose as usize];
        for q in self.next_pitches(pose, base, pitch) {
            for dr in [-self.rot_per_pitch, self.rot_per_pitch] {
                let r = (g.rotation as i32 + dr).rem_euclid(self.rotations) as u16;
                let Some(&g2) = self.near.family_members.get(&(g.family, r)) else { continue };
                let Some(targets) = self.held.index.get(&(q, g2)).cloned() else { continue };
                let gb = &self.db.grasps[g2 as usize];
                let Some(margin) = droop_valid(
                    (p, &self.poses[q as usize]),
                    (g, gb),
                    &self.com,
                    &self.world.mechanics,
                    self.world.pad_contact(),
                ) else {
                    continue;
                };
                for to in targets {
                    if self.midway(pose, g, joints, to, Some(gb), scratch) {
                        out.push(Edge::new(to, self.s.costs.droop as f32, Primitive::Droop, margin));
                    }
                }
            }
        }
    }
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
        // Bumped when what decides the edges changes (2: the mechanics over the box).
        "repose-graph/2",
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
/// in-hand rotation at every intermediate angle at some soft force at the nominal
/// figures ([`Mechanics::droop_force`], the pads' torsion from their contact at
/// each angle). Its margin over `m`'s box, when it does.
pub fn droop_valid(
    poses: (&ObjectPose, &ObjectPose),
    grasps: (&Grasp, &Grasp),
    com: &Pt3,
    m: &Mechanics,
    pads: &PadContact,
) -> Option<f64> {
    let (samples, up) = droop_samples(poses, grasps, com, m, pads)?;
    m.nominal().droop_force(&samples, up).ok()?;
    Some(m.droop_best(&samples, up).1.0.value)
}

/// The statics samples of a droop edge at 7 angles, and whether it goes up;
/// `None` where it is no droop (the TCP turns, the jaw axis is tilted).
pub fn droop_samples(
    (a, b): (&ObjectPose, &ObjectPose),
    (ga, gb): (&Grasp, &Grasp),
    com: &Pt3,
    m: &Mechanics,
    pads: &PadContact,
) -> Option<(Vec<DroopSample>, bool)> {
    let (ia, ib) = (a.iso(), b.iso());
    let (ta, tb) = (ia * ga.object_from_tcp(), ib * gb.object_from_tcp());
    if ta.rotation.angle_to(&tb.rotation) > 0.5f64.to_radians() {
        return None;
    }
    m.jaw_level(&(ta.rotation * Vec3::y())).ok()?;
    let contact = Pt3::from(a.contact);
    let long = ia.rotation * Vec3::x();
    let axis = nalgebra::Unit::try_new(long.cross(&Vec3::z()), 1e-9)?;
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
            let torsion = pads.torsion(&(pose.inverse() * ta), ga.width);
            DroopSample::at(&contact, &(pose * center), &(pose * com), torsion)
        })
        .collect();
    Some((samples?, delta > 0.0))
}
