//! The robot cell described in data: robot, table, gripper, obstacles and objects.
//!
//! A cell file is TOML (`assets/cells/*.toml`). This module owns its schema
//! ([`schema`]), its validation (`validate`) and the typed, validated [`Cell`] that
//! every later stage reads. Every error names the file and the field at fault.

pub mod schema;
mod validate;

use std::path::{Path, PathBuf};

pub use schema::{
    CellFile, GripperSection, ObjectSection, ObstacleSection, RobotSection, ShapeSpec, TableSection, UrDh,
};

/// The built-in default cell (UR3 + Robotiq 2F-85 on a table), embedded in the binary
/// so that the planner runs from any directory.
pub const BUILTIN_CELL_TOML: &str = include_str!("../../../../assets/cells/ur3_2f85.toml");
/// The robot description the built-in cell names, embedded as well.
pub const BUILTIN_URDF: &str = include_str!("../../../../assets/robots/ur3_2f85/ur3_2f85.urdf");
/// The label used in error messages for the embedded cell.
pub const BUILTIN_LABEL: &str = "<builtin>/assets/cells/ur3_2f85.toml";

/// Every built-in cell, embedded: (label, cell TOML, URDF). The first is the default.
/// Their objects are primitives and their descriptions have no meshes, so they read
/// no file.
const BUILTINS: [(&str, &str, &str); 2] = [
    (BUILTIN_LABEL, BUILTIN_CELL_TOML, BUILTIN_URDF),
    (
        "<builtin>/assets/cells/ur5_2f85.toml",
        include_str!("../../../../assets/cells/ur5_2f85.toml"),
        include_str!("../../../../assets/robots/ur5_2f85/ur5_2f85.urdf"),
    ),
];

/// Why a cell could not be loaded. Every variant names the file; field errors name
/// the field with its TOML path (`gripper.grip_force[1]`, `objects[0].mass`).
#[derive(Debug, thiserror::Error)]
pub enum CellError {
    #[error("{file}: cannot read: {error}")]
    Read { file: PathBuf, error: std::io::Error },
    #[error("{file}: field `{field}`: {message}")]
    Parse { file: PathBuf, field: String, message: String },
    #[error("{file}: field `{field}`: {message}")]
    Invalid { file: PathBuf, field: String, message: String },
}

/// Where a cell came from: a file on disk, or the embedded default.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum CellOrigin {
    File(PathBuf),
    Builtin,
}

/// A validated cell. Paths inside it are resolved (absolute or relative to the
/// process), so later stages need not know where the file was.
#[derive(Debug, Clone)]
pub struct Cell {
    pub origin: CellOrigin,
    /// The file label used in messages (path, or the builtin label).
    pub label: PathBuf,
    pub spec: CellFile,
    /// The robot description: its text, and the directory mesh paths are relative to.
    pub urdf_text: String,
    pub urdf_dir: PathBuf,
}

impl Cell {
    /// Loads and validates a cell file; the URDF and meshes it names are read
    /// relative to the file's directory.
    pub fn load(path: &Path) -> Result<Cell, CellError> {
        let text = std::fs::read_to_string(path)
            .map_err(|error| CellError::Read { file: path.to_owned(), error })?;
        Cell::from_text(&text, path, path.parent().unwrap_or(Path::new(".")))
    }

    /// The embedded default cell (the UR3). Its objects are primitives, so it reads no file.
    pub fn builtin() -> Cell {
        Self::embedded(BUILTINS[0])
    }

    /// Every built-in cell: the UR3 (the default) and the UR5.
    pub fn builtins() -> Vec<Cell> {
        BUILTINS.into_iter().map(Self::embedded).collect()
    }

    /// The built-in cell named `name` (`ur3-2f85`, `ur5-2f85`), if there is one.
    pub fn builtin_named(name: &str) -> Option<Cell> {
        // Lazily: each is parsed and validated only until one matches.
        BUILTINS.into_iter().map(Self::embedded).find(|c| c.spec.name == name)
    }

    fn embedded((label, toml, urdf): (&str, &str, &str)) -> Cell {
        let label = PathBuf::from(label);
        let spec = parse(toml, &label).expect("a builtin cell parses");
        let mut cell = Cell {
            origin: CellOrigin::Builtin,
            label,
            spec,
            urdf_text: urdf.to_owned(),
            urdf_dir: PathBuf::from("."),
        };
        validate::resolve_and_check(&mut cell, Path::new(".")).expect("a builtin cell is valid");
        cell
    }

    /// Parses and validates cell text given in memory; `label` names it in errors and
    /// `dir` is where relative paths start.
    pub fn from_text(text: &str, label: &Path, dir: &Path) -> Result<Cell, CellError> {
        let spec = parse(text, label)?;
        let urdf_path = dir.join(&spec.robot.urdf);
        let urdf_text = std::fs::read_to_string(&urdf_path).map_err(|e| CellError::Invalid {
            file: label.to_owned(),
            field: "robot.urdf".into(),
            message: format!("cannot read {}: {e}", urdf_path.display()),
        })?;
        let urdf_dir = urdf_path.parent().unwrap_or(Path::new(".")).to_owned();
        let mut cell = Cell {
            origin: CellOrigin::File(label.to_owned()),
            label: label.to_owned(),
            spec,
            urdf_text,
            urdf_dir,
        };
        validate::resolve_and_check(&mut cell, dir)?;
        Ok(cell)
    }

    /// The object of this cell with the given name.
    pub fn object(&self, name: &str) -> Option<&ObjectSection> {
        self.spec.objects.iter().find(|o| o.name == name)
    }

    /// The friction coefficient of `object` on the table: the pair's own figure,
    /// else the larger of the two surfaces' (see [`ObjectSection::table_friction`]).
    pub fn table_friction(&self, object: &ObjectSection) -> f64 {
        object.table_friction.unwrap_or(object.friction.max(self.spec.table.friction))
    }
}

/// Deserialises TOML, reporting the path of the offending field.
fn parse(text: &str, file: &Path) -> Result<CellFile, CellError> {
    let de = toml::Deserializer::parse(text).map_err(|e| CellError::Parse {
        file: file.to_owned(),
        field: "<syntax>".into(),
        message: e.to_string().trim().to_owned(),
    })?;
    serde_path_to_error::deserialize(de).map_err(|e| {
        let field = e.path().to_string();
        CellError::Parse { file: file.to_owned(), field, message: e.into_inner().message().to_owned() }
    })
}
