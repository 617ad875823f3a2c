//! Collision geometry: the primitives bodies are made of, placed in the world for
//! one query, and the exact pairwise tests between them.
//!
//! Capsule pairs (the whole arm) are tested in closed form, `f64`; any pair
//! involving another shape goes to parry's `contact` (`f32`, GJK/EPA or a
//! specialised routine). Both report a signed distance, so penetration depth is
//! the same quantity everywhere. The yes/no test ([`overlaps`]) also answers
//! capsule–box and box–box pairs in closed form (`closed_form`).

use std::sync::Arc;

use parry3d::shape::{Capsule, ConvexPolyhedron, Cuboid, Cylinder, Shape};

use crate::math::{Iso, Pt3, Rot, Vec3, to_parry, vec_to_parry};

/// A convex primitive in the frame of whatever carries it (link, TCP, object, world).
#[derive(Debug, Clone)]
pub enum Geometry {
    /// Points within `radius` of the segment `a`–`b`.
    Capsule {
        a: Pt3,
        b: Pt3,
        radius: f64,
    },
    /// A box of half extents `half`, centred at `pose`.
    Box {
        pose: Iso,
        half: Vec3,
    },
    /// A cylinder of `radius` whose axis is the local x of `pose`, `half_length` each side.
    Cylinder {
        pose: Iso,
        radius: f64,
        half_length: f64,
    },
    Sphere {
        center: Pt3,
        radius: f64,
    },
    /// A convex polyhedron (e.g. the hull of a mesh), its vertices kept for support queries.
    Hull {
        pose: Iso,
        hull: Arc<ConvexPolyhedron>,
        vertices: Arc<[Pt3]>,
    },
}

impl Geometry {
    /// A sphere enclosing the geometry: centre in the carrier's frame, and radius.
    pub fn bounding_sphere(&self) -> (Pt3, f64) {
        match self {
            Geometry::Capsule { a, b, radius } => (nalgebra::center(a, b), (b - a).norm() / 2.0 + radius),
            Geometry::Box { pose, half } => (pose.translation.vector.into(), half.norm()),
            Geometry::Cylinder { pose, radius, half_length } => {
                (pose.translation.vector.into(), radius.hypot(*half_length))
            }
            Geometry::Sphere { center, radius } => (*center, *radius),
            Geometry::Hull { pose, vertices, .. } => {
                let local: Vec<Pt3> = vertices.iter().map(|v| pose * v).collect();
                crate::bounding::bounding_sphere(&local)
            }
        }
    }

    /// A capsule enclosing the geometry (carrier frame): the exact shape for
    /// capsules and spheres, the second culling stage for the rest.
    pub fn bounding_capsule(&self) -> (Pt3, Pt3, f64) {
        match self {
            Geometry::Capsule { a, b, radius } => (*a, *b, *radius),
            Geometry::Sphere { center, radius } => (*center, *center, *radius),
            Geometry::Cylinder { pose, radius, half_length } => {
                (pose * Pt3::new(-half_length, 0.0, 0.0), pose * Pt3::new(*half_length, 0.0, 0.0), *radius)
            }
            Geometry::Box { pose, half } => {
                // Along the longest axis, radius the half-diagonal of the other two.
                let k = if half.x >= half.y && half.x >= half.z {
                    0
                } else if half.y >= half.z {
                    1
                } else {
                    2
                };
                let mut e = Vec3::zeros();
                e[k] = half[k];
                let r = (half.norm_squared() - half[k] * half[k]).sqrt();
                (pose * Pt3::from(-e), pose * Pt3::from(e), r)
            }
            Geometry::Hull { pose, vertices, .. } => {
                let local: Vec<Pt3> = vertices.iter().map(|v| pose * v).collect();
                let c = crate::bounding::enclosing_capsule(&local);
                (c.a, c.b, c.radius)
            }
        }
    }

    /// This geometry reduced to its support function ([`SupportForm`]).
    pub fn support_form(&self) -> SupportForm {
        match self {
            Geometry::Capsule { a, b, radius } => {
                SupportForm::Capsule { a: a.coords, b: b.coords, radius: *radius }
            }
            Geometry::Sphere { center, radius } => {
                SupportForm::Capsule { a: center.coords, b: center.coords, radius: *radius }
            }
            Geometry::Box { pose, half } => SupportForm::Box {
                center: pose.translation.vector,
                axes: [0, 1, 2].map(|i| pose.rotation * (Vec3::ith(i, 1.0) * half[i])),
            },
            Geometry::Cylinder { pose, radius, half_length } => SupportForm::Cylinder {
                center: pose.translation.vector,
                axis: pose.rotation * Vec3::x(),
                half_length: *half_length,
                radius: *radius,
            },
            Geometry::Hull { pose, vertices, .. } => {
                SupportForm::Points(vertices.iter().map(|v| (pose * v).coords).collect())
            }
        }
    }

    /// Whether the point `p` (carrier frame) lies inside, within `tol`.
    pub fn contains(&self, p: &Pt3, tol: f64) -> bool {
        match self {
            Geometry::Capsule { a, b, radius } => segment_distance(p, p, a, b) <= radius + tol,
            Geometry::Sphere { center, radius } => (p - center).norm() <= radius + tol,
            Geometry::Box { pose, half } => {
                let l = pose.inverse_transform_point(p);
                (0..3).all(|i| l[i].abs() <= half[i] + tol)
            }
            Geometry::Cylinder { pose, radius, half_length } => {
                let l = pose.inverse_transform_point(p);
                l.x.abs() <= half_length + tol && l.y.hypot(l.z) <= radius + tol
            }
            Geometry::Hull { pose, hull, .. } => {
                use parry3d::query::PointQuery;
                let l = pose.inverse_transform_point(p);
                hull.distance_to_local_point(vec_to_parry(&l.coords), true) <= tol as f32
            }
        }
    }

    /// The same geometry expressed in another carrier frame: `new_from_old · self`.
    pub fn transformed(&self, new_from_old: &Iso) -> Geometry {
        let t = new_from_old;
        match self {
            Geometry::Capsule { a, b, radius } => Geometry::Capsule { a: t * a, b: t * b, radius: *radius },
            Geometry::Sphere { center, radius } => Geometry::Sphere { center: t * center, radius: *radius },
            Geometry::Box { pose, half } => Geometry::Box { pose: t * pose, half: *half },
            Geometry::Cylinder { pose, radius, half_length } => {
                Geometry::Cylinder { pose: t * pose, radius: *radius, half_length: *half_length }
            }
            Geometry::Hull { pose, hull, vertices } => {
                Geometry::Hull { pose: t * pose, hull: hull.clone(), vertices: vertices.clone() }
            }
        }
    }

    /// This geometry carried by a frame at `frame` (world), ready for queries.
    #[inline]
    pub fn placed(&self, frame: &Iso) -> Placed {
        match self {
            Geometry::Capsule { a, b, radius } => {
                Placed::Capsule { a: frame * a, b: frame * b, radius: *radius }
            }
            Geometry::Sphere { center, radius } => {
                Placed::Capsule { a: frame * center, b: frame * center, radius: *radius }
            }
            other => Placed::Shape { pose: frame * other.local_pose(), geometry: other.clone_ref() },
        }
    }

    fn local_pose(&self) -> Iso {
        match self {
            Geometry::Box { pose, .. } | Geometry::Cylinder { pose, .. } | Geometry::Hull { pose, .. } => {
                *pose
            }
            Geometry::Capsule { .. } | Geometry::Sphere { .. } => Iso::identity(),
        }
    }

    /// Cheap copy (the hull is shared).
    fn clone_ref(&self) -> ShapeRef {
        match self {
            Geometry::Box { half, .. } => ShapeRef::Box(*half),
            Geometry::Cylinder { radius, half_length, .. } => {
                ShapeRef::Cylinder { radius: *radius, half_length: *half_length }
            }
            Geometry::Hull { hull, vertices, .. } => ShapeRef::Hull(hull.clone(), vertices.clone()),
            Geometry::Capsule { .. } | Geometry::Sphere { .. } => {
                unreachable!("handled as placed capsules")
            }
        }
    }
}

/// A geometry's support function (the largest `dir · p` over its points) in the form
/// cheapest to evaluate, everything in the carrier frame (no rotation per
/// call): a query asks the open hand's lowest point of every grasp at both
/// ends, thousands of times.
#[derive(Debug, Clone)]
pub enum SupportForm {
    Capsule {
        a: Vec3,
        b: Vec3,
        radius: f64,
    },
    /// Centre, and the three half-extent vectors.
    Box {
        center: Vec3,
        axes: [Vec3; 3],
    },
    /// Centre, unit axis.
    Cylinder {
        center: Vec3,
        axis: Vec3,
        half_length: f64,
        radius: f64,
    },
    /// A hull's vertices.
    Points(Vec<Vec3>),
}

impl SupportForm {
    /// The largest `dir · p` over the geometry's points.
    #[inline]
    pub fn value(&self, dir: &Vec3) -> f64 {
        match self {
            SupportForm::Capsule { a, b, radius } => a.dot(dir).max(b.dot(dir)) + radius * dir.norm(),
            SupportForm::Box { center, axes } => {
                center.dot(dir) + axes[0].dot(dir).abs() + axes[1].dot(dir).abs() + axes[2].dot(dir).abs()
            }
            SupportForm::Cylinder { center, axis, half_length, radius } => {
                let along = axis.dot(dir);
                let across = (dir.norm_squared() - along * along).max(0.0).sqrt();
                center.dot(dir) + half_length * along.abs() + radius * across
            }
            SupportForm::Points(points) => {
                points.iter().map(|p| p.dot(dir)).fold(f64::NEG_INFINITY, f64::max)
            }
        }
    }
}

/// The axis-aligned box (centre, half extents) holding every point of
/// `parts`, each side from a support value: exact, since a support value along
/// an axis is the extent along it.
pub fn bounding_box(parts: &[SupportForm]) -> (Vec3, Vec3) {
    let extent = |d: Vec3| parts.iter().map(|p| p.value(&d)).fold(f64::NEG_INFINITY, f64::max);
    let (hi, lo) =
        (Vec3::from_fn(|i, _| extent(Vec3::ith(i, 1.0))), Vec3::from_fn(|i, _| -extent(Vec3::ith(i, -1.0))));
    ((hi + lo) / 2.0, (hi - lo) / 2.0)
}

/// The non-capsule shapes, without their local pose.
#[derive(Debug, Clone)]
pub enum ShapeRef {
    Box(Vec3),
    Cylinder { radius: f64, half_length: f64 },
    Hull(Arc<ConvexPolyhedron>, Arc<[Pt3]>),
}

/// A geometry placed in the world for one query.
#[derive(Debug, Clone)]
pub enum Placed {
    /// Capsules and spheres (a sphere is a capsule with `a == b`).
    Capsule {
        a: Pt3,
        b: Pt3,
        radius: f64,
    },
    Shape {
        pose: Iso,
        geometry: ShapeRef,
    },
}

/// parry's cylinder axis is local y; ours is local x.
fn cylinder_axis_fix() -> Rot {
    Rot::from_axis_angle(&Vec3::z_axis(), -std::f64::consts::FRAC_PI_2)
}

impl Placed {
    /// The world point of this geometry lowest along z (support point in −z).
    pub fn lowest_point(&self) -> Pt3 {
        self.support(&-Vec3::z())
    }

    /// The world point of this geometry farthest along `dir` (its support point).
    pub fn support(&self, dir: &Vec3) -> Pt3 {
        match self {
            Placed::Capsule { a, b, radius } => {
                let p = if a.coords.dot(dir) >= b.coords.dot(dir) { a } else { b };
                p + dir.normalize() * *radius
            }
            Placed::Shape { pose, geometry } => {
                // Express the direction in the local frame, pick the extreme point.
                let d = pose.rotation.inverse() * dir;
                let local = match geometry {
                    ShapeRef::Box(h) => Pt3::new(h.x.copysign(d.x), h.y.copysign(d.y), h.z.copysign(d.z)),
                    ShapeRef::Cylinder { radius, half_length } => {
                        let radial = Vec3::new(0.0, d.y, d.z);
                        let n = radial.norm();
                        let r = if n > 1e-15 { radial * (radius / n) } else { Vec3::zeros() };
                        Pt3::new(half_length.copysign(d.x), r.y, r.z)
                    }
                    ShapeRef::Hull(_, v) => *v
                        .iter()
                        .max_by(|p, q| p.coords.dot(&d).total_cmp(&q.coords.dot(&d)))
                        .expect("a hull has vertices"),
                };
                pose * local
            }
        }
    }

    /// A parry shape and pose for this geometry (the capsule is built in world space).
    fn with_parry<R>(&self, f: impl FnOnce(&parry3d::math::Pose, &dyn Shape) -> R) -> R {
        match self {
            Placed::Capsule { a, b, radius } => {
                let c = Capsule::new(vec_to_parry(&a.coords), vec_to_parry(&b.coords), *radius as f32);
                f(&parry3d::math::Pose::IDENTITY, &c)
            }
            Placed::Shape { pose, geometry } => match geometry {
                ShapeRef::Box(h) => f(&to_parry(pose), &Cuboid::new(vec_to_parry(h))),
                ShapeRef::Cylinder { radius, half_length } => {
                    let p = Iso::from_parts(pose.translation, pose.rotation * cylinder_axis_fix());
                    f(&to_parry(&p), &Cylinder::new(*half_length as f32, *radius as f32))
                }
                ShapeRef::Hull(h, _) => f(&to_parry(pose), h.as_ref()),
            },
        }
    }
}

/// Signed distance between two placed geometries: negative is penetration depth,
/// `None` when they are farther apart than `margin`.
pub fn signed_distance(x: &Placed, y: &Placed, margin: f64) -> Option<f64> {
    if let (Placed::Capsule { a: a1, b: b1, radius: r1 }, Placed::Capsule { a: a2, b: b2, radius: r2 }) =
        (x, y)
    {
        let d = segment_distance(a1, b1, a2, b2) - r1 - r2;
        return (d <= margin).then_some(d);
    }
    x.with_parry(|p1, s1| {
        y.with_parry(|p2, s2| {
            parry3d::query::contact(p1, s1, p2, s2, margin as f32).ok().flatten().map(|c| c.dist as f64)
        })
    })
}

/// Whether two placed geometries overlap by more than `-margin` (i.e. their
/// signed distance is below `margin`), without computing the depth: parry's
/// boolean GJK is cheaper than a contact with EPA.
pub fn overlaps(x: &Placed, y: &Placed, margin: f64) -> bool {
    if margin != 0.0 {
        return signed_distance(x, y, margin).is_some_and(|d| d < margin);
    }
    use super::closed_form::{
        box_cylinder_overlap, boxes_overlap, capsule_cylinder_overlap, segment_box_distance2,
    };
    let decided = match (x, y) {
        (
            Placed::Capsule { a, b, radius },
            Placed::Shape { pose, geometry: ShapeRef::Cylinder { radius: rc, half_length } },
        )
        | (
            Placed::Shape { pose, geometry: ShapeRef::Cylinder { radius: rc, half_length } },
            Placed::Capsule { a, b, radius },
        ) => capsule_cylinder_overlap((a, b, *radius), pose, *rc, *half_length),
        (
            Placed::Shape { pose: pb, geometry: ShapeRef::Box(half) },
            Placed::Shape { pose, geometry: ShapeRef::Cylinder { radius, half_length } },
        )
        | (
            Placed::Shape { pose, geometry: ShapeRef::Cylinder { radius, half_length } },
            Placed::Shape { pose: pb, geometry: ShapeRef::Box(half) },
        ) => box_cylinder_overlap((pb, half), pose, *radius, *half_length),
        _ => None,
    };
    if let Some(overlap) = decided {
        return overlap;
    }
    match (x, y) {
        (Placed::Capsule { a: a1, b: b1, radius: r1 }, Placed::Capsule { a: a2, b: b2, radius: r2 }) => {
            segment_distance(a1, b1, a2, b2) < r1 + r2
        }
        (Placed::Capsule { a, b, radius }, Placed::Shape { pose, geometry: ShapeRef::Box(half) })
        | (Placed::Shape { pose, geometry: ShapeRef::Box(half) }, Placed::Capsule { a, b, radius }) => {
            segment_box_distance2(a, b, pose, half) < radius * radius
        }
        (
            Placed::Shape { pose: pa, geometry: ShapeRef::Box(ha) },
            Placed::Shape { pose: pb, geometry: ShapeRef::Box(hb) },
        ) => boxes_overlap(pa, ha, pb, hb),
        _ => x.with_parry(|p1, s1| {
            y.with_parry(|p2, s2| {
                parry3d::query::intersection_test(p1, s1, p2, s2).is_ok_and(|r| r.intersecting)
            })
        }),
    }
}

/// Distance between segments `p1q1` and `p2q2` (Ericson, *Real-Time Collision
/// Detection*, §5.1.9), degenerate segments included.
pub fn segment_distance(p1: &Pt3, q1: &Pt3, p2: &Pt3, q2: &Pt3) -> f64 {
    const EPS: f64 = 1e-18;
    let d1 = q1 - p1;
    let d2 = q2 - p2;
    let r = p1 - p2;
    let a = d1.norm_squared();
    let e = d2.norm_squared();
    let f = d2.dot(&r);
    let (s, t);
    if a <= EPS && e <= EPS {
        return r.norm();
    }
    if a <= EPS {
        s = 0.0;
        t = (f / e).clamp(0.0, 1.0);
    } else {
        let c = d1.dot(&r);
        if e <= EPS {
            t = 0.0;
            s = (-c / a).clamp(0.0, 1.0);
        } else {
            let b = d1.dot(&d2);
            let denom = a * e - b * b;
            let mut s0 = if denom > EPS { ((b * f - c * e) / denom).clamp(0.0, 1.0) } else { 0.0 };
            let mut t0 = (b * s0 + f) / e;
            if t0 < 0.0 {
                t0 = 0.0;
                s0 = (-c / a).clamp(0.0, 1.0);
            } else if t0 > 1.0 {
                t0 = 1.0;
                s0 = ((b - c) / a).clamp(0.0, 1.0);
            }
            s = s0;
            t = t0;
        }
    }
    ((p1 + d1 * s) - (p2 + d2 * t)).norm()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn segment_distance_known_cases() {
        let o = Pt3::origin();
        let x = Pt3::new(1.0, 0.0, 0.0);
        // Parallel, offset by 0.5 in y.
        let d = segment_distance(&o, &x, &Pt3::new(0.2, 0.5, 0.0), &Pt3::new(0.8, 0.5, 0.0));
        assert!((d - 0.5).abs() < 1e-15);
        // Crossing, offset by 0.3 in z.
        let d = segment_distance(&o, &x, &Pt3::new(0.5, -1.0, 0.3), &Pt3::new(0.5, 1.0, 0.3));
        assert!((d - 0.3).abs() < 1e-15);
        // End to end.
        let d = segment_distance(&o, &x, &Pt3::new(2.0, 0.0, 0.0), &Pt3::new(3.0, 0.0, 0.0));
        assert!((d - 1.0).abs() < 1e-15);
        // Point to segment.
        let p = Pt3::new(0.5, 0.0, 2.0);
        assert!((segment_distance(&p, &p, &o, &x) - 2.0).abs() < 1e-15);
    }

    /// Every kind's [`SupportForm`] against parry's support point of the same
    /// shape (placed at the carrier frame), along directions all round.
    #[test]
    fn support_form_matches_parry() {
        let pose = Iso::new(Vec3::new(0.1, -0.2, 0.3), Vec3::new(0.4, -1.1, 0.7));
        let points: Vec<parry3d::math::Vector> =
            [[0.0, 0.0, 0.0], [0.1, 0.0, 0.02], [0.0, 0.07, 0.0], [0.01, 0.02, 0.05]]
                .iter()
                .map(|p| parry3d::math::Vector::new(p[0], p[1], p[2]))
                .collect();
        let hull = parry3d::shape::ConvexPolyhedron::from_convex_hull(&points).unwrap();
        let vertices: Arc<[Pt3]> =
            hull.points().iter().map(|p| Pt3::new(p.x as f64, p.y as f64, p.z as f64)).collect();
        let shapes = [
            Geometry::Capsule { a: Pt3::new(0.0, 0.1, 0.0), b: Pt3::new(0.2, -0.1, 0.05), radius: 0.03 },
            Geometry::Sphere { center: Pt3::new(0.05, 0.0, -0.1), radius: 0.04 },
            Geometry::Box { pose, half: Vec3::new(0.05, 0.02, 0.1) },
            Geometry::Cylinder { pose, radius: 0.016, half_length: 0.3 },
            Geometry::Hull { pose, hull: Arc::new(hull), vertices },
        ];
        for g in &shapes {
            for k in 0..200 {
                let (a, b) = (k as f64 * 0.37, k as f64 * 0.11);
                let dir = Vec3::new(a.cos() * b.sin(), a.sin() * b.sin(), b.cos()) * (0.5 + (k % 3) as f64);
                let theirs = g.placed(&Iso::identity()).with_parry(|p, shape| {
                    let s = shape.as_support_map().expect("a convex shape");
                    let d = vec_to_parry(&dir);
                    crate::math::vec_from_parry(s.support_point(p, d)).dot(&dir)
                });
                let ours = g.support_form().value(&dir);
                assert!((ours - theirs).abs() < 1e-5, "{g:?} along {dir}: {ours} vs parry's {theirs}");
            }
        }
    }

    #[test]
    fn capsule_pair_matches_parry() {
        let c1 = Placed::Capsule { a: Pt3::new(0.0, 0.0, 0.0), b: Pt3::new(0.3, 0.1, 0.0), radius: 0.05 };
        for k in 0..50 {
            let z = -0.1 + 0.005 * k as f64;
            let c2 =
                Placed::Capsule { a: Pt3::new(0.1, -0.2, z), b: Pt3::new(0.15, 0.3, z + 0.02), radius: 0.04 };
            let ours = signed_distance(&c1, &c2, 1.0).unwrap();
            let theirs = c1.with_parry(|p1, s1| {
                c2.with_parry(|p2, s2| {
                    parry3d::query::contact(p1, s1, p2, s2, 1.0).unwrap().unwrap().dist as f64
                })
            });
            assert!((ours - theirs).abs() < 2e-5, "z {z}: ours {ours}, parry {theirs}");
        }
    }

    #[test]
    fn lowest_points_of_primitives() {
        let tilt = Rot::from_axis_angle(&Vec3::y_axis(), 0.5);
        let pose = Iso::from_parts(nalgebra::Translation3::new(0.0, 0.0, 1.0), tilt);
        let cyl =
            Geometry::Cylinder { pose: Iso::identity(), radius: 0.016, half_length: 0.328 }.placed(&pose);
        // Axis x tilted by 0.5 about y: lowest z = 1 − h·sin 0.5 − r·cos 0.5.
        let expect = 1.0 - 0.328 * 0.5f64.sin() - 0.016 * 0.5f64.cos();
        assert!((cyl.lowest_point().z - expect).abs() < 1e-12);
        let bx = Geometry::Box { pose: Iso::identity(), half: Vec3::new(0.375, 0.165, 0.0175) }.placed(&pose);
        let expect = 1.0 - 0.375 * 0.5f64.sin() - 0.0175 * 0.5f64.cos();
        assert!((bx.lowest_point().z - expect).abs() < 1e-12);
    }
}
