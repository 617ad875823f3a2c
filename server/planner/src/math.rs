//! Rigid-body math shared by every stage: the planner's pose type and its
//! conversions to the wire format and to parry's glam types.
//!
//! The planner computes in `f64` nalgebra (kinematics needs 1e-9 m). parry3d 0.31
//! computes on `f32` glam; the *only* place where poses cross into parry is
//! [`to_parry`] / [`vec_to_parry`], so precision and conversion cost are decided once.

use nalgebra::{Isometry3, Point3, Quaternion, Translation3, UnitQuaternion, Vector3};

/// A rigid transform, `f64`. `a * b` composes, `a.inverse()` inverts.
pub type Iso = Isometry3<f64>;
/// A 3-vector, `f64`.
pub type Vec3 = Vector3<f64>;
/// A point, `f64`.
pub type Pt3 = Point3<f64>;
/// A unit quaternion, `f64`.
pub type Rot = UnitQuaternion<f64>;

/// Builds a pose from a translation and roll-pitch-yaw (URDF convention:
/// extrinsic X, then Y, then Z).
pub fn iso_from_xyz_rpy(xyz: [f64; 3], rpy: [f64; 3]) -> Iso {
    Iso::from_parts(Translation3::new(xyz[0], xyz[1], xyz[2]), Rot::from_euler_angles(rpy[0], rpy[1], rpy[2]))
}

/// Converts a wire pose to the planner's type. The quaternion is normalised; the
/// caller validates that it was close to unit first (see `cell::validate`).
pub fn iso_from_wire(p: &repose_proto::Pose) -> Iso {
    let [w, x, y, z] = p.q;
    Iso::from_parts(
        Translation3::new(p.p[0], p.p[1], p.p[2]),
        UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z)),
    )
}

/// Why a wire pose is not a pose: not finite, or its quaternion not unit
/// (`iso_from_wire` normalises it, so a planner pose is checked in this form).
pub fn wire_pose_error(p: &repose_proto::Pose) -> Option<String> {
    let finite = p.p.iter().chain(&p.q).all(|x| x.is_finite());
    let n = p.q.iter().map(|x| x * x).sum::<f64>().sqrt();
    if !finite {
        Some("not finite".into())
    } else if (n - 1.0).abs() > 1e-6 {
        Some(format!("quaternion norm {n:.6}, not 1"))
    } else {
        None
    }
}

/// Converts a planner pose to the wire type (`q` scalar first, `w ≥ 0`).
pub fn iso_to_wire(iso: &Iso) -> repose_proto::Pose {
    let q = iso.rotation.quaternion();
    let s = if q.w < 0.0 { -1.0 } else { 1.0 };
    let t = iso.translation.vector;
    repose_proto::Pose { p: [t.x, t.y, t.z], q: [s * q.w, s * q.i, s * q.j, s * q.k] }
}

/// Converts a planner pose to parry's `f32` glam pose.
#[inline]
pub fn to_parry(iso: &Iso) -> parry3d::math::Pose {
    let t = iso.translation.vector;
    let q = iso.rotation.quaternion();
    parry3d::math::Pose::from_parts(
        vec_to_parry(&t),
        parry3d::math::Rot3::from_xyzw(q.i as f32, q.j as f32, q.k as f32, q.w as f32),
    )
}

/// Converts a planner vector to parry's `f32` glam vector.
#[inline]
pub fn vec_to_parry(v: &Vec3) -> parry3d::math::Vector {
    parry3d::math::Vector::new(v.x as f32, v.y as f32, v.z as f32)
}

/// Converts a parry vector back to the planner's type.
#[inline]
pub fn vec_from_parry(v: parry3d::math::Vector) -> Vec3 {
    Vec3::new(v.x as f64, v.y as f64, v.z as f64)
}

/// Interpolates two poses: position linearly, orientation by slerp.
pub fn interpolate(a: &Iso, b: &Iso, s: f64) -> Iso {
    let p = a.translation.vector.lerp(&b.translation.vector, s);
    let r = a.rotation.try_slerp(&b.rotation, s, 1e-12).unwrap_or(a.rotation);
    Iso::from_parts(p.into(), r)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wire_round_trip_keeps_pose_and_canonical_sign() {
        let iso = iso_from_xyz_rpy([0.1, -0.2, 0.3], [0.4, -1.2, 2.9]);
        let wire = iso_to_wire(&iso);
        assert!(wire.q[0] >= 0.0);
        let back = iso_from_wire(&wire);
        assert!((back.translation.vector - iso.translation.vector).norm() < 1e-15);
        assert!(back.rotation.angle_to(&iso.rotation) < 1e-12);
    }

    #[test]
    fn rpy_matches_urdf_convention() {
        // URDF rpy: R = Rz(yaw) * Ry(pitch) * Rx(roll).
        let r = iso_from_xyz_rpy([0.0; 3], [0.3, 0.0, 0.0]).rotation * Vec3::new(0.0, 1.0, 0.0);
        assert!((r - Vec3::new(0.0, 0.3f64.cos(), 0.3f64.sin())).norm() < 1e-15);
        let r = iso_from_xyz_rpy([0.0; 3], [0.0, 0.0, std::f64::consts::FRAC_PI_2]).rotation * Vec3::x();
        assert!((r - Vec3::y()).norm() < 1e-15);
    }

    #[test]
    fn parry_conversion_preserves_transform() {
        let iso = iso_from_xyz_rpy([0.5, 0.25, -0.125], [0.1, 0.2, 0.3]);
        let p = to_parry(&iso);
        let v = Vec3::new(0.3, -0.7, 0.2);
        let expect = iso * Pt3::from(v);
        let got = vec_from_parry(p * vec_to_parry(&v));
        assert!((got - expect.coords).norm() < 1e-6);
    }
}
