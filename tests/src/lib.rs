//! Shared helpers for repose's integration tests: where the official robot
//! descriptions live, and the project's default cell loaded once.

pub mod clearance;
pub mod json_schema;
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

/// Where [`built`] keeps its graphs: beside the test binaries.
pub fn built_dir() -> PathBuf {
    let exe = std::env::current_exe().expect("the test binary's path");
    // target/debug/deps/<binary>: two levels up is the profile's folder.
    let profile = exe.parent().and_then(|d| d.parent()).expect("a binary under target/<profile>/deps");
    profile.join("repose-test-graphs")
}

fn built_on_disk(
    cell: &Cell,
    robot: &RobotModel,
    collision: &repose_planner::CollisionModel,
    object: &str,
) -> (repose_planner::grasp::db::GraspDb, repose_planner::graph::Graph) {
    use repose_planner::graph::{Graph, GraphSettings, build};
    use repose_planner::grasp::db::GraspDb;
    let dir = built_dir();
    let stem = format!("{object}-{}", env!("REPOSE_GRAPH_INPUTS"));
    let (db_path, graph_path) = (dir.join(format!("{stem}.grasps")), dir.join(format!("{stem}.graph")));
    let cached = std::fs::read(&db_path)
        .ok()
        .and_then(|bytes| GraspDb::from_bytes(&bytes, &db_path, None).ok())
        .zip(Graph::load(&graph_path).ok())
        .filter(|(db, graph)| db.object == object && graph.object == object);
    if let Some(found) = cached {
        return found;
    }
    let db =
        GraspDb::build(cell, robot, collision, object, &repose_planner::grasp::AnnotationSettings::default())
            .unwrap();
    let settings = GraphSettings::for_object(cell.object(object).unwrap());
    let graph = build(cell, robot, collision, &db, &settings).unwrap();
    std::fs::create_dir_all(&dir).expect("the test graphs' folder");
    // Graphs of older inputs are never read again.
    for entry in std::fs::read_dir(&dir).into_iter().flatten().flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        if name.starts_with(&format!("{object}-")) && !name.starts_with(&stem) {
            let _ = std::fs::remove_file(entry.path());
        }
    }
    db.save(&db_path).expect("the grasps saved");
    graph.save(&graph_path).expect("the graph saved");
    (db, graph)
}
