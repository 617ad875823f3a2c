//! Search: from an object resting at a start pose to a goal pose, through the
//! graph, in one of three modes (A* over the graph plus the query's connected
//! start and goal states, [`super::query`]); edges a later motion check rejects
//! can be excluded for a lazy re-search.

use std::cmp::Ordering;
use std::collections::{BinaryHeap, HashSet};

// The search looks every popped node up in the goal's entries: std's SipHash
// was a few percent of a query.
use foldhash::HashMap;

use serde::{Deserialize, Serialize};

use super::bounds::Bounds;
use super::build::World;
use super::index::EdgeFilter;
use super::mode::{Mode, edge_allowed};
use super::query::{Query, Terminal, slides_to};
use super::{Graph, Node, Primitive};
use crate::collision::Scratch;
use crate::math::{Iso, Vec3, iso_to_wire};
use crate::robot::Joints;

/// The largest joint change between a terminal and the graph node it slides
/// to: two half-edges' worth (beyond it, a branch flip).
fn flip(graph: &Graph) -> f64 {
    2.0 * graph.settings.max_half_edge_joint_change
}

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

/// A heap entry: `f` = cost so far `g` + the heuristic's lower bound to the goal.
#[derive(Clone, Copy, PartialEq)]
struct Item {
    f: f64,
    g: f64,
    node: u32,
}
impl Eq for Item {}
impl Ord for Item {
    fn cmp(&self, o: &Self) -> Ordering {
        o.f.total_cmp(&self.f).then(self.node.cmp(&o.node))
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
    if query.starts.is_empty() {
        return Err(SearchError::StartUnreachable);
    }
    if query.goals.is_empty() && query.deferred.is_empty() {
        return Err(SearchError::GoalUnreachable);
    }
    let lift = query.allow_lift && mode != Mode::DroopOnly;
    let filter = EdgeFilter { mode, lift };
    let ends = Ends::connect(query, mode, lift);
    // A graph node reaches the goal only inside a (weakly connected) component of
    // this search's edges that holds a goal entry: any other is never queued, and
    // a query none of whose start entries is in one needs no search (unless a
    // direct slide joins start and goal).
    let bounds = Bounds::new(query, mode, filter, (ends.source, ends.g0), ends.into_goal.keys().copied());
    let found = if !ends.direct() && query.informed && !ends.meets(query, mode, &bounds) {
        Err(SearchError::NoPath(mode))
    } else {
        astar(query, mode, lift, blocked, &ends, &bounds)
    };
    match found {
        Ok((steps, cost)) => Ok(Plan { mode, cost, steps }),
        // Deferred goal grasps all failing is an unreachable goal, as if they
        // had been checked when connecting.
        Err(SearchError::NoPath(_)) if query.goal_terminals().is_empty() => Err(SearchError::GoalUnreachable),
        Err(e) => Err(e),
    }
}

/// The node of grasp `grasp` at graph pose `pose` whose arm configuration is
/// nearest `joints`, unless even that one is more than `flip` (a branch flip) away:
/// the node a terminal in `joints` slides to.
fn nearest_node(graph: &Graph, pose: u32, grasp: u32, joints: &Joints, flip: f64) -> Option<u32> {
    let change = |n: u32| match graph.nodes[n as usize] {
        Node::Held { joints: q, .. } => crate::robot::ur::max_joint_change(&q, joints),
        _ => f64::INFINITY,
    };
    graph
        .nodes_of(pose, grasp)
        .map(|n| (n, change(n)))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .filter(|&(_, c)| c <= flip)
        .map(|(n, _)| n)
}

/// The query's own states and their edges: `source` (the object resting at the
/// start, unheld), a start terminal per reachable start grasp from `source + 1`,
/// a goal terminal per checked goal grasp from `g0`, then from `d0` one state
/// per edge into a deferred goal grasp, up to `total`.
struct Ends {
    source: u32,
    g0: u32,
    d0: u32,
    total: u32,
    /// Edges out of the virtual start states.
    virtual_out: HashMap<u32, Vec<(u32, f64, Primitive)>>,
    /// Edges from graph nodes into the goal states.
    into_goal: HashMap<u32, Vec<(u32, f64, Primitive)>>,
    /// State `d0 + e` is deferred goal grasp `.0` entered from graph node `.1`
    /// by `.2`: a state per edge, since whether the edge exists (which branch
    /// the grasp is reached in) is known only once the grasp is checked.
    deferred: Vec<(u32, u32, Primitive)>,
}

impl Ends {
    fn connect(query: &Query, mode: Mode, lift: bool) -> Ends {
        let graph = query.graph;
        let (start, starts, goals) = (&query.start, &query.starts, &query.goals);
        let c = &graph.settings.costs;
        let n = graph.nodes.len() as u32;
        let source = n;
        let s0 = n + 1;
        let g0 = s0 + starts.len() as u32;
        let d0 = g0 + goals.len() as u32;
        // A terminal slides to the branch of each near pose nearest its own arm
        // configuration, unless even that one is a branch flip away.
        let flip = flip(graph);
        let grasp_nodes = |t: &Terminal, near: &[(u32, f64)]| -> Vec<(u32, f64)> {
            near.iter()
                .filter_map(|&(p, d)| nearest_node(graph, p, t.grasp, &t.joints, flip).map(|n| (n, d)))
                .collect()
        };
        let mut virtual_out: HashMap<u32, Vec<(u32, f64, Primitive)>> = HashMap::default();
        let slide = |d: f64| c.slide + c.slide_per_metre * d;
        let lifted_hub = &graph.search_index().lifted_hub;
        for (k, t) in starts.iter().enumerate() {
            let v = s0 + k as u32;
            virtual_out.entry(source).or_default().push((v, c.regrasp / 2.0, Primitive::Regrasp));
            let out = virtual_out.entry(v).or_default();
            for (node, cost) in grasp_nodes(t, &query.near_start) {
                out.push((node, cost, Primitive::Slide));
            }
            if mode != Mode::DroopOnly {
                if let Some(&hub) = lifted_hub.get(&t.grasp)
                    && lift
                {
                    out.push((hub, c.transfer / 2.0, Primitive::Lift));
                }
                // Release again at the start and take another grasp.
                out.push((source, c.regrasp / 2.0, Primitive::Release));
            }
            // Straight to a goal terminal with the same grasp (a short slide).
            for (j, gt) in goals.iter().enumerate() {
                let goal = &query.goal_variants[gt.variant as usize];
                let d = (start.translation.vector - goal.translation.vector).norm();
                if gt.grasp == t.grasp
                    && crate::robot::ur::max_joint_change(&gt.joints, &t.joints) <= flip
                    && slides_to(graph, start, goal)
                {
                    out.push((g0 + j as u32, slide(d), Primitive::Slide));
                }
            }
        }
        let mut into_goal: HashMap<u32, Vec<(u32, f64, Primitive)>> = HashMap::default();
        for (j, t) in goals.iter().enumerate() {
            let v = g0 + j as u32;
            for (node, cost) in grasp_nodes(t, &query.near_goal[t.variant as usize]) {
                into_goal.entry(node).or_default().push((v, cost, Primitive::Slide));
            }
            if lift && let Some(&hub) = lifted_hub.get(&t.grasp) {
                into_goal.entry(hub).or_default().push((v, c.transfer / 2.0, Primitive::Place));
            }
        }
        // Into a deferred grasp from every node it is held in at a near pose
        // (the check keeps the one its branch slides to), and by a place. The
        // near poses' nodes are walked once per goal variant, each looked up in
        // a table of the variant's deferred grasps.
        let mut deferred = Vec::new();
        let mut candidate = vec![u32::MAX; query.world.grasps.len()];
        for (variant, near) in query.near_goal.iter().enumerate() {
            let of_variant =
                || query.deferred.iter().enumerate().filter(move |(_, d)| d.variant as usize == variant);
            for (k, d) in of_variant() {
                candidate[d.grasp as usize] = k as u32;
            }
            for &(p, cost) in near {
                for node in graph.pose_offsets[p as usize]..graph.pose_offsets[p as usize + 1] {
                    if let Node::Held { grasp, .. } = graph.nodes[node as usize]
                        && candidate[grasp as usize] != u32::MAX
                    {
                        let v = d0 + deferred.len() as u32;
                        into_goal.entry(node).or_default().push((v, cost, Primitive::Slide));
                        deferred.push((candidate[grasp as usize], node, Primitive::Slide));
                    }
                }
            }
            for (k, d) in of_variant() {
                candidate[d.grasp as usize] = u32::MAX;
                if lift && let Some(&hub) = lifted_hub.get(&d.grasp) {
                    let v = d0 + deferred.len() as u32;
                    into_goal.entry(hub).or_default().push((v, c.transfer / 2.0, Primitive::Place));
                    deferred.push((k as u32, hub, Primitive::Place));
                }
            }
        }
        let total = d0 + deferred.len() as u32;
        Ends { source, g0, d0, total, virtual_out, into_goal, deferred }
    }

    /// The goal terminal state `v` (at least `g0`) stands for, if it exists: a
    /// checked goal grasp's, or a deferred one's once checked, if its edge does
    /// (a place needs a reachable branch, a slide the branch its node is nearest).
    fn goal_terminal(&self, query: &Query, v: u32, scratch: &mut Scratch) -> Option<Terminal> {
        if v < self.d0 {
            return Some(query.goals[(v - self.g0) as usize]);
        }
        let (k, from, primitive) = self.deferred[(v - self.d0) as usize];
        let d = &query.deferred[k as usize];
        let graph = query.graph;
        let flip = flip(graph);
        let joints = query.deferred_branches(k as usize, scratch).iter().find(|q| {
            match (primitive, graph.nodes[from as usize]) {
                (Primitive::Slide, Node::Held { pose, .. }) => {
                    nearest_node(graph, pose, d.grasp, q, flip) == Some(from)
                }
                _ => true,
            }
        })?;
        Some(Terminal { grasp: d.grasp, joints: *joints, variant: d.variant })
    }

    /// Whether a start terminal slides straight to a goal terminal.
    fn direct(&self) -> bool {
        self.virtual_out.iter().any(|(&v, out)| v > self.source && out.iter().any(|&(to, ..)| to >= self.g0))
    }

    /// Whether some start terminal enters a graph node that can lead to the goal.
    fn meets(&self, query: &Query, mode: Mode, bounds: &Bounds) -> bool {
        let index = query.graph.search_index();
        self.virtual_out
            .iter()
            .filter(|&(&v, _)| v > self.source)
            .flat_map(|(_, out)| out.iter().map(|&(to, ..)| to))
            .any(|to| to < self.source && index.allowed(mode, to) && bounds.leads_to_goal(to))
    }
}

/// A* from `ends.source` to the first goal terminal popped: its steps and cost.
fn astar(
    query: &Query,
    mode: Mode,
    lift: bool,
    blocked: &HashSet<(u32, u32)>,
    ends: &Ends,
    bounds: &Bounds,
) -> Result<(Vec<PlanStep>, f64), SearchError> {
    let graph = query.graph;
    let index = graph.search_index();
    let (n, source, g0) = (ends.source, ends.source, ends.g0);
    // Costs and back-pointers in per-thread buffers reused across queries: a
    // search touches a small part of a graph of half a million nodes, and
    // clearing two node-sized arrays per query cost more than the search.
    let mut buffers = SEARCH_BUFFERS.with(|b| b.take());
    buffers.reset(ends.total as usize);
    let SearchBuffers { best, touched } = &mut buffers;
    let mut heap = BinaryHeap::new();
    best[source as usize].cost = 0.0;
    touched.push(source);
    let unblocked = blocked.is_empty();
    heap.push(Item { f: bounds.start, g: 0.0, node: source });
    let mut reached = None;
    let mut scratch = Scratch::default();
    let mut pops = 0u32;
    let mut late = false;
    while let Some(Item { g: cost, node, .. }) = heap.pop() {
        // The clock is read every 256 pops (~70 µs of search).
        pops = pops.wrapping_add(1);
        if pops % 256 == 0 && query.deadline.is_some_and(|d| std::time::Instant::now() > d) {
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
            continue;
        }
        let mut relax = |to: u32, w: f64, p: Primitive, heap: &mut BinaryHeap<Item>| {
            let nc = cost + w;
            let b = &mut best[to as usize];
            if nc < b.cost {
                if b.cost == f64::INFINITY {
                    touched.push(to);
                }
                *b = Best { cost: nc, from: Some((node, p)) };
                let f = nc + bounds.h(to);
                if f.is_finite() {
                    heap.push(Item { f, g: nc, node: to });
                }
            }
        };
        if node < n {
            for e in graph.out_edges(node) {
                if edge_allowed(e.primitive, mode)
                    && (lift || !matches!(e.primitive, Primitive::Lift | Primitive::Place))
                    && index.allowed(mode, e.to)
                    && (unblocked || !blocked.contains(&(node, e.to)))
                {
                    relax(e.to, e.cost as f64, e.primitive, &mut heap);
                }
            }
            if let Some(list) = ends.into_goal.get(&node) {
                for &(to, w, p) in list {
                    if !blocked.contains(&(node, to)) {
                        relax(to, w, p, &mut heap);
                    }
                }
            }
        } else if let Some(list) = ends.virtual_out.get(&node) {
            for &(to, w, p) in list {
                if (to >= n || index.allowed(mode, to)) && !blocked.contains(&(node, to)) {
                    relax(to, w, p, &mut heap);
                }
            }
        }
    }
    let result = reached.map(|(end, t)| (unwind(query, end, &t, best), best[end as usize].cost));
    SEARCH_BUFFERS.with(|b| b.replace(buffers));
    if late {
        return Err(SearchError::DeadlineExceeded);
    }
    result.ok_or(SearchError::NoPath(mode))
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
            self.best.resize(n, Best::UNREACHED);
        }
    }
}

thread_local! {
    static SEARCH_BUFFERS: std::cell::RefCell<SearchBuffers> = Default::default();
}

/// The plan steps from the query's source to `end` (the goal terminal
/// `goal`), following the back-pointers.
fn unwind(query: &Query, end: u32, goal: &Terminal, best: &[Best]) -> Vec<PlanStep> {
    let graph = query.graph;
    let n = graph.nodes.len() as u32;
    let (source, s0) = (n, n + 1);
    let g0 = s0 + query.starts.len() as u32;
    let (start, starts) = (&query.start, &query.starts);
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
                        (graph.poses[pose as usize].iso(), Some(grasp), Some(joints), Some(v))
                    }
                    Node::Released { pose } => (graph.poses[pose as usize].iso(), None, None, Some(v)),
                    Node::Lifted { grasp } => (Iso::identity(), Some(grasp), None, Some(v)),
                }
            } else if v == source {
                (*start, None, None, None)
            } else if v < g0 {
                let t = &starts[(v - s0) as usize];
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
