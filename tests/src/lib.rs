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

/// [`Built`] for `object`, built once per test binary.
pub fn built(object: &str) -> &'static Built {
    use repose_planner::graph::{GraphSettings, build};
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
        let db = repose_planner::grasp::db::GraspDb::build(
            &cell,
            &robot,
            &collision,
            object,
            &repose_planner::grasp::AnnotationSettings::default(),
        )
        .unwrap();
        let settings = GraphSettings::for_object(cell.object(object).unwrap());
        let graph = build(&cell, &robot, &collision, &db, &settings).unwrap();
        Box::leak(Box::new(Built { cell, robot, collision, db, graph }))
    })
}
