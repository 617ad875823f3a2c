//! What a server holds per cell: the planner ([`Planner`], which owns each
//! object's grasp database and graph) and where those come from: the
//! content-addressed disk cache, a peer, a build, an upload. No network here:
//! the service layer calls in from worker threads, and [`crate::answer`] maps a
//! plan request onto the planner.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::sync::RwLock;
use std::time::Instant;

use anyhow::{Context, Result};
use repose_planner::graph::build::graph_digest;
use repose_planner::graph::{Graph, GraphSettings};
use repose_planner::grasp::AnnotationSettings;
use repose_planner::grasp::db::GraspDb;
use repose_planner::{Cell, Planner, Prepared};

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
    /// Held while an object's grasps or graph change (prepare, precompute, a grasp
    /// put or delete): such changes are ordered and one build runs at a time.
    builds: std::sync::Mutex<()>,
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
            builds: std::sync::Mutex::new(()),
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

    fn grasp_path(&self, object: &str, uploaded: bool) -> PathBuf {
        let kind = if uploaded { "uploaded" } else { "own" };
        self.cache.join("grasps").join(format!("{}.{object}.{kind}.grasps", self.name()))
    }

    pub fn graph_path(&self, digest: &str) -> PathBuf {
        self.cache.join("graphs").join(format!("{digest}.graph"))
    }

    /// The grasp database of `object`: an uploaded one if present and valid, else
    /// the server's own annotation from the cache (verified) or annotated anew.
    pub fn grasp_db(&self, object: &str) -> Result<(GraspDb, bool)> {
        let up = self.grasp_path(object, true);
        if up.exists() {
            match GraspDb::load(&up, None).map_err(anyhow::Error::from).and_then(|db| {
                repose_planner::grasp::validate::validate(self.cell(), &db)?;
                Ok(db)
            }) {
                Ok(db) => return Ok((db, true)),
                Err(e) => tracing::warn!("{}: {e:#}; using the own annotation", up.display()),
            }
        }
        let settings = AnnotationSettings::default();
        let digest = repose_planner::grasp::db::digest(&self.planner.cell, object, &settings)?;
        let own = self.grasp_path(object, false);
        if let Ok(db) = GraspDb::load(&own, Some(&digest)) {
            return Ok((db, false));
        }
        let db = GraspDb::build(
            &self.planner.cell,
            &self.planner.robot,
            &self.planner.collision,
            object,
            &settings,
        )?;
        db.save(&own)?;
        Ok((db, false))
    }

    /// The digest the graph of `object` over `db` has.
    pub fn digest(&self, object: &str, db: &GraspDb) -> Result<String> {
        let settings = GraphSettings::for_object(self.planner.cell.object(object).context("object")?);
        Ok(graph_digest(&self.planner.cell, &db.digest, object, &settings)?)
    }

    /// The graph from the cache if a valid file is there (a corrupt or truncated
    /// one is reported and removed), else from `fetch` (a peer), else built; saved
    /// atomically to the cache unless it came from there.
    pub fn graph(
        &self,
        object: &str,
        db: &GraspDb,
        fetch: &dyn Fn(&str) -> Option<Vec<u8>>,
    ) -> Result<(Graph, Source)> {
        let digest = self.digest(object, db)?;
        let path = self.graph_path(&digest);
        if path.exists() {
            match Graph::load(&path) {
                Ok(g) if g.digest == digest => return Ok((g, Source::Cache)),
                Ok(g) => {
                    tracing::warn!("{}: digest {} is not {digest}; rebuilding", path.display(), g.digest)
                }
                Err(e) => tracing::warn!("{}: {e}; rebuilding", path.display()),
            }
            std::fs::remove_file(&path).ok();
        }
        if let Some(bytes) = fetch(&digest) {
            match repose_planner::codec::decode_framed::<Graph>(&repose_planner::graph::FORMAT, &bytes, &path)
            {
                Ok(g) if g.digest == digest => {
                    repose_planner::codec::write_atomic(&path, &bytes)?;
                    return Ok((g, Source::Peer));
                }
                Ok(_) => tracing::warn!("a peer's graph {digest} has another digest; building"),
                Err(e) => tracing::warn!("a peer's graph {digest}: {e}; building"),
            }
        }
        let settings = GraphSettings::for_object(self.planner.cell.object(object).context("object")?);
        let graph = repose_planner::graph::build(
            &self.planner.cell,
            &self.planner.robot,
            &self.planner.collision,
            db,
            &settings,
        )?;
        graph.save(&path)?;
        Ok((graph, Source::Built))
    }

    /// Loads (or builds) everything for `object` and makes it current.
    pub fn prepare(&self, object: &str, fetch: &dyn Fn(&str) -> Option<Vec<u8>>) -> Result<(Source, f64)> {
        let _build = self.builds.lock().unwrap_or_else(|e| e.into_inner());
        self.prepare_holding(object, fetch)
    }

    /// [`CellState::prepare`] with the build lock already held.
    fn prepare_holding(
        &self,
        object: &str,
        fetch: &dyn Fn(&str) -> Option<Vec<u8>>,
    ) -> Result<(Source, f64)> {
        let t = Instant::now();
        let (db, uploaded) = self.grasp_db(object)?;
        let (graph, source) = self.graph(object, &db, fetch)?;
        let prepared = Prepared::new(&self.planner, db, graph)?;
        // The flag first: a listing between the two lines says "uploaded" of the
        // old database at worst, never of a new one that is not.
        let mut flags = self.uploaded.write().expect("lock");
        if uploaded {
            flags.insert(object.into());
        } else {
            flags.remove(object);
        }
        self.planner.install(prepared);
        Ok((source, t.elapsed().as_secs_f64()))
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
        let _build = self.builds.lock().unwrap_or_else(|e| e.into_inner());
        db.save(&self.grasp_path(object, true))?;
        self.prepare_holding(object, fetch)?;
        Ok(db)
    }

    pub fn delete_grasps(&self, object: &str, fetch: &dyn Fn(&str) -> Option<Vec<u8>>) -> Result<GraspDb> {
        let _build = self.builds.lock().unwrap_or_else(|e| e.into_inner());
        std::fs::remove_file(self.grasp_path(object, true)).ok();
        self.prepare_holding(object, fetch)?;
        Ok(self.planner.prepared(object).context("object")?.db.clone())
    }
}
