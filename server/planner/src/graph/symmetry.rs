//! An object's symmetries, as a query's ends meet the graph: the turns that map
//! the object onto itself (shape, centre of mass, one friction everywhere) leave
//! its physical state unchanged, so a goal may be met in its images (a start is
//! taken as given, at the graph's roll). An axisymmetric object's roll about its axis is brought to the roll the
//! graph was built at ([`canonical_roll`]); a half turn about a local axis that
//! keeps the object ([`crate::cell::ObjectSection::half_turn_axes`]) gives the
//! goal another pose to be met in: the duck-board standing on one long edge is the
//! same board as on the other, and the graph's two families of poses for them are
//! joined by no primitive (turning a board over takes a lift it cannot hold).

use crate::cell::ObjectSection;
use crate::math::{Iso, Vec3};

/// `pose` turned about its own long axis (local x) to the roll of `reference`,
/// a pose of the graph's (its flat placement): the roll measured as the turn that
/// brings local y horizontal with local z upwards, which yaw, position and a
/// pitch about the horizontal across the axis leave unchanged. For an
/// axisymmetric object (a cylinder with its COM on the axis) the two are the
/// same physical state.
pub fn canonical_roll(reference: &Iso, pose: &Iso) -> Iso {
    let roll = |r: &crate::math::Rot| {
        let (y, z) = (r * Vec3::y(), r * Vec3::z());
        (-y.z).atan2(z.z)
    };
    pose * Iso::rotation(Vec3::x() * (roll(&pose.rotation) - roll(&reference.rotation)))
}

/// `pose` as the graph holds its state: with `exact`, itself; else an
/// axisymmetric object's turned to `reference`'s roll ([`canonical_roll`];
/// `reference`: the graph's first placement). A query's start is met so.
pub fn canonical(object: &ObjectSection, reference: Option<&Iso>, pose: &Iso, exact: bool) -> Iso {
    match reference {
        Some(r) if object.axisymmetric() && !exact => canonical_roll(r, pose),
        _ => *pose,
    }
}

/// The poses `pose` may be met in, itself first: with `exact`, itself alone;
/// else its images under `object`'s half turns, each brought to `reference`'s
/// roll if the object is axisymmetric (`reference`: the graph's first placement),
/// the images that coincide counted once.
///
/// Only the images a graph family could hold that the pose's own family does not
/// are kept: one that rests on another face of the object (the table's normal
/// in the object's frame differs), and not with its +x end down (the graph's
/// tilted poses all rest on their −x end, [`super::poses::bouquet_pose`]). A
/// flat stick turned end for end, or a board turned about the vertical, lies in
/// its own family, at another of the graph's yaws: connecting it too only made
/// the stick's searches slower (task level p50 1.4 -> 1.9 ms) for no plan more
/// in combined mode.
pub fn images(object: &ObjectSection, reference: Option<&Iso>, pose: &Iso, exact: bool) -> Vec<Iso> {
    if exact {
        return vec![*pose];
    }
    let canonical = |p: Iso| canonical(object, reference, &p, false);
    // The table's normal into the object, in the object's frame.
    let down = |p: &Iso| p.rotation.inverse() * -Vec3::z();
    let first = canonical(*pose);
    let own = down(&first);
    let mut out = vec![first];
    for a in object.half_turn_axes() {
        let mut axis = Vec3::zeros();
        axis[a] = std::f64::consts::PI;
        let image = canonical(pose * Iso::rotation(axis));
        let d = down(&image);
        let other_face = (d - own).norm() > 1e-6 && d.x <= 1e-6;
        if other_face && out.iter().all(|p| p.rotation.angle_to(&image.rotation) > 1e-6) {
            out.push(image);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cell::ShapeSpec;

    fn section(shape: ShapeSpec) -> ObjectSection {
        let text = r#"name = "o"
shape = { kind = "sphere", radius = 0.1 }
mass = 1.0
com = [0.0, 0.0, 0.0]
friction = 0.4"#;
        ObjectSection { shape, ..toml::from_str(text).unwrap() }
    }

    /// Lying flat on its face, tilted with its −x end down.
    fn poses(standing: crate::math::Rot) -> [Iso; 2] {
        let tilt = Iso::rotation(Vec3::y() * -0.5);
        [Iso::from_parts(Default::default(), standing), tilt * Iso::from_parts(Default::default(), standing)]
    }

    #[test]
    fn images_are_kept_only_where_another_family_could_hold_them() {
        // The board standing on a long edge (local y down): turned over about its
        // long axis, or about its thickness axis, it stands on the other edge (kept;
        // tilted, only the turn that keeps its −x end down); turned about the
        // vertical it is its own family at another yaw (dropped).
        let board = section(ShapeSpec::Box { size: [0.75, 0.33, 0.035] });
        let edge = crate::math::Rot::from_axis_angle(&Vec3::x_axis(), -std::f64::consts::FRAC_PI_2);
        let [flat, tilted] = poses(edge);
        assert_eq!(images(&board, None, &flat, false).len(), 3);
        assert_eq!(images(&board, None, &tilted, false).len(), 2);
        assert_eq!(images(&board, None, &flat, true).len(), 1);
        // The stick: its roll is the canonical roll's, and end for end it lies in
        // its own family (flat) or on its +x end (tilted): no image kept.
        let stick = section(ShapeSpec::Cylinder { radius: 0.016, length: 0.656 });
        let reference = Iso::identity();
        for roll in [0.0, 0.7, -2.0] {
            let [flat, tilted] = poses(crate::math::Rot::from_axis_angle(&Vec3::x_axis(), roll));
            assert_eq!(images(&stick, Some(&reference), &flat, false).len(), 1, "roll {roll}");
            assert_eq!(images(&stick, Some(&reference), &tilted, false).len(), 1, "roll {roll}");
        }
    }
}
