//! An object's symmetries as a query meets them (`graph::symmetry`): a half turn
//! that maps the object onto itself leaves its physical state unchanged, so the
//! goal may be met in any of its images. Held to the space the object fills
//! (`repose_tests::occupancy`, its corners or axis ends and its centre of mass,
//! sharing no code with the planner's symmetry), and the plan that ends in an image
//! to the physics replay.

use repose_planner::cell::{ObjectSection, ShapeSpec};
use repose_planner::graph::poses::placement_pose;
use repose_planner::math::{Iso, Vec3};
use repose_planner::planner::PlanError;
use repose_planner::{PlanQuery, Planner};
use repose_tests::occupancy::apart;

fn half_turn(axis: usize) -> Iso {
    let mut v = Vec3::zeros();
    v[axis] = std::f64::consts::PI;
    Iso::rotation(v)
}

/// The axes a half turn about which leaves `object` filling the same space.
fn keeping_axes(object: &ObjectSection) -> Vec<usize> {
    (0..3).filter(|&a| apart(object, &Iso::identity(), &half_turn(a)) < 1e-12).collect()
}

#[test]
fn half_turns_are_the_ones_that_keep_the_object() {
    let cell = repose_tests::default_cell();
    let board = cell.object("duckboard").unwrap().clone();
    let stick = cell.object("stick").unwrap().clone();
    assert_eq!(board.half_turn_axes(), vec![0, 1, 2]);
    assert_eq!(board.half_turn_axes(), keeping_axes(&board));
    // A board heavier at one end keeps the turn about its long axis only; one
    // heavier at one face, the turn about the axis through that face.
    for (com, axes) in [([0.1, 0.0, 0.0], vec![0]), ([0.0, 0.0, 0.005], vec![2]), ([0.1, 0.02, 0.0], vec![])]
    {
        let o = ObjectSection { com, ..board.clone() };
        assert_eq!(o.half_turn_axes(), axes, "COM {com:?}");
        assert_eq!(o.half_turn_axes(), keeping_axes(&o), "COM {com:?}");
    }
    // A cylinder's turn about its own axis is its roll (`axisymmetric`), not a half
    // turn; the two across it keep it when the COM is at its middle.
    assert_eq!(stick.half_turn_axes(), vec![1, 2]);
    assert_eq!(keeping_axes(&stick), vec![0, 1, 2]);
    assert!(stick.axisymmetric());
    let heavy_end = ObjectSection { com: [0.05, 0.0, 0.0], ..stick.clone() };
    assert_eq!(heavy_end.half_turn_axes(), Vec::<usize>::new());
    assert_eq!(keeping_axes(&heavy_end), vec![0]);
    let ball = ObjectSection { shape: ShapeSpec::Sphere { radius: 0.05 }, ..stick };
    assert!(ball.half_turn_axes().is_empty(), "a sphere's symmetries are not examined");
}

/// The UR3's duck-board standing on one long edge (placement 1) to standing on the
/// other (placement 3) 20 cm to the side: no primitive turns a board over (a lift
/// would, but no grasp holds it lifted over the box), yet the goal's image under the
/// half turn about the board's long axis is placement 1 itself, a slide away.
#[test]
fn a_board_on_one_long_edge_is_the_board_on_the_other() {
    let cell = repose_tests::default_cell();
    let planner = Planner::new(cell.clone()).unwrap();
    let (prepared, _) = planner.prepare_with("duckboard", &repose_tests::BuiltStore::of(&cell)).unwrap();
    let placements = &prepared.graph.placements;
    let board = cell.object("duckboard").unwrap();
    let start = placement_pose(&cell, &placements[1], 0.629, -0.022, 35f64.to_radians());
    let goal = placement_pose(&cell, &placements[3], 0.619, -0.224, 187f64.to_radians());
    // Not one state already: the two poses fill different space.
    assert!(apart(board, &start, &goal) > 0.1);
    let query = PlanQuery { lift: false, max_researches: 30, ..PlanQuery::new("duckboard", start, goal) };

    // Kept exactly as given, the goal is out of every chain's reach.
    let strict = planner.plan(&PlanQuery { strict_roll: true, ..query.clone() });
    match strict {
        Err(PlanError::NoPath { .. }) => {}
        Err(e) => panic!("strict: {e}"),
        Ok(o) => panic!("strict: planned {:?}", o.plan.primitives()),
    }

    let outcome = planner.plan(&query).unwrap_or_else(|e| panic!("{e}"));
    assert!(outcome.robustness.robust && outcome.robustness.motion, "{:?}", outcome.robustness);
    let end = repose_planner::math::iso_from_wire(&outcome.plan.steps.last().unwrap().object);
    // It ends in the goal's space, turned half round from the pose asked for.
    assert!(apart(board, &end, &goal) < 1e-7, "{:.3} mm apart", 1e3 * apart(board, &end, &goal));
    let turned = end.rotation.angle_to(&goal.rotation).to_degrees();
    assert!((turned - 180.0).abs() < 1e-6, "turned {turned:.3}° from the goal asked for");
    // And the physics replay, which knows nothing of symmetry, ends where the plan does.
    let replay = planner.replay(&outcome).unwrap();
    let json = serde_json::to_string(&replay).unwrap();
    let report = repose_verify::Report::make(
        &repose_verify::Replay::parse(&json).unwrap(),
        &repose_verify::Model::default(),
        false,
    )
    .unwrap();
    assert!(report.nominal.passed(), "{}", report.verdict());
}
