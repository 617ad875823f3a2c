//! What loading a graph file costs, stage by stage, on one thread: reading it,
//! decoding it, and building its search index (the pose-distance table's rows are
//! made afterwards, in the background, and are timed apart).
//!
//! `RAYON_NUM_THREADS=1 cargo run --release -p repose-planner --example graph_load -- out/cache/graphs/*.graph`

use std::path::Path;
use std::time::Instant;

fn main() {
    for path in std::env::args().skip(1) {
        let seconds = |t: Instant| t.elapsed().as_secs_f64();
        let t = Instant::now();
        let bytes = std::fs::read(&path).expect("a readable graph file");
        let read = seconds(t);
        let t = Instant::now();
        let graph: repose_planner::graph::Graph =
            repose_planner::codec::decode_framed(&repose_planner::graph::FORMAT, &bytes, Path::new(&path))
                .expect("a graph file");
        let decode = seconds(t);
        let t = Instant::now();
        let index = graph.search_index();
        let indexed = seconds(t);
        let t = Instant::now();
        index.pose_distances.fill(&graph);
        let table = seconds(t);
        println!(
            "{path}: {} nodes, {} edges: read {read:.3} s, decode {decode:.3} s, index {indexed:.3} s; \
             pose-distance rows {table:.3} s",
            graph.nodes.len(),
            graph.edges.len()
        );
    }
}
