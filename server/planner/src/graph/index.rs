//! Derived search data of a graph, computed once per loaded graph (not stored on
//! disk: it follows from the nodes and edges): the weakly connected components of
//! each search mode, which narrow a query's grasps and prune its search, and what
//! the A* bounds read: the least cost per metre of object motion, each node's
//! pitch step and grasp class, the least cost of changing class, and which
//! classes the released nodes join.

use super::mode::{self, Mode};
use super::pose_distances::PoseDistances;
use super::regrasps::Regrasps;
use super::{Graph, Node, Primitive};

/// Which edges a search may use: its mode and whether lifted transfers are allowed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EdgeFilter {
    pub mode: Mode,
    pub lift: bool,
}

impl EdgeFilter {
    /// Whether a search under this filter takes edges of primitive `p` (their
    /// two nodes must be the mode's too: [`SearchIndex::allowed`]).
    #[inline]
    pub fn takes(&self, p: Primitive) -> bool {
        mode::edge_allowed(p, self.mode) && (self.lift || !matches!(p, Primitive::Lift | Primitive::Place))
    }

    fn slot(&self) -> usize {
        match (self.mode, self.lift) {
            (Mode::RegraspOnly, true) => 0,
            (Mode::RegraspOnly, false) => 1,
            (Mode::DroopOnly, _) => 2,
            (Mode::Combined, true) => 3,
            (Mode::Combined, false) => 4,
        }
    }
}

#[derive(Debug, Clone, Default, PartialEq)]
pub struct SearchIndex {
    /// Component label of every node, per [`EdgeFilter`] slot.
    components: [std::sync::OnceLock<Vec<u32>>; 5],
    /// What the A* bounds read of each node, packed in one record (one memory
    /// access per node rather than one per array).
    keys: Vec<NodeKey>,
    /// Each graph pose's object frame position, f32 (within 0.2 µm: the
    /// distance bound subtracts [`POSITION_SLACK`]).
    pose_positions: Vec<[f32; 3]>,
    /// No edge that moves the object frame by `d` costs less than `rate · d`.
    pub rate: f64,
    /// The lifted hub of each grasp that has one.
    pub lifted_hub: std::collections::HashMap<u32, u32>,
    /// Which nodes each mode may visit, one bit per node (regrasp-only,
    /// droop-only, combined): the search reads these instead of the nodes
    /// themselves, 64 to a word rather than one per cache line.
    allowed: [Vec<u64>; 3],
    /// Per node, the best margin ([`super::Edge::margin_milli`]) of its slide
    /// (and pivot) edges, `i16::MIN` with none: a query's own slides into and
    /// out of the graph take the node's slide gate from it
    /// ([`SearchIndex::slides`]).
    slide_margins: Vec<i16>,
    /// The class of each grasp id that some node holds ([`SearchIndex::class`]).
    pub grasp_class: Vec<u32>,
    /// The least a path pays to change grasp class: the cheapest edge into a
    /// released node plus the cheapest one out of it.
    pub class_change: f64,
    /// The least a path from a released node pays before anything holds the
    /// object again: its cheapest edge out to a holding node.
    pub take: f64,
    /// Which classes each released node joins: how many class changes a node
    /// is from a query's goal ([`Regrasps::distances`]).
    pub regrasps: Regrasps,
    /// The least cost of moving the object between any two graph poses.
    pub pose_distances: PoseDistances,
    /// The graph's yaw steps (a full turn).
    pub yaws: u16,
    /// No edge turns the object by `k` yaw steps and changes the bouquet pitch by
    /// `j` steps for less than `yaw_rate · k + pitch_step · j` (derived from the
    /// edges, with `pitch_step` the search's pitch bound per step).
    pub yaw_rate: f64,
}

/// One node's search record ([`SearchIndex::keys`]), 12 bytes. (Its position is
/// its pose's, from [`SearchIndex::pose_positions`]: a few thousand poses stay
/// in cache, where a position per node was 26 MB of the served graphs.)
#[derive(Debug, Clone, Copy, PartialEq)]
struct NodeKey {
    class: u32,
    pitch: u16,
    /// The pose's yaw step (`u16::MAX` for lifted hubs).
    yaw: u16,
    /// The graph pose (`u32::MAX` for lifted hubs).
    pose: u32,
}

/// More than the f32 rounding of a pose's position within the reach of an
/// arm (metres).
pub const POSITION_SLACK: f64 = 1e-6;

/// [`SearchIndex::class`] of a node where nothing holds the object.
pub const RELEASED: u32 = u32::MAX;

impl SearchIndex {
    pub fn new(graph: &Graph) -> SearchIndex {
        let positions: Vec<[f64; 3]> = graph
            .nodes
            .iter()
            .map(|n| match n {
                Node::Held { pose, .. } | Node::Released { pose } => {
                    let w = graph.poses[*pose as usize].world;
                    [w[0], w[1], w[2]]
                }
                Node::Lifted { .. } => [f64::NAN; 3],
            })
            .collect();
        let s = &graph.settings;
        // Slides that connect a query pose to the graph reach 1.5 spacings.
        let mut rate = s.costs.slide / (1.5 * s.grid_spacing) + s.costs.slide_per_metre;
        // (One pass over the edges: each node's best slide margin too.)
        let mut slide_margins = vec![i16::MIN; graph.nodes.len()];
        for n in 0..graph.nodes.len() as u32 {
            let a = positions[n as usize];
            if a[0].is_nan() {
                continue;
            }
            for e in graph.out_edges(n) {
                if e.primitive() == Primitive::Slide {
                    let best = &mut slide_margins[n as usize];
                    *best = (*best).max(e.margin_milli());
                }
                let b = positions[e.to as usize];
                let d = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt();
                if d > 1e-9 {
                    rate = rate.min(e.cost() as f64 / d);
                }
            }
        }
        // Float slack: the bound must never overestimate.
        rate *= 1.0 - 1e-6;
        let allowed = [Mode::RegraspOnly, Mode::DroopOnly, Mode::Combined].map(|mode| {
            let mut bits = vec![0u64; graph.nodes.len().div_ceil(64)];
            for n in 0..graph.nodes.len() as u32 {
                if mode::node_allowed(graph, n, mode) {
                    bits[n as usize / 64] |= 1 << (n % 64);
                }
            }
            bits
        });
        let lifted_hub = graph
            .nodes
            .iter()
            .enumerate()
            .filter_map(
                |(i, nd)| if let Node::Lifted { grasp } = nd { Some((*grasp, i as u32)) } else { None },
            )
            .collect();
        let pitch = graph.nodes.iter().map(|n| match n {
            Node::Held { pose, .. } | Node::Released { pose } => pitch_of(graph.poses[*pose as usize].kind),
            Node::Lifted { .. } => u16::MAX,
        });
        let (grasp_class, class, class_change, take) = grasp_classes(graph);
        let regrasps = Regrasps::new(graph, &class, grasp_class.len());
        let yaw = graph.nodes.iter().map(|n| match n {
            Node::Held { pose, .. } | Node::Released { pose } => graph.poses[*pose as usize].yaw,
            Node::Lifted { .. } => u16::MAX,
        });
        let pose = graph.nodes.iter().map(|n| super::pose_distances::pose_of(n).unwrap_or(u32::MAX));
        let keys: Vec<NodeKey> = positions
            .iter()
            .zip(pitch)
            .zip(class)
            .zip(yaw)
            .zip(pose)
            .map(|((((_, pitch), class), yaw), pose)| NodeKey { class, pitch, yaw, pose })
            .collect();
        let pose_positions =
            graph.poses.iter().map(|p| [p.world[0] as f32, p.world[1] as f32, p.world[2] as f32]).collect();
        let yaws = s.yaw_steps.max(1) as u16;
        let yaw_rate = yaw_rate(graph, &keys, yaws, pitch_step(&s.costs));
        let index = SearchIndex {
            components: Default::default(),
            keys: super::huge_pages::copied(keys),
            pose_positions,
            rate,
            lifted_hub,
            allowed,
            slide_margins,
            grasp_class,
            class_change,
            take,
            regrasps,
            pose_distances: PoseDistances::new(graph),
            yaws,
            yaw_rate,
        };
        // The default search's components (combined, lifts allowed) now; each
        // other filter's when a search first asks ([`SearchIndex::ready`]): a
        // server whose robots never ask for a mode keeps no memory for it.
        index.ready(graph, EdgeFilter { mode: Mode::Combined, lift: true });
        index
    }

    /// The world position of node `v`'s object frame (to f32 precision); `None`
    /// for a lifted hub.
    #[inline]
    pub fn position(&self, v: u32) -> Option<[f64; 3]> {
        let pose = self.keys[v as usize].pose;
        (pose != u32::MAX).then(|| self.pose_positions[pose as usize].map(|x| x as f64))
    }

    /// Bouquet pitch step of node `v`'s pose (flat poses 0; lifted hubs
    /// `u16::MAX`): changing it by one step takes a droop or a pivot.
    #[inline]
    pub fn pitch(&self, v: u32) -> u16 {
        self.keys[v as usize].pitch
    }

    /// Node `v`'s graph pose (`u32::MAX` for a lifted hub).
    #[inline]
    pub fn pose(&self, v: u32) -> u32 {
        self.keys[v as usize].pose
    }

    /// Yaw step of node `v`'s pose (`u16::MAX` for a lifted hub).
    #[inline]
    pub fn yaw(&self, v: u32) -> u16 {
        self.keys[v as usize].yaw
    }

    /// The yaw steps between `a` and `b`, either way round.
    #[inline]
    pub fn yaw_steps(&self, a: u16, b: u16) -> u16 {
        let d = a.abs_diff(b) % self.yaws;
        d.min(self.yaws - d)
    }

    /// The grasp class of node `v` when it holds the object (held nodes, lifted
    /// hubs), [`RELEASED`] for the object resting unheld: grasps are in one
    /// class when an edge between two holding nodes joins them (a slide, pivot,
    /// droop, lift or place), so changing class takes a release and a regrasp.
    #[inline]
    pub fn class(&self, v: u32) -> u32 {
        self.keys[v as usize].class
    }

    /// Whether a search in `mode` may visit graph node `node` (as
    /// `mode::node_allowed`, from the bits).
    #[inline]
    pub fn allowed(&self, mode: Mode, node: u32) -> bool {
        bit(&self.allowed[mode_slot(mode)], node)
    }

    /// Whether a firm grip slides the object from (and to) graph node `node`
    /// for a search that keeps `floor` of margin: some slide edge of the node
    /// is that robust. (An edge's margin is the lesser of its two nodes' gates,
    /// so this may refuse a node whose own gate passes beside weaker
    /// neighbours, never the reverse.)
    #[inline]
    pub fn slides(&self, node: u32, floor: Option<i16>) -> bool {
        let best = self.slide_margins[node as usize];
        best != i16::MIN && floor.is_none_or(|f| best >= f)
    }

    /// Brings in what [`super::bounds::Bounds::h`] reads of graph node `v`
    /// under `filter` (its component and its record) ahead of the read.
    #[inline]
    pub(super) fn prefetch(&self, filter: EdgeFilter, v: u32) {
        super::prefetch::prefetch_at(self.made(filter), v as usize);
        super::prefetch::prefetch_at(&self.keys, v as usize);
    }

    pub fn component(&self, filter: EdgeFilter, node: u32) -> u32 {
        self.made(filter)[node as usize]
    }

    /// Makes `filter`'s components if no search has asked for them yet: what
    /// a search calls before [`SearchIndex::component`] (building its bounds,
    /// narrowing its grasps). The first search in a mode other than the default
    /// pays for them (a few tens of milliseconds on the largest graphs).
    pub fn ready(&self, graph: &Graph, filter: EdgeFilter) {
        self.components[filter.slot()].get_or_init(|| {
            super::huge_pages::copied(components(graph, &filter, &self.allowed[mode_slot(filter.mode)]))
        });
    }

    fn made(&self, filter: EdgeFilter) -> &[u32] {
        self.components[filter.slot()].get().expect("a search makes its filter's components ready first")
    }
}

/// The least a droop or pivot costs per pitch step (the search's pitch bound),
/// with float slack.
pub fn pitch_step(c: &super::Costs) -> f64 {
    c.droop.min(c.pivot) * (1.0 - 1e-6)
}

/// [`SearchIndex::yaw_rate`]: over every edge between two poses that turns the
/// object, what its cost leaves per yaw step after the pitch bound's share.
/// Starts from a slide's fixed cost (a lower bound when no edge turns at all).
fn yaw_rate(graph: &Graph, keys: &[NodeKey], yaws: u16, pitch_step: f64) -> f64 {
    let mut rate = graph.settings.costs.slide;
    for n in 0..graph.nodes.len() as u32 {
        let a = keys[n as usize];
        if a.yaw == u16::MAX {
            continue;
        }
        for e in graph.out_edges(n) {
            let b = keys[e.to as usize];
            if b.yaw == u16::MAX || b.yaw == a.yaw {
                continue;
            }
            let d = a.yaw.abs_diff(b.yaw) % yaws;
            let turn = d.min(yaws - d) as f64;
            let pitch = pitch_step * a.pitch.abs_diff(b.pitch) as f64;
            rate = rate.min(((e.cost() as f64 - pitch) / turn).max(0.0));
        }
    }
    // Float slack: the bound must never overestimate.
    rate * (1.0 - 1e-6)
}

/// The pitch step of a pose kind (flat: 0).
pub fn pitch_of(kind: super::PoseKind) -> u16 {
    match kind {
        super::PoseKind::Bouquet { pitch, .. } => pitch,
        super::PoseKind::Flat { .. } => 0,
    }
}

/// Union–find root of `x` (path halving).
fn find(parent: &mut [u32], mut x: u32) -> u32 {
    while parent[x as usize] != x {
        parent[x as usize] = parent[parent[x as usize] as usize];
        x = parent[x as usize];
    }
    x
}

/// Joins the sets of `a` and `b` (the smaller root stays the label).
fn union(parent: &mut [u32], a: u32, b: u32) {
    let (a, b) = (find(parent, a), find(parent, b));
    if a != b {
        parent[a.max(b) as usize] = a.min(b);
    }
}

/// The grasp held at a node (`None` when the object rests unheld).
fn held_grasp(node: &Node) -> Option<u32> {
    match node {
        Node::Held { grasp, .. } | Node::Lifted { grasp } => Some(*grasp),
        Node::Released { .. } => None,
    }
}

/// The class of each grasp and of each node ([`SearchIndex::class`]), with the
/// cheapest class change and the cheapest take from a released node.
fn grasp_classes(graph: &Graph) -> (Vec<u32>, Vec<u32>, f64, f64) {
    let grasps = graph.nodes.iter().filter_map(held_grasp).max().map_or(0, |g| g as usize + 1);
    let mut parent: Vec<u32> = (0..grasps as u32).collect();
    let (mut into_released, mut out_of_released) = (f64::INFINITY, f64::INFINITY);
    for n in 0..graph.nodes.len() as u32 {
        let from = held_grasp(&graph.nodes[n as usize]);
        for e in graph.out_edges(n) {
            match (from, held_grasp(&graph.nodes[e.to as usize])) {
                (Some(a), Some(b)) => union(&mut parent, a, b),
                (Some(_), None) => into_released = into_released.min(e.cost() as f64),
                (None, Some(_)) => out_of_released = out_of_released.min(e.cost() as f64),
                (None, None) => {}
            }
        }
    }
    let grasp_class: Vec<u32> = (0..grasps as u32).map(|g| find(&mut parent, g)).collect();
    let class = graph
        .nodes
        .iter()
        .map(|node| held_grasp(node).map_or(RELEASED, |g| grasp_class[g as usize]))
        .collect();
    // Float slack: the bounds must never overestimate.
    let slack = 1.0 - 1e-6;
    (grasp_class, class, (into_released + out_of_released) * slack, out_of_released * slack)
}

/// Weakly connected components under `filter` (union–find, path halving).
/// The mode's nodes are read from `allowed`, one bit each
/// ([`SearchIndex::allowed`]), rather than from the nodes and their poses: an
/// edge's far end is a random read, and this runs over every edge of the graph.
fn components(graph: &Graph, filter: &EdgeFilter, allowed: &[u64]) -> Vec<u32> {
    let mut parent: Vec<u32> = (0..graph.nodes.len() as u32).collect();
    for n in 0..graph.nodes.len() as u32 {
        if !bit(allowed, n) {
            continue;
        }
        for e in graph.out_edges(n) {
            if filter.takes(e.primitive()) && bit(allowed, e.to) {
                union(&mut parent, n, e.to);
            }
        }
    }
    (0..graph.nodes.len() as u32).map(|n| find(&mut parent, n)).collect()
}

/// The slot of `mode`'s node bits in [`SearchIndex::allowed`].
fn mode_slot(mode: Mode) -> usize {
    match mode {
        Mode::RegraspOnly => 0,
        Mode::DroopOnly => 1,
        Mode::Combined => 2,
    }
}

#[inline]
fn bit(bits: &[u64], n: u32) -> bool {
    bits[n as usize / 64] >> (n % 64) & 1 == 1
}
