//! Closed-form yes/no tests for the pairs the motion level checks most: an arm
//! capsule or a hand box against a box (the duck-board resting on the table, or
//! held). parry answers these by GJK in `f32`; these are exact in `f64` and a
//! few times cheaper, and `tests` hold them to parry on random pairs.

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
}
