//! Named repose tasks (`assets/scenarios/*.toml`): an object, a start pose resting
//! on the table, a goal pose (resting, or tilted with one end on the table), the
//! search mode, extra obstacles, and why the task poses the problem it does.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::cell::{Cell, ObstacleSection};
use crate::graph::poses::{bouquet_pose, placement_pose};
use crate::graph::{GraphSettings, Mode};
use crate::math::Iso;
use crate::placement::{PlacementSettings, stable_placements};

/// A pose on the table, by stable placement, position and yaw; with `pitch_deg`,
/// the placement pivoted up about the table contact of its −x end, which sits at
/// `(x, y)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TablePose {
    pub placement: usize,
    pub x: f64,
    pub y: f64,
    pub yaw_deg: f64,
    #[serde(default)]
    pub pitch_deg: Option<f64>,
}

/// A scenario file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    pub name: String,
    pub object: String,
    pub mode: ModeName,
    /// Why these poses pose the paper's problem in this cell.
    pub why: String,
    pub start: TablePose,
    pub goal: TablePose,
    #[serde(default)]
    pub obstacles: Vec<ObstacleSection>,
    /// Whether lifted transfers are allowed (default yes). `false` states the
    /// paper's premise that the arm cannot fully lift the object.
    #[serde(default = "yes")]
    pub lift: bool,
    /// Keep the start's and goal's roll about an axisymmetric object's axis as
    /// given (default no: any roll is the same physical state, see
    /// [`crate::graph::QueryOptions::strict_roll`]).
    #[serde(default)]
    pub strict_roll: bool,
    /// The structure the paper reports, which the tests hold the plan to.
    pub expect: Expect,
}

fn yes() -> bool {
    true
}

/// Expected plan structure.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Expect {
    /// Runs of consecutive droop edges (each run is one in-hand grasp transition).
    pub droop_runs: usize,
    /// Release–regrasp pairs (the initial grasp not counted).
    pub releases: usize,
    /// The plan slides before its first regrasp or droop.
    #[serde(default)]
    pub slide_first: bool,
    /// Regrasp-only and droop-only find no path: only the combination solves it.
    #[serde(default)]
    pub only_combined: bool,
}

/// Mode names as written in files.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ModeName {
    RegraspOnly,
    DroopOnly,
    Combined,
}

impl From<ModeName> for Mode {
    fn from(m: ModeName) -> Mode {
        match m {
            ModeName::RegraspOnly => Mode::RegraspOnly,
            ModeName::DroopOnly => Mode::DroopOnly,
            ModeName::Combined => Mode::Combined,
        }
    }
}

/// Why a scenario could not be used.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    #[error("{file}: {message}")]
    Read { file: PathBuf, message: String },
    #[error("{file}: {field}: {message}")]
    Invalid { file: PathBuf, field: String, message: String },
}

/// The built-in scenarios, embedded so a bare name works from any directory: the
/// paper's four experiments in its order. (An extra duck-board task, set 2
/// task 1's structure on the board, was dropped when the mechanics gained their
/// margins: its end-held tilted slides need 1.84× the firm grip's capacity with
/// the safety factor 2, so it was never robustly feasible.)
pub const BUILTIN: [(&str, &str); 4] = [
    ("stick-one-transition", include_str!("../../../assets/scenarios/stick-one-transition.toml")),
    ("stick-two-transitions", include_str!("../../../assets/scenarios/stick-two-transitions.toml")),
    ("stick-slide-regrasp-droop", include_str!("../../../assets/scenarios/stick-slide-regrasp-droop.toml")),
    ("duckboard-slide-droop", include_str!("../../../assets/scenarios/duckboard-slide-droop.toml")),
];

/// The directory of the built-in scenarios in the source tree.
pub fn scenario_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/scenarios")
}

impl Scenario {
    /// A built-in scenario by name only (never a file: what a server accepts from
    /// the network).
    pub fn builtin(name: &str) -> Result<Scenario, ScenarioError> {
        if name.ends_with(".toml") || name.contains('/') {
            return Err(ScenarioError::Read {
                file: PathBuf::from(name),
                message: "a server plans built-in scenarios by name, not files".into(),
            });
        }
        Scenario::load(name)
    }

    /// Loads a scenario file (a path ending in `.toml`), or a built-in scenario by name.
    pub fn load(name_or_path: &str) -> Result<Scenario, ScenarioError> {
        let (path, text) = if name_or_path.ends_with(".toml") {
            let path = PathBuf::from(name_or_path);
            let text = std::fs::read_to_string(&path)
                .map_err(|e| ScenarioError::Read { file: path.clone(), message: e.to_string() })?;
            (path, text)
        } else {
            let path = scenario_dir().join(format!("{name_or_path}.toml"));
            let Some((_, text)) = BUILTIN.iter().find(|(n, _)| *n == name_or_path) else {
                let have: Vec<&str> = BUILTIN.iter().map(|(n, _)| *n).collect();
                return Err(ScenarioError::Read {
                    file: path,
                    message: format!("no built-in scenario `{name_or_path}` (have: {})", have.join(", ")),
                });
            };
            (path, text.to_string())
        };
        toml::from_str(&text).map_err(|e| ScenarioError::Read { file: path, message: e.to_string() })
    }

    /// The scenario's query on `graph`: its start and goal attached, lifts and goal
    /// rolls as the scenario says, searchable in every mode (the tests compare
    /// them). A server connects for the scenario's mode only ([`crate::graph::Query::for_mode`]).
    pub fn query<'g>(
        &self,
        graph: &'g crate::graph::Graph,
        world: &'g crate::graph::build::World<'g>,
        start: &Iso,
        goal: &Iso,
    ) -> crate::graph::Query<'g> {
        let options =
            crate::graph::QueryOptions { mode: None, lift: self.lift, strict_roll: self.strict_roll };
        crate::graph::Query::with_options(graph, world, start, goal, options)
    }

    /// The cell with the scenario's obstacles added.
    pub fn cell(&self, base: &Cell) -> Cell {
        let mut cell = base.clone();
        cell.spec.obstacles.extend(self.obstacles.iter().cloned());
        cell
    }

    /// Start and goal object poses in `cell` (placements as the graph samples them).
    pub fn poses(&self, cell: &Cell, settings: &GraphSettings) -> Result<(Iso, Iso), ScenarioError> {
        let invalid = |field: &str, message: String| ScenarioError::Invalid {
            file: PathBuf::from(&self.name),
            field: field.into(),
            message,
        };
        let object = cell
            .object(&self.object)
            .ok_or_else(|| invalid("object", format!("no object `{}` in the cell", self.object)))?;
        let placements = stable_placements(
            object,
            &PlacementSettings { roll_step_deg: settings.roll_step_deg, ..Default::default() },
        )
        .map_err(|e| invalid("object", e.to_string()))?;
        let pose = |field: &str, t: &TablePose| -> Result<Iso, ScenarioError> {
            let pl = placements.get(t.placement).ok_or_else(|| {
                invalid(field, format!("placement {} of {}", t.placement, placements.len()))
            })?;
            let yaw = t.yaw_deg.to_radians();
            Ok(match t.pitch_deg {
                None => placement_pose(cell, pl, t.x, t.y, yaw),
                Some(p) => bouquet_pose(cell, object, pl, p.to_radians(), t.x, t.y, yaw).0,
            })
        };
        Ok((pose("start", &self.start)?, pose("goal", &self.goal)?))
    }
}
