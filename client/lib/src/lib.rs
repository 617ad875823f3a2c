#![warn(missing_docs)]

//! # repose-client
//!
//! The thin client of a repose planning server: it speaks the wire contract of
//! [`repose_proto`] over a Zenoh session and links no planner. [`Client`] is async
//! (tokio); [`blocking::Client`] wraps it for programs without a runtime.
//!
//! ```no_run
//! # fn main() -> Result<(), repose_client::ClientError> {
//! let client = repose_client::blocking::Client::connect("tcp/127.0.0.1:7447", "ur3-2f85")?;
//! let plan = client.plan(&repose_proto::PlanRequest::scenario("stick-one-transition"))?;
//! println!("{:?}", plan.primitives);
//! # Ok(()) }
//! ```

pub mod balance;

use std::collections::HashSet;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

/// The zenoh crate this client is built with, for programs that make their own
/// configuration (TLS, a router, access control: see `deploy/`).
pub use zenoh;

use repose_proto::{
    GraspReply, GraspResource, ObjectList, PlanError, PlanReply, PlanRequest, PlanResult, PrecomputeReply,
    PrecomputeRequest, Precomputed, Progress, ServerStatus, codec, keys,
};

/// Why a call failed.
#[derive(Debug, thiserror::Error)]
pub enum ClientError {
    /// The server answered with a typed planning error.
    #[error(transparent)]
    Plan(#[from] PlanError),
    /// The server answered with a typed grasp database error.
    #[error(transparent)]
    Grasp(#[from] repose_proto::GraspError),
    /// Zenoh failed: a configuration it refused, a session it could not open, a
    /// query it could not send, or an error reply (not a typed one).
    #[error("zenoh: {0}")]
    Zenoh(String),
    /// Nothing answered the key expression within the wait.
    #[error("no server answered `{0}` within {1:?}")]
    NoReply(String, Duration),
    /// A reply this client cannot decode: not a message of its protocol version.
    #[error(transparent)]
    Decode(#[from] codec::DecodeError),
}

/// How long a client waits before asking again a query nothing answered.
const RETRY_PAUSE: Duration = Duration::from_millis(50);
/// A query is asked again only with at least this much of its time left.
const RETRY_MARGIN: Duration = Duration::from_millis(100);

/// `ask(time left)` until it answers, asked again every [`RETRY_PAUSE`] while
/// it ends with no reply well before `timeout` (no queryable matched): a fresh
/// client behind a router may not know the servers' queryables yet, as
/// discovery is eventually consistent. A query that was routed and timed out
/// is not asked again.
async fn patiently<T, F: Future<Output = Result<T, ClientError>>>(
    timeout: Duration,
    mut ask: impl FnMut(Duration) -> F,
) -> Result<T, ClientError> {
    let until = Instant::now() + timeout;
    loop {
        match ask(until.saturating_duration_since(Instant::now())).await {
            Err(ClientError::NoReply(..))
                if until.saturating_duration_since(Instant::now()) > RETRY_MARGIN =>
            {
                tokio::time::sleep(RETRY_PAUSE).await;
            }
            answer => return answer,
        }
    }
}

fn zenoh_error(e: impl std::fmt::Display) -> ClientError {
    ClientError::Zenoh(e.to_string())
}

/// A Zenoh configuration for a thin client: client mode, connected to `endpoint`
/// (`tcp/127.0.0.1:7447`), no multicast scouting, links sized for
/// [`large_messages`].
pub fn client_config(endpoint: &str) -> Result<zenoh::Config, ClientError> {
    let mut c = zenoh::Config::default();
    c.insert_json5("mode", "\"client\"").map_err(zenoh_error)?;
    c.insert_json5("connect/endpoints", &format!("[\"{endpoint}\"]")).map_err(zenoh_error)?;
    c.insert_json5("scouting/multicast/enabled", "false").map_err(zenoh_error)?;
    large_messages(&mut c)?;
    Ok(c)
}

/// Sizes a session's links for messages of a megabyte (a plan with its motion,
/// a grasp database): 16 batches in the transmission queue of the data
/// priority instead of Zenoh's 2, and a 2 MiB receive buffer. A 1 MB reply
/// travels in 16 fragments of 64 kB; with two batches queued the sender waited
/// on the link for each. Over loopback, a 1 MB get: p50 2.06 → 0.84 ms (1 kB:
/// unchanged, 0.18 ms). `deploy/*.json5` carry the same settings.
pub fn large_messages(c: &mut zenoh::Config) -> Result<(), ClientError> {
    c.insert_json5("transport/link/tx/queue/size/data", "16").map_err(zenoh_error)?;
    c.insert_json5("transport/link/rx/buffer_size", "2097152").map_err(zenoh_error)?;
    Ok(())
}

/// An async client bound to one cell.
///
/// Plan queries go to one server at a time, chosen by load ([`balance`]). A try
/// moves to another server, within the request's deadline, when its server's
/// liveliness token goes (killed, or its link lost), or when it has not answered
/// `per_try` past the request's deadline (which a server enforces itself). A
/// server still computing is never asked twice: a long plan is not a lost one.
/// With no server known yet, the shared key takes it (Zenoh's nearest complete
/// queryable).
pub struct Client {
    session: zenoh::Session,
    cell: String,
    /// How long to wait for a reply beyond the request's own deadline (default
    /// 120 s); the whole wait of the calls without one (objects, grasps, their
    /// writes, listings, raw plans).
    pub timeout: Duration,
    /// How long past the request's deadline one live server may take to answer
    /// before the query goes to another (default 5 s).
    pub per_try: Duration,
    registry: balance::Registry,
    /// Plan queries asked again ([`Client::resent`]).
    resent: AtomicU64,
    _loads: zenoh::pubsub::Subscriber<()>,
    _alive: zenoh::pubsub::Subscriber<()>,
}

impl Client {
    /// Opens a client-mode session to `endpoint` ([`client_config`]) for `cell`.
    pub async fn connect(endpoint: &str, cell: &str) -> Result<Client, ClientError> {
        Self::with_config(client_config(endpoint)?, cell).await
    }

    /// Opens a session from a zenoh JSON5 configuration file (e.g. TLS to a router,
    /// `deploy/client.json5`).
    pub async fn from_config_file(path: &std::path::Path, cell: &str) -> Result<Client, ClientError> {
        let config = zenoh::Config::from_file(path)
            .map_err(|e| ClientError::Zenoh(format!("{}: {e}", path.display())))?;
        Self::with_config(config, cell).await
    }

    /// Opens a session from any Zenoh configuration (e.g. a router with TLS).
    /// Every constructor ends here: it asks the servers' status first (up to
    /// 2 s), so that the first plan already goes by load.
    pub async fn with_config(config: zenoh::Config, cell: &str) -> Result<Client, ClientError> {
        let session = zenoh::open(config).await.map_err(zenoh_error)?;
        let registry = balance::Registry::default();
        let r = registry.clone();
        let loads = session
            .declare_subscriber(keys::all_loads(cell))
            .callback(move |sample| {
                if let Ok(s) = codec::decode::<ServerStatus>(&sample.payload().to_bytes()) {
                    r.heard(s);
                }
            })
            .await
            .map_err(zenoh_error)?;
        let r = registry.clone();
        let alive = session
            .liveliness()
            .declare_subscriber(keys::ALL_SERVERS)
            .callback(move |sample| {
                if sample.kind() == zenoh::sample::SampleKind::Delete {
                    r.gone(sample.key_expr().as_str().trim_start_matches("repose/servers/"));
                }
            })
            .await
            .map_err(zenoh_error)?;
        let client = Client {
            session,
            cell: cell.into(),
            timeout: Duration::from_secs(120),
            per_try: Duration::from_secs(5),
            registry,
            resent: AtomicU64::new(0),
            _loads: loads,
            _alive: alive,
        };
        // What the servers carry now (publications come only with a change):
        // the replies are heard into the registry.
        client.server_status().await.ok();
        Ok(client)
    }

    /// The Zenoh session, for queries the client has no call for (a ROS 2
    /// service call, a raw JSON query).
    pub fn session(&self) -> &zenoh::Session {
        &self.session
    }

    /// The cell this client plans in.
    pub fn cell(&self) -> &str {
        &self.cell
    }

    /// One query with a bincode payload; the first reply's bytes.
    async fn get(
        &self,
        key: &str,
        payload: Option<Vec<u8>>,
        timeout: Duration,
    ) -> Result<Vec<u8>, ClientError> {
        Ok(self.get_payload(key, payload, timeout).await?.to_bytes().into_owned())
    }

    /// [`Client::get`], the reply's payload as Zenoh holds it (decoding a
    /// contiguous one needs no copy: a plan with its motion is a megabyte).
    async fn get_payload(
        &self,
        key: &str,
        payload: Option<Vec<u8>>,
        timeout: Duration,
    ) -> Result<zenoh::bytes::ZBytes, ClientError> {
        let mut q = self.session.get(key).timeout(timeout);
        if let Some(p) = payload {
            q = q.payload(p);
        }
        let replies = q.await.map_err(zenoh_error)?;
        match replies.recv_async().await {
            Ok(reply) => match reply.result() {
                Ok(sample) => Ok(sample.payload().clone()),
                Err(e) => Err(ClientError::Zenoh(format!(
                    "error reply: {}",
                    String::from_utf8_lossy(&e.payload().to_bytes())
                ))),
            },
            Err(_) => Err(ClientError::NoReply(key.into(), timeout)),
        }
    }

    /// [`Client::get`], asked again while no queryable matches ([`patiently`]).
    async fn get_patiently(
        &self,
        key: &str,
        payload: Option<Vec<u8>>,
        timeout: Duration,
    ) -> Result<Vec<u8>, ClientError> {
        patiently(timeout, |left| self.get(key, payload.clone(), left)).await
    }

    /// Plans on one server, chosen by load; a typed [`PlanError`] comes back as
    /// [`ClientError::Plan`]. A server that is gone, busy, or silent `per_try`
    /// past the deadline passes the query to another, until the deadline. While no server's
    /// plan queryable is known at all (servers still being discovered through a
    /// router), it asks again every 50 ms until the request's deadline.
    pub async fn plan(&self, request: &PlanRequest) -> Result<PlanResult, ClientError> {
        let deadline = Instant::now() + Duration::from_millis(request.deadline_ms as u64);
        let until = deadline + self.timeout;
        let payload = codec::encode(request);
        let mut tried = HashSet::new();
        loop {
            let left = until.saturating_duration_since(Instant::now());
            let server = self.registry.pick(&tried);
            let (key, wait) = match &server {
                Some(id) => (
                    keys::server_plan(&self.cell, id),
                    left.min(deadline.saturating_duration_since(Instant::now()) + self.per_try),
                ),
                // No server known, or every one tried: the shared key, any server.
                None => (keys::plan(&self.cell), left),
            };
            let answer = match &server {
                Some(id) => {
                    self.registry.outstanding(id, 1);
                    let answer = tokio::select! {
                        answer = self.get_payload(&key, Some(payload.clone()), wait) => answer,
                        () = self.registry.departed(id) => Err(ClientError::NoReply(key.clone(), wait)),
                    };
                    self.registry.outstanding(id, -1);
                    answer
                }
                None => self.get_payload(&key, Some(payload.clone()), wait).await,
            };
            // Decoded once: a plan with its motion is a megabyte.
            let answer = answer.and_then(|bytes| Ok(codec::decode::<PlanReply>(&bytes.to_bytes())?));
            let retry = match &answer {
                Err(ClientError::NoReply(..) | ClientError::Zenoh(_)) => true,
                Ok(reply) => matches!(reply, Err(PlanError::ServerBusy(_))),
                Err(_) => false,
            };
            match server {
                Some(id) if retry && !left.is_zero() => {
                    self.resent.fetch_add(1, Ordering::Relaxed);
                    tried.insert(id);
                }
                // No queryable matched at all (servers and their declarations
                // still propagating through a router: discovery is eventually
                // consistent): try everything again shortly, within the deadline.
                None if matches!(answer, Err(ClientError::NoReply(..)))
                    && deadline.saturating_duration_since(Instant::now()) > RETRY_MARGIN =>
                {
                    self.resent.fetch_add(1, Ordering::Relaxed);
                    tokio::time::sleep(RETRY_PAUSE).await;
                    tried.clear();
                }
                _ => return Ok(answer??),
            }
        }
    }

    /// How many times [`Client::plan`] has asked a query again since this client
    /// opened: of another server, when the one asked was gone, busy, silent or
    /// answered with an error, or of any server, when none matched. A server that
    /// lost its link mid-plan may still have computed the first copy, so the
    /// servers' `served` counts may exceed the plans by up to this figure.
    pub fn resent(&self) -> u64 {
        self.resent.load(Ordering::Relaxed)
    }

    /// Every server's load and served count for this cell (each reply is also
    /// what this client knows of that server: a server seen here is asked by
    /// its own key, not through the shared one).
    pub async fn server_status(&self) -> Result<Vec<ServerStatus>, ClientError> {
        let out = self.server_status_in(&self.cell).await?;
        for s in &out {
            self.registry.heard(s.clone());
        }
        Ok(out)
    }

    /// Every running server's status in `cell`, any cell of the network (this
    /// client's own load balancing hears only [`Client::server_status`]).
    pub async fn server_status_in(&self, cell: &str) -> Result<Vec<ServerStatus>, ClientError> {
        let replies = self
            .session
            .get(keys::all_statuses(cell))
            .timeout(Duration::from_secs(2))
            .await
            .map_err(zenoh_error)?;
        let mut out = Vec::new();
        while let Ok(r) = replies.recv_async().await {
            if let Ok(sample) = r.result()
                && let Ok(s) = codec::decode::<ServerStatus>(&sample.payload().to_bytes())
            {
                out.push(s);
            }
        }
        out.sort_by(|a, b| a.id.cmp(&b.id));
        Ok(out)
    }

    /// Sends raw bytes as a plan request (for fault tests: malformed input).
    pub async fn plan_raw(&self, bytes: Vec<u8>) -> Result<PlanReply, ClientError> {
        let bytes = self.get_patiently(&keys::plan(&self.cell), Some(bytes), self.timeout).await?;
        Ok(codec::decode(&bytes)?)
    }

    /// Has every server of the cell make `objects` (all if empty) ready to plan
    /// with, calling `on_progress` with each progress report published meanwhile;
    /// one answer per server. Building a graph takes seconds to minutes: the wait
    /// is `timeout`.
    pub async fn precompute(
        &self,
        objects: &[String],
        timeout: Duration,
        mut on_progress: impl FnMut(Progress),
    ) -> Result<Vec<Precomputed>, ClientError> {
        let key = keys::precompute(&self.cell);
        let progress =
            self.session.declare_subscriber(keys::progress(&self.cell)).await.map_err(zenoh_error)?;
        // Every server answers on the same key: no consolidation, keep them all.
        let replies = self
            .session
            .get(&key)
            .payload(codec::encode(&PrecomputeRequest::new(objects)))
            .consolidation(zenoh::query::ConsolidationMode::None)
            .timeout(timeout)
            .await
            .map_err(zenoh_error)?;
        let mut out = Vec::new();
        loop {
            tokio::select! {
                r = replies.recv_async() => match r {
                    Ok(reply) => {
                        let sample = reply.result().map_err(|e| {
                            ClientError::Zenoh(format!("error reply: {}", String::from_utf8_lossy(&e.payload().to_bytes())))
                        })?;
                        let answer: PrecomputeReply = codec::decode(&sample.payload().to_bytes())?;
                        out.push(answer?);
                    }
                    Err(_) => break,
                },
                Ok(sample) = progress.recv_async() => {
                    if let Ok(p) = codec::decode::<Progress>(&sample.payload().to_bytes()) {
                        on_progress(p);
                    }
                }
            }
        }
        // Reports published just before the last answer may still be in flight
        // (another priority than replies): a short grace for them.
        while let Ok(Ok(sample)) =
            tokio::time::timeout(Duration::from_millis(200), progress.recv_async()).await
        {
            if let Ok(p) = codec::decode::<Progress>(&sample.payload().to_bytes()) {
                on_progress(p);
            }
        }
        if out.is_empty() {
            return Err(ClientError::NoReply(key, timeout));
        }
        out.sort_by(|a, b| a.server.cmp(&b.server));
        Ok(out)
    }

    /// The cell's objects as one server (the first to answer) lists them; asked
    /// again while no queryable matches, within [`Client::timeout`].
    pub async fn objects(&self) -> Result<ObjectList, ClientError> {
        self.objects_in(&self.cell).await
    }

    /// The objects of `cell`, any cell of the network, as its nearest server lists them.
    pub async fn objects_in(&self, cell: &str) -> Result<ObjectList, ClientError> {
        let bytes = self.get_patiently(&keys::objects(cell), None, self.timeout).await?;
        Ok(codec::decode(&bytes)?)
    }

    /// The cells the running servers serve, by their liveliness tokens (a
    /// server's id is `<cell>-<zenoh id>`), sorted, each once.
    pub async fn cells(&self) -> Result<Vec<String>, ClientError> {
        let mut cells: Vec<String> = (self.servers().await?.iter())
            .filter_map(|id| id.rsplit_once('-').map(|(cell, _)| cell.to_string()))
            .collect();
        cells.sort();
        cells.dedup();
        Ok(cells)
    }

    /// The grasp database of (`gripper`, `object`).
    pub async fn grasps(&self, gripper: &str, object: &str) -> Result<GraspResource, ClientError> {
        let bytes = self.get_patiently(&keys::grasps(gripper, object), None, self.timeout).await?;
        let reply: GraspReply = codec::decode(&bytes)?;
        Ok(reply?)
    }

    /// Replaces the grasp database of (`gripper`, `object`) with `file`. Every
    /// server of the cell validates it and rebuilds the dependent graph; the call
    /// returns when all have answered, with the first server's acknowledgement,
    /// or the first typed error any of them gave. "All" is every server whose
    /// status this client hears: until that many have answered (a fresh client
    /// behind a router may not yet know every server's write queryable), the
    /// write is sent again every 50 ms, within `timeout`. A write is idempotent:
    /// a server that took it already finds the graph over it in its cache.
    pub async fn put_grasps(
        &self,
        gripper: &str,
        object: &str,
        file: Vec<u8>,
    ) -> Result<GraspResource, ClientError> {
        let key = format!("{}?op=put", keys::admin_grasps(gripper, object));
        self.grasp_write(&key, Some(file)).await
    }

    /// Deletes an uploaded grasp database: every server returns to its own
    /// annotation (answers as [`Client::put_grasps`]).
    pub async fn delete_grasps(&self, gripper: &str, object: &str) -> Result<GraspResource, ClientError> {
        let key = format!("{}?op=delete", keys::admin_grasps(gripper, object));
        self.grasp_write(&key, None).await
    }

    async fn grasp_write(&self, key: &str, payload: Option<Vec<u8>>) -> Result<GraspResource, ClientError> {
        let answers = self.get_every_server(key, payload).await?;
        let mut first = None;
        for bytes in answers {
            let reply: GraspReply = codec::decode(&bytes)?;
            let resource = reply?;
            first.get_or_insert(resource);
        }
        first.ok_or_else(|| ClientError::NoReply(key.into(), self.timeout))
    }

    /// Every server's listing of the cell's objects (one per server; a graph
    /// rebuilt on one and not yet on another shows as different digests).
    pub async fn listings(&self) -> Result<Vec<ObjectList>, ClientError> {
        let answers = self.get_every_server(&keys::objects(&self.cell), None).await?;
        answers.iter().map(|b| Ok(codec::decode(b)?)).collect()
    }

    /// One query that every running server (as many as answer their status)
    /// must answer: asked again, while time is left, when fewer did. A
    /// server still busy with a rebuild, or one whose reply a router dropped,
    /// would otherwise go missing from a write's or a listing's answers.
    async fn get_every_server(
        &self,
        key: &str,
        payload: Option<Vec<u8>>,
    ) -> Result<Vec<Vec<u8>>, ClientError> {
        let until = Instant::now() + self.timeout;
        loop {
            let left = until.saturating_duration_since(Instant::now());
            let expected = self.server_status().await.map_or(1, |s| s.len().max(1));
            let answers = self.get_all(key, payload.clone(), left).await;
            let short = match &answers {
                Ok(a) => a.len() < expected,
                Err(ClientError::NoReply(..)) => true,
                Err(_) => false,
            };
            if !short || until.saturating_duration_since(Instant::now()) < RETRY_MARGIN {
                return answers;
            }
            tokio::time::sleep(RETRY_PAUSE).await;
        }
    }

    /// One query answered by every matching server: all replies' bytes (none
    /// is an error: [`ClientError::NoReply`]).
    async fn get_all(
        &self,
        key: &str,
        payload: Option<Vec<u8>>,
        timeout: Duration,
    ) -> Result<Vec<Vec<u8>>, ClientError> {
        let mut q =
            self.session.get(key).consolidation(zenoh::query::ConsolidationMode::None).timeout(timeout);
        if let Some(p) = payload {
            q = q.payload(p);
        }
        let replies = q.await.map_err(zenoh_error)?;
        let mut out = Vec::new();
        while let Ok(reply) = replies.recv_async().await {
            match reply.result() {
                Ok(sample) => out.push(sample.payload().to_bytes().into_owned()),
                Err(e) => {
                    return Err(ClientError::Zenoh(format!(
                        "error reply: {}",
                        String::from_utf8_lossy(&e.payload().to_bytes())
                    )));
                }
            }
        }
        if out.is_empty() {
            return Err(ClientError::NoReply(key.into(), timeout));
        }
        Ok(out)
    }

    /// The ids of the running servers (their liveliness tokens).
    pub async fn servers(&self) -> Result<Vec<String>, ClientError> {
        let replies = self
            .session
            .liveliness()
            .get(keys::ALL_SERVERS)
            .timeout(Duration::from_secs(2))
            .await
            .map_err(zenoh_error)?;
        let mut out = Vec::new();
        while let Ok(r) = replies.recv_async().await {
            if let Ok(s) = r.result() {
                out.push(s.key_expr().as_str().trim_start_matches("repose/servers/").to_string());
            }
        }
        out.sort();
        Ok(out)
    }

    /// Closes the session.
    pub async fn close(self) -> Result<(), ClientError> {
        self.session.close().await.map_err(zenoh_error)
    }
}

/// A blocking wrapper: its own runtime, the same calls.
pub mod blocking;
