//! What a server holds per cell: the planner ([`Planner`], which owns each
//! object's grasp database and graph) and where those come from: the
//! content-addressed disk cache, a peer, a build, an upload. No network here:
//! the service layer calls in from worker threads, and [`crate::answer`] maps a
//! plan request onto the planner.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::sync::{Arc, RwLock};
use std::time::Instant;

use anyhow::{Context, Result};
use repose_planner::graph::Graph;
use repose_planner::grasp::db::GraspDb;
use repose_planner::{Cell, Planner, Prepared, Store, StoreError};

/// One cell's planner and the server's state around it.
pub struct CellState {
    pub planner: Planner,
    pub cache: PathBuf,
    /// Objects whose current grasp database was uploaded (a put) rather than the
    /// server's own annotation.
    uploaded: RwLock<BTreeSet<String>>,
    /// Verify every plan before answering (`serve --verify`), as if each request
    /// asked for it.
    pub verify_all: bool,
    /// The server's own caps on what a request may ask (`serve --max-researches`,
    /// `--max-deadline-ms`).
    pub max_researches: u32,
    pub max_deadline_ms: u32,
    /// Per object, held while its grasps or graph change (prepare, precompute, a
    /// grasp put or delete): an object's changes are ordered; two objects load or
    /// build side by side.
    builds: std::sync::Mutex<BTreeMap<String, Arc<std::sync::Mutex<()>>>>,
}

/// Where a graph came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Source {
    Cache,
    Peer,
    Built,
}

impl CellState {
    pub fn new(cell: Cell, cache: &Path) -> Result<CellState> {
        let planner = Planner::new(cell).context("the cell's models")?;
        for dir in ["graphs", "grasps"] {
            let removed = repose_planner::codec::remove_stale_temporaries(&cache.join(dir));
            if removed > 0 {
                tracing::info!("{}: removed {removed} file(s) a killed writer left half-written", dir);
            }
        }
        Ok(CellState {
            planner,
            cache: cache.to_owned(),
            uploaded: RwLock::new(BTreeSet::new()),
            verify_all: false,
            max_researches: 200,
            max_deadline_ms: 600_000,
            builds: Default::default(),
        })
    }

    pub fn cell(&self) -> &Cell {
        &self.planner.cell
    }

    /// Whether `object`'s current grasp database was uploaded.
    pub fn uploaded(&self, object: &str) -> bool {
        self.uploaded.read().expect("lock").contains(object)
    }

    pub fn name(&self) -> &str {
        &self.planner.cell.spec.name
    }

    pub fn gripper(&self) -> &str {
        &self.planner.cell.spec.gripper.name
    }

    /// Keyed by gripper and object, not by cell: a grasp database depends on the
    /// gripper alone (`grasp::db::digest`), so the cells with this gripper share
    /// one file, annotated once, and one upload.
    fn grasp_path(&self, object: &str, uploaded: bool) -> PathBuf {
        let kind = if uploaded { "uploaded" } else { "own" };
        self.cache.join("grasps").join(format!("{}.{object}.{kind}.grasps", self.gripper()))
    }

    pub fn graph_path(&self, digest: &str) -> PathBuf {
        self.cache.join("graphs").join(format!("{digest}.graph"))
    }

    /// The lock that orders `object`'s changes ([`CellState::builds`]).
    fn build_lock(&self, object: &str) -> Arc<std::sync::Mutex<()>> {
        let mut locks = self.builds.lock().unwrap_or_else(|e| e.into_inner());
        locks.entry(object.to_string()).or_default().clone()
    }

    /// Loads (or builds) everything for `object` and makes it current.
    pub fn prepare(&self, object: &str, fetch: &dyn Fn(&str) -> Option<Vec<u8>>) -> Result<(Source, f64)> {
        let lock = self.build_lock(object);
        let _build = lock.lock().unwrap_or_else(|e| e.into_inner());
        self.prepare_holding(object, fetch)
    }

    /// [`CellState::prepare`] with the build lock already held: through the
    /// planner's door, with this server's cache and peers as its store.
    fn prepare_holding(
        &self,
        object: &str,
        fetch: &dyn Fn(&str) -> Option<Vec<u8>>,
    ) -> Result<(Source, f64)> {
        let t = Instant::now();
        // Cells with one gripper share the object's grasp file: where it is still
        // to be annotated, one cell of this process annotates and the others wait
        // for the file.
        let own = self.grasp_path(object, false);
        let annotation = (!own.exists()).then(|| annotation_lock(&own));
        let _annotating = annotation.as_ref().map(|l| l.lock().unwrap_or_else(|e| e.into_inner()));
        let store = ServerStore { state: self, fetch, uploaded: std::cell::Cell::new(false) };
        let (prepared, origin) = Prepared::from_store(&self.planner, object, &store)?;
        // The flag first: a listing between the two lines says "uploaded" of the
        // old database at worst, never of a new one that is not.
        let mut flags = self.uploaded.write().expect("lock");
        if store.uploaded.get() {
            flags.insert(object.into());
        } else {
            flags.remove(object);
        }
        self.planner.install(prepared);
        Ok((origin.unwrap_or(Source::Built), t.elapsed().as_secs_f64()))
    }

    /// Stores an uploaded grasp database (after validation) and rebuilds.
    pub fn put_grasps(
        &self,
        object: &str,
        bytes: &[u8],
        fetch: &dyn Fn(&str) -> Option<Vec<u8>>,
    ) -> Result<GraspDb> {
        let mut db = GraspDb::from_bytes(bytes, Path::new("upload"), None)?;
        anyhow::ensure!(db.object == object, "the database is for `{}`, not `{object}`", db.object);
        repose_planner::grasp::validate::validate(self.cell(), &db)?;
        // An upload is identified by its content: the graph over it gets a digest
        // of its own, so a changed database invalidates the cached graph.
        let content = repose_planner::codec::to_bytes(&db.grasps)?;
        db.digest = format!("upload-{}", repose_planner::codec::sha256_hex(&content));
        let lock = self.build_lock(object);
        let _build = lock.lock().unwrap_or_else(|e| e.into_inner());
        db.save(&self.grasp_path(object, true))?;
        self.prepare_holding(object, fetch)?;
        Ok(db)
    }

    pub fn delete_grasps(&self, object: &str, fetch: &dyn Fn(&str) -> Option<Vec<u8>>) -> Result<GraspDb> {
        let lock = self.build_lock(object);
        let _build = lock.lock().unwrap_or_else(|e| e.into_inner());
        std::fs::remove_file(self.grasp_path(object, true)).ok();
        self.prepare_holding(object, fetch)?;
        Ok(self.planner.prepared(object).context("object")?.db.clone())
    }
}

/// The process's one lock per grasp file ([`CellState::prepare_holding`]).
fn annotation_lock(path: &Path) -> Arc<std::sync::Mutex<()>> {
    static LOCKS: std::sync::OnceLock<std::sync::Mutex<BTreeMap<PathBuf, Arc<std::sync::Mutex<()>>>>> =
        std::sync::OnceLock::new();
    let mut locks = LOCKS.get_or_init(Default::default).lock().unwrap_or_else(|e| e.into_inner());
    locks.entry(path.to_owned()).or_default().clone()
}

/// The server's [`Store`]: the content-addressed disk cache under `--cache`, then a
/// peer (`fetch`); an uploaded grasp database wins over the server's own.
struct ServerStore<'a> {
    state: &'a CellState,
    fetch: &'a dyn Fn(&str) -> Option<Vec<u8>>,
    /// Whether [`Store::grasps`] answered with an upload.
    uploaded: std::cell::Cell<bool>,
}

impl Store for ServerStore<'_> {
    type Origin = Source;

    fn grasps(&self, object: &str, own_digest: &str) -> Option<GraspDb> {
        let up = self.state.grasp_path(object, true);
        if up.exists() {
            match GraspDb::load(&up, None).map_err(anyhow::Error::from).and_then(|db| {
                repose_planner::grasp::validate::validate(self.state.cell(), &db)?;
                Ok(db)
            }) {
                Ok(db) => {
                    self.uploaded.set(true);
                    return Some(db);
                }
                Err(e) => tracing::warn!("{}: {e:#}; using the own annotation", up.display()),
            }
        }
        GraspDb::load(&self.state.grasp_path(object, false), Some(own_digest)).ok()
    }

    fn annotated(&self, db: &GraspDb) -> Result<(), StoreError> {
        Ok(db.save(&self.state.grasp_path(&db.object, false))?)
    }

    /// A valid cached file, else a peer's (kept in the cache); a corrupt, truncated
    /// or mismatched file is reported and removed.
    fn graph(&self, digest: &str) -> Option<(Graph, Source)> {
        let path = self.state.graph_path(digest);
        if path.exists() {
            match Graph::load(&path) {
                Ok(g) if g.digest == digest => return Some((g, Source::Cache)),
                Ok(g) => {
                    tracing::warn!("{}: digest {} is not {digest}; rebuilding", path.display(), g.digest)
                }
                Err(e) => tracing::warn!("{}: {e}; rebuilding", path.display()),
            }
            std::fs::remove_file(&path).ok();
        }
        let bytes = (self.fetch)(digest)?;
        match repose_planner::codec::decode_framed::<Graph>(&repose_planner::graph::FORMAT, &bytes, &path) {
            Ok(g) if g.digest == digest => match repose_planner::codec::write_atomic(&path, &bytes) {
                Ok(()) => Some((g, Source::Peer)),
                Err(e) => {
                    tracing::warn!("{}: {e}; serving the peer's graph uncached", path.display());
                    Some((g, Source::Peer))
                }
            },
            Ok(_) => {
                tracing::warn!("a peer's graph {digest} has another digest; building");
                None
            }
            Err(e) => {
                tracing::warn!("a peer's graph {digest}: {e}; building");
                None
            }
        }
    }

    fn built(&self, graph: &Graph) -> Result<(), StoreError> {
        Ok(graph.save(&self.state.graph_path(&graph.digest))?)
    }
}
