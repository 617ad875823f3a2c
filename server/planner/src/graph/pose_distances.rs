//! The least cost of moving the object from one graph pose to another, whatever
//! holds it: a table over pairs of poses, derived from the graph's edges between
//! two poses (slides, droops, pivots; a release or a take keeps the pose, a lift
//! leaves the table), by one Dijkstra per pose over the reversed pose graph.
//!
//! What the A* bounds read of it: a path from a node at pose `p` into a query's
//! goal enters through one of the goal's near poses `g` (by a slide that costs
//! the connection `c_g`) or by a place (the lift cap covers those), so it pays at
//! least `min_g dist(p → g) + c_g` for its moving edges. That counts translation,
//! yaw and pitch together, where the distance and shape bounds take the larger of
//! separate figures. Every grasp is allowed in the pose graph, so the bound never
//! exceeds what a held node pays, and it adds to the grasp-class bound as those do
//! (class changes keep the pose).
//!
//! Nothing of it is made at load: the reversed pose graph on first use, a row
//! (one goal pose's) when a query first enters that pose, and
//! [`PoseDistances::fill`] makes the rest (a server calls it in the background
//! once it serves). The whole table took a third of loading the four built-in
//! graphs; a query meanwhile makes the rows it needs, 0.1 ms each.

use std::cmp::Reverse;
use std::sync::OnceLock;

use std::collections::BinaryHeap;

use super::{Graph, Node};

/// Stored costs are in steps of `1 / SCALE`, rounded down.
const SCALE: f64 = 64.0;
use super::COST_STEPS as EDGE_STEPS;
/// No way between the two poses.
const NONE: u16 = u16::MAX;
/// A graph with more poses has no table (it would take over 72 MB, growing
/// with the square): its bound falls back to the distance and shape bounds.
/// The default stick graph has 1,169 poses, the duck-board's 2,805.
const MAX_POSES: usize = 6_000;

#[derive(Debug, Clone, Default)]
pub struct PoseDistances {
    poses: usize,
    reversed: OnceLock<Reversed>,
    /// `into[g][p]`: the least cost from pose `p` to pose `g`, in `1 / SCALE`
    /// steps rounded down ([`NONE`]: none; a cost beyond the range is stored as
    /// the range's top, still a lower bound), made on first use. Empty: no table.
    into: Vec<OnceLock<Box<[u16]>>>,
}

/// The pose graph reversed: the poses `into_pose[start[b]..start[b + 1]]` enter
/// pose `b`, each with its cheapest edge's cost in 1/1024 steps.
#[derive(Debug, Clone, Default)]
struct Reversed {
    start: Vec<u32>,
    into_pose: Vec<(u32, u32)>,
}

/// The table follows from the graph: equal graphs, equal tables.
impl PartialEq for PoseDistances {
    fn eq(&self, other: &Self) -> bool {
        self.poses == other.poses && self.into.len() == other.into.len()
    }
}

/// The graph pose of node `n` (none for a lifted hub).
pub(super) fn pose_of(n: &Node) -> Option<u32> {
    match n {
        Node::Held { pose, .. } | Node::Released { pose } => Some(*pose),
        Node::Lifted { .. } => None,
    }
}

impl PoseDistances {
    /// The table of `graph`, none of it made yet.
    pub fn new(graph: &Graph) -> PoseDistances {
        let poses = graph.poses.len();
        let rows = if poses > MAX_POSES { 0 } else { poses };
        PoseDistances { poses, reversed: OnceLock::new(), into: (0..rows).map(|_| OnceLock::new()).collect() }
    }

    fn reversed(&self, graph: &Graph) -> &Reversed {
        self.reversed.get_or_init(|| {
            let poses = self.poses;
            // The cheapest edge between each ordered pair of poses, reversed (by
            // the pose it enters), in compressed rows.
            // (Kept per pair as the edges are read: millions of edges join some
            // tens of thousands of pairs, and sorting the edges was a tenth of
            // loading a graph.)
            let mut cheapest: foldhash::HashMap<(u32, u32), f32> = Default::default();
            for n in 0..graph.nodes.len() as u32 {
                let Some(a) = pose_of(&graph.nodes[n as usize]) else { continue };
                for e in graph.out_edges(n) {
                    if let Some(b) = pose_of(&graph.nodes[e.to as usize])
                        && a != b
                    {
                        let c = cheapest.entry((b, a)).or_insert(e.cost());
                        *c = c.min(e.cost());
                    }
                }
            }
            let mut pairs: Vec<(u32, u32, f32)> = cheapest.into_iter().map(|((b, a), c)| (b, a, c)).collect();
            pairs.sort_unstable_by_key(|p| (p.0, p.1));
            let mut start = vec![0u32; poses + 1];
            for &(b, ..) in &pairs {
                start[b as usize + 1] += 1;
            }
            for i in 0..poses {
                start[i + 1] += start[i];
            }
            // Edge costs are whole 1/1024 steps (`Edge::cost`): summed as integers,
            // exactly as the search's floats sum them.
            let into_pose = pairs.iter().map(|&(_, a, c)| (a, (c * EDGE_STEPS).round() as u32)).collect();
            Reversed { start, into_pose }
        })
    }

    /// Every row of `graph`'s table not made yet, in parallel (a server calls it
    /// in the background).
    pub fn fill(&self, graph: &Graph) {
        use rayon::prelude::*;
        (0..self.into.len() as u32).into_par_iter().for_each(|g| {
            self.row(graph, g);
        });
    }

    /// Goal pose `g`'s row, made now if not yet.
    fn row(&self, graph: &Graph, g: u32) -> &[u16] {
        self.into[g as usize].get_or_init(|| row_of(self.reversed(graph), self.poses, g))
    }

    /// The least cost of the moving edges from each pose into a goal entered at
    /// `near` (pose, connection cost): `min_g dist(p → g) + c_g`, infinite where
    /// no near pose is reached (0 everywhere without a table).
    pub fn into_goal(&self, graph: &Graph, near: impl Iterator<Item = (u32, f64)>) -> Vec<f64> {
        if self.into.is_empty() {
            return vec![0.0; self.poses];
        }
        let mut out = vec![f64::INFINITY; self.poses];
        for (g, c) in near {
            for (o, &d) in out.iter_mut().zip(self.row(graph, g)) {
                if d != NONE {
                    *o = o.min(d as f64 / SCALE + c);
                }
            }
        }
        out
    }
}

/// Rounded down to the table's steps (never above `d`), with float slack: the
/// search sums the same edge costs in another order, and a cost that is a whole
/// number of steps could come out a hair below the table's.
fn quantised(d: f64) -> u16 {
    if d.is_infinite() {
        NONE
    } else {
        ((d * SCALE * (1.0 - 1e-9)).floor().max(0.0)).min((NONE - 1) as f64) as u16
    }
}

/// Goal pose `g`'s row of the table over the reversed pose graph `r`.
fn row_of(r: &Reversed, poses: usize, g: u32) -> Box<[u16]> {
    dijkstra_into(g, poses, &r.start, &r.into_pose)
        .iter()
        .map(|&d| if d == u32::MAX { NONE } else { quantised(d as f64 / EDGE_STEPS as f64) })
        .collect()
}

/// The least cost from every pose to `g` in 1/1024 steps (`u32::MAX`: none),
/// over the reversed rows.
fn dijkstra_into(g: u32, poses: usize, start: &[u32], into_pose: &[(u32, u32)]) -> Vec<u32> {
    let mut dist = vec![u32::MAX; poses];
    dist[g as usize] = 0;
    let mut heap = BinaryHeap::from([Reverse((0u32, g))]);
    while let Some(Reverse((d, b))) = heap.pop() {
        if d > dist[b as usize] {
            continue;
        }
        for &(a, c) in &into_pose[start[b as usize] as usize..start[b as usize + 1] as usize] {
            let nd = d.saturating_add(c);
            if nd < dist[a as usize] {
                dist[a as usize] = nd;
                heap.push(Reverse((nd, a)));
            }
        }
    }
    dist
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantised_costs_never_exceed_the_cost() {
        for d in [0.0, 1e-9, 0.3, 1.0 / 64.0, 2.5, 17.123456, 1023.9, 5e6] {
            let q = quantised(d);
            assert!(q as f64 / SCALE <= d * (1.0 - 1e-9) || d == 0.0, "{d} stored as {q}");
            assert!(d > 1023.0 || d - q as f64 / SCALE <= 1.0 / SCALE, "{d} stored as {q}");
        }
        assert_eq!(quantised(f64::INFINITY), NONE);
    }

    #[test]
    fn rows_are_least_costs_rounded_down() {
        // Three poses in a row, 0 → 1 → 2 at 1.0 each, and 0 → 2 directly at
        // 2.5; reversed: 0 enters 1, 0 and 1 enter 2.
        let r = Reversed { start: vec![0, 0, 1, 3], into_pose: vec![(0, 1024), (0, 2560), (1, 1024)] };
        let exact = |row: &[u16], want: [f64; 3]| {
            row.iter().zip(want).all(|(&q, w)| if w.is_infinite() { q == NONE } else { q == quantised(w) })
        };
        assert!(exact(&row_of(&r, 3, 2), [2.0, 1.0, 0.0]));
        assert!(exact(&row_of(&r, 3, 1), [1.0, 0.0, INF]));
        assert!(exact(&row_of(&r, 3, 0), [0.0, INF, INF]));
        // Each figure at most one step below the exact one, never above.
        assert!(row_of(&r, 3, 2).iter().zip([2.0, 1.0, 0.0]).all(|(&q, w)| {
            let d = q as f64 / SCALE;
            d <= w && d >= w - 1.0 / SCALE
        }));
    }

    const INF: f64 = f64::INFINITY;
}
