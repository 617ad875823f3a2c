//! Every Zenoh key expression repose uses, in one place. `<cell>` is a cell's name
//! (`ur3-2f85`), `<gripper>` a gripper's (`robotiq-2f85`), `<object>` an object's,
//! `<digest>` a graph's content digest (hex SHA-256), `<id>` a server's id.
//!
//! | key | kind | payload |
//! | --- | --- | --- |
//! | `repose/<cell>/plan` | queryable, *complete* | [`crate::PlanRequest`] → [`crate::PlanReply`]: any one server (the nearest) |
//! | `repose/<cell>/servers/<id>/plan` | queryable | the same, on that server only (clients pick one by load) |
//! | `repose/<cell>/servers/<id>/load` | publication | [`crate::ServerStatus`] whenever its load changes |
//! | `repose/<cell>/servers/<id>/status` | queryable | → [`crate::ServerStatus`] |
//! | `repose/<cell>/objects` | queryable | → [`crate::ObjectList`] |
//! | `repose/<cell>/precompute` | queryable | [`crate::PrecomputeRequest`] → [`crate::PrecomputeReply`] |
//! | `repose/<cell>/progress` | publication | [`crate::Progress`] |
//! | `repose/grasps/<gripper>/<object>` | queryable | → [`crate::GraspReply`] with the database (reads) |
//! | `repose/admin/grasps/<gripper>/<object>` | queryable | `?op=put` with a grasp database, `?op=delete` → [`crate::GraspReply`] (writes: their own key space, so an ACL can grant them to an admin certificate only) |
//! | `repose/graphs/<digest>` | queryable | → the graph file (framed, digest-checked bytes) |
//! | `repose/servers/<id>` | liveliness token | — (one per running server) |

/// The root of every repose key.
pub const ROOT: &str = "repose";

/// The cell's shared plan queryable: declared complete by every server, so Zenoh
/// gives a query to one (the nearest).
pub fn plan(cell: &str) -> String {
    format!("{ROOT}/{cell}/plan")
}

/// One server's own plan queryable.
pub fn server_plan(cell: &str, id: &str) -> String {
    format!("{ROOT}/{cell}/servers/{id}/plan")
}

/// Where one server publishes its load.
pub fn server_load(cell: &str, id: &str) -> String {
    format!("{ROOT}/{cell}/servers/{id}/load")
}

/// Every server's load publications for `cell`.
pub fn all_loads(cell: &str) -> String {
    format!("{ROOT}/{cell}/servers/*/load")
}

/// One server's status queryable.
pub fn server_status(cell: &str, id: &str) -> String {
    format!("{ROOT}/{cell}/servers/{id}/status")
}

/// Every server's status queryable for `cell`.
pub fn all_statuses(cell: &str) -> String {
    format!("{ROOT}/{cell}/servers/*/status")
}

/// The cell's object listing, answered by every server.
pub fn objects(cell: &str) -> String {
    format!("{ROOT}/{cell}/objects")
}

/// The cell's precompute queryable: every server answers for itself.
pub fn precompute(cell: &str) -> String {
    format!("{ROOT}/{cell}/precompute")
}

/// Where the cell's servers publish their progress.
pub fn progress(cell: &str) -> String {
    format!("{ROOT}/{cell}/progress")
}

/// Where grasp databases are read (writes go to [`admin_grasps`]).
pub fn grasps(gripper: &str, object: &str) -> String {
    format!("{ROOT}/grasps/{gripper}/{object}")
}

/// Where grasp databases are written (put, delete).
pub fn admin_grasps(gripper: &str, object: &str) -> String {
    format!("{ROOT}/admin/grasps/{gripper}/{object}")
}

/// Every grasp database of every server (for listing).
pub const ALL_GRASPS: &str = "repose/grasps/*/*";

/// A graph file by its digest, for servers fetching from a peer.
pub fn graph(digest: &str) -> String {
    format!("{ROOT}/graphs/{digest}")
}

/// A server's liveliness token, held while it runs.
pub fn server(id: &str) -> String {
    format!("{ROOT}/servers/{id}")
}

/// Every server's liveliness token.
pub const ALL_SERVERS: &str = "repose/servers/*";
