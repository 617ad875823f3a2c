//! Connection: attaching a query's start and goal, which need not be graph
//! poses, to the graph. Which grasps are worth trying at each end (those held at
//! a neighbouring graph pose, liftable, and with a way into a component the other
//! end can enter), their IK branches and collision checks, and the graph poses
//! each end slides to. The search over the result is [`super::search`].
//!
//! The grasps of both ends are *deferred* (`Deferred`): only the cheap
//! rejections run when the query is connected, and a grasp's IK, collision and
//! back-out checks run when the search first pops a state it makes. That is
//! exact because no edge's cost depends on the checks. A start grasp's state
//! is queued with its own bound (the best of its ways on), so start grasps
//! that lead nowhere cheap are never checked. A search that finds a plan
//! checks a few dozen grasps instead of the hundreds a pose with lifts allowed
//! has; one that fails checks them all, to say why.

use std::sync::OnceLock;

use super::build::World;
use super::index::EdgeFilter;
use super::mode::{Mode, node_allowed};
use super::node_set::NodeSet;
use super::terminal::{Deferred, any_terminal, branches, terminals};
use super::terminal::{GOAL, START, Terminal};
use super::{Graph, Node};
use crate::collision::Scratch;
use crate::math::{Iso, Vec3};
use crate::robot::Joints;

/// Whether the object slides from `a` to `b` without leaving the table's plane:
/// turned about the vertical only, by at most half a yaw step (and the same
/// height), moved by at most 1.5 grid spacings.
pub(super) fn slides_to(graph: &Graph, a: &Iso, b: &Iso) -> bool {
    let s = &graph.settings;
    let yaw_tol = std::f64::consts::PI / s.yaw_steps as f64 + 0.5f64.to_radians();
    let rel = b.rotation * a.rotation.inverse();
    let d = b.translation.vector - a.translation.vector;
    d.norm() <= 1.5 * s.grid_spacing
        && d.z.abs() < 1e-4
        && (rel * Vec3::z() - Vec3::z()).norm() < 1e-6
        && rel.angle() <= yaw_tol
}

/// Graph poses a query pose connects to with the grasp kept, with the cost of
/// that connection: by a slide ([`slides_to`]), or, for a pose with one end on the
/// table, by a slide at a graph pose's pitch and a pivot about the query pose's
/// table contact to its own pitch, at most one bouquet step away
/// ([`pivoted_slides_to`]; a slide's cost and a pivot's). So any pitch is served,
/// not only the bouquets' grid.
fn near_poses(graph: &Graph, world: &World, pose: &Iso) -> Vec<(u32, f64)> {
    let c = &graph.settings.costs;
    // An end resting flat has no pivot; a tilted one pivots about its lowest point.
    let contact = (crate::droop::pitch_of(pose).abs() > 1e-6)
        .then(|| world.object.geometry.placed(pose).lowest_point());
    // No pose farther than a slide plus what a pivot of less than a step about
    // the contact moves the object's origin (its arc's chord) is one: most of
    // the graph's poses are passed over on their position alone.
    let s = &graph.settings;
    let at = pose.translation.vector;
    let pivot = contact.map_or(0.0, |c| (at - c.coords).norm() * s.pitch_step_deg.to_radians());
    let within = 1.5 * s.grid_spacing + pivot + 1e-6;
    graph
        .poses
        .iter()
        .enumerate()
        .filter_map(|(i, p)| {
            let w = &p.world;
            if (Vec3::new(w[0], w[1], w[2]) - at).norm_squared() > within * within {
                return None;
            }
            let iso = p.iso();
            let slide =
                c.slide + c.slide_per_metre * (iso.translation.vector - pose.translation.vector).norm();
            if slides_to(graph, pose, &iso) {
                Some((i as u32, slide))
            } else {
                let pivots = contact.is_some_and(|c| pivoted_slides_to(graph, pose, &c, &iso));
                pivots.then_some((i as u32, slide + c.pivot))
            }
        })
        .collect()
}

/// Whether the object at `a` (one end on the table at `contact`) reaches the
/// graph pose `b` by a pivot about that contact to `b`'s pitch (less than one pitch step)
/// and a slide ([`slides_to`]): the motion level executes it in that order, or
/// reversed.
pub(super) fn pivoted_slides_to(graph: &Graph, a: &Iso, contact: &crate::math::Pt3, b: &Iso) -> bool {
    let (pa, pb) = (crate::droop::pitch_of(a), crate::droop::pitch_of(b));
    let step = graph.settings.pitch_step_deg.to_radians();
    // Strictly within a step: an end on the pitch grid has graph poses at its own
    // pitch, and reaches the others by the graph's own droops and pivots.
    if (pa - pb).abs() < 1e-6 || (pa - pb).abs() > step - 1e-6 || pa.abs() < 1e-6 {
        return false;
    }
    crate::droop::pitched(a, contact, pb).is_some_and(|mid| slides_to(graph, &mid, b))
}

/// A start and a goal attached to a graph: the reachable grasps at each (computed
/// once, in parallel) and the graph poses each connects to. Search it in any mode,
/// as often as a lazy re-search needs.
pub struct Query<'g> {
    pub(super) graph: &'g Graph,
    /// The world deferred grasps are checked in.
    pub(super) world: &'g World<'g>,
    pub(super) start: Iso,
    /// The start terminals checked when connecting (none when deferred).
    pub(super) starts: Vec<Terminal>,
    /// The goal terminals checked when connecting (none when deferred).
    pub(super) goals: Vec<Terminal>,
    /// The start's (`[START]`) and goal's (`[GOAL]`) grasps not checked yet
    /// ([`Deferred`]); an end has these or checked terminals, never both.
    pub(super) deferred: [Vec<Deferred>; 2],
    /// Whether the start's (goal's) terminals are only a witness that some grasp
    /// reaches it: none of the grasps that do leads where the other end can be
    /// reached from. (For a deferred end, [`Query::stranded`] says it.)
    pub(super) stranded: [bool; 2],
    /// A reachable grasp of any kind at each end, found when every deferred one fails.
    witness: [OnceLock<Vec<Terminal>>; 2],
    /// Graph poses the start connects to, with each connection's cost.
    pub(super) near_start: Vec<(u32, f64)>,
    /// Goal poses accepted (the goal; the search takes any number of variants).
    pub(super) goal_variants: Vec<Iso>,
    pub(super) near_goal: Vec<Vec<(u32, f64)>>,
    pub(super) goal_stable: bool,
    pub(super) allow_lift: bool,
    /// The least margin over the uncertainty box ([`super::Edge::robust_at`]) an
    /// edge must have: the cell's `min_margin` by default, `None` for a nominal plan.
    pub(super) margin_floor: Option<i16>,
    /// A* with component rejection (default) or plain Dijkstra.
    pub(super) informed: bool,
    /// The one mode this query was connected for ([`Query::for_mode`]).
    pub(super) mode: Option<Mode>,
    /// A search still running at this instant gives up ([`super::SearchError::DeadlineExceeded`]).
    pub(super) deadline: Option<std::time::Instant>,
    /// The wrist side ([`crate::robot::ur::wrist_side`]) of the arm where the
    /// plan starts, when known: a first take into the other side costs more.
    pub(super) arm_side: Option<bool>,
}

/// Which grasps can lead anywhere from (or into) a query pose whose graph
/// neighbours are `near`: a grasp the graph holds at one of them (a slide), one
/// with a lifted hub when lifts are allowed, or any when start and goal are a slide
/// apart (a direct slide keeps the grasp). The others would be dead ends: their
/// IK and collision checks, most of a query's cost, are skipped.
fn useful_grasps(
    graph: &Graph,
    world: &World,
    near: &[(u32, f64)],
    lift: bool,
    direct: bool,
    mode: Option<Mode>,
) -> Vec<bool> {
    let n = world.grasps.len();
    if direct {
        return vec![true; n];
    }
    let mut useful = vec![false; n];
    for (_, grasp) in entries(graph, near, mode) {
        useful[grasp as usize] = true;
    }
    if lift {
        for &g in graph.search_index().lifted_hub.keys() {
            useful[g as usize] = true;
        }
    }
    useful
}

/// The held nodes a query pose with graph neighbours `near` slides into (those
/// `mode` may visit), with their grasps.
fn entries(graph: &Graph, near: &[(u32, f64)], mode: Option<Mode>) -> impl Iterator<Item = (u32, u32)> {
    near.iter().flat_map(move |&(p, _)| {
        (graph.pose_offsets[p as usize]..graph.pose_offsets[p as usize + 1]).filter_map(move |k| match graph
            .nodes[k as usize]
        {
            Node::Held { grasp, .. } if mode.is_none_or(|m| node_allowed(graph, k, m)) => Some((k, grasp)),
            _ => None,
        })
    })
}

/// Narrows the useful grasps of both ends to those that can meet: a search under
/// `filter` never leaves the weakly connected component it enters the graph in,
/// so a grasp whose every way in (slides to the neighbours' nodes, a lift to its
/// hub) lies in a component the other end cannot reach is a dead end, however
/// reachable. On the stick graph without lifts (over 100,000 components) this
/// leaves a few dozen of the thousands of grasps a pose has.
fn meeting_grasps(
    graph: &Graph,
    filter: EdgeFilter,
    near_start: &[(u32, f64)],
    near_goals: &[Vec<(u32, f64)>],
    useful_start: &mut [bool],
    useful_goals: &mut [Vec<bool>],
) {
    let index = graph.search_index();
    index.ready(graph, filter);
    let mode = Some(filter.mode);
    // (component, grasp) of every way in at one end.
    let ways_in = |near: &[(u32, f64)], useful: &[bool]| -> Vec<(u32, u32)> {
        let mut v: Vec<(u32, u32)> = entries(graph, near, mode)
            .filter(|&(_, g)| useful[g as usize])
            .map(|(k, g)| (index.component(filter, k), g))
            .collect();
        if filter.lift {
            for (&g, &hub) in &index.lifted_hub {
                if useful[g as usize] {
                    v.push((index.component(filter, hub), g));
                }
            }
        }
        v
    };
    let at_start = ways_in(near_start, useful_start);
    let at_goals: Vec<Vec<(u32, u32)>> =
        near_goals.iter().zip(useful_goals.iter()).map(|(near, useful)| ways_in(near, useful)).collect();
    // Components are named by a root node: one bit per node, since a stick's
    // goal has tens of thousands of ways in, and hashing them was 8 % of its query.
    let nodes = graph.nodes.len();
    let start_components = NodeSet::of(nodes, at_start.iter().map(|w| w.0));
    let goal_components = NodeSet::of(nodes, at_goals.iter().flatten().map(|w| w.0));
    let keep = |ways: &[(u32, u32)], useful: &mut [bool], other: &NodeSet| {
        useful.iter_mut().for_each(|u| *u = false);
        for &(c, g) in ways {
            if other.contains(c) {
                useful[g as usize] = true;
            }
        }
    };
    keep(&at_start, useful_start, &goal_components);
    for (ways, useful) in at_goals.iter().zip(useful_goals.iter_mut()) {
        keep(ways, useful, &start_components);
    }
}

/// An end with at most this many grasps left after the cheap rejections is
/// checked when connecting, not deferred.
const EAGER_AT_MOST: usize = 64;

/// How a query is connected ([`Query::with_options`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QueryOptions {
    /// Connect for this search mode only (searches in others panic); `None`:
    /// searchable in every mode.
    pub mode: Option<Mode>,
    /// Lifted transfers allowed (never in droop-only).
    pub lift: bool,
    /// Keep the start and goal exactly as given, up to none of the object's
    /// symmetries. By default an axisymmetric object's ends are turned about their
    /// own axis to the roll the graph was built at
    /// ([`super::symmetry::canonical_roll`]), and the goal may be met in any of its
    /// images under the object's half turns ([`super::symmetry::images`]): the
    /// same physical state. (The wire's name predates the half turns.)
    pub strict_roll: bool,
}

impl Default for QueryOptions {
    /// Every mode, lifts allowed, the goal up to the object's symmetries.
    fn default() -> Self {
        QueryOptions { mode: None, lift: true, strict_roll: false }
    }
}

impl<'g> Query<'g> {
    /// A query searchable in every mode, lifts allowed unless
    /// [`Query::without_lifts`] forbids them.
    pub fn new(graph: &'g Graph, world: &'g World<'g>, start: &Iso, goal: &Iso) -> Query<'g> {
        Self::with_options(graph, world, start, goal, QueryOptions::default())
    }

    /// A query that forbids lifted transfers from the start (the object stays on
    /// the table throughout: the paper's premise for objects the arm "cannot fully
    /// lift"); cheaper to connect than [`Query::new`] followed by
    /// [`Query::without_lifts`], since grasps useful only for a lift are not tried.
    pub fn new_without_lifts(graph: &'g Graph, world: &'g World<'g>, start: &Iso, goal: &Iso) -> Query<'g> {
        Self::with_options(graph, world, start, goal, QueryOptions { lift: false, ..Default::default() })
    }

    /// A query for one search mode only (as a server plans a request): grasps
    /// whose only ways on are nodes that mode excludes are not tried either. It
    /// answers searches in `mode` alone (others panic).
    pub fn for_mode(
        graph: &'g Graph,
        world: &'g World<'g>,
        start: &Iso,
        goal: &Iso,
        mode: Mode,
        lift: bool,
    ) -> Query<'g> {
        Self::with_options(
            graph,
            world,
            start,
            goal,
            QueryOptions { mode: Some(mode), lift, ..Default::default() },
        )
    }

    /// A query connected as `options` say.
    pub fn with_options(
        graph: &'g Graph,
        world: &'g World<'g>,
        start: &Iso,
        goal: &Iso,
        options: QueryOptions,
    ) -> Query<'g> {
        // The start as given (its roll brought to the graph's), the goal in each of
        // its images: the search ends in whichever it reaches first.
        let reference = graph.placements.first().map(|p| crate::math::iso_from_wire(&p.pose));
        let (start, goals) = match world.cell.object(&world.object.name) {
            Some(o) => (
                super::symmetry::canonical(o, reference.as_ref(), start, options.strict_roll),
                super::symmetry::images(o, reference.as_ref(), goal, options.strict_roll),
            ),
            None => (*start, vec![*goal]),
        };
        let lift = options.lift && options.mode != Some(Mode::DroopOnly);
        Self::connect(graph, world, &start, goals, lift, options.mode, true)
    }

    /// Connects `start` and every pose of `goals` (the goal and its variants).
    /// `informed`: grasps are narrowed to those whose ways in can meet
    /// ([`meeting_grasps`]). An end left with no terminal gets one reachable grasp
    /// of any kind if there is one, so that "unreachable" means no grasp of the
    /// database holds the object there, and a missing path is a missing path.
    fn connect(
        graph: &'g Graph,
        world: &'g World<'g>,
        start: &Iso,
        goals: Vec<Iso>,
        lift: bool,
        mode: Option<Mode>,
        informed: bool,
    ) -> Query<'g> {
        let goal = goals[0];
        let goal_stable = is_stable_pose(graph, &goal, world.collision.table_top);
        let s = &graph.settings;
        let near_start = near_poses(graph, world, start);
        let near_goal: Vec<Vec<(u32, f64)>> = goals.iter().map(|g| near_poses(graph, world, g)).collect();
        let direct = goals.iter().any(|g| slides_to(graph, start, g));
        let useful = |near: &[(u32, f64)]| useful_grasps(graph, world, near, lift, direct, mode);
        let mut useful_start = useful(&near_start);
        let mut useful_goals: Vec<Vec<bool>> = near_goal.iter().map(|near| useful(near)).collect();
        if informed && !direct {
            let filter = EdgeFilter { mode: mode.unwrap_or(Mode::Combined), lift };
            meeting_grasps(graph, filter, &near_start, &near_goal, &mut useful_start, &mut useful_goals);
        }
        // Deferred: the useful grasps left after the cheap rejections (an
        // informed search only; a direct slide needs its terminals' joints).
        let defer = informed && !direct;
        let deferred_at = |k: usize, pose: &Iso, useful: &[bool]| -> Vec<Deferred> {
            let ids = (0..useful.len() as u32).filter(|&g| useful[g as usize]);
            world
                .not_rejected_cheaply(pose, ids)
                .map(|grasp| Deferred {
                    variant: k as u16,
                    grasp,
                    checked: OnceLock::new(),
                    backs_out: OnceLock::new(),
                })
                .collect()
        };
        // An end with few such grasps is checked now, in parallel, instead: that
        // is cheap, and its exact set keeps the search's goal components and
        // bounds tight (deferring the scenarios' few dozen made their searches
        // explore components whose grasps then failed).
        let mut deferred_start = if defer { deferred_at(0, start, &useful_start) } else { Vec::new() };
        let mut deferred_goal: Vec<Deferred> = if defer {
            goals.iter().zip(&useful_goals).enumerate().flat_map(|(k, (g, u))| deferred_at(k, g, u)).collect()
        } else {
            Vec::new()
        };
        for d in [&mut deferred_start, &mut deferred_goal] {
            if d.len() <= EAGER_AT_MOST {
                d.clear();
            }
        }

        let eager = [deferred_start.is_empty(), deferred_goal.is_empty()];
        let mut starts =
            if eager[START] { terminals(world, s, start, 0, true, &useful_start) } else { Vec::new() };
        let mut stranded = [false; 2];
        if starts.is_empty() && deferred_start.is_empty() {
            starts = any_terminal(world, s, start, 0, true);
            stranded[0] = !starts.is_empty();
        }
        let mut goal_list: Vec<Terminal> = if !eager[GOAL] {
            Vec::new()
        } else {
            goals
                .iter()
                .zip(&useful_goals)
                .enumerate()
                .flat_map(|(k, (g, useful))| terminals(world, s, g, k as u16, goal_stable, useful))
                .collect()
        };
        if goal_list.is_empty() && deferred_goal.is_empty() {
            goal_list = goals
                .iter()
                .enumerate()
                .find_map(|(k, g)| {
                    Some(any_terminal(world, s, g, k as u16, goal_stable)).filter(|t| !t.is_empty())
                })
                .unwrap_or_default();
            stranded[1] = !goal_list.is_empty();
        }
        Query {
            stranded,
            graph,
            world,
            start: *start,
            starts,
            goals: goal_list,
            deferred: [deferred_start, deferred_goal],
            witness: Default::default(),
            near_start,
            goal_variants: goals,
            near_goal,
            goal_stable,
            allow_lift: lift,
            margin_floor: Some(super::margin_floor(world.mechanics.min_margin)),
            informed,
            mode,
            deadline: None,
            arm_side: None,
        }
    }

    /// Searches of this query give up at `deadline` (the request's).
    pub fn with_deadline(mut self, deadline: std::time::Instant) -> Self {
        self.deadline = Some(deadline);
        self
    }

    /// The arm starts the plan at `joints`: a first take into an arm with the
    /// wrist on the other side costs more (`Query::wrist_turn_cost`) (a transit that
    /// turns the wrist beside the object mostly finds no way: the numbers are at
    /// [`crate::motion::transit::TransitSettings`]).
    pub fn with_arm_start(mut self, joints: &Joints) -> Self {
        self.arm_side = Some(crate::robot::ur::wrist_side(joints));
        self
    }

    /// What a first take into an arm at `joints` costs besides the take: a
    /// regrasp's cost where it turns the wrist over from the arm's start (as
    /// much as trying elsewhere: over the duck-board's 21 planned bench tasks
    /// a first take found no transit 7 times, a re-search each; 2 with this cost).
    pub(super) fn wrist_turn_cost(&self, joints: &Joints) -> f64 {
        match self.arm_side {
            Some(side) if crate::robot::ur::wrist_side(joints) != side => self.graph.settings.costs.regrasp,
            _ => 0.0,
        }
    }

    /// Plan at the nominal figures: edges whose mechanics fail somewhere in the
    /// uncertainty box are taken too (`robust: false`; the plan says how it fares).
    pub fn nominal(mut self) -> Self {
        self.margin_floor = None;
        self
    }

    /// Whether this query takes only edges that hold over the uncertainty box.
    pub fn is_robust(&self) -> bool {
        self.margin_floor.is_some()
    }

    /// Forbid lifted transfers: the object stays on the table throughout (the
    /// paper's premise for objects the arm "cannot fully lift").
    pub fn without_lifts(mut self) -> Self {
        self.allow_lift = false;
        self
    }

    /// Plain Dijkstra: no heuristic, no component rejection, every useful grasp
    /// connected (so the query is connected again). Same answers, slower; the
    /// reference the tests hold the informed search to.
    pub fn uninformed(self) -> Self {
        let Query { graph, world, start, goal_variants, allow_lift, mode, arm_side, margin_floor, .. } = self;
        let mut q = Self::connect(graph, world, &start, goal_variants, allow_lift, mode, false);
        q.arm_side = arm_side;
        q.margin_floor = margin_floor;
        q
    }

    /// The grasps reachable at the start and at the goal (each once, however many
    /// branches reach it).
    /// (Every deferred grasp is checked now.)
    pub fn terminal_grasps(&self) -> (Vec<u32>, Vec<u32>) {
        let grasps = |ts: &[Terminal]| {
            let mut v: Vec<u32> = ts.iter().map(|t| t.grasp).collect();
            v.sort_unstable();
            v.dedup();
            v
        };
        (grasps(&self.terminals_of(START)), grasps(&self.terminals_of(GOAL)))
    }

    /// The branches of deferred grasp `k` of `end` ([`START`] or [`GOAL`])
    /// that pass that end's terminal checks, checked now if they were not yet.
    /// A start grasp's back-out is not among them: it matters for the first
    /// take only, and a search asks it of the plan it finds
    /// ([`Query::start_backs_out`]).
    pub(super) fn deferred_branches(&self, end: usize, k: usize, scratch: &mut Scratch) -> &[Joints] {
        let d = &self.deferred[end][k];
        d.checked.get_or_init(|| {
            let g = &self.world.grasps[d.grasp as usize];
            let (pose, backing_out) = match end {
                START => (&self.start, false),
                _ => (&self.goal_variants[d.variant as usize], self.goal_stable),
            };
            branches(self.world, &self.graph.settings, pose, g, backing_out, scratch)
        })
    }

    /// Checks every deferred grasp `k` of `end` with `wanted(k)` now, in parallel.
    pub(super) fn check_all(&self, end: usize, wanted: impl Fn(usize) -> bool + Sync) {
        use rayon::prelude::*;
        (0..self.deferred[end].len()).into_par_iter().filter(|&k| wanted(k)).for_each_init(
            Scratch::default,
            |scratch, k| {
                self.deferred_branches(end, k, scratch);
            },
        );
    }

    /// Asks the back-out of every branch of every deferred start grasp checked
    /// so far, in parallel.
    pub(super) fn check_back_outs(&self) {
        use rayon::prelude::*;
        (0..self.deferred[START].len()).into_par_iter().for_each_init(Scratch::default, |scratch, k| {
            self.start_backs_out(k, 0, scratch);
        });
    }

    /// Whether the open hand backs out of branch `b` of deferred start grasp
    /// `k` ([`World::backs_out`]), the grasp's branches checked first if need be.
    pub(super) fn start_backs_out(&self, k: usize, b: usize, scratch: &mut Scratch) -> bool {
        let d = &self.deferred[START][k];
        let branches = self.deferred_branches(START, k, scratch).to_vec();
        let g = &self.world.grasps[d.grasp as usize];
        let s = &self.graph.settings;
        d.backs_out
            .get_or_init(|| {
                branches.iter().map(|q| self.world.backs_out(&self.start, g, q, s, scratch)).collect()
            })
            .get(b)
            .copied()
            .unwrap_or(false)
    }

    /// Every terminal of `end`: those checked when connecting, or the deferred
    /// grasps' (all checked now, in parallel), or, when none of those is left,
    /// the witness that some other grasp reaches the end.
    pub(super) fn terminals_of(&self, end: usize) -> Vec<Terminal> {
        use rayon::prelude::*;
        let deferred = &self.deferred[end];
        if deferred.is_empty() {
            return if end == START { self.starts.clone() } else { self.goals.clone() };
        }
        let accepted =
            |k: usize, b: usize, scratch: &mut Scratch| end != START || self.start_backs_out(k, b, scratch);
        (0..deferred.len()).into_par_iter().for_each_init(Scratch::default, |scratch, k| {
            for b in 0..self.deferred_branches(end, k, scratch).len() {
                accepted(k, b, scratch);
            }
        });
        let mut scratch = Scratch::default();
        let checked: Vec<Terminal> = (0..deferred.len())
            .flat_map(|k| {
                let (grasp, variant) = (deferred[k].grasp, deferred[k].variant);
                let branches = self.deferred_branches(end, k, &mut scratch).to_vec();
                branches
                    .into_iter()
                    .enumerate()
                    .filter(|&(b, _)| accepted(k, b, &mut scratch))
                    .map(|(_, joints)| Terminal { grasp, joints, variant })
                    .collect::<Vec<_>>()
            })
            .collect();
        if checked.is_empty() { self.witness(end).to_vec() } else { checked }
    }

    /// A reachable grasp of any kind at `end`, for an end none of whose
    /// deferred grasps passed its checks (as [`Query::connect`] finds one for
    /// an end without useful terminals).
    fn witness(&self, end: usize) -> &[Terminal] {
        self.witness[end].get_or_init(|| {
            let s = &self.graph.settings;
            if end == START {
                return any_terminal(self.world, s, &self.start, 0, true);
            }
            self.goal_variants
                .iter()
                .enumerate()
                .find_map(|(k, g)| {
                    Some(any_terminal(self.world, s, g, k as u16, self.goal_stable)).filter(|t| !t.is_empty())
                })
                .unwrap_or_default()
        })
    }

    /// Whether the start's (`[0]`) or the goal's (`[1]`) terminals are only a
    /// witness ([`Query::stranded`]); deferred grasps are checked now.
    pub(super) fn stranded(&self) -> [bool; 2] {
        [START, GOAL].map(|end| {
            self.stranded[end]
                || (!self.deferred[end].is_empty() && {
                    let _ = self.terminals_of(end);
                    self.witness[end].get().is_some_and(|w| !w.is_empty())
                })
        })
    }
}

/// Whether `pose` rests on one of the graph's stable placements (any yaw, any place).
pub fn is_stable_pose(graph: &Graph, pose: &Iso, table_top: f64) -> bool {
    graph.placements.iter().any(|p| {
        let pl = crate::math::iso_from_wire(&p.pose);
        let rel = pose.rotation * pl.rotation.inverse();
        (rel * Vec3::z() - Vec3::z()).norm() < 1e-6
            && (pose.translation.vector.z - table_top - pl.translation.vector.z).abs() < 1e-4
    })
}
