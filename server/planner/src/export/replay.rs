//! The replay format `repose-replay/1`, field for field as its spec
//! (`../shared/spec/replay-format.md`) writes it: JSON, SI units, poses as
//! `{"p": [x, y, z], "q": [w, x, y, z]}`, frames with strictly increasing `t`.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::ExportError;
use crate::cell::{Cell, ShapeSpec};
use crate::math::{Iso, iso_to_wire};
use crate::motion::{Grip, Motion, Trajectory};
use repose_proto::Pose;

pub const FORMAT: &str = "repose-replay/1";

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Replay {
    pub format: String,
    pub gravity: [f64; 3],
    pub table: Table,
    pub object: Object,
    pub gripper: Gripper,
    pub robot: Robot,
    pub frames: Vec<Frame>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Table {
    pub top_z: f64,
    pub center: [f64; 2],
    pub size: [f64; 2],
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Object {
    pub name: String,
    pub shape: Shape,
    pub mass: f64,
    pub com: [f64; 3],
    pub friction: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum Shape {
    Cylinder {
        radius: f64,
        length: f64,
    },
    Box {
        size: [f64; 3],
    },
    /// STL or OBJ in the object frame, relative to the replay file.
    Mesh {
        path: String,
    },
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Gripper {
    pub name: String,
    pub max_width: f64,
    pub pad: Pad,
}

/// One flat pad: `size` = width along TCP x, length along TCP z, metres.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Pad {
    pub size: [f64; 2],
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Robot {
    pub name: String,
    /// World pose of the controller's base frame (UR: the DH base frame `base`).
    pub base: Pose,
    pub joints: Vec<String>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Frame {
    pub t: f64,
    pub primitive: Motion,
    pub joints: [f64; 6],
    pub tcp: Pose,
    pub width: f64,
    pub grip: Grip,
    /// The grip normal force each pad presses with, N (0 when open).
    pub force: f64,
    pub object: Pose,
}

fn pose(iso: &Iso) -> Pose {
    iso_to_wire(iso)
}

impl Replay {
    /// The replay of `trajectory` moving `object` in `cell`. A mesh object is
    /// referred to as `mesh_path` (relative to where the replay will be written;
    /// [`Replay::write`] copies the mesh there).
    pub fn new(cell: &Cell, object: &str, trajectory: &Trajectory) -> Result<Replay, ExportError> {
        let spec = &cell.spec;
        let section =
            cell.object(object).ok_or_else(|| ExportError::Shape(object.into(), "missing object"))?;
        let shape = match &section.shape {
            ShapeSpec::Cylinder { radius, length } => Shape::Cylinder { radius: *radius, length: *length },
            ShapeSpec::Box { size } => Shape::Box { size: *size },
            ShapeSpec::Mesh { path, scale } => {
                if (*scale - 1.0).abs() > 1e-12 {
                    return Err(ExportError::Mesh {
                        object: object.into(),
                        path: path.display().to_string(),
                        message: format!(
                            "scale {scale}: the replay format has no scale; export the mesh in metres"
                        ),
                    });
                }
                let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
                Shape::Mesh { path: name }
            }
            ShapeSpec::Sphere { .. } => return Err(ExportError::Shape(object.into(), "sphere")),
        };
        if trajectory.points.is_empty() {
            return Err(ExportError::Empty);
        }
        let robot = crate::math::iso_from_wire(&spec.robot.base);
        Ok(Replay {
            format: FORMAT.into(),
            gravity: [0.0, 0.0, -9.81],
            table: Table { top_z: spec.table.top_z, center: spec.table.center, size: spec.table.size },
            object: Object {
                name: object.into(),
                shape,
                mass: section.mass,
                com: section.com,
                // The object–table pair's coefficient: what a simulator of the
                // plan needs, and what the planner's mechanics used.
                friction: cell.table_friction(section),
            },
            gripper: Gripper {
                name: spec.gripper.name.clone(),
                max_width: spec.gripper.stroke[1],
                pad: Pad { size: spec.gripper.pad_size },
            },
            robot: Robot {
                name: spec.robot.name.clone(),
                base: pose(&robot),
                // The spec's names: the URDF joint names without `_joint`.
                joints: spec.robot.joints.iter().map(|j| j.trim_end_matches("_joint").to_string()).collect(),
            },
            frames: trajectory
                .points
                .iter()
                .map(|w| Frame {
                    t: w.t,
                    primitive: w.motion,
                    joints: w.joints,
                    tcp: pose(&w.tcp),
                    width: w.width,
                    grip: w.grip,
                    force: w.force,
                    object: pose(&w.object),
                })
                .collect(),
        })
    }

    /// Writes the replay to `path` atomically (and a mesh object's file beside it).
    pub fn write(&self, cell: &Cell, path: &Path) -> Result<(), ExportError> {
        if let Shape::Mesh { path: name } = &self.object.shape
            && let Some(section) = cell.object(&self.object.name)
            && let ShapeSpec::Mesh { path: source, .. } = &section.shape
        {
            let source = source.clone();
            let bytes = std::fs::read(&source).map_err(|e| ExportError::Mesh {
                object: self.object.name.clone(),
                path: source.display().to_string(),
                message: e.to_string(),
            })?;
            let dir = path.parent().unwrap_or(Path::new("."));
            crate::codec::write_atomic(&dir.join(name), &bytes)?;
        }
        let json = serde_json::to_vec_pretty(self)?;
        crate::codec::write_atomic(path, &json)?;
        Ok(())
    }
}
