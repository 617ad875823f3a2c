//! Replays that cannot be verified get a typed error naming the field.

mod common;

use common::*;
use rapier3d::prelude::Vec3;
use repose_verify::{Replay, VerifyError};

fn plan() -> serde_json::Value {
    let rest = stick_at(0.35, 0.0);
    let mut plan = Synth::new();
    approach_and_grasp(&mut plan, rest, rest.translation + Vec3::ZERO);
    plan.json()
}

fn field_of(doc: serde_json::Value) -> String {
    match Replay::parse(&doc.to_string()) {
        Err(VerifyError::Malformed { field, .. }) => field,
        other => panic!("expected a malformed-replay error, got {other:?}"),
    }
}

#[test]
fn the_failing_field_is_named() {
    let mut doc = plan();
    doc["frames"][3]["grip"] = "loose".into();
    assert_eq!(field_of(doc), "frames[3].grip");

    let mut doc = plan();
    doc["object"]["mass"] = (-1.0).into();
    assert_eq!(field_of(doc), "object.mass");

    let mut doc = plan();
    doc["frames"][5]["t"] = 0.0.into();
    assert_eq!(field_of(doc), "frames[5].t");

    let mut doc = plan();
    doc["frames"][2]["tcp"]["q"] = serde_json::json!([0.5, 0.0, 0.0, 0.0]);
    assert_eq!(field_of(doc), "frames[2].tcp");

    let mut doc = plan();
    doc["format"] = "repose-replay/2".into();
    assert_eq!(field_of(doc), "format");

    let mut doc = plan();
    doc["object"]["shape"] = serde_json::json!({"kind": "torus"});
    assert!(field_of(doc).starts_with("object.shape"));
}

#[test]
fn unknown_fields_are_ignored_and_optional_ones_defaulted() {
    let mut doc = plan();
    doc["viewer"] = serde_json::json!({"camera": [1, 2, 3]});
    doc["gripper"].as_object_mut().unwrap().remove("pad");
    for frame in doc["frames"].as_array_mut().unwrap() {
        frame.as_object_mut().unwrap().remove("force");
    }
    let replay = Replay::parse(&doc.to_string()).expect("parses");
    assert_eq!(replay.pad_size(), [0.022, 0.0375]);
}
