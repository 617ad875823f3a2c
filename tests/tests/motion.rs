//! The motion level on the paper's scenarios (and the extra duck-board one): every
//! point's TCP is the FK of
//! its joints; steps within 1 cm / 2°; joints within limits, continuous and
//! within their velocity limits; no collision but the intended object–table
//! contact; during slide and droop the object stays on the table and the grasp
//! point between the pads; the plan ends at the goal. The replay file holds every
//! field and convention of `repose-replay/1`, passes the physics replay of
//! `repose-verify`, and the URScript is well-formed.

use repose_planner::export::replay::Replay;
use repose_planner::export::urscript;
use repose_planner::math::{Iso, Vec3, iso_from_wire};
use repose_planner::motion::{self, Grip, Motion, MotionSettings, Trajectory};
use repose_planner::scenario::Scenario;
use repose_planner::{Held, Resting, Scratch};
use serde_json::Value;

fn plan(name: &str) -> (Scenario, Trajectory, Iso) {
    let scenario = Scenario::load(name).unwrap();
    let b = repose_tests::built(&scenario.object);
    let settings = b.graph.settings;
    let world = b.world();
    let (start, goal) = scenario.poses(&b.cell, &settings).unwrap();
    let query = scenario.query(&b.graph, &world, &start, &goal);
    let (_, t, _) = motion::solve(&query, &world, scenario.mode.into(), &MotionSettings::default(), 200)
        .unwrap_or_else(|e| panic!("{name}: {e}"));
    (scenario, t, goal)
}

fn check(name: &str) {
    let (scenario, t, goal) = plan(name);
    check_plan(name, &scenario.object, &t, &goal, !scenario.strict_roll);
}

/// Every property of the module documentation on one planned trajectory of
/// `object` that should end at `goal` (if `up_to_symmetry`, in any pose filling the
/// same space: an axisymmetric object's roll, a symmetric board's half turns).
fn check_plan(name: &str, object: &str, t: &Trajectory, goal: &Iso, up_to_symmetry: bool) {
    let b = repose_tests::built(object);
    let world = b.world();
    let robot = &b.robot;
    let top = b.collision.table_top;
    let pad = b.cell.spec.gripper.pad_size;
    let mut scratch = Scratch::default();
    let pts = &t.points;
    assert!(pts.len() > 20, "{name}: {} points", pts.len());
    let mut open_frames = 0;
    for (k, p) in pts.iter().enumerate() {
        let fk = robot.tcp(&p.joints);
        assert!(
            (fk.translation.vector - p.tcp.translation.vector).norm() < 1e-6,
            "{name}: point {k} TCP ≠ FK"
        );
        assert!(fk.rotation.angle_to(&p.tcp.rotation) < 1e-6);
        assert!(robot.limits.contains(&p.joints), "{name}: point {k} out of limits");
        assert!(p.width >= 0.0 && p.width <= b.cell.spec.gripper.stroke[1] + 1e-12);
        if p.grip == Grip::Open {
            // The open hand clears the resting object: independent finger boxes
            // against the exact shape first, then the whole arm in the model.
            let depth =
                repose_tests::clearance::finger_penetration(&b.cell, object, &p.tcp, p.width, &p.object);
            assert!(
                depth <= 1e-4,
                "{name}: point {k} ({:?}): an open finger {:.1} mm inside the object",
                p.motion,
                1e3 * depth
            );
            let resting = Resting { object: &world.object, pose: p.object };
            assert!(
                b.collision.is_free_beside(robot, &p.joints, p.width, &resting, &mut scratch),
                "{name}: point {k} ({:?}) collides beside the resting object",
                p.motion
            );
            open_frames += 1;
        } else {
            // Collision-free with the object attached.
            let held = Held { object: &world.object, tcp_from_object: p.tcp.inverse() * p.object };
            assert!(
                b.collision.is_free(robot, &p.joints, p.width, Some(&held), &mut scratch),
                "{name}: point {k} ({:?}) collides",
                p.motion
            );
        }
        if matches!(p.motion, Motion::Slide | Motion::Droop) {
            let low = world.object.geometry.placed(&p.object).lowest_point().z - top;
            assert!(low.abs() <= 3e-3, "{name}: point {k} object {low} m off the table");
            // The grasp point between the pads: within the pad's extent in the TCP frame.
            let g = &b.db.grasps[p.grasp.expect("held while sliding or drooping") as usize];
            let gp = p.tcp.inverse() * (p.object * g.grasp_point());
            assert!(
                gp.y.abs() <= p.width / 2.0 + 1e-6,
                "{name}: point {k} grasp point {gp:?} not between the jaws"
            );
            assert!(
                gp.x.abs() <= pad[0] / 2.0 + 1e-6 && gp.z.abs() <= pad[1] / 2.0 + 1e-6,
                "{gp:?} off the pads"
            );
            assert_eq!(p.grip, if p.motion == Motion::Droop { Grip::Soft } else { Grip::Closed });
        }
    }
    assert!(open_frames > 10, "{name}: {open_frames} open-hand frames");
    let max_turn = 2f64.to_radians();
    for (k, w) in pts.windows(2).enumerate() {
        let (a, c) = (&w[0], &w[1]);
        assert!(c.t > a.t, "{name}: time not increasing at {k}");
        let d = (a.tcp.translation.vector - c.tcp.translation.vector).norm();
        assert!(d <= 0.01 + 1e-9, "{name}: TCP step {d} m at {k} ({:?})", a.motion);
        assert!(a.tcp.rotation.angle_to(&c.tcp.rotation) <= max_turn + 1e-9, "{name}: TCP turn at {k}");
        assert!(
            a.object.rotation.angle_to(&c.object.rotation) <= max_turn + 1e-9,
            "{name}: object turn at {k}"
        );
        for i in 0..6 {
            let dq = (c.joints[i] - a.joints[i]).abs();
            assert!(dq <= 0.3, "{name}: joint {i} jumps {dq} rad at {k}");
            assert!(
                dq / (c.t - a.t) <= robot.max_velocity[i] * (1.0 + 1e-6),
                "{name}: joint {i} too fast at {k}"
            );
        }
        // The object only moves while held.
        if a.grasp.is_none() && c.grasp.is_none() {
            assert!((a.object.translation.vector - c.object.translation.vector).norm() < 1e-12);
        }
    }
    // Ends at the goal: within 2 mm / 0.5° (up to the object's symmetries: the
    // same space filled, judged from its corners or axis ends).
    let end = pts.last().unwrap().object;
    let d = (end.translation.vector - goal.translation.vector).norm();
    assert!(d < 2e-3, "{name}: ends {:.1} mm off the goal", 1e3 * d);
    let exact = 0.5f64.to_radians();
    if up_to_symmetry {
        let section = b.cell.object(object).unwrap();
        let reach = repose_planner::graph::poses::half_extents(section).norm();
        let apart = repose_tests::occupancy::apart(section, &end, goal);
        assert!(apart < 2e-3 + reach * exact, "{name}: ends {:.1} mm from the goal's space", 1e3 * apart);
    } else {
        assert!(end.rotation.angle_to(&goal.rotation) < exact, "{name}: ends turned from the goal");
    }
    // The replay and the URScript.
    let dir = std::env::temp_dir().join(format!("repose-motion-test-{}-{name}", std::process::id()));
    let path = dir.join(format!("{name}.replay.json"));
    Replay::new(&b.cell, object, t).unwrap().write(&b.cell, &path).unwrap();
    check_replay(&std::fs::read_to_string(&path).unwrap(), robot, &b.cell);
    // The independent physics replay (rapier3d, no planner code) must pass too.
    let replay = repose_verify::Replay::load(&path).unwrap();
    let outcome = repose_verify::simulate(&replay, &repose_verify::Model::default()).unwrap();
    assert!(outcome.passed(), "{name}: physics verification: {}", outcome.failure.unwrap());
    let script = urscript::program(&b.cell, t, name);
    check_urscript(&script);
    check_urscript_forces(&script, t, &b.cell);
    std::fs::remove_dir_all(&dir).ok();
}

fn pose(v: &Value) -> Iso {
    let p: Vec<f64> = v["p"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    let q: Vec<f64> = v["q"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    assert_eq!((p.len(), q.len()), (3, 4));
    let n = q.iter().map(|x| x * x).sum::<f64>().sqrt();
    assert!((n - 1.0).abs() < 1e-9, "quaternion not unit: {q:?}");
    iso_from_wire(&repose_proto::Pose { p: [p[0], p[1], p[2]], q: [q[0], q[1], q[2], q[3]] })
}

/// Every required field and convention of `repose-replay/1`, read as plain JSON.
fn check_replay(text: &str, robot: &repose_planner::RobotModel, cell: &repose_planner::Cell) {
    let v: Value = serde_json::from_str(text).unwrap();
    assert_eq!(v["format"], "repose-replay/1");
    assert_eq!(v["gravity"], serde_json::json!([0.0, 0.0, -9.81]));
    let table = &v["table"];
    assert_eq!(table["top_z"].as_f64().unwrap(), cell.spec.table.top_z);
    assert_eq!(table["center"].as_array().unwrap().len(), 2);
    assert_eq!(table["size"].as_array().unwrap().len(), 2);
    let object = &v["object"];
    assert!(object["name"].is_string() && object["mass"].is_f64() && object["friction"].is_f64());
    assert_eq!(object["com"].as_array().unwrap().len(), 3);
    match object["shape"]["kind"].as_str().unwrap() {
        "cylinder" => assert!(object["shape"]["radius"].is_f64() && object["shape"]["length"].is_f64()),
        "box" => assert_eq!(object["shape"]["size"].as_array().unwrap().len(), 3),
        "mesh" => assert!(object["shape"]["path"].is_string()),
        k => panic!("shape kind {k}"),
    }
    assert!(v["gripper"]["name"].is_string());
    let max_width = v["gripper"]["max_width"].as_f64().unwrap();
    let pad: Vec<f64> =
        v["gripper"]["pad"]["size"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    assert_eq!(pad, cell.spec.gripper.pad_size.to_vec());
    let [f_lo, f_hi] = cell.spec.gripper.grip_force;
    let base = pose(&v["robot"]["base"]);
    assert!(v["robot"]["name"].is_string());
    assert_eq!(v["robot"]["joints"].as_array().unwrap().len(), 6);
    let frames = v["frames"].as_array().unwrap();
    let mut last_t = f64::NEG_INFINITY;
    let primitives = ["transit", "approach", "grasp", "release", "depart", "transfer", "slide", "droop"];
    for f in frames {
        let t = f["t"].as_f64().unwrap();
        assert!(t > last_t);
        last_t = t;
        assert!(primitives.contains(&f["primitive"].as_str().unwrap()), "{}", f["primitive"]);
        assert!(["open", "closed", "soft"].contains(&f["grip"].as_str().unwrap()));
        let w = f["width"].as_f64().unwrap();
        assert!((0.0..=max_width).contains(&w));
        // The grip force: none when open, within the gripper's range when gripping.
        let force = f["force"].as_f64().unwrap();
        match f["grip"].as_str().unwrap() {
            "open" => assert_eq!(force, 0.0),
            "closed" => assert_eq!(force, f_hi, "a firm grip at full force"),
            _ => assert!((f_lo..=f_hi).contains(&force), "soft at {force} N"),
        }
        let q: Vec<f64> = f["joints"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
        let q: [f64; 6] = q.try_into().unwrap();
        // tcp = robot.base · FK(joints) · flange-to-TCP, with FK from the base frame.
        let tcp = base * robot.kinematics.forward(&q) * robot.flange_from_tcp;
        let got = pose(&f["tcp"]);
        assert!((tcp.translation.vector - got.translation.vector).norm() < 1e-6);
        assert!(tcp.rotation.angle_to(&got.rotation) < 1e-6);
        pose(&f["object"]);
    }
}

/// Every line is a comment, the program's `def`/`end`/call, or a known command.
fn check_urscript(script: &str) {
    assert!(script.starts_with("# repose plan: "));
    let mut depth = 0;
    for line in script.lines() {
        let l = line.trim();
        if l.starts_with('#') || l.is_empty() {
            continue;
        }
        if l == "def repose_plan():" {
            depth += 1;
            continue;
        }
        if l == "end" {
            depth -= 1;
            continue;
        }
        if l == "repose_plan()" {
            assert_eq!(depth, 0);
            continue;
        }
        let cmd = l.split('(').next().unwrap();
        assert!(urscript::COMMANDS.contains(&cmd), "unknown command in `{l}`");
        assert!(l.ends_with(')') && l.matches('(').count() == l.matches(')').count(), "malformed `{l}`");
        assert_eq!(depth, 1, "`{l}` outside the program");
    }
    assert_eq!(depth, 0);
}

/// The Robotiq URCap applies a force set with `rq_set_force` only with its next
/// motion command (`rq_close_and_wait`, `rq_move_and_wait_mm`). Replaying the
/// script with that rule, every `servoj` of the arm runs at the force the
/// trajectory's frame commands (soft during droops, firm otherwise).
fn check_urscript_forces(script: &str, t: &Trajectory, cell: &repose_planner::Cell) {
    let [lo, hi] = cell.spec.gripper.grip_force;
    let setting = |n: f64| (((n - lo) / (hi - lo)).clamp(0.0, 1.0) * 255.0).round() as i64;
    let (mut pending, mut effective) = (None::<i64>, None::<i64>);
    let mut servo = 0;
    let moves: Vec<&repose_planner::motion::Waypoint> =
        t.points.windows(2).filter(|w| (w[1].width - w[0].width).abs() <= 1e-6).map(|w| &w[0]).collect();
    let mut soft_moves = 0;
    for line in script.lines().map(str::trim) {
        if let Some(v) = line.strip_prefix("rq_set_force(").and_then(|r| r.strip_suffix(')')) {
            pending = Some(v.parse().unwrap());
        } else if line.starts_with("rq_close_and_wait") || line.starts_with("rq_move_and_wait_mm") {
            effective = pending.or(effective);
        } else if line.starts_with("servoj(") {
            let from = moves[servo];
            if from.grip != Grip::Open {
                assert_eq!(
                    effective,
                    Some(setting(from.force)),
                    "servoj {servo} ({:?}) at the wrong force",
                    from.motion
                );
                soft_moves += (from.grip == Grip::Soft) as usize;
            }
            servo += 1;
        }
    }
    assert_eq!(servo, moves.len(), "one servoj per arm motion");
    let droops = t.points.iter().filter(|p| p.motion == Motion::Droop).count();
    assert!(droops == 0 || soft_moves > 0, "droops run soft");
}

#[test]
fn stick_one_transition_motion() {
    check("stick-one-transition");
}

#[test]
fn stick_two_transitions_motion() {
    check("stick-two-transitions");
}

#[test]
fn stick_slide_regrasp_droop_motion() {
    check("stick-slide-regrasp-droop");
}

#[test]
fn duckboard_slide_droop_motion() {
    check("duckboard-slide-droop");
}

/// Seeded random tasks between graph poses (a stable start, any goal; the stick
/// turned to a random roll, which is the same physical state): every plan that
/// comes back passes every check above, the open hand clear of the object in
/// every frame among them, and its motion planned again from nothing is the
/// same (the transits a query remembers across re-searches are exact).
fn random_tasks(object: &str, seed: u64, tasks: usize, robust: bool) -> usize {
    use rand::{Rng, SeedableRng};
    let b = repose_tests::built(object);
    let world = b.world();
    let axisymmetric = b.cell.object(object).unwrap().axisymmetric();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let with_nodes: Vec<usize> =
        (0..b.graph.poses.len()).filter(|&i| b.graph.pose_offsets[i + 1] > b.graph.pose_offsets[i]).collect();
    let flat: Vec<usize> = with_nodes.iter().copied().filter(|&i| b.graph.poses[i].is_flat()).collect();
    let mut planned = 0;
    let tilted: Vec<usize> = with_nodes.iter().copied().filter(|&i| !b.graph.poses[i].is_flat()).collect();
    let section = b.cell.object(object).unwrap();
    for k in 0..tasks {
        let mut start = b.graph.poses[flat[rng.random_range(0..flat.len())]].iso();
        let mut goal = b.graph.poses[with_nodes[rng.random_range(0..with_nodes.len())]].iso();
        if k % 2 == 1 && !tilted.is_empty() {
            // Off the graph's grid: a continuous pitch, contact and yaw near a
            // tilted graph pose.
            let p = &b.graph.poses[tilted[rng.random_range(0..tilted.len())]];
            let base = &b.graph.placements[b.graph.bouquet_bases[0]];
            let yaw = p.yaw as f64 * std::f64::consts::TAU / b.graph.settings.yaw_steps as f64;
            let (x, y) =
                (p.contact[0] + rng.random_range(-0.04..0.04), p.contact[1] + rng.random_range(-0.04..0.04));
            let pitch = rng.random_range(15f64..60.0).to_radians();
            let yaw = yaw + rng.random_range(-10f64..10.0).to_radians();
            goal = repose_planner::graph::poses::bouquet_pose(&b.cell, section, base, pitch, x, y, yaw).0;
        }
        if axisymmetric {
            start *= Iso::rotation(Vec3::x() * rng.random_range(-3.1..3.1));
            goal *= Iso::rotation(Vec3::x() * rng.random_range(-3.1..3.1));
        }
        let mut query = repose_planner::graph::Query::new(&b.graph, &world, &start, &goal);
        if !robust {
            query = query.nominal();
        }
        let mode = repose_planner::graph::Mode::Combined;
        let settings = MotionSettings { robust, ..MotionSettings::default() };
        if let Ok((p, t, researches)) = motion::solve(&query, &world, mode, &settings, 30) {
            check_plan(&format!("{object} task {k}"), object, &t, &goal, true);
            // Transits remembered across the re-searches are the ones planned
            // afresh: the plan's motion again, with none remembered, is the same.
            let fresh = motion::plan_motion(&world, &p, &settings).unwrap();
            let differs = |a: &Trajectory, b: &Trajectory| {
                (a.points.len() != b.points.len() || a.points != b.points).then(|| {
                    a.points.iter().zip(&b.points).position(|(x, y)| x != y).unwrap_or(a.points.len())
                })
            };
            assert_eq!(differs(&fresh, &t), None, "{object} task {k} ({researches} re-searches): frame");
            // And planned twice with one memory, the second time its transits
            // from it alone, the third time its whole motion.
            let mut transits = motion::transit::Memo::default();
            let once = motion::plan_motion_remembering(&world, &p, &settings, &mut transits).unwrap();
            let remembered = transits.len();
            assert!(remembered > 0, "{object} task {k}: no transit remembered");
            transits.forget_last_plan();
            let twice = motion::plan_motion_remembering(&world, &p, &settings, &mut transits).unwrap();
            assert_eq!(transits.len(), remembered, "{object} task {k}: the second time planned anew");
            assert_eq!(differs(&twice, &once), None, "{object} task {k}: from memory, frame");
            let thrice = motion::plan_motion_remembering(&world, &p, &settings, &mut transits).unwrap();
            assert_eq!(differs(&thrice, &once), None, "{object} task {k}: resumed, frame");
            planned += 1;
        }
    }
    planned
}

#[test]
fn random_stick_tasks_pass_every_check() {
    let planned = random_tasks("stick", 3, 10, true);
    eprintln!("stick: {planned} of 10 random tasks planned");
    assert!(planned >= 5, "{planned} of 10 planned");
}

#[test]
fn random_duckboard_tasks_pass_every_check() {
    // At the nominal figures: these checks are of the motion, not the mechanics
    // (over the box the board's end-held slides mostly exceed the weakest grip:
    // tests/tests/robust.rs sweeps robust plans).
    let planned = random_tasks("duckboard", 5, 8, false);
    eprintln!("duck-board: {planned} of 8 random tasks planned");
    assert!(planned >= 2, "{planned} of 8 planned");
}

/// A trajectory check (the service's physics replay) that fails a plan sends the
/// search around the failing edge: the answer avoids that edge, and counts the
/// re-search. The check here fails the first plan's first droop frame.
#[test]
fn a_failed_check_re_searches_around_its_edge() {
    let scenario = Scenario::load("duckboard-slide-droop").unwrap();
    let b = repose_tests::built(&scenario.object);
    let world = b.world();
    let (start, goal) = scenario.poses(&b.cell, &b.graph.settings).unwrap();
    let query = scenario.query(&b.graph, &world, &start, &goal);
    let mut failed_edge = None;
    let mut calls = 0;
    let mut check = |t: &Trajectory| {
        calls += 1;
        if failed_edge.is_some() {
            return Ok(());
        }
        let frame = t.points.iter().position(|p| p.motion == Motion::Droop).expect("a droop");
        failed_edge = t.edge_at(frame);
        Err((frame, "synthetic failure".to_string()))
    };
    let settings = MotionSettings::default();
    let (_, t, researches) =
        motion::solve_checked(&query, &world, scenario.mode.into(), &settings, 200, &mut check).unwrap();
    let blocked = failed_edge.expect("the first plan failed at a graph edge");
    // Checked once failing, once passing (segment failures in between are not checked).
    assert!(calls >= 2 && researches >= 1, "{calls} checks, {researches} re-searches");
    assert!(t.edges.iter().all(|(_, e)| *e != blocked), "the answer avoids {blocked:?}");
}

/// What a re-search blocks when every transit of a take turned the wrist over
/// ([`repose_planner::graph::Query::hub_edges_turning_wrist`]): out of the
/// source and out of a released hub, every way into an arm with the wrist on
/// the side the plan took there, so the search around it takes the other side
/// or none; each branch's side read from its joints here
/// (`sin(wrist 2)`), not from the planner's classification.
#[test]
fn a_wrist_turn_blocks_one_side_of_its_hub() {
    use std::collections::HashSet;
    let scenario = Scenario::load("stick-slide-regrasp-droop").unwrap();
    let b = repose_tests::built(&scenario.object);
    let world = b.world();
    let (start, goal) = scenario.poses(&b.cell, &b.graph.settings).unwrap();
    let query = scenario.query(&b.graph, &world, &start, &goal);
    let mode = scenario.mode.into();
    let side = |q: &[f64; 6]| q[4].sin() >= 0.0;
    let plan = query.search(mode, &HashSet::new()).unwrap();
    // Every hub the plan leaves by a take, and the side it takes there.
    let takes: Vec<(u32, bool)> = plan
        .steps
        .windows(2)
        .filter(|w| w[1].primitive == Some(repose_planner::graph::Primitive::Regrasp))
        .map(|w| (w[0].vertex, side(&w[1].joints.unwrap())))
        .collect();
    let source = b.graph.nodes.len() as u32;
    assert_eq!(takes.first().map(|t| t.0), Some(source), "the plan starts with a take");
    assert!(takes.len() >= 2, "a regrasp at a graph hub too: {takes:?}");
    for &(hub, taken) in &takes {
        // Blocking on behalf of an arm on the other side shuts the side taken.
        let blocked: HashSet<(u32, u32)> = query.hub_edges_turning_wrist(hub, !taken).into_iter().collect();
        assert!(!blocked.is_empty() && blocked.iter().all(|e| e.0 == hub), "hub {hub}");
        match query.search(mode, &blocked) {
            Ok(again) => {
                for w in again.steps.windows(2).filter(|w| w[0].vertex == hub) {
                    if w[1].primitive == Some(repose_planner::graph::Primitive::Regrasp) {
                        assert_eq!(side(&w[1].joints.unwrap()), !taken, "hub {hub}: took {:?}", w[1]);
                    }
                }
            }
            Err(e) => assert!(matches!(e, repose_planner::graph::SearchError::NoPath(_)), "{e}"),
        }
        // And on behalf of an arm on the side taken, the plan stands.
        let kept: HashSet<(u32, u32)> = query.hub_edges_turning_wrist(hub, taken).into_iter().collect();
        assert_eq!(query.search(mode, &kept).unwrap().cost, plan.cost, "hub {hub}");
    }
}

/// A first take that turns the wrist over from the arm's start costs a regrasp
/// more (`Query::with_arm_start`, which the planner's façade sets to the ready
/// pose): on the four scenarios and seeded stick tasks the plan costs what it
/// costs without the arm's start, plus a regrasp exactly when its first take
/// turns the wrist (the sines of wrist 2 read here), and a plan whose first
/// take kept the side keeps its cost.
#[test]
fn a_first_take_that_turns_the_wrist_costs_a_regrasp() {
    use rand::{Rng, SeedableRng};
    use repose_planner::graph::{Mode, Query};
    use std::collections::HashSet;
    let side = |q: &[f64; 6]| q[4].sin() >= 0.0;
    let mut cases: Vec<(String, Iso, Iso, Mode)> = Vec::new();
    for name in [
        "stick-one-transition",
        "stick-two-transitions",
        "stick-slide-regrasp-droop",
        "duckboard-slide-droop",
    ] {
        let scenario = Scenario::load(name).unwrap();
        let b = repose_tests::built(&scenario.object);
        let (start, goal) = scenario.poses(&b.cell, &b.graph.settings).unwrap();
        cases.push((scenario.object.clone(), start, goal, scenario.mode.into()));
    }
    let b = repose_tests::built("stick");
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let flat: Vec<usize> = (0..b.graph.poses.len()).filter(|&i| b.graph.poses[i].is_flat()).collect();
    for _ in 0..12 {
        let start = b.graph.poses[flat[rng.random_range(0..flat.len())]].iso();
        let goal = b.graph.poses[rng.random_range(0..b.graph.poses.len())].iso();
        cases.push(("stick".into(), start, goal, Mode::Combined));
    }
    let (mut turned, mut kept) = (0, 0);
    for (k, (object, start, goal, mode)) in cases.iter().enumerate() {
        let b = repose_tests::built(object);
        let world = b.world();
        let arm = motion::ready(&world);
        let regrasp = b.graph.settings.costs.regrasp;
        let Ok(free) = Query::new(&b.graph, &world, start, goal).search(*mode, &HashSet::new()) else {
            continue;
        };
        let armed = Query::new(&b.graph, &world, start, goal).with_arm_start(&arm);
        let plan = armed.search(*mode, &HashSet::new()).expect("the same edges");
        // Dijkstra with the same costs finds the same.
        let reference = Query::new(&b.graph, &world, start, goal).with_arm_start(&arm).uninformed();
        let dijkstra = reference.search(*mode, &HashSet::new()).unwrap();
        assert!(
            (dijkstra.cost - plan.cost).abs() < 1e-6,
            "case {k}: {} against {}",
            plan.cost,
            dijkstra.cost
        );
        let first = |p: &repose_planner::graph::Plan| side(&p.steps[1].joints.expect("a first take"));
        assert!(plan.cost >= free.cost - 1e-6 && plan.cost <= free.cost + regrasp + 1e-6, "case {k}");
        if first(&plan) != side(&arm) {
            assert!((plan.cost - (free.cost + regrasp)).abs() < 1e-6, "case {k}: turned at {}", plan.cost);
            turned += 1;
        } else {
            kept += 1;
        }
        if first(&free) == side(&arm) {
            assert!((plan.cost - free.cost).abs() < 1e-6, "case {k}: {} against {}", plan.cost, free.cost);
        }
    }
    eprintln!("{kept} first takes kept the wrist's side, {turned} turned it");
    assert!(kept >= 8, "{kept} kept the side, {turned} turned");
}
