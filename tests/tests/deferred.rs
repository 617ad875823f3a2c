//! Deferred grasp checks (`graph::query`): a query checks its ends' grasps only
//! when the search pops their states, and asks a start grasp's back-out only of
//! the plan's first take. Held here to the eager reference (`Query::uninformed`:
//! every useful grasp checked, back-out included, before a plain Dijkstra) on
//! seeded random tasks off the graph's grid, both objects, every mode, with and
//! without lifts; and each plan's first take is checked with the independent
//! finger boxes: the open hand backs out clear of the resting object.

use std::collections::HashSet;

use repose_planner::graph::{Mode, Query, QueryOptions};
use repose_planner::math::{Iso, Vec3};

/// Seeded tasks: a flat graph pose moved up to 3 cm and turned up to 10° (a
/// start the graph does not hold), to a graph pose or (every other task) a
/// tilted pose at a continuous pitch, contact and yaw.
fn tasks(b: &repose_tests::Built, object: &str, seed: u64, n: usize) -> Vec<(Iso, Iso)> {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let g = &b.graph;
    let with_nodes: Vec<usize> =
        (0..g.poses.len()).filter(|&i| g.pose_offsets[i + 1] > g.pose_offsets[i]).collect();
    let flat: Vec<usize> = with_nodes.iter().copied().filter(|&i| g.poses[i].is_flat()).collect();
    let tilted: Vec<usize> = with_nodes.iter().copied().filter(|&i| !g.poses[i].is_flat()).collect();
    let section = b.cell.object(object).unwrap();
    (0..n)
        .map(|k| {
            let p = g.poses[flat[rng.random_range(0..flat.len())]].iso();
            let shift = Iso::translation(rng.random_range(-0.03..0.03), rng.random_range(-0.03..0.03), 0.0);
            let turn = Iso::rotation(Vec3::z() * rng.random_range(-10f64..10.0).to_radians());
            let start = shift * Iso::from_parts(p.translation, turn.rotation * p.rotation);
            let mut goal = g.poses[with_nodes[rng.random_range(0..with_nodes.len())]].iso();
            if k % 2 == 1 && !tilted.is_empty() {
                let p = &g.poses[tilted[rng.random_range(0..tilted.len())]];
                let base = &g.placements[g.bouquet_bases[0]];
                let yaw = p.yaw as f64 * std::f64::consts::TAU / g.settings.yaw_steps as f64;
                let (x, y) = (
                    p.contact[0] + rng.random_range(-0.04..0.04),
                    p.contact[1] + rng.random_range(-0.04..0.04),
                );
                let pitch = rng.random_range(15f64..60.0).to_radians();
                let yaw = yaw + rng.random_range(-10f64..10.0).to_radians();
                goal = repose_planner::graph::poses::bouquet_pose(&b.cell, section, base, pitch, x, y, yaw).0;
            }
            (start, goal)
        })
        .collect()
}

/// `nominal_too`: also the nominal searches (no margin floor), for an object whose
/// robust plans are few.
fn deferred_checks_answer_as_eager_ones(object: &str, seed: u64, n: usize, nominal_too: bool) -> usize {
    let b = repose_tests::built(object);
    let world = b.world();
    let open = b.cell.spec.gripper.stroke[1];
    let back = b.graph.settings.approach_distance;
    let mut planned = 0;
    for (k, (start, goal)) in tasks(b, object, seed, n).into_iter().enumerate() {
        let floors: &[bool] = if nominal_too { &[false, true] } else { &[false] };
        for (lift, &nominal) in [true, false].into_iter().flat_map(|l| floors.iter().map(move |n| (l, n))) {
            for mode in [Mode::Combined, Mode::RegraspOnly, Mode::DroopOnly] {
                let options = QueryOptions { mode: Some(mode), lift, strict_roll: false };
                let mut lazy = Query::with_options(&b.graph, &world, &start, &goal, options);
                let mut eager = Query::with_options(&b.graph, &world, &start, &goal, options).uninformed();
                if nominal {
                    (lazy, eager) = (lazy.nominal(), eager.nominal());
                }
                let (a, e) = (lazy.search(mode, &HashSet::new()), eager.search(mode, &HashSet::new()));
                let what = format!("{object} task {k}, {mode:?}, lift {lift}, nominal {nominal}");
                assert_eq!(a.as_ref().err(), e.as_ref().err(), "{what}");
                let (Ok(a), Ok(e)) = (a, e) else { continue };
                assert!(
                    (a.cost - e.cost).abs() < 1e-6,
                    "{what}: deferred {} against eager {}",
                    a.cost,
                    e.cost
                );
                planned += 1;
                // A robust plan's lifts and places hold over the box, at the
                // terminals too (virtual edges there have no margin of their own).
                if !nominal {
                    let com = repose_planner::math::Pt3::from(b.cell.object(object).unwrap().com);
                    for s in a.steps.iter().filter(|s| {
                        matches!(
                            s.primitive,
                            Some(
                                repose_planner::graph::Primitive::Lift
                                    | repose_planner::graph::Primitive::Place
                            )
                        )
                    }) {
                        let g = &b.db.grasps[s.grasp.expect("a lifted step holds a grasp") as usize];
                        let held =
                            world.mechanics.hold_margin((com - g.grasp_point()).norm(), &world.torsion(g));
                        assert!(held.is_ok(), "{what}: a robust plan lifts in grasp {}: {held:?}", g.id);
                    }
                    // Its slides and pivots too, at both ends of each: the firm grip
                    // drags the object over the table at the weakest corner, into and
                    // out of the graph as well (a terminal's slide is a virtual edge).
                    for pair in a.steps.windows(2) {
                        if pair[1].primitive != Some(repose_planner::graph::Primitive::Slide) {
                            continue;
                        }
                        let g = &b.db.grasps[pair[1].grasp.expect("a slide holds a grasp") as usize];
                        let (from, to) = (&pair[0].object, &pair[1].object);
                        if from == to {
                            continue;
                        }
                        for pose in [from, to] {
                            let iso = repose_planner::math::iso_from_wire(pose);
                            let flat = repose_planner::droop::pitch_of(&iso).abs() < 1e-6;
                            let slid = world.slide_mechanics(&world.mechanics, &iso, g, flat);
                            assert!(
                                slid.is_ok(),
                                "{what}: a robust plan slides in grasp {} at {pose:?}: {slid:?}",
                                g.id
                            );
                        }
                    }
                }
                // The first take: the open hand at its grasp and backed out along
                // the approach axis, against the resting object's exact shape.
                let take = &a.steps[1];
                let grasp = &b.db.grasps[take.grasp.expect("the first take holds a grasp") as usize];
                let tcp = start * grasp.object_from_tcp();
                for f in [0.0, 0.5, 1.0] {
                    let at = tcp * Iso::translation(0.0, 0.0, -back * f);
                    let depth =
                        repose_tests::clearance::finger_penetration(&b.cell, object, &at, open, &start);
                    assert!(
                        depth <= 1e-4,
                        "{what}: backing out {f}, an open finger {:.1} mm inside",
                        1e3 * depth
                    );
                }
            }
        }
    }
    planned
}

#[test]
fn deferred_stick_checks_answer_as_eager_ones() {
    let planned = deferred_checks_answer_as_eager_ones("stick", 11, 8, false);
    assert!(planned >= 20, "only {planned} of the stick's searches planned");
}

#[test]
fn deferred_duckboard_checks_answer_as_eager_ones() {
    let planned = deferred_checks_answer_as_eager_ones("duckboard", 12, 30, true);
    // The UR3 plans none of these 30 robustly since a lift or place at a terminal
    // takes the grasp's lifted hold (it used to skip it: 7 then, none of which
    // held at the motion level); the nominal searches plan some.
    assert!(planned >= 6, "only {planned} of the duck-board's searches planned");
}

/// A query judges its own slides into and out of the graph (from its start, into
/// its goal) with its own world's mechanics: over a harsher box than the graph
/// was built with (the table's friction up to `HARSH` × nominal), every robust
/// plan's slide at a terminal holds at that box's weakest corner. (The graph's
/// own edges keep the box they were built with, so only the terminals' are held
/// to it here.) Without the query's own gate, task 13's plan slides out of its
/// start at 1.75× the grip's capacity.
#[test]
fn a_querys_own_slides_hold_over_its_box() {
    const HARSH: f64 = 5.0;
    let b = repose_tests::built("stick");
    let mut world = b.world();
    world.mechanics.uncertainty.table_friction[1] = HARSH;
    let options = QueryOptions { mode: Some(Mode::Combined), lift: true, strict_roll: false };
    let (mut planned, mut checked) = (0, 0);
    for (k, (start, goal)) in tasks(b, "stick", 21, 24).into_iter().enumerate() {
        let query = Query::with_options(&b.graph, &world, &start, &goal, options);
        let Ok(plan) = query.search(Mode::Combined, &HashSet::new()) else { continue };
        planned += 1;
        for pair in plan.steps.windows(2) {
            if pair[1].primitive != Some(repose_planner::graph::Primitive::Slide)
                || pair[0].object == pair[1].object
            {
                continue;
            }
            let g = &b.db.grasps[pair[1].grasp.expect("a slide holds a grasp") as usize];
            for end in pair.iter().filter(|s| s.node.is_none()) {
                let iso = repose_planner::math::iso_from_wire(&end.object);
                let flat = repose_planner::droop::pitch_of(&iso).abs() < 1e-6;
                let slid = world.slide_mechanics(&world.mechanics, &iso, g, flat);
                assert!(slid.is_ok(), "task {k}: the slide at a terminal in grasp {}: {slid:?}", g.id);
                checked += 1;
            }
        }
    }
    eprintln!("{planned} planned, {checked} terminal slides checked");
    assert!(planned >= 12 && checked >= 3, "{planned} planned, {checked} terminal slides checked");
}
