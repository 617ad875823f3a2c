//! The task and motion levels together: search, plan the motion, check it, and
//! re-search around the edge that failed.

use std::collections::HashSet;
use std::time::Instant;

use super::{MotionError, MotionSettings, SegmentFailure, Trajectory, plan_motion_remembering, transit};
use crate::graph::build::World;
use crate::graph::{Mode, Plan, Query};

/// Task level and motion level together: search, plan the motion, and when a
/// segment of a graph edge fails, block that edge and search again (lazily);
/// also returns how many re-searches it took. A take or place out of a hub
/// that found no transit, every branch it tried turning the wrist over, blocks
/// every edge out of that hub into an arm on the far side of the wrist: those
/// transits fail too (the numbers are at [`transit::TransitSettings`]). The
/// hub's arm comes from whichever release or lift led there, so a later plan
/// that arrives with the wrist on the other side finds those edges blocked as
/// well; the lazy blocking of single edges has the same blind spot.
pub fn solve(
    query: &Query,
    world: &World,
    mode: Mode,
    settings: &MotionSettings,
    max_researches: usize,
) -> Result<(Plan, Trajectory, usize), MotionError> {
    solve_checked(query, world, mode, settings, max_researches, &mut |_| Ok(()))
}

/// A check of a finished trajectory (the service passes the physics replay):
/// `Err((frame, why))` at the first frame that fails.
pub type TrajectoryCheck<'a> = dyn FnMut(&Trajectory) -> Result<(), (usize, String)> + 'a;

/// [`solve`], with `check` judging each finished trajectory (the service passes
/// the physics replay of `repose-verify`): a failure at a waypoint blocks the edge
/// whose motion holds it, and the search goes on, within the same re-search budget.
pub fn solve_checked(
    query: &Query,
    world: &World,
    mode: Mode,
    settings: &MotionSettings,
    max_researches: usize,
    check: &mut TrajectoryCheck,
) -> Result<(Plan, Trajectory, usize), MotionError> {
    solve_timed(query, world, mode, settings, max_researches, check)
        .map(|s| (s.plan, s.trajectory, s.researches))
}

/// What [`solve_timed`] found, and where its time went.
pub struct Solved {
    pub plan: Plan,
    pub trajectory: Trajectory,
    pub researches: usize,
    /// Milliseconds in the searches (the first and every re-search).
    pub search_ms: f64,
    /// Milliseconds planning motions and checking trajectories.
    pub motion_ms: f64,
}

/// [`solve_checked`], timing the searches apart from the motion level.
pub fn solve_timed(
    query: &Query,
    world: &World,
    mode: Mode,
    settings: &MotionSettings,
    max_researches: usize,
    check: &mut TrajectoryCheck,
) -> Result<Solved, MotionError> {
    let mut blocked = HashSet::new();
    let mut transits = transit::Memo::default();
    let mut last = None;
    let (mut search_ms, mut motion_ms) = (0.0, 0.0);
    let ms = |t: Instant| t.elapsed().as_secs_f64() * 1e3;
    for researches in 0..=max_researches {
        if settings.deadline.is_some_and(|d| Instant::now() > d) {
            return Err(MotionError::DeadlineExceeded);
        }
        let t = Instant::now();
        let plan = query.search(mode, &blocked)?;
        search_ms += ms(t);
        let t = Instant::now();
        let checked =
            plan_motion_remembering(world, &plan, settings, &mut transits).and_then(|t| match check(&t) {
                Ok(()) => Ok(t),
                Err((frame, reason)) => Err(MotionError::Checked { frame, edge: t.edge_at(frame), reason }),
            });
        motion_ms += ms(t);
        match checked {
            Ok(trajectory) => return Ok(Solved { plan, trajectory, researches, search_ms, motion_ms }),
            Err(e @ MotionError::Checked { edge: None, .. }) => return Err(e),
            Err(
                e @ (MotionError::Segment { edge: Some(edge), .. }
                | MotionError::Checked { edge: Some(edge), .. }),
            ) => {
                if std::env::var_os("REPOSE_DEBUG_MOTION").is_some() {
                    eprintln!("motion: {e}; blocking {edge:?}, re-searching");
                }
                blocked.insert(edge);
                // A take (or place) whose every transit turned the wrist over
                // would fail the same way into any other arm on that side of
                // the hub: block them all at once, not one re-search each.
                if let MotionError::Segment {
                    failure: SegmentFailure::NoTransitTurningWrist { arm_side },
                    ..
                } = &e
                {
                    blocked.extend(query.hub_edges_turning_wrist(edge.0, *arm_side));
                }
                last = Some(e);
            }
            Err(e) => return Err(e),
        }
    }
    Err(MotionError::GaveUp(max_researches, Box::new(last.expect("a failure before giving up"))))
}
