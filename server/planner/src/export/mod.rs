//! Plan exports for other tools: the replay format `repose-replay/1`
//! (`../shared/spec/replay-format.md`, for simulators, viewers and drivers) and
//! URScript for a UR controller; ROS 2 `JointTrajectory` ([`ros`]); a 3D viewer page ([`viewer`]); pictures (storyboard and graph figure, SVG and PNG).

pub mod pictures;
pub mod replay;
pub mod ros;
pub mod urscript;
pub mod viewer;

/// Why a plan could not be exported.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    #[error("object `{0}`: a {1} has no replay shape (cylinder, box or mesh)")]
    Shape(String, &'static str),
    #[error("object `{object}`: mesh `{path}`: {message}")]
    Mesh { object: String, path: String, message: String },
    #[error("the trajectory has no points")]
    Empty,
    #[error(transparent)]
    Json(#[from] serde_json::Error),
    #[error("viewer: {path}: {message}")]
    Viewer { path: String, message: String },
    #[error(transparent)]
    Write(#[from] crate::codec::CodecError),
}
