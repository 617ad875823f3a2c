//! The pad contact patch against closed forms: a flat pad on the stick touches along
//! a line, on the board's face over the whole pad.

mod common;

use common::*;
use rapier3d::prelude::*;
use repose_verify::grasp::Patch;
use repose_verify::scene::Scene;
use repose_verify::{Model, Replay};

/// Mean distance from the centre over a `w` × `l` rectangle, by a fine midpoint sum.
fn mean_radius(w: f64, l: f64) -> f64 {
    let n = 400;
    let mut sum = 0.0;
    for i in 0..n {
        for j in 0..n {
            let x = (i as f64 + 0.5) / n as f64 * w - w / 2.0;
            let z = (j as f64 + 0.5) / n as f64 * l - l / 2.0;
            sum += (x * x + z * z).sqrt();
        }
    }
    sum / (n * n) as f64
}

fn patch_on(doc: serde_json::Value, tcp: Pose) -> Patch {
    let replay = Replay::parse(&doc.to_string()).unwrap();
    let model = Model::default();
    let scene = Scene::build(&replay, &model).unwrap();
    Patch::sample(&scene, tcp, 0.085, model.pad_compliance as f32).expect("the pads touch")
}

#[test]
fn a_stick_across_the_pad_touches_along_a_line() {
    let rest = stick_at(0.35, 0.0);
    let mut plan = Synth::new();
    approach_and_grasp(&mut plan, rest, rest.translation);
    // The TCP's x runs along the stick: the line crosses the pad's 22 mm width.
    let patch = patch_on(plan.json(), above(rest.translation, 0.0));
    let per_pad = patch.torsion_radius as f64 / 2.0;
    // A line of length L has mean |x| = L / 4 = 5.5 mm; the rubber's 0.5 mm
    // compliance on a 16 mm radius widens it to a strip ±√(2 R δ) = ±4 mm.
    let (line, strip) = (0.022 / 4.0, mean_radius(0.022, 2.0 * (2.0f64 * 0.016 * 0.0005).sqrt()));
    assert!(per_pad > line * 0.95 && per_pad < strip * 1.1, "{per_pad} vs {line}..{strip}");
    assert!((patch.separation - 0.032).abs() < 5e-4, "{patch:?}");
    assert!(patch.centre.length() < 1e-3, "{patch:?}");
    // No pressure sits beyond the line's ends.
    assert!((patch.torsion_radius_max as f64 / 2.0 - 0.011).abs() < 1.5e-3, "{patch:?}");
}

#[test]
fn a_board_face_touches_over_the_whole_pad() {
    let mut doc = Synth::new();
    let rest = Pose::from_translation(Vec3::new(0.45, 0.0, 0.0175));
    doc.segment("transit", "open", (0.085, 0.085), 0.0, 1.0, |_| (above(Vec3::ZERO, 0.3), rest));
    let mut doc = doc.json();
    doc["object"]["shape"] = serde_json::json!({"kind": "box", "size": [0.75, 0.33, 0.035]});
    // A side grasp on the board's edge: the jaw axis vertical, the pads on its faces.
    let edge = Vec3::new(0.45, -0.165 + 0.02, 0.0175);
    let tcp = Pose::from_parts(edge, Rotation::from_rotation_x(std::f32::consts::FRAC_PI_2));
    let patch = patch_on(doc, tcp);
    let per_pad = patch.torsion_radius as f64 / 2.0;
    let whole = mean_radius(0.022, 0.0375);
    assert!((per_pad - whole).abs() < 0.05 * whole, "{per_pad} vs {whole}");
    assert!((patch.separation - 0.035).abs() < 5e-4, "{patch:?}");
}
