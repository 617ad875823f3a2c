//! The regrasp + drooping graph on a coarse grid: every node is a real, reachable,
//! collision-free configuration; every droop edge satisfies the mechanics and Eq. 2
//! exactly; every lifted transfer is with a grasp that holds; slides keep the grasp
//! and the pose family; the encoding round-trips; searches return connected plans.

use std::collections::HashSet;
use std::sync::OnceLock;

use repose_planner::graph::build::World;
use repose_planner::graph::{
    Graph, GraphSettings, Mode, Node, PoseKind, Primitive, Query, QueryOptions, SearchError, build,
};
use repose_planner::grasp::AnnotationSettings;
use repose_planner::grasp::db::GraspDb;
use repose_planner::math::{Pt3, Vec3};
use repose_planner::mechanics::droop_height_change;
use repose_planner::{Cell, CollisionModel, CollisionSettings, RobotModel, Scratch};

struct Fixture {
    cell: Cell,
    robot: RobotModel,
    collision: CollisionModel,
    db: GraspDb,
    graph: Graph,
}

/// A coarse stick graph (fewer points, yaws and grasps than the default) so the
/// suite stays quick; the properties do not depend on resolution.
fn fixture() -> &'static Fixture {
    static F: OnceLock<Fixture> = OnceLock::new();
    F.get_or_init(|| {
        let cell = Cell::builtin();
        let robot = RobotModel::from_cell(&cell).unwrap();
        let collision = CollisionModel::new(&cell, &robot, CollisionSettings::default()).unwrap();
        let db = GraspDb::build(
            &cell,
            &robot,
            &collision,
            "stick",
            &AnnotationSettings { contact_samples: 150, ..Default::default() },
        )
        .unwrap();
        let settings =
            GraphSettings { grid_spacing: 0.12, yaw_steps: 4, roll_step_deg: 90.0, ..Default::default() };
        let graph = build(&cell, &robot, &collision, &db, &settings).unwrap();
        Fixture { cell, robot, collision, db, graph }
    })
}

#[test]
fn nodes_are_reachable_collision_free_configurations() {
    let f = fixture();
    let stick = repose_planner::ObjectGeometry::from_section(f.cell.object("stick").unwrap()).unwrap();
    let mut scratch = Scratch::default();
    let mut held = 0;
    for node in f.graph.nodes.iter().step_by(7) {
        let Node::Held { pose, grasp, joints } = *node else { continue };
        let joints = joints.get();
        let object = f.graph.poses[pose as usize].iso();
        let g = &f.db.grasps[grasp as usize];
        let tcp = object * g.object_from_tcp();
        let fk = f.robot.tcp(&joints);
        // The graph keeps joints in f32 (steps of at most 0.5 µrad): within 2 µm
        // and 3 µrad of the grasp's TCP.
        assert!((fk.translation.vector - tcp.translation.vector).norm() < 2e-6);
        assert!(fk.rotation.angle_to(&tcp.rotation) < 3e-6);
        assert!(f.robot.limits.contains(&joints));
        let h = repose_planner::Held { object: &stick, tcp_from_object: tcp.inverse() * object };
        let report = f.collision.check(&f.robot, &joints, g.width, Some(&h), &mut scratch);
        assert!(report.is_free(), "node at pose {pose} grasp {grasp}: {report:?}");
        // The object touches the table (within the contact tolerance).
        let gap = report.object_table.expect("over the table").gap;
        assert!(gap.abs() <= 1e-3, "object {gap:.4} m off the table");
        held += 1;
    }
    assert!(held > 1000, "{held} nodes checked");
}

#[test]
fn droop_edges_satisfy_the_mechanics_and_eq2() {
    let f = fixture();
    let object = f.cell.object("stick").unwrap();
    let fig = repose_tests::statics::Figures::of(&f.cell, "stick");
    let com = Pt3::from(object.com);
    let step = f.graph.settings.pitch_step_deg.to_radians();
    let max_tilt = f.graph.settings.mechanics.max_jaw_tilt_deg.to_radians();
    let (mut droops, mut nominal_only) = (0, 0);
    for (n, node) in f.graph.nodes.iter().enumerate() {
        let Node::Held { pose, grasp, .. } = *node else { continue };
        for e in f.graph.out_edges(n as u32) {
            if e.primitive() != Primitive::Droop {
                continue;
            }
            let Node::Held { pose: p2, grasp: g2, .. } = f.graph.nodes[e.to as usize] else {
                panic!("droop to a hub")
            };
            let (a, b) = (&f.graph.poses[pose as usize], &f.graph.poses[p2 as usize]);
            let (PoseKind::Bouquet { pitch: i, .. }, PoseKind::Bouquet { pitch: j, .. }) = (a.kind, b.kind)
            else {
                panic!("droop off a bouquet")
            };
            assert_eq!(i.abs_diff(j), 1);
            assert_eq!((a.point, a.yaw), (b.point, b.yaw));
            let (ga, gb) = (&f.db.grasps[grasp as usize], &f.db.grasps[g2 as usize]);
            assert_eq!(ga.family, gb.family, "a droop stays in one rotation family");
            let (ta, tb) = (a.iso() * ga.object_from_tcp(), b.iso() * gb.object_from_tcp());
            assert!(ta.rotation.angle_to(&tb.rotation) < 0.5f64.to_radians(), "TCP orientation kept");
            let jaw = ta.rotation * Vec3::y();
            assert!(jaw.z.abs() <= max_tilt.sin(), "jaw axis tilted {:.1}°", jaw.z.asin().to_degrees());
            // Eq. 2 / corrected Eq. 3, with θ of the line contact→grasp point, l its
            // length and Δ the bouquet's pitch step (from the settings, not from the
            // poses), predicts the grasp point's height change.
            let c = Pt3::from(a.contact);
            let (pa, pb) = (a.iso() * ga.grasp_point(), b.iso() * gb.grasp_point());
            let l = (pa - c).norm();
            assert!(((pb - c).norm() - l).abs() < 1e-9, "the grasp point keeps its distance to the contact");
            let t0 = ((pa.z - c.z) / l).asin();
            let up = pb.z > pa.z;
            let d = droop_height_change(l, t0, step, up);
            assert!((d - (pb.z - pa.z).abs()).abs() < 1e-9, "Eq. 2/3: {d} vs {}", pb.z - pa.z);
            // Independent statics at 7 angles of the turn about the contact, for
            // the edges a robust search takes: at the stiffest corner of the box
            // (most pad friction and force at the softest command, the pads'
            // pressure at the rim of their contact line, the lightest object) the
            // table still carries part of the weight going up (it droops, the far
            // end stays down); going down, no jam at the most table friction.
            if e.margin() < fig.min_margin {
                nominal_only += 1;
                continue;
            }
            let rel = b.iso().rotation * a.iso().rotation.inverse();
            let (axis, angle) = rel.axis_angle().expect("a droop turns the object");
            let light =
                repose_tests::statics::Figures { weight: fig.weight * fig.mass_box[0], ..fig.clone() };
            for k in 0..=6 {
                let turn = repose_planner::math::Iso::rotation(axis.into_inner() * angle * k as f64 / 6.0);
                let about_c = repose_planner::math::Iso::translation(c.x, c.y, c.z)
                    * turn
                    * repose_planner::math::Iso::translation(-c.x, -c.y, -c.z);
                let o = about_c * a.iso();
                let (_, cap) = fig.torsion(&(o.inverse() * ta), ga.width);
                let stiff = fig.stiffest_torque(cap, fig.force_range[0]);
                let (g, cm) = (o * ga.grasp_point(), o * com);
                let n = light.droop_table_load(&c, &g, &cm, &jaw, up, stiff);
                assert!(n > 0.0, "droop edge {n}->{}: table load {n:.3} N at the stiffest corner", e.to);
                if !up {
                    let theta = (g.z - c.z).atan2(Vec3::new(g.x - c.x, g.y - c.y, 0.0).norm());
                    let mu = fig.mu_table * fig.table_friction_box[1];
                    assert!(theta.tan() < 1.0 / mu, "down past the jamming angle");
                }
            }
            droops += 1;
        }
    }
    assert!(droops > 50 && nominal_only > 0, "{droops} robust droop edges, {nominal_only} nominal only");
}

#[test]
fn lifted_transfers_only_with_grasps_that_hold() {
    let f = fixture();
    let fig = repose_tests::statics::Figures::of(&f.cell, "stick");
    let com = Pt3::from(f.cell.object("stick").unwrap().com);
    let (mut hubs, mut refused) = (0, 0);
    let accel = f.graph.settings.mechanics.transfer_acceleration;
    let nominal = repose_tests::statics::Figures {
        pad_friction_box: [1.0; 2],
        force_box: [1.0; 2],
        mass_box: [1.0; 2],
        torsion_low: 1.0,
        ..fig.clone()
    };
    let (mut robust, mut weak) = (0, 0);
    for g in &f.db.grasps {
        let (uniform, _) = fig.torsion(&g.object_from_tcp(), g.width);
        // A hub where the nominal grip holds it (at rest); its edges robust where
        // the weakest corner holds it accelerating.
        let holds = nominal.holds_lifted(&com, &g.grasp_point(), uniform, 0.0);
        let hub = f.graph.nodes.iter().position(|n| matches!(n, Node::Lifted { grasp } if *grasp == g.id));
        assert_eq!(
            hub.is_some(),
            holds,
            "grasp {} at {:.3} m from the COM",
            g.id,
            (com - g.grasp_point()).norm()
        );
        if let Some(hub) = hub {
            let held_weakest = fig.holds_lifted(&com, &g.grasp_point(), uniform, accel);
            for e in f.graph.out_edges(hub as u32) {
                // 2 % of slack for the sampled contact line against the planner's clipping.
                if e.margin() >= fig.min_margin + 0.02 {
                    assert!(held_weakest, "grasp {}: a robust place that the weakest grip drops", g.id);
                } else if e.margin() < -0.02 {
                    assert!(
                        !held_weakest,
                        "grasp {}: margin {} but the weakest grip holds",
                        g.id,
                        e.margin()
                    );
                }
            }
            if held_weakest { robust += 1 } else { weak += 1 }
        }
        if hub.is_some() {
            hubs += 1;
        } else {
            refused += 1;
        }
    }
    // (Nominally every stick grasp holds it: 2.3 N·m of pads against its 0.9 N·m
    // at the end. Over the box, only those near the COM.)
    assert!(hubs > 0, "{hubs} grasps lift, {refused} do not");
    assert!(robust > 0 && weak > 0, "{robust} hubs hold at the weakest corner, {weak} only nominally");
}

#[test]
fn slides_keep_the_grasp_and_the_pose_family() {
    let f = fixture();
    let s = &f.graph.settings;
    let mut slides = 0;
    for (n, node) in f.graph.nodes.iter().enumerate() {
        let Node::Held { pose, grasp, .. } = *node else { continue };
        for e in f.graph.out_edges(n as u32).iter().filter(|e| e.primitive() == Primitive::Slide) {
            let Node::Held { pose: p2, grasp: g2, .. } = f.graph.nodes[e.to as usize] else { panic!() };
            assert_eq!(grasp, g2);
            let (a, b) = (&f.graph.poses[pose as usize], &f.graph.poses[p2 as usize]);
            let d = (a.iso().translation.vector - b.iso().translation.vector).norm();
            let same_family = match (a.kind, b.kind) {
                (PoseKind::Flat { placement: x }, PoseKind::Flat { placement: y }) => x == y,
                (PoseKind::Bouquet { base: x, pitch: i }, PoseKind::Bouquet { base: y, pitch: j }) => {
                    x == y && i.abs_diff(j) <= 1
                }
                // Connecting poses: a bouquet's flat member and its placement's grid poses.
                (PoseKind::Flat { placement: x }, PoseKind::Bouquet { base: y, pitch: 0 })
                | (PoseKind::Bouquet { base: y, pitch: 0 }, PoseKind::Flat { placement: x }) => {
                    x as usize == y as usize && a.yaw == b.yaw
                }
                _ => false,
            };
            assert!(same_family, "{:?} yaw {} -> {:?} yaw {}", a.kind, a.yaw, b.kind, b.yaw);
            let neighbours = (a.yaw == b.yaw && d <= 1.5 * s.grid_spacing + 1e-9) || a.point == b.point;
            assert!(neighbours);
            slides += 1;
        }
    }
    assert!(slides > 1000);
}

#[test]
fn the_graph_round_trips_and_its_digest_follows_the_inputs() {
    let f = fixture();
    let dir = std::env::temp_dir().join(format!("repose-graph-{}", std::process::id()));
    let path = dir.join("stick.graph");
    f.graph.save(&path).unwrap();
    let back = Graph::load(&path).unwrap();
    assert!(back == f.graph, "the loaded graph differs");
    std::fs::remove_dir_all(&dir).unwrap();
    let d = |s: &GraphSettings| {
        repose_planner::graph::build::graph_digest(&f.cell, &f.db.digest, "stick", s).unwrap()
    };
    assert_eq!(d(&f.graph.settings), f.graph.digest);
    assert_ne!(d(&GraphSettings { yaw_steps: 6, ..f.graph.settings }), f.graph.digest);
}

#[test]
fn searches_return_connected_plans_and_reroute_around_blocked_edges() {
    let f = fixture();
    let world =
        World::new(&f.cell, &f.robot, &f.collision, "stick", &f.db.grasps, f.graph.settings.home).unwrap();
    // From a flat connecting pose to a pose tilted 45° at another grid point: both
    // graph poses with nodes, so the test does not depend on sampling luck.
    let with_nodes = |pitch: u16| {
        f.graph.poses.iter().enumerate().filter(move |(i, p)| {
            matches!(p.kind, PoseKind::Bouquet { pitch: q, .. } if q == pitch)
                && f.graph.pose_offsets[*i + 1] > f.graph.pose_offsets[*i]
        })
    };
    let (_, s0) = with_nodes(0).next().expect("a flat bouquet pose with nodes");
    let (_, g0) = with_nodes(3).find(|(_, p)| p.point != s0.point).expect("a tilted pose with nodes");
    let (start, goal) = (s0.iso(), g0.iso());
    let query = Query::new(&f.graph, &world, &start, &goal);
    let plan = query.search(Mode::Combined, &HashSet::new()).expect("solvable");
    let last = plan.steps.last().unwrap();
    let got = repose_planner::math::iso_from_wire(&last.object);
    // At the goal, or in a pose filling its space (the stick's roll and end flip).
    let section = f.cell.object(&f.graph.object).unwrap();
    assert!(repose_tests::occupancy::apart(section, &got, &goal) < 1e-9);
    // Consecutive graph nodes are joined by an edge of the stated primitive.
    for w in plan.steps.windows(2) {
        if let (Some(a), Some(b)) = (w[0].node, w[1].node) {
            assert!(f.graph.out_edges(a).iter().any(|e| e.to == b && Some(e.primitive()) == w[1].primitive));
        }
    }
    // Block every graph edge of the plan: the re-search avoids them (or fails).
    let blocked: HashSet<(u32, u32)> =
        plan.steps.windows(2).filter_map(|w| Some((w[0].node?, w[1].node?))).collect();
    if let Ok(again) = query.search(Mode::Combined, &blocked) {
        for w in again.steps.windows(2) {
            if let (Some(a), Some(b)) = (w[0].node, w[1].node) {
                assert!(!blocked.contains(&(a, b)));
            }
        }
        assert!(again.cost >= plan.cost - 1e-9);
    }
    // Regrasp-only cannot end tilted; droop-only never releases.
    assert!(query.search(Mode::RegraspOnly, &HashSet::new()).is_err());
    if let Ok(d) = query.search(Mode::DroopOnly, &HashSet::new()) {
        assert!(d.steps.iter().all(|s| !matches!(s.primitive, Some(Primitive::Release | Primitive::Lift))));
    }
}

#[test]
fn any_roll_of_the_axisymmetric_stick_is_served() {
    let f = fixture();
    let world =
        World::new(&f.cell, &f.robot, &f.collision, "stick", &f.db.grasps, f.graph.settings.home).unwrap();
    // One flat placement serves every roll of a cylinder with its COM on the axis.
    assert_eq!(f.graph.placements.len(), 1);
    // Any tilted graph pose with nodes as the goal, and a flat one as the start.
    let with_nodes = |flat: bool| {
        f.graph
            .poses
            .iter()
            .enumerate()
            .find(|(i, p)| p.is_flat() == flat && f.graph.pose_offsets[*i + 1] > f.graph.pose_offsets[*i])
            .unwrap()
            .1
    };
    let (start, goal) = (with_nodes(true).iso(), with_nodes(false).iso());
    let exact = Query::new(&f.graph, &world, &start, &goal).search(Mode::Combined, &HashSet::new()).unwrap();
    let roll = |p: &repose_planner::math::Iso, deg: f64| {
        p * repose_planner::math::Iso::rotation(Vec3::x() * deg.to_radians())
    };
    let stick = repose_planner::ObjectGeometry::from_section(f.cell.object("stick").unwrap()).unwrap();
    for (rs, rg) in [(17.0, 131.0), (-64.0, 7.5), (180.0, -90.0)] {
        let (s, g) = (roll(&start, rs), roll(&goal, rg));
        // The same physical state: same position, axis and lowest point.
        assert!(
            (stick.geometry.placed(&s).lowest_point().z - stick.geometry.placed(&start).lowest_point().z)
                .abs()
                < 1e-9
        );
        let plan = Query::new(&f.graph, &world, &s, &g).search(Mode::Combined, &HashSet::new()).unwrap();
        assert!(
            (plan.cost - exact.cost).abs() < 1e-6,
            "rolled {rs}°/{rg}°: cost {} vs {}",
            plan.cost,
            exact.cost
        );
        for (step, want) in [(plan.steps.first().unwrap(), s), (plan.steps.last().unwrap(), g)] {
            let got = repose_planner::math::iso_from_wire(&step.object);
            assert!((got.translation.vector - want.translation.vector).norm() < 1e-9);
            assert!((got.rotation * Vec3::x() - want.rotation * Vec3::x()).norm() < 1e-9, "the axis is kept");
        }
        // Kept strictly, a roll the graph was not built at is not served.
        let strict = QueryOptions { strict_roll: true, ..Default::default() };
        assert!(
            Query::with_options(&f.graph, &world, &s, &g, strict)
                .search(Mode::Combined, &HashSet::new())
                .is_err()
        );
    }
}

#[test]
fn informed_search_finds_dijkstras_costs_and_honours_no_lift() {
    use repose_planner::graph::index::RELEASED;
    let f = fixture();
    let world =
        World::new(&f.cell, &f.robot, &f.collision, "stick", &f.db.grasps, f.graph.settings.home).unwrap();
    // The heuristic's rate bounds every edge that moves the object frame.
    let index = f.graph.search_index();
    let mut tight = f64::INFINITY;
    for n in 0..f.graph.nodes.len() as u32 {
        let a = index.position(n).unwrap_or([f64::NAN; 3]);
        for e in f.graph.out_edges(n) {
            let b = index.position(e.to).unwrap_or([f64::NAN; 3]);
            let d = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt();
            // (Positions are stored as f32; the bound subtracts their slack.)
            let slack = 2.0 * repose_planner::graph::index::POSITION_SLACK;
            if d > 1e-6 {
                assert!(e.cost() as f64 >= index.rate * (d - slack), "{e:?} moves {d} m");
                tight = tight.min(e.cost() as f64 / d);
            }
            // The pitch bound: an edge changes the bouquet pitch by one step at most
            // (lifts aside), and such a step costs at least a droop or a pivot.
            let (pa, pb) = (index.pitch(n), index.pitch(e.to));
            if pa != u16::MAX && pb != u16::MAX {
                let k = pa.abs_diff(pb) as f64;
                assert!(k <= 1.0, "{e:?} changes the pitch by {k} steps");
                let c = &f.graph.settings.costs;
                assert!(e.cost() as f64 >= k * c.droop.min(c.pivot) * (1.0 - 1e-6), "{e:?}");
            }
            // The class bound: an edge between two nodes that hold the object
            // keeps the grasp class; only releasing (into a resting node) and
            // taking (out of one) cross, and they cost what the bound says.
            match (index.class(n), index.class(e.to)) {
                (RELEASED, RELEASED) => panic!("{e:?} joins two resting nodes"),
                (RELEASED, _) => {
                    assert_eq!(e.primitive(), Primitive::Regrasp);
                    assert!(e.cost() as f64 >= index.take);
                }
                (_, RELEASED) => {
                    assert_eq!(e.primitive(), Primitive::Release);
                    assert!(e.cost() as f64 + index.take >= index.class_change);
                }
                (a, b) => assert_eq!(a, b, "{e:?} changes the grasp class"),
            }
        }
    }
    assert!(index.rate > 1.0 && index.rate <= tight);
    // Releasing and taking again is all a class change costs (12 by default).
    let c = &f.graph.settings.costs;
    assert!((index.class_change - c.regrasp).abs() < 1e-4, "{}", index.class_change);
    let classes: HashSet<u32> =
        (0..f.graph.nodes.len() as u32).map(|n| index.class(n)).filter(|&c| c != RELEASED).collect();
    assert!(classes.len() > 1, "one grasp class: the bound would say nothing");
    // The mode bits the search reads: a droop-only search visits held nodes on
    // bouquet poses only; a regrasp-only one no tilted pose; a combined one all.
    for (n, node) in f.graph.nodes.iter().enumerate() {
        let kind = match node {
            Node::Held { pose, .. } => Some(f.graph.poses[*pose as usize].kind),
            _ => None,
        };
        let bouquet = matches!(kind, Some(PoseKind::Bouquet { .. }));
        let tilted = matches!(kind, Some(PoseKind::Bouquet { pitch, .. }) if pitch > 0);
        assert_eq!(index.allowed(Mode::DroopOnly, n as u32), bouquet, "{node:?}");
        assert_eq!(index.allowed(Mode::RegraspOnly, n as u32), !tilted, "{node:?}");
        assert!(index.allowed(Mode::Combined, n as u32));
    }
    // Pairs of graph poses (flat → flat and flat → tilted): A* with component
    // rejection gives exactly Dijkstra's cost or both fail, in every mode.
    let poses: Vec<_> = f
        .graph
        .poses
        .iter()
        .enumerate()
        .filter(|(i, _)| f.graph.pose_offsets[*i + 1] > f.graph.pose_offsets[*i])
        .map(|(_, p)| p)
        .collect();
    let flats: Vec<_> = poses.iter().filter(|p| p.is_flat()).step_by(7).take(6).collect();
    let goals: Vec<_> = poses.iter().step_by(97).take(8).collect();
    let mut solved = 0;
    // Terminal grasps connected: narrowed per mode, and all useful ones.
    let mut narrowed = (0, 0);
    for s in &flats {
        for g in &goals {
            let (start, goal) = (s.iso(), g.iso());
            for lift in [true, false] {
                let q = Query::new(&f.graph, &world, &start, &goal);
                let q = if lift { q } else { q.without_lifts() };
                let reference = Query::new(&f.graph, &world, &start, &goal).uninformed();
                let reference = if lift { reference } else { reference.without_lifts() };
                let count = |q: &Query| q.terminal_grasps().0.len() + q.terminal_grasps().1.len();
                for mode in [Mode::RegraspOnly, Mode::DroopOnly, Mode::Combined] {
                    // Connected for one mode, grasps narrowed to those whose ways
                    // into the graph can meet: the same answer.
                    let scoped = Query::for_mode(&f.graph, &world, &start, &goal, mode, lift);
                    let (a, b) = (q.search(mode, &HashSet::new()), reference.search(mode, &HashSet::new()));
                    let c = scoped.search(mode, &HashSet::new());
                    assert_eq!(a.is_ok(), b.is_ok(), "{mode:?} lift {lift}: {a:?} vs {b:?}");
                    assert_eq!(c.as_ref().err(), b.as_ref().err(), "{mode:?} lift {lift}: for_mode");
                    if let (Ok(c), Ok(b)) = (&c, &b) {
                        assert!(
                            (c.cost - b.cost).abs() < 1e-6,
                            "{mode:?} for_mode: {} vs {}",
                            c.cost,
                            b.cost
                        );
                    }
                    narrowed.0 += count(&scoped);
                    narrowed.1 += count(&reference);
                    if let (Ok(a), Ok(b)) = (a, b) {
                        solved += 1;
                        assert!((a.cost - b.cost).abs() < 1e-6, "{mode:?}: {} vs {}", a.cost, b.cost);
                        if !lift {
                            assert!(
                                a.steps.iter().all(|s| !matches!(
                                    s.primitive,
                                    Some(Primitive::Lift | Primitive::Place)
                                ))
                            );
                        }
                    }
                }
            }
        }
    }
    assert!(solved >= 20, "only {solved} solved");
    assert!(2 * narrowed.0 < narrowed.1, "narrowing kept {} of {} terminal grasps", narrowed.0, narrowed.1);
    // Out of reach (3 m along the table) is unreachable, never merely no path.
    let (start, goal) = (flats[0].iso(), flats[1].iso());
    let far = |p: &repose_planner::math::Iso| repose_planner::math::Iso::translation(3.0, 0.0, 0.0) * p;
    for mode in [Mode::RegraspOnly, Mode::DroopOnly, Mode::Combined] {
        let q = Query::for_mode(&f.graph, &world, &far(&start), &goal, mode, false);
        assert_eq!(q.search(mode, &HashSet::new()).err(), Some(SearchError::StartUnreachable));
        let q = Query::for_mode(&f.graph, &world, &start, &far(&goal), mode, false);
        assert_eq!(q.search(mode, &HashSet::new()).err(), Some(SearchError::GoalUnreachable));
        // The explanation counts the grasps: all of them beyond the arm's reach.
        let why = q.explain(&world, mode, &SearchError::GoalUnreachable);
        let n = f.db.grasps.len();
        assert_eq!(why, format!("goal: 0 of {n} grasps reachable ({n} beyond the arm's reach)"));
    }
    // A tilted goal in regrasp-only says why it cannot be reached.
    let tilted = f.graph.poses.iter().find(|p| !p.is_flat()).unwrap().iso();
    let q = Query::for_mode(&f.graph, &world, &start, &tilted, Mode::RegraspOnly, false);
    let err = q.search(Mode::RegraspOnly, &HashSet::new()).unwrap_err();
    let why = q.explain(&world, Mode::RegraspOnly, &err);
    assert!(
        why.contains("regrasp-only cannot end tilted") && why.contains("lifted transfers are off"),
        "{why}"
    );
}

#[test]
fn goals_off_the_pitch_grid_are_reached_exactly_and_optimally() {
    let f = fixture();
    let world =
        World::new(&f.cell, &f.robot, &f.collision, "stick", &f.db.grasps, f.graph.settings.home).unwrap();
    let stick = repose_planner::ObjectGeometry::from_section(f.cell.object("stick").unwrap()).unwrap();
    let start = f
        .graph
        .poses
        .iter()
        .enumerate()
        .find(|(i, p)| p.is_flat() && f.graph.pose_offsets[*i + 1] > f.graph.pose_offsets[*i])
        .unwrap()
        .1
        .iso();
    let mut solved = 0;
    for (i, p) in f.graph.poses.iter().enumerate().filter(|(_, p)| !p.is_flat()).step_by(7).take(40) {
        if f.graph.pose_offsets[i + 1] == f.graph.pose_offsets[i] {
            continue;
        }
        // Pitched 7° more about its own table contact: off the 15° grid.
        let contact = stick.geometry.placed(&p.iso()).lowest_point();
        let pitch = repose_planner::droop::pitch_of(&p.iso()) + 7f64.to_radians();
        let goal = repose_planner::droop::pitched(&p.iso(), &contact, pitch).unwrap();
        let low = stick.geometry.placed(&goal).lowest_point().z;
        assert!(low.abs() < 1e-9, "still on the table: {low}");
        for mode in [Mode::DroopOnly, Mode::Combined] {
            let informed =
                Query::for_mode(&f.graph, &world, &start, &goal, mode, false).search(mode, &HashSet::new());
            let dijkstra = Query::for_mode(&f.graph, &world, &start, &goal, mode, false)
                .uninformed()
                .search(mode, &HashSet::new());
            assert_eq!(informed.as_ref().err(), dijkstra.as_ref().err(), "{mode:?}");
            if let (Ok(a), Ok(b)) = (&informed, &dijkstra) {
                assert!((a.cost - b.cost).abs() < 1e-6, "{mode:?}: A* {} vs Dijkstra {}", a.cost, b.cost);
                let end = repose_planner::math::iso_from_wire(&a.steps.last().unwrap().object);
                // At the goal's pitch, filling its space (the stick's roll is free).
                let section = f.cell.object("stick").unwrap();
                assert!(repose_tests::occupancy::apart(section, &end, &goal) < 1e-9, "at the goal");
                solved += 1;
            }
        }
    }
    assert!(solved >= 10, "{solved} off-grid goals solved");
}

/// The search's regrasp bound against the graph itself: for goals made of the
/// grasp classes held at a few poses, the fewest releases on any path from each
/// node to a node of a goal class, by a 0–1 breadth-first search over the
/// graph's own (reversed) edges, is never below the class-level count the
/// bound uses, and equals it wherever the class abstraction loses nothing (on
/// the coarse stick graph and the default duck-board's, whose tasks need
/// several regrasps).
#[test]
fn regrasp_counts_bound_the_releases_of_every_path() {
    let (exact, compared, several) = regrasp_counts_against_paths(&fixture().graph);
    assert!(exact * 10 >= compared * 9, "stick: the bound is exact at {exact} of {compared} nodes");
    assert!(several > 0, "stick: some node is two regrasps or more from a goal");
    let (exact, compared, several) = regrasp_counts_against_paths(&repose_tests::built("duckboard").graph);
    eprintln!("duck-board: exact at {exact} of {compared} nodes, {several} two or more regrasps away");
    assert!(exact * 10 >= compared * 9, "duck-board: the bound is exact at {exact} of {compared} nodes");
    assert!(several * 50 >= compared, "duck-board: {several} of {compared} nodes two regrasps away or more");
}

/// Checks every node of `graph` (panics on a bound above a path's releases):
/// the nodes where bound and path agree, those compared, those two or more
/// releases from the goal.
fn regrasp_counts_against_paths(graph: &Graph) -> (usize, usize, usize) {
    use repose_planner::graph::index::RELEASED;
    use repose_planner::graph::regrasps::NEVER;
    use std::collections::VecDeque;
    let index = graph.search_index();
    let n = graph.nodes.len();
    let mut reverse: Vec<Vec<(u32, bool)>> = vec![Vec::new(); n];
    for v in 0..n as u32 {
        for e in graph.out_edges(v) {
            reverse[e.to as usize].push((v, e.primitive() == Primitive::Release));
        }
    }
    let (mut exact, mut compared, mut several) = (0, 0, 0);
    for pose in (0..graph.poses.len()).step_by(graph.poses.len() / 5 + 1) {
        let held = graph.pose_offsets[pose]..graph.pose_offsets[pose + 1];
        let mut goal: Vec<u32> = held.map(|v| index.class(v)).filter(|&c| c != RELEASED).collect();
        goal.sort_unstable();
        goal.dedup();
        if goal.is_empty() {
            continue;
        }
        let bound = index.regrasps.distances(&goal);
        let mut releases = vec![u32::MAX; n];
        let mut queue = VecDeque::new();
        for v in 0..n as u32 {
            if goal.binary_search(&index.class(v)).is_ok() {
                releases[v as usize] = 0;
                queue.push_back(v);
            }
        }
        while let Some(v) = queue.pop_front() {
            let d = releases[v as usize];
            for &(from, release) in &reverse[v as usize] {
                let nd = d + release as u32;
                if nd < releases[from as usize] {
                    releases[from as usize] = nd;
                    if release { queue.push_back(from) } else { queue.push_front(from) }
                }
            }
        }
        for v in 0..n as u32 {
            let k = match index.class(v) {
                RELEASED => bound.of_released(v),
                c => bound.of_class(c),
            };
            let path = releases[v as usize];
            if path == u32::MAX {
                continue;
            }
            assert!(k != NEVER && k as u32 <= path, "node {v}: bound {k} regrasps, a path with {path}");
            compared += 1;
            exact += (k as u32 == path) as usize;
            several += (path >= 2) as usize;
        }
    }
    (exact, compared, several)
}
