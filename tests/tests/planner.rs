//! The façade, `repose_planner::Planner`, as a front-end uses it: typed errors for
//! bad queries, each with the figure the test put in (a goal raised 50 mm is
//! "50.0 mm from the table top"; a goal tilted 80° is 80° out of range), and a
//! scenario planned end to end whose plan and motion start and end at the
//! query's poses (the stick's end poses compared up to its invisible roll, by
//! the axis and centre the test computes), whose replay export has a frame per
//! waypoint, and whose outcome keeps the object state it was planned on when the
//! object is prepared anew.

use repose_planner::math::{Iso, Vec3};
use repose_planner::planner::{End, PlanError};
use repose_planner::scenario::Scenario;
use repose_planner::{Cell, PlanQuery, Planner};

/// The stick's long axis and centre: what a roll about the axis leaves unchanged.
fn axis_and_centre(p: &Iso) -> (Vec3, Vec3) {
    (p.rotation * Vec3::x(), p.translation.vector)
}

/// The stick from the tests' store (built there by the first binary to need it).
fn planner() -> Planner {
    let planner = Planner::new(Cell::builtin()).unwrap();
    planner.prepare_with("stick", &repose_tests::BuiltStore::of(&planner.cell)).unwrap();
    planner
}

#[test]
fn the_facade_types_its_errors_and_plans_end_to_end() {
    let planner = planner();
    let scenario = Scenario::builtin("stick-one-transition").unwrap();
    let good = planner.scenario_query(&scenario).unwrap();

    // Bad queries, each typed, with the test's own figures.
    let mut q = good.clone();
    q.goal = Iso::translation(0.0, 0.0, 0.05) * q.goal;
    match planner.plan(&q) {
        Err(PlanError::NotOnTable { end: End::Goal, why }) => {
            assert!(why.contains("50.0 mm from the table top"), "{why}")
        }
        other => panic!("a raised goal: {:?}", other.err()),
    }
    let mut q = good.clone();
    q.start.translation.vector.x = f64::NAN;
    assert!(matches!(planner.plan(&q), Err(PlanError::InvalidPose { end: End::Start, .. })), "a NaN start");
    // Tilted 80° about the horizontal across the axis, its low end kept on the table.
    let mut q = good.clone();
    let flat = q.start;
    let across = (flat.rotation * Vec3::x()).cross(&Vec3::z()).normalize();
    let tilt = repose_planner::math::Rot::from_axis_angle(
        &nalgebra::Unit::new_normalize(across),
        -80f64.to_radians(),
    );
    q.goal = Iso::from_parts(flat.translation, tilt * flat.rotation);
    let object = planner.cell.object("stick").unwrap();
    let low = repose_tests::statics::table_contact(&object.shape, &q.goal, &q.goal.translation.vector.into());
    q.goal = Iso::translation(0.0, 0.0, planner.cell.spec.table.top_z - low.z) * q.goal;
    match planner.plan(&q) {
        Err(PlanError::GoalOutOfRange { pitch_deg, max_deg }) => {
            assert!((pitch_deg - 80.0).abs() < 1e-6 && max_deg < 80.0, "{pitch_deg} {max_deg}")
        }
        other => panic!("an 80° goal: {:?}", other.err()),
    }
    let q = PlanQuery { object: "duckboard".into(), ..good.clone() };
    assert!(matches!(planner.plan(&q), Err(PlanError::NotReady(o)) if o == "duckboard"));
    let q = PlanQuery { object: "teapot".into(), ..good.clone() };
    match planner.plan(&q) {
        Err(PlanError::UnknownObject { object, known }) => {
            assert_eq!(object, "teapot");
            assert!(known.contains(&"stick".to_string()) && known.contains(&"duckboard".to_string()));
        }
        other => panic!("an unknown object: {:?}", other.err()),
    }

    // The scenario end to end; its stages' times add up within the test's own clock.
    let t = std::time::Instant::now();
    let outcome = planner.plan(&good).unwrap();
    let elapsed_ms = t.elapsed().as_secs_f64() * 1e3;
    let tm = outcome.timings;
    assert!(tm.connect_ms > 0.0 && tm.search_ms > 0.0 && tm.motion_ms > 0.0, "{tm:?}");
    assert!(tm.connect_ms + tm.search_ms + tm.motion_ms <= elapsed_ms, "{tm:?} in {elapsed_ms:.1} ms");
    let steps = &outcome.plan.steps;
    let trajectory = outcome.trajectory.as_ref().expect("the motion was asked for");
    let near = |a: &Iso, b: &Iso, what: &str| {
        let ((ua, ca), (ub, cb)) = (axis_and_centre(a), axis_and_centre(b));
        assert!((ca - cb).norm() < 1e-6 && (ua - ub).norm() < 1e-6, "{what}: {a:?} vs {b:?}");
    };
    let wire = repose_planner::math::iso_from_wire;
    near(&wire(&steps[0].object), &good.start, "the plan's first pose");
    near(&wire(&steps.last().unwrap().object), &good.goal, "the plan's last pose");
    near(&trajectory.points[0].object, &good.start, "the motion's first pose");
    near(&trajectory.points.last().unwrap().object, &good.goal, "the motion's last pose");
    assert_eq!(outcome.plan.droop_runs(), scenario.expect.droop_runs);
    let replay = planner.replay(&outcome).unwrap();
    assert_eq!(replay.frames.len(), trajectory.points.len());

    // Prepared anew, annotated and built from nothing (the build the stored graph
    // came from): the outcome keeps the state it was planned on.
    let before = outcome.prepared.clone();
    planner.prepare("stick").unwrap();
    let now = planner.prepared("stick").unwrap();
    assert!(!std::sync::Arc::ptr_eq(&before, &now));
    assert_eq!(before.graph.digest, now.graph.digest, "the same inputs, the same digest");
}
