//! `repose graph`: build the combined regrasp + drooping graph of an object and
//! report its size and build time.

use std::path::Path;
use std::time::Instant;

use anyhow::{Context, Result};
use repose_planner::graph::{Graph, GraphSettings, build};
use repose_planner::grasp::AnnotationSettings;
use repose_planner::grasp::db::GraspDb;
use repose_planner::{Cell, CollisionModel, CollisionSettings, RobotModel};

/// Annotates `object`'s grasps and builds its graph on `planner`'s models, the
/// sizes and build time printed.
pub fn prepare(planner: &repose_planner::Planner, object: &str) -> Result<repose_planner::Prepared> {
    let t = Instant::now();
    let prepared = repose_planner::Prepared::build(planner, object)?;
    print_stats(&prepared.graph, prepared.db.grasps.len(), t.elapsed().as_secs_f64());
    Ok(prepared)
}

/// Builds the grasp database and the graph; returns both and the graph build time.
pub fn build_graph(cell: &Cell, object: &str, settings: &GraphSettings) -> Result<(GraspDb, Graph, f64)> {
    let robot = RobotModel::from_cell(cell).context("building the robot model")?;
    let collision = CollisionModel::new(cell, &robot, CollisionSettings::default())?;
    let db = GraspDb::build(cell, &robot, &collision, object, &AnnotationSettings::default())?;
    let start = Instant::now();
    let graph = build(cell, &robot, &collision, &db, settings)?;
    Ok((db, graph, start.elapsed().as_secs_f64()))
}

pub fn print_stats(graph: &Graph, grasps: usize, seconds: f64) {
    let s = graph.stats();
    let bases: Vec<String> = graph
        .bouquet_bases
        .iter()
        .map(|b| format!("{b} (normal {:?})", graph.placements[*b].normal.map(|x| x.round() as i32)))
        .collect();
    println!(
        "{}: {} placements; bouquets pivot from {}",
        graph.object,
        graph.placements.len(),
        bases.join(", ")
    );
    println!(
        "{}: {} grasps x {} object poses -> {} held nodes + {} hubs, {} edges {:?}; {:.1} MB encoded; built in {:.2} s",
        graph.object,
        grasps,
        s.poses,
        s.held_nodes,
        s.hub_nodes,
        graph.edges.len(),
        s.edges_by_primitive,
        s.encoded_bytes as f64 / 1e6,
        seconds
    );
}

pub fn run(cell: Option<&Path>, object: &str, out: &Path) -> Result<()> {
    let cell = crate::grasps::load_cell(cell)?;
    let section = cell.object(object).ok_or_else(|| anyhow::anyhow!("no object `{object}` in the cell"))?;
    let (db, graph, seconds) = build_graph(&cell, object, &GraphSettings::for_object(section))?;
    print_stats(&graph, db.grasps.len(), seconds);
    let path = out.join("graphs").join(format!("{}.{object}.graph", cell.spec.name));
    graph.save(&path)?;
    println!("wrote {}", path.display());
    Ok(())
}
