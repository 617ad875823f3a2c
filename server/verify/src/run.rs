//! One simulation of a replay, and the checks that judge it against the plan.

use rapier3d::prelude::*;
use serde::Serialize;

use crate::VerifyError;
use crate::grasp::{self, Patch};
use crate::model::Model;
use crate::replay::{Grip, Primitive, Replay, Shape};
use crate::scene::Scene;

/// Tolerances of the verdict (issue #14): the final pose within 2 cm and 5°, no
/// overlap deeper than 1 cm.
pub const FINAL_POSITION: f64 = 0.02;
pub const FINAL_ANGLE_DEG: f64 = 5.0;
pub const MAX_PENETRATION: f64 = 0.01;
/// At every frame the object stays within twice the final tolerances of the plan.
pub const FRAME_POSITION: f64 = 0.04;
pub const FRAME_ANGLE_DEG: f64 = 10.0;
/// A held object's contact point may creep this far over the pads before it counts
/// as slipping out of the grasp, m.
pub const MAX_SLIP: f64 = 0.015;
/// A closed grip holds the in-hand angle to within this, degrees.
pub const CLOSED_GRIP_TURN_DEG: f64 = 5.0;
/// An open pad may press this deep into the object before it counts as passing
/// through it, m.
pub const OPEN_PAD_DEPTH: f64 = 0.002;
/// A slide or droop may lose the table for this long (a bounce), s.
pub const CONTACT_GAP: f64 = 0.1;
/// A contact closer than this counts as touching, m.
const TOUCH: f32 = 0.002;
/// Time the object is left to settle after the last frame, s.
pub const SETTLE: f64 = 0.5;

/// What went wrong, with its figure.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Fault {
    FellOffTable,
    GraspMissed,
    SlippedOutOfGrasp { slip_m: f64 },
    TurnedInClosedGrip { angle_deg: f64 },
    LostTableContact { for_s: f64 },
    Penetration { depth_m: f64, with: &'static str },
    FingerInObject { depth_m: f64 },
    Diverged { position_m: f64, angle_deg: f64 },
    FinalPose { position_m: f64, angle_deg: f64 },
}

impl std::fmt::Display for Fault {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Fault::FellOffTable => write!(f, "the object fell off the table"),
            Fault::GraspMissed => write!(f, "the pads closed on nothing"),
            Fault::SlippedOutOfGrasp { slip_m } => {
                write!(f, "the object slipped {:.1} mm over the pads", slip_m * 1e3)
            }
            Fault::TurnedInClosedGrip { angle_deg } => {
                write!(f, "the object turned {angle_deg:.1}° in a closed grip")
            }
            Fault::LostTableContact { for_s } => {
                write!(f, "the object left the table for {for_s:.2} s")
            }
            Fault::Penetration { depth_m, with } => {
                write!(f, "the object is {:.1} mm deep in the {with}", depth_m * 1e3)
            }
            Fault::FingerInObject { depth_m } => {
                write!(f, "an open pad pressed {:.1} mm into the object", depth_m * 1e3)
            }
            Fault::Diverged { position_m, angle_deg } => {
                write!(f, "the object is {:.1} mm and {angle_deg:.1}° off the plan", position_m * 1e3)
            }
            Fault::FinalPose { position_m, angle_deg } => {
                write!(f, "the object ends {:.1} mm and {angle_deg:.1}° off the goal", position_m * 1e3)
            }
        }
    }
}

/// The first failure: where and in which primitive.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Failure {
    pub frame: usize,
    pub primitive: &'static str,
    pub t: f64,
    pub fault: Fault,
}

impl std::fmt::Display for Failure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "frame {} ({}, t = {:.2} s): {}", self.frame, self.primitive, self.t, self.fault)
    }
}

/// The result of one simulation.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Outcome {
    pub failure: Option<Failure>,
    /// Where the object came to rest against the plan's last pose (when the run got
    /// that far): metres and degrees.
    pub final_error: Option<[f64; 2]>,
    /// The largest deviation from the plan at any frame: metres and degrees.
    pub max_deviation: [f64; 2],
    pub max_penetration_m: f64,
    pub steps: usize,
}

impl Outcome {
    pub fn passed(&self) -> bool {
        self.failure.is_none()
    }
}

/// The grasp in force: its joint and what the in-hand motion is measured against.
struct Hold {
    joint: ImpulseJointHandle,
    patch: Patch,
    /// The contact point on the object, in the object frame.
    anchor: Vec3,
    /// The friction springs' anchors, per axis of [`grasp::FRICTION_AXES`].
    anchors: [f32; 5],
    capacity: grasp::Capacity,
    grip: Grip,
    force: f64,
    /// The object's in-hand rotation when the grip last closed.
    closed_reference: Rotation,
}

fn capacity(m: &Model, patch: &Patch, force: f64) -> grasp::Capacity {
    patch.capacity(
        (force * m.force_scale) as f32,
        m.pad_friction as f32,
        m.torsion_scale as f32,
        m.pad_compliance as f32,
    )
}

/// Plays `replay` once under `model`.
pub fn simulate(replay: &Replay, model: &Model) -> Result<Outcome, VerifyError> {
    let mut scene = Scene::build(replay, model)?;
    let mut run = Run {
        replay,
        model,
        hold: None,
        lost_since: None,
        outcome: Outcome {
            failure: None,
            final_error: None,
            max_deviation: [0.0; 2],
            max_penetration_m: 0.0,
            steps: 0,
        },
    };
    let t0 = replay.frames[0].t;
    let end = replay.frames.last().map_or(t0, |f| f.t);
    let mut checked = None;
    loop {
        let t = t0 + run.outcome.steps as f64 * model.dt;
        if t > end + SETTLE {
            break;
        }
        let i = replay.frame_at(t);
        if checked != Some(i) {
            checked = Some(i);
            if let Err(fault) = run.at_frame(&mut scene, i) {
                return Ok(run.fail(i, t, fault));
            }
        }
        if let Err(fault) = run.grip(&mut scene, i) {
            return Ok(run.fail(i, t, fault));
        }
        let (tcp, width) = replay.tcp_at(t + model.dt);
        scene.drive_hand(tcp, width as f32);
        scene.world.step();
        run.outcome.steps += 1;
        if let Err(fault) = run.check_step(&scene, i, t) {
            return Ok(run.fail(i, t, fault));
        }
    }
    let last = replay.frames.len() - 1;
    let [position_m, angle_deg] = run.error_against(&scene, last);
    run.outcome.final_error = Some([position_m, angle_deg]);
    if position_m > FINAL_POSITION || angle_deg > FINAL_ANGLE_DEG {
        let t = replay.frames[last].t;
        return Ok(run.fail(last, t, Fault::FinalPose { position_m, angle_deg }));
    }
    Ok(run.outcome)
}

struct Run<'a> {
    replay: &'a Replay,
    model: &'a Model,
    hold: Option<Hold>,
    lost_since: Option<f64>,
    outcome: Outcome,
}

impl Run<'_> {
    fn fail(mut self, frame: usize, t: f64, fault: Fault) -> Outcome {
        let primitive = self.replay.frames[frame].primitive.name();
        self.outcome.failure = Some(Failure { frame, primitive, t, fault });
        self.outcome
    }

    /// At each frame: the object against the plan, and the held patch re-sampled
    /// (a turning object moves its contact line over the pads).
    fn at_frame(&mut self, scene: &mut Scene, i: usize) -> Result<(), Fault> {
        let [position_m, angle_deg] = self.error_against(scene, i);
        let dev = &mut self.outcome.max_deviation;
        dev[0] = dev[0].max(position_m);
        dev[1] = dev[1].max(angle_deg);
        if position_m > FRAME_POSITION || angle_deg > FRAME_ANGLE_DEG {
            return Err(Fault::Diverged { position_m, angle_deg });
        }
        if std::env::var_os("TRACE").is_some()
            && let Some(h) = &self.hold
        {
            let in_hand = scene.hand_pose().inverse() * scene.object_pose();
            let (ax, an) = (in_hand.rotation * h.closed_reference.inverse()).to_axis_angle();
            let v = scene.world.bodies[scene.hand].angvel();
            let l = scene.world.bodies[scene.hand].linvel();
            // Each friction axis' spring as a share of its capacity, %: 100 slips.
            let used = scene.world.impulse_joints.get(h.joint).map(|j| {
                let now = grasp::coordinates(&j.data, scene.hand_pose(), scene.object_pose());
                [0, 1, 2, 3, 4].map(|k| ((h.anchors[k] - now[k]) / h.capacity.yields[k] * 100.0).round())
            });
            eprintln!(
                "frame {i} t {:.3} turn {:?} hand w {v:?} v {l:?} cap {:?} used % {used:?}",
                self.replay.frames[i].t,
                ax * an.to_degrees(),
                h.capacity,
            );
        }
        if let Some(hold) = &mut self.hold {
            let max_width = self.replay.gripper.max_width as f32;
            let compliance = self.model.pad_compliance as f32;
            if let Some(patch) = Patch::sample(scene, scene.hand_pose(), max_width, compliance) {
                hold.patch.torsion_radius = patch.torsion_radius;
                hold.patch.torsion_radius_max = patch.torsion_radius_max;
                hold.patch.extent = patch.extent;
                hold.patch.separation = patch.separation;
                hold.capacity = capacity(self.model, &hold.patch, hold.force);
            }
        }
        Ok(())
    }

    /// Makes, changes or lets go of the grasp as frame `i` commands, and sets the
    /// friction of the hold for the next step.
    fn grip(&mut self, scene: &mut Scene, i: usize) -> Result<(), Fault> {
        let frame = &self.replay.frames[i];
        let force = frame.grip_force();
        let (hand, object) = (scene.hand_pose(), scene.object_pose());
        match (&mut self.hold, frame.grip) {
            (None, Grip::Open) => return Ok(()),
            (Some(hold), Grip::Open) => {
                scene.world.remove_impulse_joint(hold.joint);
                scene.set_pads_solid(true);
                self.hold = None;
                return Ok(());
            }
            (None, grip) => {
                let max_width = self.replay.gripper.max_width as f32;
                let patch = Patch::sample(scene, hand, max_width, self.model.pad_compliance as f32)
                    .ok_or(Fault::GraspMissed)?;
                let joint = grasp::joint(&patch, hand, object);
                let anchors = grasp::coordinates(&joint, hand, object);
                let anchor = object.inverse_transform_point(hand * patch.centre);
                let joint = scene.world.insert_impulse_joint(scene.hand, scene.object, joint);
                scene.set_pads_solid(false);
                self.hold = Some(Hold {
                    joint,
                    patch,
                    anchor,
                    anchors,
                    capacity: capacity(self.model, &patch, force),
                    grip,
                    force,
                    closed_reference: (hand.inverse() * object).rotation,
                });
            }
            (Some(hold), grip) => {
                if grip != hold.grip || force != hold.force {
                    if grip == Grip::Closed {
                        hold.closed_reference = (hand.inverse() * object).rotation;
                    }
                    if grip != hold.grip {
                        // The grip changes its hold where the object is now: a soft
                        // grip's in-hand turn (15° and more in a droop) left in the
                        // joint would couple its angular axes, which rapier measures
                        // one by one and are only independent near zero.
                        let max_width = self.replay.gripper.max_width as f32;
                        if let Some(patch) =
                            Patch::sample(scene, hand, max_width, self.model.pad_compliance as f32)
                        {
                            hold.patch = patch;
                        }
                        scene.world.remove_impulse_joint(hold.joint);
                        let joint = grasp::joint(&hold.patch, hand, object);
                        hold.anchors = grasp::coordinates(&joint, hand, object);
                        hold.joint = scene.world.insert_impulse_joint(scene.hand, scene.object, joint);
                    }
                    hold.grip = grip;
                    hold.force = force;
                    hold.capacity = capacity(self.model, &hold.patch, force);
                }
            }
        }
        let hold = self.hold.as_mut().expect("held");
        let inertia = scene.inertia();
        if let Some(joint) = scene.world.impulse_joints.get_mut(hold.joint, true) {
            let now = grasp::coordinates(&joint.data, hand, object);
            grasp::drive(&mut joint.data, &mut hold.anchors, now, hold.capacity, inertia);
        }
        Ok(())
    }

    fn check_step(&mut self, scene: &Scene, i: usize, t: f64) -> Result<(), Fault> {
        let replay = self.replay;
        let object = scene.object_pose();
        let [cx, cy, cz] = replay.object.com.map(|c| c as f32);
        let com = object * Vec3::new(cx, cy, cz);
        let table = &replay.table;
        let off_xy = (0..2).any(|k| (com[k] as f64 - table.center[k]).abs() > table.size[k] / 2.0);
        // Held, the object may pass over the table's edge; let go there, it falls.
        if (off_xy && self.hold.is_none()) || (com.z as f64) < table.top_z - 0.02 {
            return Err(Fault::FellOffTable);
        }
        let (depth, touching) = scene.contact_with(scene.table, TOUCH);
        let mut deepest = (depth as f64, "table");
        let primitive = replay.frames[i].primitive;
        if self.hold.is_none() {
            for (_, pad) in scene.pads {
                let (depth, _) = scene.contact_with(pad, TOUCH);
                let depth = depth as f64;
                if depth > deepest.0 {
                    deepest = (depth, "pad");
                }
                let hand_moves = !matches!(primitive, Primitive::Grasp | Primitive::Release);
                if hand_moves && depth > OPEN_PAD_DEPTH {
                    return Err(Fault::FingerInObject { depth_m: depth });
                }
            }
        }
        self.outcome.max_penetration_m = self.outcome.max_penetration_m.max(deepest.0);
        if deepest.0 > MAX_PENETRATION {
            return Err(Fault::Penetration { depth_m: deepest.0, with: deepest.1 });
        }
        let Some(hold) = &self.hold else {
            self.lost_since = None;
            return Ok(());
        };
        if primitive.keeps_table_contact() && !touching {
            let since = *self.lost_since.get_or_insert(t);
            if t - since > CONTACT_GAP {
                return Err(Fault::LostTableContact { for_s: t - since });
            }
        } else {
            self.lost_since = None;
        }
        let hand = scene.hand_pose();
        let in_hand = hand.inverse() * object;
        let slip = (in_hand * hold.anchor - hold.patch.centre).length() as f64;
        if slip > MAX_SLIP {
            return Err(Fault::SlippedOutOfGrasp { slip_m: slip });
        }
        if hold.grip == Grip::Closed {
            // A cylinder's roll about its own axis is invisible here too (as in
            // `error_against`): it leaves the contact lines where they are on the
            // pads and the object's pose as planned.
            let turn = match self.replay.object.shape {
                Shape::Cylinder { .. } => {
                    let (a, b) = (hold.closed_reference * Vec3::X, in_hand.rotation * Vec3::X);
                    a.dot(b).clamp(-1.0, 1.0).acos()
                }
                _ => hold.closed_reference.angle_between(in_hand.rotation),
            };
            let turn = turn.to_degrees() as f64;
            if turn > CLOSED_GRIP_TURN_DEG {
                return Err(Fault::TurnedInClosedGrip { angle_deg: turn });
            }
        }
        Ok(())
    }

    /// The simulated object against the plan's pose at frame `i`: metres, degrees.
    /// A cylinder's roll about its own axis is invisible and not counted.
    fn error_against(&self, scene: &Scene, i: usize) -> [f64; 2] {
        let planned = self.replay.frames[i].object.to_pose();
        let actual = scene.object_pose();
        let position = (actual.translation - planned.translation).length() as f64;
        let angle = match self.replay.object.shape {
            Shape::Cylinder { .. } => {
                let (a, b) = (actual.rotation * Vec3::X, planned.rotation * Vec3::X);
                a.dot(b).clamp(-1.0, 1.0).acos()
            }
            _ => actual.rotation.angle_between(planned.rotation),
        };
        [position, (angle as f64).to_degrees()]
    }
}
