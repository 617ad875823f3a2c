//! A query's terminals: the object held at its start or goal by a grasp of the
//! database. The checks a grasp must pass there (free IK branches; at a start
//! and at a stable goal, an open hand that backs out), made eagerly for a
//! whole end ([`terminals`]), for a witness that any grasp reaches it
//! ([`any_terminal`]), or deferred until the search needs them ([`Deferred`]).

use std::sync::OnceLock;

use super::GraphSettings;
use super::build::World;
use crate::collision::Scratch;
use crate::math::Iso;
use crate::robot::Joints;

/// A query state attached to the graph: (pose, grasp, joints).
#[derive(Clone, Copy)]
pub(super) struct Terminal {
    pub(super) grasp: u32,
    pub(super) joints: Joints,
    /// Which goal variant (always 0 for starts).
    pub(super) variant: u16,
}

/// The reachable grasps at `pose`, one terminal per free branch; with
/// `backing_out` only those the hand can back out of along the approach axis (the
/// first take of a start, the last release of a stable goal).
/// Only grasps with `useful[id]` are tried.
pub(super) fn terminals(
    world: &World,
    s: &GraphSettings,
    pose: &Iso,
    variant: u16,
    backing_out: bool,
    useful: &[bool],
) -> Vec<Terminal> {
    use rayon::prelude::*;
    // The few useful grasps first: splitting the whole database across the pool
    // made a scratch and a nested collection per piece, mostly for nothing.
    let tried: Vec<&crate::grasp::Grasp> = world.grasps.iter().filter(|g| useful[g.id as usize]).collect();
    tried
        .par_iter()
        .map_init(Scratch::default, |scratch, g| {
            let sols = branches(world, s, pose, g, backing_out, scratch);
            sols.into_iter().map(|joints| Terminal { grasp: g.id, joints, variant }).collect::<Vec<_>>()
        })
        .collect::<Vec<_>>()
        .into_iter()
        .flatten()
        .collect()
}

/// The arm configurations holding the object at `pose` by `g` that a terminal
/// accepts: free IK branches ([`World::solve_branches`]) and, with `backing_out`,
/// only those the open hand backs out of.
pub(super) fn branches(
    world: &World,
    s: &GraphSettings,
    pose: &Iso,
    g: &crate::grasp::Grasp,
    backing_out: bool,
    scratch: &mut Scratch,
) -> Vec<Joints> {
    let mut sols = world.solve_branches(pose, g, s.max_branches, scratch);
    if backing_out {
        sols.retain(|q| world.backs_out(pose, g, q, s, scratch));
    }
    sols
}

/// A grasp of one end whose checks wait until the search needs them: its
/// branches at the start or at goal variant `variant` ([`branches`]), computed
/// once and kept for every later search of the query (a lazy re-search pops
/// the same states again).
pub(super) struct Deferred {
    pub(super) variant: u16,
    pub(super) grasp: u32,
    pub(super) checked: OnceLock<Vec<Joints>>,
    /// A start grasp's branches that the open hand backs out of: asked only
    /// of the one a found plan takes first ([`Query::start_backs_out`]).
    pub(super) backs_out: OnceLock<Vec<bool>>,
}

impl Deferred {
    /// Whether this start grasp was asked its back-out and no branch passed.
    pub(super) fn backs_out_nowhere(&self) -> bool {
        self.backs_out.get().is_some_and(|b| !b.contains(&true))
    }

    /// Whether this grasp was checked and failed.
    pub(super) fn failed(&self) -> bool {
        self.checked.get().is_some_and(|b| b.is_empty())
    }
}

/// One reachable grasp at `pose` (the first found, all grasps tried), if any:
/// the witness that an end without useful terminals is reachable nonetheless.
pub(super) fn any_terminal(
    world: &World,
    s: &GraphSettings,
    pose: &Iso,
    variant: u16,
    backing_out: bool,
) -> Vec<Terminal> {
    use rayon::prelude::*;
    world
        .grasps
        .par_iter()
        .map_init(Scratch::default, |scratch, g| {
            let sols = world.solve_branches(pose, g, s.max_branches, scratch);
            sols.into_iter()
                .find(|q| !backing_out || world.backs_out(pose, g, q, s, scratch))
                .map(|joints| Terminal { grasp: g.id, joints, variant })
        })
        .find_any(|t| t.is_some())
        .flatten()
        .into_iter()
        .collect()
}

/// Index of the start in per-end pairs ([`Query::deferred`]).
pub(super) const START: usize = 0;
/// Index of the goal in per-end pairs.
pub(super) const GOAL: usize = 1;
