//! # repose-tools
//!
//! The offline commands of `repose-server`, each a thin command over the
//! planner's façade ([`repose_planner::Planner`]) or its parts, run in process
//! with no network: `report` (the demo), `graph`, `grasps`, `plan`,
//! `capability`, `bench`, `fit-capsules`, and `verify` (the independent physics
//! replay of `repose-verify`). The Zenoh server is `server/service`, which also
//! owns the binary and its command line.

pub mod bench;
pub mod capability;
pub mod demo;
pub mod fit;
pub mod graph;
pub mod grasps;
pub mod plan;
pub mod verify;
