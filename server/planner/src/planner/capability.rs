//! Which modes solve a task: the comparison the paper's experiments make
//! (regrasp-only, droop-only, combined), one task at a time, through the same
//! door a server's request takes.

use std::time::Instant;

use super::error::PlanError;
use super::{PlanOutcome, PlanQuery, Planner};
use crate::graph::Mode;

/// One mode's answer to a task, and how long it took.
pub struct ModeAnswer {
    /// The mode planned in (the query connected and searched for it alone).
    pub mode: Mode,
    /// The plan found in that mode, or why there is none.
    pub outcome: Result<PlanOutcome, PlanError>,
    /// Wall-clock milliseconds of the whole [`Planner::plan`] call: connection,
    /// search, re-searches and motion.
    pub ms: f64,
}

impl Planner {
    /// Plans `query` in each of `modes`, each connected for its own mode as a
    /// server connects a request (the mode in `query` is ignored; its lifts,
    /// roll, motion and deadline are kept).
    pub fn capability(&self, query: &PlanQuery, modes: &[Mode]) -> Vec<ModeAnswer> {
        modes
            .iter()
            .map(|&mode| {
                let t = Instant::now();
                let outcome = self.plan(&PlanQuery { mode, ..query.clone() });
                ModeAnswer { mode, outcome, ms: t.elapsed().as_secs_f64() * 1e3 }
            })
            .collect()
    }
}
