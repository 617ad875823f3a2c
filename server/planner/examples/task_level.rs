//! The task level of every request of a JSON file, in process: latency
//! percentiles overall and per outcome, with no Zenoh in between (`repose
//! bench --requests` measures the same requests through a server). What to
//! profile a search change with:
//!
//! ```text
//! repose-server capability --object duckboard --tasks 100 --seed 1 --export-requests out/bench/duckboard.json
//! cargo run --release -p repose-planner --example task_level -- out/bench/duckboard.json 4
//! ```
//!
//! Arguments: the requests file (an array of `PlanRequest`, one object), the
//! rounds over it (default 3), and optionally a latency in ms above which each
//! request is printed whole (with its stages and re-searches when planned);
//! `--motion` anywhere plans the motion level too. The last rows split the
//! planned requests' latencies by stage. With `REPOSE_CACHE=out/cache` (a
//! server's cache) the graph is loaded from there instead of built.

use std::collections::BTreeMap;
use std::time::Instant;

use repose_planner::graph::Mode;
use repose_planner::math::iso_from_wire;
use repose_planner::{Cell, PlanQuery, Planner};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let motion = std::env::args().any(|a| a == "--motion");
    let mut args = std::env::args().skip(1).filter(|a| a != "--motion");
    let path = args.next().ok_or("usage: task_level REQUESTS.json [ROUNDS] [SLOW_MS] [--motion]")?;
    let rounds: usize = args.next().map_or(Ok(3), |s| s.parse())?;
    let slow: f64 = args.next().map_or(Ok(f64::INFINITY), |s| s.parse())?;
    let requests: Vec<repose_proto::PlanRequest> = serde_json::from_str(&std::fs::read_to_string(path)?)?;
    let object = &requests.first().ok_or("no requests")?.object;
    let planner = Planner::new(Cell::builtin())?;
    let t = Instant::now();
    match std::env::var_os("REPOSE_CACHE") {
        // A server's cache (`serve --cache`, default `out/cache`): its own
        // grasp database and the graph over it, loaded instead of built.
        Some(dir) => {
            let dir = std::path::Path::new(&dir);
            let cell = &planner.cell;
            let db = repose_planner::grasp::db::GraspDb::load(
                &dir.join(format!("grasps/{}.{object}.own.grasps", cell.spec.gripper.name)),
                None,
            )?;
            let settings =
                repose_planner::graph::GraphSettings::for_object(cell.object(object).ok_or("object")?);
            let digest = repose_planner::graph::build::graph_digest(cell, &db.digest, object, &settings)?;
            let graph = repose_planner::graph::Graph::load(&dir.join(format!("graphs/{digest}.graph")))?;
            planner.install(repose_planner::Prepared::new(&planner, db, graph)?);
            eprintln!("{object}: graph loaded in {:.1} s", t.elapsed().as_secs_f64());
        }
        None => {
            planner.prepare(object)?;
            eprintln!("{object}: graph built in {:.1} s", t.elapsed().as_secs_f64());
        }
    }
    // As a server does once it serves: the A* pose table made whole before the
    // requests (else the first round makes its rows).
    let prepared = planner.prepared(object).ok_or("prepared")?;
    prepared.graph.search_index().pose_distances.fill(&prepared.graph);
    let mut by_outcome: BTreeMap<String, Vec<f64>> = BTreeMap::new();
    // The planned requests' stages: connect, search, motion.
    let mut stages: [Vec<f64>; 3] = Default::default();
    for _ in 0..rounds {
        for r in &requests {
            let query = PlanQuery {
                mode: match r.mode {
                    repose_proto::Mode::Combined => Mode::Combined,
                    repose_proto::Mode::RegraspOnly => Mode::RegraspOnly,
                    repose_proto::Mode::DroopOnly => Mode::DroopOnly,
                },
                lift: r.options.lift,
                strict_roll: r.options.strict_roll,
                motion,
                ..PlanQuery::new(&r.object, iso_from_wire(&r.start), iso_from_wire(&r.goal))
            };
            let t = Instant::now();
            let outcome = planner.plan(&query);
            let ms = t.elapsed().as_secs_f64() * 1e3;
            // The error's variant name alone (its text differs per request).
            let key = match &outcome {
                Ok(_) => "planned".to_string(),
                Err(e) => format!("{e:?}").split(|c: char| !c.is_alphanumeric()).next().unwrap_or("").into(),
            };
            if let Ok(o) = &outcome
                && std::env::var_os("EXPORT_TIMING").is_some()
                && o.trajectory.is_some()
            {
                let ms = |t: Instant| t.elapsed().as_secs_f64() * 1e3;
                let t = Instant::now();
                let replay = planner.replay(o)?;
                let t_replay = ms(t);
                let t = Instant::now();
                let json = serde_json::to_string(&replay)?;
                let t_json = ms(t);
                let t = Instant::now();
                let script = planner.urscript(o, "x")?;
                let t_script = ms(t);
                let t = Instant::now();
                let jt = planner.joint_trajectory(o);
                let t_jt = ms(t);
                eprintln!(
                    "export: replay {t_replay:.2} + its JSON {t_json:.2} ms ({} B), URScript {t_script:.2} ms ({} B), joint trajectory {t_jt:.2} ms ({} points, {:.2} s)",
                    json.len(),
                    script.len(),
                    jt.map_or(0, |j| j.points.len()),
                    o.trajectory.as_ref().map_or(0.0, |t| t.duration()),
                );
            }
            if let Ok(o) = &outcome {
                let t = o.timings;
                for (stage, ms) in stages.iter_mut().zip([t.connect_ms, t.search_ms, t.motion_ms]) {
                    stage.push(ms);
                }
            }
            if ms > slow {
                if let Ok(o) = &outcome {
                    let t = o.timings;
                    println!(
                        "  connect {:.2} + search {:.2} + motion {:.2} ms, {} re-searches",
                        t.connect_ms, t.search_ms, t.motion_ms, o.researches
                    );
                }
                println!("{ms:.2} ms, {key}: {}", serde_json::to_string(r)?);
            }
            by_outcome.entry(key).or_default().push(ms);
        }
    }
    let mut all: Vec<f64> = by_outcome.values().flatten().copied().collect();
    println!("{:<18} {:>5} {:>8} {:>8} {:>8}", "outcome", "n", "p50 ms", "p90 ms", "p99 ms");
    print_row("all", &mut all);
    for (key, mut ms) in by_outcome {
        print_row(&key, &mut ms);
    }
    for (name, ms) in ["  connect", "  search", "  motion"].iter().zip(&mut stages) {
        if !ms.is_empty() {
            print_row(name, ms);
        }
    }
    Ok(())
}

fn print_row(key: &str, ms: &mut [f64]) {
    ms.sort_by(f64::total_cmp);
    let at = |p: f64| ms[((ms.len() - 1) as f64 * p).round() as usize];
    println!("{key:<18} {:>5} {:>8.2} {:>8.2} {:>8.2}", ms.len(), at(0.5), at(0.9), at(0.99));
}
