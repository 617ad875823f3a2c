//! Synthetic replays for the verifier's own tests: a stick on the table and hand
//! motions written out frame by frame, with the object pose the "plan" predicts.
//! They are built here by hand from geometry, not by the planner.

#![allow(dead_code)]

use std::f32::consts::PI;

use rapier3d::prelude::{Pose, Rotation, Vec3};
use repose_verify::Replay;
use serde_json::{Value, json};

pub const RADIUS: f32 = 0.016;
pub const LENGTH: f32 = 0.656;
pub const MASS: f64 = 0.28;

/// The TCP pointing straight down with its jaw axis along world y: `R = Ry(π)`.
pub fn down() -> Rotation {
    Rotation::from_rotation_y(PI)
}

/// The stick lying along world x with its centre at `(x, y)`.
pub fn stick_at(x: f32, y: f32) -> Pose {
    Pose::from_translation(Vec3::new(x, y, RADIUS))
}

pub struct Synth {
    frames: Vec<Value>,
    t: f64,
    last: Option<(Pose, Pose, f64, &'static str, f64)>,
}

fn pose(p: Pose) -> Value {
    let (t, q) = (p.translation, p.rotation);
    json!({"p": [t.x, t.y, t.z], "q": [q.w, q.x, q.y, q.z]})
}

impl Synth {
    pub fn new() -> Synth {
        Synth { frames: Vec::new(), t: 0.0, last: None }
    }

    /// Frames over `duration` seconds of `motion(s)` = (TCP, object), s in [0, 1),
    /// dense enough for the spec (≤ 1 cm, ≤ 2° between frames).
    pub fn segment(
        &mut self,
        primitive: &'static str,
        grip: &'static str,
        width: (f64, f64),
        force: f64,
        duration: f64,
        motion: impl Fn(f32) -> (Pose, Pose),
    ) -> &mut Self {
        let (a, _) = motion(0.0);
        let (b, _) = motion(1.0);
        let travel = (b.translation - a.translation).length() / 0.008;
        let (oa, ob) = (motion(0.0).1, motion(1.0).1);
        let turn = oa.rotation.angle_between(ob.rotation).to_degrees() / 1.5;
        let steps = (travel.max(turn).ceil() as usize).max(2);
        for k in 0..steps {
            let s = k as f32 / steps as f32;
            let (tcp, object) = motion(s);
            let w = width.0 + (width.1 - width.0) * s as f64;
            self.frames.push(json!({
                "t": self.t + duration * s as f64,
                "primitive": primitive,
                "joints": [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
                "tcp": pose(tcp),
                "width": w,
                "grip": grip,
                "force": force,
                "object": pose(object),
            }));
        }
        self.t += duration;
        let (tcp, object) = motion(1.0);
        self.last = Some((tcp, object, width.1, grip, force));
        self
    }

    /// The document, with a last frame at the end of the last segment.
    pub fn json(&self) -> Value {
        let mut frames = self.frames.clone();
        if let Some((tcp, object, width, grip, force)) = self.last {
            frames.push(json!({
                "t": self.t, "primitive": "depart", "joints": [0.0, 0.0, 0.0, 0.0, 0.0, 0.0], "tcp": pose(tcp),
                "width": width, "grip": grip, "force": force, "object": pose(object),
            }));
        }
        json!({
            "format": "repose-replay/1",
            "gravity": [0.0, 0.0, -9.81],
            "table": {"top_z": 0.0, "center": [0.4, 0.0], "size": [1.2, 0.8]},
            "object": {
                "name": "stick",
                "shape": {"kind": "cylinder", "radius": RADIUS, "length": LENGTH},
                "mass": MASS, "com": [0.0, 0.0, 0.0], "friction": 0.4
            },
            "gripper": {"name": "robotiq-2f85", "max_width": 0.085, "pad": {"size": [0.022, 0.0375]}},
            "robot": {"name": "ur3", "base": {"p": [0, 0, 0], "q": [1, 0, 0, 0]},
                      "joints": ["a", "b", "c", "d", "e", "f"]},
            "frames": frames,
        })
    }

    pub fn replay(&self) -> Replay {
        Replay::parse(&self.json().to_string()).expect("a synthetic replay parses")
    }
}

/// A hand above the stick at `grasp` (a point on its axis, world), `height` above it.
pub fn above(grasp: Vec3, height: f32) -> Pose {
    Pose::from_parts(grasp + Vec3::new(0.0, 0.0, height), down())
}

pub fn lerp(a: Pose, b: Pose, s: f32) -> Pose {
    a.lerp(&b, s)
}

/// Approach from 8 cm above `grasp`, close to the stick's diameter with `grip` at
/// `force`: the common opening of the tests' plans. Returns the hand at the grasp.
pub fn approach_and_grasp(plan: &mut Synth, rest: Pose, grasp: Vec3) -> Pose {
    let at = above(grasp, 0.0);
    plan.segment("approach", "open", (0.085, 0.085), 0.0, 1.0, |s| (lerp(above(grasp, 0.08), at, s), rest));
    plan.segment("grasp", "open", (0.085, 2.0 * RADIUS as f64), 0.0, 0.3, |_| (at, rest));
    at
}
