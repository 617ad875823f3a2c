//! The A* moving bound (`graph/pose_distances.rs`) against the graph itself:
//! for goals at a handful of poses, the cheapest way from every node to a node
//! held at the goal pose, by a Dijkstra over the graph's own reversed edges
//! (releases and takes free, since the class bound pays for them; no lifts,
//! which the lift cap covers), is never below the pose table's figure, and
//! equals it at most nodes: the table loses only what the grasps' own limits add.

use repose_planner::graph::{Graph, Node, Primitive};

#[test]
fn the_pose_table_bounds_every_path_and_is_mostly_exact() {
    let (exact, compared) = moving_costs_against_paths(&repose_tests::built("duckboard").graph);
    eprintln!("duck-board: the pose table is exact at {exact} of {compared} nodes");
    assert!(compared > 10_000, "only {compared} nodes compared");
    assert!(exact * 2 >= compared, "the pose table is exact at {exact} of {compared} nodes only");
}

/// Checks every node that reaches each goal pose (panics on a bound above the
/// path's cost): the nodes where bound and path agree, and those compared.
fn moving_costs_against_paths(graph: &Graph) -> (usize, usize) {
    use std::cmp::Reverse;
    use std::collections::BinaryHeap;
    let index = graph.search_index();
    let n = graph.nodes.len();
    let mut reverse: Vec<Vec<(u32, f64)>> = vec![Vec::new(); n];
    for v in 0..n as u32 {
        for e in graph.out_edges(v) {
            let free = matches!(e.primitive(), Primitive::Release | Primitive::Regrasp);
            if !matches!(e.primitive(), Primitive::Lift | Primitive::Place) {
                reverse[e.to as usize].push((v, if free { 0.0 } else { e.cost() as f64 }));
            }
        }
    }
    let (mut exact, mut compared) = (0, 0);
    for goal in (0..graph.poses.len() as u32).step_by(graph.poses.len() / 6 + 1) {
        let bound = index.pose_distances.into_goal(graph, std::iter::once((goal, 0.0)));
        let mut cost = vec![f64::INFINITY; n];
        let mut heap = BinaryHeap::new();
        for v in graph.pose_offsets[goal as usize]..graph.pose_offsets[goal as usize + 1] {
            cost[v as usize] = 0.0;
            heap.push(Reverse((0u64, v)));
        }
        while let Some(Reverse((bits, v))) = heap.pop() {
            let d = f64::from_bits(bits);
            if d > cost[v as usize] {
                continue;
            }
            for &(from, w) in &reverse[v as usize] {
                if d + w < cost[from as usize] {
                    cost[from as usize] = d + w;
                    heap.push(Reverse(((d + w).to_bits(), from)));
                }
            }
        }
        for v in 0..n as u32 {
            let path = cost[v as usize];
            if path.is_infinite() || matches!(graph.nodes[v as usize], Node::Lifted { .. }) {
                continue;
            }
            let b = bound[index.pose(v) as usize];
            assert!(b <= path + 1e-9, "node {v}: bound {b}, a path of {path} to pose {goal}");
            compared += 1;
            // (The table rounds down to 1/64.)
            exact += (path - b < 1.0 / 64.0) as usize;
        }
    }
    (exact, compared)
}
