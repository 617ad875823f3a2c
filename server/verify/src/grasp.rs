//! The grasp as the verifier models it: where the flat pads touch the object, and what
//! that contact can resist.
//!
//! Each pad closes along TCP y until its face first touches the object; the pad grid
//! points within the rubber's compliance of that touch form the contact patch.
//! Under uniform pressure `F` over each patch, Coulomb friction `μ` gives:
//!
//! * tangential capacity (TCP x and z): `2 μ F`, one `μ F` per pad;
//! * torsional capacity about the pad normal (TCP y, the axis a soft grip turns
//!   about): `μ F (r₊ + r₋)`, with `r` a patch's mean distance from its centroid (the
//!   soft-finger model; a line contact of length `L` gives `r = L / 4`), times the
//!   model's torsion scale, but never beyond the patch's farthest point (a stiffer
//!   pad moves pressure outwards, not off the patch: a line contact resists at most
//!   twice its uniform figure);
//! * tilt capacity about TCP x (z): the pressure shifting to the patch's far edge,
//!   `F (e₊ + e₋)` with `e` a patch's half extent along z (x), plus the pads' friction
//!   at their half separation `d / 2`, `μ F d`.
//!
//! The hold is a rapier joint between the hand and the object: the normal axis is
//! locked (the jaws squeeze), every other axis is a friction spring pulling with at
//! most the capacity above towards an anchor that is dragged along when overloaded
//! ([`drive`]; a velocity motor crept under load). The axes are limited one by one (a box-shaped limit surface), which
//! overstates a combined load by up to √2 at the nominal figures; the sweep's low
//! corners cover it.

use rapier3d::prelude::*;

use crate::scene::Scene;

/// Pad grid spacing, m: resolves a 22 mm pad into 12 columns.
const GRID: f32 = 0.002;

/// Where the two pads touch the object, in the TCP frame.
#[derive(Debug, Clone, Copy)]
pub struct Patch {
    /// The midpoint of the two patches' centroids: the in-hand axis passes through it.
    pub centre: Vec3,
    /// Each pad's mean distance from its patch centroid, summed over both pads, m.
    pub torsion_radius: f32,
    /// Each pad's largest distance from its patch centroid, summed: no pressure
    /// distribution over the patch resists turning with a longer lever, m.
    pub torsion_radius_max: f32,
    /// Half extents along TCP x and z, summed over both pads, m.
    pub extent: [f32; 2],
    /// The distance between the two pads' contact planes, m.
    pub separation: f32,
}

/// Friction capacities of a grasp at one force.
#[derive(Debug, Clone, Copy)]
pub struct Capacity {
    pub tangential: f32,
    pub torsion: f32,
    pub tilt_x: f32,
    pub tilt_z: f32,
    /// How far each axis of [`FRICTION_AXES`] yields elastically before it slips.
    pub yields: [f32; 5],
}

impl Patch {
    /// Samples both pad faces of a hand at `tcp` against the object as it lies now.
    /// `None` when either pad would close on nothing.
    pub fn sample(scene: &Scene, tcp: Pose, max_width: f32, compliance: f32) -> Option<Patch> {
        let collider = &scene.world.colliders[scene.object_collider];
        let (shape, pose) = (collider.shape(), *collider.position());
        let [hw, hl] = scene.pad_half;
        let (nx, nz) = ((2.0 * hw / GRID).round() as i32, (2.0 * hl / GRID).round() as i32);
        let mut sides = [(Vec3::ZERO, 0.0f32, [0.0f32; 2], 0.0f32, 0.0f32); 2];
        for (k, side) in [1.0f32, -1.0].into_iter().enumerate() {
            let mut hits = Vec::new();
            // Cell centres: each sample stands for an equal piece of the pad.
            for i in 0..nx {
                for j in 0..nz {
                    let local = Vec3::new(
                        -hw + 2.0 * hw * (i as f32 + 0.5) / nx as f32,
                        side * max_width / 2.0,
                        -hl + 2.0 * hl * (j as f32 + 0.5) / nz as f32,
                    );
                    let ray = Ray::new(tcp * local, tcp.rotation * Vec3::new(0.0, -side, 0.0));
                    if let Some(toi) = shape.cast_ray(&pose, &ray, max_width, true) {
                        // A ray starting inside the object would report 0: the pad is
                        // already in it, which the penetration check reports.
                        hits.push((local, toi));
                    }
                }
            }
            let first = hits.iter().map(|h| h.1).fold(f32::INFINITY, f32::min);
            if !first.is_finite() {
                return None;
            }
            let touch: Vec<Vec3> = hits
                .iter()
                .filter(|h| h.1 <= first + compliance)
                .map(|h| h.0 + Vec3::new(0.0, -side * h.1, 0.0))
                .collect();
            let centroid = touch.iter().copied().sum::<Vec3>() / touch.len() as f32;
            let in_plane = |p: &Vec3| Vec3::new(p.x - centroid.x, 0.0, p.z - centroid.z);
            let radius = touch.iter().map(|p| in_plane(p).length()).sum::<f32>() / touch.len() as f32;
            let ex = touch.iter().map(|p| in_plane(p).x.abs()).fold(0.0, f32::max);
            let ez = touch.iter().map(|p| in_plane(p).z.abs()).fold(0.0, f32::max);
            let farthest = touch.iter().map(|p| in_plane(p).length()).fold(0.0, f32::max);
            sides[k] = (centroid, radius, [ex, ez], centroid.y, farthest);
        }
        Some(Patch {
            centre: (sides[0].0 + sides[1].0) / 2.0,
            torsion_radius: sides[0].1 + sides[1].1,
            torsion_radius_max: sides[0].4 + sides[1].4,
            extent: [sides[0].2[0] + sides[1].2[0], sides[0].2[1] + sides[1].2[1]],
            separation: (sides[0].3 - sides[1].3).abs(),
        })
    }

    /// The capacities at grip `force`, pad friction `mu`, and the pads' rubber
    /// yielding `compliance` deep.
    pub fn capacity(&self, force: f32, mu: f32, torsion_scale: f32, compliance: f32) -> Capacity {
        // A tilt unloads the pad's far rim once it has turned by the rubber's
        // compression over the contact's half extent (a 25 mm line under 0.5 mm:
        // 2.3°); until then the pads hold it elastically, as rubber does. Bounded
        // so that a patch as small as a point still holds to within 2°.
        let tilt_yield =
            |half_extent: f32| (compliance / half_extent.max(1e-6)).clamp(YIELD_ANGULAR, MAX_TILT_YIELD);
        Capacity {
            tangential: 2.0 * mu * force,
            torsion: mu * force * (torsion_scale * self.torsion_radius).min(self.torsion_radius_max),
            tilt_x: force * self.extent[1] + mu * force * self.separation,
            tilt_z: force * self.extent[0] + mu * force * self.separation,
            yields: [
                YIELD_LINEAR,
                YIELD_LINEAR,
                tilt_yield(self.extent[1] / 2.0),
                YIELD_ANGULAR,
                tilt_yield(self.extent[0] / 2.0),
            ],
        }
    }
}

/// The friction axes of the hold, in [`JointAxis`] order with `LinY` (the squeeze,
/// locked) left out.
pub const FRICTION_AXES: [JointAxis; 5] =
    [JointAxis::LinX, JointAxis::LinZ, JointAxis::AngX, JointAxis::AngY, JointAxis::AngZ];

/// How far a friction axis yields elastically before it slips: 0.5 mm along the
/// pads, 0.1° in torsion, and in tilt what the rubber's compression allows
/// ([`Patch::capacity`]). Each axis is a spring of stiffness capacity / yield
/// towards an anchor that is dragged along once the spring would pull harder than
/// the capacity (a bristle model of dry friction): below capacity the object holds
/// without creeping, above it slips.
const YIELD_LINEAR: f32 = 0.0005;
const YIELD_ANGULAR: f32 = 0.1 * std::f32::consts::PI / 180.0;
const MAX_TILT_YIELD: f32 = 2.0 * std::f32::consts::PI / 180.0;

/// The joint that holds the object in the hand: frame 1 on the hand at the patch
/// centre with the TCP's axes, frame 2 the same point on the object now.
pub fn joint(patch: &Patch, hand: Pose, object: Pose) -> GenericJoint {
    let on_hand = Pose::from_translation(patch.centre);
    let on_object = object.inverse() * hand * on_hand;
    let mut joint =
        GenericJointBuilder::new(JointAxesMask::LIN_Y).local_frame1(on_hand).local_frame2(on_object).build();
    for axis in FRICTION_AXES {
        joint.set_motor_model(axis, MotorModel::ForceBased);
    }
    joint
}

/// The joint's coordinates along each axis of [`FRICTION_AXES`]: the object frame's
/// offset (m) and rotation (rad, per axis as rapier's angular motors measure it)
/// from the hand frame.
pub fn coordinates(joint: &GenericJoint, hand: Pose, object: Pose) -> [f32; 5] {
    let rel = (hand * joint.local_frame1).inverse() * (object * joint.local_frame2);
    let mut q = rel.rotation;
    if q.w < 0.0 {
        q = -q;
    }
    let ang = |c: f32| 2.0 * c.clamp(-1.0, 1.0).asin();
    [rel.translation.x, rel.translation.z, ang(q.x), ang(q.y), ang(q.z)]
}

impl Capacity {
    fn along(&self, k: usize) -> f32 {
        [self.tangential, self.tangential, self.tilt_x, self.torsion, self.tilt_z][k]
    }
}

/// Sets the friction springs for this step: each anchor is dragged to within the
/// yield of the object's coordinate, then pulls with at most the capacity.
/// `inertia` is the object's mass and its largest principal inertia, for damping.
pub fn drive(
    joint: &mut GenericJoint,
    anchors: &mut [f32; 5],
    now: [f32; 5],
    capacity: Capacity,
    inertia: [f32; 2],
) {
    for (k, axis) in FRICTION_AXES.into_iter().enumerate() {
        let (yield_, m) = (capacity.yields[k], if k < 2 { inertia[0] } else { inertia[1] });
        let c = capacity.along(k);
        anchors[k] = anchors[k].clamp(now[k] - yield_, now[k] + yield_);
        let stiffness = c / yield_;
        let damping = 2.0 * (stiffness * m).sqrt();
        joint.set_motor(axis, anchors[k], 0.0, stiffness, damping);
        joint.set_motor_max_force(axis, c);
    }
}
