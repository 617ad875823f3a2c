//! `repose plan`: solve a named scenario, a scenario file, or a start/goal given on
//! the command line with the task and motion levels in process; print the critical
//! poses and the motion, write the replay and the URScript.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use repose_planner::graph::{Mode, Plan};
use repose_planner::motion::Trajectory;
use repose_planner::scenario::{Expect, ModeName, Scenario, TablePose};
use repose_planner::{Cell, Planner};

#[derive(clap::Args, Debug)]
pub struct PlanArgs {
    /// A built-in scenario name or a scenario file (`.toml`).
    #[arg(long, conflicts_with_all = ["start", "goal"])]
    scenario: Option<String>,
    /// With `--start`/`--goal`: the object to move.
    #[arg(long, default_value = "stick")]
    object: String,
    /// Start resting pose `PLACEMENT,X,Y,YAW_DEG`.
    #[arg(long, requires = "goal")]
    start: Option<String>,
    /// Goal pose `PLACEMENT,X,Y,YAW_DEG[,PITCH_DEG]` (with a pitch: tilted, its −x end
    /// on the table at X, Y).
    #[arg(long, requires = "start")]
    goal: Option<String>,
    /// regrasp-only, droop-only or combined (default: the scenario's; combined).
    #[arg(long)]
    mode: Option<String>,
    /// Forbid lifted transfers (with `--start`/`--goal`).
    #[arg(long)]
    no_lift: bool,
    /// Keep an axisymmetric object's roll about its axis as given (with
    /// `--start`/`--goal`; by default any roll is the same state).
    #[arg(long)]
    strict_roll: bool,
    /// Write the replay (`repose-replay/1` JSON) here (default: OUT/plans/NAME.replay.json).
    #[arg(long)]
    replay: Option<PathBuf>,
    /// Write the URScript here (default: OUT/plans/NAME.script).
    #[arg(long)]
    urscript: Option<PathBuf>,
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// Task level only: no motion, no files.
    #[arg(long)]
    task_only: bool,
    /// Also draw the storyboard and the graph figure (SVG and PNG) into this directory.
    #[arg(long)]
    pictures: Option<PathBuf>,
    /// Also write the 3D viewer page (one self-contained HTML file) here.
    #[arg(long)]
    html: Option<PathBuf>,
}

fn table_pose(text: &str, tilted_ok: bool) -> Result<TablePose> {
    let v: Vec<f64> = text
        .split(',')
        .map(|x| x.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .with_context(|| format!("pose `{text}`: expected numbers separated by commas"))?;
    match v.as_slice() {
        [p, x, y, yaw] => {
            Ok(TablePose { placement: *p as usize, x: *x, y: *y, yaw_deg: *yaw, pitch_deg: None })
        }
        [p, x, y, yaw, pitch] if tilted_ok => {
            Ok(TablePose { placement: *p as usize, x: *x, y: *y, yaw_deg: *yaw, pitch_deg: Some(*pitch) })
        }
        _ => bail!(
            "pose `{text}`: expected PLACEMENT,X,Y,YAW_DEG{}",
            if tilted_ok { "[,PITCH_DEG]" } else { "" }
        ),
    }
}

pub fn describe(plan: &Plan) -> String {
    let mut lines = vec![format!(
        "{:?}: cost {:.1}, {} steps, {} regrasps; primitives {:?}",
        plan.mode,
        plan.cost,
        plan.steps.len(),
        plan.regrasps(),
        plan.primitives()
    )];
    for (i, s) in plan.critical().iter().enumerate() {
        lines.push(format!(
            "  ({}) {:<8} grasp {:<6} object p [{:.3} {:.3} {:.3}] q [{:.3} {:.3} {:.3} {:.3}]",
            i + 1,
            s.primitive.map(|p| format!("{p:?}")).unwrap_or_else(|| "start".into()),
            s.grasp.map(|g| g.to_string()).unwrap_or_else(|| "-".into()),
            s.object.p[0],
            s.object.p[1],
            s.object.p[2],
            s.object.q[0],
            s.object.q[1],
            s.object.q[2],
            s.object.q[3]
        ));
    }
    lines.join("\n")
}

fn describe_motion(t: &Trajectory) -> String {
    let sum = |v: &[f64]| v.iter().sum::<f64>() * 1e3;
    let max = |v: &[f64]| v.iter().copied().fold(0.0, f64::max) * 1e3;
    format!(
        "  motion: {} points, {:.1} s; {} Cartesian segments ({:.1} ms, longest {:.1} ms), {} transits ({:.1} ms, longest {:.1} ms)",
        t.points.len(),
        t.duration(),
        t.cartesian_seconds.len(),
        sum(&t.cartesian_seconds),
        max(&t.cartesian_seconds),
        t.transit_seconds.len(),
        sum(&t.transit_seconds),
        max(&t.transit_seconds),
    )
}

pub fn run(args: &PlanArgs) -> Result<()> {
    let scenario = match (&args.scenario, &args.start, &args.goal) {
        (Some(name), _, _) => Scenario::load(name)?,
        (None, Some(start), Some(goal)) => Scenario {
            name: "command-line".into(),
            object: args.object.clone(),
            mode: ModeName::Combined,
            why: format!("{} from {start} to {goal}", args.object),
            start: table_pose(start, false)?,
            goal: table_pose(goal, true)?,
            obstacles: Vec::new(),
            lift: !args.no_lift,
            strict_roll: args.strict_roll,
            expect: Expect { droop_runs: 0, releases: 0, slide_first: false, only_combined: false },
        },
        _ => bail!("give --scenario NAME, or --start and --goal"),
    };
    let planner = Planner::new(scenario.cell(&Cell::builtin()))?;
    let mode = match args.mode.as_deref() {
        None => scenario.mode.into(),
        Some("regrasp-only") => Mode::RegraspOnly,
        Some("droop-only") => Mode::DroopOnly,
        Some("combined") => Mode::Combined,
        Some(other) => bail!("unknown mode `{other}` (regrasp-only, droop-only, combined)"),
    };
    let prepared = crate::graph::prepare(&planner, &scenario.object)?;
    planner.install(prepared);
    println!("{}: {}", scenario.name, scenario.why);
    if args.task_only {
        let mut query = planner.scenario_query(&scenario)?;
        (query.mode, query.motion) = (mode, false);
        let t = Instant::now();
        let outcome = planner.plan(&query).with_context(|| format!("scenario {}", scenario.name))?;
        println!("{}", describe(&outcome.plan));
        println!("  searched in {:.1} ms", t.elapsed().as_secs_f64() * 1e3);
        return Ok(());
    }
    let dir = args.out.join("plans");
    let replay = args.replay.clone().unwrap_or_else(|| dir.join(format!("{}.replay.json", scenario.name)));
    let script = args.urscript.clone().unwrap_or_else(|| dir.join(format!("{}.script", scenario.name)));
    let outputs = Outputs {
        replay: &replay,
        script: &script,
        pictures: args.pictures.as_deref(),
        html: args.html.as_deref(),
    };
    solve_and_write(&planner, &scenario, mode, &outputs)
}

/// Writes `NAME.storyboard.{svg,png}` and `NAME.graph.{svg,png}` into `dir`.
pub fn write_pictures(dir: &std::path::Path, name: &str, storyboard: &str, graph: &str) -> Result<()> {
    use repose_planner::export::pictures::to_png;
    for (kind, svg) in [("storyboard", storyboard), ("graph", graph)] {
        if svg.is_empty() {
            continue;
        }
        repose_planner::codec::write_atomic(&dir.join(format!("{name}.{kind}.svg")), svg.as_bytes())?;
        repose_planner::codec::write_atomic(&dir.join(format!("{name}.{kind}.png")), &to_png(svg)?)?;
    }
    Ok(())
}

/// Where a plan's files go: the replay and URScript always, the pictures (a
/// directory) and the viewer page when given.
pub struct Outputs<'a> {
    pub replay: &'a std::path::Path,
    pub script: &'a std::path::Path,
    pub pictures: Option<&'a std::path::Path>,
    pub html: Option<&'a std::path::Path>,
}

/// Task and motion level for `scenario` on the planner's prepared object (lazy
/// re-search over rejected edges), the sequence and motion printed, the files of
/// `out` written.
pub fn solve_and_write(planner: &Planner, scenario: &Scenario, mode: Mode, out: &Outputs) -> Result<()> {
    let mut query = planner.scenario_query(scenario)?;
    query.mode = mode;
    let t = Instant::now();
    let outcome = planner.plan(&query).with_context(|| format!("scenario {}", scenario.name))?;
    let trajectory = outcome.motion()?;
    println!("{}", describe(&outcome.plan));
    println!("{}", describe_motion(trajectory));
    println!("  planned in {:.1} ms (connect, search, motion)", t.elapsed().as_secs_f64() * 1e3);
    let replay = planner.replay(&outcome)?;
    replay.write(&planner.cell, out.replay)?;
    let script = planner.urscript(
        &outcome,
        &format!("{} ({}): {:?}", scenario.name, scenario.why, outcome.plan.primitives()),
    )?;
    repose_planner::codec::write_atomic(out.script, script.as_bytes())?;
    println!("  wrote {} and {}", out.replay.display(), out.script.display());
    if let Some(dir) = out.pictures {
        let (board, graph) = planner.pictures(&outcome, &scenario.name);
        write_pictures(dir, &scenario.name, &board, &graph)?;
        println!("  wrote the storyboard and the graph figure to {}", dir.display());
    }
    if let Some(path) = out.html {
        let page = planner.viewer(&outcome, &replay, &scenario.name)?;
        repose_planner::codec::write_atomic(path, page.as_bytes())?;
        println!("  wrote the 3D viewer page {}", path.display());
    }
    Ok(())
}
