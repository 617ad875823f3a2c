//! Criterion bench of the task level on the default stick graph, as the server
//! plans it: the query of scenario `stick-one-transition` (connect start and goal,
//! then the droop-only search) and of `stick-slide-regrasp-droop` (combined, no
//! lifts, start and goal at the graph's canonical roll), and a goal propped at a
//! pitch off the bouquets' grid; and the first of them through the façade
//! (`Planner::plan`, task level: the ends checked, connected and searched, as a
//! server's worker calls it). The graph build itself is timed by `repose-server graph`.

use std::collections::HashSet;
use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use repose_planner::graph::build::World;
use repose_planner::graph::{Mode, Query, QueryOptions};
use repose_planner::scenario::Scenario;
use repose_planner::{Cell, Planner};

fn query(c: &mut Criterion) {
    let planner = Planner::new(Cell::builtin()).unwrap();
    let prepared = planner.prepare("stick").unwrap();
    let (cell, robot, collision) = (&planner.cell, &planner.robot, &planner.collision);
    let (db, graph) = (&prepared.db, &prepared.graph);
    let settings = graph.settings;
    let world = World::new(cell, robot, collision, "stick", &db.grasps, settings.home).unwrap();
    // The first scenario's task, as the server plans it (droop-only, no lifts).
    let scenario = Scenario::load("stick-one-transition").unwrap();
    let (start, goal) = scenario.poses(cell, &settings).unwrap();
    let q = Query::for_mode(graph, &world, &start, &goal, Mode::DroopOnly, scenario.lift);
    assert!(q.search(Mode::DroopOnly, &HashSet::new()).is_ok());
    let mut g = c.benchmark_group("query");
    g.sample_size(30);
    g.bench_function("connect_start_goal", |b| {
        b.iter(|| black_box(Query::for_mode(graph, &world, &start, &goal, Mode::DroopOnly, scenario.lift)))
    });
    let mut facade = planner.scenario_query(&scenario).unwrap();
    facade.motion = false;
    g.bench_function("planner_plan_task_level", |b| b.iter(|| black_box(planner.plan(&facade).unwrap())));
    g.bench_function("search_droop_only", |b| {
        b.iter(|| black_box(q.search(Mode::DroopOnly, &HashSet::new()).unwrap()))
    });
    // Set 2's task, as the server plans it: combined, no lifts.
    let scenario = Scenario::load("stick-slide-regrasp-droop").unwrap();
    let (start, goal) = scenario.poses(cell, &settings).unwrap();
    let options = QueryOptions { mode: Some(Mode::Combined), lift: scenario.lift, ..Default::default() };
    let connect = || Query::with_options(graph, &world, &start, &goal, options);
    let q = connect();
    assert!(q.search(Mode::Combined, &HashSet::new()).is_ok());
    g.bench_function("connect_start_goal_combined", |b| b.iter(|| black_box(connect())));
    // A search of a query searched before finds its deferred grasps checked:
    // `search_*` time the search alone, `query_*` a fresh query's whole cost.
    g.bench_function("search_combined", |b| {
        b.iter(|| black_box(q.search(Mode::Combined, &HashSet::new()).unwrap()))
    });
    g.bench_function("query_combined", |b| {
        b.iter(|| black_box(connect().search(Mode::Combined, &HashSet::new()).unwrap()))
    });
    // The same goal pitched 7° beyond its bouquet: off the grid, reached by a
    // slide and a pivot.
    let object = repose_planner::ObjectGeometry::from_section(cell.object("stick").unwrap()).unwrap();
    let contact = object.geometry.placed(&goal).lowest_point();
    let pitch = repose_planner::droop::pitch_of(&goal) - 7f64.to_radians();
    let off_grid = repose_planner::droop::pitched(&goal, &contact, pitch).unwrap();
    let connect = || Query::with_options(graph, &world, &start, &off_grid, options);
    let q = connect();
    assert!(q.search(Mode::Combined, &HashSet::new()).is_ok());
    g.bench_function("connect_off_grid_goal", |b| b.iter(|| black_box(connect())));
    g.bench_function("search_off_grid_goal", |b| {
        b.iter(|| black_box(q.search(Mode::Combined, &HashSet::new()).unwrap()))
    });
    g.bench_function("query_off_grid_goal", |b| {
        b.iter(|| black_box(connect().search(Mode::Combined, &HashSet::new()).unwrap()))
    });
    g.finish();
}

criterion_group!(benches, query);
criterion_main!(benches);
