//! The service layer: a Zenoh session, the queryables of [`repose_proto::keys`],
//! planning on worker threads behind a bounded queue, graceful shutdown.
//!
//! Planning never runs on the async executor: a plan query is decoded and checked
//! in the queryable's callback and put on a bounded queue (full → `ServerBusy`);
//! a worker thread plans and replies to the query itself. (Through a channel to an
//! async task and a oneshot back, each query crossed two threads more: about
//! 0.1 ms of a 0.4 ms round trip.) Bad bytes get a typed error and the server
//! keeps serving.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::mpsc::{SyncSender, sync_channel};
use std::time::Duration;

use anyhow::{Context, Result};
use repose_proto::{
    GraspError, GraspReply, GraspResource, ObjectInfo, ObjectList, PlanError, PrecomputeReply,
    PrecomputeRequest, Precomputed, Prepared, Progress, codec, keys,
};

use crate::queue::{Face, Job, Places, plan_callback, work};
use crate::state::{CellState, Source};
use crate::wire;

/// Server settings: the `serve` command's flags.
#[derive(Debug, Clone, clap::Args)]
pub struct ServeSettings {
    /// A zenoh JSON5 configuration (default: peer mode, listening on `--listen`).
    #[arg(long)]
    pub zenoh_config: Option<PathBuf>,
    /// With the default configuration: the loopback endpoint to listen on.
    #[arg(long, default_value = "tcp/127.0.0.1:7447")]
    pub listen: String,
    /// With the default configuration: peers to connect to (other servers sharing
    /// graphs, or a router).
    #[arg(long = "peer")]
    pub peers: Vec<String>,
    /// Content-addressed cache of grasp databases and graphs.
    #[arg(long, default_value = "out/cache")]
    pub cache: PathBuf,
    #[arg(long, default_value_t = 2)]
    pub workers: usize,
    /// Requests waiting beyond the workers; more get `ServerBusy`.
    #[arg(long, default_value_t = 64)]
    pub queue: usize,
    /// Objects to prepare at start (default: every object of the cell).
    #[arg(long = "object")]
    pub objects: Vec<String>,
    /// Replay every plan in the independent physics check before answering; a
    /// failing plan is re-searched around its failing edge, else `MotionFailed`.
    #[arg(long)]
    pub verify: bool,
    /// Caps on what a request may ask or send.
    #[command(flatten)]
    pub limits: Limits,
    /// The ROS 2 domain of the `PlanRepose` service (default: `ROS_DOMAIN_ID`, else 0).
    #[arg(long)]
    pub ros_domain: Option<u32>,
    /// Leave out the ROS 2 service (rmw_zenoh's `/repose/<cell>/plan_repose`).
    #[arg(long = "no-ros2")]
    pub no_ros2: bool,
}

/// What a request may ask of this server, and how big it may be: beyond them the
/// answer is a typed error (`TooLarge`) or the request is held to the cap.
#[derive(Debug, Clone, Copy, clap::Args)]
pub struct Limits {
    /// Largest plan or precompute request, bytes (1 MB: a plan request is ~200
    /// bytes); larger gets `TooLarge`.
    #[arg(long = "max-request-bytes", default_value_t = 1 << 20)]
    pub request_bytes: usize,
    /// Largest grasp database upload, bytes (the stick's 4,268 grasps are ~0.6 MB).
    #[arg(long = "max-upload-bytes", default_value_t = 64 << 20)]
    pub upload_bytes: usize,
    /// Re-searches one plan may take, whatever the request asks.
    #[arg(long, default_value_t = 200)]
    pub max_researches: u32,
    /// The longest deadline honoured, ms.
    #[arg(long, default_value_t = 600_000)]
    pub max_deadline_ms: u32,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            request_bytes: 1 << 20,
            upload_bytes: 64 << 20,
            max_researches: 200,
            max_deadline_ms: 600_000,
        }
    }
}

impl Default for ServeSettings {
    fn default() -> Self {
        ServeSettings {
            zenoh_config: None,
            listen: "tcp/127.0.0.1:7447".into(),
            peers: Vec::new(),
            cache: PathBuf::from("out/cache"),
            workers: 2,
            queue: 64,
            objects: Vec::new(),
            verify: false,
            limits: Limits::default(),
            ros_domain: None,
            no_ros2: false,
        }
    }
}

/// The zenoh configuration: the file's, or peer mode listening on `listen` only,
/// multicast scouting off (it opens silently otherwise).
pub fn zenoh_config(s: &ServeSettings) -> Result<zenoh::Config> {
    if let Some(path) = &s.zenoh_config {
        return zenoh::Config::from_file(path).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()));
    }
    let mut c = zenoh::Config::default();
    let e = |e: Box<dyn std::error::Error + Send + Sync>| anyhow::anyhow!("zenoh config: {e}");
    c.insert_json5("mode", "\"peer\"").map_err(e)?;
    c.insert_json5("listen/endpoints", &format!("[\"{}\"]", s.listen)).map_err(e)?;
    c.insert_json5("scouting/multicast/enabled", "false").map_err(e)?;
    if !s.peers.is_empty() {
        let list: Vec<String> = s.peers.iter().map(|p| format!("\"{p}\"")).collect();
        c.insert_json5("connect/endpoints", &format!("[{}]", list.join(","))).map_err(e)?;
    }
    // Replies of a megabyte: see `large_messages`.
    repose_client::large_messages(&mut c).map_err(|e| anyhow::anyhow!("zenoh config: {e}"))?;
    Ok(c)
}

/// A running server.
pub struct Server {
    pub cell: Arc<CellState>,
    session: zenoh::Session,
    jobs: SyncSender<Job>,
    /// The plan queryables (shared and own): undeclared when dropped.
    plans: Vec<zenoh::query::Queryable<()>>,
    /// The ROS 2 service, unless `--no-ros2`.
    pub ros: Option<crate::ros::RosService>,
    /// The liveliness token `repose/servers/<id>`, held while serving.
    _alive: zenoh::liveliness::LivelinessToken,
    workers: Vec<std::thread::JoinHandle<()>>,
}

impl Server {
    /// Serves `cell` on `session`, the `index`-th cell of this process: prepares
    /// the objects (cache → peers → build, with progress published) and declares
    /// the queryables. Only the first serves the cache's graphs (all cells share
    /// the cache) and each cell is its own ROS 2 node.
    pub async fn start_on(
        session: zenoh::Session,
        cell: repose_planner::Cell,
        s: &ServeSettings,
        index: u32,
    ) -> Result<Server> {
        let mut cell = CellState::new(cell, &s.cache)?;
        cell.verify_all = s.verify;
        cell.max_researches = s.limits.max_researches;
        cell.max_deadline_ms = s.limits.max_deadline_ms;
        let cell = Arc::new(cell);
        let name = cell.name().to_string();
        // Unique across machines: the Zenoh session's id.
        let id = format!("{name}-{}", session.zid());
        let load = Arc::new(crate::load::Load::default());
        // Serve graphs (ours, from the cache) before preparing, so peers starting
        // at the same time can fetch from us.
        if index == 0 {
            let graphs =
                session.declare_queryable(format!("{}/graphs/*", keys::ROOT)).await.map_err(anyhow_z)?;
            let c = cell.clone();
            tokio::spawn(async move {
                while let Ok(q) = graphs.recv_async().await {
                    let digest = q.key_expr().as_str().rsplit('/').next().unwrap_or("").to_string();
                    let path = c.graph_path(&digest);
                    let bytes =
                        tokio::task::spawn_blocking(move || std::fs::read(path).ok()).await.ok().flatten();
                    if let Some(b) = bytes {
                        let _ = q.reply(q.key_expr().clone(), b).await;
                    }
                }
            });
        }
        // `--object`s name objects of any of the served cells: this cell's among them.
        let known: Vec<String> = cell.cell().spec.objects.iter().map(|o| o.name.clone()).collect();
        let objects: Vec<String> = if s.objects.is_empty() {
            known
        } else {
            s.objects.iter().filter(|o| known.contains(o)).cloned().collect()
        };
        prepare_objects(&cell, &session, &id, &objects, false).await?;

        // Workers.
        let places = Arc::new(Places::new(s.workers.max(1), s.queue));
        // Room for every place: a send that took one never finds the channel full.
        let (tx, rx) = sync_channel::<Job>(places.capacity);
        let rx = Arc::new(std::sync::Mutex::new(rx));
        let workers = (0..s.workers.max(1))
            .map(|i| {
                let (rx, c, load, places) = (rx.clone(), cell.clone(), load.clone(), places.clone());
                std::thread::Builder::new()
                    .name(format!("repose-worker-{i}"))
                    .spawn(move || work(&rx, &places, &c, &load))
                    .expect("spawn a worker")
            })
            .collect();

        // Plan queries: on the shared key (complete: one server takes each) and on
        // this server's own, which clients choose by load (see `crate::load`).
        let callback = |face| {
            let runtime = tokio::runtime::Handle::current();
            plan_callback(face, tx.clone(), places.clone(), s.limits.request_bytes, load.clone(), runtime)
        };
        let plans = vec![
            session
                .declare_queryable(keys::plan(&name))
                .complete(true)
                .callback(callback(Face::Wire))
                .await
                .map_err(anyhow_z)?,
            session
                .declare_queryable(keys::server_plan(&name, &id))
                .callback(callback(Face::Wire))
                .await
                .map_err(anyhow_z)?,
        ];
        crate::load::announce(&session, load.clone(), &id, &name, s.workers.max(1)).await?;

        // Precompute: objects made ready on request, one request at a time.
        let precompute = session.declare_queryable(keys::precompute(&name)).await.map_err(anyhow_z)?;
        let (c, sess, me, limit) = (cell.clone(), session.clone(), id.clone(), s.limits.request_bytes);
        tokio::spawn(async move {
            let lock = Arc::new(tokio::sync::Mutex::new(()));
            while let Ok(q) = precompute.recv_async().await {
                let (c, sess, lock, me) = (c.clone(), sess.clone(), lock.clone(), me.clone());
                tokio::spawn(async move {
                    let format = wire::format_of(&q);
                    let bytes = q.payload().map(|p| p.to_bytes().into_owned()).unwrap_or_default();
                    let reply = if bytes.len() > limit {
                        Err(PlanError::TooLarge { bytes: bytes.len() as u64, limit: limit as u64 })
                    } else {
                        precompute_reply(&c, &sess, &me, &lock, format, &bytes).await
                    };
                    wire::reply(&q, q.key_expr().clone(), format, &reply).await;
                });
            }
        });

        // Objects.
        let listing = session.declare_queryable(keys::objects(&name)).await.map_err(anyhow_z)?;
        let c = cell.clone();
        tokio::spawn(async move {
            while let Ok(q) = listing.recv_async().await {
                let list = object_list(&c);
                wire::reply(&q, q.key_expr().clone(), wire::format_of(&q), &list).await;
            }
        });

        let upload_limit = s.limits.upload_bytes;
        // Grasp databases: reads on `repose/grasps/…`, writes (put, delete) on
        // `repose/admin/grasps/…`, so that an ACL can grant them apart.
        for writes in [false, true] {
            let key = if writes {
                keys::admin_grasps(cell.gripper(), "*")
            } else {
                keys::grasps(cell.gripper(), "*")
            };
            let grasps = session.declare_queryable(key).await.map_err(anyhow_z)?;
            let (c, sess) = (cell.clone(), session.clone());
            tokio::spawn(async move {
                while let Ok(q) = grasps.recv_async().await {
                    let object = q.key_expr().as_str().rsplit('/').next().unwrap_or("").to_string();
                    let op = q.parameters().get("op").unwrap_or(if writes { "" } else { "get" }).to_string();
                    let payload = q.payload().map(|p| p.to_bytes().into_owned());
                    let (c, sess) = (c.clone(), sess.clone());
                    let size = payload.as_ref().map_or(0, Vec::len);
                    let reply: GraspReply = if size > upload_limit {
                        Err(GraspError::TooLarge { bytes: size as u64, limit: upload_limit as u64 })
                    } else if writes == (op == "get") {
                        Err(GraspError::Other(if writes {
                            format!("`{op}` is not a write (put, delete); reads go to repose/grasps/…")
                        } else {
                            format!(
                                "`{op}` is a write: it goes to {}",
                                keys::admin_grasps(c.gripper(), &object)
                            )
                        }))
                    } else {
                        tokio::task::spawn_blocking(move || grasp_op(&c, &sess, &object, &op, payload))
                            .await
                            .unwrap_or_else(|e| Err(GraspError::Other(e.to_string())))
                    };
                    wire::reply(&q, q.key_expr().clone(), wire::format_of(&q), &reply).await;
                }
            });
        }

        let ros = if s.no_ros2 {
            None
        } else {
            let env = std::env::var("ROS_DOMAIN_ID").ok();
            let domain = repose_ros::rmw::domain_id(s.ros_domain, env.as_deref())?;
            Some(crate::ros::declare(&session, &name, domain, index, || callback(Face::Ros)).await?)
        };
        let token = session.liveliness().declare_token(keys::server(&id)).await.map_err(anyhow_z)?;
        tracing::info!("{name}: serving as {id}");
        Ok(Server { cell, session, jobs: tx, plans, ros, workers, _alive: token })
    }

    /// Stops taking queries (token, queryables, the ROS 2 service go); what is
    /// left to let finish: the session, the queue's sender and the workers.
    fn stop_taking(self) -> (zenoh::Session, SyncSender<Job>, Vec<std::thread::JoinHandle<()>>) {
        let Server { session, jobs, plans, ros, workers, _alive, .. } = self;
        drop(_alive);
        drop(ros);
        drop(plans);
        (session, jobs, workers)
    }
}

/// Serves every cell on `session`, each with its settings (the first serves the
/// cache's graphs, [`Server::start_on`]). The cells start side by side: loading
/// a graph and building its search index is one core's work, so two cells'
/// objects are ready in about the time of the larger.
pub async fn start_all(
    session: &zenoh::Session,
    cells: Vec<(repose_planner::Cell, ServeSettings)>,
) -> Result<Vec<Server>> {
    let starting: Vec<_> = (cells.into_iter().enumerate())
        .map(|(index, (cell, s))| {
            let (session, name) = (session.clone(), cell.spec.name.clone());
            let start = tokio::spawn(async move { Server::start_on(session, cell, &s, index as u32).await });
            (name, start)
        })
        .collect();
    let mut servers = Vec::with_capacity(starting.len());
    for (name, start) in starting {
        let server = start.await.map_err(anyhow::Error::from).and_then(|r| r);
        servers.push(server.with_context(|| format!("starting the server of cell {name}"))?);
    }
    Ok(servers)
}

/// Stops every server of one session from taking queries, closes the session
/// once, and lets the workers finish.
pub(crate) async fn shutdown_all(servers: Vec<Server>) -> Result<()> {
    let parts: Vec<_> = servers.into_iter().map(Server::stop_taking).collect();
    if let Some((session, ..)) = parts.first() {
        session.close().await.map_err(anyhow_z)?;
    }
    for (_, jobs, workers) in parts {
        drop(jobs);
        for w in workers {
            let _ = tokio::task::spawn_blocking(move || w.join()).await;
        }
    }
    Ok(())
}

/// The answer to a precompute request's bytes: checked, then the objects prepared
/// while holding `lock` (one precompute at a time).
async fn precompute_reply(
    cell: &Arc<CellState>,
    session: &zenoh::Session,
    server: &str,
    lock: &tokio::sync::Mutex<()>,
    format: repose_proto::codec::Format,
    bytes: &[u8],
) -> PrecomputeReply {
    let r =
        format.decode::<PrecomputeRequest>(bytes).map_err(|e| PlanError::InvalidRequest(e.to_string()))?;
    if r.version != repose_proto::PROTOCOL_VERSION {
        return Err(PlanError::VersionMismatch {
            server: repose_proto::PROTOCOL_VERSION,
            request: r.version,
        });
    }
    let known: Vec<String> = cell.cell().spec.objects.iter().map(|o| o.name.clone()).collect();
    let objects = if r.objects.is_empty() { known.clone() } else { r.objects };
    if let Some(o) = objects.iter().find(|o| !known.contains(o)) {
        return Err(PlanError::UnknownObject(o.clone(), known.join(", ")));
    }
    let _one_at_a_time = lock.lock().await;
    let prepared = prepare_objects(cell, session, server, &objects, true)
        .await
        .map_err(|e| PlanError::Internal(format!("{e:#}")))?;
    Ok(Precomputed { server: server.into(), prepared })
}

/// Makes `objects` ready (cache → peers → build), publishing progress before and
/// after each on `repose/<cell>/progress`. With `keep_current`, an object already
/// in memory stays as it is (a put or delete of its grasps rebuilt it already).
async fn prepare_objects(
    cell: &Arc<CellState>,
    session: &zenoh::Session,
    server: &str,
    objects: &[String],
    keep_current: bool,
) -> Result<Vec<Prepared>> {
    let name = cell.name().to_string();
    let total = objects.len() as u32;
    let progress = |object: &str, stage: &str, detail: &str, seconds: f64, done: u32| Progress {
        server: server.into(),
        cell: name.clone(),
        object: object.into(),
        stage: stage.into(),
        detail: detail.into(),
        seconds,
        done,
        total,
    };
    // Every object's load (or build) starts at once, each a blocking task of its
    // own (objects do not wait for one another: a cold start from the cache
    // takes about its largest graph's time); they are reported in order.
    let mut started = Vec::with_capacity(objects.len());
    for (k, object) in objects.iter().enumerate() {
        if keep_current && cell.planner.prepared(object).is_some() {
            started.push(None);
            continue;
        }
        let p = progress(object, "graph", "preparing", 0.0, k as u32);
        session.put(keys::progress(&name), codec::encode(&p)).await.map_err(anyhow_z)?;
        let (c, o, sess) = (cell.clone(), object.clone(), session.clone());
        started.push(Some(tokio::task::spawn_blocking(move || {
            let fetch = |digest: &str| fetch_graph(&sess, digest);
            c.prepare(&o, &fetch)
        })));
    }
    let mut out = Vec::with_capacity(objects.len());
    for (k, (object, start)) in objects.iter().zip(started).enumerate() {
        let (detail, seconds) = match start {
            None => ("already current", 0.0),
            Some(task) => {
                let (source, seconds) = task.await??;
                let detail = match source {
                    Source::Cache => "loaded from the cache",
                    Source::Peer => "fetched from a peer",
                    Source::Built => "built",
                };
                (detail, seconds)
            }
        };
        // On stdout too: operators and the fault tests read it.
        let state = cell.planner.prepared(object).context("prepared just now")?;
        let g = &state.graph;
        let held = g.nodes.iter().filter(|n| matches!(n, repose_planner::graph::Node::Held { .. })).count();
        println!(
            "{name}/{object}: graph {detail} in {seconds:.2} s ({} poses, {held} held nodes, {} edges)",
            g.poses.len(),
            g.edges.len()
        );
        let p = progress(object, "ready", detail, seconds, k as u32 + 1);
        session.put(keys::progress(&name), codec::encode(&p)).await.map_err(anyhow_z)?;
        out.push(Prepared {
            object: object.clone(),
            source: detail.into(),
            seconds,
            graph: g.digest.clone(),
            held_nodes: held as u64,
            edges: g.edges.len() as u64,
        });
    }
    Ok(out)
}

fn anyhow_z(e: impl std::fmt::Display) -> anyhow::Error {
    anyhow::anyhow!("zenoh: {e}")
}

/// A graph from any peer serving `repose/graphs/<digest>` (blocking; the caller
/// verifies it).
fn fetch_graph(session: &zenoh::Session, digest: &str) -> Option<Vec<u8>> {
    use zenoh::Wait;
    let replies = session.get(keys::graph(digest)).timeout(Duration::from_secs(30)).wait().ok()?;
    while let Ok(r) = replies.recv() {
        if let Ok(sample) = r.result() {
            return Some(sample.payload().to_bytes().into_owned());
        }
    }
    None
}

fn object_list(c: &CellState) -> ObjectList {
    ObjectList {
        cell: c.name().into(),
        objects: c
            .cell()
            .spec
            .objects
            .iter()
            .map(|o| {
                let prepared = c.planner.prepared(&o.name);
                ObjectInfo {
                    name: o.name.clone(),
                    gripper: c.gripper().into(),
                    grasps: prepared.as_ref().map_or(0, |s| s.db.grasps.len() as u32),
                    graph: prepared.as_ref().map(|s| s.graph.digest.clone()),
                    uploaded_grasps: prepared.is_some() && c.uploaded(&o.name),
                }
            })
            .collect(),
    }
}

fn grasp_op(
    c: &CellState,
    session: &zenoh::Session,
    object: &str,
    op: &str,
    payload: Option<Vec<u8>>,
) -> GraspReply {
    let fetch = |digest: &str| fetch_graph(session, digest);
    let resource = |db: &repose_planner::grasp::db::GraspDb, bytes: Vec<u8>| GraspResource {
        gripper: db.gripper.clone(),
        object: db.object.clone(),
        grasps: db.grasps.len() as u32,
        digest: db.digest.clone(),
        bytes,
    };
    match op {
        "get" => {
            let s = c.planner.prepared(object).ok_or_else(|| GraspError::Unknown(object.into()))?;
            let bytes = s.db.to_bytes().map_err(|e| GraspError::Other(e.to_string()))?;
            Ok(resource(&s.db, bytes))
        }
        "put" => {
            let bytes = payload.ok_or_else(|| GraspError::Invalid("no payload".into()))?;
            if c.cell().object(object).is_none() {
                return Err(GraspError::Unknown(object.into()));
            }
            let db =
                c.put_grasps(object, &bytes, &fetch).map_err(|e| GraspError::Invalid(format!("{e:#}")))?;
            Ok(resource(&db, Vec::new()))
        }
        "delete" => {
            if c.cell().object(object).is_none() {
                return Err(GraspError::Unknown(object.into()));
            }
            let db = c.delete_grasps(object, &fetch).map_err(|e| GraspError::Other(format!("{e:#}")))?;
            Ok(resource(&db, Vec::new()))
        }
        other => Err(GraspError::Other(format!("unknown op `{other}` (get, put, delete)"))),
    }
}

/// `repose-server serve`: serve until SIGINT or SIGTERM.
pub async fn run(cells: Vec<repose_planner::Cell>, s: &ServeSettings) -> Result<()> {
    // Signal handlers first: a SIGTERM right after "serving" must be graceful.
    use tokio::signal::unix::{SignalKind, signal};
    let (mut term, mut int) = (signal(SignalKind::terminate())?, signal(SignalKind::interrupt())?);
    let mut names: Vec<String> = cells.iter().map(|c| c.spec.name.clone()).collect();
    names.sort();
    if let Some(w) = names.windows(2).find(|w| w[0] == w[1]) {
        anyhow::bail!("cell `{}` is given twice", w[0]);
    }
    if let Some(o) =
        s.objects.iter().find(|o| !cells.iter().any(|c| c.spec.objects.iter().any(|x| &x.name == *o)))
    {
        anyhow::bail!("--object {o}: no served cell ({}) has it", names.join(", "));
    }
    // One session for every cell: one Zenoh id, one set of links to peers.
    let session = zenoh::open(zenoh_config(s)?).await.map_err(|e| anyhow::anyhow!("zenoh: {e}"))?;
    let servers = start_all(&session, cells.into_iter().map(|c| (c, s.clone())).collect()).await?;
    let on = match &s.zenoh_config {
        Some(path) => format!("the sessions of {}", path.display()),
        None => s.listen.clone(),
    };
    let served: Vec<&str> = servers.iter().map(|s| s.cell.name()).collect();
    let plural = if served.len() == 1 { "cell" } else { "cells" };
    println!("repose-server: serving {plural} {} on {on}", served.join(", "));
    for server in &servers {
        server.cell.planner.fill_pose_tables();
    }
    tokio::select! {
        _ = int.recv() => {}
        _ = term.recv() => {}
    }
    println!("repose-server: shutting down");
    shutdown_all(servers).await
}
