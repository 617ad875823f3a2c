//! Fitting fast collision primitives to a URDF's detailed collision geometry: the
//! points of every collision element of some links, gathered in one frame, and the
//! capsule that encloses them. This is how the project's own description was made
//! from the official meshes, and how a new robot gets its capsules.

use crate::bounding::{CapsuleFit, CylinderFit, enclosing_capsule, enclosing_cylinder};
use crate::math::{Iso, Pt3, Vec3, iso_from_xyz_rpy};
use crate::mesh::{MeshError, TriMesh};

use super::Chain;

/// Vertices of the collision geometry of link `link`, in that link's frame: mesh
/// hull vertices, box corners, and rings sampled on cylinders, capsules and spheres
/// (dense enough that the fit errs by < 0.1 mm).
pub fn collision_points(chain: &Chain, link: &str) -> Result<Vec<Pt3>, MeshError> {
    let mut out = Vec::new();
    let Some(l) = chain.urdf.links.iter().find(|l| l.name == link) else {
        return Ok(out);
    };
    for c in &l.collision {
        let o = &c.origin;
        let pose = iso_from_xyz_rpy([o.xyz[0], o.xyz[1], o.xyz[2]], [o.rpy[0], o.rpy[1], o.rpy[2]]);
        let local: Vec<Pt3> = match &c.geometry {
            urdf_rs::Geometry::Mesh { filename, scale } => {
                let s = scale.map_or(Vec3::repeat(1.0), |s| Vec3::new(s[0], s[1], s[2]));
                let mesh = TriMesh::load(&chain.resolve_mesh(filename), s)?;
                match mesh.convex_hull() {
                    Some(h) => {
                        h.points().iter().map(|p| Pt3::new(p.x as f64, p.y as f64, p.z as f64)).collect()
                    }
                    None => mesh.vertices,
                }
            }
            urdf_rs::Geometry::Box { size } => {
                let h = Vec3::new(size[0], size[1], size[2]) / 2.0;
                (0..8).map(|k| Pt3::new(h.x * sign(k & 1), h.y * sign(k & 2), h.z * sign(k & 4))).collect()
            }
            urdf_rs::Geometry::Cylinder { radius, length } => {
                ring_points(*radius, &[-length / 2.0, length / 2.0])
            }
            urdf_rs::Geometry::Capsule { radius, length } => {
                let mut p = ring_points(*radius, &[-length / 2.0, length / 2.0]);
                p.push(Pt3::new(0.0, 0.0, length / 2.0 + radius));
                p.push(Pt3::new(0.0, 0.0, -length / 2.0 - radius));
                p
            }
            urdf_rs::Geometry::Sphere { radius } => {
                let mut p = ring_points(*radius, &[0.0]);
                p.push(Pt3::new(0.0, 0.0, *radius));
                p.push(Pt3::new(0.0, 0.0, -radius));
                p
            }
        };
        out.extend(local.iter().map(|p| pose * p));
    }
    Ok(out)
}

fn sign(bit: usize) -> f64 {
    if bit != 0 { 1.0 } else { -1.0 }
}

/// Points on circles of `radius` about local z at heights `zs`, polygon
/// circumscribed so the true circle lies inside it.
fn ring_points(radius: f64, zs: &[f64]) -> Vec<Pt3> {
    const N: usize = 64;
    let r = radius / (std::f64::consts::PI / N as f64).cos();
    zs.iter()
        .flat_map(|&z| {
            (0..N).map(move |k| {
                let a = k as f64 * std::f64::consts::TAU / N as f64;
                Pt3::new(r * a.cos(), r * a.sin(), z)
            })
        })
        .collect()
}

/// The collision points of `links`, in the frame of `frame`, with every link
/// placed at the zero configuration of `chain`.
pub fn group_points(chain: &Chain, links: &[&str], frame: &str) -> Result<Vec<Pt3>, MeshError> {
    let mut poses = Vec::new();
    chain.forward(&vec![0.0; chain.variables.len()], &mut poses);
    let Some(fi) = chain.link_index(frame) else {
        return Ok(Vec::new());
    };
    let frame_inv: Iso = poses[fi].inverse();
    let mut points = Vec::new();
    for l in links {
        let Some(li) = chain.link_index(l) else {
            continue;
        };
        let rel = frame_inv * poses[li];
        points.extend(collision_points(chain, l)?.iter().map(|p| rel * p));
    }
    Ok(points)
}

/// The capsule enclosing the collision geometry of `links` (see [`group_points`]).
pub fn fit_capsule(chain: &Chain, links: &[&str], frame: &str) -> Result<Option<CapsuleFit>, MeshError> {
    let points = group_points(chain, links, frame)?;
    Ok((!points.is_empty()).then(|| enclosing_capsule(&points)))
}

/// The cylinder along `frame`'s z enclosing the collision geometry of `links`.
pub fn fit_cylinder_z(chain: &Chain, links: &[&str], frame: &str) -> Result<Option<CylinderFit>, MeshError> {
    let points = group_points(chain, links, frame)?;
    Ok((!points.is_empty()).then(|| enclosing_cylinder(&points, &Vec3::z())))
}

/// A URDF `<collision>` element for a cylinder along z.
pub fn cylinder_urdf(c: &CylinderFit, margin: f64) -> String {
    let mid = nalgebra::center(&c.a, &c.b);
    format!(
        "<collision><origin xyz=\"{:.6} {:.6} {:.6}\" rpy=\"0 0 0\"/><geometry><cylinder radius=\"{:.6}\" length=\"{:.6}\"/></geometry></collision>",
        mid.x,
        mid.y,
        mid.z,
        c.radius + margin,
        (c.b - c.a).norm() + 2.0 * margin
    )
}

/// A URDF `<collision>` element for a capsule (URDF capsules run along local z).
pub fn capsule_urdf(c: &CapsuleFit, margin: f64) -> String {
    let axis = c.b - c.a;
    let len = axis.norm();
    let mid = nalgebra::center(&c.a, &c.b);
    let rot = if len > 1e-12 {
        crate::math::Rot::rotation_between(&Vec3::z(), &axis)
            .unwrap_or_else(|| crate::math::Rot::from_axis_angle(&Vec3::x_axis(), std::f64::consts::PI))
    } else {
        crate::math::Rot::identity()
    };
    let (r, p, y) = rot.euler_angles();
    format!(
        "<collision><origin xyz=\"{:.6} {:.6} {:.6}\" rpy=\"{:.9} {:.9} {:.9}\"/><geometry><capsule radius=\"{:.6}\" length=\"{:.6}\"/></geometry></collision>",
        mid.x,
        mid.y,
        mid.z,
        r,
        p,
        y,
        c.radius + margin,
        len
    )
}

/// Capsules whose union encloses the convex hull of `points`, one per slab of the
/// hull between planes normal to its long axis: each capsule encloses *exactly* its
/// slab (the hull's vertices there plus where its edges cross the planes), so the
/// union covers the hull. `pieces` is 2 or 3; the cuts are chosen on a grid of 19
/// positions for least total volume. For links like the UR upper arm, whose joint
/// housings are much wider than the tube, this removes most of one capsule's excess.
pub fn split_capsules(points: &[Pt3], pieces: usize) -> Option<Vec<CapsuleFit>> {
    let pts: Vec<parry3d::math::Vector> =
        points.iter().map(|p| crate::math::vec_to_parry(&p.coords)).collect();
    let (hv, tris) = parry3d::transformation::try_convex_hull(&pts).ok()?;
    let verts: Vec<Pt3> = hv.iter().map(|p| Pt3::new(p.x as f64, p.y as f64, p.z as f64)).collect();
    let mut edges: Vec<[usize; 2]> = tris
        .iter()
        .flat_map(|t| [[t[0], t[1]], [t[1], t[2]], [t[2], t[0]]])
        .map(|[a, b]| [a.min(b) as usize, a.max(b) as usize])
        .collect();
    edges.sort_unstable();
    edges.dedup();
    let axis = {
        let c = enclosing_capsule(&verts);
        (c.b - c.a).try_normalize(1e-9)?
    };
    let t: Vec<f64> = verts.iter().map(|p| p.coords.dot(&axis)).collect();
    let (lo, hi) = t.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| (a.min(x), b.max(x)));
    // The hull's piece between t0 and t1, as the vertices that define it.
    let slab = |t0: f64, t1: f64| -> Vec<Pt3> {
        let mut out: Vec<Pt3> =
            verts.iter().zip(&t).filter(|(_, tp)| **tp >= t0 && **tp <= t1).map(|(p, _)| *p).collect();
        for &[i, j] in &edges {
            for cut in [t0, t1] {
                let (ti, tj) = (t[i], t[j]);
                if (ti - cut) * (tj - cut) < 0.0 {
                    out.push(verts[i] + (verts[j] - verts[i]) * ((cut - ti) / (tj - ti)));
                }
            }
        }
        out
    };
    let grid: Vec<f64> = (1..20).map(|k| lo + (hi - lo) * k as f64 / 20.0).collect();
    let mut cut_sets: Vec<Vec<f64>> = Vec::new();
    match pieces {
        2 => cut_sets.extend(grid.iter().map(|&c| vec![c])),
        3 => {
            for (i, &c0) in grid.iter().enumerate() {
                cut_sets.extend(grid[i + 1..].iter().map(|&c1| vec![c0, c1]));
            }
        }
        _ => return None,
    }
    let mut best: Option<(f64, Vec<CapsuleFit>)> = None;
    for cuts in cut_sets {
        let bounds: Vec<f64> =
            std::iter::once(lo - 1.0).chain(cuts).chain(std::iter::once(hi + 1.0)).collect();
        let fits: Option<Vec<CapsuleFit>> = bounds
            .windows(2)
            .map(|w| {
                let s = slab(w[0], w[1]);
                (!s.is_empty()).then(|| enclosing_capsule(&s))
            })
            .collect();
        let Some(fits) = fits else { continue };
        let v: f64 = fits.iter().map(CapsuleFit::volume).sum();
        if best.as_ref().is_none_or(|(b, _)| v < *b) {
            best = Some((v, fits));
        }
    }
    best.map(|(_, f)| f)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn split_capsules_enclose_a_dumbbell_tighter_than_one() {
        // Two wide discs (r 0.08) joined by a thin rod (r 0.02) along z: the hull is a
        // truncated cone pair; two or three capsules enclose it with less volume.
        let mut pts = Vec::new();
        for k in 0..48 {
            let a = k as f64 * std::f64::consts::TAU / 48.0;
            for (z, r) in [(-0.02, 0.08), (0.02, 0.08), (0.38, 0.02), (0.42, 0.02)] {
                pts.push(Pt3::new(r * a.cos(), r * a.sin(), z));
            }
        }
        let one = enclosing_capsule(&pts);
        for pieces in [2, 3] {
            let split = split_capsules(&pts, pieces).unwrap();
            assert_eq!(split.len(), pieces);
            let v: f64 = split.iter().map(CapsuleFit::volume).sum();
            assert!(v < one.volume(), "{pieces} pieces: {v} vs {}", one.volume());
            // Every point of the hull (sampled on segments between the input points,
            // which lie on its surface or inside) is in some capsule.
            for (i, p) in pts.iter().enumerate() {
                for q in pts.iter().skip(i % 7).step_by(13) {
                    for s in [0.0, 0.25, 0.5, 0.75, 1.0] {
                        let x = p + (q - p) * s;
                        assert!(split.iter().any(|c| c.contains(&x, 1e-6)), "{x:?} uncovered");
                    }
                }
            }
        }
    }
}
