//! The verifier against hand-written plans: the mistakes a planner could make must
//! fail, the physically sound plans pass. The plans are geometry written here (see
//! `common`), their expected outcome the statics of each case, worked in comments.

mod common;

use common::*;
use rapier3d::prelude::*;
use repose_verify::{Fault, Model, Outcome, simulate};

fn outcome(plan: &Synth) -> Outcome {
    simulate(&plan.replay(), &Model::default()).expect("the replay simulates")
}

/// Lifts the stick at `grasp`, carries it by `shift`, puts it down and lets go.
fn pick_and_place(force: f64, offset: f32, shift: Vec3) -> Synth {
    let rest = stick_at(0.35, 0.0);
    let goal = Pose::from_translation(shift) * rest;
    let mut plan = Synth::new();
    let at = approach_and_grasp(&mut plan, rest, rest * Vec3::new(offset, 0.0, 0.0));
    let held = at.inverse() * rest;
    let up = Pose::from_translation(Vec3::new(0.0, 0.0, 0.1)) * at;
    let over = Pose::from_translation(shift) * up;
    let down_at = Pose::from_translation(shift) * at;
    for (a, b) in [(at, up), (up, over), (over, down_at)] {
        plan.segment("transfer", "closed", (0.032, 0.032), force, 1.0, |s| {
            let tcp = lerp(a, b, s);
            (tcp, tcp * held)
        });
    }
    plan.segment("release", "open", (0.032, 0.085), 0.0, 0.3, |_| (down_at, goal));
    let away = Pose::from_translation(Vec3::new(0.0, 0.0, 0.08)) * down_at;
    plan.segment("depart", "open", (0.085, 0.085), 0.0, 1.0, |s| (lerp(down_at, away, s), goal));
    plan
}

/// The stick pitched by `pitch` about the bottom of its far (−x) end.
fn pitched(rest: Pose, pitch: f32) -> Pose {
    let pivot = rest * Vec3::new(-LENGTH / 2.0, 0.0, -RADIUS);
    Pose::from_translation(pivot)
        * Pose::from_rotation(Rotation::from_rotation_y(-pitch))
        * Pose::from_translation(-pivot)
        * rest
}

/// Grasps the stick `offset` from its centre towards the +x end and droops it up to
/// `pitch` and back down: the TCP keeps its orientation and follows the grasp point
/// on the arc about the far end, so the in-hand angle equals the pitch.
fn droop_up_and_down(grip: &'static str, force: f64, offset: f32, pitch: f32) -> Synth {
    let rest = stick_at(0.35, 0.0);
    let mut plan = Synth::new();
    let grasp = rest * Vec3::new(offset, 0.0, 0.0);
    approach_and_grasp(&mut plan, rest, grasp);
    let hand = |p: f32| {
        let object = pitched(rest, p);
        (above(object * Vec3::new(offset, 0.0, 0.0), 0.0), object)
    };
    plan.segment("droop", grip, (0.032, 0.032), force, 3.0, |s| hand(pitch * s));
    plan.segment("droop", grip, (0.032, 0.032), force, 3.0, |s| hand(pitch * (1.0 - s)));
    let at = above(grasp, 0.0);
    plan.segment("release", "open", (0.032, 0.085), 0.0, 0.3, |_| (at, rest));
    plan.segment("depart", "open", (0.085, 0.085), 0.0, 1.0, |s| (lerp(at, above(grasp, 0.08), s), rest));
    plan
}

#[test]
fn pick_and_place_passes() {
    let outcome = outcome(&pick_and_place(235.0, 0.0, Vec3::new(0.1, 0.05, 0.0)));
    assert!(outcome.passed(), "{outcome:?}");
    let [position, angle] = outcome.final_error.expect("ran to the end");
    assert!(position < 0.005 && angle < 1.0, "{outcome:?}");
}

/// Held 0.25 m from the COM, the stick's weight turns it in a 20 N grip: the gravity
/// torque m g a = 0.28 · 9.81 · 0.25 = 0.69 N·m, against the pads' torsional
/// capacity μ F (r₊ + r₋) ≈ 0.9 · 20 · 0.013 = 0.23 N·m, so the far end stays down.
#[test]
fn droop_up_and_down_passes() {
    let outcome = outcome(&droop_up_and_down("soft", 20.0, 0.25, 25f32.to_radians()));
    assert!(outcome.passed(), "{outcome:?}");
    assert!(outcome.max_deviation[1] < 3.0, "the droop follows the plan: {outcome:?}");
}

/// A closed grip (235 N: capacity ≈ 2.7 N·m ≫ 0.69 N·m) does not let the stick turn:
/// the hand lifts it level and its far end leaves the table.
#[test]
fn droop_in_a_closed_grip_fails() {
    let outcome = outcome(&droop_up_and_down("closed", 235.0, 0.25, 25f32.to_radians()));
    let failure = outcome.failure.expect("a closed grip cannot droop");
    assert_eq!(failure.primitive, "droop", "{failure}");
    assert!(matches!(failure.fault, Fault::LostTableContact { .. } | Fault::Diverged { .. }), "{failure}");
}

/// Held at the COM, gravity has no lever about the jaw axis: nothing turns the stick
/// in hand, and it rises level.
#[test]
fn droop_held_at_the_com_fails() {
    let outcome = outcome(&droop_up_and_down("soft", 20.0, 0.0, 25f32.to_radians()));
    let failure = outcome.failure.expect("nothing droops at the COM");
    assert_eq!(failure.primitive, "droop", "{failure}");
}

/// An open hand moving 16 mm above the table across the stick: a pad hits it.
#[test]
fn open_finger_through_the_object_fails() {
    let rest = stick_at(0.35, 0.0);
    let mut plan = Synth::new();
    let (from, to) = (above(Vec3::new(0.45, -0.15, RADIUS), 0.0), above(Vec3::new(0.45, 0.15, RADIUS), 0.0));
    plan.segment("transit", "open", (0.085, 0.085), 0.0, 3.0, |s| (lerp(from, to, s), rest));
    let failure = outcome(&plan).failure.expect("the pad sweeps through the stick");
    assert_eq!(failure.primitive, "transit", "{failure}");
    assert!(matches!(failure.fault, Fault::FingerInObject { .. } | Fault::Diverged { .. }), "{failure}");
}

/// Slid sideways 20 cm, held 0.3 m from its centre at 5 N: the table's drag
/// μ m g = 0.4 · 0.28 · 9.81 = 1.1 N acts about 0.3 m from the grasp, 0.33 N·m about
/// the vertical, against a pad capacity about that axis of
/// F (e₊ + e₋) + μ F d ≈ 5 · 0.022 + 0.9 · 5 · 0.032 = 0.25 N·m.
#[test]
fn long_slide_far_from_the_com_at_low_force_fails() {
    let rest = stick_at(0.35, 0.0);
    let mut plan = Synth::new();
    let grasp = rest * Vec3::new(0.3, 0.0, 0.0);
    let at = approach_and_grasp(&mut plan, rest, grasp);
    let shift = Vec3::new(0.0, 0.2, 0.0);
    let held = at.inverse() * rest;
    let end = Pose::from_translation(shift) * at;
    plan.segment("slide", "closed", (0.032, 0.032), 5.0, 2.0, |s| {
        let tcp = lerp(at, end, s);
        (tcp, tcp * held)
    });
    let failure = outcome(&plan).failure.expect("the stick turns in the grasp");
    assert_eq!(failure.primitive, "slide", "{failure}");
    assert!(matches!(failure.fault, Fault::TurnedInClosedGrip { .. }), "{failure}");
}

/// Lifted 0.3 m from its centre at 20 N: the gravity torque 0.82 N·m exceeds the
/// pads' torsional capacity ≈ 0.23 N·m, and the stick swings down in the hand.
#[test]
fn lift_the_grip_cannot_hold_fails() {
    let outcome = outcome(&pick_and_place(20.0, 0.3, Vec3::new(0.0, 0.05, 0.0)));
    let failure = outcome.failure.expect("the grip cannot hold the stick level");
    assert_eq!(failure.primitive, "transfer", "{failure}");
}

/// The same lift at the full 235 N (capacity ≈ 2.7 N·m) holds.
#[test]
fn lift_far_from_the_com_at_full_force_passes() {
    let outcome = outcome(&pick_and_place(235.0, 0.3, Vec3::new(0.0, 0.05, 0.0)));
    assert!(outcome.passed(), "{outcome:?}");
}

/// The stick at rest, given a roll of 0.5 rad/s about its axis, comes to rest: the
/// simulated prism loses energy rolling, as a real stick does (rapier's round
/// cylinder on a box gained it, spinning up to 5 rad/s in 2 s).
#[test]
fn a_rolling_stick_comes_to_rest() {
    let rest = stick_at(0.35, 0.0);
    let mut plan = Synth::new();
    plan.segment("transit", "open", (0.085, 0.085), 0.0, 2.0, |_| (above(rest.translation, 0.3), rest));
    let replay = plan.replay();
    let model = Model::default();
    let mut scene = repose_verify::scene::Scene::build(&replay, &model).unwrap();
    scene.world.bodies[scene.object].set_angvel(Vec3::new(0.5, 0.0, 0.0), true);
    for _ in 0..1000 {
        scene.world.step();
    }
    let spin = scene.world.bodies[scene.object].angvel().length();
    assert!(spin < 0.1, "still turning at {spin} rad/s after 2 s");
}

/// Yawed 90° about its centre in 3 s, held 0.16 m from it at the sweep's weakest
/// grip and most table friction (235 N × 0.75, pad μ 0.9 × 0.7, torsion × 0.5,
/// table μ 0.4 × 1.3, mass × 0.9), the hand tilted 30° about the jaw axis so that
/// the stick crosses the pads diagonally (a 25 mm line): the table's friction is at
/// most μ W L / 2 = 0.52 · 0.25 · 9.81 · 0.328 = 0.42 N·m about the vertical,
/// against the pads' F (e₊ + e₋) ≥ 176 · 0.0127 = 2.2 N·m in tilt, so it holds.
/// With the pads' tilt as stiff as their torsion (a 0.1° spring, not the rubber's
/// δ / e = 2.3° here), a 0.05° mismatch between the hand and the table took half
/// the capacity and the stick crept 5° in the grasp.
#[test]
fn yawing_about_the_centre_held_off_centre_at_the_weakest_grip_passes() {
    let rest = stick_at(0.35, 0.0);
    let centre = rest.translation;
    let grasp = rest * Vec3::new(0.16, 0.0, 0.0);
    let tcp0 = Pose::from_parts(
        grasp + Vec3::new(0.0, 0.0, 0.010),
        down() * Rotation::from_rotation_y(std::f32::consts::FRAC_PI_6),
    );
    let lift = |p: Pose, h: f32| Pose::from_translation(Vec3::new(0.0, 0.0, h)) * p;
    let held = rest.inverse() * tcp0;
    let yawed = |s: f32| {
        Pose::from_translation(centre)
            * Pose::from_rotation(Rotation::from_rotation_z(std::f32::consts::FRAC_PI_2 * s))
            * Pose::from_translation(-centre)
            * rest
    };
    let mut plan = Synth::new();
    plan.segment("approach", "open", (0.085, 0.085), 0.0, 1.0, |s| (lerp(lift(tcp0, 0.08), tcp0, s), rest));
    plan.segment("grasp", "open", (0.085, 2.0 * RADIUS as f64), 0.0, 0.3, |_| (tcp0, rest));
    plan.segment("slide", "closed", (0.032, 0.032), 235.0, 3.0, |s| (yawed(s) * held, yawed(s)));
    let (end, goal) = (yawed(1.0) * held, yawed(1.0));
    plan.segment("release", "open", (0.032, 0.085), 0.0, 0.3, |_| (end, goal));
    plan.segment("depart", "open", (0.085, 0.085), 0.0, 1.0, |s| (lerp(end, lift(end, 0.08), s), goal));
    let weakest = Model {
        pad_friction: 0.9 * 0.7,
        torsion_scale: 0.5,
        force_scale: 0.75,
        table_friction_scale: 1.3,
        mass_scale: 0.9,
        ..Model::default()
    };
    let outcome = simulate(&plan.replay(), &weakest).expect("the replay simulates");
    assert!(outcome.passed(), "{outcome:?}");
    assert!(outcome.max_deviation[1] < 2.0, "{outcome:?}");
}
