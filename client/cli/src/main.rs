//! `repose`: the command-line client of a repose planning server. It links only
//! the wire contract and the thin client (no planner): every answer comes from a
//! server over Zenoh (`repose-server serve`, or the main job's).
//!
//! Exit codes: 0 success, 2 the server answered with a typed error (no plan,
//! invalid request, …), 3 no server reachable or no reply, 1 anything else.

mod bench;

use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use clap::{Parser, Subcommand};
use repose_client::{Client, ClientError};
use repose_proto::{Mode, PlanRequest, Pose};

#[derive(Parser)]
#[command(name = "repose", version, about = "Client of the repose planning server (Zenoh)")]
struct Cli {
    /// The server's (or a router's) endpoint.
    #[arg(long, global = true, default_value = "tcp/127.0.0.1:7447")]
    connect: String,
    /// A zenoh JSON5 configuration to connect with instead (TLS to a router:
    /// `deploy/client.json5`); `--connect` is then ignored.
    #[arg(long, global = true)]
    zenoh_config: Option<PathBuf>,
    /// The cell to plan in (default: `ur3-2f85`); `objects` and `servers` list
    /// every served cell unless it is given.
    #[arg(long, global = true)]
    cell: Option<String>,
    /// Print results as JSON.
    #[arg(long, global = true)]
    json: bool,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Plan a server-known scenario, or an object from a start to a goal pose.
    Plan {
        #[arg(long, conflicts_with_all = ["start", "goal"])]
        scenario: Option<String>,
        #[arg(long, default_value = "stick")]
        object: String,
        /// Start object pose `X,Y,Z,QW,QX,QY,QZ` (world, object frame).
        #[arg(long, requires = "goal")]
        start: Option<String>,
        #[arg(long, requires = "start")]
        goal: Option<String>,
        /// regrasp-only, droop-only, combined.
        #[arg(long, default_value = "combined")]
        mode: String,
        #[arg(long)]
        no_lift: bool,
        /// Keep an axisymmetric object's roll about its axis as given (by default
        /// any roll is accepted: the same physical state).
        #[arg(long)]
        strict_roll: bool,
        /// Have the server replay the plan in its physics check before answering.
        #[arg(long)]
        verify: bool,
        /// Task level only (no motion, no files).
        #[arg(long)]
        task_only: bool,
        /// Plan at the nominal figures, not over the cell's whole uncertainty box
        /// (the answer says how the plan fares over it).
        #[arg(long)]
        nominal: bool,
        #[arg(long, default_value_t = 30_000)]
        deadline_ms: u32,
        /// Write the replay here.
        #[arg(long)]
        replay: Option<PathBuf>,
        /// Write the URScript here.
        #[arg(long)]
        urscript: Option<PathBuf>,
        /// Write the storyboard and the graph figure (SVG and PNG) into this directory.
        #[arg(long)]
        pictures: Option<PathBuf>,
        /// Write the 3D viewer page (one self-contained HTML file, drawn by the server) here.
        #[arg(long)]
        html: Option<PathBuf>,
    },
    /// The cell's objects, their grasp counts and graph digests.
    Objects,
    /// Have the server make objects' grasp databases and graphs ready (cache,
    /// peer or build), with a progress bar.
    Precompute {
        /// Objects (default: every object of the cell).
        #[arg(long = "object")]
        objects: Vec<String>,
        /// How long to wait for the server, seconds.
        #[arg(long, default_value_t = 1800)]
        timeout_s: u64,
    },
    /// Grasp databases as resources.
    Grasps {
        #[command(subcommand)]
        command: GraspsCommand,
    },
    /// Running servers (liveliness tokens).
    Servers,
    /// Plan queries end to end: latency percentiles and throughput.
    Bench {
        #[arg(long, default_value = "stick-one-transition")]
        scenario: String,
        #[arg(long, default_value_t = 200)]
        queries: usize,
        /// Clients in parallel (each its own session).
        #[arg(long, default_value_t = 4)]
        clients: usize,
        /// Task level only (the graph search; what most queries of a robot program are).
        #[arg(long)]
        task_only: bool,
        /// Instead of plans, send this many random and mutated request payloads to
        /// the plan key and count the answers that are not a typed reply.
        #[arg(long)]
        fuzz: Option<usize>,
        /// Instead of one scenario, cycle through the plan requests of this JSON
        /// file (an array of `PlanRequest`; `repose-server capability
        /// --export-requests FILE` writes seeded random tasks): any pose, not a
        /// scenario's.
        #[arg(long)]
        requests: Option<PathBuf>,
        /// Instead, the scenario's start and goal planned alternately over the JSON
        /// key and the ROS 2 service (`/repose/<cell>/plan_repose`), one at a time:
        /// the two round trips side by side.
        #[arg(long)]
        ros: bool,
        /// The ROS 2 domain for `--ros` (default: `ROS_DOMAIN_ID`, else 0).
        #[arg(long)]
        ros_domain: Option<u32>,
    },
}

#[derive(Subcommand)]
enum GraspsCommand {
    /// Fetch a database and write it to FILE.
    Get {
        object: String,
        file: PathBuf,
        #[arg(long, default_value = "robotiq-2f85")]
        gripper: String,
    },
    /// Upload a database (validated by the server; the graph is rebuilt).
    Put {
        object: String,
        file: PathBuf,
        #[arg(long, default_value = "robotiq-2f85")]
        gripper: String,
    },
    /// Remove an uploaded database (back to the server's own annotation).
    Delete {
        object: String,
        #[arg(long, default_value = "robotiq-2f85")]
        gripper: String,
    },
    /// Every object's database on this cell's server.
    List,
}

fn pose(text: &str) -> Result<Pose> {
    let v: Vec<f64> =
        text.split(',').map(|x| x.trim().parse()).collect::<Result<_, _>>().context("pose numbers")?;
    let [x, y, z, w, a, b, c] = v.as_slice() else { bail!("pose `{text}`: expected X,Y,Z,QW,QX,QY,QZ") };
    Ok(Pose { p: [*x, *y, *z], q: [*w, *a, *b, *c] })
}

fn mode(m: &str) -> Result<Mode> {
    Ok(match m {
        "regrasp-only" => Mode::RegraspOnly,
        "droop-only" => Mode::DroopOnly,
        "combined" => Mode::Combined,
        _ => bail!("unknown mode `{m}` (regrasp-only, droop-only, combined)"),
    })
}

/// Writes `bytes` to `path` through a temporary file beside it and a rename, so
/// that an interrupted write never leaves half a file.
fn write_atomic(path: &std::path::Path, bytes: &[u8]) -> Result<()> {
    let name = path.file_name().with_context(|| format!("{}: not a file path", path.display()))?;
    let tmp = path.with_file_name(format!(".{}.{}.tmp", name.to_string_lossy(), std::process::id()));
    std::fs::write(&tmp, bytes).with_context(|| tmp.display().to_string())?;
    std::fs::rename(&tmp, path).with_context(|| path.display().to_string())
}

/// An SVG the server drew, rasterised here (the client has no planner), with the
/// bundled font.
fn png(svg: &str) -> Result<Vec<u8>> {
    Ok(repose_raster::to_png(svg)?)
}

async fn run(cli: Cli) -> Result<()> {
    let cell = cli.cell.clone().unwrap_or_else(|| DEFAULT_CELL.to_string());
    let client = match &cli.zenoh_config {
        Some(path) => Client::from_config_file(path, &cell).await?,
        None => Client::connect(&cli.connect, &cell).await?,
    };
    match cli.command {
        Command::Plan {
            scenario,
            object,
            start,
            goal,
            mode: m,
            no_lift,
            strict_roll,
            verify,
            task_only,
            nominal,
            deadline_ms,
            replay,
            urscript,
            pictures,
            html,
        } => {
            let mut request = match (scenario, start, goal) {
                (Some(name), _, _) => PlanRequest::scenario(&name),
                (None, Some(s), Some(g)) => PlanRequest::new(&object, pose(&s)?, pose(&g)?, mode(&m)?),
                _ => bail!("give --scenario NAME, or --start and --goal"),
            };
            request.options.lift = !no_lift;
            request.options.strict_roll = strict_roll;
            request.options.verify = verify;
            request.options.motion = !task_only;
            request.options.robust = !nominal;
            request.deadline_ms = deadline_ms;
            request.options.pictures = pictures.is_some();
            request.options.viewer = html.is_some();
            let t = Instant::now();
            let plan = client.plan(&request).await?;
            let rtt = t.elapsed().as_secs_f64() * 1e3;
            if cli.json {
                let mut v = serde_json::to_value(&plan)?;
                v["replay_json"] = serde_json::Value::Null;
                v["urscript"] = serde_json::Value::Null;
                v["viewer_html"] = serde_json::Value::Null;
                println!("{}", serde_json::to_string_pretty(&v)?);
            } else {
                println!(
                    "{} ({}): {:?}, cost {:.1}, {} regrasps, {} droop runs",
                    plan.name, plan.object, plan.mode, plan.cost, plan.regrasps, plan.droop_runs
                );
                let r = &plan.robustness;
                println!(
                    "  {}: margin {:.2} ({}) over the uncertainty box, {} level",
                    if r.robust { "robust" } else { "NOT ROBUST" },
                    r.margin,
                    r.criterion,
                    r.level
                );
                for (i, c) in plan.critical.iter().enumerate() {
                    println!(
                        "  ({}) {:<8} grasp {:<6} object p [{:.3} {:.3} {:.3}]",
                        i + 1,
                        c.primitive,
                        c.grasp.map(|g| g.to_string()).unwrap_or_else(|| "-".into()),
                        c.object.p[0],
                        c.object.p[1],
                        c.object.p[2]
                    );
                }
                println!(
                    "  {} points, {:.1} s of motion; planned in {:.1} ms on the server ({} re-searches), {rtt:.1} ms round trip",
                    plan.points, plan.duration_s, plan.stats.total_ms, plan.stats.researches
                );
                if plan.stats.verified {
                    println!(
                        "  passed the server's physics replay ({:.0} ms of checks)",
                        plan.stats.verify_ms
                    );
                }
            }
            if let Some(path) = replay {
                write_atomic(&path, plan.replay_json.as_bytes())?;
            }
            if let Some(path) = urscript {
                write_atomic(&path, plan.urscript.as_bytes())?;
            }
            if let Some(path) = html {
                write_atomic(&path, plan.viewer_html.as_bytes())?;
                println!(
                    "  wrote the 3D viewer page {} (open it in a browser; it works offline)",
                    path.display()
                );
            }
            if let Some(dir) = pictures {
                std::fs::create_dir_all(&dir)?;
                for (kind, svg) in [("storyboard", &plan.storyboard_svg), ("graph", &plan.graph_svg)] {
                    write_atomic(&dir.join(format!("{}.{kind}.svg", plan.name)), svg.as_bytes())?;
                    write_atomic(&dir.join(format!("{}.{kind}.png", plan.name)), &png(svg)?)?;
                }
                println!("  wrote the storyboard and the graph figure to {}", dir.display());
            }
        }
        Command::Objects => {
            let lists = match &cli.cell {
                Some(_) => vec![client.objects().await?],
                None => {
                    let mut lists = Vec::new();
                    for cell in served_cells(&client, &cell).await? {
                        lists.push(client.objects_in(&cell).await?);
                    }
                    lists
                }
            };
            if cli.json && cli.cell.is_some() {
                println!("{}", serde_json::to_string_pretty(&lists[0])?);
            } else if cli.json {
                println!("{}", serde_json::to_string_pretty(&lists)?);
            }
            for list in lists.iter().filter(|_| !cli.json) {
                for o in &list.objects {
                    println!(
                        "{} / {}: {} grasps ({}), graph {}",
                        list.cell,
                        o.name,
                        o.grasps,
                        if o.uploaded_grasps { "uploaded" } else { "own" },
                        o.graph.as_deref().unwrap_or("not ready")
                    );
                }
            }
        }
        Command::Precompute { objects, timeout_s } => {
            // A bar over the objects, its message the server's latest report;
            // hidden with --json or when stderr is not a terminal.
            let bar = if cli.json {
                indicatif::ProgressBar::hidden()
            } else {
                indicatif::ProgressBar::new(objects.len().max(1) as u64)
            };
            bar.set_style(
                indicatif::ProgressStyle::with_template(
                    "{spinner} [{elapsed_precise}] {bar:30} {pos}/{len} {msg}",
                )
                .expect("a valid template"),
            );
            bar.enable_steady_tick(Duration::from_millis(120));
            let done = client
                .precompute(&objects, Duration::from_secs(timeout_s), |p| {
                    bar.set_length(p.total.max(1) as u64);
                    bar.set_position(p.done as u64);
                    bar.set_message(format!("{}: {} {}", p.object, p.stage, p.detail));
                })
                .await;
            bar.finish_and_clear();
            let done = done?;
            if cli.json {
                println!("{}", serde_json::to_string_pretty(&done)?);
            } else {
                for server in &done {
                    for p in &server.prepared {
                        println!(
                            "{} / {} on {}: {} in {:.2} s; graph {} ({} held nodes, {} edges)",
                            client.cell(),
                            p.object,
                            server.server,
                            p.source,
                            p.seconds,
                            p.graph,
                            p.held_nodes,
                            p.edges
                        );
                    }
                }
            }
        }
        Command::Grasps { command } => match command {
            GraspsCommand::Get { object, file, gripper } => {
                let r = client.grasps(&gripper, &object).await?;
                write_atomic(&file, &r.bytes)?;
                println!(
                    "{gripper}/{object}: {} grasps, digest {}; wrote {}",
                    r.grasps,
                    r.digest,
                    file.display()
                );
            }
            GraspsCommand::Put { object, file, gripper } => {
                let bytes = std::fs::read(&file).with_context(|| file.display().to_string())?;
                let r = client.put_grasps(&gripper, &object, bytes).await?;
                println!(
                    "{gripper}/{object}: {} grasps accepted (digest {}); graph rebuilt",
                    r.grasps, r.digest
                );
            }
            GraspsCommand::Delete { object, gripper } => {
                let r = client.delete_grasps(&gripper, &object).await?;
                println!("{gripper}/{object}: back to the server's own {} grasps", r.grasps);
            }
            GraspsCommand::List => {
                for o in client.objects().await?.objects {
                    println!("{}/{}: {} grasps", o.gripper, o.name, o.grasps);
                }
            }
        },
        Command::Servers => {
            let ids = client.servers().await?;
            let cells = match &cli.cell {
                Some(c) => vec![c.clone()],
                None => served_cells(&client, &cell).await?,
            };
            for cell in cells {
                println!("{cell}:");
                let status = client.server_status_in(&cell).await?;
                for id in ids.iter().filter(|id| id.rsplit_once('-').is_some_and(|(c, _)| c == cell)) {
                    match status.iter().find(|s| &s.id == id) {
                        Some(s) => println!(
                            "  {id}  workers {}  in flight {}  queued {}  served {}",
                            s.workers, s.in_flight, s.queued, s.served
                        ),
                        None => println!("  {id}  (no status answer)"),
                    }
                }
            }
        }
        Command::Bench { fuzz: Some(n), scenario, .. } => bench::fuzz(&client, &scenario, n).await?,
        Command::Bench { requests: Some(file), queries, clients, task_only, fuzz: None, .. } => {
            let text =
                std::fs::read_to_string(&file).with_context(|| format!("reading {}", file.display()))?;
            let mut requests: Vec<PlanRequest> = serde_json::from_str(&text)
                .with_context(|| format!("{}: not a JSON array of PlanRequest", file.display()))?;
            if requests.is_empty() {
                bail!("{}: no requests", file.display());
            }
            for r in &mut requests {
                r.options.motion = !task_only;
            }
            bench::requests(&client, &cli.connect, &cell, requests, queries, clients, task_only).await?;
        }
        Command::Bench { ros: true, scenario, queries, ros_domain, .. } => {
            let env = std::env::var("ROS_DOMAIN_ID").ok();
            let domain = repose_ros::rmw::domain_id(ros_domain, env.as_deref())?;
            bench::json_and_ros(&client, &cell, &scenario, queries, domain).await?
        }
        Command::Bench { scenario, queries, clients, task_only, fuzz: None, requests: None, .. } => {
            bench::scenario(&client, &cli.connect, &cell, &scenario, queries, clients, task_only).await?
        }
    }
    client.close().await?;
    Ok(())
}

fn main() -> std::process::ExitCode {
    // A closed pipe (`repose bench | head`) ends the program quietly, as it does
    // any Unix tool: Rust ignores SIGPIPE, and `println!` would panic instead.
    #[cfg(unix)]
    // SAFETY: restoring the default action of one signal, before any thread starts.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = Cli::parse();
    let rt =
        tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build().expect("runtime");
    match rt.block_on(async { tokio::time::timeout(Duration::from_secs(3600), run(cli)).await }) {
        Ok(Ok(())) => std::process::ExitCode::SUCCESS,
        Ok(Err(e)) => {
            eprintln!("error: {e:#}");
            let code = match e.downcast_ref::<ClientError>() {
                Some(ClientError::Plan(_) | ClientError::Grasp(_)) => 2,
                Some(ClientError::NoReply(..) | ClientError::Zenoh(_)) => 3,
                _ => 1,
            };
            std::process::ExitCode::from(code)
        }
        Err(_) => std::process::ExitCode::from(3),
    }
}

/// The cell a command plans in when `--cell` is not given.
const DEFAULT_CELL: &str = "ur3-2f85";

/// The cells the running servers serve ([`Client::cells`]), or `fallback` when
/// none answers (its listing then says why).
async fn served_cells(client: &Client, fallback: &str) -> Result<Vec<String>> {
    let cells = client.cells().await?;
    Ok(if cells.is_empty() { vec![fallback.to_string()] } else { cells })
}
