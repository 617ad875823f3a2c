//! The JSON contract: a JSON Schema (draft 2020-12) per message a queryable takes
//! or gives, generated from the Rust types (`schemars`). The checked-in copies in
//! `proto/schema/` are what non-Rust clients read; `proto/tests/schema.rs` fails
//! when they drift from the types (`REPOSE_BLESS=1` rewrites them).

use schemars::{JsonSchema, schema_for};

use crate::{
    GraspReply, ObjectList, PlanReply, PlanRequest, PrecomputeReply, PrecomputeRequest, ServerStatus,
};

/// One schema: its file name under `proto/schema/`, what it describes, the schema.
pub struct Document {
    /// The file's name under `proto/schema/` (`plan-request.json`).
    pub file: &'static str,
    /// Which key's payload or answer it is.
    pub describes: &'static str,
    /// The JSON Schema.
    pub schema: serde_json::Value,
}

fn document<T: JsonSchema>(file: &'static str, describes: &'static str) -> Document {
    Document { file, describes, schema: serde_json::to_value(schema_for!(T)).expect("schemas are JSON") }
}

/// Every message's schema, in the order of the key table.
pub fn all() -> Vec<Document> {
    vec![
        document::<PlanRequest>(
            "plan-request.json",
            "the query payload of repose/<cell>/plan and …/servers/<id>/plan",
        ),
        document::<PlanReply>("plan-reply.json", "the answer of repose/<cell>/plan and …/servers/<id>/plan"),
        document::<ServerStatus>("server-status.json", "the answer of repose/<cell>/servers/<id>/status"),
        document::<ObjectList>("object-list.json", "the answer of repose/<cell>/objects"),
        document::<PrecomputeRequest>(
            "precompute-request.json",
            "the query payload of repose/<cell>/precompute",
        ),
        document::<PrecomputeReply>("precompute-reply.json", "the answer of repose/<cell>/precompute"),
        document::<GraspReply>("grasp-reply.json", "the answer of repose/grasps/… and repose/admin/grasps/…"),
    ]
}

/// A document as written to disk: pretty, with a final newline.
pub fn text(d: &Document) -> String {
    let mut s = serde_json::to_string_pretty(&d.schema).expect("schemas are JSON");
    s.push('\n');
    s
}
