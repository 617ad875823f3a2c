//! The `repose-replay/1` document (`shared/spec/replay-format.md`) as this crate reads
//! it: parsing with the failing field named, validation, and interpolation between
//! frames. Unknown fields are ignored, as the spec asks of readers; the robot's joints
//! are not read (the arm is not simulated, only the TCP it carries).

use std::path::{Path, PathBuf};

use rapier3d::prelude::{Pose, Rotation, Vec3};
use serde::Deserialize;

use crate::VerifyError;

/// The format tag this reader understands.
pub const FORMAT: &str = "repose-replay/1";

/// The 2F-85's pad face, width × length (m), when the replay leaves `gripper.pad` out.
pub const DEFAULT_PAD_SIZE: [f64; 2] = [0.022, 0.0375];
/// Grip forces (N) the spec's readers assume when a frame has no `force`.
pub const DEFAULT_CLOSED_FORCE: f64 = 235.0;
pub const DEFAULT_SOFT_FORCE: f64 = 20.0;

#[derive(Debug, Clone, Deserialize)]
pub struct Replay {
    pub format: String,
    pub gravity: [f64; 3],
    pub table: Table,
    pub object: Object,
    pub gripper: Gripper,
    pub frames: Vec<Frame>,
    /// Where the file was read from: mesh paths are relative to it.
    #[serde(skip)]
    pub dir: PathBuf,
}

#[derive(Debug, Clone, Deserialize)]
pub struct Table {
    pub top_z: f64,
    pub center: [f64; 2],
    pub size: [f64; 2],
}

#[derive(Debug, Clone, Deserialize)]
pub struct Object {
    pub name: String,
    pub shape: Shape,
    pub mass: f64,
    pub com: [f64; 3],
    /// The object–table friction coefficient.
    pub friction: f64,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum Shape {
    Cylinder { radius: f64, length: f64 },
    Box { size: [f64; 3] },
    Mesh { path: String },
}

#[derive(Debug, Clone, Deserialize)]
pub struct Gripper {
    pub name: String,
    pub max_width: f64,
    #[serde(default)]
    pub pad: Option<Pad>,
}

#[derive(Debug, Clone, Deserialize)]
pub struct Pad {
    pub size: [f64; 2],
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Primitive {
    Transit,
    Approach,
    Grasp,
    Release,
    Depart,
    Transfer,
    Slide,
    Droop,
}

impl Primitive {
    pub fn name(self) -> &'static str {
        match self {
            Primitive::Transit => "transit",
            Primitive::Approach => "approach",
            Primitive::Grasp => "grasp",
            Primitive::Release => "release",
            Primitive::Depart => "depart",
            Primitive::Transfer => "transfer",
            Primitive::Slide => "slide",
            Primitive::Droop => "droop",
        }
    }

    /// The object is meant to keep touching the table through this primitive.
    pub fn keeps_table_contact(self) -> bool {
        matches!(self, Primitive::Slide | Primitive::Droop)
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Grip {
    Open,
    Closed,
    Soft,
}

#[derive(Debug, Clone, Deserialize)]
pub struct Frame {
    pub t: f64,
    pub primitive: Primitive,
    pub tcp: WirePose,
    pub width: f64,
    pub grip: Grip,
    #[serde(default)]
    pub force: Option<f64>,
    pub object: WirePose,
}

impl Frame {
    /// The normal force each pad presses with, N (0 when open).
    pub fn grip_force(&self) -> f64 {
        match (self.grip, self.force) {
            (Grip::Open, _) => 0.0,
            (_, Some(f)) => f,
            (Grip::Closed, None) => DEFAULT_CLOSED_FORCE,
            (Grip::Soft, None) => DEFAULT_SOFT_FORCE,
        }
    }
}

#[derive(Debug, Clone, Copy, Deserialize)]
pub struct WirePose {
    pub p: [f64; 3],
    /// Scalar first: `[w, x, y, z]`.
    pub q: [f64; 4],
}

impl WirePose {
    pub fn to_pose(self) -> Pose {
        let [w, x, y, z] = self.q.map(|c| c as f32);
        let [px, py, pz] = self.p.map(|c| c as f32);
        Pose::from_parts(Vec3::new(px, py, pz), Rotation::from_xyzw(x, y, z, w).normalize())
    }
}

impl Replay {
    /// Reads and validates a replay file.
    pub fn load(path: &Path) -> Result<Replay, VerifyError> {
        let text = std::fs::read_to_string(path)
            .map_err(|source| VerifyError::Io { path: path.to_path_buf(), source })?;
        let mut replay = Replay::parse(&text)?;
        replay.dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        Ok(replay)
    }

    /// Parses and validates a replay document.
    pub fn parse(text: &str) -> Result<Replay, VerifyError> {
        let de = &mut serde_json::Deserializer::from_str(text);
        let replay: Replay = serde_path_to_error::deserialize(de).map_err(|e| VerifyError::Malformed {
            field: e.path().to_string(),
            reason: e.inner().to_string(),
        })?;
        replay.validate()?;
        Ok(replay)
    }

    pub fn pad_size(&self) -> [f64; 2] {
        self.gripper.pad.as_ref().map_or(DEFAULT_PAD_SIZE, |p| p.size)
    }

    pub fn duration(&self) -> f64 {
        self.frames.last().map_or(0.0, |f| f.t) - self.frames[0].t
    }

    /// The frame whose interval `[t_i, t_{i+1})` holds `t` (the last frame past the end).
    pub fn frame_at(&self, t: f64) -> usize {
        self.frames.partition_point(|f| f.t <= t).saturating_sub(1)
    }

    /// The TCP pose and jaw width at `t`: linear in position and width, slerp in rotation.
    pub fn tcp_at(&self, t: f64) -> (Pose, f64) {
        let i = self.frame_at(t);
        let a = &self.frames[i];
        let Some(b) = self.frames.get(i + 1) else {
            return (a.tcp.to_pose(), a.width);
        };
        let s = ((t - a.t) / (b.t - a.t)).clamp(0.0, 1.0);
        let (from, mut to) = (a.tcp.to_pose(), b.tcp.to_pose());
        // q and -q are one rotation: interpolate the short way (writers may flip signs).
        if from.rotation.dot(to.rotation) < 0.0 {
            to.rotation = -to.rotation;
        }
        let pose = from.lerp(&to, s as f32);
        (pose, a.width + (b.width - a.width) * s)
    }

    fn validate(&self) -> Result<(), VerifyError> {
        let bad =
            |field: String, reason: &str| Err(VerifyError::Malformed { field, reason: reason.to_string() });
        if self.format != FORMAT {
            return bad("format".into(), &format!("expected \"{FORMAT}\""));
        }
        if self.frames.len() < 2 {
            return bad("frames".into(), "a plan needs at least two frames");
        }
        let finite = |v: &[f64]| v.iter().all(|c| c.is_finite());
        if !finite(&self.gravity) {
            return bad("gravity".into(), "not finite");
        }
        if !finite(&[self.table.top_z]) || !(self.table.size.iter().all(|s| *s > 0.0)) {
            return bad("table".into(), "sizes must be positive and finite");
        }
        let o = &self.object;
        if !(o.mass > 0.0 && o.mass.is_finite()) {
            return bad("object.mass".into(), "must be positive");
        }
        if !(o.friction >= 0.0 && o.friction.is_finite()) {
            return bad("object.friction".into(), "must be non-negative");
        }
        if !finite(&o.com) {
            return bad("object.com".into(), "not finite");
        }
        let dims_ok = match &o.shape {
            Shape::Cylinder { radius, length } => *radius > 0.0 && *length > 0.0,
            Shape::Box { size } => size.iter().all(|s| *s > 0.0),
            Shape::Mesh { path } => !path.is_empty(),
        };
        if !dims_ok {
            return bad("object.shape".into(), "dimensions must be positive");
        }
        if self.gripper.max_width.partial_cmp(&0.0).is_none_or(|o| o.is_le()) {
            return bad("gripper.max_width".into(), "must be positive");
        }
        if !self.pad_size().iter().all(|s| *s > 0.0) {
            return bad("gripper.pad.size".into(), "must be positive");
        }
        for (i, f) in self.frames.iter().enumerate() {
            let at = |name: &str| format!("frames[{i}].{name}");
            if !f.t.is_finite() || (i > 0 && f.t <= self.frames[i - 1].t) {
                return bad(at("t"), "times must be finite and strictly increasing");
            }
            for (name, pose) in [("tcp", &f.tcp), ("object", &f.object)] {
                let norm = pose.q.iter().map(|c| c * c).sum::<f64>().sqrt();
                if !finite(&pose.p) || !finite(&pose.q) || (norm - 1.0).abs() > 1e-3 {
                    return bad(at(name), "needs a finite position and a unit quaternion");
                }
            }
            if !(f.width >= 0.0 && f.width <= self.gripper.max_width + 1e-3) {
                return bad(at("width"), "must lie within 0..gripper.max_width");
            }
            if let Some(force) = f.force
                && !(force >= 0.0 && force.is_finite())
            {
                return bad(at("force"), "must be non-negative");
            }
        }
        Ok(())
    }
}
