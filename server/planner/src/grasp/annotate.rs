//! Antipodal grasp annotation for a parallel gripper.
//!
//! 1. Sample surface points `p` with outward normals `n` (seeded, by area).
//! 2. Travel from `p` along `−n` through the object to the opposite surface point
//!    `q` (outward normal `m`). The jaw axis is `y = (q − p)/|q − p|`.
//! 3. Keep the pair only if both pad forces lie in the friction cones: the pad at
//!    `p` pushes along `+y`, so `−n·y ≥ cos φ`; the pad at `q` pushes along `−y`, so
//!    `m·y ≥ cos φ`, with `φ = atan(μ_pad / safety)`. (Getting this sign wrong
//!    accepts almost any pair; the test suite re-checks every stored grasp.)
//! 4. Keep it only if the width fits the stroke with a margin each side.
//! 5. Drop near-duplicate pairs (same centre and jaw axis up to sign).
//! 6. Turn the gripper about `y` (through the contacts) in steps, with the contacts
//!    at the pad centre or nearer the fingertips (`contact_offsets`); keep each
//!    rotation whose hand (wrist, palm, fingers slightly open) is collision-free
//!    with the object.

use std::collections::HashMap;

use rand::SeedableRng;
use serde::{Deserialize, Serialize};

use super::Grasp;
use crate::cell::{GripperSection, ObjectSection};
use crate::collision::{CollisionModel, Geometry, ObjectGeometry, overlaps};
use crate::math::{Iso, Pt3, Rot, Vec3, iso_to_wire};
use crate::robot::RobotModel;
use crate::surface::Surface;

/// The knobs of annotation; all of them enter the database's digest.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AnnotationSettings {
    /// Seed of the surface sampler.
    pub seed: u64,
    /// Surface points sampled (each yields at most one contact pair).
    pub contact_samples: usize,
    /// Step of the rotation family about the jaw axis, degrees (divides 360).
    pub rotation_step_deg: f64,
    /// Friction cone half-angle is `atan(μ_pad / friction_safety)`.
    pub friction_safety: f64,
    /// Jaw width must lie in `[stroke_min + margin, stroke_max − margin]`, metres.
    pub width_margin: f64,
    /// The hand is checked with the jaws this much wider on each side, metres
    /// (the pads touch the object by design; this separates touching from cutting in).
    pub open_clearance: f64,
    /// Contact pairs whose centres lie closer than this with jaw axes within
    /// `dedup_angle_deg` are duplicates, metres.
    pub dedup_distance: f64,
    pub dedup_angle_deg: f64,
    /// Where the contacts sit along the pads, measured from the pad centre towards
    /// the fingertips, metres: one grasp family per offset. An offset lets the
    /// fingertips clear the table when taking a thin object lying on it.
    pub contact_offsets: [f64; 2],
    /// Cylinders: contact angles about the axis are multiples of this, degrees
    /// (0: free). See [`Surface::snap_about_axis`].
    pub axis_angle_step_deg: f64,
}

impl Default for AnnotationSettings {
    fn default() -> Self {
        AnnotationSettings {
            seed: 1,
            contact_samples: 300,
            rotation_step_deg: 15.0,
            friction_safety: 1.5,
            width_margin: 0.003,
            open_clearance: 0.002,
            dedup_distance: 0.004,
            dedup_angle_deg: 5.0,
            contact_offsets: [0.0, 0.012],
            axis_angle_step_deg: 15.0,
        }
    }
}

impl AnnotationSettings {
    /// Number of rotations in a family.
    pub fn rotations(&self) -> usize {
        (360.0 / self.rotation_step_deg).round() as usize
    }
}

/// Why annotation could not run.
#[derive(Debug, thiserror::Error)]
pub enum AnnotateError {
    #[error("annotation settings: {0}")]
    Settings(String),
    #[error("object `{object}`: {message}")]
    Object { object: String, message: String },
}

/// A contact pair that passed the friction and width tests.
#[derive(Debug, Clone, Copy)]
struct Pair {
    p: Pt3,
    n: Vec3,
    q: Pt3,
    m: Vec3,
    quality: f64,
}

impl Pair {
    fn center(&self) -> Pt3 {
        nalgebra::center(&self.p, &self.q)
    }
    fn axis(&self) -> Vec3 {
        (self.q - self.p).normalize()
    }
}

/// The friction-cone test, independent of how the pair was found: `Some(quality)`
/// when both pad forces lie inside cones of half-angle `cone` (radians).
pub fn antipodal_quality(p: &Pt3, n: &Vec3, q: &Pt3, m: &Vec3, cone: f64) -> Option<f64> {
    let y = (q - p).try_normalize(1e-12)?;
    // Pad at p pushes along +y into the object: against the outward normal n.
    let at_p = (-n.dot(&y)).clamp(-1.0, 1.0).acos();
    // Pad at q pushes along −y: against the outward normal m.
    let at_q = m.dot(&y).clamp(-1.0, 1.0).acos();
    let worst = at_p.max(at_q);
    (worst <= cone).then(|| 1.0 - worst / cone)
}

/// Annotates `object` for the cell's gripper.
pub fn annotate(
    object: &ObjectSection,
    gripper: &GripperSection,
    robot: &RobotModel,
    collision: &CollisionModel,
    settings: &AnnotationSettings,
) -> Result<Vec<Grasp>, AnnotateError> {
    let s = settings;
    if !(s.rotation_step_deg > 0.0 && (360.0 / s.rotation_step_deg).fract().abs() < 1e-9) {
        return Err(AnnotateError::Settings(format!(
            "rotation_step_deg {} must divide 360",
            s.rotation_step_deg
        )));
    }
    if s.friction_safety < 1.0 || s.width_margin < 0.0 || s.open_clearance < 0.0 {
        return Err(AnnotateError::Settings("friction_safety ≥ 1 and non-negative margins required".into()));
    }
    let surface = Surface::new(&object.shape)
        .map_err(|e| AnnotateError::Object { object: object.name.clone(), message: e.to_string() })?;
    let geometry = ObjectGeometry::from_section(object)
        .map_err(|e| AnnotateError::Object { object: object.name.clone(), message: e.to_string() })?;
    let cone = (gripper.pad_friction / s.friction_safety).atan();
    let (wmin, wmax) = (gripper.stroke[0] + s.width_margin, gripper.stroke[1] - s.width_margin);

    // 1–5: contact pairs.
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(s.seed);
    let mut pairs: Vec<Pair> = Vec::new();
    let mut grid: HashMap<[i64; 3], Vec<usize>> = HashMap::new();
    let cell = s.dedup_distance.max(1e-6);
    let key =
        |c: &Pt3| [(c.x / cell).floor() as i64, (c.y / cell).floor() as i64, (c.z / cell).floor() as i64];
    let cos_dup = s.dedup_angle_deg.to_radians().cos();
    for _ in 0..s.contact_samples {
        let (p, n) = surface.sample(&mut rng);
        let (p, n) = surface.snap_about_axis(&p, &n, s.axis_angle_step_deg.to_radians());
        let Some((q, m)) = surface.exit(&p, &-n) else { continue };
        let w = (q - p).norm();
        if w < wmin || w > wmax {
            continue;
        }
        let Some(quality) = antipodal_quality(&p, &n, &q, &m, cone) else { continue };
        let pair = Pair { p, n, q, m, quality };
        let (c, y) = (pair.center(), pair.axis());
        let k = key(&c);
        let duplicate = (-1..=1).any(|dx| {
            (-1..=1).any(|dy| {
                (-1..=1).any(|dz| {
                    grid.get(&[k[0] + dx, k[1] + dy, k[2] + dz]).is_some_and(|ids| {
                        ids.iter().any(|&i| {
                            (pairs[i].center() - c).norm() < s.dedup_distance
                                && pairs[i].axis().dot(&y).abs() > cos_dup
                        })
                    })
                })
            })
        });
        if !duplicate {
            grid.entry(k).or_default().push(pairs.len());
            pairs.push(pair);
        }
    }

    // 6: rotation families, hand collision-free with the object.
    let object_placed = geometry.geometry.placed(&Iso::identity());
    let com = Vec3::from(object.com);
    let step = s.rotation_step_deg.to_radians();
    let mut grasps = Vec::new();
    let offsets: Vec<f64> = {
        let mut o = s.contact_offsets.to_vec();
        o.dedup();
        o
    };
    let half_pad = gripper.pad_size[1] / 2.0;
    let mut family = 0u32;
    for pair in &pairs {
        let w = (pair.q - pair.p).norm();
        let y = pair.axis();
        let center = pair.center();
        let hand_open = collision.hand_geometry(robot, w + 2.0 * s.open_clearance);
        let z0 = reference_approach(&y);
        for &offset in offsets.iter().filter(|o| o.abs() <= half_pad) {
            let mut any = false;
            for k in 0..s.rotations() {
                let z = Rot::from_axis_angle(&nalgebra::Unit::new_normalize(y), k as f64 * step) * z0;
                let x = y.cross(&z);
                let rot = Rot::from_rotation_matrix(&nalgebra::Rotation3::from_matrix_unchecked(
                    nalgebra::Matrix3::from_columns(&[x, y, z]),
                ));
                // The contacts sit `offset` ahead of the TCP along the approach.
                let object_from_tcp =
                    Iso::from_parts(nalgebra::Translation3::from(center.coords - z * offset), rot);
                let blocked = hand_open.iter().any(|(_, g): &(String, Geometry)| {
                    overlaps(&g.placed(&object_from_tcp), &object_placed, 0.0)
                });
                if blocked {
                    continue;
                }
                any = true;
                grasps.push(Grasp {
                    id: grasps.len() as u32,
                    family,
                    rotation: k as u16,
                    tcp: iso_to_wire(&object_from_tcp),
                    width: w,
                    contacts: [pair.p.coords.into(), pair.q.coords.into()],
                    normals: [pair.n.into(), pair.m.into()],
                    lever: (com - center.coords).into(),
                    quality: pair.quality,
                });
            }
            family += any as u32;
        }
    }
    Ok(grasps)
}

/// The family's approach at rotation 0: the object axis least aligned with the jaw
/// axis, made orthogonal to it (deterministic, so families are comparable).
fn reference_approach(y: &Vec3) -> Vec3 {
    let e = [Vec3::x(), Vec3::z(), Vec3::y()]
        .into_iter()
        .min_by(|a, b| a.dot(y).abs().total_cmp(&b.dot(y).abs()))
        .expect("three axes");
    (e - y * e.dot(y)).normalize()
}
