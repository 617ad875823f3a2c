//! The paper's four experiments as named scenarios (`assets/scenarios/`), each
//! solved with the kind of sequence the paper reports, at Dijkstra's cost on the
//! full default graph, and physically valid: every droop edge satisfies the
//! mechanics, every lifted transfer holds.

use std::collections::HashSet;

use repose_planner::graph::Primitive;
use repose_planner::math::{Pt3, Vec3, iso_from_wire};
use repose_planner::scenario::Scenario;

fn solve(name: &str) {
    let scenario = Scenario::load(name).unwrap();
    // The built-in scenarios add no obstacles, so the cell's default graph serves.
    assert!(scenario.obstacles.is_empty());
    let b = repose_tests::built(&scenario.object);
    let (cell, db, graph) = (&b.cell, &b.db, &b.graph);
    let settings = graph.settings;
    let world = b.world();
    let (start, goal) = scenario.poses(cell, &settings).unwrap();
    let query = scenario.query(graph, &world, &start, &goal);
    let plan = query.search(scenario.mode.into(), &HashSet::new()).unwrap_or_else(|e| panic!("{name}: {e}"));
    // Optimal on the full default graph: A* with every bound gives the cost of
    // plain Dijkstra over the same connected query (these plans regrasp, droop and
    // slide across yaws, so every bound is at work).
    let dijkstra = scenario
        .query(graph, &world, &start, &goal)
        .uninformed()
        .search(scenario.mode.into(), &HashSet::new())
        .unwrap_or_else(|e| panic!("{name}: Dijkstra: {e}"));
    assert!(
        (plan.cost - dijkstra.cost).abs() < 1e-6,
        "{name}: A* {} vs Dijkstra {}",
        plan.cost,
        dijkstra.cost
    );
    let e = scenario.expect;
    assert_eq!(plan.droop_runs(), e.droop_runs, "{name}: {:?}", plan.primitives());
    assert_eq!(plan.regrasps(), e.releases, "{name}: {:?}", plan.primitives());
    if e.only_combined {
        for mode in [repose_planner::graph::Mode::RegraspOnly, repose_planner::graph::Mode::DroopOnly] {
            assert!(query.search(mode, &HashSet::new()).is_err(), "{name}: {mode:?} solves it too");
        }
    }
    if e.slide_first {
        let first =
            plan.primitives().into_iter().skip(1).find(|p| *p != Primitive::Lift && *p != Primitive::Place);
        assert_eq!(first, Some(Primitive::Slide), "{name}: {:?}", plan.primitives());
    }
    // Physical validity of every step, by independent statics over the box: a
    // droop droops at the stiffest corner (most pad friction and force at the
    // softest command, the pads' pressure at the rim of their contact, the
    // lightest object: the table keeps part of the weight, so the far end stays
    // down) and does not jam going down at the most table friction; a lifted
    // transfer holds at any orientation at the weakest corner.
    let object = cell.object(&scenario.object).unwrap();
    let fig = repose_tests::statics::Figures::of(cell, &scenario.object);
    let light = repose_tests::statics::Figures { weight: fig.weight * fig.mass_box[0], ..fig.clone() };
    let com = Pt3::from(object.com);
    for w in plan.steps.windows(2) {
        match w[1].primitive {
            Some(Primitive::Droop) => {
                let (ga, gb) =
                    (&db.grasps[w[0].grasp.unwrap() as usize], &db.grasps[w[1].grasp.unwrap() as usize]);
                let (a, b) = (iso_from_wire(&w[0].object), iso_from_wire(&w[1].object));
                let tcp = a * ga.object_from_tcp();
                let jaw = tcp.rotation * Vec3::y();
                assert!(((b * gb.object_from_tcp()).rotation * Vec3::y() - jaw).norm() < 1e-2);
                let up = (b * gb.grasp_point()).z > (a * ga.grasp_point()).z;
                for (o, g_) in [(a, ga), (b, gb)] {
                    let g = o * g_.grasp_point();
                    let c = repose_tests::statics::table_contact(&object.shape, &o, &g);
                    let (_, cap) = fig.torsion(&(o.inverse() * tcp), g_.width);
                    let stiff = fig.stiffest_torque(cap, fig.force_range[0]);
                    let n = light.droop_table_load(&c, &g, &(o * com), &jaw, up, stiff);
                    assert!(n > 0.0, "{name}: a droop that would not droop ({n:.3} N on the table)");
                    let theta = (g.z - c.z).atan2(Vec3::new(g.x - c.x, g.y - c.y, 0.0).norm());
                    let mu = fig.mu_table * fig.table_friction_box[1];
                    assert!(up || theta.tan() < 1.0 / mu, "{name}: jams going down");
                }
            }
            Some(Primitive::Lift) | Some(Primitive::Place) => {
                let g = &db.grasps[w[0].grasp.or(w[1].grasp).unwrap() as usize];
                let (uniform, _) = fig.torsion(&g.object_from_tcp(), g.width);
                assert!(
                    fig.holds_lifted(&com, &g.grasp_point(), uniform, 2.0),
                    "{name}: lifted by a grasp that does not hold at the weakest corner"
                );
            }
            _ => {}
        }
    }
    // The plan ends at the goal.
    let end = repose_planner::math::iso_from_wire(&plan.steps.last().unwrap().object);
    assert!((end.translation.vector - goal.translation.vector).norm() < 1e-9);
    if scenario.strict_roll {
        assert!(end.rotation.angle_to(&goal.rotation) < 1e-9);
    } else {
        // In a pose that fills the goal's space (an axisymmetric object's roll, a
        // symmetric board's half turns), judged from its corners or axis ends.
        let apart = repose_tests::occupancy::apart(object, &end, &goal);
        assert!(apart < 1e-7, "{name}: ends {:.3} mm from the goal's space", 1e3 * apart);
    }
}

#[test]
fn stick_one_transition() {
    solve("stick-one-transition");
}

#[test]
fn stick_two_transitions() {
    solve("stick-two-transitions");
}

#[test]
fn stick_slide_regrasp_droop() {
    solve("stick-slide-regrasp-droop");
}

#[test]
fn duckboard_slide_droop() {
    solve("duckboard-slide-droop");
}

#[test]
fn every_scenario_file_is_built_in() {
    let dir = repose_planner::scenario::scenario_dir();
    let mut files: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok()?.path().file_stem().map(|s| s.to_string_lossy().into_owned()))
        .collect();
    files.sort();
    let mut builtin: Vec<String> =
        repose_planner::scenario::BUILTIN.iter().map(|(n, _)| n.to_string()).collect();
    builtin.sort();
    assert_eq!(files, builtin);
    for (name, _) in repose_planner::scenario::BUILTIN {
        assert_eq!(Scenario::load(name).unwrap().name, name);
    }
}
