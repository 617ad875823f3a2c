//! Closed-form yes/no tests for the pairs the motion level checks most: an arm
//! capsule or a hand box against a box (the duck-board resting on the table, or
//! held), and the arm's base cylinder against a capsule or a box. parry answers
//! these by GJK in `f32`; these are exact in `f64` and a few times cheaper, and
//! `tests` hold them to parry on random pairs.

use crate::math::{Iso, Pt3, Vec3};

/// The squared distance from the segment `a`–`b` to the box of half extents
/// `half` at `pose`. In the box's frame the distance from a point of the segment
/// to the box is convex in the segment's parameter `t`, and between the `t`s
/// where a coordinate crosses a face plane (at most six) its square is one
/// quadratic: the least of their minima over their intervals is exact.
pub fn segment_box_distance2(a: &Pt3, b: &Pt3, pose: &Iso, half: &Vec3) -> f64 {
    let p0 = pose.inverse_transform_point(a).coords;
    let d = pose.inverse_transform_point(b).coords - p0;
    let mut ts = [0.0f64; 8];
    let mut n = 0;
    ts[n] = 0.0;
    n += 1;
    for i in 0..3 {
        if d[i] != 0.0 {
            for face in [-half[i], half[i]] {
                let t = (face - p0[i]) / d[i];
                if t > 0.0 && t < 1.0 {
                    ts[n] = t;
                    n += 1;
                }
            }
        }
    }
    ts[n] = 1.0;
    n += 1;
    let ts = &mut ts[..n];
    ts.sort_unstable_by(f64::total_cmp);
    let mut best = f64::INFINITY;
    for w in ts.windows(2) {
        let (ta, tb) = (w[0], w[1]);
        let tm = 0.5 * (ta + tb);
        // The quadratic A t² + B t + C of this interval: each coordinate outside
        // its slab adds (c + t d)², c its offset from the face it is beyond.
        let (mut qa, mut qb, mut qc) = (0.0, 0.0, 0.0);
        for i in 0..3 {
            let x = p0[i] + tm * d[i];
            let c = if x > half[i] {
                p0[i] - half[i]
            } else if x < -half[i] {
                p0[i] + half[i]
            } else {
                continue;
            };
            qa += d[i] * d[i];
            qb += 2.0 * c * d[i];
            qc += c * c;
        }
        let t = if qa > 0.0 { (-qb / (2.0 * qa)).clamp(ta, tb) } else { ta };
        best = best.min((qa * t + qb) * t + qc);
    }
    best.max(0.0)
}

/// Whether two boxes (half extents `ha` at `pa`, `hb` at `pb`) overlap: no
/// separating axis among the 15 of the separating axis theorem (Gottschalk et
/// al., OBBTree, 1996), the edge pairs' cross products guarded against
/// parallel edges. Touching counts as apart.
pub fn boxes_overlap(pa: &Iso, ha: &Vec3, pb: &Iso, hb: &Vec3) -> bool {
    const EPS: f64 = 1e-12;
    // B's axes in A's frame, and B's centre there.
    let r = (pa.rotation.inverse() * pb.rotation).to_rotation_matrix().into_inner();
    let t = pa.inverse_transform_point(&Pt3::from(pb.translation.vector)).coords;
    let abs_r = r.map(|x| x.abs() + EPS);
    for i in 0..3 {
        let rb = hb[0] * abs_r[(i, 0)] + hb[1] * abs_r[(i, 1)] + hb[2] * abs_r[(i, 2)];
        if t[i].abs() >= ha[i] + rb {
            return false;
        }
    }
    for j in 0..3 {
        let ra = ha[0] * abs_r[(0, j)] + ha[1] * abs_r[(1, j)] + ha[2] * abs_r[(2, j)];
        let tj = t[0] * r[(0, j)] + t[1] * r[(1, j)] + t[2] * r[(2, j)];
        if tj.abs() >= ra + hb[j] {
            return false;
        }
    }
    for i in 0..3 {
        let (i1, i2) = ((i + 1) % 3, (i + 2) % 3);
        for j in 0..3 {
            let (j1, j2) = ((j + 1) % 3, (j + 2) % 3);
            let ra = ha[i1] * abs_r[(i2, j)] + ha[i2] * abs_r[(i1, j)];
            let rb = hb[j1] * abs_r[(i, j2)] + hb[j2] * abs_r[(i, j1)];
            let tl = t[i2] * r[(i1, j)] - t[i1] * r[(i2, j)];
            if tl.abs() >= ra + rb {
                return false;
            }
        }
    }
    true
}

/// Whether the capsule `a`–`b` of `radius` overlaps the cylinder of `cylinder`
/// radius and `half_length` along its local x at `pose`, when two cylinders
/// decide it: the capsule's segment meets one of the two the cylinder grown by
/// `radius` radially or axially (the grown cylinder's Minkowski sum with a ball
/// holds both: yes), or misses the one grown both ways (which holds that sum:
/// no). `None` between, where only the rounded rim decides. (The UR3's base
/// cylinder is checked against the arm's capsules over a million times in a
/// hundred duck-board motion plans.)
pub fn capsule_cylinder_overlap(
    (a, b, radius): (&Pt3, &Pt3, f64),
    pose: &Iso,
    cylinder: f64,
    half_length: f64,
) -> Option<bool> {
    let p0 = pose.inverse_transform_point(a).coords;
    let d = pose.inverse_transform_point(b).coords - p0;
    let meets = |r: f64, h: f64| segment_meets_cylinder(&p0, &d, r, h);
    if meets(cylinder + radius, half_length) || meets(cylinder, half_length + radius) {
        Some(true)
    } else if !meets(cylinder + radius, half_length + radius) {
        Some(false)
    } else {
        None
    }
}

/// Whether the segment `p0 + t d`, `t` in [0, 1], meets the solid cylinder of
/// radius `r` and half length `h` about the x axis: the segment clipped to the
/// slab |x| ≤ h, then the least of its squared distance from the axis there
/// (a quadratic in `t`).
fn segment_meets_cylinder(p0: &Vec3, d: &Vec3, r: f64, h: f64) -> bool {
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    if d.x == 0.0 {
        if p0.x.abs() > h {
            return false;
        }
    } else {
        let (ta, tb) = ((-h - p0.x) / d.x, (h - p0.x) / d.x);
        t0 = t0.max(ta.min(tb));
        t1 = t1.min(ta.max(tb));
        if t0 > t1 {
            return false;
        }
    }
    let qa = d.y * d.y + d.z * d.z;
    let qb = 2.0 * (p0.y * d.y + p0.z * d.z);
    let qc = p0.y * p0.y + p0.z * p0.z;
    let t = if qa > 0.0 { (-qb / (2.0 * qa)).clamp(t0, t1) } else { t0 };
    (qa * t + qb) * t + qc < r * r
}

/// Whether the box of half extents `half` at `box_pose` overlaps the cylinder
/// of `radius` and `half_length` along its local x at `pose`, when two boxes
/// decide it: the box inscribed in the cylinder (square section of side
/// `radius·√2`) overlaps it (yes), or the box that bounds the cylinder does not
/// (no). `None` between.
pub fn box_cylinder_overlap(
    (box_pose, half): (&Iso, &Vec3),
    pose: &Iso,
    radius: f64,
    half_length: f64,
) -> Option<bool> {
    let inner = radius * std::f64::consts::FRAC_1_SQRT_2;
    if boxes_overlap(box_pose, half, pose, &Vec3::new(half_length, inner, inner)) {
        Some(true)
    } else if !boxes_overlap(box_pose, half, pose, &Vec3::new(half_length, radius, radius)) {
        Some(false)
    } else {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::{to_parry, vec_to_parry};
    use parry3d::shape::{Capsule, Cuboid};
    use rand::{Rng, SeedableRng};

    fn random_pose(rng: &mut impl Rng, spread: f64) -> Iso {
        let t = Vec3::from_fn(|_, _| rng.random_range(-spread..spread));
        let axis = Vec3::from_fn(|_, _| rng.random_range(-3.2..3.2));
        Iso::new(t, axis)
    }

    /// Against a brute-force distance (20,001 points along the segment, each
    /// clamped to the box) and against parry's boolean GJK, which these replace,
    /// on random capsules and boxes near each other. (parry's `f32` distance is
    /// off by up to a millimetre at 0.15 m here; its yes/no answer is asked only
    /// clear of touching.)
    #[test]
    fn segment_box_matches_brute_force_and_parry() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let (mut hits, mut misses) = (0, 0);
        for _ in 0..2000 {
            let pose = random_pose(&mut rng, 0.1);
            let half = Vec3::from_fn(|_, _| rng.random_range(0.005..0.2));
            let a = Pt3::from(Vec3::from_fn(|_, _| rng.random_range(-0.3..0.3)));
            // A sphere now and then (a degenerate segment).
            let b = if rng.random_bool(0.1) {
                a
            } else {
                Pt3::from(Vec3::from_fn(|_, _| rng.random_range(-0.3..0.3)))
            };
            let radius = rng.random_range(0.0..0.06);
            let ours = segment_box_distance2(&a, &b, &pose, &half).sqrt();
            let brute = (0..=20000)
                .map(|k| {
                    let p = pose.inverse_transform_point(&(a + (b - a) * (k as f64 / 20000.0))).coords;
                    Vec3::from_fn(|i, _| (p[i].abs() - half[i]).max(0.0)).norm()
                })
                .fold(f64::INFINITY, f64::min);
            // The samples are at most 26 µm apart (a 1 m segment at most).
            assert!(
                ours <= brute + 1e-12 && brute - ours < 3e-5,
                "{a} {b} box {half} at {pose}: {ours} vs {brute}"
            );
            let d = ours - radius;
            if d.abs() > 1e-4 {
                let capsule = Capsule::new(vec_to_parry(&a.coords), vec_to_parry(&b.coords), radius as f32);
                let theirs = parry3d::query::intersection_test(
                    &parry3d::math::Pose::IDENTITY,
                    &capsule,
                    &to_parry(&pose),
                    &Cuboid::new(vec_to_parry(&half)),
                )
                .expect("supported");
                assert_eq!(d < 0.0, theirs.intersecting, "{a} {b} r {radius} box {half} at {pose}: {d}");
                if d < 0.0 { hits += 1 } else { misses += 1 }
            }
        }
        assert!(hits > 300 && misses > 300, "both outcomes sampled: {hits} / {misses}");
    }

    #[test]
    fn boxes_match_parry() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let (mut hits, mut misses) = (0, 0);
        for _ in 0..4000 {
            let (pa, pb) = (random_pose(&mut rng, 0.15), random_pose(&mut rng, 0.15));
            let ha = Vec3::from_fn(|_, _| rng.random_range(0.005..0.15));
            let hb = Vec3::from_fn(|_, _| rng.random_range(0.005..0.15));
            let theirs = parry3d::query::distance(
                &to_parry(&pa),
                &Cuboid::new(vec_to_parry(&ha)),
                &to_parry(&pb),
                &Cuboid::new(vec_to_parry(&hb)),
            )
            .expect("supported")
            .distance as f64;
            if theirs > 1e-5 {
                assert!(!boxes_overlap(&pa, &ha, &pb, &hb), "apart by {theirs}: {pa} {ha} / {pb} {hb}");
                misses += 1;
            } else if theirs == 0.0 {
                // Overlapping, or within parry's precision of touching: ask the
                // penetration depth.
                let depth = -parry3d::query::contact(
                    &to_parry(&pa),
                    &Cuboid::new(vec_to_parry(&ha)),
                    &to_parry(&pb),
                    &Cuboid::new(vec_to_parry(&hb)),
                    0.0,
                )
                .expect("supported")
                .map_or(0.0, |c| c.dist as f64);
                if depth > 1e-5 {
                    assert!(boxes_overlap(&pa, &ha, &pb, &hb), "{depth} deep: {pa} {ha} / {pb} {hb}");
                    hits += 1;
                }
            }
        }
        assert!(hits > 500 && misses > 500, "both outcomes sampled: {hits} / {misses}");
    }

    /// The cylinder pre-tests against parry's distance between a capsule or a
    /// box and a cylinder: each decided answer agrees (clear of touching), and
    /// most pairs near the cylinder are decided.
    #[test]
    fn cylinder_pretests_match_parry() {
        use parry3d::shape::Cylinder;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(13);
        // parry's cylinder runs along its local y, ours along x.
        let y_to_x = Iso::rotation(Vec3::z() * std::f64::consts::FRAC_PI_2);
        let (mut decided, mut rim, mut yes, mut no) = (0, 0, 0, 0);
        for k in 0..6000 {
            let pose = random_pose(&mut rng, 0.1);
            let (radius, half_length) = (rng.random_range(0.01..0.1), rng.random_range(0.01..0.2));
            let cylinder = Cylinder::new(half_length as f32, radius as f32);
            let (ours, theirs, depth) = if k % 2 == 0 {
                let a = Pt3::from(Vec3::from_fn(|_, _| rng.random_range(-0.3..0.3)));
                let b = if rng.random_bool(0.1) {
                    a
                } else {
                    Pt3::from(Vec3::from_fn(|_, _| rng.random_range(-0.3..0.3)))
                };
                let r = rng.random_range(0.0..0.06);
                let capsule = Capsule::new(vec_to_parry(&a.coords), vec_to_parry(&b.coords), r as f32);
                let distance = parry3d::query::distance(
                    &parry3d::math::Pose::IDENTITY,
                    &capsule,
                    &to_parry(&(pose * y_to_x)),
                    &cylinder,
                )
                .expect("supported")
                .distance as f64;
                let depth = -parry3d::query::contact(
                    &parry3d::math::Pose::IDENTITY,
                    &capsule,
                    &to_parry(&(pose * y_to_x)),
                    &cylinder,
                    0.0,
                )
                .expect("supported")
                .map_or(0.0, |c| c.dist as f64);
                (capsule_cylinder_overlap((&a, &b, r), &pose, radius, half_length), distance, depth)
            } else {
                let box_pose = random_pose(&mut rng, 0.15);
                let half = Vec3::from_fn(|_, _| rng.random_range(0.005..0.15));
                let distance = parry3d::query::distance(
                    &to_parry(&box_pose),
                    &Cuboid::new(vec_to_parry(&half)),
                    &to_parry(&(pose * y_to_x)),
                    &cylinder,
                )
                .expect("supported")
                .distance as f64;
                let depth = -parry3d::query::contact(
                    &to_parry(&box_pose),
                    &Cuboid::new(vec_to_parry(&half)),
                    &to_parry(&(pose * y_to_x)),
                    &cylinder,
                    0.0,
                )
                .expect("supported")
                .map_or(0.0, |c| c.dist as f64);
                (box_cylinder_overlap((&box_pose, &half), &pose, radius, half_length), distance, depth)
            };
            match ours {
                Some(overlap) => {
                    decided += 1;
                    if theirs > 1e-4 {
                        assert!(!overlap, "pair {k}: apart by {theirs}, said overlapping");
                        no += 1;
                    } else if theirs == 0.0 && depth > 1e-4 {
                        assert!(overlap, "pair {k}: {depth} deep, said apart");
                        yes += 1;
                    }
                }
                None => rim += 1,
            }
        }
        assert!(yes > 500 && no > 500, "both outcomes sampled: {yes} / {no}");
        assert!(decided > 4 * rim, "{decided} decided, {rim} left to the rim");
    }
}
