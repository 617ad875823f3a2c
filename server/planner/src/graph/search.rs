//! Search: from an object resting at a start pose to a goal pose, through the
//! graph, in one of three modes (A* over the graph plus the query's connected
//! start and goal states, [`super::query`]); edges a later motion check rejects
//! can be excluded for a lazy re-search.

use std::cmp::Ordering;
use std::collections::{BinaryHeap, HashSet};
use std::sync::atomic::{AtomicBool, Ordering as AtomicOrdering};

use serde::{Deserialize, Serialize};

use super::bounds::Bounds;
use super::build::World;
use super::ends::Ends;
use super::index::EdgeFilter;
use super::mode::Mode;
use super::prefetch::prefetch_at;
use super::query::Query;
use super::terminal::{GOAL, START, Terminal};
use super::{Graph, Node, Primitive};
use crate::collision::Scratch;
use crate::math::{Iso, Vec3, iso_to_wire};
use crate::robot::Joints;

/// Why a search failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SearchError {
    #[error("no reachable collision-free grasp at the start pose")]
    StartUnreachable,
    #[error("no reachable collision-free grasp at the goal pose")]
    GoalUnreachable,
    #[error("no path from start to goal in mode {0:?}")]
    NoPath(Mode),
    #[error("the deadline passed during the search")]
    DeadlineExceeded,
}

/// One step of a plan: the primitive that leads to this state, and the state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanStep {
    pub primitive: Option<Primitive>,
    pub object: repose_proto::Pose,
    pub grasp: Option<u32>,
    pub joints: Option<Joints>,
    /// The node in the graph (`None` for the connected start and goal states).
    pub node: Option<u32>,
    /// The search vertex: the graph node, or (for the connected start and goal
    /// states) a query-local id above the graph's. Pairs of vertices are what
    /// [`Query::search`] blocks, so a rejected connection can be blocked too.
    #[serde(default)]
    pub vertex: u32,
}

/// A found plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    pub mode: Mode,
    pub cost: f64,
    pub steps: Vec<PlanStep>,
}

impl Plan {
    /// The primitives along the plan, runs of slides merged: the paper's sequence
    /// of critical poses (`Grasp` ≡ the initial regrasp edge).
    pub fn primitives(&self) -> Vec<Primitive> {
        let mut out: Vec<Primitive> = Vec::new();
        for p in self.steps.iter().filter_map(|s| s.primitive) {
            if !(p == Primitive::Slide && out.last() == Some(&Primitive::Slide)) {
                out.push(p);
            }
        }
        out
    }

    /// The steps where the primitive changes (and the last): critical poses.
    pub fn critical(&self) -> Vec<&PlanStep> {
        let mut out: Vec<&PlanStep> = Vec::new();
        for (i, s) in self.steps.iter().enumerate() {
            let next = self.steps.get(i + 1).and_then(|n| n.primitive);
            if i == 0
                || i + 1 == self.steps.len()
                || next != s.primitive
                || s.grasp != self.steps[i - 1].grasp
            {
                out.push(s);
            }
        }
        out
    }

    /// Runs of consecutive droop edges: one in-hand grasp transition each.
    pub fn droop_runs(&self) -> usize {
        let p: Vec<Option<Primitive>> = self.steps.iter().map(|s| s.primitive).collect();
        (0..p.len())
            .filter(|&i| p[i] == Some(Primitive::Droop) && (i == 0 || p[i - 1] != Some(Primitive::Droop)))
            .count()
    }

    /// Number of release–regrasp pairs.
    pub fn regrasps(&self) -> usize {
        self.steps.iter().filter(|s| s.primitive == Some(Primitive::Release)).count()
    }
}

/// A heap entry: `f` = cost so far `g` + the heuristic's lower bound to the
/// goal. Both are non-negative, so their bit patterns order as they do: the
/// heap compares integers (`f64::total_cmp` on each was a third of its pops).
#[derive(Clone, Copy, PartialEq, Eq)]
struct Item {
    f: u64,
    g: u64,
    node: u32,
}

impl Item {
    fn new(f: f64, g: f64, node: u32) -> Item {
        debug_assert!(f.is_sign_positive() && g.is_sign_positive(), "f {f}, g {g}");
        Item { f: f.to_bits(), g: g.to_bits(), node }
    }

    fn g(&self) -> f64 {
        f64::from_bits(self.g)
    }
}

impl Ord for Item {
    fn cmp(&self, o: &Self) -> Ordering {
        // Ties toward the deeper state: a deferred start grasp whose bound
        // equals the plan's cost is then never checked.
        o.f.cmp(&self.f).then(self.g.cmp(&o.g)).then(self.node.cmp(&o.node))
    }
}
impl PartialOrd for Item {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}

/// Plans from the object resting (not held) at `start` to the object at `goal`,
/// never using an edge in `blocked` (pairs of graph node ids).
pub fn plan(
    graph: &Graph,
    world: &World,
    start: &Iso,
    goal: &Iso,
    mode: Mode,
    blocked: &HashSet<(u32, u32)>,
) -> Result<Plan, SearchError> {
    Query::new(graph, world, start, goal).search(mode, blocked)
}

/// What a connected query's search answers, and why it failed when it did.
impl Query<'_> {
    /// Why `error` (from this query's search in `mode`) happened, in words a
    /// robot programmer can act on: the grasps at an unreachable end counted by
    /// what rejects them, or for a missing path what each end reaches and what
    /// the mode cannot do.
    pub fn explain(&self, world: &World, mode: Mode, error: &SearchError) -> String {
        let s = &self.graph.settings;
        let pitch = |pose: &Iso| (pose.rotation * Vec3::x()).z.abs().asin().to_degrees();
        let goal = &self.goal_variants[0];
        match error {
            SearchError::DeadlineExceeded => "the request's deadline passed while searching".into(),
            SearchError::StartUnreachable => format!("start: {}", world.diagnose(&self.start, s, true)),
            SearchError::GoalUnreachable => format!("goal: {}", world.diagnose(goal, s, self.goal_stable)),
            SearchError::NoPath(_) => {
                let (a, b) = self.terminal_grasps();
                let stranded = self.stranded();
                let mut why = match stranded {
                    [true, _] | [_, true] => format!(
                        "the {} is reachable, but by no grasp that leads into a part of the graph the {} \
                         can be reached from in {mode:?}",
                        if stranded[0] { "start" } else { "goal" },
                        if stranded[0] { "goal" } else { "start" },
                    ),
                    _ => format!(
                        "{} grasp(s) reach the start and {} the goal, but no chain of {mode:?} edges joins them",
                        a.len(),
                        b.len()
                    ),
                };
                if mode == Mode::RegraspOnly && !self.goal_stable {
                    why += &format!("; regrasp-only cannot end tilted (goal pitch {:.0}°)", pitch(goal));
                }
                if mode == Mode::DroopOnly {
                    why += "; droop-only keeps its first grasp: the start's grasps must droop to the goal";
                }
                if !self.allow_lift {
                    why += "; lifted transfers are off";
                }
                if self.near_goal.iter().all(|n| n.is_empty()) {
                    why += &format!(
                        "; the goal is within {:.2} m and half a yaw step of no graph pose \
                         (bouquets every {}° up to {}°)",
                        1.5 * s.grid_spacing,
                        s.pitch_step_deg,
                        s.max_pitch_deg
                    );
                }
                why
            }
        }
    }

    /// Searches in `mode`, never using an edge in `blocked` (pairs of
    /// [`super::PlanStep::vertex`] ids: graph nodes, or this query's start and goal states).
    pub fn search(&self, mode: Mode, blocked: &HashSet<(u32, u32)>) -> Result<Plan, SearchError> {
        assert!(
            self.mode.is_none_or(|m| m == mode),
            "a query connected for {:?} searched in {mode:?}",
            self.mode
        );
        search_query(self, mode, blocked)
    }
}

/// The search of `query` in `mode`, in the paper's order: the query's start and
/// goal states joined to the graph ([`Ends`]), the goal's components and the
/// heuristic ([`Bounds`]), then A* over graph and virtual states.
pub(super) fn search_query(
    query: &Query,
    mode: Mode,
    blocked: &HashSet<(u32, u32)>,
) -> Result<Plan, SearchError> {
    // The regrasp component has stable placements only: it cannot end tilted.
    if mode == Mode::RegraspOnly && !query.goal_stable {
        return Err(SearchError::NoPath(mode));
    }
    if query.starts.is_empty() && query.deferred[START].is_empty() {
        return Err(SearchError::StartUnreachable);
    }
    if query.goals.is_empty() && query.deferred[GOAL].is_empty() {
        // An unreachable start is said first, whether or not its grasps were checked.
        return Err(if query.terminals_of(START).is_empty() {
            SearchError::StartUnreachable
        } else {
            SearchError::GoalUnreachable
        });
    }
    let found = screened_search(query, mode, blocked);
    match found {
        Ok((steps, cost)) => Ok(Plan { mode, cost, steps }),
        // An end whose deferred grasps all fail their checks is unreachable, as
        // if they had been checked when connecting.
        Err(SearchError::NoPath(_)) if query.terminals_of(START).is_empty() => {
            Err(SearchError::StartUnreachable)
        }
        Err(SearchError::NoPath(_)) if query.terminals_of(GOAL).is_empty() => {
            Err(SearchError::GoalUnreachable)
        }
        Err(e) => Err(e),
    }
}

/// Goal states that fail their checks before [`astar`] asks for the goal to be
/// screened: a stick's goal has thousands of deferred grasps, nearly all fine,
/// and screening it on the first failure cost its p99 7 ms; a duck-board goal
/// that fails one usually fails dozens.
const GOAL_FAILURES_BEFORE_SCREEN: usize = 8;

/// What one search ends with, short of an error.
enum Searched {
    Found(Vec<PlanStep>, f64),
    /// Grasps of this end ([`START`] or [`GOAL`]) fail their deferred checks
    /// often: check them all and search again ([`screened_search`]).
    Screen(usize),
}

/// The search of `query` in `mode` with deferred grasps. An end whose grasps
/// turn out to fail often (the duck-board's: goal states that fail their
/// checks, two first takes that cannot back out) is checked whole, in
/// parallel, and the search starts again on states, components and bounds that
/// hold only grasps that pass. A screened goal screens the start's back-outs
/// too: a crowded goal comes with a crowded start, whose first takes would
/// otherwise fail one whole search at a time (the duck-board's planned tasks:
/// p90 19 → 10 ms). A failing search then stops as early as one whose grasps
/// were checked when connecting, and a plan stays optimal: only states that
/// cannot exist are dropped. An end that passes its checks is never checked
/// whole.
fn screened_search(
    query: &Query,
    mode: Mode,
    blocked: &HashSet<(u32, u32)>,
) -> Result<(Vec<PlanStep>, f64), SearchError> {
    let done = AtomicBool::new(false);
    rayon::in_place_scope(|scope| {
        let mut ahead = Some(|order: Vec<usize>| {
            let done = &done;
            scope.spawn(move |_| check_starts_ahead(query, &order, done));
        });
        let found = screened_search_with(query, mode, blocked, &mut |order| {
            if let Some(spawn) = ahead.take() {
                spawn(order);
            }
        });
        done.store(true, AtomicOrdering::Relaxed);
        found
    })
}

/// A start with fewer deferred grasps that lead anywhere than this has them
/// checked by the search alone.
const CHECK_AHEAD_FROM: usize = 8;

/// Checks the deferred start grasps `order` (the order the search pops them
/// in) on another thread while the search runs, until it is `done`: the
/// search pops nine in ten of a start pose's hundred grasps, and checking each
/// as it was popped was a quarter of a stick query, on one core of two. (Each
/// grasp is checked once, by whichever thread asks first: the other waits.)
fn check_starts_ahead(query: &Query, order: &[usize], done: &AtomicBool) {
    let mut scratch = Scratch::default();
    for &k in order {
        if done.load(AtomicOrdering::Relaxed) {
            break;
        }
        query.deferred_branches(START, k, &mut scratch);
    }
}

/// [`screened_search`], handing the first search's start grasps, in the order
/// it will pop them, to `ahead` to check meanwhile.
fn screened_search_with(
    query: &Query,
    mode: Mode,
    blocked: &HashSet<(u32, u32)>,
    ahead: &mut dyn FnMut(Vec<usize>),
) -> Result<(Vec<PlanStep>, f64), SearchError> {
    let lift = query.allow_lift && mode != Mode::DroopOnly;
    let filter = EdgeFilter { mode, lift };
    let mut screened = [false; 2];
    loop {
        let mut ends = Ends::connect(query, mode, lift);
        // A graph node reaches the goal only inside a (weakly connected)
        // component of this search's edges that holds a goal entry: any other
        // is never queued, and a query none of whose start entries is in one
        // needs no search (unless a direct slide joins start and goal).
        let bounds = Bounds::new(query, mode, filter, (ends.source, ends.g0), ends.into_goal.keys().copied());
        ends.weigh_starts(query, mode, lift, &bounds);
        if !ends.direct() && query.informed && !ends.meets(query, mode, &bounds) {
            return Err(SearchError::NoPath(mode));
        }
        let order = ends.start_order();
        if order.len() >= CHECK_AHEAD_FROM && rayon::current_num_threads() > 1 {
            ahead(order);
        }
        let search = |rejected: &HashSet<u32>| {
            astar(query, (mode, lift), blocked, rejected, &ends, &bounds, !screened[GOAL])
        };
        match first_take_backs_out(query, &ends, !screened[START], search)? {
            Searched::Found(steps, cost) => return Ok((steps, cost)),
            Searched::Screen(end) => {
                query.check_all(end, |_| true);
                // A goal whose grasps keep failing is a crowded one (the
                // duck-board's, low and wide): its start's first takes tend to
                // fail backing out too, each failure a whole search again.
                if !screened[START] {
                    query.check_back_outs();
                    screened[START] = true;
                }
                screened[end] = true;
            }
        }
    }
}

/// `search(rejected)` until the plan it finds takes a start grasp the open hand
/// backs out of (a deferred start grasp's back-out is asked of the plan's first
/// take alone; one that fails is rejected and the search runs again, which
/// keeps the plan optimal among the grasps that pass). With `screen`, a second
/// failure asks for the start to be screened instead.
fn first_take_backs_out(
    query: &Query,
    ends: &Ends,
    screen: bool,
    mut search: impl FnMut(&HashSet<u32>) -> Result<Searched, SearchError>,
) -> Result<Searched, SearchError> {
    let mut rejected = HashSet::new();
    let mut scratch = Scratch::default();
    loop {
        let (steps, cost) = match search(&rejected)? {
            Searched::Found(steps, cost) => (steps, cost),
            other => return Ok(other),
        };
        let take = steps.get(1).map(|s| s.vertex);
        match take.and_then(|v| ends.deferred_start(v).map(|kb| (v, kb))) {
            Some((v, (k, b))) if !query.start_backs_out(k, b, &mut scratch) => {
                if screen && !rejected.is_empty() {
                    return Ok(Searched::Screen(START));
                }
                rejected.insert(v);
            }
            _ => return Ok(Searched::Found(steps, cost)),
        }
    }
}

/// A* from `ends.source` to the first goal terminal popped: its steps and cost.
/// Deferred start states in `rejected` are not entered. With `screen`, the
/// first goal state that fails its check stops the search
/// ([`Searched::Screen`]).
fn astar(
    query: &Query,
    (mode, lift): (Mode, bool),
    blocked: &HashSet<(u32, u32)>,
    rejected: &HashSet<u32>,
    ends: &Ends,
    bounds: &Bounds,
    screen: bool,
) -> Result<Searched, SearchError> {
    let graph = query.graph;
    let index = graph.search_index();
    let (n, source, g0) = (ends.source, ends.source, ends.g0);
    let filter = EdgeFilter { mode, lift };
    // Costs and back-pointers in per-thread buffers reused across queries: a
    // search touches a small part of a graph of half a million nodes, and
    // clearing two node-sized arrays per query cost more than the search.
    let mut buffers = SEARCH_BUFFERS.with(|b| b.take());
    buffers.reset(ends.total as usize);
    let SearchBuffers { best, touched } = &mut buffers;
    let mut heap = BinaryHeap::new();
    best[source as usize].cost = 0.0;
    touched.push(source);
    let blocked = Blocked::of(blocked);
    heap.push(Item::new(bounds.start, 0.0, source));
    let mut reached = None;
    let mut scratch = Scratch::default();
    let (mut screen_goal, mut goal_failures) = (false, 0);
    let mut pops = 0u32;
    let mut late = false;
    while let Some(item) = heap.pop() {
        let (cost, node) = (item.g(), item.node);
        // The clock is read every 256 pops (~70 µs of search).
        pops = pops.wrapping_add(1);
        if pops.is_multiple_of(256) && query.deadline.is_some_and(|d| std::time::Instant::now() > d) {
            late = true;
            break;
        }
        if cost > best[node as usize].cost {
            continue;
        }
        if node >= g0 {
            // A deferred goal grasp is checked here, when first needed.
            if let Some(t) = ends.goal_terminal(query, node, &mut scratch) {
                reached = Some((node, t));
                break;
            }
            // A goal whose states keep failing has grasps that mostly do (the
            // duck-board's): screen it.
            goal_failures += 1;
            if screen && goal_failures == GOAL_FAILURES_BEFORE_SCREEN {
                screen_goal = true;
                break;
            }
            continue;
        }
        if node < n {
            // Everything the relaxations will read of the neighbours, asked for
            // at once (the misses overlap).
            for e in graph.out_edges(node) {
                prefetch_at(best, e.to as usize);
                prefetch_at(&graph.offsets, e.to as usize);
                index.prefetch(filter, e.to);
            }
        }
        let mut relax = |to: u32, w: f64, p: Primitive, heap: &mut BinaryHeap<Item>| {
            let nc = cost + w;
            let b = &mut best[to as usize];
            if nc < b.cost {
                if b.cost == f64::INFINITY {
                    touched.push(to);
                }
                *b = Best { cost: nc, from: Some((node, p)) };
                let f = nc + ends.h(to, bounds);
                if f.is_finite() {
                    // Its edges, for when it is popped (often next: ties go deeper).
                    if let Some(&first) = graph.offsets.get(to as usize) {
                        prefetch_at(&graph.edges, first as usize);
                    }
                    heap.push(Item::new(f, nc, to));
                }
            }
        };
        let blocked = blocked.from(node);
        if node < n {
            for e in graph.out_edges(node) {
                if filter.takes(e.primitive())
                    && e.robust_at(query.margin_floor)
                    && index.allowed(mode, e.to)
                    && !blocked.contains(e.to)
                {
                    relax(e.to, e.cost() as f64, e.primitive(), &mut heap);
                }
            }
            if let Some(list) = ends.into_goal.get(&node) {
                for &(to, w, p) in list {
                    if !blocked.contains(to) {
                        relax(to, w, p, &mut heap);
                    }
                }
            }
        } else if ends.is_deferred_start(node) {
            // A deferred start grasp is checked here, and its edges made
            // (unless its back-out was asked already, and failed).
            if !rejected.contains(&node)
                && !ends.backs_out_known_false(query, node)
                && let Some(t) = ends.start_terminal(query, node, &mut scratch)
            {
                // Its take's cost is known only now: a take that turns the
                // wrist waits in the queue for what it costs on top (the
                // source is its only way in, entered at cost 0).
                let turn = query.wrist_turn_cost(&t.joints);
                let nc = super::ends::take_cost(query) + turn;
                if turn > 0.0 && cost < nc {
                    best[node as usize].cost = nc;
                    heap.push(Item::new(nc + ends.h(node, bounds), nc, node));
                    continue;
                }
                for (to, w, p) in ends.start_edges(query, &t, mode, lift) {
                    if index.allowed(mode, to) && !blocked.contains(to) {
                        relax(to, w, p, &mut heap);
                    }
                }
            }
        } else if let Some(list) = ends.virtual_out.get(&node) {
            for &(to, w, p) in list {
                if (to >= n || index.allowed(mode, to)) && !blocked.contains(to) {
                    relax(to, w, p, &mut heap);
                }
            }
        }
    }
    let result = reached.map(|(end, t)| (unwind(query, ends, end, &t, best), best[end as usize].cost));
    SEARCH_BUFFERS.with(|b| b.replace(buffers));
    if late {
        return Err(SearchError::DeadlineExceeded);
    }
    if screen_goal {
        return Ok(Searched::Screen(GOAL));
    }
    result.map(|(steps, cost)| Searched::Found(steps, cost)).ok_or(SearchError::NoPath(mode))
}

/// The blocked edges of one search, by the node they leave: a re-search
/// relaxes every edge of every node it pops, and hashing each with std's
/// SipHash was 5 % of the duck-board's planned tasks.
struct Blocked(foldhash::HashMap<u32, Vec<u32>>);

impl Blocked {
    fn of(blocked: &HashSet<(u32, u32)>) -> Blocked {
        let mut by_node: foldhash::HashMap<u32, Vec<u32>> = foldhash::HashMap::default();
        for &(from, to) in blocked {
            by_node.entry(from).or_default().push(to);
        }
        Blocked(by_node)
    }

    /// The nodes the edges out of `node` may not reach.
    fn from(&self, node: u32) -> BlockedFrom<'_> {
        BlockedFrom(if self.0.is_empty() { &[] } else { self.0.get(&node).map_or(&[], Vec::as_slice) })
    }
}

/// [`Blocked::from`] one node: a handful at most.
struct BlockedFrom<'a>(&'a [u32]);

impl BlockedFrom<'_> {
    fn contains(&self, to: u32) -> bool {
        !self.0.is_empty() && self.0.contains(&to)
    }
}

/// Per-thread search buffers, `reset` only where the last search wrote.
#[derive(Default)]
struct SearchBuffers {
    best: Vec<Best>,
    touched: Vec<u32>,
}

/// A vertex's best cost so far and the step that reached it, side by side (one
/// memory access per relaxation).
#[derive(Clone, Copy)]
struct Best {
    cost: f64,
    from: Option<(u32, Primitive)>,
}

impl Best {
    const UNREACHED: Best = Best { cost: f64::INFINITY, from: None };
}

impl SearchBuffers {
    fn reset(&mut self, n: usize) {
        for &v in &self.touched {
            if let Some(b) = self.best.get_mut(v as usize) {
                *b = Best::UNREACHED;
            }
        }
        self.touched.clear();
        if self.best.len() < n {
            self.best = super::huge_pages::filled(n, Best::UNREACHED);
        }
    }
}

thread_local! {
    static SEARCH_BUFFERS: std::cell::RefCell<SearchBuffers> = Default::default();
}

/// The plan steps from the query's source to `end` (the goal terminal
/// `goal`), following the back-pointers.
fn unwind(query: &Query, ends: &Ends, end: u32, goal: &Terminal, best: &[Best]) -> Vec<PlanStep> {
    let graph = query.graph;
    let n = graph.nodes.len() as u32;
    let (source, g0) = (ends.source, ends.g0);
    let start = &query.start;
    // (A start state on the path was checked when the search popped it.)
    let mut scratch = Scratch::default();
    let mut chain = vec![(end, None)];
    let mut cur = end;
    while let Some((p, prim)) = best[cur as usize].from {
        chain.last_mut().expect("non-empty").1 = Some(prim);
        chain.push((p, None));
        cur = p;
    }
    chain.reverse();
    chain
        .into_iter()
        .map(|(v, primitive)| {
            let (object, grasp, joints, node) = if v < n {
                match graph.nodes[v as usize] {
                    Node::Held { pose, grasp, joints } => {
                        (graph.poses[pose as usize].iso(), Some(grasp), Some(joints.get()), Some(v))
                    }
                    Node::Released { pose } => (graph.poses[pose as usize].iso(), None, None, Some(v)),
                    Node::Lifted { grasp } => (Iso::identity(), Some(grasp), None, Some(v)),
                }
            } else if v == source {
                (*start, None, None, None)
            } else if v < g0 {
                let t =
                    ends.start_terminal(query, v, &mut scratch).expect("a start state on the path exists");
                (*start, Some(t.grasp), Some(t.joints), None)
            } else {
                // Only the last state is a goal state: goal states have no way on.
                debug_assert_eq!(v, end);
                (query.goal_variants[goal.variant as usize], Some(goal.grasp), Some(goal.joints), None)
            };
            PlanStep { primitive, object: iso_to_wire(&object), grasp, joints, node, vertex: v }
        })
        .collect()
}
