//! A plan query through the façade, in the paper's order: the ends checked
//! (poses, table, reachable pitch), connected to the graph, searched, and (when
//! asked) the motion planned with lazy re-search and a check of the result; then
//! what was planned, exported.

use std::time::Instant;

use super::error::{End, PlanError};
use super::{Planner, Prepared};
use crate::graph::{Mode, Plan, Query, QueryOptions, SearchError};
use crate::math::{Iso, Vec3};
use crate::motion::{self, MotionError, MotionSettings, Trajectory};
use crate::scenario::Scenario;

/// What to plan: `object` resting at `start` (world pose of the object frame) to
/// `goal` (resting, or tilted with one end on the table).
#[derive(Debug, Clone, PartialEq)]
pub struct PlanQuery {
    /// The object's name in the cell; it must be prepared ([`Planner::prepare`]).
    pub object: String,
    /// World pose of the object frame at the start (metres), resting on the
    /// table top.
    pub start: Iso,
    /// World pose of the object frame at the goal (metres), resting or tilted,
    /// its pitch at most the graph's highest bouquet.
    pub goal: Iso,
    /// Which primitives the search may use (regrasp-only, droop-only, combined);
    /// the ends are connected for this mode only.
    pub mode: Mode,
    /// Lifted transfers allowed (never in droop-only).
    pub lift: bool,
    /// Keep an axisymmetric object's roll as given ([`QueryOptions::strict_roll`]).
    pub strict_roll: bool,
    /// Plan the motion too (else the task level only).
    pub motion: bool,
    /// Re-searches the motion level may make around edges it rejects.
    pub max_researches: usize,
    /// Searching and motion planning give up at this instant.
    pub deadline: Option<Instant>,
    /// Only plans whose mechanics hold over the cell's whole uncertainty box
    /// (default); `false` plans at the nominal figures and says how it fares.
    pub robust: bool,
}

impl PlanQuery {
    /// Combined mode, lifts allowed, any roll, task and motion level, 200
    /// re-searches, no deadline, robust over the uncertainty box.
    pub fn new(object: &str, start: Iso, goal: Iso) -> PlanQuery {
        PlanQuery {
            object: object.into(),
            start,
            goal,
            mode: Mode::Combined,
            lift: true,
            strict_roll: false,
            motion: true,
            max_researches: 200,
            deadline: None,
            robust: true,
        }
    }
}

/// Milliseconds spent per stage.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Timings {
    /// Checking the ends and connecting them to the graph.
    pub connect_ms: f64,
    /// The search and every re-search.
    pub search_ms: f64,
    /// The motion level: motion planning and the checks of its trajectories
    /// (a physics replay, when asked), over every re-search.
    pub motion_ms: f64,
}

/// A plan found: the task-level plan, its motion when asked, and its cost.
pub struct PlanOutcome {
    /// The object's name (the query's).
    pub object: String,
    /// The task-level plan: its steps from start to goal (primitive, object pose,
    /// grasp, joints), its mode and cost.
    pub plan: Plan,
    /// The plan's motion (waypoints timed in seconds); `None` for a task-level
    /// query ([`PlanQuery::motion`] `false`).
    pub trajectory: Option<Trajectory>,
    /// Re-searches the motion level needed.
    pub researches: usize,
    /// Milliseconds spent per stage.
    pub timings: Timings,
    /// The least margin of its mechanics over the uncertainty box.
    pub robustness: Robustness,
    /// The object's state it was planned on (the exports draw on it).
    pub prepared: std::sync::Arc<Prepared>,
}

/// How surely a plan's mechanics hold over the cell's uncertainty box.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Robustness {
    /// The least margin and its criterion.
    pub margin: crate::mechanics::Margin,
    /// Whether it reaches the cell's `min_margin`: the plan holds over the box.
    pub robust: bool,
    /// Measured along the motion (else from the graph edges' margins).
    pub motion: bool,
}

impl Robustness {
    /// In words: "robust: margin 0.18 (droops) over the uncertainty box", or
    /// "NOT ROBUST: …".
    pub fn describe(&self) -> String {
        format!(
            "{}: margin {:.2} ({}) over the uncertainty box",
            if self.robust { "robust" } else { "NOT ROBUST" },
            self.margin.value,
            self.margin.criterion.as_str()
        )
    }
}

/// Why a pose is not a pose: not finite, or not a unit quaternion
/// ([`crate::math::wire_pose_error`] on its parts, as they are).
fn pose_error(p: &Iso) -> Option<String> {
    let (t, q) = (p.translation.vector, p.rotation.quaternion());
    crate::math::wire_pose_error(&repose_proto::Pose { p: [t.x, t.y, t.z], q: [q.w, q.i, q.j, q.k] })
}

impl Planner {
    /// A built-in scenario (or a scenario file) as a query on this cell: its
    /// object, poses, mode, lifts and roll.
    pub fn scenario_query(&self, scenario: &Scenario) -> Result<PlanQuery, PlanError> {
        let section = self
            .cell
            .object(&scenario.object)
            .ok_or_else(|| PlanError::UnknownObject { object: scenario.object.clone(), known: Vec::new() })?;
        let (start, goal) = scenario.poses(&self.cell, &crate::graph::GraphSettings::for_object(section))?;
        Ok(PlanQuery {
            mode: scenario.mode.into(),
            lift: scenario.lift,
            strict_roll: scenario.strict_roll,
            ..PlanQuery::new(&scenario.object, start, goal)
        })
    }

    /// Plans `query` on its object's current state.
    pub fn plan(&self, query: &PlanQuery) -> Result<PlanOutcome, PlanError> {
        self.plan_checked(query, &mut |_| Ok(()))
    }

    /// [`Planner::plan`], with `check` judging each finished trajectory (a physics
    /// replay): a failure at a frame blocks the edge whose motion holds it and the
    /// search goes on within the query's re-search budget.
    pub fn plan_checked(
        &self,
        query: &PlanQuery,
        check: &mut motion::TrajectoryCheck,
    ) -> Result<PlanOutcome, PlanError> {
        let t = Instant::now();
        let prepared = self.object(&query.object)?;
        for (end, pose) in [(End::Start, &query.start), (End::Goal, &query.goal)] {
            if let Some(why) = pose_error(pose) {
                return Err(PlanError::InvalidPose { end, why });
            }
        }
        let world = self.world(&prepared);
        for (end, pose) in [(End::Start, &query.start), (End::Goal, &query.goal)] {
            if let Some(why) = self.off_table(&world, pose) {
                return Err(PlanError::NotOnTable { end, why });
            }
        }
        let graph = &prepared.graph;
        // A goal steeper than drooping can take it (the graph's highest bouquet).
        let pitch_deg = (query.goal.rotation * Vec3::x()).z.abs().asin().to_degrees();
        let max_deg = graph.settings.max_pitch_deg;
        if pitch_deg > max_deg + 0.5 {
            return Err(PlanError::GoalOutOfRange { pitch_deg, max_deg });
        }
        // Connected for the query's mode only: grasps that mode cannot use are not tried.
        let options =
            QueryOptions { mode: Some(query.mode), lift: query.lift, strict_roll: query.strict_roll };
        let mut q = Query::with_options(graph, &world, &query.start, &query.goal, options);
        if !query.robust {
            q = q.nominal();
        }
        if let Some(deadline) = query.deadline {
            q = q.with_deadline(deadline);
        }
        // The motion starts the arm at its ready pose: a first take that turns
        // its wrist over costs more. A task-level query plans no arm, so its
        // plans keep the paper's costs.
        if query.motion {
            q = q.with_arm_start(&motion::ready(&world));
        }
        let connect_ms = t.elapsed().as_secs_f64() * 1e3;
        let mode = query.mode;
        let search_error = |e: SearchError| {
            let mut why = q.explain(&world, mode, &e);
            if matches!(e, SearchError::NoPath(_)) && query.robust {
                let ends = (&query.start, &query.goal);
                why += &super::robustness::why_not_robust(graph, &world, ends, options, mode);
            }
            match e {
                SearchError::StartUnreachable => PlanError::StartUnreachable(why),
                SearchError::GoalUnreachable => PlanError::GoalUnreachable(why),
                SearchError::NoPath(mode) => PlanError::NoPath { mode, why },
                SearchError::DeadlineExceeded => PlanError::DeadlineExceeded,
            }
        };
        let t_search = Instant::now();
        let (plan, trajectory, researches, [search_ms, motion_ms]) = if query.motion {
            let settings = MotionSettings {
                deadline: query.deadline,
                robust: query.robust,
                ..MotionSettings::default()
            };
            match motion::solve_timed(&q, &world, mode, &settings, query.max_researches, check) {
                Ok(s) => (s.plan, Some(s.trajectory), s.researches, [s.search_ms, s.motion_ms]),
                Err(MotionError::Search(e)) => return Err(search_error(e)),
                Err(MotionError::DeadlineExceeded) => return Err(PlanError::DeadlineExceeded),
                Err(e) => return Err(PlanError::Motion(e)),
            }
        } else {
            let plan = q.search(mode, &Default::default()).map_err(search_error)?;
            (plan, None, 0, [t_search.elapsed().as_secs_f64() * 1e3, 0.0])
        };
        let timings = Timings { connect_ms, search_ms, motion_ms };
        let margin = match &trajectory {
            Some(t) => t.margin,
            None => super::robustness::task_margin(graph, &plan),
        };
        let robustness = Robustness {
            margin,
            robust: margin.value >= world.mechanics.min_margin,
            motion: trajectory.is_some(),
        };
        drop(q);
        drop(world);
        Ok(PlanOutcome {
            object: query.object.clone(),
            plan,
            trajectory,
            researches,
            timings,
            robustness,
            prepared,
        })
    }

    /// Why `pose` does not rest on the table: the object must touch the table top
    /// (within 3 mm), over it.
    fn off_table(&self, world: &crate::graph::build::World, pose: &Iso) -> Option<String> {
        let top = self.collision.table_top;
        let low = world.object.geometry.placed(pose).lowest_point();
        let [[x0, x1], [y0, y1]] = self.collision.table_xy;
        if (low.z - top).abs() > 3e-3 {
            Some(format!("its lowest point is {:.1} mm from the table top", 1e3 * (low.z - top)))
        } else if !(x0..=x1).contains(&low.x) || !(y0..=y1).contains(&low.y) {
            Some(format!("it touches down at ({:.3}, {:.3}), off the table", low.x, low.y))
        } else {
            None
        }
    }
}
