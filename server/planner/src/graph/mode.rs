//! What a search may use: the modes of the paper's comparison (regrasp only,
//! droop only, combined) and which nodes and edges each allows. Everything else
//! in `graph/` reads these; they read only the graph's own types.

use serde::{Deserialize, Serialize};

use super::{Graph, Node, PoseKind, Primitive};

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

/// Whether a search in `mode` may visit node `n`.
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

/// Whether a search in `mode` may take an edge of primitive `p`.
pub(super) fn edge_allowed(p: Primitive, mode: Mode) -> bool {
    match mode {
        Mode::Combined => true,
        Mode::RegraspOnly => p != Primitive::Droop,
        Mode::DroopOnly => matches!(p, Primitive::Slide | Primitive::Droop),
    }
}
