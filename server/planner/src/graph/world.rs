//! The world the graph's node and edge checks run in, shared by the build and
//! by queries: reachability (IK branches, cheap rejections first), the hand's
//! back-out and jaws clear of a resting object, midway edge checks, the mechanics
//! of sliding at a pose, and why no grasp reaches a pose.

use super::{GraphError, GraphSettings};
use crate::cell::Cell;
use crate::collision::{CollisionModel, Held, ObjectGeometry, Resting, Scratch, SupportForm};
use crate::grasp::Grasp;
use crate::math::{Iso, Pt3, Vec3};
use crate::mechanics::{Margin, Mechanics, MechanicsFailure, PadContact, PadTorsion};
use crate::robot::{Joints, RobotModel};
use nalgebra::Matrix3;
use std::borrow::Cow;

/// See [`World::cheap_rejection`].
enum CheapRejection {
    BeyondReach,
    HandBelowTable,
}

/// A grasp's TCP as the cheap rejections read it, made once per database: its
/// position in the object frame, and the matrix that turns object-frame
/// directions into TCP-frame ones. (Made from the stored quaternion for each of
/// a query's ~6,000 cheap rejections, they were a third of their cost.)
#[derive(Debug, Clone, Copy)]
pub struct GraspFrame {
    tcp: Pt3,
    /// `|tcp|²`.
    tcp_norm2: f64,
    tcp_from_object: Matrix3<f64>,
}

impl GraspFrame {
    /// The frames of `grasps`, in their order.
    pub fn of(grasps: &[Grasp]) -> Vec<GraspFrame> {
        grasps
            .iter()
            .map(|g| {
                let f = g.object_from_tcp();
                GraspFrame {
                    tcp: Pt3::from(f.translation.vector),
                    tcp_norm2: f.translation.vector.norm_squared(),
                    tcp_from_object: f.rotation.inverse().to_rotation_matrix().into_inner(),
                }
            })
            .collect()
    }
}

/// What one object pose gives every grasp's cheap rejections, in the object
/// frame: the shoulder seen from the object's origin, and the world's up.
struct AtPose {
    /// `R⁻¹ (p − shoulder)`, with `R`, `p` the pose's rotation and position:
    /// `|tcp − shoulder|² = |t|² + 2 t·shoulder + |p − shoulder|²` for a TCP at `t`.
    shoulder: Vec3,
    shoulder_norm2: f64,
    /// `R⁻¹ z`: a TCP at `t` is at height `t·up + p.z`.
    up: Vec3,
    z: f64,
}

impl AtPose {
    fn new(pose: &Iso, shoulder: &Pt3) -> AtPose {
        let from_shoulder = pose.translation.vector - shoulder.coords;
        let inverse = pose.rotation.inverse();
        AtPose {
            shoulder: inverse * from_shoulder,
            shoulder_norm2: from_shoulder.norm_squared(),
            up: inverse * Vec3::z(),
            z: pose.translation.vector.z,
        }
    }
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
    /// [`GraspFrame::of`] `grasps`.
    frames: Cow<'a, [GraspFrame]>,
    /// Hand bodies (TCP frame) at each grasp's width are built on demand; the
    /// fully open hand is a conservative stand-in for the table pre-check.
    /// The open hand's parts (TCP frame), as support functions.
    hand_open: Vec<SupportForm>,
    /// The box (centre, half extents; TCP axes) holding every part of `hand_open`.
    hand_box: (Vec3, Vec3),
    /// Farthest TCP distance from the shoulder the arm reaches, metres.
    reach: f64,
    shoulder: Pt3,
    pub home: Joints,
    /// The object's mechanics (default settings; a graph build uses its own).
    pub mechanics: Mechanics,
    /// Each grasp's pad torsion levers, computed when first asked
    /// ([`World::torsion`]): a query uses few of the database's grasps.
    torsion: Vec<std::sync::OnceLock<PadTorsion>>,
    /// How the pads meet the object, made when first asked.
    pad_contact: std::sync::OnceLock<PadContact>,
    /// The outward normals (object frame) of the object's stable placements'
    /// supports, found when first asked ([`World::stable_normals`]).
    stable_normals: std::sync::OnceLock<Vec<Vec3>>,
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
        let geometry = ObjectGeometry::from_section(section)?;
        let frames = Cow::Owned(GraspFrame::of(grasps));
        Ok(Self::with_geometry(cell, robot, collision, geometry, (grasps, frames), home))
    }

    /// As [`World::new`], with the object's geometry and the grasps' frames
    /// ([`GraspFrame::of`] them) made once beforehand (a mesh object's hull is
    /// computed from its file: a server keeps it per object rather than
    /// reading the mesh per query).
    pub fn with_geometry(
        cell: &'a Cell,
        robot: &'a RobotModel,
        collision: &'a CollisionModel,
        object: ObjectGeometry,
        (grasps, frames): (&'a [Grasp], Cow<'a, [GraspFrame]>),
        home: Joints,
    ) -> World<'a> {
        assert_eq!(grasps.len(), frames.len(), "a frame per grasp");
        let dh = &cell.spec.robot.ur_dh;
        let tcp = robot.flange_from_tcp.translation.vector.norm();
        let section = cell.object(&object.name).expect("the object's geometry comes from its cell");
        let hand_open: Vec<SupportForm> = collision
            .hand_geometry(robot, cell.spec.gripper.stroke[1])
            .into_iter()
            .map(|(_, g)| g.support_form())
            .collect();
        World {
            hand_box: crate::collision::geometry::bounding_box(&hand_open),
            mechanics: Mechanics::new(cell, section, Default::default()),
            torsion: (0..grasps.len()).map(|_| std::sync::OnceLock::new()).collect(),
            pad_contact: std::sync::OnceLock::new(),
            stable_normals: std::sync::OnceLock::new(),
            cell,
            robot,
            collision,
            object,
            grasps,
            frames,
            hand_open,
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
        if self.cheap_rejection(object_pose, g).is_some() {
            return Vec::new();
        }
        let tcp = object_pose * g.object_from_tcp();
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

    /// Why grasp `g` on the object at `object_pose` is out of the question
    /// before any IK: the TCP beyond the reach sphere about the shoulder, or
    /// the open hand below the table top. Both from as little as they need
    /// (the TCP's position; the world's down direction in the TCP frame, where
    /// each part's lowest point is its support value): this runs for every
    /// grasp of both ends of a query, and rejects most of them.
    fn cheap_rejection(&self, object_pose: &Iso, g: &Grasp) -> Option<CheapRejection> {
        self.cheap_rejection_at(&AtPose::new(object_pose, &self.shoulder), g.id)
    }

    /// [`World::cheap_rejection`] with `at` ([`AtPose::new`]) made once for all
    /// the grasps asked at one pose; the grasp by its id, its frame alone read
    /// (the grasps themselves are 200 bytes each, a query's ends ask ~6,500).
    /// In the object frame, both tests take a few multiplications: the TCP's
    /// squared distance from the shoulder and its height are dot products with
    /// the pose's own vectors, and the open hand's bounding box clears most
    /// grasps of the table before its parts are asked.
    fn cheap_rejection_at(&self, at: &AtPose, grasp: u32) -> Option<CheapRejection> {
        let frame = &self.frames[grasp as usize];
        let t = frame.tcp.coords;
        if frame.tcp_norm2 + 2.0 * t.dot(&at.shoulder) + at.shoulder_norm2 > self.reach * self.reach {
            return Some(CheapRejection::BeyondReach);
        }
        let tcp_z = t.dot(&at.up) + at.z;
        let down = frame.tcp_from_object * -at.up;
        let floor = self.collision.table_top - 1e-3;
        let (c, h) = &self.hand_box;
        if tcp_z - (c.dot(&down) + h.dot(&down.abs())) >= floor {
            return None;
        }
        let depth = self.hand_open.iter().map(|h| h.value(&down)).fold(f64::NEG_INFINITY, f64::max);
        (tcp_z - depth < floor).then_some(CheapRejection::HandBelowTable)
    }

    /// The support normals (object frame) of the object's stable placements:
    /// computed once per world, since a slide asks at every point of its path
    /// whether the object rests flat there.
    pub fn stable_normals(&self) -> &[Vec3] {
        self.stable_normals.get_or_init(|| {
            let Some(section) = self.cell.object(&self.object.name) else { return Vec::new() };
            crate::placement::stable_placements(section, &Default::default())
                .map(|ps| ps.iter().map(|p| Vec3::from(p.normal)).collect())
                .unwrap_or_default()
        })
    }

    /// The grasps (ids) of `grasps` at `object_pose` that pass the cheap
    /// rejections of [`World::solve_branches`] (no IK or collision check made).
    pub fn not_rejected_cheaply<'g>(
        &'g self,
        object_pose: &'g Iso,
        grasps: impl Iterator<Item = u32> + 'g,
    ) -> impl Iterator<Item = u32> + 'g {
        let at = AtPose::new(object_pose, &self.shoulder);
        grasps.filter(move |&g| self.cheap_rejection_at(&at, g).is_none())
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
        for g in self.grasps {
            let tcp = object_pose * g.object_from_tcp();
            if let Some(r) = self.cheap_rejection(object_pose, g) {
                match r {
                    CheapRejection::BeyondReach => reach += 1,
                    CheapRejection::HandBelowTable => below += 1,
                }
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
        self.leg_free(
            q,
            |f| tcp * Iso::translation(0.0, 0.0, -distance * f),
            s,
            |q| self.collision.is_free_beside(self.robot, q, open, &resting, scratch),
        )
    }

    /// Whether the arm at `q`, holding the object at `object_pose` by `g`, lifts
    /// it straight up by `s.lift_height` (the motion level's first leg of a
    /// transfer, and its last one backwards): IK at half and full height on the
    /// branch of `q`, the arm and object free there.
    pub fn lifts_clear(
        &self,
        object_pose: &Iso,
        g: &Grasp,
        q: &Joints,
        s: &GraphSettings,
        scratch: &mut Scratch,
    ) -> bool {
        let tcp = object_pose * g.object_from_tcp();
        let held = Held { object: &self.object, tcp_from_object: g.object_from_tcp().inverse() };
        self.leg_free(
            q,
            |f| Iso::translation(0.0, 0.0, s.lift_height * f) * tcp,
            s,
            |q| self.collision.is_free(self.robot, q, g.width, Some(&held), scratch),
        )
    }

    /// Whether a straight leg from the arm at `q` (the TCP at `tcp_at(f)` a
    /// fraction `f` along it) is followed without a branch flip, `free` at the
    /// half and the whole of it.
    fn leg_free(
        &self,
        q: &Joints,
        tcp_at: impl Fn(f64) -> Iso,
        s: &GraphSettings,
        mut free: impl FnMut(&Joints) -> bool,
    ) -> bool {
        let mut prev = *q;
        [0.5, 1.0].iter().all(|&f| {
            let Some(next) = self.nearest_ik(&tcp_at(f), &prev, s.max_half_edge_joint_change) else {
                return false;
            };
            prev = next;
            free(&next)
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
    #[allow(clippy::too_many_arguments)]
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

    /// How the cell's pads meet this object ([`crate::mechanics::contact`]).
    pub fn pad_contact(&self) -> &PadContact {
        self.pad_contact.get_or_init(|| {
            let section = self.cell.object(&self.object.name).expect("the world's object is in its cell");
            let g = &self.cell.spec.gripper;
            PadContact::new(&section.shape, g.pad_size, g.pad_compliance)
        })
    }

    /// Grasp `g`'s pad torsion levers on this object, as annotated.
    pub fn torsion(&self, g: &Grasp) -> PadTorsion {
        *self.torsion[g.id as usize].get_or_init(|| self.pad_contact().torsion(&g.object_from_tcp(), g.width))
    }

    /// The mechanics of sliding (or pivoting) the object at `object_pose` in a firm
    /// grasp `g`; `flat`: it lies on a face, else on one end. `mechanics`: the
    /// world's over the box, or [`Mechanics::nominal`].
    pub fn slide_mechanics(
        &self,
        mechanics: &Mechanics,
        object_pose: &Iso,
        g: &Grasp,
        flat: bool,
    ) -> Result<Margin, MechanicsFailure> {
        mechanics.judge(self.slide_assess(mechanics, object_pose, g, flat))
    }

    /// A firm grip `g`'s slide (or pivot) gate at `object_pose`: `None` when the
    /// nominal figures do not let it slide, else its margin over the world's box
    /// (-1 where the box fails it). The graph's slide edges and a query's slides
    /// from and to its own poses are judged by this one rule.
    pub fn slide_margin(&self, object_pose: &Iso, g: &Grasp, flat: bool) -> Option<f64> {
        self.slide_mechanics(&self.mechanics.nominal(), object_pose, g, flat).ok()?;
        Some(self.slide_mechanics(&self.mechanics, object_pose, g, flat).map_or(-1.0, |m| m.value))
    }

    /// [`World::slide_mechanics`]'s margin, judged or not.
    pub fn slide_assess(
        &self,
        mechanics: &Mechanics,
        object_pose: &Iso,
        g: &Grasp,
        flat: bool,
    ) -> crate::mechanics::Assessed {
        let section = self.cell.object(&self.object.name).expect("the world's object is in its cell");
        let tcp = object_pose.rotation * g.object_from_tcp().rotation;
        let grasp = object_pose * g.grasp_point();
        let com = object_pose * Pt3::from(section.com);
        let contact = crate::droop::table_contact(&self.object, object_pose, &grasp, &com);
        mechanics.slide_assess(&grasp, &tcp, &com, &contact, flat, &self.torsion(g))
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::collision::CollisionSettings;
    use crate::math::iso_to_wire;

    /// The cheap rejections made from the grasps' frames, against the same
    /// predicate computed another way: the open hand's bodies placed at the
    /// world TCP pose, their lowest points against the table top, and the TCP's
    /// distance from the shoulder.
    #[test]
    fn cheap_rejections_match_the_placed_hand() {
        let cell = Cell::builtin();
        let robot = RobotModel::from_cell(&cell).unwrap();
        let collision = CollisionModel::new(&cell, &robot, CollisionSettings::default()).unwrap();
        let mut seed = 7u64;
        let mut next = move || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let grasps: Vec<Grasp> = (0..400)
            .map(|id| {
                let tcp = Iso::new(
                    Vec3::new(next() - 0.5, next() - 0.5, next() - 0.5) * 0.3,
                    Vec3::new(next() - 0.5, next() - 0.5, next() - 0.5) * 6.0,
                );
                Grasp {
                    id,
                    family: 0,
                    rotation: 0,
                    tcp: iso_to_wire(&tcp),
                    width: 0.03,
                    contacts: [[0.0; 3]; 2],
                    normals: [[0.0; 3]; 2],
                    lever: [0.0; 3],
                    quality: 1.0,
                }
            })
            .collect();
        let world = World::new(&cell, &robot, &collision, "stick", &grasps, [0.0; 6]).unwrap();
        let hand = collision.hand_geometry(&robot, cell.spec.gripper.stroke[1]);
        let dh = &cell.spec.robot.ur_dh;
        let shoulder = robot.world_from_base * Pt3::new(0.0, 0.0, dh.d1);
        let (mut kept, mut below, mut beyond) = (0, 0, 0);
        for _ in 0..50 {
            let pose = Iso::new(
                Vec3::new(0.1 + 0.8 * next(), 0.6 * next() - 0.3, 0.1 * next()),
                Vec3::new(next() - 0.5, next() - 0.5, next() - 0.5) * 4.0,
            );
            let survivors: Vec<u32> =
                world.not_rejected_cheaply(&pose, grasps.iter().map(|g| g.id)).collect();
            for g in &grasps {
                let tcp = pose * g.object_from_tcp();
                let far = (Pt3::from(tcp.translation.vector) - shoulder).norm() > world.reach;
                let lowest =
                    hand.iter().map(|(_, h)| h.placed(&tcp).lowest_point().z).fold(f64::INFINITY, f64::min);
                let low = lowest < collision.table_top - 1e-3;
                let margin = (lowest - (collision.table_top - 1e-3)).abs();
                if margin < 1e-9 {
                    continue;
                }
                assert_eq!(survivors.contains(&g.id), !far && !low, "grasp {} at {pose}", g.id);
                match (far, low) {
                    (true, _) => beyond += 1,
                    (false, true) => below += 1,
                    (false, false) => kept += 1,
                }
            }
        }
        // Each outcome is exercised.
        assert!(kept > 500 && below > 500 && beyond > 500, "kept {kept}, below {below}, beyond {beyond}");
    }
}
