//! The object *resting* on the table, not held: an obstacle to every robot body,
//! the palm and both fingers at their width at that moment included (a held
//! object may touch the pads; a resting one touches nothing of the hand).

use super::{
    CollisionModel, CollisionReport, Fixed, ObjectGeometry, Part, Scratch, finger_geometry, overlaps,
};
use crate::math::Iso;
use crate::robot::{Joints, RobotModel};

/// An object resting on the table where the hand does not hold it: an obstacle
/// to the whole robot, fingers included.
#[derive(Debug, Clone, Copy)]
pub struct Resting<'a> {
    pub object: &'a ObjectGeometry,
    /// World pose of the object.
    pub pose: Iso,
}

impl CollisionModel {
    /// A full check at `q` with the object *resting* (not held) where `resting`
    /// says: it is an obstacle to every robot body, the palm and the fingers at
    /// jaw `width` included (a held object may touch the pads; a resting one
    /// touches nothing of the hand). Its own contact with the table is not checked.
    fn run_beside(
        &self,
        robot: &RobotModel,
        q: &Joints,
        width: f64,
        resting: &Resting,
        s: &mut Scratch,
        first_only: bool,
    ) -> CollisionReport {
        let mut report = self.run(robot, q, width, None, s, first_only);
        if first_only && !report.is_free() {
            return report;
        }
        // The object's culling sphere and capsule are its own, made once.
        let (obj, pose) = (resting.object, &resting.pose);
        let o = Fixed {
            name: String::new(),
            placed: obj.geometry.placed(pose),
            center: pose * obj.sphere_center,
            radius: obj.sphere_radius,
            bound: (pose * obj.bound.0, pose * obj.bound.1, obj.bound.2),
        };
        self.bodies_against(&o, Part::Object, s, first_only, &mut report);
        report
    }

    /// Whether both fingers at jaw `width`, the TCP at `tcp`, clear the resting
    /// object: the part of [`CollisionModel::is_free_beside`] that changes with
    /// the width alone (the arm does not move while the jaws do).
    pub fn fingers_clear(&self, tcp: &Iso, width: f64, resting: &Resting) -> bool {
        let object = resting.object.geometry.placed(&resting.pose);
        let width = width.clamp(self.stroke[0], self.stroke[1]);
        [1i8, -1].iter().all(|&side| {
            !overlaps(
                &finger_geometry(&self.finger, side, width).placed(tcp),
                &object,
                self.settings.clearance,
            )
        })
    }

    /// Whether `q` is free beside the resting object (see [`CollisionModel::check_beside`]).
    pub fn is_free_beside(
        &self,
        robot: &RobotModel,
        q: &Joints,
        width: f64,
        resting: &Resting,
        s: &mut Scratch,
    ) -> bool {
        self.run_beside(robot, q, width, resting, s, true).is_free()
    }

    /// Every overlap at `q` beside the resting object: the arm, the palm and
    /// both fingers at `width` must clear it.
    pub fn check_beside(
        &self,
        robot: &RobotModel,
        q: &Joints,
        width: f64,
        resting: &Resting,
        s: &mut Scratch,
    ) -> CollisionReport {
        self.run_beside(robot, q, width, resting, s, false)
    }
}
