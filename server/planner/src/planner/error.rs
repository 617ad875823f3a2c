//! Why a plan query failed, typed: what a front-end (the Zenoh service, the CLI,
//! a test) maps to its own errors without parsing strings.

use crate::graph::Mode;

/// Which end of a query a pose error is about.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum End {
    /// The query's start pose.
    Start,
    /// The query's goal pose.
    Goal,
}

impl std::fmt::Display for End {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            End::Start => "start",
            End::Goal => "goal",
        })
    }
}

/// Why [`super::Planner::plan`] gave no plan. Every variant that stems from the
/// search, bar the deadline, carries the search's own explanation
/// (`Query::explain`).
#[derive(Debug, thiserror::Error)]
pub enum PlanError {
    /// The query's (or scenario's) object is not one of the cell's.
    #[error("unknown object `{object}` (known: {})", known.join(", "))]
    UnknownObject {
        /// The name asked for.
        object: String,
        /// The names of the cell's objects (empty when
        /// [`super::Planner::scenario_query`] reports it).
        known: Vec<String>,
    },
    /// An object of the cell that is not prepared (yet): its name. It plans once
    /// [`super::Planner::prepare`] (or `prepare_with`) has installed it.
    #[error("the graph of `{0}` is not ready yet")]
    NotReady(String),
    /// A scenario's start or goal that cannot be posed in this cell (a placement
    /// it names does not exist): from [`super::Planner::scenario_query`] only.
    #[error(transparent)]
    Scenario(#[from] crate::scenario::ScenarioError),
    /// Not a pose at all: not finite, or not a unit quaternion.
    #[error("{end}: {why}")]
    InvalidPose {
        /// The end whose pose it is.
        end: End,
        /// What is wrong with it.
        why: String,
    },
    /// A pose that does not rest on the table top (its lowest point more than
    /// 3 mm above or below it), or touches down off the table.
    #[error("{end} pose not on the table: {why}")]
    NotOnTable {
        /// The end whose pose it is.
        end: End,
        /// The lowest point's distance from the table top (mm), or where it
        /// touches down (world x, y in metres).
        why: String,
    },
    /// A goal tilted beyond the graph's highest bouquet (by more than 0.5°).
    #[error("goal pitch {pitch_deg:.0}° beyond the {max_deg:.0}° drooping reaches in this cell")]
    GoalOutOfRange {
        /// The goal's pitch: the angle between the object's x axis and the
        /// table plane, degrees.
        pitch_deg: f64,
        /// The graph's highest bouquet pitch
        /// ([`crate::graph::GraphSettings::max_pitch_deg`]), degrees.
        max_deg: f64,
    },
    /// No grasp the query's mode may use takes the object at the start pose
    /// with a collision-free arm (reach, IK, collisions, backing out); the
    /// search's explanation, the grasps counted by the check that rejects them.
    #[error("no reachable collision-free grasp at the start: {0}")]
    StartUnreachable(String),
    /// As [`PlanError::StartUnreachable`], at the goal pose.
    #[error("no reachable collision-free grasp at the goal: {0}")]
    GoalUnreachable(String),
    /// No path joins start and goal in the mode: no chain of its edges links
    /// the grasps that reach them, the mode is regrasp-only and the goal tilted,
    /// or the motion level's re-searches have blocked every path.
    #[error("no path from start to goal in mode {mode:?}: {why}")]
    NoPath {
        /// The mode searched (the query's).
        mode: Mode,
        /// The search's explanation; for a robust query that a nominal plan
        /// would solve, also that plan's weakest step and why it fails over
        /// the uncertainty box.
        why: String,
    },
    /// The query's deadline passed during the search or the motion planning.
    #[error("the deadline passed")]
    DeadlineExceeded,
    /// The task level found plans, the motion level none of them: a segment or
    /// a trajectory check failed with no edge to block, or the re-search budget
    /// ([`super::PlanQuery::max_researches`]) ran out.
    #[error("no feasible motion: {0}")]
    Motion(crate::motion::MotionError),
    /// What was planned does not export (the [`super::Planner`] export
    /// methods only): a task-level outcome has no motion, or a shape, mesh or
    /// viewer file fails.
    #[error(transparent)]
    Export(#[from] crate::export::ExportError),
}
