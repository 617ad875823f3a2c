//! Plans that hold over the whole uncertainty box: seeded random tasks without
//! lifts, at any pitch and roll, planned at the motion level through the façade,
//! exported, and replayed by `repose-verify` at every one of the 32 corners of its
//! sweep (its own contact model, sharing no code with the planner's mechanics).
//! Each robust plan passes all of them. Nominal plans (`robust: false`) whose
//! reported margin is negative are the ones the sweep fails: the margin says what
//! the physics does.

use repose_planner::graph::Mode;
use repose_planner::math::{Iso, Vec3};
use repose_planner::{Cell, PlanQuery, Planner, Prepared};

/// `n` seeded tasks of `object`: a graph pose flat on the table to a tilted goal off
/// the graph's grid (continuous pitch, contact and yaw), both at a random roll.
fn tasks(cell: &Cell, prepared: &Prepared, object: &str, seed: u64, n: usize) -> Vec<(Iso, Iso)> {
    use rand::{Rng, SeedableRng};
    let graph = &prepared.graph;
    let section = cell.object(object).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let with_nodes = |flat: bool| -> Vec<usize> {
        (0..graph.poses.len())
            .filter(|&i| {
                graph.pose_offsets[i + 1] > graph.pose_offsets[i] && graph.poses[i].is_flat() == flat
            })
            .collect()
    };
    let (flat, tilted) = (with_nodes(true), with_nodes(false));
    let base = &graph.placements[graph.bouquet_bases[0]];
    (0..n)
        .map(|_| {
            let mut start = graph.poses[flat[rng.random_range(0..flat.len())]].iso();
            let p = &graph.poses[tilted[rng.random_range(0..tilted.len())]];
            let yaw = p.yaw as f64 * std::f64::consts::TAU / graph.settings.yaw_steps as f64
                + rng.random_range(-10f64..10.0).to_radians();
            let (x, y) =
                (p.contact[0] + rng.random_range(-0.04..0.04), p.contact[1] + rng.random_range(-0.04..0.04));
            let pitch = rng.random_range(5f64..45.0).to_radians();
            let mut goal =
                repose_planner::graph::poses::bouquet_pose(cell, section, base, pitch, x, y, yaw).0;
            if section.axisymmetric() {
                start *= Iso::rotation(Vec3::x() * rng.random_range(-3.1..3.1));
                goal *= Iso::rotation(Vec3::x() * rng.random_range(-3.1..3.1));
            }
            (start, goal)
        })
        .collect()
}

/// The plan's replay swept over the verifier's 32 corners: the failing corners'
/// primitives, and the worst's verdict.
fn sweep(
    planner: &Planner,
    outcome: &repose_planner::PlanOutcome,
    name: &str,
) -> (Vec<&'static str>, String) {
    let replay = planner.replay(outcome).unwrap();
    let json = serde_json::to_string(&replay).unwrap();
    // Kept for `repose-server verify --sweep` and a viewer when a test fails.
    let dir = repose_tests::workspace().join("target/robust-replays");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join(format!("{}.replay.json", name.replace(' ', "-"))), &json).unwrap();
    let replay = repose_verify::Replay::parse(&json).unwrap();
    let report = repose_verify::Report::make(&replay, &repose_verify::Model::default(), true).unwrap();
    assert!(report.nominal.passed(), "{name} fails at the nominal figures: {}", report.verdict());
    let sweep = report.sweep.as_ref().unwrap();
    let failed =
        sweep.corners.iter().filter_map(|c| c.outcome.failure.as_ref().map(|f| f.primitive)).collect();
    (failed, report.verdict())
}

fn query(object: &str, (start, goal): (Iso, Iso), robust: bool) -> PlanQuery {
    PlanQuery {
        lift: false,
        robust,
        max_researches: 30,
        mode: Mode::Combined,
        ..PlanQuery::new(object, start, goal)
    }
}

#[test]
fn robust_plans_hold_at_every_corner_and_nominal_ones_say_when_they_do_not() {
    let planner = Planner::new(Cell::builtin()).unwrap();
    let min_margin = planner.cell.spec.mechanics.min_margin;
    let (mut planned, mut held, mut droops, mut weak_nominal, mut failures) =
        (0, 0, 0, Vec::new(), Vec::new());
    let mut explained = 0;
    for (object, seed, n) in [("stick", 27, 6), ("duckboard", 9, 3)] {
        let (prepared, _) =
            planner.prepare_with(object, &repose_tests::BuiltStore::of(&planner.cell)).unwrap();
        for (k, task) in tasks(&planner.cell, &prepared, object, seed, n).into_iter().enumerate() {
            let name = format!("{object} task {k}");
            let robust = planner.plan(&query(object, task, true));
            // No robust plan where a nominal one exists: the answer says why, in the
            // mechanics' words (which step, how much capacity is left, what fails).
            if let Err(e) = &robust
                && planner.plan(&query(object, task, false)).is_ok()
            {
                let text = e.to_string();
                assert!(
                    matches!(e, repose_planner::planner::PlanError::NoPath { .. })
                        && text.contains("no plan holds over the uncertainty box")
                        && text.contains("of its capacity at the worst corner"),
                    "{name}: {text}"
                );
                explained += 1;
            }
            if let Ok(outcome) = robust {
                let r = outcome.robustness;
                assert!(r.motion && r.robust && r.margin.value >= min_margin, "{name}: {r:?}");
                let (failed, verdict) = sweep(&planner, &outcome, &name);
                // What the box is for: no droop fails anywhere in it (the stiff
                // side lifted the far end before; the weak side drops it).
                assert!(!failed.contains(&"droop"), "{name}, a robust plan ({r:?}): {verdict}");
                if failed.is_empty() {
                    held += 1;
                } else {
                    failures.push(format!("{name} ({r:?}): {} corners: {verdict}", failed.len()));
                }
                planned += 1;
                droops += outcome.plan.droop_runs();
            }
            if let Ok(outcome) = planner.plan(&query(object, task, false))
                && outcome.robustness.margin.value < -0.05
                && outcome.plan.droop_runs() > 0
            {
                weak_nominal.push((name, outcome));
            }
        }
    }
    eprintln!(
        "{planned} of 9 planned robustly ({droops} droop runs); {} nominal plans fail the box; \
         {explained} answered NoPath with the mechanics",
        weak_nominal.len()
    );
    eprintln!("{held} of {planned} robust plans pass all 32 corners; the others:\n{}", failures.join("\n"));
    assert!(planned >= 5 && held == planned, "{held} of {planned} robust plans hold at every corner");
    // Nominal plans that the mechanics say fail somewhere in the box fail the
    // verifier's sweep too (at least one of the first two).
    assert!(!weak_nominal.is_empty(), "every nominal plan held over the box: nothing to tell apart");
    let failing: usize = weak_nominal
        .iter()
        .take(2)
        .map(|(n, o)| usize::from(!sweep(&planner, o, &format!("{n} nominal")).0.is_empty()))
        .sum();
    assert!(
        failing >= 1,
        "nominal plans with negative margins all passed the sweep: {:?}",
        weak_nominal.iter().map(|(n, o)| (n, o.robustness)).collect::<Vec<_>>()
    );
}

/// The paper's scenarios that droop: their robust plans pass every corner of the
/// sweep, droops included (the main job's table shows the same).
#[test]
fn the_drooping_scenarios_hold_at_every_corner() {
    let planner = Planner::new(Cell::builtin()).unwrap();
    for name in ["stick-two-transitions", "duckboard-slide-droop"] {
        let scenario = repose_planner::scenario::Scenario::builtin(name).unwrap();
        planner.prepare_with(&scenario.object, &repose_tests::BuiltStore::of(&planner.cell)).unwrap();
        let outcome = planner.plan(&planner.scenario_query(&scenario).unwrap()).unwrap();
        assert!(outcome.plan.droop_runs() >= 1, "{name}: {:?}", outcome.plan.primitives());
        assert!(outcome.robustness.robust, "{name}: {:?}", outcome.robustness);
        let (failed, verdict) = sweep(&planner, &outcome, name);
        assert!(failed.is_empty(), "{name}: {verdict}");
    }
}
