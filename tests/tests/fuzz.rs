//! Every decoder against random and mutated bytes: plan and precompute requests
//! (the wire), the grasp database file and the graph file (the disk cache, and
//! what peers send). Each must return a typed error or a value, never panic. The
//! files' payloads are mutated *inside* a valid frame (header and checksum
//! recomputed), so the bincode decoding itself is exercised, not just the checksum.

use std::path::Path;
use std::sync::OnceLock;

use proptest::prelude::*;
use repose_planner::graph::GraphSettings;
use repose_planner::graph::build::build;
use repose_planner::grasp::AnnotationSettings;
use repose_planner::grasp::db::GraspDb;
use repose_planner::{Cell, CollisionModel, CollisionSettings, RobotModel};
use repose_proto::{PlanRequest, PrecomputeRequest, codec};
use sha2::{Digest, Sha256};

/// A small, real grasp database and graph of the stick, as framed file bytes.
fn files() -> &'static (Vec<u8>, Vec<u8>) {
    static F: OnceLock<(Vec<u8>, Vec<u8>)> = OnceLock::new();
    F.get_or_init(|| {
        let cell = Cell::builtin();
        let robot = RobotModel::from_cell(&cell).unwrap();
        let collision = CollisionModel::new(&cell, &robot, CollisionSettings::default()).unwrap();
        let settings = AnnotationSettings { contact_samples: 40, ..Default::default() };
        let db = GraspDb::build(&cell, &robot, &collision, "stick", &settings).unwrap();
        let graph_settings =
            GraphSettings { grid_spacing: 0.2, yaw_steps: 2, roll_step_deg: 90.0, ..Default::default() };
        let graph = build(&cell, &robot, &collision, &db, &graph_settings).unwrap();
        let graph_bytes =
            repose_planner::codec::encode_framed(&repose_planner::graph::FORMAT, &graph).unwrap();
        (db.to_bytes().unwrap(), graph_bytes)
    })
}

/// The frame of `repose_planner::codec` (magic, version, length, SHA-256) around
/// a new payload: the header of `framed` with its length and checksum redone.
fn reframe(framed: &[u8], payload: &[u8]) -> Vec<u8> {
    let mut out = framed[..12].to_vec();
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(&Sha256::digest(payload));
    out.extend_from_slice(payload);
    out
}

/// `bytes` with flips, overwrites, insertions and a truncation applied.
fn mutate(bytes: &[u8], edits: &[(usize, u8, u8)], cut: Option<usize>) -> Vec<u8> {
    let mut out = bytes.to_vec();
    for &(at, kind, value) in edits {
        if out.is_empty() {
            out.push(value);
            continue;
        }
        let i = at % out.len();
        match kind % 4 {
            0 => out[i] ^= value | 1,
            1 => out[i] = value,
            2 => out.insert(i, value),
            _ => {
                out.remove(i);
            }
        }
    }
    if let Some(c) = cut {
        out.truncate(c % (out.len() + 1));
    }
    out
}

fn edits() -> impl Strategy<Value = (Vec<(usize, u8, u8)>, Option<usize>)> {
    (prop::collection::vec((any::<usize>(), any::<u8>(), any::<u8>()), 1..8), any::<Option<usize>>())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, ..ProptestConfig::default() })]

    #[test]
    fn plan_requests(random in prop::collection::vec(any::<u8>(), 0..512), (e, cut) in edits()) {
        let _ = codec::decode::<PlanRequest>(&random);
        let valid = codec::encode(&PlanRequest::scenario("stick-one-transition"));
        let _ = codec::decode::<PlanRequest>(&mutate(&valid, &e, cut));
    }

    #[test]
    fn precompute_requests(random in prop::collection::vec(any::<u8>(), 0..512), (e, cut) in edits()) {
        let _ = codec::decode::<PrecomputeRequest>(&random);
        let valid = codec::encode(&PrecomputeRequest::new(&["stick".to_string()]));
        let _ = codec::decode::<PrecomputeRequest>(&mutate(&valid, &e, cut));
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 128, ..ProptestConfig::default() })]

    #[test]
    fn grasp_database_files((e, cut) in edits()) {
        let (db, _) = files();
        let path = Path::new("fuzz.grasps");
        let _ = GraspDb::from_bytes(&mutate(db, &e, cut), path, None);
        let mutated = mutate(&db[52..], &e, cut);
        let _ = GraspDb::from_bytes(&reframe(db, &mutated), path, None);
    }

    #[test]
    fn graph_files((e, cut) in edits()) {
        let (_, graph) = files();
        let path = Path::new("fuzz.graph");
        let format = &repose_planner::graph::FORMAT;
        let decode = |b: &[u8]| repose_planner::codec::decode_framed::<repose_planner::graph::Graph>(format, b, path);
        let _ = decode(&mutate(graph, &e, cut));
        let _ = decode(&reframe(graph, &mutate(&graph[52..], &e, cut)));
    }
}

/// The frame's header really is 52 bytes and `reframe` rebuilds it exactly (else
/// the mutated payloads would never reach the decoder).
#[test]
fn reframing_a_payload_unchanged_gives_the_file_back() {
    let (db, graph) = files();
    assert_eq!(&reframe(db, &db[52..]), db);
    assert_eq!(&reframe(graph, &graph[52..]), graph);
    assert!(GraspDb::from_bytes(db, Path::new("db"), None).is_ok());
}
