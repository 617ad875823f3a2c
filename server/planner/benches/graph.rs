//! Criterion bench of the task level: one query (connect start and goal, then the
//! combined-mode search) on the default stick graph. The graph build itself (≈ 5 s)
//! is timed by `repose graph`.

use std::collections::HashSet;
use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use repose_planner::graph::build::World;
use repose_planner::graph::poses::{bouquet_pose, placement_pose};
use repose_planner::graph::{GraphSettings, Mode, Query, build};
use repose_planner::grasp::AnnotationSettings;
use repose_planner::grasp::db::GraspDb;
use repose_planner::{Cell, CollisionModel, CollisionSettings, RobotModel};

fn query(c: &mut Criterion) {
    let cell = Cell::builtin();
    let robot = RobotModel::from_cell(&cell).unwrap();
    let collision = CollisionModel::new(&cell, &robot, CollisionSettings::default()).unwrap();
    let db = GraspDb::build(&cell, &robot, &collision, "stick", &AnnotationSettings::default()).unwrap();
    let settings = GraphSettings::for_object(cell.object("stick").unwrap());
    let graph = build(&cell, &robot, &collision, &db, &settings).unwrap();
    let world = World::new(&cell, &robot, &collision, "stick", &db.grasps, settings.home).unwrap();
    let base = &graph.placements[graph.bouquet_bases[0]];
    // The first scenario's task.
    let start = placement_pose(&cell, base, 0.324, -0.033, 105f64.to_radians());
    let goal = bouquet_pose(
        &cell,
        cell.object("stick").unwrap(),
        base,
        45f64.to_radians(),
        0.268,
        0.163,
        318f64.to_radians(),
    )
    .0;
    let q = Query::new(&graph, &world, &start, &goal);
    assert!(q.search(Mode::Combined, &HashSet::new()).is_ok());
    let mut g = c.benchmark_group("query");
    g.sample_size(30);
    g.bench_function("connect_start_goal", |b| {
        b.iter(|| black_box(Query::new(&graph, &world, &start, &goal)))
    });
    g.bench_function("search_combined", |b| {
        b.iter(|| black_box(q.search(Mode::Combined, &HashSet::new()).unwrap()))
    });
    g.bench_function("search_droop_only", |b| {
        b.iter(|| black_box(q.search(Mode::DroopOnly, &HashSet::new()).unwrap()))
    });
    g.finish();
}

criterion_group!(benches, query);
criterion_main!(benches);
