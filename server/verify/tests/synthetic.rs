//! The verifier against hand-written plans: the ones a planner must never make fail,
//! the physically sound ones pass.

mod common;

use common::*;
use rapier3d::prelude::*;
use repose_verify::{Fault, Model, simulate};

fn verdict(plan: &Synth) -> repose_verify::Outcome {
    simulate(&plan.replay(), &Model::default()).expect("the replay simulates")
}

#[test]
fn pick_and_place_passes() {
    let rest = stick_at(0.35, 0.0);
    let goal = stick_at(0.45, 0.05);
    let mut plan = Synth::new();
    let at = approach_and_grasp(&mut plan, rest, rest.translation);
    let lifted = at.prepend_translation(Vec3::ZERO);
    let held = at.inverse() * rest;
    let up = Pose::from_translation(Vec3::new(0.0, 0.0, 0.1)) * at;
    let over = Pose::from_translation(goal.translation - rest.translation) * up;
    let down_at = Pose::from_translation(goal.translation - rest.translation) * at;
    plan.segment("transfer", "closed", (0.032, 0.032), 235.0, 1.0, |s| {
        let tcp = lerp(lifted, up, s);
        (tcp, tcp * held)
    });
    plan.segment("transfer", "closed", (0.032, 0.032), 235.0, 1.0, |s| {
        let tcp = lerp(up, over, s);
        (tcp, tcp * held)
    });
    plan.segment("transfer", "closed", (0.032, 0.032), 235.0, 1.0, |s| {
        let tcp = lerp(over, down_at, s);
        (tcp, tcp * held)
    });
    plan.segment("release", "open", (0.032, 0.085), 0.0, 0.3, |_| (down_at, goal));
    plan.segment("depart", "open", (0.085, 0.085), 0.0, 1.0, |s| {
        (lerp(down_at, Pose::from_translation(Vec3::new(0.0, 0.0, 0.08)) * down_at, s), goal)
    });
    let outcome = verdict(&plan);
    assert!(outcome.passed(), "{outcome:?}");
}
