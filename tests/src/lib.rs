//! Shared helpers for repose's integration tests: where the official robot
//! descriptions live, and the project's default cell loaded once.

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
