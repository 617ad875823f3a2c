#![warn(missing_docs)]

//! Wire types of repose, shared by the server, the thin client and exported files.
//!
//! This crate owns the *shape* of data that crosses a process boundary (Zenoh
//! messages, cell files, replay files), the Zenoh key expressions ([`keys`]) and
//! the codecs ([`codec`]: bincode, and JSON whose contract [`schema`] generates). It has no geometry code: converting to and
//! from the planner's nalgebra types happens in `repose-planner::math`.

pub mod codec;
pub mod keys;
mod messages;
pub mod schema;

pub use messages::*;

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// A rigid pose as written on the wire and in files: position in metres and a unit
/// quaternion, scalar first (`[w, x, y, z]`), as in `repose-replay/1`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Pose {
    /// Position `[x, y, z]` in metres.
    pub p: [f64; 3],
    /// Orientation `[w, x, y, z]`, a unit quaternion.
    pub q: [f64; 4],
}

impl Pose {
    /// The identity pose.
    pub const IDENTITY: Pose = Pose { p: [0.0; 3], q: [1.0, 0.0, 0.0, 0.0] };
}

impl Default for Pose {
    fn default() -> Self {
        Self::IDENTITY
    }
}
