//! Why a plan query failed, typed: what a front-end (the Zenoh service, the CLI,
//! a test) maps to its own errors without parsing strings.

use crate::graph::Mode;

/// Which end of a query a pose error is about.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum End {
    Start,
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
/// search carries the search's own explanation (`Query::explain`).
#[derive(Debug, thiserror::Error)]
pub enum PlanError {
    #[error("unknown object `{object}` (known: {})", known.join(", "))]
    UnknownObject { object: String, known: Vec<String> },
    /// An object of the cell that is not prepared (yet).
    #[error("the graph of `{0}` is not ready yet")]
    NotReady(String),
    #[error(transparent)]
    Scenario(#[from] crate::scenario::ScenarioError),
    /// Not a pose at all: not finite, or not a unit quaternion.
    #[error("{end}: {why}")]
    InvalidPose { end: End, why: String },
    /// A pose that does not rest on the table top (or touches down off it).
    #[error("{end} pose not on the table: {why}")]
    NotOnTable { end: End, why: String },
    /// A goal tilted beyond the graph's highest bouquet.
    #[error("goal pitch {pitch_deg:.0}° beyond the {max_deg:.0}° drooping reaches in this cell")]
    GoalOutOfRange { pitch_deg: f64, max_deg: f64 },
    #[error("no reachable collision-free grasp at the start: {0}")]
    StartUnreachable(String),
    #[error("no reachable collision-free grasp at the goal: {0}")]
    GoalUnreachable(String),
    #[error("no path from start to goal in mode {mode:?}: {why}")]
    NoPath { mode: Mode, why: String },
    #[error("the deadline passed")]
    DeadlineExceeded,
    /// The task level found plans, the motion level none of them.
    #[error("no feasible motion: {0}")]
    Motion(crate::motion::MotionError),
    #[error(transparent)]
    Export(#[from] crate::export::ExportError),
}
