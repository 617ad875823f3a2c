//! `repose capability`: a fixed, seeded set of random repose tasks per object,
//! solved in each mode through the planner's façade (`Planner::capability`, each
//! mode connected for itself, as a server connects a request); prints the
//! solvable fraction per mode and the median query time. Start: a stable pose on the table. Goal: half another stable pose (other
//! place, yaw or face), half a tilted pose held at one end with the other end on
//! the table (a bouquet pitch), as in the paper's experiments.

use std::collections::BTreeMap;
use std::sync::Arc;

use anyhow::Result;
use rand::{Rng, SeedableRng};
use repose_planner::graph::poses::{bouquet_pose, placement_pose};
use repose_planner::graph::{Graph, Mode};
use repose_planner::math::Iso;
use repose_planner::planner::PlanError;
use repose_planner::{Cell, PlanQuery, Planner, Prepared};

/// One sampled task.
#[derive(Debug, Clone)]
pub struct Task {
    pub start: Iso,
    pub goal: Iso,
    pub tilted_goal: bool,
    pub describe: String,
}

/// How the tasks are drawn.
#[derive(Debug, Clone, Copy)]
pub struct Sampling {
    /// Tasks per object.
    pub n: usize,
    pub seed: u64,
    /// Each start within this many metres of its goal, on the goal's placement (a
    /// tilted goal's base) and within 20° of its yaw: tasks a slide and a droop
    /// solve without a release.
    pub near: Option<f64>,
    /// The band of distances from the base, metres, where the object's centre of
    /// mass (a tilted goal's table contact) is drawn; `None`: the graph's own band,
    /// 2 cm in from its inner edge and 3 cm from its outer.
    pub band: Option<[f64; 2]>,
}

/// The seeded tasks for `graph`'s object, drawn as `sampling` says.
pub fn tasks(cell: &Cell, graph: &Graph, sampling: &Sampling) -> Vec<Task> {
    let &Sampling { n, seed, near, band } = sampling;
    let object = cell.object(&graph.object).expect("graph object in cell");
    let s = &graph.settings;
    let band = band.unwrap_or([s.reach[0] + 0.02, s.reach[1] - 0.03]);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let place = |rng: &mut rand_chacha::ChaCha8Rng| {
        let r = rng.random_range(band[0]..band[1]);
        let a = rng.random_range(-1.4..1.4f64);
        (r * a.cos(), r * a.sin(), rng.random_range(0.0..std::f64::consts::TAU))
    };
    let half = repose_planner::graph::poses::half_extents(object);
    // A task pose must lie on the table and clear of the robot's base (0.12 m
    // around its axis, sampled along the object's long axis).
    let valid = |pose: &Iso| {
        repose_planner::graph::poses::over_table(cell, &half, pose)
            && (0..=10).all(|k| {
                let p = pose * repose_planner::math::Pt3::new(-half.x + 0.2 * half.x * k as f64, 0.0, 0.0);
                p.x.hypot(p.y) > 0.12 + half.y.max(half.z)
            })
    };
    let mut out = Vec::new();
    let mut i = 0;
    while out.len() < n {
        i += 1;
        {
            let mut ps = rng.random_range(0..graph.placements.len());
            let (mut x, mut y, mut yaw) = place(&mut rng);
            let tilted_goal = out.len() % 2 == 1 && !graph.bouquet_bases.is_empty();
            let (gx, gy, gyaw) = place(&mut rng);
            let base =
                graph.bouquet_bases.get(rng.random_range(0..graph.bouquet_bases.len().max(1))).copied();
            if let Some(r) = near {
                let (d, a) = (rng.random_range(0.0..r), rng.random_range(0.0..std::f64::consts::TAU));
                (x, y) = (gx + d * a.cos(), gy + d * a.sin());
                yaw = gyaw + rng.random_range(-20f64..20.0).to_radians();
                if tilted_goal && let Some(b) = base {
                    ps = b;
                }
            }
            let start = placement_pose(cell, &graph.placements[ps], x, y, yaw);
            let (goal, what) = if tilted_goal {
                let base = base.expect("a tilted goal has a bouquet base");
                // Any pitch, not the bouquets' grid.
                let pitch = rng.random_range(15.0..=60.0f64.min(s.max_pitch_deg));
                (
                    bouquet_pose(cell, object, &graph.placements[base], pitch.to_radians(), gx, gy, gyaw).0,
                    format!("tilted {pitch:.0}° on placement {base}"),
                )
            } else {
                let pg = rng.random_range(0..graph.placements.len());
                (placement_pose(cell, &graph.placements[pg], gx, gy, gyaw), format!("placement {pg}"))
            };
            let describe = format!(
                "start placement {ps} at ({x:.3}, {y:.3}) yaw {:.0}°; goal {what} at ({gx:.3}, {gy:.3}) yaw {:.0}°",
                yaw.to_degrees(),
                gyaw.to_degrees()
            );
            // Any roll of an axisymmetric object: the same physical state.
            let roll = |rng: &mut rand_chacha::ChaCha8Rng| {
                let r = if object.axisymmetric() {
                    rng.random_range(-std::f64::consts::PI..std::f64::consts::PI)
                } else {
                    0.0
                };
                Iso::rotation(repose_planner::math::Vec3::x() * r)
            };
            let (start, goal) = (start * roll(&mut rng), goal * roll(&mut rng));
            if valid(&start) && valid(&goal) {
                out.push(Task { start, goal, tilted_goal, describe });
            }
        }
        assert!(i < 1000 * n, "cannot sample valid tasks");
    }
    out
}

/// `cell`'s planner with `object` prepared (built: no cache here).
fn prepared(cell: &Cell, object: &str) -> Result<(Planner, Arc<Prepared>)> {
    let planner = Planner::new(cell.clone())?;
    if planner.cell.object(object).is_none() {
        anyhow::bail!("no object `{object}` in the cell");
    }
    let prepared = planner.install(Prepared::build(&planner, object)?);
    Ok((planner, prepared))
}

/// `capability --export-requests FILE`: the same seeded tasks as plan requests
/// (object, start, goal; combined mode, default options), interleaved object by
/// object, written atomically as one JSON array.
pub fn export_requests(
    cell: &Cell,
    objects: &[String],
    sampling: &Sampling,
    file: &std::path::Path,
) -> Result<()> {
    let &Sampling { n, seed, .. } = sampling;
    let mut per_object = Vec::new();
    for object in objects {
        let (planner, prepared) = prepared(cell, object)?;
        let wire = repose_planner::math::iso_to_wire;
        per_object.push(
            tasks(&planner.cell, &prepared.graph, sampling)
                .iter()
                .map(|t| {
                    repose_proto::PlanRequest::new(
                        object,
                        wire(&t.start),
                        wire(&t.goal),
                        repose_proto::Mode::Combined,
                    )
                })
                .collect::<Vec<_>>(),
        );
    }
    let requests: Vec<_> = (0..n).flat_map(|i| per_object.iter().map(move |r| r[i].clone())).collect();
    let json = serde_json::to_string_pretty(&requests)?;
    repose_planner::codec::write_atomic(file, json.as_bytes())?;
    println!("{} plan requests ({n} per object, seed {seed}) written to {}", requests.len(), file.display());
    Ok(())
}

/// A filter for `--find`: plans in `mode` with at least `droop_runs` droop runs
/// and exactly `releases` regrasps (any if `None`).
pub struct Find {
    pub mode: String,
    pub no_lift: bool,
    /// The motion level must succeed too, keeping the structure.
    pub motion: bool,
    pub droop_runs: usize,
    pub releases: Option<usize>,
}

const MODES: [(&str, Mode); 3] =
    [("regrasp-only", Mode::RegraspOnly), ("droop-only", Mode::DroopOnly), ("combined", Mode::Combined)];

/// A task at the task level, as `capability` asks it.
fn task_query(object: &str, t: &Task, lift: bool) -> PlanQuery {
    PlanQuery { lift, motion: false, ..PlanQuery::new(object, t.start, t.goal) }
}

// The command's flags, one argument each, as `main` reads them.
#[allow(clippy::too_many_arguments)]
pub fn run(
    cell: &Cell,
    objects: &[String],
    sampling: &Sampling,
    examples: bool,
    find: Option<Find>,
    (verify, researches, checked): (usize, usize, bool),
) -> Result<()> {
    let &Sampling { n, seed, .. } = sampling;
    println!("cell {}", cell.spec.name);
    println!(
        "| object | tasks | regrasp-only | droop-only | combined | median combined plan: connect + search (ms) |"
    );
    println!("| --- | --- | --- | --- | --- | --- |");
    for object in objects {
        let (planner, prepared) = prepared(cell, object)?;
        let list = tasks(&planner.cell, &prepared.graph, sampling);
        let mut solved: BTreeMap<&str, [usize; 2]> = BTreeMap::new();
        let mut solved_grounded: BTreeMap<&str, [usize; 2]> = BTreeMap::new();
        // Tasks whose start and goal each have a reachable grasp; of them, solved
        // in combined mode with and without lifts.
        let mut in_reach = [0usize; 3];
        let (mut connect, mut searches) = (Vec::new(), Vec::new());
        let mut patterns: BTreeMap<String, String> = BTreeMap::new();
        let mut failures: BTreeMap<String, usize> = BTreeMap::new();
        // Why each task fails in combined mode (with lifts), for `--examples`.
        let mut why = Vec::new();
        let modes = MODES.map(|(_, m)| m);
        for (k, t) in list.iter().enumerate() {
            let with = planner.capability(&task_query(object, t, true), &modes);
            // The paper's premise too: the object never lifted.
            let without = planner.capability(&task_query(object, t, false), &modes);
            let unreachable = |a: &repose_planner::planner::ModeAnswer| {
                matches!(a.outcome, Err(PlanError::StartUnreachable(_) | PlanError::GoalUnreachable(_)))
            };
            let reachable = !unreachable(&with[2]);
            in_reach[0] += reachable as usize;
            for ((name, mode), (a, b)) in MODES.iter().zip(with.iter().zip(&without)) {
                match &a.outcome {
                    Ok(o) => {
                        if *mode == Mode::Combined {
                            connect.push(o.timings.connect_ms);
                            searches.push(o.timings.search_ms);
                        }
                        if *mode != Mode::RegraspOnly {
                            patterns
                                .entry(format!("{name} {:?}", o.plan.primitives()))
                                .or_insert_with(|| t.describe.clone());
                        }
                    }
                    Err(e) if *mode == Mode::Combined => why.push(format!("task {k}, {}: {e}", t.describe)),
                    Err(e) => *failures.entry(format!("{name}: {e}")).or_default() += 1,
                }
                solved.entry(name).or_default()[t.tilted_goal as usize] += a.outcome.is_ok() as usize;
                solved_grounded.entry(name).or_default()[t.tilted_goal as usize] +=
                    b.outcome.is_ok() as usize;
                if *mode == Mode::Combined && reachable {
                    in_reach[1] += a.outcome.is_ok() as usize;
                    in_reach[2] += b.outcome.is_ok() as usize;
                }
            }
        }
        for v in [&mut connect, &mut searches] {
            v.sort_by(f64::total_cmp);
        }
        // No plan, no time: a dash rather than NaN.
        let median = |v: &[f64]| v.get(v.len() / 2).map_or_else(|| "–".to_string(), |m| format!("{m:.1}"));
        let cellf_of = |solved: &BTreeMap<&str, [usize; 2]>, name: &str| {
            let [flat, tilted] = solved[name];
            format!(
                "{:.0} % ({flat}/{} stable, {tilted}/{} tilted)",
                100.0 * (flat + tilted) as f64 / n as f64,
                n - n / 2,
                n / 2
            )
        };
        println!(
            "| {object} | {n} | {} | {} | {} | {} + {} |",
            cellf_of(&solved, "regrasp-only"),
            cellf_of(&solved, "droop-only"),
            cellf_of(&solved, "combined"),
            median(&connect),
            median(&searches)
        );
        println!(
            "| {object}, without lifts | {n} | {} | {} | {} | |",
            cellf_of(&solved_grounded, "regrasp-only"),
            cellf_of(&solved_grounded, "droop-only"),
            cellf_of(&solved_grounded, "combined"),
        );
        let pct = |k: usize| 100.0 * k as f64 / in_reach[0].max(1) as f64;
        eprintln!(
            "{object}: {} of {n} tasks in reach (a grasp reaches both ends); combined plans {:.0} % of them, \
             {:.0} % without lifts",
            in_reach[0],
            pct(in_reach[1]),
            pct(in_reach[2])
        );
        if verify > 0 {
            for lifts in [true, false] {
                let [planned, nominal, robust] =
                    verify_tasks(&planner, object, &list[..verify.min(n)], lifts, (researches, checked));
                let pct = |k: usize| 100.0 * k as f64 / planned.max(1) as f64;
                eprintln!(
                    "{object}{}: of the first {} tasks, {planned} planned to motion; physics passes {nominal} \
                     ({:.0} %) at the nominal figures, {robust} ({:.0} %) at all 32 corners",
                    if lifts { "" } else { ", without lifts" },
                    verify.min(n),
                    pct(nominal),
                    pct(robust)
                );
            }
        }
        if let Some(find) = &find {
            find_tasks(&planner, object, &list, find);
        }
        if examples {
            for (f, k) in &failures {
                println!("    failed {k}×: {f}");
            }
            for w in &why {
                println!("    combined failed on {w}");
            }
            for (p, d) in &patterns {
                println!("    {p}: {d}");
            }
        }
    }
    println!(
        "(`repose capability --tasks {n} --seed {seed}`; connect = the ends checked and attached to the graph, \
         search = combined-mode A*, medians over the planned tasks)"
    );
    Ok(())
}

/// `--find`: up to five tasks whose plan in `find.mode` has the structure asked
/// (with `find.motion`, whose motion succeeds too, 60 re-searches).
fn find_tasks(planner: &Planner, object: &str, list: &[Task], find: &Find) {
    let mode = match find.mode.as_str() {
        "droop-only" => Mode::DroopOnly,
        "regrasp-only" => Mode::RegraspOnly,
        _ => Mode::Combined,
    };
    let mut found = 0;
    for t in list {
        let query = PlanQuery {
            mode,
            motion: find.motion,
            max_researches: 60,
            ..task_query(object, t, !find.no_lift)
        };
        let Ok(outcome) = planner.plan(&query) else { continue };
        let plan = &outcome.plan;
        let releases_ok =
            find.releases.is_none_or(|r| if r == 0 { plan.regrasps() == 0 } else { plan.regrasps() >= r });
        if plan.droop_runs() >= find.droop_runs && releases_ok {
            println!("    match {:?}: {}", plan.primitives(), t.describe);
            found += 1;
            if found >= 5 {
                break;
            }
        }
    }
}

/// Plans `tasks` to motion in combined mode (`researches` re-searches each; with
/// `checked`, each plan replayed by the physics check before it is taken, a
/// failure re-searched around, as a server does for a request that asks `verify`)
/// and replays each plan through `repose-verify`: how many planned, passed at the
/// nominal figures, passed at every corner of the sweep.
fn verify_tasks(
    planner: &Planner,
    object: &str,
    tasks: &[Task],
    lifts: bool,
    (researches, checked): (usize, bool),
) -> [usize; 3] {
    let mut counts = [0; 3];
    for (k, t) in tasks.iter().enumerate() {
        let query = PlanQuery { max_researches: researches, motion: true, ..task_query(object, t, lifts) };
        let mut check = |tr: &repose_planner::motion::Trajectory| {
            if checked { crate::verify::physics_check(&planner.cell, object, tr) } else { Ok(()) }
        };
        let outcome = match planner.plan_checked(&query, &mut check) {
            Ok(outcome) => outcome,
            // Why each one fails: what a user of the table asks next.
            Err(e) => {
                eprintln!("  {object} task {k}{}: {e}", if lifts { "" } else { " (no lifts)" });
                continue;
            }
        };
        counts[0] += 1;
        let Ok(replay) = planner.replay(&outcome) else { continue };
        let json = serde_json::to_string(&replay).expect("a replay serialises");
        let report = repose_verify::Replay::parse(&json)
            .and_then(|r| repose_verify::Report::make(&r, &repose_verify::Model::default(), true));
        if let Ok(report) = report {
            if !report.passed() {
                // Keep the failing replay for `repose-server verify` and a viewer.
                let mode = if lifts { "lifts" } else { "no-lifts" };
                let path =
                    std::path::PathBuf::from(format!("out/capability/{object}-{mode}-task{k}.replay.json"));
                let kept = repose_planner::codec::write_atomic(&path, json.as_bytes()).is_ok();
                eprintln!(
                    "    {object} ({mode}) task {k}, {}: {}{}",
                    t.describe,
                    report.verdict(),
                    if kept { format!(" ({})", path.display()) } else { String::new() }
                );
            }
            counts[1] += report.nominal.passed() as usize;
            counts[2] += report.passed() as usize;
        }
    }
    counts
}
