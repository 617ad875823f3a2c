//! Shared helpers for repose's integration tests: where the official robot
//! descriptions live, and the project's default cell loaded once.

pub mod clearance;
pub mod json_schema;
pub mod occupancy;
pub mod python;
pub mod router;
pub mod server;
pub mod statics;

use std::path::PathBuf;

use repose_planner::{Cell, RobotModel};

/// The workspace root.
pub fn workspace() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).parent().expect("tests/ has a parent").to_owned()
}

/// The official UR3 / 2F-85 descriptions: the in-repository copy
/// `assets/official` (see its README), or the directory `REPOSE_SHARED_ASSETS` names
/// (e.g. the full shared tree `../shared/assets`).
pub fn shared_assets() -> PathBuf {
    std::env::var_os("REPOSE_SHARED_ASSETS")
        .map(PathBuf::from)
        .unwrap_or_else(|| workspace().join("assets/official"))
}

/// The `repose-server` binary of this workspace's build (`cargo test --workspace`
/// builds it for `server/service`'s own tests), for tests that run servers.
pub fn server_binary() -> PathBuf {
    let target =
        std::env::var_os("CARGO_TARGET_DIR").map(PathBuf::from).unwrap_or_else(|| workspace().join("target"));
    let exe = target.join("debug").join("repose-server");
    assert!(exe.exists(), "{} not built (run `cargo test --workspace`)", exe.display());
    exe
}

/// The official UR3's revolute joints, base to wrist, and their velocity limits.
pub fn official_arm() -> Vec<(String, f64)> {
    let path = shared_assets().join("ur3/urdf/ur3_robot.urdf");
    let robot = urdf_rs::read_file(path).unwrap();
    let mut chain = Vec::new();
    let mut link = "base_link".to_string();
    while let Some(j) = robot.joints.iter().find(|j| j.parent.link == link) {
        if matches!(j.joint_type, urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous) {
            chain.push((j.name.clone(), j.limit.velocity));
        }
        link = j.child.link.clone();
    }
    chain
}

/// The project's default cell file.
pub fn default_cell_path() -> PathBuf {
    workspace().join("assets/cells/ur3_2f85.toml")
}

/// The default cell, loaded from disk (as a user would).
pub fn default_cell() -> Cell {
    Cell::load(&default_cell_path()).expect("the default cell loads")
}

/// The default cell's robot.
pub fn default_robot() -> (Cell, RobotModel) {
    let cell = default_cell();
    let robot = RobotModel::from_cell(&cell).expect("the default robot builds");
    (cell, robot)
}

/// An arm of the built-in cells and its official description, for the tests that
/// hold each cell's model against it.
#[derive(Debug, Clone, Copy)]
pub struct OfficialArm {
    /// The cell file under `assets/cells/`.
    pub cell: &'static str,
    /// The official URDF and its collision meshes' folder, under [`shared_assets`].
    pub urdf: &'static str,
    pub meshes: &'static str,
}

/// The UR3 (the default cell) and the UR5.
pub const OFFICIAL_ARMS: [OfficialArm; 2] = [
    OfficialArm { cell: "ur3_2f85.toml", urdf: "ur3/urdf/ur3_robot.urdf", meshes: "ur3/meshes/ur3" },
    OfficialArm { cell: "ur5_2f85.toml", urdf: "ur5/urdf/ur5_robot.urdf", meshes: "ur5/meshes/ur5" },
];

impl OfficialArm {
    /// The cell, loaded from disk, and its robot.
    pub fn robot(&self) -> (Cell, RobotModel) {
        let cell = Cell::load(&workspace().join("assets/cells").join(self.cell)).expect("the cell loads");
        let robot = RobotModel::from_cell(&cell).expect("the cell's robot builds");
        (cell, robot)
    }
}

/// The UR3's links that move with the arm joints, base to wrist (official names).
pub const UR_MOVING_LINKS: [&str; 6] =
    ["shoulder_link", "upper_arm_link", "forearm_link", "wrist_1_link", "wrist_2_link", "wrist_3_link"];

/// The built-in cell's default graph of one object, with what it was built from.
pub struct Built {
    pub cell: Cell,
    pub robot: RobotModel,
    pub collision: repose_planner::CollisionModel,
    pub db: repose_planner::grasp::db::GraspDb,
    pub graph: repose_planner::graph::Graph,
}

impl Built {
    /// The node checks' world of this graph's object, seeded at its home.
    pub fn world(&self) -> repose_planner::graph::build::World<'_> {
        repose_planner::graph::build::World::new(
            &self.cell,
            &self.robot,
            &self.collision,
            &self.db.object,
            &self.db.grasps,
            self.graph.settings.home,
        )
        .expect("the built object is in its cell")
    }
}

/// [`Built`] for `object`: built once per test binary, and kept on disk for the
/// next binaries under `target/debug/repose-test-graphs/`.
///
/// Why on disk: eight test binaries ask for the same two graphs, and building one
/// takes most of a minute on 2 cores. The files are keyed by a fingerprint of every
/// input of the build (`build.rs`: the planner's and proto's sources, the cells and
/// robots, `Cargo.lock`), so a change to any of them builds afresh; a file that does
/// not decode is rebuilt and replaced (written atomically).
pub fn built(object: &str) -> &'static Built {
    use std::collections::HashMap;
    use std::sync::{Mutex, OnceLock};
    static CACHE: OnceLock<Mutex<HashMap<String, &'static Built>>> = OnceLock::new();
    let mut cache = CACHE.get_or_init(Default::default).lock().unwrap();
    cache.entry(object.to_string()).or_insert_with(|| {
        let cell = Cell::builtin();
        let robot = RobotModel::from_cell(&cell).unwrap();
        let collision =
            repose_planner::CollisionModel::new(&cell, &robot, repose_planner::CollisionSettings::default())
                .unwrap();
        let (db, graph) = built_on_disk(&cell, &robot, &collision, object);
        Box::leak(Box::new(Built { cell, robot, collision, db, graph }))
    })
}

/// Where [`built`] keeps its graphs: beside the test binaries, one folder per
/// fingerprint of the build's inputs, laid out as a server's cache (`graphs/`,
/// `grasps/`) so that [`server::warm_cache`] can hand the files to a server.
pub fn built_dir() -> PathBuf {
    let exe = std::env::current_exe().expect("the test binary's path");
    // target/debug/deps/<binary>: two levels up is the profile's folder.
    let profile = exe.parent().and_then(|d| d.parent()).expect("a binary under target/<profile>/deps");
    profile.join("repose-test-graphs").join(env!("REPOSE_GRAPH_INPUTS"))
}

/// A cell's files of `object` in [`built_dir`], as a server's cache names them:
/// its own grasp database and its graph (the UR5's too). Found by the database's
/// digest alone (a graph is not decoded to be linked), else annotated and built
/// through the façade ([`BuiltStore`]), once for every test binary that asks.
pub fn built_files_of(cell: &Cell, object: &str) -> [PathBuf; 2] {
    use repose_planner::graph::{GraphSettings, build::graph_digest};
    let store = BuiltStore::of(cell);
    let db_path = store.grasps_path(object);
    let settings = GraphSettings::for_object(cell.object(object).expect("the object is in the cell"));
    let digest = std::fs::read(&db_path)
        .ok()
        .and_then(|bytes| repose_planner::grasp::db::GraspDb::from_bytes(&bytes, &db_path, None).ok())
        .and_then(|db| graph_digest(cell, &db.digest, object, &settings).ok())
        .filter(|digest| graph_file(digest).exists());
    let digest = digest.unwrap_or_else(|| {
        let planner = repose_planner::Planner::new(cell.clone()).expect("the cell's planner");
        planner.prepare_with(object, &store).expect("the object prepared");
        planner.prepared(object).expect("prepared").graph.digest.clone()
    });
    [db_path, graph_file(&digest)]
}

fn built_paths(cell: &Cell, object: &str, digest: &str) -> (PathBuf, PathBuf) {
    (BuiltStore::of(cell).grasps_path(object), graph_file(digest))
}

fn graph_file(digest: &str) -> PathBuf {
    built_dir().join("graphs").join(format!("{digest}.graph"))
}

fn built_on_disk(
    cell: &Cell,
    robot: &RobotModel,
    collision: &repose_planner::CollisionModel,
    object: &str,
) -> (repose_planner::grasp::db::GraspDb, repose_planner::graph::Graph) {
    use repose_planner::graph::{Graph, GraphSettings, build, build::graph_digest};
    use repose_planner::grasp::db::GraspDb;
    let settings = GraphSettings::for_object(cell.object(object).unwrap());
    let (db_path, _) = built_paths(cell, object, "");
    let cached = std::fs::read(&db_path)
        .ok()
        .and_then(|bytes| GraspDb::from_bytes(&bytes, &db_path, None).ok())
        .filter(|db| db.object == object)
        .and_then(|db| {
            let digest = graph_digest(cell, &db.digest, object, &settings).ok()?;
            let graph = Graph::load(&built_paths(cell, object, &digest).1).ok()?;
            (graph.digest == digest).then_some((db, graph))
        });
    if let Some(found) = cached {
        return found;
    }
    let db =
        GraspDb::build(cell, robot, collision, object, &repose_planner::grasp::AnnotationSettings::default())
            .unwrap();
    let graph = build(cell, robot, collision, &db, &settings).unwrap();
    // Folders of older inputs are never read again.
    let dir = built_dir();
    if let Some(parent) = dir.parent() {
        for entry in std::fs::read_dir(parent).into_iter().flatten().flatten() {
            if entry.path() != dir {
                let _ = std::fs::remove_dir_all(entry.path());
            }
        }
    }
    let (db_path, graph_path) = built_paths(cell, object, &graph.digest);
    for folder in [&db_path, &graph_path] {
        std::fs::create_dir_all(folder.parent().unwrap()).expect("the test graphs' folder");
    }
    db.save(&db_path).expect("the grasps saved");
    graph.save(&graph_path).expect("the graph saved");
    (db, graph)
}

/// A [`repose_planner::Store`] over [`built_dir`], for tests that prepare objects
/// through the façade ([`repose_planner::Planner::prepare_with`]): what [`built`]
/// or an earlier test binary annotated and built is loaded, the rest built and kept.
/// The planner checks every digest, so a cell other than the built-in one builds.
pub struct BuiltStore {
    gripper: String,
}

impl BuiltStore {
    pub fn of(cell: &Cell) -> BuiltStore {
        BuiltStore { gripper: cell.spec.gripper.name.clone() }
    }

    /// The same files as [`built_files_of`] names (one layout, [`built_paths`]): a
    /// grasp database by gripper and object, as a server names it.
    fn grasps_path(&self, object: &str) -> PathBuf {
        built_dir().join("grasps").join(format!("{}.{object}.own.grasps", self.gripper))
    }

    fn graph_path(digest: &str) -> PathBuf {
        graph_file(digest)
    }
}

impl repose_planner::Store for BuiltStore {
    type Origin = ();

    fn grasps(&self, object: &str, own_digest: &str) -> Option<repose_planner::grasp::db::GraspDb> {
        repose_planner::grasp::db::GraspDb::load(&self.grasps_path(object), Some(own_digest)).ok()
    }

    fn annotated(&self, db: &repose_planner::grasp::db::GraspDb) -> Result<(), repose_planner::StoreError> {
        let path = self.grasps_path(&db.object);
        std::fs::create_dir_all(path.parent().unwrap())?;
        Ok(db.save(&path)?)
    }

    fn graph(&self, digest: &str) -> Option<(repose_planner::graph::Graph, ())> {
        repose_planner::graph::Graph::load(&Self::graph_path(digest)).ok().map(|g| (g, ()))
    }

    fn built(&self, graph: &repose_planner::graph::Graph) -> Result<(), repose_planner::StoreError> {
        let path = Self::graph_path(&graph.digest);
        std::fs::create_dir_all(path.parent().unwrap())?;
        Ok(graph.save(&path)?)
    }
}
