//! The motion level (paper §IV-C): robot motion between the states of a task-level
//! [`Plan`], as one dense, timed trajectory.
//!
//! Each plan step becomes a segment, by the primitive that leads to it:
//!
//! * `Slide` (including the turn about the table contact across bouquet pitches):
//!   Cartesian, the *object* interpolated so that it stays on the table (linear and
//!   about the vertical for slides, about the contact for turns), the TCP following
//!   it with the grasp kept ([`cartesian`]).
//! * `Droop`: Cartesian, the TCP interpolated with its orientation kept while the
//!   object turns in the soft grasp about the jaw axis so that its far end stays on
//!   the table (the in-hand angle solved at every step).
//! * `Lift` + `Place`: lift straight up, a joint-space transit with the object held
//!   ([`transit`]), lower straight down.
//! * `Release` / `Regrasp`: open to clear the object, depart along the approach axis,
//!   transit to the next grasp's pre-grasp pose with the resting object as an
//!   obstacle, approach, close.
//!
//! Every TCP step is at most [`MotionSettings::max_step`] and
//! [`MotionSettings::max_turn_deg`]; IK follows the branch continuous with the
//! previous step and a joint step above [`MotionSettings::max_joint_step`] fails the
//! segment; every configuration is collision-checked with the object attached (or
//! resting, when released). A failed segment names the graph edge it came from, so
//! the task level can re-search without it ([`solve`]). Times come from
//! [`timing`], within the arm's velocity and acceleration limits.

pub mod cartesian;
mod hand;
mod solve;
pub mod timing;
pub mod transit;

pub use solve::{Solved, TrajectoryCheck, solve, solve_checked, solve_timed};

use serde::{Deserialize, Serialize};

use crate::collision::Scratch;
use crate::graph::build::World;
use crate::graph::{Plan, Primitive, SearchError};
use crate::grasp::Grasp;
use crate::math::{Iso, Vec3, iso_from_wire};
use crate::mechanics::Margin;
use crate::robot::Joints;

/// What the robot does from a trajectory point to the next (the replay format's
/// `primitive`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Motion {
    Transit,
    Approach,
    Grasp,
    Release,
    Depart,
    Transfer,
    Slide,
    Droop,
}

/// The jaws' state.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Grip {
    Open,
    /// Firm: no in-hand motion.
    Closed,
    /// Soft: the object may turn in hand about the TCP y axis (drooping).
    Soft,
}

/// One point of the trajectory.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Waypoint {
    pub t: f64,
    pub joints: Joints,
    pub tcp: Iso,
    pub width: f64,
    pub grip: Grip,
    /// The grip normal force each pad presses with, N (0 when open).
    pub force: f64,
    /// The object pose the planner predicts here.
    pub object: Iso,
    /// What happens from this point to the next.
    pub motion: Motion,
    /// The grasp holding the object (`None` while it rests released).
    pub grasp: Option<u32>,
}

/// The jaws' command over a stretch of motion: opening, grip and force.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Jaws {
    pub width: f64,
    pub grip: Grip,
    /// Newtons per pad (0 when open).
    pub force: f64,
}

impl Jaws {
    /// Open at `width`.
    pub fn open(width: f64) -> Jaws {
        Jaws { width, grip: Grip::Open, force: 0.0 }
    }
}

/// Step, IK, collision, transit and timing settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MotionSettings {
    /// Largest TCP travel between points, metres (the replay format allows 0.01).
    pub max_step: f64,
    /// Largest TCP or object rotation between points, degrees (the format allows 2).
    pub max_turn_deg: f64,
    /// Largest change of any joint between consecutive points, radians: beyond it
    /// the IK branch is taken as discontinuous (a jump through a singularity).
    pub max_joint_step: f64,
    /// Pre-grasp distance along the approach axis, metres.
    pub approach_distance: f64,
    /// Height of a lifted transfer above the table pose, metres.
    pub lift_height: f64,
    /// Joint acceleration limit, rad/s² (UR3: well inside its 3–5 rad/s² joint
    /// limits of the data sheet's motion envelope).
    pub max_acceleration: Joints,
    /// Share of the joint velocity limits used in free motion.
    pub velocity_scale: f64,
    /// Share used while the object touches the table (slide, droop): the mechanics
    /// is quasi-static, so contact motion is slow.
    pub contact_velocity_scale: f64,
    /// Duration of opening or closing the jaws, seconds.
    pub gripper_seconds: f64,
    /// Where the arm starts (default: [`ready`]).
    pub start: Option<Joints>,
    /// Every segment's mechanics must hold over the cell's uncertainty box (else at
    /// the nominal figures only; the trajectory's margin says how it fares).
    #[serde(default = "robust_by_default")]
    pub robust: bool,
    pub transit: transit::TransitSettings,
    /// Motion planning still running at this instant gives up between segments and
    /// every 16 points of a Cartesian one ([`MotionError::DeadlineExceeded`]). Not
    /// part of a settings file.
    #[serde(skip)]
    pub deadline: Option<std::time::Instant>,
}

impl Default for MotionSettings {
    fn default() -> Self {
        MotionSettings {
            max_step: 0.0095,
            max_turn_deg: 1.9,
            max_joint_step: 0.3,
            approach_distance: 0.05,
            lift_height: 0.05,
            max_acceleration: [2.0; 6],
            velocity_scale: 0.5,
            contact_velocity_scale: 0.1,
            gripper_seconds: 0.6,
            start: None,
            robust: true,
            transit: transit::TransitSettings::default(),
            deadline: None,
        }
    }
}

fn robust_by_default() -> bool {
    true
}

/// Why a segment could not be planned.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SegmentFailure {
    #[error("no IK solution within limits at {at:.0} % of the segment")]
    Unreachable { at: f64 },
    #[error("joint jump of {jump:.3} rad at {at:.0} % of the segment")]
    JointJump { at: f64, jump: f64 },
    #[error("collision at {at:.0} % of the segment: {what}")]
    Collision { at: f64, what: String },
    #[error("the object leaves the table by {gap:.4} m at {at:.0} % of the segment")]
    LostContact { at: f64, gap: f64 },
    #[error("no in-hand angle keeps the object on the table at {at:.0} % of the droop")]
    NoDroopAngle { at: f64 },
    #[error("no collision-free transit found")]
    NoTransit,
    /// No transit, and every branch it tried has the wrist on the other side
    /// from the arm's `arm_side` ([`crate::robot::ur::wrist_side`]).
    #[error("no collision-free transit found: every branch tried turns the wrist over")]
    NoTransitTurningWrist { arm_side: bool },
    #[error("the steps' poses do not form this primitive ({0})")]
    Inconsistent(String),
    #[error("the mechanics refuse it at {at:.0} % of the segment: {why}")]
    Mechanics { at: f64, why: crate::mechanics::MechanicsFailure },
    /// The request's deadline passed inside the segment ([`MotionSettings::deadline`]):
    /// answered as [`MotionError::DeadlineExceeded`], never as the edge's failure.
    #[error("the deadline passed at {at:.0} % of the segment")]
    DeadlinePassed { at: f64 },
}

/// Why a plan's motion failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MotionError {
    #[error("step {step} ({primitive:?}): {failure}")]
    Segment {
        step: usize,
        primitive: Primitive,
        /// The search edge (vertex pair) of the step: block it and re-search.
        edge: Option<(u32, u32)>,
        failure: SegmentFailure,
    },
    #[error(transparent)]
    Search(#[from] SearchError),
    #[error("still no feasible motion after {0} re-searches; the last: {1}")]
    GaveUp(usize, Box<MotionError>),
    #[error("the deadline passed during motion planning")]
    DeadlineExceeded,
    /// A check of the finished trajectory (a physics replay) failed at `frame`.
    #[error("the trajectory fails its check at frame {frame}: {reason}")]
    Checked {
        frame: usize,
        /// The search edge whose motion holds that frame: block it and re-search.
        edge: Option<(u32, u32)>,
        reason: String,
    },
}

/// The motion of a whole plan, and what planning it cost.
#[derive(Debug, Clone)]
pub struct Trajectory {
    pub points: Vec<Waypoint>,
    /// Per plan step with a graph edge: the index one past its last waypoint, and
    /// the edge (the motion of a step ends where the next one's begins).
    pub edges: Vec<(usize, (u32, u32))>,
    /// Seconds spent planning, per segment kind (Cartesian, transit), and counts.
    pub cartesian_seconds: Vec<f64>,
    pub transit_seconds: Vec<f64>,
    /// The least margin of any segment's mechanics over the uncertainty box, and
    /// its criterion ([`Margin::FREE`] for a plan without mechanics).
    pub margin: Margin,
}

impl Trajectory {
    pub fn duration(&self) -> f64 {
        self.points.last().map_or(0.0, |p| p.t)
    }

    /// The graph edge whose motion passes waypoint `index`.
    pub fn edge_at(&self, index: usize) -> Option<(u32, u32)> {
        self.edges.iter().find(|(end, _)| index < *end).map(|(_, edge)| *edge)
    }
}

/// The motion of a query's last plan, step by step. A re-search's plan mostly
/// begins as the last one did, and the motion of a step depends only on where
/// the arm, jaws and object were when it began and on the plan's steps so far
/// (every transit is seeded, every Cartesian segment exact), so the motion of a
/// common beginning is taken from here instead of planned again. `tests/tests/
/// motion.rs` plans every re-searched task's motion afresh and finds it equal
/// frame for frame.
pub(crate) struct LastMotion {
    steps: Vec<crate::graph::PlanStep>,
    points: Vec<Waypoint>,
    edges: StepEdges,
    cartesian_seconds: Vec<f64>,
    transit_seconds: Vec<f64>,
    /// Where the motion of each step planned began.
    marks: Vec<Mark>,
}

/// Per plan step with a graph edge: one past its last waypoint, and the edge
/// ([`Trajectory::edges`]).
type StepEdges = Vec<(usize, (u32, u32))>;

/// The builder's state where the motion of step `k` began: the lengths of
/// its lists, and the grasp holding the object.
#[derive(Clone, Copy)]
struct Mark {
    k: usize,
    points: usize,
    edges: usize,
    cartesian: usize,
    transit: usize,
    holding: Option<u32>,
    margin: Margin,
}

/// Untimed points of a segment under construction.
struct Builder<'w> {
    world: &'w World<'w>,
    /// The query's transits so far (kept across its re-searches).
    transits: &'w mut transit::Memo,
    settings: MotionSettings,
    points: Vec<Waypoint>,
    cartesian_seconds: Vec<f64>,
    transit_seconds: Vec<f64>,
    scratch: Scratch,
    /// The grasp now holding the object.
    holding: Option<u32>,
    /// The least margin over the box of the segments so far.
    margin: Margin,
}

impl Builder<'_> {
    /// A segment's mechanics at one point: `assessed` over the box goes into the
    /// plan's margin; the segment is refused where the required mechanics (the
    /// box, or the nominal figures `nominal` when not robust) fall short.
    fn judge(
        &mut self,
        assessed: crate::mechanics::Assessed,
        nominal: impl FnOnce() -> crate::mechanics::Assessed,
        at: f64,
    ) -> Result<(), SegmentFailure> {
        self.margin = self.margin.min(assessed.0);
        let required = if self.settings.robust { assessed } else { nominal() };
        self.world.mechanics.judge(required).map(|_| ()).map_err(|why| SegmentFailure::Mechanics { at, why })
    }

    /// Where the motion of step `k` begins, `edges` edges done.
    fn mark(&self, k: usize, edges: usize) -> Mark {
        Mark {
            k,
            points: self.points.len(),
            edges,
            cartesian: self.cartesian_seconds.len(),
            transit: self.transit_seconds.len(),
            holding: self.holding,
            margin: self.margin,
        }
    }

    /// Takes the motion of the longest beginning `plan` shares with the last
    /// plan's marked steps ([`LastMotion`]): the step to go on from, the edges
    /// and marks so far.
    fn resume(&mut self, plan: &Plan) -> (usize, StepEdges, Vec<Mark>) {
        let Some(last) = self.transits.last.take() else {
            return (1, Vec::new(), Vec::new());
        };
        let common = last.steps.iter().zip(&plan.steps).take_while(|(a, b)| a == b).count();
        // The motion at the top of step k's loop depends on steps 0..k only.
        let Some(at) = last.marks.iter().rposition(|m| m.k <= common) else {
            return (1, Vec::new(), Vec::new());
        };
        let mark = last.marks[at];
        self.points = last.points[..mark.points].to_vec();
        self.cartesian_seconds = last.cartesian_seconds[..mark.cartesian].to_vec();
        self.transit_seconds = last.transit_seconds[..mark.transit].to_vec();
        self.holding = mark.holding;
        self.margin = mark.margin;
        (mark.k, last.edges[..mark.edges].to_vec(), last.marks[..at].to_vec())
    }

    fn last(&self) -> &Waypoint {
        self.points.last().expect("started")
    }

    /// Appends `path` (whose first point repeats the current last point) as the
    /// motion `motion`, timed at `scale` of the velocity limits.
    fn append(&mut self, motion: Motion, path: Vec<Waypoint>, scale: f64) {
        let robot = self.world.robot;
        let joints: Vec<Joints> = path.iter().map(|w| w.joints).collect();
        let times = timing::time_path(&joints, &robot.max_velocity, &self.settings.max_acceleration, scale);
        let t0 = self.last().t;
        let last = self.points.last_mut().expect("started");
        // The joint frame starts the new motion: its primitive, grip and force
        // (soft from the first frame of a droop).
        last.motion = motion;
        last.grip = path[0].grip;
        last.force = path[0].force;
        for (w, t) in path.into_iter().zip(times).skip(1) {
            self.points.push(Waypoint { t: t0 + t, motion, grasp: self.holding, ..w });
        }
    }

    /// Opens or closes the jaws to `jaws` in place.
    fn jaws(&mut self, motion: Motion, jaws: Jaws, holding: Option<u32>) {
        let last = *self.last();
        self.points.last_mut().expect("started").motion = motion;
        self.holding = holding;
        let t = last.t + self.settings.gripper_seconds;
        let Jaws { width, grip, force } = jaws;
        self.points.push(Waypoint { t, width, grip, force, motion, grasp: holding, ..last });
    }

    /// A firm grip at `width`, full force.
    fn firm(&self, width: f64) -> Jaws {
        Jaws { width, grip: Grip::Closed, force: self.world.mechanics.firm_force }
    }

    /// The jaws fully open.
    fn open(&self) -> Jaws {
        Jaws::open(self.world.cell.spec.gripper.stroke[1])
    }
}

/// The arm's ready configuration: the TCP 0.25 m above the table, 0.25 m in
/// front of the base, pointing down; the collision-free IK branch nearest the
/// graph's home. (The graph's home itself folds the hand behind the base, a
/// pocket of configuration space that transits leave badly.)
pub fn ready(world: &World) -> Joints {
    let top = world.collision.table_top;
    let base = world.robot.world_from_base.translation.vector;
    let tcp = Iso::from_parts(
        nalgebra::Translation3::new(base.x + 0.25, base.y, top + 0.25),
        nalgebra::UnitQuaternion::from_axis_angle(&Vec3::x_axis(), std::f64::consts::PI),
    );
    let mut scratch = Scratch::default();
    let mut sols: Vec<Joints> = world.robot.ik_near(&tcp, &world.home).as_slice().to_vec();
    sols.sort_by(|a, b| {
        crate::robot::ur::joint_distance2(a, &world.home)
            .total_cmp(&crate::robot::ur::joint_distance2(b, &world.home))
    });
    let open = world.cell.spec.gripper.stroke[1];
    sols.into_iter()
        .find(|q| world.collision.is_free(world.robot, q, open, None, &mut scratch))
        .unwrap_or(world.home)
}

/// The motion of `plan`, from the arm at `settings.start` (default [`ready`]) with
/// the jaws open.
pub fn plan_motion(world: &World, plan: &Plan, settings: &MotionSettings) -> Result<Trajectory, MotionError> {
    plan_motion_remembering(world, plan, settings, &mut transit::Memo::default())
}

/// [`plan_motion`], with the transits of earlier plans of the same query
/// (`transits`) reused and this plan's added.
pub fn plan_motion_remembering(
    world: &World,
    plan: &Plan,
    settings: &MotionSettings,
    transits: &mut transit::Memo,
) -> Result<Trajectory, MotionError> {
    let open = world.cell.spec.gripper.stroke[1];
    let home = settings.start.unwrap_or_else(|| ready(world));
    let start = iso_from_wire(&plan.steps[0].object);
    let mut b = Builder {
        world,
        transits,
        settings: *settings,
        points: vec![Waypoint {
            t: 0.0,
            joints: home,
            tcp: world.robot.tcp(&home),
            width: open,
            grip: Grip::Open,
            force: 0.0,
            object: start,
            motion: Motion::Transit,
            grasp: None,
        }],
        cartesian_seconds: Vec::new(),
        transit_seconds: Vec::new(),
        scratch: Scratch::default(),
        holding: None,
        margin: Margin::FREE,
    };
    let steps = &plan.steps;
    let (k, mut edges, mut marks) = b.resume(plan);
    let planned = plan_steps(&mut b, plan, settings, k, (&mut edges, &mut marks));
    b.transits.last = Some(LastMotion {
        steps: plan.steps.clone(),
        points: b.points.clone(),
        edges: edges.clone(),
        cartesian_seconds: b.cartesian_seconds.clone(),
        transit_seconds: b.transit_seconds.clone(),
        marks,
    });
    planned?;
    if steps.len() > 1 {
        edges.push((b.points.len(), (steps[steps.len() - 2].vertex, steps[steps.len() - 1].vertex)));
    }
    // A goal resting stably on the table is let go; a tilted one is held there.
    let end = steps.last().expect("non-empty");
    if let Some(g) = end.grasp
        && rests_stably(world, &iso_from_wire(&end.object))
    {
        hand::release(&mut b, &world.grasps[g as usize]).map_err(|failure| MotionError::Segment {
            step: steps.len() - 1,
            primitive: Primitive::Release,
            edge: None,
            failure,
        })?;
    }
    Ok(Trajectory {
        points: b.points,
        edges,
        cartesian_seconds: b.cartesian_seconds,
        transit_seconds: b.transit_seconds,
        margin: b.margin,
    })
}

/// The motion of the steps of `plan` from step `k` on (the arm where `b`
/// left it), marking where each step's motion starts ([`LastMotion`]).
fn plan_steps(
    b: &mut Builder,
    plan: &Plan,
    settings: &MotionSettings,
    mut k: usize,
    (edges, marks): (&mut StepEdges, &mut Vec<Mark>),
) -> Result<(), MotionError> {
    let world = b.world;
    let steps = &plan.steps;
    while k < steps.len() {
        marks.push(b.mark(k, edges.len()));
        if settings.deadline.is_some_and(|d| std::time::Instant::now() > d) {
            return Err(MotionError::DeadlineExceeded);
        }
        if k > 1 {
            edges.push((b.points.len(), (steps[k - 2].vertex, steps[k - 1].vertex)));
        }
        let (prev, cur) = (&steps[k - 1], &steps[k]);
        let primitive = cur.primitive.expect("every step after the first has a primitive");
        let edge = Some((prev.vertex, cur.vertex));
        let fail = |failure| match failure {
            SegmentFailure::DeadlinePassed { .. } => MotionError::DeadlineExceeded,
            failure => MotionError::Segment { step: k, primitive, edge, failure },
        };
        let grasp =
            |id: Option<u32>| -> &Grasp { &world.grasps[id.expect("held step has a grasp") as usize] };
        match primitive {
            Primitive::Regrasp => {
                let g = grasp(cur.grasp);
                let target = cur.joints.expect("a held step has joints");
                hand::take(b, &iso_from_wire(&cur.object), g, &target).map_err(fail)?;
            }
            Primitive::Release => {
                let g = grasp(prev.grasp);
                hand::release(b, g).map_err(fail)?;
            }
            Primitive::Slide | Primitive::Droop => {
                let (ga, gb) = (grasp(prev.grasp), grasp(cur.grasp));
                let (a, bp) = (iso_from_wire(&prev.object), iso_from_wire(&cur.object));
                let t = std::time::Instant::now();
                let path = if primitive == Primitive::Droop {
                    cartesian::droop(b, &a, &bp, ga, gb)
                } else {
                    cartesian::slide(b, &a, &bp, ga)
                }
                .map_err(fail)?;
                b.cartesian_seconds.push(t.elapsed().as_secs_f64());
                let motion = if primitive == Primitive::Droop { Motion::Droop } else { Motion::Slide };
                b.append(motion, path, settings.contact_velocity_scale);
            }
            Primitive::Lift => {
                // Lift + place: from the table pose before the hub to the one after.
                let place = steps.get(k + 1).filter(|s| s.primitive == Some(Primitive::Place));
                let Some(place) = place else {
                    return Err(fail(SegmentFailure::Inconsistent("lift without place".into())));
                };
                let g = grasp(prev.grasp);
                let target = place.joints.expect("a held step has joints");
                // The lift is the same whatever the place: a lift that fails is
                // the lift edge's failure, or each re-search would try the next
                // place from the same unreachable height.
                let lift = hand::lift(b, g).map_err(fail)?;
                hand::transfer(b, lift, &iso_from_wire(&place.object), g, &target).map_err(|failure| {
                    MotionError::Segment {
                        step: k + 1,
                        primitive: Primitive::Place,
                        edge: Some((steps[k].vertex, steps[k + 1].vertex)),
                        failure,
                    }
                })?;
                k += 1;
            }
            Primitive::Place => {
                return Err(fail(SegmentFailure::Inconsistent("place without lift".into())));
            }
        }
        k += 1;
    }
    Ok(())
}

/// Whether the object at `pose` rests on one of its stable placements: the facet
/// normal of a placement points straight down (within 1°) and the object touches
/// the table.
pub(crate) fn rests_stably(world: &World, pose: &Iso) -> bool {
    let down = pose.rotation.inverse() * -Vec3::z();
    let gap = world.object.geometry.placed(pose).lowest_point().z - world.collision.table_top;
    gap.abs() < 1e-3 && world.stable_normals().iter().any(|n| angle_between(n, &down) < 1f64.to_radians())
}

/// The angle between the directions `a` and `b`.
pub(crate) fn angle_between(a: &Vec3, b: &Vec3) -> f64 {
    a.normalize().dot(&b.normalize()).clamp(-1.0, 1.0).acos()
}
