//! Grasps of the parallel gripper on an object: antipodal annotation ([`annotate()`])
//! and the versioned grasp database ([`db`]) that the server serves as Zenoh
//! key-value resources.
//!
//! A grasp is a TCP pose in the object frame with its jaw width. Grasps come in
//! *rotation families*: the same two contacts, the gripper turned about the jaw axis
//! (TCP y) in fixed steps. Constrained drooping moves the object between members of
//! one family, so the family and the rotation index are part of every grasp.

pub mod annotate;
pub mod db;
pub mod validate;

use serde::{Deserialize, Serialize};

pub use annotate::{AnnotationSettings, annotate};
pub use db::{GraspDb, GraspDbError};

/// One annotated grasp. Arrays, not nalgebra types, so that the stored format
/// does not depend on a math crate's serde layout.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Grasp {
    /// Index in the database.
    pub id: u32,
    /// The rotation family: one contact pair at one contact offset on the pads.
    pub family: u32,
    /// Rotation about the jaw axis: `rotation · step` from the family's reference
    /// approach direction.
    pub rotation: u16,
    /// TCP pose in the object frame (z approach, y jaw opening, x = y × z).
    pub tcp: repose_proto::Pose,
    /// Jaw width at the contacts, metres.
    pub width: f64,
    /// Contact points in the object frame: on the TCP's −y pad, then on its +y pad.
    pub contacts: [[f64; 3]; 2],
    /// Outward surface normals at the contacts.
    pub normals: [[f64; 3]; 2],
    /// From the grasp point (the midpoint of the contacts, on the jaw axis) to the
    /// object's centre of mass, object frame.
    pub lever: [f64; 3],
    /// Quality in [0, 1]: 1 when both contact normals lie on the jaw axis, 0 at the
    /// edge of the friction cone used for annotation.
    pub quality: f64,
}

impl Grasp {
    /// TCP pose in the object frame.
    pub fn object_from_tcp(&self) -> crate::math::Iso {
        crate::math::iso_from_wire(&self.tcp)
    }

    /// The grasp point: midpoint of the contacts, object frame (the jaw axis
    /// passes through it; the TCP may sit behind it along the approach).
    pub fn grasp_point(&self) -> crate::math::Pt3 {
        let [p, q] = self.contacts.map(crate::math::Pt3::from);
        nalgebra::center(&p, &q)
    }

    /// Distance from the grasp point to the COM across the jaw axis: the arm of the
    /// gravity torque about the jaw axis at its largest.
    pub fn lever_across_jaw(&self) -> f64 {
        let l = crate::math::Vec3::from(self.lever);
        let y = self.object_from_tcp().rotation * crate::math::Vec3::y();
        (l - y * l.dot(&y)).norm()
    }
}
