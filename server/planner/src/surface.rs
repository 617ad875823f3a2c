//! An object's surface: points sampled on it with their outward normals, rays cast
//! through it, and distances to it. Grasp annotation stands on these three queries.
//!
//! Primitives are exact (a cylinder's side is a true cylinder, not a tessellation);
//! meshes are sampled by triangle area, and a sampled normal is turned outward by
//! the parity of ray crossings, so inconsistently wound files still work.

use parry3d::query::Ray;
use parry3d::shape::{Ball, Cuboid, Cylinder, SharedShape};
use rand::Rng;

use crate::cell::ShapeSpec;
use crate::math::{Iso, Pt3, Rot, Vec3, to_parry, vec_from_parry, vec_to_parry};
use crate::mesh::{MeshError, TriMesh};

/// How a surface is sampled.
#[derive(Debug, Clone)]
enum Sampler {
    Cylinder {
        radius: f64,
        half_length: f64,
    },
    Box {
        half: Vec3,
    },
    Sphere {
        radius: f64,
    },
    /// Triangles and their cumulative areas.
    Mesh {
        vertices: Vec<Pt3>,
        triangles: Vec<[u32; 3]>,
        cumulative: Vec<f64>,
    },
}

/// The surface of an object, in the object frame.
#[derive(Clone)]
pub struct Surface {
    sampler: Sampler,
    shape: SharedShape,
    /// Pose of the parry shape in the object frame (parry's cylinder runs along y).
    pose: parry3d::math::Pose,
}

impl std::fmt::Debug for Surface {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Surface").field("sampler", &self.sampler).finish_non_exhaustive()
    }
}

impl Surface {
    pub fn new(shape: &ShapeSpec) -> Result<Surface, MeshError> {
        let identity = parry3d::math::Pose::IDENTITY;
        Ok(match shape {
            ShapeSpec::Cylinder { radius, length } => Surface {
                sampler: Sampler::Cylinder { radius: *radius, half_length: length / 2.0 },
                shape: SharedShape::new(Cylinder::new((length / 2.0) as f32, *radius as f32)),
                pose: to_parry(&Iso::from_parts(
                    nalgebra::Translation3::identity(),
                    Rot::from_axis_angle(&Vec3::z_axis(), -std::f64::consts::FRAC_PI_2),
                )),
            },
            ShapeSpec::Box { size } => {
                let half = Vec3::from(*size) / 2.0;
                Surface {
                    sampler: Sampler::Box { half },
                    shape: SharedShape::new(Cuboid::new(vec_to_parry(&half))),
                    pose: identity,
                }
            }
            ShapeSpec::Sphere { radius } => Surface {
                sampler: Sampler::Sphere { radius: *radius },
                shape: SharedShape::new(Ball::new(*radius as f32)),
                pose: identity,
            },
            ShapeSpec::Mesh { path, scale } => {
                let mesh = TriMesh::load(path, Vec3::repeat(*scale))?;
                let parry = mesh.to_parry().ok_or_else(|| MeshError::Empty { path: path.clone() })?;
                let mut total = 0.0;
                let cumulative = mesh
                    .triangles
                    .iter()
                    .map(|t| {
                        let [a, b, c] = t.map(|i| mesh.vertices[i as usize]);
                        total += (b - a).cross(&(c - a)).norm() / 2.0;
                        total
                    })
                    .collect();
                Surface {
                    sampler: Sampler::Mesh { vertices: mesh.vertices, triangles: mesh.triangles, cumulative },
                    shape: SharedShape::new(parry),
                    pose: identity,
                }
            }
        })
    }

    /// A point on the surface, uniformly by area, with its outward unit normal.
    pub fn sample(&self, rng: &mut impl Rng) -> (Pt3, Vec3) {
        match &self.sampler {
            Sampler::Cylinder { radius: r, half_length: h } => {
                let side = 2.0 * std::f64::consts::PI * r * 2.0 * h;
                let cap = std::f64::consts::PI * r * r;
                let pick = rng.random::<f64>() * (side + 2.0 * cap);
                if pick < side {
                    let a = rng.random::<f64>() * std::f64::consts::TAU;
                    let x = rng.random_range(-*h..=*h);
                    let n = Vec3::new(0.0, a.cos(), a.sin());
                    (Pt3::new(x, r * n.y, r * n.z), n)
                } else {
                    let s = if pick < side + cap { 1.0 } else { -1.0 };
                    let (rho, a) =
                        (r * rng.random::<f64>().sqrt(), rng.random::<f64>() * std::f64::consts::TAU);
                    (Pt3::new(s * h, rho * a.cos(), rho * a.sin()), Vec3::new(s, 0.0, 0.0))
                }
            }
            Sampler::Box { half } => {
                let areas = [half.y * half.z, half.x * half.z, half.x * half.y];
                let mut pick = rng.random::<f64>() * 2.0 * (areas[0] + areas[1] + areas[2]);
                let mut axis = 0;
                while axis < 2 && pick >= 2.0 * areas[axis] {
                    pick -= 2.0 * areas[axis];
                    axis += 1;
                }
                let s = if pick < areas[axis] { 1.0 } else { -1.0 };
                let mut p = Vec3::new(
                    rng.random_range(-half.x..=half.x),
                    rng.random_range(-half.y..=half.y),
                    rng.random_range(-half.z..=half.z),
                );
                p[axis] = s * half[axis];
                let mut n = Vec3::zeros();
                n[axis] = s;
                (Pt3::from(p), n)
            }
            Sampler::Sphere { radius } => {
                let z: f64 = rng.random_range(-1.0..=1.0);
                let a = rng.random::<f64>() * std::f64::consts::TAU;
                let rr = (1.0 - z * z).sqrt();
                let n = Vec3::new(rr * a.cos(), rr * a.sin(), z);
                (Pt3::from(n * *radius), n)
            }
            Sampler::Mesh { vertices, triangles, cumulative } => {
                let total = *cumulative.last().expect("a mesh has triangles");
                let pick = rng.random::<f64>() * total;
                let k = cumulative.partition_point(|c| *c < pick).min(triangles.len() - 1);
                let [a, b, c] = triangles[k].map(|i| vertices[i as usize]);
                let (mut u, mut v) = (rng.random::<f64>(), rng.random::<f64>());
                if u + v > 1.0 {
                    u = 1.0 - u;
                    v = 1.0 - v;
                }
                let p = a + (b - a) * u + (c - a) * v;
                let n = (b - a).cross(&(c - a)).normalize();
                // Outward: a ray leaving along an outward normal crosses the surface
                // an even number of times.
                let crossings = self.crossings(&(p + n * 1e-5), &n);
                (p, if crossings % 2 == 1 { -n } else { n })
            }
        }
    }

    fn crossings(&self, from: &Pt3, dir: &Vec3) -> usize {
        let mut origin = *from;
        let mut count = 0;
        while count < 1000 {
            let ray = Ray::new(vec_to_parry(&origin.coords), vec_to_parry(dir));
            match self.shape.cast_ray(&self.pose, &ray, 100.0, false) {
                Some(t) => {
                    count += 1;
                    origin += dir * (t as f64 + 1e-5);
                }
                None => break,
            }
        }
        count
    }

    /// For a cylinder's side, the point at the same axial position whose angle
    /// about the axis is the nearest multiple of `step` (radians), with its normal;
    /// anything else unchanged. Contact pairs of an axisymmetric object at all
    /// angles are equivalent up to a roll; quantising aligns their jaw axes with
    /// the placements (which roll in the same steps).
    pub fn snap_about_axis(&self, p: &Pt3, n: &Vec3, step: f64) -> (Pt3, Vec3) {
        match &self.sampler {
            Sampler::Cylinder { radius, .. } if n.x.abs() < 0.5 && step > 0.0 => {
                let a = (n.z.atan2(n.y) / step).round() * step;
                let n = Vec3::new(0.0, a.cos(), a.sin());
                (Pt3::new(p.x, radius * n.y, radius * n.z), n)
            }
            _ => (*p, *n),
        }
    }

    /// From the surface point `p`, travel along `dir` (unit) through the object to
    /// the next surface crossing: that point and its outward normal.
    pub fn exit(&self, p: &Pt3, dir: &Vec3) -> Option<(Pt3, Vec3)> {
        let start = p + dir * 1e-6;
        let ray = Ray::new(vec_to_parry(&start.coords), vec_to_parry(dir));
        let hit = self.shape.cast_ray_and_get_normal(&self.pose, &ray, 10.0, false)?;
        let q = start + dir * hit.time_of_impact as f64;
        let mut n = vec_from_parry(hit.normal).try_normalize(1e-9)?;
        if n.dot(dir) < 0.0 {
            n = -n;
        }
        Some((q, n))
    }

    /// Distance from `p` to the surface (inside or out).
    pub fn distance(&self, p: &Pt3) -> f64 {
        let proj = self.shape.project_point(&self.pose, vec_to_parry(&p.coords), false);
        (vec_from_parry(proj.point) - p.coords).norm()
    }

    /// The exact outward normal of a primitive at a surface point `p` (meshes: `None`).
    pub fn normal_at(&self, p: &Pt3) -> Option<Vec3> {
        let tol = 1e-6;
        match &self.sampler {
            Sampler::Cylinder { radius, half_length } => {
                if (p.x.abs() - half_length).abs() < tol {
                    Some(Vec3::new(p.x.signum(), 0.0, 0.0))
                } else {
                    let n = Vec3::new(0.0, p.y, p.z);
                    ((n.norm() - radius).abs() < 1e-5).then(|| n.normalize())
                }
            }
            Sampler::Box { half } => {
                let k = (0..3).find(|&k| (p[k].abs() - half[k]).abs() < 1e-5)?;
                let mut n = Vec3::zeros();
                n[k] = p[k].signum();
                Some(n)
            }
            Sampler::Sphere { .. } => Some(p.coords.normalize()),
            Sampler::Mesh { .. } => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn samples_lie_on_the_surface_with_outward_normals() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        for shape in [
            ShapeSpec::Cylinder { radius: 0.016, length: 0.656 },
            ShapeSpec::Box { size: [0.75, 0.33, 0.035] },
            ShapeSpec::Sphere { radius: 0.05 },
        ] {
            let s = Surface::new(&shape).unwrap();
            for _ in 0..500 {
                let (p, n) = s.sample(&mut rng);
                assert!(s.distance(&p) < 1e-6, "{shape:?}: {p:?} off the surface");
                // Just outside along n is outside; just inside is inside.
                let out = s.shape.contains_point(&s.pose, vec_to_parry(&(p + n * 1e-4).coords));
                let inn = s.shape.contains_point(&s.pose, vec_to_parry(&(p - n * 1e-4).coords));
                assert!(!out && inn, "{shape:?}: normal {n:?} at {p:?} not outward");
            }
        }
    }

    #[test]
    fn exit_through_a_cylinder_is_the_antipode() {
        let s = Surface::new(&ShapeSpec::Cylinder { radius: 0.016, length: 0.656 }).unwrap();
        let p = Pt3::new(0.1, 0.0, 0.016);
        let (q, n) = s.exit(&p, &-Vec3::z()).unwrap();
        assert!((q - Pt3::new(0.1, 0.0, -0.016)).norm() < 1e-6);
        assert!((n + Vec3::z()).norm() < 1e-4, "normal {n:?}");
    }
}
