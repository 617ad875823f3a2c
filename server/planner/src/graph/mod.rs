//! The combined regrasp + drooping graph (paper §IV-A).
//!
//! Nodes are (object pose, grasp, IK branch) triples that the arm reaches
//! collision-free (a pose and grasp get one node per free branch: the motion level
//! follows branches continuously, so an edge joins the branches it can follow), plus
//! two kinds of hub: a *release* hub per flat pose (the object lying there
//! ungrasped: release and regrasp go through it) and a *lifted* hub per grasp (the
//! object held up in the air: lifted transfers go through it, only for grasps that
//! hold the object). Edges:
//!
//! * `Slide`: same grasp, neighbouring poses of one family (same placement or same
//!   bouquet pitch; next grid point within 1.5 spacings, or next yaw), the object
//!   kept on the table. On tilted bouquet poses this is the paper's translation edge.
//! * `Droop`: one bouquet (point, yaw), next pitch, the grasp's neighbour in its
//!   rotation family, the TCP orientation unchanged in the world (checked), and the
//!   mechanics ([`crate::mechanics`]) saying the droop happens (up) or does not jam
//!   (down) at every intermediate angle.
//! * `Release` / `Regrasp`: node ↔ release hub of a flat pose.
//! * `Lift` / `Place`: node ↔ lifted hub of its grasp, where the grasp holds the
//!   object at any orientation at the nominal figures, and the arm lifts it from
//!   the node straight up by [`GraphSettings::lift_height`] (IK on the node's
//!   branch, collision-free).
//!
//! Slide and droop edges are checked along their motion, not only at their ends:
//! the arm at the edge's midpoint (IK continuous with each end, object attached)
//! must be collision-free. Two collision-free ends with a collision between them
//! was the commonest failure of the motion level (the duck-board's wide body beside
//! the upper arm), and the lazy re-search ran out before finding a clean path.
//! Release and regrasp edges need the pre-grasp pose (the hand backed out along its
//! approach axis, jaws open) reachable and clear of the resting object.
//!
//! Costs favour few adjustments: a regrasp (release + regrasp) costs most.
//!
//! An edge is in the graph when its mechanics hold at the nominal figures; it
//! carries its margin over the whole uncertainty box ([`Edge::margin`]), so one graph
//! serves robust queries (which take only edges whose margin reaches the cell's
//! `min_margin`) and nominal ones (which take them all).

mod bounds;
pub mod build;
mod ends;
mod huge_pages;
pub mod index;
pub mod mode;
mod node_set;
mod packed;
pub mod pose_distances;
pub mod poses;
mod prefetch;
pub mod query;
pub mod regrasps;
pub mod search;
pub mod symmetry;
mod terminal;
pub mod world;

use serde::{Deserialize, Serialize};

pub use build::build;
pub use mode::Mode;
pub use poses::{ObjectPose, PoseKind};
pub use query::{Query, QueryOptions};
pub use search::{Plan, PlanStep, SearchError};

use crate::mechanics::MechanicsSettings;
use crate::robot::Joints;

/// Sampling and cost settings of the graph; all enter its digest.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GraphSettings {
    /// Grid spacing of placement points, metres.
    pub grid_spacing: f64,
    /// Radial band around the robot base where grid points lie, metres.
    pub reach: [f64; 2],
    /// Grid points must lie at least this far in front of the base (x), metres.
    pub min_forward: f64,
    /// Yaws per grid point.
    pub yaw_steps: usize,
    /// Bouquet pitch step (a whole multiple of the grasps' rotation step), degrees.
    pub pitch_step_deg: f64,
    /// Highest bouquet pitch, degrees.
    pub max_pitch_deg: f64,
    /// Rolling-family step of the flat placements used, degrees.
    pub roll_step_deg: f64,
    /// Include flat placements at grid points (the regrasp component).
    pub include_flat: bool,
    /// Bouquet grasps hold the far end: at least this far beyond the COM, metres.
    pub droop_min_lever: f64,
    /// The mechanical model's settings (droop force step, jaw tilt, transfer acceleration).
    pub mechanics: MechanicsSettings,
    pub costs: Costs,
    /// IK seed when choosing a node's branch.
    pub home: Joints,
    /// Pre-grasp distance along the approach axis, metres: a node gets release and
    /// regrasp edges only if the hand can back out this far, jaws open, clear of
    /// the resting object (the motion level's depart and approach).
    pub approach_distance: f64,
    /// How high a transfer lifts the object straight up before its transit,
    /// metres (the motion level's [`crate::motion::MotionSettings::lift_height`],
    /// which must not exceed it): a node gets lift and place edges only if the
    /// arm lifts it that far.
    pub lift_height: f64,
    /// Largest joint change from an edge's end configuration to its midpoint's,
    /// radians: more is a branch flip the motion level could not follow.
    pub max_half_edge_joint_change: f64,
    /// Nodes per (pose, grasp): the free IK branches nearest home, at most this
    /// many. One branch per pair leaves neighbours held in different branches
    /// unjoined; more multiply the graph (the stick's: 2 branches = 2.8x nodes).
    pub max_branches: usize,
}

/// Edge costs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Costs {
    pub slide: f64,
    /// Per metre of slide.
    pub slide_per_metre: f64,
    /// Turning the object about its table contact with the grasp unchanged (a
    /// slide across bouquet pitches): the wrist reorients while the far end slides,
    /// so it costs more than a droop, which keeps the TCP orientation.
    pub pivot: f64,
    pub droop: f64,
    /// Release + regrasp (split over the two edges).
    pub regrasp: f64,
    /// Lift + place (split over the two edges).
    pub transfer: f64,
}

impl Default for GraphSettings {
    fn default() -> Self {
        GraphSettings {
            grid_spacing: 0.1,
            reach: [0.2, 0.45],
            min_forward: 0.0,
            yaw_steps: 12,
            pitch_step_deg: 15.0,
            max_pitch_deg: 75.0,
            roll_step_deg: 30.0,
            include_flat: true,
            droop_min_lever: 0.05,
            mechanics: MechanicsSettings::default(),
            costs: Costs {
                slide: 1.0,
                slide_per_metre: 2.0,
                pivot: 2.5,
                droop: 1.5,
                regrasp: 12.0,
                transfer: 10.0,
            },
            home: [0.0, -1.9, 1.9, -1.57, -1.57, 0.0],
            approach_distance: 0.05,
            lift_height: 0.05,
            max_half_edge_joint_change: 1.2,
            max_branches: 1,
        }
    }
}

impl GraphSettings {
    /// The defaults, with the object's own sampling band if the cell sets one.
    pub fn for_object(object: &crate::cell::ObjectSection) -> GraphSettings {
        let mut s = GraphSettings::default();
        if let Some(r) = object.graph_reach {
            s.reach[1] = r;
        }
        if let Some(b) = object.graph_branches {
            s.max_branches = b;
        }
        s
    }

    pub fn pitch_steps(&self) -> usize {
        (self.max_pitch_deg / self.pitch_step_deg).round() as usize
    }
}

/// What an edge does.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Primitive {
    Slide,
    Droop,
    Release,
    Regrasp,
    Lift,
    Place,
}

/// A graph node.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Node {
    /// Object at pose `pose` held by grasp `grasp`, arm at `joints`.
    Held { pose: u32, grasp: u32, joints: StoredJoints },
    /// Object resting at flat pose `pose`, not held.
    Released { pose: u32 },
    /// Object lifted in grasp `grasp`.
    Lifted { grasp: u32 },
}

const _: () = assert!(std::mem::size_of::<Node>() == 36);

/// An arm configuration as a graph keeps it, in f32 radians: steps of at most
/// 0.5 µrad, under a micrometre at the TCP, for half the memory of f64 (a served
/// graph holds some two million nodes). A node's own reach and collision checks
/// see its IK solution before rounding (a micrometre away); every check of its
/// edges, and every query, reads the stored joints.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StoredJoints([f32; 6]);

impl StoredJoints {
    /// The configuration, radians.
    #[inline]
    pub fn get(&self) -> Joints {
        self.0.map(f64::from)
    }
}

impl From<Joints> for StoredJoints {
    fn from(q: Joints) -> StoredJoints {
        StoredJoints(q.map(|x| x as f32))
    }
}

/// An edge in compressed adjacency, 8 bytes: a served graph holds some 12 million
/// of them (two cells, two objects each), so they are most of its memory. The
/// cost is kept in steps of 1 / [`COST_STEPS`] (the search, its bounds and the
/// tests all read these same rounded costs), the primitive and the margin share
/// 16 bits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Edge {
    pub to: u32,
    cost_steps: u16,
    /// The primitive in the low 3 bits, the margin in thousandths above them.
    kind: u16,
}

const _: () = assert!(std::mem::size_of::<Edge>() == 8);

/// An edge's cost is kept in steps of `1 / COST_STEPS` (up to 64).
pub const COST_STEPS: f32 = 1024.0;

/// The margins an edge keeps, in thousandths: beyond them it keeps the bound
/// (a margin above 4 is as good as 4 to a search whose floor is a few hundredths).
pub const MARGIN_MILLI_RANGE: (i16, i16) = (-4096, 4095);

const PRIMITIVES: [Primitive; 6] = [
    Primitive::Slide,
    Primitive::Droop,
    Primitive::Release,
    Primitive::Regrasp,
    Primitive::Lift,
    Primitive::Place,
];

impl Edge {
    /// An edge with its margin over the box (1 for an edge without mechanics).
    pub fn new(to: u32, cost: f32, primitive: Primitive, margin: f64) -> Edge {
        let steps = (cost * COST_STEPS).round().clamp(0.0, u16::MAX as f32) as u16;
        let milli = margin_milli(margin).clamp(MARGIN_MILLI_RANGE.0, MARGIN_MILLI_RANGE.1);
        let p = PRIMITIVES.iter().position(|&q| q == primitive).expect("a primitive") as u16;
        Edge { to, cost_steps: steps, kind: ((milli as u16) << 3) | p }
    }

    /// The edge's cost, as the search reads it (rounded to 1 / [`COST_STEPS`]).
    #[inline]
    pub fn cost(&self) -> f32 {
        self.cost_steps as f32 / COST_STEPS
    }

    /// What the edge does.
    #[inline]
    pub fn primitive(&self) -> Primitive {
        PRIMITIVES[(self.kind & 7) as usize]
    }

    /// The mechanics' margin over the uncertainty box, in thousandths
    /// ([`Edge::margin`]).
    #[inline]
    pub fn margin_milli(&self) -> i16 {
        (self.kind as i16) >> 3
    }

    /// The mechanics' least margin over the uncertainty box, rounded down to a
    /// thousandth ([`crate::mechanics::Margin`]).
    pub fn margin(&self) -> f64 {
        self.margin_milli() as f64 / 1000.0
    }

    /// Whether a search that keeps at least `floor` of margin may take it.
    #[inline]
    pub fn robust_at(&self, floor: Option<i16>) -> bool {
        floor.is_none_or(|f| self.margin_milli() >= f)
    }
}

/// A margin as [`Edge::margin_milli`] keeps it: thousandths, rounded down.
pub fn margin_milli(margin: f64) -> i16 {
    (margin * 1000.0).floor().clamp(-30_000.0, 30_000.0) as i16
}

/// The floor [`Edge::robust_at`] takes for a margin `min_margin`.
pub fn margin_floor(min_margin: f64) -> i16 {
    (min_margin * 1000.0).ceil() as i16
}

/// The built graph.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Graph {
    pub object: String,
    /// SHA-256 of the inputs: cell, object, grasp database, settings.
    pub digest: String,
    pub settings: GraphSettings,
    pub points: Vec<[f64; 2]>,
    /// The stable placements the poses use (rolling step `settings.roll_step_deg`).
    pub placements: Vec<crate::placement::Placement>,
    /// Indices (in `placements`) of the bouquets' base placements.
    pub bouquet_bases: Vec<usize>,
    pub poses: Vec<ObjectPose>,
    #[serde(with = "packed")]
    pub nodes: Vec<Node>,
    /// `edges[offsets[n]..offsets[n + 1]]` leave node `n`.
    #[serde(with = "packed")]
    pub offsets: Vec<u32>,
    /// Held nodes of pose `p` are `pose_offsets[p]..pose_offsets[p + 1]`, by grasp
    /// (a grasp's branches consecutive, nearest the home configuration first).
    #[serde(with = "packed")]
    pub pose_offsets: Vec<u32>,
    #[serde(with = "packed")]
    pub edges: Vec<Edge>,
    /// Derived search data, built on first use.
    #[serde(skip)]
    pub(crate) index: LazyIndex,
}

/// A [`index::SearchIndex`] built on first use; it follows from the graph, so it
/// takes no part in comparisons.
#[derive(Debug, Clone, Default)]
pub struct LazyIndex(std::sync::OnceLock<index::SearchIndex>);

impl PartialEq for LazyIndex {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

/// Counts by kind.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct GraphStats {
    pub poses: usize,
    pub held_nodes: usize,
    pub hub_nodes: usize,
    pub edges_by_primitive: std::collections::BTreeMap<String, usize>,
    /// Bytes of the encoded graph.
    pub encoded_bytes: usize,
}

/// The graph file format.
pub const FORMAT: crate::codec::Format =
    crate::codec::Format { magic: *b"REPOSEGR", name: "repose graph", version: 5 };

impl Graph {
    /// The derived search data (components, heuristic bound), built on first call.
    pub fn search_index(&self) -> &index::SearchIndex {
        self.index.0.get_or_init(|| index::SearchIndex::new(self))
    }

    pub fn out_edges(&self, n: u32) -> &[Edge] {
        &self.edges[self.offsets[n as usize] as usize..self.offsets[n as usize + 1] as usize]
    }

    /// The held nodes of (pose, grasp): one per collision-free IK branch the arm
    /// holds it in (empty if none).
    pub fn nodes_of(&self, pose: u32, grasp: u32) -> std::ops::Range<u32> {
        let (a, b) = (self.pose_offsets[pose as usize], self.pose_offsets[pose as usize + 1]);
        let slice = &self.nodes[a as usize..b as usize];
        let key = |n: &Node| if let Node::Held { grasp, .. } = n { *grasp } else { u32::MAX };
        let lo = slice.partition_point(|n| key(n) < grasp);
        let hi = slice.partition_point(|n| key(n) <= grasp);
        a + lo as u32..a + hi as u32
    }

    pub fn stats(&self) -> GraphStats {
        let mut s = GraphStats { poses: self.poses.len(), ..Default::default() };
        for n in &self.nodes {
            match n {
                Node::Held { .. } => s.held_nodes += 1,
                _ => s.hub_nodes += 1,
            }
        }
        for e in &self.edges {
            *s.edges_by_primitive.entry(format!("{:?}", e.primitive())).or_default() += 1;
        }
        s.encoded_bytes = crate::codec::to_bytes(self).map(|b| b.len()).unwrap_or(0);
        s
    }

    pub fn save(&self, path: &std::path::Path) -> Result<(), crate::codec::CodecError> {
        crate::codec::write_atomic(path, &crate::codec::encode_framed(&FORMAT, self)?)
    }

    pub fn load(path: &std::path::Path) -> Result<Graph, crate::codec::CodecError> {
        crate::codec::read_framed(&FORMAT, path)
    }

    /// The graph with its large arrays moved where `huge_pages` puts them (a
    /// built graph; a decoded one is read into them, `graph::packed`).
    pub fn in_huge_pages(mut self) -> Graph {
        self.nodes = huge_pages::copied(std::mem::take(&mut self.nodes));
        self.offsets = huge_pages::copied(std::mem::take(&mut self.offsets));
        self.edges = huge_pages::copied(std::mem::take(&mut self.edges));
        self
    }
}

/// Why a graph could not be built.
#[derive(Debug, thiserror::Error)]
pub enum GraphError {
    #[error("no object `{0}` in the cell")]
    UnknownObject(String),
    #[error("the grasp database is for `{found}`, not `{expected}`")]
    WrongDatabase { found: String, expected: String },
    #[error("graph settings: {0}")]
    Settings(String),
    #[error(transparent)]
    Placement(#[from] crate::placement::PlacementError),
    #[error(transparent)]
    Collision(#[from] crate::collision::CollisionError),
    #[error(transparent)]
    Codec(#[from] crate::codec::CodecError),
}
