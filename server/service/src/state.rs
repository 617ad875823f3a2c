//! What a server holds per cell and object: the grasp database and the graph,
//! loaded from the content-addressed disk cache, fetched from a peer, or built;
//! and the planning of one request on them (no network here: the service layer
//! calls in from worker threads).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, RwLock};
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use repose_planner::export::replay::Replay;
use repose_planner::export::urscript;
use repose_planner::graph::build::{World, graph_digest};
use repose_planner::graph::{Graph, GraphSettings, Mode, SearchError};
use repose_planner::grasp::AnnotationSettings;
use repose_planner::grasp::db::GraspDb;
use repose_planner::math::iso_from_wire;
use repose_planner::motion::{self, MotionError, MotionSettings};
use repose_planner::scenario::Scenario;
use repose_planner::{Cell, CollisionModel, CollisionSettings, RobotModel};
use repose_proto::{self as proto, CriticalPose, PlanError, PlanRequest, PlanResult, PlanStats};

/// The models of one cell, shared by every object's planning.
pub struct CellState {
    pub cell: Cell,
    pub robot: RobotModel,
    pub collision: CollisionModel,
    pub cache: PathBuf,
    pub objects: RwLock<BTreeMap<String, Arc<ObjectState>>>,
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

/// One object's grasp database and graph.
pub struct ObjectState {
    pub db: GraspDb,
    pub graph: Graph,
    /// The object's collision geometry, made once (a mesh's hull is not
    /// recomputed per query).
    pub geometry: repose_planner::ObjectGeometry,
    /// Whether the database was uploaded (a put) rather than the server's own.
    pub uploaded: bool,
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
        let robot = RobotModel::from_cell(&cell).context("robot model")?;
        let collision = CollisionModel::new(&cell, &robot, CollisionSettings::default())?;
        for dir in ["graphs", "grasps"] {
            let removed = repose_planner::codec::remove_stale_temporaries(&cache.join(dir));
            if removed > 0 {
                tracing::info!("{}: removed {removed} file(s) a killed writer left half-written", dir);
            }
        }
        Ok(CellState {
            cell,
            robot,
            collision,
            cache: cache.to_owned(),
            objects: RwLock::new(BTreeMap::new()),
            verify_all: false,
            max_researches: 200,
            max_deadline_ms: 600_000,
            builds: std::sync::Mutex::new(()),
        })
    }

    pub fn name(&self) -> &str {
        &self.cell.spec.name
    }

    pub fn gripper(&self) -> &str {
        &self.cell.spec.gripper.name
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
                validate(self, &db)?;
                Ok(db)
            }) {
                Ok(db) => return Ok((db, true)),
                Err(e) => tracing::warn!("{}: {e:#}; using the own annotation", up.display()),
            }
        }
        let settings = AnnotationSettings::default();
        let digest = repose_planner::grasp::db::digest(&self.cell, object, &settings)?;
        let own = self.grasp_path(object, false);
        if let Ok(db) = GraspDb::load(&own, Some(&digest)) {
            return Ok((db, false));
        }
        let db = GraspDb::build(&self.cell, &self.robot, &self.collision, object, &settings)?;
        db.save(&own)?;
        Ok((db, false))
    }

    /// The digest the graph of `object` over `db` has.
    pub fn digest(&self, object: &str, db: &GraspDb) -> Result<String> {
        let settings = GraphSettings::for_object(self.cell.object(object).context("object")?);
        Ok(graph_digest(&self.cell, &db.digest, object, &settings)?)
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
        let settings = GraphSettings::for_object(self.cell.object(object).context("object")?);
        let graph = repose_planner::graph::build(&self.cell, &self.robot, &self.collision, db, &settings)?;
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
        graph.search_index();
        let section = self.cell.object(object).context("object")?;
        let geometry = repose_planner::ObjectGeometry::from_section(section)?;
        self.objects
            .write()
            .expect("lock")
            .insert(object.into(), Arc::new(ObjectState { db, graph, geometry, uploaded }));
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
        validate(self, &db)?;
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
        Ok(self.objects.read().expect("lock")[object].db.clone())
    }
}

/// Every grasp checked like the annotator's own output: the gripper and object
/// match, ids are positions, widths within the stroke, contacts on the surface,
/// the pair antipodal within the friction cone, the TCP's y along the jaw.
pub fn validate(cell: &CellState, db: &GraspDb) -> Result<()> {
    let section = cell.cell.object(&db.object).with_context(|| format!("no object `{}`", db.object))?;
    anyhow::ensure!(
        db.gripper == cell.gripper(),
        "gripper `{}`, the cell has `{}`",
        db.gripper,
        cell.gripper()
    );
    anyhow::ensure!(!db.grasps.is_empty(), "no grasps");
    let stroke = cell.cell.spec.gripper.stroke;
    // The annotator's own cone (pad friction over its safety factor), with a
    // little slack for the stored normals' rounding.
    let cone =
        (cell.cell.spec.gripper.pad_friction / AnnotationSettings::default().friction_safety).atan() + 1e-6;
    let surface = repose_planner::surface::Surface::new(&section.shape)?;
    for (i, g) in db.grasps.iter().enumerate() {
        let fail = |m: String| anyhow::anyhow!("grasp {i}: {m}");
        if g.id as usize != i {
            return Err(fail(format!("id {}", g.id)));
        }
        if !(g.width.is_finite() && g.width >= stroke[0] && g.width <= stroke[1]) {
            return Err(fail(format!("width {} outside the stroke", g.width)));
        }
        let [p, q] = g.contacts.map(repose_planner::math::Pt3::from);
        let [n, m] = g.normals.map(repose_planner::math::Vec3::from);
        for c in [&p, &q] {
            let d = surface.distance(c);
            if !(d.abs() <= 1e-4) {
                return Err(fail(format!("contact {c:?} is {d} m off the surface")));
            }
        }
        if repose_planner::grasp::annotate::antipodal_quality(&p, &n, &q, &m, cone).is_none() {
            return Err(fail("contacts not antipodal within the friction cone".into()));
        }
        let tcp = iso_from_wire(&g.tcp);
        let jaw = tcp.rotation * repose_planner::math::Vec3::y();
        if (q - p).normalize().cross(&jaw).norm() > 1e-3 {
            return Err(fail("the TCP's y is not along the jaw".into()));
        }
    }
    Ok(())
}

fn mode_of(m: proto::Mode) -> Mode {
    match m {
        proto::Mode::RegraspOnly => Mode::RegraspOnly,
        proto::Mode::DroopOnly => Mode::DroopOnly,
        proto::Mode::Combined => Mode::Combined,
    }
}

fn mode_to(m: Mode) -> proto::Mode {
    match m {
        Mode::RegraspOnly => proto::Mode::RegraspOnly,
        Mode::DroopOnly => proto::Mode::DroopOnly,
        Mode::Combined => proto::Mode::Combined,
    }
}

/// A request resolved: a scenario's object, poses, mode and options, or its own.
fn resolve(cell: &CellState, r: &PlanRequest) -> Result<PlanRequest, PlanError> {
    let Some(name) = &r.scenario else { return Ok(r.clone()) };
    let s = Scenario::builtin(name).map_err(|e| PlanError::InvalidRequest(e.to_string()))?;
    let section = cell
        .cell
        .object(&s.object)
        .ok_or_else(|| PlanError::UnknownObject(s.object.clone(), String::new()))?;
    let (start, goal) = s
        .poses(&cell.cell, &GraphSettings::for_object(section))
        .map_err(|e| PlanError::InvalidRequest(e.to_string()))?;
    Ok(PlanRequest {
        object: s.object.clone(),
        start: repose_planner::math::iso_to_wire(&start),
        goal: repose_planner::math::iso_to_wire(&goal),
        mode: mode_to(s.mode.into()),
        options: proto::PlanOptions { lift: s.lift, strict_roll: s.strict_roll, ..r.options },
        ..r.clone()
    })
}

fn pose_error(p: &proto::Pose) -> Option<String> {
    let finite = p.p.iter().chain(&p.q).all(|x| x.is_finite());
    let n = p.q.iter().map(|x| x * x).sum::<f64>().sqrt();
    if !finite {
        Some("not finite".into())
    } else if (n - 1.0).abs() > 1e-6 {
        Some(format!("quaternion norm {n:.6}, not 1"))
    } else {
        None
    }
}

/// Plans one request on the current state of its object.
pub fn plan(cell: &CellState, request: &PlanRequest, queued_ms: f64) -> Result<PlanResult, PlanError> {
    let t = Instant::now();
    if request.version != proto::PROTOCOL_VERSION {
        return Err(PlanError::VersionMismatch { server: proto::PROTOCOL_VERSION, request: request.version });
    }
    let r = resolve(cell, request)?;
    let objects = cell.objects.read().expect("lock");
    let Some(state) = objects.get(&r.object).cloned() else {
        let known: Vec<&str> = cell.cell.spec.objects.iter().map(|o| o.name.as_str()).collect();
        return Err(if known.contains(&r.object.as_str()) {
            PlanError::NotReady(r.object.clone())
        } else {
            PlanError::UnknownObject(r.object.clone(), known.join(", "))
        });
    };
    drop(objects);
    if let Some(e) = pose_error(&r.start) {
        return Err(PlanError::InvalidRequest(format!("start: {e}")));
    }
    if let Some(e) = pose_error(&r.goal) {
        return Err(PlanError::InvalidRequest(format!("goal: {e}")));
    }
    let world = World::with_geometry(
        &cell.cell,
        &cell.robot,
        &cell.collision,
        state.geometry.clone(),
        &state.db.grasps,
        state.graph.settings.home,
    );
    let (start, goal) = (iso_from_wire(&r.start), iso_from_wire(&r.goal));
    // On the table: the object touches the table top (within 3 mm), over it.
    let top = cell.collision.table_top;
    let on_table = |pose: &repose_planner::math::Iso| -> Option<String> {
        let placed = world.object.geometry.placed(pose);
        let low = placed.lowest_point();
        let [[x0, x1], [y0, y1]] = cell.collision.table_xy;
        if (low.z - top).abs() > 3e-3 {
            Some(format!("its lowest point is {:.1} mm from the table top", 1e3 * (low.z - top)))
        } else if !(x0..=x1).contains(&low.x) || !(y0..=y1).contains(&low.y) {
            Some(format!("it touches down at ({:.3}, {:.3}), off the table", low.x, low.y))
        } else {
            None
        }
    };
    if let Some(e) = on_table(&start) {
        return Err(PlanError::StartNotOnTable(e));
    }
    if let Some(e) = on_table(&goal) {
        return Err(PlanError::GoalNotOnTable(e));
    }
    let graph = &state.graph;
    // A goal steeper than drooping can take it (the graph's highest bouquet).
    let pitch = (goal.rotation * repose_planner::math::Vec3::x()).z.abs().asin().to_degrees();
    if pitch > graph.settings.max_pitch_deg + 0.5 {
        return Err(PlanError::GoalOutOfRange(format!(
            "goal pitch {pitch:.0}° beyond the {:.0}° drooping reaches in this cell",
            graph.settings.max_pitch_deg
        )));
    }
    // Connected for the request's mode only: grasps that mode cannot use are not tried.
    let options = repose_planner::graph::QueryOptions {
        mode: Some(mode_of(r.mode)),
        lift: r.options.lift,
        strict_roll: r.options.strict_roll,
    };
    // The request's deadline, counted from its arrival, within the server's cap.
    let allowed = Duration::from_millis(r.deadline_ms.min(cell.max_deadline_ms) as u64);
    let deadline = t.checked_sub(Duration::from_secs_f64(queued_ms / 1e3)).unwrap_or(t) + allowed;
    let q = repose_planner::graph::Query::with_options(graph, &world, &start, &goal, options)
        .with_deadline(deadline);
    let connect_ms = t.elapsed().as_secs_f64() * 1e3;
    let mode = mode_of(r.mode);
    let search_error = |e: SearchError| {
        let why = q.explain(&world, mode, &e);
        match e {
            SearchError::StartUnreachable => PlanError::StartUnreachable(why),
            SearchError::GoalUnreachable => PlanError::GoalUnreachable(why),
            SearchError::NoPath(m) => PlanError::NoPath(mode_to(m), why),
            SearchError::DeadlineExceeded => PlanError::DeadlineExceeded(r.deadline_ms),
        }
    };
    let t_search = Instant::now();
    let verify = r.options.motion && (r.options.verify || cell.verify_all);
    let mut verify_ms = 0.0;
    let (plan, trajectory, researches) = if r.options.motion {
        let settings = MotionSettings { deadline: Some(deadline), ..MotionSettings::default() };
        let mut check = |tr: &motion::Trajectory| {
            if !verify {
                return Ok(());
            }
            let t = Instant::now();
            let verdict = physics_check(&cell.cell, &r.object, tr);
            verify_ms += t.elapsed().as_secs_f64() * 1e3;
            verdict
        };
        let researches = r.options.max_researches.min(cell.max_researches) as usize;
        let out = motion::solve_checked(&q, &world, mode, &settings, researches, &mut check);
        match out {
            Ok((p, tr, researches)) => (p, Some(tr), researches as u32),
            Err(MotionError::Search(e)) => return Err(search_error(e)),
            Err(MotionError::DeadlineExceeded) => return Err(PlanError::DeadlineExceeded(r.deadline_ms)),
            Err(e) => return Err(PlanError::MotionFailed(e.to_string())),
        }
    } else {
        (q.search(mode, &Default::default()).map_err(search_error)?, None, 0)
    };
    let search_ms = t_search.elapsed().as_secs_f64() * 1e3;
    let name = r.scenario.clone().unwrap_or_else(|| "request".into());
    let internal = |e: repose_planner::export::ExportError| PlanError::Internal(e.to_string());
    let (replay_json, urscript, viewer_html, points, duration_s) = match &trajectory {
        Some(tr) => {
            let replay = Replay::new(&cell.cell, &r.object, tr).map_err(internal)?;
            let json = serde_json::to_string(&replay).map_err(|e| PlanError::Internal(e.to_string()))?;
            let script =
                urscript::program(&cell.cell, tr, &format!("{name}: {} {:?}", r.object, plan.primitives()));
            let viewer = if r.options.viewer {
                let critical = critical_labels(&plan);
                let official = repose_planner::export::viewer::official_dir();
                repose_planner::export::viewer::html(
                    &cell.cell,
                    &cell.robot,
                    &replay,
                    &critical,
                    &name,
                    &official,
                )
                .map_err(internal)?
            } else {
                String::new()
            };
            (json, script, viewer, tr.points.len() as u32, tr.duration())
        }
        None => (String::new(), String::new(), String::new(), 0, 0.0),
    };
    let (storyboard_svg, graph_svg) = if r.options.pictures {
        use repose_planner::export::pictures;
        let ready = motion::ready(&world);
        (
            pictures::storyboard(&cell.robot, &cell.cell, &state.db.grasps, &r.object, &plan, &ready, &name),
            pictures::graph_figure(graph, &plan, &name),
        )
    } else {
        (String::new(), String::new())
    };
    Ok(PlanResult {
        name,
        object: r.object.clone(),
        mode: mode_to(plan.mode),
        cost: plan.cost,
        primitives: plan.primitives().iter().map(|p| format!("{p:?}").to_lowercase()).collect(),
        critical: plan
            .critical()
            .iter()
            .map(|s| CriticalPose {
                primitive: s
                    .primitive
                    .map(|p| format!("{p:?}").to_lowercase())
                    .unwrap_or_else(|| "start".into()),
                grasp: s.grasp,
                object: s.object,
            })
            .collect(),
        regrasps: plan.regrasps() as u32,
        droop_runs: plan.droop_runs() as u32,
        points,
        duration_s,
        replay_json,
        urscript,
        storyboard_svg,
        graph_svg,
        viewer_html,
        joint_trajectory: trajectory
            .as_ref()
            .map(|tr| repose_planner::export::ros::joint_trajectory(&cell.cell, tr)),
        stats: PlanStats {
            queued_ms,
            connect_ms,
            search_ms,
            motion_ms: 0.0,
            total_ms: queued_ms + t.elapsed().as_secs_f64() * 1e3,
            researches,
            verified: verify,
            verify_ms,
        },
    })
}

/// The plan's replay through `repose-verify` at its nominal figures: the first
/// failing frame and why.
fn physics_check(cell: &Cell, object: &str, tr: &motion::Trajectory) -> Result<(), (usize, String)> {
    let internal = |e: String| (0, format!("cannot verify: {e}"));
    let replay = Replay::new(cell, object, tr).map_err(|e| internal(e.to_string()))?;
    let json = serde_json::to_string(&replay).map_err(|e| internal(e.to_string()))?;
    let replay = repose_verify::Replay::parse(&json).map_err(|e| internal(e.to_string()))?;
    let outcome = repose_verify::simulate(&replay, &repose_verify::Model::default())
        .map_err(|e| internal(e.to_string()))?;
    match outcome.failure {
        None => Ok(()),
        Some(f) => Err((f.frame, format!("physics replay: {f}"))),
    }
}

/// The plan's critical poses as the viewer labels them: `(3) droop`.
pub fn critical_labels(plan: &repose_planner::graph::Plan) -> Vec<(String, repose_proto::Pose)> {
    plan.critical()
        .iter()
        .enumerate()
        .map(|(k, s)| {
            let what = s.primitive.map(|p| format!("{p:?}").to_lowercase()).unwrap_or_else(|| "start".into());
            (format!("({}) {what}", k + 1), s.object)
        })
        .collect()
}
