//! `repose bench`: the foundation's speed figures on this machine, from the same
//! workloads as the criterion benches (`cargo bench -p repose-planner`), as medians
//! over batches so that one command prints comparable numbers quickly.

use std::hint::black_box;
use std::time::Instant;

use anyhow::Result;
use repose_planner::Scratch;
use repose_planner::bench::CheckWorkload;

/// Median time per call, nanoseconds, over `batches` batches of `per_batch` calls.
fn median_ns(batches: usize, per_batch: usize, mut f: impl FnMut(usize)) -> f64 {
    let mut times: Vec<f64> = (0..batches)
        .map(|b| {
            let start = Instant::now();
            for i in 0..per_batch {
                f(b * per_batch + i);
            }
            start.elapsed().as_nanos() as f64 / per_batch as f64
        })
        .collect();
    times.sort_by(f64::total_cmp);
    times[times.len() / 2]
}

pub fn run() -> Result<()> {
    let w = CheckWorkload::new();
    let n = w.configurations.len();
    let poses: Vec<_> = w.configurations.iter().map(|q| w.robot.tcp(q)).collect();
    let held = w.held();
    let mut scratch = Scratch::default();
    let mut links = Vec::new();
    let rows = [
        (
            "ik_all_branches",
            1_000.0,
            median_ns(51, 2000, |i| {
                black_box(w.robot.ik(black_box(&poses[i % n])));
            }),
        ),
        (
            "fk_all_links",
            300.0,
            median_ns(51, 2000, |i| {
                w.robot.link_poses(black_box(&w.configurations[i % n]), &mut links);
                black_box(&links);
            }),
        ),
        (
            "fk_tcp_closed_form",
            f64::NAN,
            median_ns(51, 2000, |i| {
                black_box(w.robot.tcp(black_box(&w.configurations[i % n])));
            }),
        ),
        (
            "full_check_is_free",
            5_000.0,
            median_ns(51, 500, |i| {
                black_box(w.model.is_free(
                    &w.robot,
                    &w.configurations[i % n],
                    0.032,
                    Some(&held),
                    &mut scratch,
                ));
            }),
        ),
        (
            "full_check_report",
            f64::NAN,
            median_ns(51, 200, |i| {
                black_box(w.model.check(
                    &w.robot,
                    &w.configurations[i % n],
                    0.032,
                    Some(&held),
                    &mut scratch,
                ));
            }),
        ),
    ];
    let cell = repose_planner::bench::bench_cell();
    let settings = repose_planner::grasp::AnnotationSettings::default();
    let mut annotation = Vec::new();
    for name in ["stick", "duckboard"] {
        let object = cell.object(name).expect("builtin object");
        let mut count = 0;
        let ns = median_ns(11, 1, |_| {
            count =
                repose_planner::grasp::annotate(object, &cell.spec.gripper, &w.robot, &w.model, &settings)
                    .expect("annotation")
                    .len();
        });
        annotation.push((name, count, ns));
    }
    let verification = verify_workload()?;
    println!("{:<22} {:>12} {:>12}", "workload", "median", "target");
    for (name, target, ns) in rows {
        let target = if target.is_nan() { "-".to_owned() } else { format!("≤ {:.2} µs", target / 1e3) };
        println!("{name:<22} {:>9.3} µs {target:>12}", ns / 1e3);
    }
    println!("({} configurations with the TCP above the table; stick held; one box obstacle)", n);
    for (name, count, ns) in annotation {
        println!(
            "annotate {name:<13} {:>9.2} ms  ({count} grasps, {} surface samples)",
            ns / 1e6,
            settings.contact_samples
        );
    }
    let (frames, seconds, nominal, sweep) = verification;
    println!(
        "verify (physics)       {:>9.1} ms  ({frames} frames, {seconds:.1} s of motion: target ≤ 2000 ms for 700 frames)",
        nominal / 1e6
    );
    println!("verify --sweep         {:>9.1} ms  (32 corners on the machine's cores)", sweep / 1e6);
    Ok(())
}

/// The physics replay of `stick-slide-regrasp-droop` (planned here, in process):
/// its frames, seconds of motion, and the median nominal and swept verification
/// times, ns.
fn verify_workload() -> Result<(usize, f64, f64, f64)> {
    use repose_planner::graph::GraphSettings;
    let cell = repose_planner::Cell::builtin();
    let scenario = repose_planner::scenario::Scenario::builtin("stick-slide-regrasp-droop")?;
    let section = cell.object(&scenario.object).expect("builtin object");
    let settings = GraphSettings::for_object(section);
    let (db, graph, _) = crate::graph::build_graph(&cell, &scenario.object, &settings)?;
    let robot = repose_planner::RobotModel::from_cell(&cell)?;
    let collision = repose_planner::CollisionModel::new(&cell, &robot, Default::default())?;
    let world = repose_planner::graph::build::World::new(
        &cell,
        &robot,
        &collision,
        &scenario.object,
        &db.grasps,
        settings.home,
    )?;
    let (start, goal) = scenario.poses(&cell, &settings)?;
    let query = scenario.query(&graph, &world, &start, &goal);
    let motion = repose_planner::motion::MotionSettings::default();
    let (_, trajectory, _) =
        repose_planner::motion::solve(&query, &world, scenario.mode.into(), &motion, 200)?;
    let replay = repose_planner::export::replay::Replay::new(&cell, &scenario.object, &trajectory)?;
    let replay = repose_verify::Replay::parse(&serde_json::to_string(&replay)?)?;
    let model = repose_verify::Model::default();
    let nominal = median_ns(5, 1, |_| {
        black_box(repose_verify::simulate(&replay, &model).expect("simulates"));
    });
    let sweep = median_ns(3, 1, |_| {
        black_box(repose_verify::sweep(&replay, &model).expect("simulates"));
    });
    Ok((replay.frames.len(), replay.duration(), nominal, sweep))
}
