//! Search: from an object resting at a start pose to a goal pose, through the
//! graph, in one of three modes (A* over the graph plus the query's connected
//! start and goal states, [`super::query`]); edges a later motion check rejects
//! can be excluded for a lazy re-search.

use std::cmp::Ordering;
use std::collections::{BinaryHeap, HashMap, HashSet};

use serde::{Deserialize, Serialize};

use super::build::World;
use super::index::EdgeFilter;
use super::query::{Query, Terminal, slides_to};
use super::{Graph, Node, PoseKind, Primitive};
use crate::math::{Iso, Vec3, iso_to_wire};
use crate::robot::Joints;

/// Which adjustments the search may use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Mode {
    /// Stable placements only: slide, lifted transfer, release and regrasp.
    RegraspOnly,
    /// Bouquet poses only: one initial grasp, then slides (translations) and droops.
    DroopOnly,
    /// Everything.
    Combined,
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

pub(super) fn node_allowed(graph: &Graph, n: u32, mode: Mode) -> bool {
    match (mode, graph.nodes[n as usize]) {
        (Mode::Combined, _) => true,
        (Mode::RegraspOnly, Node::Held { pose, .. }) => {
            !matches!(graph.poses[pose as usize].kind, PoseKind::Bouquet { pitch, .. } if pitch > 0)
        }
        (Mode::RegraspOnly, _) => true,
        (Mode::DroopOnly, Node::Held { pose, .. }) => {
            matches!(graph.poses[pose as usize].kind, PoseKind::Bouquet { .. })
        }
        (Mode::DroopOnly, _) => false,
    }
}

pub(super) fn edge_allowed(p: Primitive, mode: Mode) -> bool {
    match mode {
        Mode::Combined => true,
        Mode::RegraspOnly => p != Primitive::Droop,
        Mode::DroopOnly => matches!(p, Primitive::Slide | Primitive::Droop),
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

pub(super) fn search_query(
    query: &Query,
    mode: Mode,
    blocked: &HashSet<(u32, u32)>,
) -> Result<Plan, SearchError> {
    let graph = query.graph;
    // The regrasp component has stable placements only: it cannot end tilted.
    if mode == Mode::RegraspOnly && !query.goal_stable {
        return Err(SearchError::NoPath(mode));
    }
    let start = &query.start;
    let c = &graph.settings.costs;
    let (starts, goals) = (&query.starts, &query.goals);
    if starts.is_empty() {
        return Err(SearchError::StartUnreachable);
    }
    if goals.is_empty() {
        return Err(SearchError::GoalUnreachable);
    }
    let lift = query.allow_lift && mode != Mode::DroopOnly;
    let filter = EdgeFilter { mode, lift };
    let index = graph.search_index();
    let n = graph.nodes.len() as u32;
    // Virtual ids: n = start (object resting at start), n+1.. = start terminals,
    // then goal terminals.
    let source = n;
    let s0 = n + 1;
    let g0 = s0 + starts.len() as u32;
    let total = g0 + goals.len() as u32;
    // A terminal slides to the branch of each near pose nearest its own arm
    // configuration, unless even that one is a branch flip away.
    let flip = 2.0 * graph.settings.max_half_edge_joint_change;
    let grasp_nodes = |t: &Terminal, near: &[(u32, f64)]| -> Vec<(u32, f64)> {
        near.iter()
            .filter_map(|&(p, d)| {
                let held = |n: u32| match graph.nodes[n as usize] {
                    Node::Held { joints, .. } => crate::robot::ur::max_joint_change(&joints, &t.joints),
                    _ => f64::INFINITY,
                };
                graph
                    .nodes_of(p, t.grasp)
                    .map(|n| (n, held(n)))
                    .min_by(|a, b| a.1.total_cmp(&b.1))
                    .filter(|&(_, change)| change <= flip)
                    .map(|(n, _)| (n, d))
            })
            .collect()
    };
    let (near_start, near_goal) = (&query.near_start, &query.near_goal);
    // Virtual adjacency.
    let mut virtual_out: HashMap<u32, Vec<(u32, f64, Primitive)>> = HashMap::new();
    let slide = |d: f64| c.slide + c.slide_per_metre * d;
    let lifted_hub = &index.lifted_hub;
    for (k, t) in starts.iter().enumerate() {
        let v = s0 + k as u32;
        virtual_out.entry(source).or_default().push((v, c.regrasp / 2.0, Primitive::Regrasp));
        let out = virtual_out.entry(v).or_default();
        for (node, cost) in grasp_nodes(t, near_start) {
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
    let mut into_goal: HashMap<u32, Vec<(u32, f64, Primitive)>> = HashMap::new();
    for (j, t) in goals.iter().enumerate() {
        let v = g0 + j as u32;
        for (node, cost) in grasp_nodes(t, &near_goal[t.variant as usize]) {
            into_goal.entry(node).or_default().push((v, cost, Primitive::Slide));
        }
        if lift && let Some(&hub) = lifted_hub.get(&t.grasp) {
            into_goal.entry(hub).or_default().push((v, c.transfer / 2.0, Primitive::Place));
        }
    }

    // A graph node reaches the goal only inside a (weakly connected) component of
    // this search's edges that holds a goal entry: any other is never queued, and
    // a query none of whose start entries is in one needs no search (unless a
    // direct slide joins start and goal).
    let mut goal_components: Vec<u32> =
        into_goal.keys().filter(|&&k| index.allowed(mode, k)).map(|&k| index.component(filter, k)).collect();
    goal_components.sort_unstable();
    goal_components.dedup();
    let leads_to_goal = |v: u32| goal_components.binary_search(&index.component(filter, v)).is_ok();
    let direct = virtual_out.iter().any(|(&v, out)| v > source && out.iter().any(|&(to, ..)| to >= g0));
    if !direct && query.informed {
        let meets = virtual_out
            .iter()
            .filter(|&(&v, _)| v > source)
            .flat_map(|(_, out)| out.iter().map(|&(to, ..)| to))
            .any(|to| to < n && index.allowed(mode, to) && leads_to_goal(to));
        if !meets {
            return Err(SearchError::NoPath(mode));
        }
    }

    // A*: the heuristic is the cheapest way to move the object frame to the goal
    // at the graph's lowest cost per metre, capped by a lifted transfer where one
    // is allowed (lift + place carry it anywhere). It never overestimates and
    // obeys the triangle inequality on every edge, so the first goal popped is
    // optimal, as with Dijkstra.
    let mut targets: Vec<Vec3> = Vec::new();
    for g in &query.goal_variants {
        if targets.iter().all(|t| (t - g.translation.vector).norm() > 1e-9) {
            targets.push(g.translation.vector);
        }
    }
    let cap = if !query.informed {
        0.0
    } else if lift {
        c.transfer
    } else {
        f64::INFINITY
    };
    let to_goal = |p: &Vec3| targets.iter().map(|t| (t - p).norm()).fold(f64::INFINITY, f64::min);
    // A second bound: every pitch step between a pose and the goal's takes a droop
    // or a pivot (edges change the pitch by one step at most; lifts are capped
    // below). The goal's pitch is that of the graph poses it slides from; a goal
    // variant with none is reached only by a place or a direct slide: no bound.
    let step = super::index::pitch_step(c);
    // An end off the pitch grid joins poses of two neighbouring pitches: all count.
    let pitches_of_near = |near: &[(u32, f64)]| -> Vec<f64> {
        near.iter().map(|&(p, _)| super::index::pitch_of(graph.poses[p as usize].kind) as f64).collect()
    };
    let goal_pitches: Option<Vec<f64>> = if near_goal.iter().any(|near| near.is_empty()) {
        None
    } else {
        Some(near_goal.iter().flat_map(|near| pitches_of_near(near)).collect())
    };
    let goal_pitches = if query.informed { goal_pitches.unwrap_or_default() } else { Vec::new() };
    let pitch_bound =
        |p: f64| goal_pitches.iter().map(|g| step * (p - g).abs()).fold(f64::INFINITY, f64::min);
    let pitch_bound = |p: f64| if goal_pitches.is_empty() { 0.0 } else { pitch_bound(p) };
    // A fourth, added to it: every yaw step between a pose and the goal's takes a
    // turning slide, and the index's `yaw_rate` is what such an edge costs per
    // step beyond its pitch share (goal yaws as the goal pitches above).
    let goal_yaws: Vec<u16> = if goal_pitches.is_empty() {
        Vec::new()
    } else {
        near_goal.iter().flatten().map(|&(p, _)| graph.poses[p as usize].yaw).collect()
    };
    let yaw_bound = |y: u16| {
        let steps = goal_yaws.iter().map(|&g| index.yaw_steps(y, g)).min();
        steps.map_or(0.0, |k| index.yaw_rate * k as f64)
    };
    let shape_bound = |pitch: u16, yaw: u16| pitch_bound(pitch as f64) + yaw_bound(yaw);
    let start_pitch = near_start
        .iter()
        .map(|&(p, _)| {
            let pose = &graph.poses[p as usize];
            shape_bound(super::index::pitch_of(pose.kind), pose.yaw)
        })
        .fold(f64::INFINITY, f64::min);
    let start_pitch = if start_pitch.is_finite() { start_pitch } else { 0.0 };
    let start_h = (index.rate * to_goal(&start.translation.vector)).max(start_pitch).min(cap);
    // A third bound: a node whose grasp class holds no goal grasp must change
    // class (a release and a regrasp) first; a released node must take a grasp.
    let mut goal_classes: Vec<u32> =
        goals.iter().filter_map(|t| index.grasp_class.get(t.grasp as usize).copied()).collect();
    goal_classes.sort_unstable();
    goal_classes.dedup();
    let class_bound = |v: u32| match index.class(v) {
        super::index::RELEASED => index.take,
        c if goal_classes.binary_search(&c).is_ok() => 0.0,
        _ => index.class_change,
    };
    let h = |v: u32| -> f64 {
        if v >= g0 {
            0.0
        } else if v >= n {
            start_h
        } else {
            if !query.informed {
                0.0
            } else if !leads_to_goal(v) {
                f64::INFINITY
            } else if let Some(p) = index.position(v) {
                let d = (to_goal(&Vec3::from(p)) - super::index::POSITION_SLACK).max(0.0);
                (index.rate * d).max(shape_bound(index.pitch(v), index.yaw(v))).min(cap).max(class_bound(v))
            } else {
                (c.transfer / 2.0).min(cap).max(class_bound(v))
            }
        }
    };
    // Costs and back-pointers in per-thread buffers reused across queries: a
    // search touches a small part of a graph of half a million nodes, and
    // clearing two node-sized arrays per query cost more than the search.
    let mut buffers = SEARCH_BUFFERS.with(|b| b.take());
    buffers.reset(total as usize);
    let SearchBuffers { best, touched } = &mut buffers;
    let mut heap = BinaryHeap::new();
    best[source as usize].cost = 0.0;
    touched.push(source);
    let unblocked = blocked.is_empty();
    heap.push(Item { f: start_h, g: 0.0, node: source });
    let mut reached = None;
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
            reached = Some(node);
            break;
        }
        let mut relax = |to: u32, w: f64, p: Primitive, heap: &mut BinaryHeap<Item>| {
            let nc = cost + w;
            let b = &mut best[to as usize];
            if nc < b.cost {
                if b.cost == f64::INFINITY {
                    touched.push(to);
                }
                *b = Best { cost: nc, from: Some((node, p)) };
                let f = nc + h(to);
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
            if let Some(list) = into_goal.get(&node) {
                for &(to, w, p) in list {
                    if !blocked.contains(&(node, to)) {
                        relax(to, w, p, &mut heap);
                    }
                }
            }
        } else if let Some(list) = virtual_out.get(&node) {
            for &(to, w, p) in list {
                if (to >= n || index.allowed(mode, to)) && !blocked.contains(&(node, to)) {
                    relax(to, w, p, &mut heap);
                }
            }
        }
    }
    let result = reached.map(|end| (end, unwind(query, end, best), best[end as usize].cost));
    SEARCH_BUFFERS.with(|b| b.replace(buffers));
    if late {
        return Err(SearchError::DeadlineExceeded);
    }
    let (_, steps, cost) = result.ok_or(SearchError::NoPath(mode))?;
    Ok(Plan { mode, cost, steps })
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

/// The plan steps from the query's source to `end`, following the back-pointers.
fn unwind(query: &Query, end: u32, best: &[Best]) -> Vec<PlanStep> {
    let graph = query.graph;
    let n = graph.nodes.len() as u32;
    let (source, s0) = (n, n + 1);
    let g0 = s0 + query.starts.len() as u32;
    let (start, starts, goals) = (&query.start, &query.starts, &query.goals);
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
                let t = &goals[(v - g0) as usize];
                (query.goal_variants[t.variant as usize], Some(t.grasp), Some(t.joints), None)
            };
            PlanStep { primitive, object: iso_to_wire(&object), grasp, joints, node, vertex: v }
        })
        .collect()
}
