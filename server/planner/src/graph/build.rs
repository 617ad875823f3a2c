//! Building the graph: poses, reachable collision-free nodes (in parallel, with
//! cheap rejections before IK), then edges from neighbourhoods, rotation families
//! and the mechanics.

use std::collections::HashMap;

use rayon::prelude::*;

use super::poses::{ObjectPose, PoseKind, object_poses};
use super::{Edge, Graph, GraphSettings, Node, Primitive};
use crate::cell::Cell;
use crate::collision::{CollisionModel, Geometry, Held, ObjectGeometry, Resting, Scratch};
use crate::grasp::{Grasp, GraspDb};
use crate::math::{Iso, Pt3, Rot, Vec3};
use crate::mechanics::{DroopSample, Mechanics};
use crate::placement::{PlacementSettings, stable_placements};
use crate::robot::{Joints, RobotModel};

/// Why a graph could not be built.
#[derive(Debug, thiserror::Error)]
pub enum GraphError {
    #[error("no object `{0}` in the cell")]
    UnknownObject(String),
    #[error("the grasp database is for `{found}`, not `{expected}`")]
    WrongDatabase { found: String, expected: String },
    #[error("graph settings: {0}")]
    Settings(String),
    #[error(transparent)]
    Placement(#[from] crate::placement::PlacementError),
    #[error(transparent)]
    Collision(#[from] crate::collision::CollisionError),
    #[error(transparent)]
    Codec(#[from] crate::codec::CodecError),
}

/// How far beyond the contacts the open pads must clear a resting object, metres
/// (the grasp annotation's own finger clearance).
pub const PAD_CLEARANCE: f64 = 0.002;

/// Everything node checks need, shared by the build and by queries.
pub struct World<'a> {
    pub cell: &'a Cell,
    pub robot: &'a RobotModel,
    pub collision: &'a CollisionModel,
    pub object: ObjectGeometry,
    pub grasps: &'a [Grasp],
    /// Hand bodies (TCP frame) at each grasp's width are built on demand; the
    /// fully open hand is a conservative stand-in for the table pre-check.
    hand_open: Vec<Geometry>,
    /// Farthest TCP distance from the shoulder the arm reaches, metres.
    reach: f64,
    shoulder: Pt3,
    pub home: Joints,
    /// The object's mechanics (default settings; a graph build uses its own).
    pub mechanics: Mechanics,
    /// Each grasp's pad torsional friction per newton, m ([`crate::mechanics::pad_torsion`]).
    pub torsion: Vec<f64>,
}

impl<'a> World<'a> {
    pub fn new(
        cell: &'a Cell,
        robot: &'a RobotModel,
        collision: &'a CollisionModel,
        object: &str,
        grasps: &'a [Grasp],
        home: Joints,
    ) -> Result<World<'a>, GraphError> {
        let section = cell.object(object).ok_or_else(|| GraphError::UnknownObject(object.to_owned()))?;
        Ok(Self::with_geometry(cell, robot, collision, ObjectGeometry::from_section(section)?, grasps, home))
    }

    /// As [`World::new`], with the object's geometry made once beforehand (a
    /// mesh object's hull is computed from its file: a server keeps it per
    /// object rather than reading the mesh per query).
    pub fn with_geometry(
        cell: &'a Cell,
        robot: &'a RobotModel,
        collision: &'a CollisionModel,
        object: ObjectGeometry,
        grasps: &'a [Grasp],
        home: Joints,
    ) -> World<'a> {
        let dh = &cell.spec.robot.ur_dh;
        let tcp = robot.flange_from_tcp.translation.vector.norm();
        let section = cell.object(&object.name).expect("the object's geometry comes from its cell");
        World {
            mechanics: Mechanics::new(cell, section, Default::default()),
            torsion: grasps.iter().map(|g| crate::mechanics::pad_torsion(cell, section, g)).collect(),
            cell,
            robot,
            collision,
            object,
            grasps,
            hand_open: collision
                .hand_geometry(robot, cell.spec.gripper.stroke[1])
                .into_iter()
                .map(|(_, g)| g)
                .collect(),
            reach: (dh.a2.abs() + dh.a3.abs()).hypot(dh.d4 + dh.d6) + dh.d5 + tcp,
            shoulder: robot.world_from_base * Pt3::new(0.0, 0.0, dh.d1),
            home,
        }
    }

    /// Arm configurations holding the object at `object_pose` by grasp `g`:
    /// reachable, within limits, collision-free (object–table contact allowed), one
    /// per IK branch, nearest the home configuration first, at most `limit` (the
    /// collision checks stop there: nodes and query terminals keep `max_branches`).
    /// Cheap rejections first.
    pub fn solve_branches(
        &self,
        object_pose: &Iso,
        g: &Grasp,
        limit: usize,
        scratch: &mut Scratch,
    ) -> Vec<Joints> {
        let tcp = object_pose * g.object_from_tcp();
        if (Pt3::from(tcp.translation.vector) - self.shoulder).norm() > self.reach {
            return Vec::new();
        }
        let top = self.collision.table_top;
        if self.hand_open.iter().any(|h| h.placed(&tcp).lowest_point().z < top - 1e-3) {
            return Vec::new();
        }
        let held = Held { object: &self.object, tcp_from_object: tcp.inverse() * object_pose };
        let mut sols: Vec<Joints> = self.robot.ik_near(&tcp, &self.home).as_slice().to_vec();
        sols.sort_by(|a, b| {
            crate::robot::ur::joint_distance2(a, &self.home)
                .total_cmp(&crate::robot::ur::joint_distance2(b, &self.home))
        });
        sols.into_iter()
            .filter(|q| self.collision.is_free(self.robot, q, g.width, Some(&held), scratch))
            .take(limit)
            .collect()
    }

    /// Why the grasps of the database do or do not hold the object at
    /// `object_pose`: each grasp counted at the first check it fails, in
    /// [`World::solve_branches`]'s order, then (`backing_out`, for the first take
    /// at a start and the last release at a stable goal) [`World::backs_out`].
    /// What a failure explanation quotes.
    pub fn diagnose(&self, object_pose: &Iso, s: &GraphSettings, backing_out: bool) -> String {
        let mut scratch = Scratch::default();
        let (mut reach, mut below, mut no_ik, mut collide, mut stuck, mut ok) = (0, 0, 0, 0, 0, 0);
        let mut example = None;
        let top = self.collision.table_top;
        for g in self.grasps {
            let tcp = object_pose * g.object_from_tcp();
            if (Pt3::from(tcp.translation.vector) - self.shoulder).norm() > self.reach {
                reach += 1;
            } else if self.hand_open.iter().any(|h| h.placed(&tcp).lowest_point().z < top - 1e-3) {
                below += 1;
            } else if self.robot.ik_near(&tcp, &self.home).as_slice().is_empty() {
                no_ik += 1;
            } else {
                let branches = self.solve_branches(object_pose, g, s.max_branches, &mut scratch);
                if branches.is_empty() {
                    collide += 1;
                    if example.is_none() {
                        example = self.first_overlap(object_pose, g, &mut scratch);
                    }
                } else if backing_out
                    && !branches.iter().any(|q| self.backs_out(object_pose, g, q, s, &mut scratch))
                {
                    stuck += 1;
                } else {
                    ok += 1;
                }
            }
        }
        let mut parts = Vec::new();
        for (n, what) in [
            (reach, "beyond the arm's reach"),
            (below, "with the hand below the table top"),
            (no_ik, "without an IK solution within the joint limits"),
        ] {
            if n > 0 {
                parts.push(format!("{n} {what}"));
            }
        }
        if collide > 0 {
            let e = example.map(|e| format!(", e.g. {e}")).unwrap_or_default();
            parts.push(format!("{collide} in collision{e}"));
        }
        if stuck > 0 {
            parts.push(format!("{stuck} the open hand cannot back out of clear of the object"));
        }
        format!("{ok} of {} grasps reachable ({})", self.grasps.len(), parts.join(", "))
    }

    /// The first overlap, named, of the arm holding the object at `object_pose`
    /// by `g` in the IK branch nearest home: an example for [`World::diagnose`].
    fn first_overlap(&self, object_pose: &Iso, g: &Grasp, scratch: &mut Scratch) -> Option<String> {
        let tcp = object_pose * g.object_from_tcp();
        let q = *self.robot.ik_near(&tcp, &self.home).as_slice().first()?;
        let held = Held { object: &self.object, tcp_from_object: tcp.inverse() * object_pose };
        let report = self.collision.check(self.robot, &q, g.width, Some(&held), scratch);
        let name = Some(self.object.name.as_str());
        report.overlaps.first().map(|o| {
            format!("{} × {}", self.collision.part_name(o.a, name), self.collision.part_name(o.b, name))
        })
    }

    /// Whether the hand at grasp `g` on the object resting at `object_pose` (arm at
    /// `q`) opens fully clear of it ([`World::jaws_clear`]) and backs out
    /// `s.approach_distance` along its approach axis, reachable without a branch
    /// flip and clear of the object (arm, palm and open fingers) at the half and
    /// full distance.
    pub fn backs_out(
        &self,
        object_pose: &Iso,
        g: &Grasp,
        q: &Joints,
        s: &GraphSettings,
        scratch: &mut Scratch,
    ) -> bool {
        if !self.jaws_clear(object_pose, g, q, scratch) {
            return false;
        }
        let distance = s.approach_distance;
        let open = self.cell.spec.gripper.stroke[1];
        let tcp = object_pose * g.object_from_tcp();
        let resting = Resting { object: &self.object, pose: *object_pose };
        let mut prev = *q;
        [0.5, 1.0].iter().all(|f| {
            let back = tcp * Iso::translation(0.0, 0.0, -distance * f);
            let Some(next) = self.nearest_ik(&back, &prev, s.max_half_edge_joint_change) else {
                return false;
            };
            prev = next;
            self.collision.is_free_beside(self.robot, &next, open, &resting, scratch)
        })
    }

    /// Whether the fingers at grasp `g` (arm at `q`) open from the contacts to
    /// fully open, or close the other way, touching the object resting at
    /// `object_pose` nowhere: the arm, palm and fingers checked at widths from
    /// [`PAD_CLEARANCE`] beyond the contacts to fully open.
    pub fn jaws_clear(&self, object_pose: &Iso, g: &Grasp, q: &Joints, scratch: &mut Scratch) -> bool {
        let open = self.cell.spec.gripper.stroke[1];
        let near = (g.width + PAD_CLEARANCE).min(open);
        let resting = Resting { object: &self.object, pose: *object_pose };
        let tcp = object_pose * g.object_from_tcp();
        // The whole arm once, fully open; the fingers alone at the other widths.
        self.collision.is_free_beside(self.robot, q, open, &resting, scratch)
            && (0..4).all(|k| {
                let width = near + (open - near) * k as f64 / 4.0;
                self.collision.fingers_clear(&tcp, width, &resting)
            })
    }

    /// Whether the arm at `qa` (an edge's start) reaches the TCP pose `tcp` midway
    /// along the edge without a branch flip and is free there, holding the object
    /// at `object`.
    pub fn midway_free(
        &self,
        tcp: &Iso,
        object: &Iso,
        qa: &Joints,
        qb: &Joints,
        width: f64,
        s: &GraphSettings,
        scratch: &mut Scratch,
    ) -> bool {
        let Some(q) = self.nearest_ik(tcp, qa, s.max_half_edge_joint_change) else { return false };
        // The branch followed from `qa` must be the one `qb` is in: nodes of one
        // pose and grasp in other branches get their own edges.
        if crate::robot::ur::max_joint_change(&q, qb) > s.max_half_edge_joint_change {
            return false;
        }
        let held = Held { object: &self.object, tcp_from_object: tcp.inverse() * object };
        self.collision.is_free(self.robot, &q, width, Some(&held), scratch)
    }

    /// The mechanics of sliding (or pivoting) the object at `object_pose` in a firm
    /// grasp `g`; `flat`: it lies on a face, else on one end.
    pub fn slide_mechanics(
        &self,
        object_pose: &Iso,
        g: &Grasp,
        flat: bool,
    ) -> Result<(), crate::mechanics::MechanicsFailure> {
        let section = self.cell.object(&self.object.name).expect("the world's object is in its cell");
        let tcp = object_pose.rotation * g.object_from_tcp().rotation;
        let grasp = object_pose * g.grasp_point();
        let contact = crate::droop::table_contact(&self.object, object_pose, &grasp);
        self.mechanics.slide_check(
            &grasp,
            &tcp,
            &(object_pose * Pt3::from(section.com)),
            &contact,
            flat,
            self.torsion[g.id as usize],
        )
    }

    /// The IK solution at `tcp` nearest `from`, if no joint changes more than `bound`.
    fn nearest_ik(&self, tcp: &Iso, from: &Joints, bound: f64) -> Option<Joints> {
        let sols = self.robot.ik_near(tcp, from);
        let best = sols.as_slice().iter().min_by(|a, b| {
            crate::robot::ur::max_joint_change(a, from)
                .total_cmp(&crate::robot::ur::max_joint_change(b, from))
        })?;
        (crate::robot::ur::max_joint_change(best, from) <= bound).then_some(*best)
    }
}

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
        .map(|g| {
            mechanics.holds_lifted_anywhere(&com, &g.grasp_point(), world.torsion[g.id as usize]).is_ok()
        })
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
                                let gamma = world.torsion[grasp as usize];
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
