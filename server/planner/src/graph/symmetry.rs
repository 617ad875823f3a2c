//! An object's symmetries, as a query's ends meet the graph: the turns that map
//! the object onto itself (shape, centre of mass, one friction everywhere) leave
//! its physical state unchanged, so a start or goal may be met in any of its
//! images. An axisymmetric object's roll about its axis is brought to the roll the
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

/// The poses `pose` may be met in, itself first: with `exact`, itself alone;
/// else its images under `object`'s half turns, each brought to `reference`'s
/// roll if the object is axisymmetric (`reference`: the graph's first placement),
/// the images that coincide counted once.
pub fn images(object: &ObjectSection, reference: Option<&Iso>, pose: &Iso, exact: bool) -> Vec<Iso> {
    if exact {
        return vec![*pose];
    }
    let canonical = |p: Iso| match reference {
        Some(r) if object.axisymmetric() => canonical_roll(r, &p),
        _ => p,
    };
    let mut out = vec![canonical(*pose)];
    for a in object.half_turn_axes() {
        let mut axis = Vec3::zeros();
        axis[a] = std::f64::consts::PI;
        let image = canonical(pose * Iso::rotation(axis));
        if out.iter().all(|p| p.rotation.angle_to(&image.rotation) > 1e-6) {
            out.push(image);
        }
    }
    out
}
