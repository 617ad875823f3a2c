//! `repose`: the command-line client of a repose planning server. It links only
//! the wire contract and the thin client (no planner): every answer comes from a
//! server over Zenoh (`repose-server serve`, or the main job's).
//!
//! Exit codes: 0 success, 2 the server answered with a typed error (no plan,
//! invalid request, …), 3 no server reachable or no reply, 1 anything else.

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
    /// The cell to plan in.
    #[arg(long, global = true, default_value = "ur3-2f85")]
    cell: String,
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

fn percentile(sorted: &[f64], p: f64) -> f64 {
    sorted[((sorted.len() as f64 - 1.0) * p).round() as usize]
}

async fn run(cli: Cli) -> Result<()> {
    let client = match &cli.zenoh_config {
        Some(path) => Client::from_config_file(path, &cli.cell).await?,
        None => Client::connect(&cli.connect, &cli.cell).await?,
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
            let list = client.objects().await?;
            if cli.json {
                println!("{}", serde_json::to_string_pretty(&list)?);
            } else {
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
            let status = client.server_status().await?;
            for id in client.servers().await? {
                match status.iter().find(|s| s.id == id) {
                    Some(s) => println!(
                        "{id}  workers {}  in flight {}  queued {}  served {}",
                        s.workers, s.in_flight, s.queued, s.served
                    ),
                    None => println!("{id}  (another cell)"),
                }
            }
        }
        Command::Bench { fuzz: Some(n), scenario, .. } => fuzz_bench(&client, &scenario, n).await?,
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
            requests_bench(&client, &cli.connect, &cli.cell, requests, queries, clients, task_only).await?;
        }
        Command::Bench { scenario, queries, clients, task_only, fuzz: None, requests: None } => {
            // Warm: one query first.
            let mut request = PlanRequest::scenario(&scenario);
            request.options.motion = !task_only;
            client.plan(&request).await?;
            let per = queries.div_ceil(clients);
            let before = client.server_status().await?;
            let t = Instant::now();
            let mut tasks = Vec::new();
            for _ in 0..clients {
                let (endpoint, cell, request) = (cli.connect.clone(), cli.cell.clone(), request.clone());
                tasks.push(tokio::spawn(async move {
                    let c = Client::connect(&endpoint, &cell).await?;
                    let mut times = Vec::new();
                    for _ in 0..per {
                        let t = Instant::now();
                        c.plan(&request).await?;
                        times.push(t.elapsed().as_secs_f64() * 1e3);
                    }
                    Ok::<_, ClientError>((times, c.resent()))
                }));
            }
            let (mut times, mut resent) = (Vec::new(), 0);
            for task in tasks {
                let (t, r) = task.await??;
                times.extend(t);
                resent += r;
            }
            let wall = t.elapsed().as_secs_f64();
            times.sort_by(f64::total_cmp);
            println!(
                "{scenario} ({}): {} queries from {clients} clients: p50 {:.2} ms, p99 {:.2} ms, {:.0} plans/s",
                if task_only { "task level" } else { "task + motion" },
                times.len(),
                percentile(&times, 0.5),
                percentile(&times, 0.99),
                times.len() as f64 / wall
            );
            // Who computed them: each query once, shared by load.
            let after = client.server_status().await?;
            let split: Vec<String> = after
                .iter()
                .map(|s| {
                    let was = before.iter().find(|b| b.id == s.id).map_or(0, |b| b.served);
                    format!("{} {}", s.id, s.served - was)
                })
                .collect();
            // A query asked again (its server gone, busy or silent) may have been
            // computed twice: the served counts then exceed the queries by up to this.
            println!("served by: {} (asked again: {resent})", split.join(", "));
            // Memory before and after: a soak is this with a million queries.
            for s in &after {
                let was = before.iter().find(|b| b.id == s.id).map_or(0, |b| b.rss_bytes);
                println!("  {} RSS {:.1} → {:.1} MB", s.id, was as f64 / 1e6, s.rss_bytes as f64 / 1e6);
            }
        }
    }
    client.close().await?;
    Ok(())
}

/// `repose bench --requests FILE`: every client cycles through the requests (client
/// `k` starting at the `k`-th), each request once per pass. A typed answer such as
/// `NoPath` is an answer too: the percentiles are given over all answers and over
/// the plans alone, and the errors are counted by kind.
async fn requests_bench(
    client: &Client,
    endpoint: &str,
    cell: &str,
    requests: Vec<PlanRequest>,
    queries: usize,
    clients: usize,
    task_only: bool,
) -> Result<()> {
    // Warm: every request once (the first connection of each object's graph).
    for r in &requests {
        let _ = client.plan(r).await;
    }
    let requests = std::sync::Arc::new(requests);
    let per = queries.div_ceil(clients);
    let t = Instant::now();
    let mut tasks = Vec::new();
    for k in 0..clients {
        let (endpoint, cell, requests) = (endpoint.to_string(), cell.to_string(), requests.clone());
        tasks.push(tokio::spawn(async move {
            let c = Client::connect(&endpoint, &cell).await?;
            let mut out = Vec::new();
            for i in 0..per {
                let request = &requests[(k + i * clients) % requests.len()];
                let t = Instant::now();
                let (answer, stats) = match c.plan(request).await {
                    Ok(plan) => (None, Some(plan.stats)),
                    Err(ClientError::Plan(e)) => (Some(e.kind()), None),
                    Err(e) => return Err(e),
                };
                out.push((t.elapsed().as_secs_f64() * 1e3, answer, stats));
            }
            Ok::<_, ClientError>((out, c.resent()))
        }));
    }
    let (mut answers, mut resent) = (Vec::new(), 0);
    for task in tasks {
        let (a, r) = task.await??;
        answers.extend(a);
        resent += r;
    }
    let wall = t.elapsed().as_secs_f64();
    let mut all: Vec<f64> = answers.iter().map(|a| a.0).collect();
    let mut planned: Vec<f64> = answers.iter().filter(|a| a.1.is_none()).map(|a| a.0).collect();
    all.sort_by(f64::total_cmp);
    planned.sort_by(f64::total_cmp);
    let mut kinds = std::collections::BTreeMap::<&str, usize>::new();
    for (_, kind, _) in &answers {
        *kinds.entry(kind.unwrap_or("planned")).or_default() += 1;
    }
    println!(
        "{} requests ({}): {} queries from {clients} clients: p50 {:.2} ms, p99 {:.2} ms, {:.0} answers/s",
        requests.len(),
        if task_only { "task level" } else { "task + motion" },
        all.len(),
        percentile(&all, 0.5),
        percentile(&all, 0.99),
        all.len() as f64 / wall
    );
    if !planned.is_empty() {
        // Where a plan's time went, by the server's own clock.
        let median = |f: fn(&repose_proto::PlanStats) -> f64| {
            let mut v: Vec<f64> = answers.iter().filter_map(|a| a.2.as_ref().map(f)).collect();
            v.sort_by(f64::total_cmp);
            percentile(&v, 0.5)
        };
        println!(
            "  planned {} of {}: p50 {:.2} ms, p99 {:.2} ms; server medians: connect {:.2}, search {:.2}, motion {:.2}, all {:.2} ms",
            planned.len(),
            all.len(),
            percentile(&planned, 0.5),
            percentile(&planned, 0.99),
            median(|s| s.connect_ms),
            median(|s| s.search_ms),
            median(|s| s.motion_ms),
            median(|s| s.total_ms),
        );
        // The rest of each answer's time: Zenoh both ways, the codec, the
        // client, and the worker's hand-over (the server's clock stops before
        // the reply is encoded).
        let mut outside: Vec<f64> =
            answers.iter().filter_map(|a| a.2.as_ref().map(|s| a.0 - s.total_ms)).collect();
        outside.sort_by(f64::total_cmp);
        println!(
            "  outside the planner (client's time less the server's): p50 {:.2} ms, p90 {:.2} ms",
            percentile(&outside, 0.5),
            percentile(&outside, 0.9)
        );
    }
    let kinds: Vec<String> = kinds.iter().map(|(k, n)| format!("{k} {n}")).collect();
    println!("  answers: {}", kinds.join(", "));
    println!("  asked again (another server, or any): {resent}");
    Ok(())
}

/// `repose bench --fuzz N`: N payloads (a third random bytes, the rest a valid
/// request with one to five bytes flipped, inserted, removed or cut) to the plan
/// key; every one must come back a typed reply, and the server must keep serving.
async fn fuzz_bench(client: &Client, scenario: &str, n: usize) -> Result<()> {
    let mut request = PlanRequest::scenario(scenario);
    request.options.motion = false;
    let valid = repose_proto::codec::encode(&request);
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    let (t, mut untyped, mut errors) = (Instant::now(), 0usize, 0usize);
    for _ in 0..n {
        let mut bytes = valid.clone();
        if next() % 3 == 0 {
            bytes = (0..next() % 300).map(|_| next() as u8).collect();
        } else {
            for _ in 0..1 + next() % 5 {
                if bytes.is_empty() {
                    break;
                }
                let i = (next() as usize) % bytes.len();
                match next() % 4 {
                    0 => bytes[i] ^= (next() as u8) | 1,
                    1 => bytes.insert(i, next() as u8),
                    2 => {
                        bytes.remove(i);
                    }
                    _ => bytes.truncate(i),
                }
            }
        }
        match client.plan_raw(bytes).await {
            Ok(Ok(_)) => {}
            Ok(Err(_)) => errors += 1,
            Err(_) => untyped += 1,
        }
    }
    client.plan(&request).await?;
    println!(
        "fuzz: {n} payloads in {:.1} s: {errors} typed errors, {} plans, {untyped} untyped or missing answers; a valid query answered after",
        t.elapsed().as_secs_f64(),
        n - errors - untyped
    );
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
