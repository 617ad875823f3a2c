//! Stable placements of an object on a flat support: the poses in which it rests on
//! the table by itself, with how much disturbance each withstands.
//!
//! A placement rests on a facet of the object's convex hull (coplanar triangles
//! merged). It is stable when the centre of mass projects inside the facet by at
//! least `min_margin`, and it is worth using when tipping it over takes more than
//! `min_tip_angle` (the angle `atan(margin / COM height)`): a 656 mm stick balances
//! on its 32 mm end, but 2.8° of tilt topples it. Every facet is examined, so both
//! faces of each opposite pair appear. A cylinder's side is a rolling family,
//! sampled by angle; its rolling direction is neutral, and its margin is taken along
//! the contact line.

use serde::{Deserialize, Serialize};

use crate::cell::{ObjectSection, ShapeSpec};
use crate::math::{Iso, Pt3, Rot, Vec3, iso_to_wire};
use crate::mesh::{MeshError, TriMesh};

/// Knobs of placement planning.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlacementSettings {
    /// Smallest distance from the COM's projection to the facet boundary, metres.
    pub min_margin: f64,
    /// Smallest tip-over angle, degrees.
    pub min_tip_angle_deg: f64,
    /// Step of a cylinder's rolling family, degrees.
    pub roll_step_deg: f64,
    /// Hull triangles whose normals differ by less than this are one facet, degrees.
    pub coplanar_angle_deg: f64,
}

impl Default for PlacementSettings {
    fn default() -> Self {
        PlacementSettings {
            min_margin: 0.002,
            min_tip_angle_deg: 5.0,
            roll_step_deg: 30.0,
            coplanar_angle_deg: 1.0,
        }
    }
}

/// What the object rests on.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Support {
    /// A facet of the convex hull, by index among the hull's facets.
    Facet(u32),
    /// A cylinder's side, rolled by this angle (radians) about its axis.
    Roll(f64),
}

/// One stable placement.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Placement {
    pub id: u32,
    pub support: Support,
    /// Object pose in the table-contact frame: z up, origin on the table top
    /// directly under the COM, yaw 0. A world pose is `table(x, y, yaw) · pose`.
    pub pose: repose_proto::Pose,
    /// Outward normal of the supporting facet, object frame (points down when placed).
    pub normal: [f64; 3],
    /// Distance from the COM's projection to the support boundary, metres.
    pub margin: f64,
    /// Height of the COM above the table, metres.
    pub com_height: f64,
    /// Tilt that topples the object, radians.
    pub tip_angle: f64,
}

/// Why placements could not be computed.
#[derive(Debug, thiserror::Error)]
pub enum PlacementError {
    #[error(transparent)]
    Mesh(#[from] MeshError),
    #[error("object `{0}`: its convex hull is degenerate")]
    Degenerate(String),
}

/// The rotation that turns object-frame direction `n` to world −z.
fn facing_down(n: &Vec3) -> Rot {
    Rot::rotation_between(n, &-Vec3::z())
        .unwrap_or_else(|| Rot::from_axis_angle(&Vec3::x_axis(), std::f64::consts::PI))
}

/// The placement pose for support normal `n` with the COM projecting to `c_proj`
/// (object frame, on the support plane).
fn pose_for(n: &Vec3, c_proj: &Pt3, rot: Rot) -> Iso {
    debug_assert!((rot * n + Vec3::z()).norm() < 1e-9);
    Iso::from_parts(nalgebra::Translation3::from(-(rot * c_proj.coords)), rot)
}

/// Every stable placement of `object`.
pub fn stable_placements(
    object: &ObjectSection,
    s: &PlacementSettings,
) -> Result<Vec<Placement>, PlacementError> {
    let com = Pt3::from(object.com);
    let min_tip = s.min_tip_angle_deg.to_radians();
    let mut out = Vec::new();
    let mut keep = |support: Support, n: Vec3, c_proj: Pt3, rot: Rot, margin: f64, height: f64| {
        let tip_angle = margin.atan2(height);
        if margin >= s.min_margin && tip_angle >= min_tip {
            out.push(Placement {
                id: out.len() as u32,
                support,
                pose: iso_to_wire(&pose_for(&n, &c_proj, rot)),
                normal: n.into(),
                margin,
                com_height: height,
                tip_angle,
            });
        }
    };
    match &object.shape {
        ShapeSpec::Cylinder { radius, length } => {
            let h = length / 2.0;
            // Caps.
            for (k, sx) in [1.0f64, -1.0].into_iter().enumerate() {
                let n = Vec3::new(sx, 0.0, 0.0);
                let c_proj = Pt3::new(sx * h, com.y, com.z);
                let margin = radius - com.y.hypot(com.z);
                keep(Support::Facet(k as u32), n, c_proj, facing_down(&n), margin, h - sx * com.x);
            }
            // The side: a rolling family; off-axis COMs rest only with the COM down.
            let off_axis = com.y.hypot(com.z);
            let steps = (360.0 / s.roll_step_deg).round().max(1.0) as usize;
            for k in 0..steps {
                let a = k as f64 * std::f64::consts::TAU / steps as f64;
                let n = Vec3::new(0.0, a.cos(), a.sin());
                if off_axis > 1e-9 && (Vec3::new(0.0, com.y, com.z) / off_axis).dot(&n) < 1.0 - 1e-9 {
                    continue;
                }
                let c_proj = Pt3::new(com.x, radius * n.y, radius * n.z);
                // Turn the contact line down, about the axis only (keeps x along x).
                let rot = Rot::from_axis_angle(&Vec3::x_axis(), -std::f64::consts::FRAC_PI_2 - a);
                let height = radius - com.coords.dot(&n);
                keep(Support::Roll(a), n, c_proj, rot, h - com.x.abs(), height);
            }
        }
        ShapeSpec::Sphere { .. } => {}
        ShapeSpec::Box { size } => {
            let h = Vec3::from(*size) / 2.0;
            let corners: Vec<Pt3> =
                (0..8).map(|k| Pt3::new(h.x * sgn(k & 1), h.y * sgn(k & 2), h.z * sgn(k & 4))).collect();
            facets(&corners, &com, s, &object.name, &mut keep)?;
        }
        ShapeSpec::Mesh { path, scale } => {
            let mesh = TriMesh::load(path, Vec3::repeat(*scale))?;
            facets(&mesh.vertices, &com, s, &object.name, &mut keep)?;
        }
    }
    Ok(out)
}

fn sgn(bit: usize) -> f64 {
    if bit != 0 { 1.0 } else { -1.0 }
}

/// Facets of the hull of `points`, each offered to `keep`.
fn facets(
    points: &[Pt3],
    com: &Pt3,
    s: &PlacementSettings,
    name: &str,
    keep: &mut impl FnMut(Support, Vec3, Pt3, Rot, f64, f64),
) -> Result<(), PlacementError> {
    let pts: Vec<_> = points.iter().map(|p| crate::math::vec_to_parry(&p.coords)).collect();
    let (hv, tris) = parry3d::transformation::try_convex_hull(&pts)
        .map_err(|_| PlacementError::Degenerate(name.into()))?;
    // parry's hull is f32: keep its topology, but take each vertex back from the
    // f64 input (the hull's vertices are input points).
    let hv: Vec<Pt3> = hv
        .iter()
        .map(|h| {
            let h = Pt3::new(h.x as f64, h.y as f64, h.z as f64);
            *points
                .iter()
                .min_by(|a, b| (*a - h).norm_squared().total_cmp(&(*b - h).norm_squared()))
                .expect("points")
        })
        .collect();
    if tris.is_empty() {
        return Err(PlacementError::Degenerate(name.into()));
    }
    let cos_tol = s.coplanar_angle_deg.to_radians().cos();
    // Group triangles into facets by normal (area-weighted mean normal per group).
    let mut groups: Vec<(Vec3, Vec<usize>)> = Vec::new();
    for t in &tris {
        let [a, b, c] = t.map(|i| hv[i as usize]);
        let cross = (b - a).cross(&(c - a));
        let Some(n) = cross.try_normalize(1e-15) else { continue };
        match groups.iter_mut().find(|(gn, _)| gn.normalize().dot(&n) > cos_tol) {
            Some((gn, verts)) => {
                *gn += cross;
                verts.extend(t.iter().map(|&i| i as usize));
            }
            None => groups.push((cross, t.iter().map(|&i| i as usize).collect())),
        }
    }
    for (k, (sum, verts)) in groups.iter().enumerate() {
        let n = sum.normalize();
        let d = verts.iter().map(|&i| n.dot(&hv[i].coords)).fold(f64::NEG_INFINITY, f64::max);
        let height = d - n.dot(&com.coords);
        let c_proj = com + n * height;
        // The facet polygon in the plane, and the COM's signed distance to its edges.
        let u = n.cross(&if n.x.abs() < 0.9 { Vec3::x() } else { Vec3::y() }).normalize();
        let v = n.cross(&u);
        let flat: Vec<[f64; 2]> =
            verts.iter().map(|&i| [hv[i].coords.dot(&u), hv[i].coords.dot(&v)]).collect();
        let poly = convex_hull_2d(flat);
        let margin = inside_margin(&poly, [c_proj.coords.dot(&u), c_proj.coords.dot(&v)]);
        keep(Support::Facet(k as u32), n, c_proj, facing_down(&n), margin, height);
    }
    Ok(())
}

/// Counter-clockwise convex hull of 2D points (Andrew's monotone chain).
fn convex_hull_2d(mut p: Vec<[f64; 2]>) -> Vec<[f64; 2]> {
    p.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    p.dedup_by(|a, b| (a[0] - b[0]).abs() < 1e-12 && (a[1] - b[1]).abs() < 1e-12);
    if p.len() < 3 {
        return p;
    }
    let cross =
        |o: [f64; 2], a: [f64; 2], b: [f64; 2]| (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]);
    let mut hull: Vec<[f64; 2]> = Vec::new();
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &[f64; 2]>> =
            if pass == 0 { Box::new(p.iter()) } else { Box::new(p.iter().rev()) };
        for &q in iter {
            while hull.len() >= start + 2 && cross(hull[hull.len() - 2], hull[hull.len() - 1], q) <= 0.0 {
                hull.pop();
            }
            hull.push(q);
        }
        hull.pop();
    }
    hull
}

/// Signed distance from `c` to the boundary of the convex CCW polygon (positive inside).
fn inside_margin(poly: &[[f64; 2]], c: [f64; 2]) -> f64 {
    if poly.len() < 3 {
        return f64::NEG_INFINITY;
    }
    (0..poly.len())
        .map(|i| {
            let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
            let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
            let len = ex.hypot(ey);
            // Left of a CCW edge is inside.
            (ex * (c[1] - a[1]) - ey * (c[0] - a[0])) / len
        })
        .fold(f64::INFINITY, f64::min)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn square_margin_and_hull() {
        let poly = convex_hull_2d(vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [0.5, 0.5]]);
        assert_eq!(poly.len(), 4);
        assert!((inside_margin(&poly, [0.5, 0.5]) - 0.5).abs() < 1e-12);
        assert!((inside_margin(&poly, [0.9, 0.5]) - 0.1).abs() < 1e-12);
        assert!(inside_margin(&poly, [1.5, 0.5]) < 0.0);
    }
}
