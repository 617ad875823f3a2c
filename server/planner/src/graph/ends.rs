//! A query's own search states and their edges: the object resting unheld at
//! the start (the source), a state per start grasp and branch, and the goal
//! states, joined to the graph's nodes. Deferred grasps ([`super::query`]) are
//! checked here, when the search pops their states: a start grasp's edges are
//! made then (they follow its branch), and a goal state stands for one edge
//! into a goal grasp, kept if the check finds the branch it needs.

// The search looks every popped node up in the goal's entries: std's SipHash
// was a few percent of a query.
use foldhash::HashMap;

use super::bounds::Bounds;
use super::mode::Mode;
use super::node_set::NodeSet;
use super::query::{Query, slides_to};
use super::terminal::{GOAL, START, Terminal};
use super::{Graph, Node, Primitive};
use crate::collision::Scratch;
use crate::math::Iso;
use crate::robot::Joints;

/// An edge out of (or into) a query state: the other end, its cost, what it does.
pub(super) type Edge = (u32, f64, Primitive);

/// The largest joint change between a terminal and the graph node it slides
/// to: two half-edges' worth (beyond it, a branch flip).
fn flip(graph: &Graph) -> f64 {
    2.0 * graph.settings.max_half_edge_joint_change
}

/// The node of grasp `grasp` at graph pose `pose` whose arm configuration is
/// nearest `joints`, unless even that one is more than `flip` (a branch flip) away:
/// the node a terminal in `joints` slides to.
fn nearest_node(graph: &Graph, pose: u32, grasp: u32, joints: &Joints, flip: f64) -> Option<u32> {
    let change = |n: u32| match graph.nodes[n as usize] {
        Node::Held { joints: q, .. } => crate::robot::ur::max_joint_change(&q.get(), joints),
        _ => f64::INFINITY,
    };
    graph
        .nodes_of(pose, grasp)
        .map(|n| (n, change(n)))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .filter(|&(_, c)| c <= flip)
        .map(|(n, _)| n)
}

/// Whether a firm grip `grasp` slides (or pivots) the object at `pose` for this
/// query (`flat`: it lies on a face), judged as the graph judges its nodes
/// ([`crate::graph::build::World::slide_margin`]) and kept to the query's margin
/// floor. At the query's own poses this is the terminal's half of a slide into or
/// out of the graph. (Without it a robust plan slid out of the start past every
/// margin, and the motion level refused the slide: the UR5's duck-board slipped
/// 1.2–1.8× its grip at the weakest corner.)
fn slides_at(query: &Query, pose: &Iso, grasp: u32, flat: bool) -> bool {
    let world = query.world;
    world
        .slide_margin(pose, &world.grasps[grasp as usize], flat)
        .is_some_and(|m| query.margin_floor.is_none_or(|f| super::margin_milli(m) >= f))
}

/// [`slides_at`] a query's own pose, flat when it has no pitch.
fn terminal_slides(query: &Query, pose: &Iso, grasp: u32) -> bool {
    slides_at(query, pose, grasp, crate::droop::pitch_of(pose).abs() < 1e-6)
}

/// Whether the connection from the query's own pose `at` to graph node `node`
/// moves the object: not when `at` is the node's pose (a task posed on the grid
/// is grasped where it lies, with no slide to hold).
fn moves(query: &Query, at: &Iso, node: u32) -> bool {
    let Node::Held { pose, .. } = query.graph.nodes[node as usize] else { return true };
    let iso = query.graph.poses[pose as usize].iso();
    (iso.translation.vector - at.translation.vector).norm() > 1e-6
        || iso.rotation.angle_to(&at.rotation) > 1e-6
}

/// The graph node's half of a slide from (or to) one of the query's poses: the
/// node slides at the query's floor. Most nodes say so by a slide edge that
/// robust ([`super::index::SearchIndex::slides`]); the others (no such edge:
/// their neighbours are weaker, or there are none) are judged.
fn node_slides(query: &Query, node: u32) -> bool {
    let graph = query.graph;
    if graph.search_index().slides(node, query.margin_floor) {
        return true;
    }
    let Node::Held { pose, grasp, .. } = graph.nodes[node as usize] else { return false };
    let p = &graph.poses[pose as usize];
    slides_at(query, &p.iso(), grasp, p.is_flat())
}

/// Both halves of a slide between a terminal (one grasp at one of the query's
/// poses) and the graph, the terminal's judged when first needed.
struct TerminalGate<'q, 'g> {
    query: &'q Query<'g>,
    at: &'q Iso,
    grasp: u32,
    holds: std::cell::OnceCell<bool>,
}

impl<'q, 'g> TerminalGate<'q, 'g> {
    fn new(query: &'q Query<'g>, at: &'q Iso, grasp: u32) -> Self {
        TerminalGate { query, at, grasp, holds: std::cell::OnceCell::new() }
    }

    /// Whether the firm grip slides the object between the terminal and `node`.
    fn to(&self, node: u32) -> bool {
        let (query, at) = (self.query, self.at);
        !moves(query, at, node)
            || (node_slides(query, node)
                && *self.holds.get_or_init(|| terminal_slides(query, at, self.grasp)))
    }
}

/// The cost of a take out of the source, before any wrist turn.
pub(super) fn take_cost(query: &Query) -> f64 {
    query.graph.settings.costs.regrasp / 2.0
}

/// Where a query's start states are numbered ([`Ends`]): the source, the
/// checked start terminals from `s0`, the deferred start grasps from `sd`,
/// `branches` states each.
pub(super) struct StartStates {
    pub(super) source: u32,
    pub(super) s0: u32,
    pub(super) sd: u32,
    pub(super) branches: u32,
}

impl StartStates {
    pub(super) fn of(query: &Query) -> StartStates {
        let n = query.graph.nodes.len() as u32;
        let branches = query.graph.settings.max_branches.max(1) as u32;
        StartStates { source: n, s0: n + 1, sd: n + 1 + query.starts.len() as u32, branches }
    }
}

/// The query's states, numbered after the graph's nodes: `source` (the object
/// resting at the start, unheld); checked start terminals from `s0`; deferred
/// start grasps from `sd`, `branches` states each (one per IK branch the check
/// may find); checked goal terminals from `g0`; from `d0` one state per edge
/// into a deferred goal grasp; up to `total`.
pub(super) struct Ends {
    pub(super) source: u32,
    s0: u32,
    sd: u32,
    pub(super) g0: u32,
    d0: u32,
    pub(super) total: u32,
    branches: u32,
    /// Edges out of the source and the checked start terminals.
    pub(super) virtual_out: HashMap<u32, Vec<Edge>>,
    /// Edges from graph nodes into the goal states.
    pub(super) into_goal: IntoGoal,
    /// State `d0 + e` is deferred goal grasp `.0` entered from graph node `.1`
    /// by `.2`: a state per edge, since whether the edge exists (which branch
    /// the grasp is reached in) is known only once the grasp is checked.
    goal_edges: Vec<(u32, u32, Primitive)>,
    /// The bound of each deferred start grasp's states: the best of its ways
    /// on (a slide to one of its nodes at the near poses, a lift), each edge's
    /// cost plus the bound where it leads ([`Ends::weigh_starts`]).
    start_bounds: Vec<f64>,
}

impl Ends {
    pub(super) fn connect(query: &Query, mode: Mode, lift: bool) -> Ends {
        let graph = query.graph;
        let (start, starts, goals) = (&query.start, &query.starts, &query.goals);
        let c = &graph.settings.costs;
        let n = graph.nodes.len() as u32;
        let StartStates { source, s0, sd, branches } = StartStates::of(query);
        let g0 = sd + branches * query.deferred[START].len() as u32;
        let d0 = g0 + goals.len() as u32;
        // A terminal slides to the branch of each near pose nearest its own arm
        // configuration, unless even that one is a branch flip away.
        let flip = flip(graph);
        let grasp_nodes = |t: &Terminal, at: &Iso, near: &[(u32, f64)]| -> Vec<(u32, f64)> {
            let gate = TerminalGate::new(query, at, t.grasp);
            near.iter()
                .filter_map(|&(p, d)| nearest_node(graph, p, t.grasp, &t.joints, flip).map(|n| (n, d)))
                .filter(|&(n, _)| gate.to(n))
                .collect()
        };
        let mut virtual_out: HashMap<u32, Vec<Edge>> = HashMap::default();
        let slide = |d: f64| c.slide + c.slide_per_metre * d;
        for v in sd..g0 {
            virtual_out.entry(source).or_default().push((v, take_cost(query), Primitive::Regrasp));
        }
        for (k, t) in starts.iter().enumerate() {
            let v = s0 + k as u32;
            let take = take_cost(query) + query.wrist_turn_cost(&t.joints);
            virtual_out.entry(source).or_default().push((v, take, Primitive::Regrasp));
            let out = virtual_out.entry(v).or_default();
            for (node, cost) in grasp_nodes(t, start, &query.near_start) {
                out.push((node, cost, Primitive::Slide));
            }
            if mode != Mode::DroopOnly {
                if let Some(hub) = lifted_hub(query, t.grasp)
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
                    && terminal_slides(query, start, t.grasp)
                    && terminal_slides(query, goal, gt.grasp)
                {
                    out.push((g0 + j as u32, slide(d), Primitive::Slide));
                }
            }
        }
        let mut into_goal = IntoGoal::builder();
        for (j, t) in goals.iter().enumerate() {
            let v = g0 + j as u32;
            let at = &query.goal_variants[t.variant as usize];
            for (node, cost) in grasp_nodes(t, at, &query.near_goal[t.variant as usize]) {
                into_goal.push(node, (v, cost, Primitive::Slide));
            }
            if lift && let Some(hub) = lifted_hub(query, t.grasp) {
                into_goal.push(hub, (v, c.transfer / 2.0, Primitive::Place));
            }
        }
        // Into a deferred goal grasp from every node it is held in at a near pose
        // (the check keeps the one its branch slides to), and by a place.
        let mut goal_edges = Vec::new();
        let deferred = &query.deferred[GOAL];
        for (variant, near) in query.near_goal.iter().enumerate() {
            // (Grasps already checked and failed make no states.)
            let of_variant = |k: &usize| deferred[*k].variant as usize == variant && !deferred[*k].failed();
            let ks: Vec<usize> = (0..deferred.len()).filter(of_variant).collect();
            // (Whether the slide holds is judged with the grasp's check.)
            walk_held(query, &ks, GOAL, near, |k, node, cost| {
                into_goal.push(node, (d0 + goal_edges.len() as u32, cost, Primitive::Slide));
                goal_edges.push((k as u32, node, Primitive::Slide));
            });
            for k in ks {
                if lift && let Some(hub) = lifted_hub(query, deferred[k].grasp) {
                    let v = d0 + goal_edges.len() as u32;
                    into_goal.push(hub, (v, c.transfer / 2.0, Primitive::Place));
                    goal_edges.push((k as u32, hub, Primitive::Place));
                }
            }
        }
        let total = d0 + goal_edges.len() as u32;
        Ends {
            source,
            s0,
            sd,
            g0,
            d0,
            total,
            branches,
            virtual_out,
            into_goal: into_goal.build(n as usize),
            goal_edges,
            start_bounds: Vec::new(),
        }
    }

    /// Bounds every deferred start grasp by its best way on under `bounds`
    /// (infinite: it leads nowhere the goal can be reached from). The release
    /// edge back to the source is left out: the source is the first state
    /// closed, at cost 0, so that edge never improves anything, and a bound
    /// that ignores it is exact for every path that matters.
    pub(super) fn weigh_starts(&mut self, query: &Query, mode: Mode, lift: bool, bounds: &Bounds) {
        let graph = query.graph;
        let c = &graph.settings.costs;
        let index = graph.search_index();
        let deferred = &query.deferred[START];
        let mut best = vec![f64::INFINITY; deferred.len()];
        // (Grasps already checked and failed, or whose hand cannot back out,
        // lead nowhere.)
        let ks: Vec<usize> = (0..deferred.len())
            .filter(|&k| !deferred[k].failed() && !deferred[k].backs_out_nowhere())
            .collect();
        walk_held(query, &ks, START, &query.near_start, |k, node, cost| {
            if index.allowed(mode, node) {
                best[k] = best[k].min(cost + bounds.h(node));
            }
        });
        if lift && mode != Mode::DroopOnly {
            for &k in &ks {
                if let Some(hub) = lifted_hub(query, deferred[k].grasp)
                    && index.allowed(mode, hub)
                {
                    best[k] = best[k].min(c.transfer / 2.0 + bounds.h(hub));
                }
            }
        }
        self.start_bounds = best;
    }

    /// The deferred start grasps with somewhere to lead, in the order the
    /// search pops their states (by bound).
    pub(super) fn start_order(&self) -> Vec<usize> {
        let mut ks: Vec<usize> =
            (0..self.start_bounds.len()).filter(|&k| self.start_bounds[k].is_finite()).collect();
        ks.sort_by(|&a, &b| self.start_bounds[a].total_cmp(&self.start_bounds[b]));
        ks
    }

    /// The bound of state `v`: a deferred start grasp's own, else `bounds`'.
    #[inline]
    pub(super) fn h(&self, v: u32, bounds: &Bounds) -> f64 {
        if (self.sd..self.g0).contains(&v) {
            self.start_bounds[((v - self.sd) / self.branches) as usize]
        } else {
            bounds.h(v)
        }
    }

    /// Whether `v` is a deferred start grasp's state (its edges are made when popped).
    #[inline]
    pub(super) fn is_deferred_start(&self, v: u32) -> bool {
        (self.sd..self.g0).contains(&v)
    }

    /// The deferred start grasp and branch (`k`, `b`) state `v` stands for, if it is one.
    pub(super) fn deferred_start(&self, v: u32) -> Option<(usize, usize)> {
        self.is_deferred_start(v)
            .then(|| (((v - self.sd) / self.branches) as usize, ((v - self.sd) % self.branches) as usize))
    }

    /// Whether `v` is a deferred start grasp's branch whose back-out was asked
    /// already (a screened start) and failed.
    pub(super) fn backs_out_known_false(&self, query: &Query, v: u32) -> bool {
        self.deferred_start(v).is_some_and(|(k, b)| {
            query.deferred[START][k].backs_out.get().is_some_and(|ok| !ok.get(b).copied().unwrap_or(false))
        })
    }

    /// The start terminal state `v` (in `s0..g0`) stands for, if it exists: a
    /// checked one, or a deferred grasp's branch once checked.
    pub(super) fn start_terminal(&self, query: &Query, v: u32, scratch: &mut Scratch) -> Option<Terminal> {
        if v < self.sd {
            return Some(query.starts[(v - self.s0) as usize]);
        }
        let (k, b) = self.deferred_start(v)?;
        let grasp = query.deferred[START][k].grasp;
        let joints = *query.deferred_branches(START, k, scratch).get(b)?;
        Some(Terminal { grasp, joints, variant: 0 })
    }

    /// The edges out of a checked deferred start terminal `t`: a slide to the
    /// node its branch is nearest at each near pose, a lift.
    pub(super) fn start_edges(&self, query: &Query, t: &Terminal, mode: Mode, lift: bool) -> Vec<Edge> {
        let graph = query.graph;
        let (flip, gate) = (flip(graph), TerminalGate::new(query, &query.start, t.grasp));
        let mut out: Vec<Edge> = (query.near_start.iter())
            .filter_map(|&(p, d)| {
                nearest_node(graph, p, t.grasp, &t.joints, flip).map(|n| (n, d, Primitive::Slide))
            })
            .filter(|&(n, ..)| gate.to(n))
            .collect();
        if lift
            && mode != Mode::DroopOnly
            && let Some(hub) = lifted_hub(query, t.grasp)
        {
            out.push((hub, graph.settings.costs.transfer / 2.0, Primitive::Lift));
        }
        out
    }

    /// The goal terminal state `v` (at least `g0`) stands for, if it exists: a
    /// checked goal grasp's, or a deferred one's once checked, if its edge does
    /// (a place needs a reachable branch, a slide the branch its node is nearest).
    pub(super) fn goal_terminal(&self, query: &Query, v: u32, scratch: &mut Scratch) -> Option<Terminal> {
        if v < self.d0 {
            return Some(query.goals[(v - self.g0) as usize]);
        }
        let (k, from, primitive) = self.goal_edges[(v - self.d0) as usize];
        let d = &query.deferred[GOAL][k as usize];
        let graph = query.graph;
        let flip = flip(graph);
        if primitive == Primitive::Slide
            && !TerminalGate::new(query, &query.goal_variants[d.variant as usize], d.grasp).to(from)
        {
            return None;
        }
        let joints = query.deferred_branches(GOAL, k as usize, scratch).iter().find(|q| {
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
    pub(super) fn direct(&self) -> bool {
        self.virtual_out.iter().any(|(&v, out)| v > self.source && out.iter().any(|&(to, ..)| to >= self.g0))
    }

    /// Whether some start terminal enters a graph node that can lead to the goal
    /// (a deferred start grasp: whether its bound is finite).
    pub(super) fn meets(&self, query: &Query, mode: Mode, bounds: &Bounds) -> bool {
        let index = query.graph.search_index();
        self.start_bounds.iter().any(|b| b.is_finite())
            || self
                .virtual_out
                .iter()
                .filter(|&(&v, _)| v > self.source)
                .flat_map(|(_, out)| out.iter().map(|&(to, ..)| to))
                .any(|to| to < self.source && index.allowed(mode, to) && bounds.leads_to_goal(to))
    }
}

/// Calls `f(k, node, cost)` for every held node, at the near poses `near`
/// (with their connection costs), of the deferred grasps `ks` of `end`: the
/// near poses' nodes walked once, each looked up in a table of the grasps
/// (looking each grasp up at each pose was a tenth of a query).
fn walk_held(
    query: &Query,
    ks: &[usize],
    end: usize,
    near: &[(u32, f64)],
    mut f: impl FnMut(usize, u32, f64),
) {
    let graph = query.graph;
    let deferred = &query.deferred[end];
    let mut candidate = vec![u32::MAX; query.world.grasps.len()];
    for &k in ks {
        candidate[deferred[k].grasp as usize] = k as u32;
    }
    for &(p, cost) in near {
        for node in graph.pose_offsets[p as usize]..graph.pose_offsets[p as usize + 1] {
            if let Node::Held { grasp, .. } = graph.nodes[node as usize]
                && candidate[grasp as usize] != u32::MAX
            {
                f(candidate[grasp as usize] as usize, node, cost);
            }
        }
    }
}

/// The edges from graph nodes into the goal's states, by node: one sorted list
/// and a range per node. (A `Vec` per node cost a stick query thousands of
/// allocations: it joins ~3,000 deferred goal grasps to the graph.)
pub(super) struct IntoGoal {
    /// The nodes with edges into the goal: asked first, since the search asks
    /// of every node it pops and most have none.
    entries: NodeSet,
    ranges: HashMap<u32, (u32, u32)>,
    edges: Vec<Edge>,
}

/// [`IntoGoal`] as it is gathered.
pub(super) struct IntoGoalBuilder(Vec<(u32, Edge)>);

impl IntoGoal {
    fn builder() -> IntoGoalBuilder {
        IntoGoalBuilder(Vec::new())
    }

    /// The edges from graph node `node` into the goal, in the order gathered.
    pub(super) fn get(&self, node: &u32) -> Option<&[Edge]> {
        if !self.entries.contains(*node) {
            return None;
        }
        self.ranges.get(node).map(|&(a, b)| &self.edges[a as usize..b as usize])
    }

    /// The graph nodes with an edge into the goal.
    pub(super) fn keys(&self) -> impl Iterator<Item = &u32> + '_ {
        self.ranges.keys()
    }
}

impl IntoGoalBuilder {
    fn push(&mut self, node: u32, edge: Edge) {
        self.0.push((node, edge));
    }

    /// The edges gathered, from nodes below `nodes`.
    fn build(mut self, nodes: usize) -> IntoGoal {
        // Stable: a node's edges keep their order, and with it the search's
        // ties.
        self.0.sort_by_key(|&(node, _)| node);
        // Sized once: grown from empty, its rehashes were 3 % of a stick query.
        let entered = 1 + self.0.windows(2).filter(|w| w[0].0 != w[1].0).count();
        let mut ranges: HashMap<u32, (u32, u32)> =
            HashMap::with_capacity_and_hasher(entered, Default::default());
        let mut edges = Vec::with_capacity(self.0.len());
        for (node, edge) in self.0 {
            let k = edges.len() as u32;
            ranges.entry(node).or_insert((k, k)).1 = k + 1;
            edges.push(edge);
        }
        let entries = NodeSet::of(nodes, ranges.keys().copied());
        IntoGoal { entries, ranges, edges }
    }
}

/// Kept here rather than in `query`, so that `query` (the data of one query) needs
/// neither this module nor `bounds`: they work on a query, in that order.
impl Query<'_> {
    /// The edges out of hub `hub` into an arm whose wrist is on the other side
    /// from `side` ([`crate::robot::ur::wrist_side`]), as vertex pairs: the
    /// takes out of a released node or out of the source (the start, unheld;
    /// its deferred grasps are checked now), the places out of a lifted one.
    pub fn hub_edges_turning_wrist(&self, hub: u32, side: bool) -> Vec<(u32, u32)> {
        let turns = |q: &Joints| crate::robot::ur::wrist_side(q) != side;
        let StartStates { source, s0, sd, branches } = StartStates::of(self);
        if hub == source {
            let mut out: Vec<(u32, u32)> = (self.starts.iter().enumerate())
                .filter(|(_, t)| turns(&t.joints))
                .map(|(k, _)| (hub, s0 + k as u32))
                .collect();
            let mut scratch = Scratch::default();
            for k in 0..self.deferred[START].len() {
                for (b, q) in self.deferred_branches(START, k, &mut scratch).iter().enumerate() {
                    if turns(q) {
                        out.push((hub, sd + k as u32 * branches + b as u32));
                    }
                }
            }
            return out;
        }
        if !matches!(self.graph.nodes.get(hub as usize), Some(Node::Released { .. } | Node::Lifted { .. })) {
            return Vec::new();
        }
        self.graph
            .out_edges(hub)
            .iter()
            .filter(|e| match self.graph.nodes[e.to as usize] {
                Node::Held { joints, .. } => turns(&joints.get()),
                _ => false,
            })
            .map(|e| (hub, e.to))
            .collect()
    }
}

/// The lifted hub of `grasp`, if it has one the query's search may use. A lift or
/// place at a terminal is a virtual edge with no margin of its own: it takes the
/// hub's, the grasp's lifted hold over the box (the same on every place edge out
/// of the hub). Without this a robust search lifted at the start and placed at the
/// goal past every margin, and the motion level refused the hold (the UR5's
/// duck-board: 2.4 N·m about the jaws against 1.3 N·m at the weakest corner).
fn lifted_hub(query: &Query, grasp: u32) -> Option<u32> {
    let hub = *query.graph.search_index().lifted_hub.get(&grasp)?;
    match query.margin_floor {
        None => Some(hub),
        floor => query.graph.out_edges(hub).first().filter(|e| e.robust_at(floor)).map(|_| hub),
    }
}
