//! `repose-server`: the planning server of repose, and its offline tools.
//!
//! `serve` runs the server over Zenoh; `demo` is the main job (a server on
//! loopback and the paper's scenarios through the thin client). The other commands
//! run the planner in process: `report`, `graph`, `grasps`, `plan`, `capability`,
//! `bench`, `fit-capsules`; `verify` replays a plan in an independent physics check.
//! Those live in `repose-tools` (`server/tools`); this crate is the Zenoh server
//! and the command line.

mod answer;
mod load;
mod mainjob;
mod queue;
mod ros;
mod serve;
mod state;
mod wire;

use repose_tools::{bench, capability, demo, fit, graph, grasps, plan, verify};

use std::path::PathBuf;

use anyhow::Result;
use clap::{Args, Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "repose-server",
    version,
    about = "Plan reposing of long, heavy objects by regrasping and constrained drooping"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// Which cell, which object, where outputs go.
#[derive(Args)]
struct Target {
    /// The cell: a built-in one by name (`ur3-2f85`, `ur5-2f85`) or a cell file
    /// (default: the built-in UR3 + 2F-85 cell).
    #[arg(long)]
    cell: Option<PathBuf>,
    /// Object of the cell.
    #[arg(long, default_value = "stick")]
    object: String,
    /// Output directory.
    #[arg(long, default_value = "out")]
    out: PathBuf,
}

#[derive(Subcommand)]
enum Command {
    /// The main job: a server on loopback with the built-in cell, the paper's four
    /// scenarios planned through the client over Zenoh, a summary table, replays and
    /// URScripts under `OUT/plans/`.
    Demo {
        #[arg(long, default_value = "out")]
        out: PathBuf,
    },
    /// Serve plan queries over Zenoh until SIGINT/SIGTERM.
    Serve {
        /// A cell to serve: a built-in one by name (`ur3-2f85`, `ur5-2f85`) or a cell
        /// file; may be given more than once. Default: every built-in cell.
        #[arg(long = "cell")]
        cells: Vec<String>,
        #[command(flatten)]
        settings: serve::ServeSettings,
    },
    /// IK and collision status of top grasps on an object, grasp databases and
    /// placements of every object, the stick's graph and scenarios in process.
    Report {
        #[command(flatten)]
        target: Target,
    },
    /// Build or inspect grasp databases.
    Grasps {
        #[command(subcommand)]
        command: GraspsCommand,
    },
    /// Build the regrasp + drooping graph of an object and write `OUT/graphs/<cell>.<object>.graph`.
    Graph {
        #[command(flatten)]
        target: Target,
    },
    /// Plan a named scenario (`assets/scenarios/NAME.toml`) or a scenario file.
    Plan(plan::PlanArgs),
    /// Solve a seeded set of random tasks per object in each mode and print the
    /// solvable fractions (docs/performance.md, "Capability").
    Capability {
        /// The cell: a built-in one by name (`ur3-2f85`, `ur5-2f85`) or a cell file
        /// (default: the UR3's).
        #[arg(long)]
        cell: Option<String>,
        #[arg(long = "object", default_values_t = ["stick".to_string(), "duckboard".to_string()])]
        objects: Vec<String>,
        #[arg(long, default_value_t = 200)]
        tasks: usize,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Start each task within this many metres of its goal, on the goal's
        /// placement and near its yaw (tasks without a release).
        #[arg(long)]
        near: Option<f64>,
        /// Draw the tasks' positions at these distances from the base, metres
        /// (`LO,HI`; the object's centre of mass, a tilted goal's table contact).
        /// Default: the graph's own band.
        #[arg(long, value_parser = band, value_name = "LO,HI")]
        band: Option<[f64; 2]>,
        /// Also print one task per distinct primitive sequence, and why each task
        /// that does not plan in combined mode fails.
        #[arg(long)]
        examples: bool,
        /// Print tasks whose plan in this mode has at least `--droop-runs` droop runs
        /// (and `--releases` regrasps): how the scenarios were chosen.
        #[arg(long)]
        find: Option<String>,
        #[arg(long, default_value_t = 1)]
        droop_runs: usize,
        #[arg(long)]
        releases: Option<usize>,
        /// With `--find`: forbid lifted transfers.
        #[arg(long)]
        no_lift: bool,
        /// With `--find`: also require the motion level to succeed (with lazy re-search).
        #[arg(long)]
        motion: bool,
        /// Plan the first N tasks to motion (with and without lifts) and replay each
        /// plan through `repose-server verify --sweep`: the verified and robust fractions.
        #[arg(long, default_value_t = 0)]
        verify: usize,
        /// With `--verify`: the re-searches each plan may take around an edge its
        /// motion fails on (a server allows 200).
        #[arg(long, default_value_t = 5)]
        max_researches: usize,
        /// With `--verify`: plan as a server answers a request that asks `verify`:
        /// the physics replay checks each plan before it is taken, and a failure
        /// re-searches around the edge it failed on.
        #[arg(long)]
        checked: bool,
        /// Instead of solving them, write the tasks as a JSON array of plan requests
        /// (`PlanRequest`, combined mode) for `repose bench --requests FILE`.
        #[arg(long)]
        export_requests: Option<PathBuf>,
    },
    /// Replay plans (`repose-replay/1`) in rapier3d, independently of the planner, and
    /// judge them: exit 0 pass, 1 fail, 2 unreadable.
    Verify(verify::VerifyArgs),
    /// Time IK, FK and collision checks on this machine (medians; build with --release).
    Bench,
    /// Fit capsules enclosing a URDF's collision geometry and print them as URDF
    /// `<collision>` elements (one per `FRAME=LINK[,LINK...]` group).
    FitCapsules {
        urdf: PathBuf,
        /// Groups `FRAME=LINK,LINK`: the capsule encloses those links' geometry and
        /// is expressed in FRAME; a trailing `:cylinder` fits a cylinder along FRAME's z instead, `:splitN` N capsules (1-6) that together cover the links' meshes slab by slab (cuts chosen for the least volume), `:cutA/B/…` capsules between cuts at A, B, … metres along the links' long axis. Default: one capsule per link with collision geometry.
        #[arg(long = "group")]
        groups: Vec<String>,
        /// Radius margin added to every capsule, metres.
        #[arg(long, default_value_t = 0.0005)]
        margin: f64,
    },
}

#[derive(Subcommand)]
enum GraspsCommand {
    /// Annotate antipodal grasps on an object and write `OUT/grasps/<cell>.<object>.grasps`.
    Build {
        #[command(flatten)]
        target: Target,
        /// Sampler seed.
        #[arg(long, default_value_t = repose_planner::grasp::AnnotationSettings::default().seed)]
        seed: u64,
        /// Surface points sampled.
        #[arg(long, default_value_t = repose_planner::grasp::AnnotationSettings::default().contact_samples)]
        samples: usize,
        /// Rotation step about the jaw axis, degrees.
        #[arg(long, default_value_t = repose_planner::grasp::AnnotationSettings::default().rotation_step_deg)]
        step: f64,
    },
    /// Print counts, the width histogram and per-rotation counts of a database.
    Inspect { file: PathBuf },
}

fn runtime() -> Result<tokio::runtime::Runtime> {
    Ok(tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build()?)
}

/// `--band LO,HI`: two distances, metres, the first below the second.
fn band(text: &str) -> Result<[f64; 2], String> {
    let bad = || format!("`{text}`: expected LO,HI in metres with 0 <= LO < HI, e.g. 0.30,0.62");
    let (lo, hi) = text.split_once(',').ok_or_else(bad)?;
    let (lo, hi): (f64, f64) = (lo.trim().parse().map_err(|_| bad())?, hi.trim().parse().map_err(|_| bad())?);
    if !(0.0 <= lo && lo < hi && hi.is_finite()) {
        return Err(bad());
    }
    Ok([lo, hi])
}

/// `capability`'s cell: the one named, else the default.
fn capability_cell(name_or_path: Option<&str>) -> Result<repose_planner::Cell> {
    name_or_path.map_or_else(|| Ok(repose_planner::Cell::builtin()), cell_of)
}

/// A built-in cell by name, else a cell file.
fn cell_of(name_or_path: &str) -> Result<repose_planner::Cell> {
    if let Some(cell) = repose_planner::Cell::builtin_named(name_or_path) {
        return Ok(cell);
    }
    let path = std::path::Path::new(name_or_path);
    if !path.exists() {
        let names: Vec<String> = repose_planner::Cell::builtins().into_iter().map(|c| c.spec.name).collect();
        anyhow::bail!("--cell {name_or_path}: no such file, nor a built-in cell ({})", names.join(", "));
    }
    Ok(repose_planner::Cell::load(path)?)
}

fn main() -> std::process::ExitCode {
    // A closed pipe (`repose-server capability | head`) ends the program quietly, as it does
    // any Unix tool: Rust ignores SIGPIPE, and `println!` would panic instead.
    #[cfg(unix)]
    // SAFETY: restoring the default action of one signal, before any thread starts.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    zenoh::init_log_from_env_or("error");
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Verify(args) => return verify::run(&args),
        Command::Demo { out } => runtime().and_then(|rt| rt.block_on(mainjob::run(&out))),
        Command::Serve { cells, settings } => (|| {
            let cells = if cells.is_empty() {
                repose_planner::Cell::builtins()
            } else {
                cells.iter().map(|c| cell_of(c)).collect::<Result<_>>()?
            };
            runtime()?.block_on(serve::run(cells, &settings))
        })(),
        Command::Report { target: Target { cell, object, out } } => demo::run(cell.as_deref(), &object, &out),
        Command::Bench => bench::run(),
        Command::Capability {
            cell, objects, tasks, seed, near, band, export_requests: Some(file), ..
        } => {
            let sampling = capability::Sampling { n: tasks, seed, near, band };
            capability_cell(cell.as_deref())
                .and_then(|cell| capability::export_requests(&cell, &objects, &sampling, &file))
        }
        Command::Capability {
            cell,
            objects,
            tasks,
            seed,
            near,
            band,
            examples,
            find,
            droop_runs,
            releases,
            no_lift,
            motion,
            verify,
            max_researches,
            checked,
            export_requests: None,
        } => capability_cell(cell.as_deref()).and_then(|cell| {
            capability::run(
                &cell,
                &objects,
                &capability::Sampling { n: tasks, seed, near, band },
                examples,
                find.map(|mode| capability::Find { mode, no_lift, droop_runs, releases, motion }),
                (verify, max_researches, checked),
            )
        }),
        Command::Plan(args) => plan::run(&args),
        Command::Graph { target: Target { cell, object, out } } => graph::run(cell.as_deref(), &object, &out),
        Command::Grasps {
            command: GraspsCommand::Build { target: Target { cell, object, out }, seed, samples, step },
        } => {
            let settings = repose_planner::grasp::AnnotationSettings {
                seed,
                contact_samples: samples,
                rotation_step_deg: step,
                ..Default::default()
            };
            grasps::run_build(cell.as_deref(), &object, &settings, &out)
        }
        Command::Grasps { command: GraspsCommand::Inspect { file } } => grasps::run_inspect(&file),
        Command::FitCapsules { urdf, groups, margin } => fit::fit_capsules(&urdf, &groups, margin),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            // The chain of contexts on one line: what failed, and why.
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
