//! Cartesian segments: a TCP path (and the object pose it implies) sampled within
//! the step limits, IK continuous with the previous step, every point checked.

use super::{Builder, Grip, Motion, SegmentFailure, Waypoint};
use crate::collision::Held;
use crate::grasp::Grasp;
use crate::math::{Iso, Pt3, Vec3};
use crate::robot::Joints;

/// Interpolates two poses: position linearly, orientation by slerp.
pub fn interpolate(a: &Iso, b: &Iso, s: f64) -> Iso {
    let p = a.translation.vector.lerp(&b.translation.vector, s);
    let r = a.rotation.try_slerp(&b.rotation, s, 1e-12).unwrap_or(a.rotation);
    Iso::from_parts(p.into(), r)
}

fn turn(a: &Iso, b: &Iso) -> f64 {
    a.rotation.angle_to(&b.rotation)
}

/// Samples `path` (TCP and object pose at `s ∈ [0, 1]`) finely enough for the step
/// limits, follows it by IK from `q0`, checks every point. `contact`: the object
/// must stay on the table (within 3 mm).
#[allow(clippy::too_many_arguments)]
fn follow(
    b: &mut Builder,
    q0: &Joints,
    path: &dyn Fn(f64) -> Result<(Iso, Iso), SegmentFailure>,
    width: f64,
    grip: Grip,
    contact: bool,
) -> Result<Vec<Waypoint>, SegmentFailure> {
    let st = b.settings;
    let max_turn = st.max_turn_deg.to_radians();
    let (t0, o0) = path(0.0)?;
    let (t1, o1) = path(1.0)?;
    let mut n = ((t0.translation.vector - t1.translation.vector).norm() / st.max_step)
        .max(turn(&t0, &t1) / max_turn)
        .max(turn(&o0, &o1) / max_turn)
        .ceil()
        .max(1.0) as usize;
    // Refine until every step of the sampled path (not only the chord) is within
    // the limits: pivots and droops curve.
    let samples = loop {
        let s: Result<Vec<(Iso, Iso)>, SegmentFailure> = (0..=n).map(|k| path(k as f64 / n as f64)).collect();
        let s = s?;
        let ok = s.windows(2).all(|w| {
            (w[0].0.translation.vector - w[1].0.translation.vector).norm() <= st.max_step
                && turn(&w[0].0, &w[1].0) <= max_turn
                && turn(&w[0].1, &w[1].1) <= max_turn
        });
        if ok || n > 4096 {
            break s;
        }
        n *= 2;
    };
    let robot = b.world.robot;
    let top = b.world.collision.table_top;
    let mut out = Vec::with_capacity(samples.len());
    let mut prev = *q0;
    for (k, (tcp, object)) in samples.into_iter().enumerate() {
        let at = 100.0 * k as f64 / n as f64;
        let q = if k == 0 {
            *q0
        } else {
            let sols = robot.ik_near(&tcp, &prev);
            let step = |q: &Joints| q.iter().zip(&prev).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
            let best = sols
                .as_slice()
                .iter()
                .min_by(|a, b| step(a).total_cmp(&step(b)))
                .copied()
                .ok_or(SegmentFailure::Unreachable { at })?;
            let jump = step(&best);
            if jump > st.max_joint_step {
                return Err(SegmentFailure::JointJump { at, jump });
            }
            let fk = robot.tcp(&best);
            let held = Held { object: &b.world.object, tcp_from_object: fk.inverse() * object };
            if !b.world.collision.is_free(robot, &best, width, Some(&held), &mut b.scratch) {
                let report = b.world.collision.check(robot, &best, width, Some(&held), &mut b.scratch);
                let c = &b.world.collision;
                let what =
                    report
                        .overlaps
                        .iter()
                        .map(|o| {
                            let name = Some(b.world.object.name.as_str());
                            format!(
                                "{} × {} ({:.1} mm)",
                                c.part_name(o.a, name),
                                c.part_name(o.b, name),
                                1e3 * o.depth
                            )
                        })
                        .chain(report.object_table.filter(|t| t.depth() > 0.0).map(|t| {
                            format!("{} × table ({:.1} mm deep)", b.world.object.name, 1e3 * t.depth())
                        }))
                        .collect::<Vec<_>>()
                        .join(", ");
                return Err(SegmentFailure::Collision { at, what });
            }
            best
        };
        if contact {
            let gap = b.world.object.geometry.placed(&object).lowest_point().z - top;
            if gap.abs() > 0.003 {
                return Err(SegmentFailure::LostContact { at, gap });
            }
        }
        out.push(Waypoint {
            t: 0.0,
            joints: q,
            tcp: robot.tcp(&q),
            width,
            grip,
            object,
            motion: Motion::Transit,
            grasp: None,
        });
        prev = q;
    }
    Ok(out)
}

/// A straight TCP line from `from` to `to` starting at `q0`; the object moves
/// rigidly with the TCP if `held`, else stays at `object`.
#[allow(clippy::too_many_arguments)]
pub(super) fn straight(
    b: &mut Builder,
    q0: &Joints,
    from: &Iso,
    to: &Iso,
    object: &Iso,
    width: f64,
    grip: Grip,
    held: bool,
) -> Result<Vec<Waypoint>, SegmentFailure> {
    let tcp_from_object = from.inverse() * object;
    let (from, to, object) = (*from, *to, *object);
    let path = move |s: f64| {
        let tcp = interpolate(&from, &to, s);
        Ok((tcp, if held { tcp * tcp_from_object } else { object }))
    };
    follow(b, q0, &path, width, grip, false)
}

/// A slide with grasp `g` from object pose `a` to `c`, the object kept on the
/// table: moved and turned about the vertical, or turned about its table contact
/// (a pivot across bouquet pitches).
pub(super) fn slide(b: &mut Builder, a: &Iso, c: &Iso, g: &Grasp) -> Result<Vec<Waypoint>, SegmentFailure> {
    let rel = c.rotation * a.rotation.inverse();
    let (a, c) = (*a, *c);
    let object_path: Box<dyn Fn(f64) -> Iso> = if (rel * Vec3::z() - Vec3::z()).norm() < 1e-6 {
        Box::new(move |s| interpolate(&a, &c, s))
    } else {
        // A turn about a horizontal axis through the table contact: the fixed
        // line of the rigid motion a → c (the pseudo-inverse solves (I − R) p = t
        // on the plane normal to the axis), taken where it meets the contact.
        let motion = c * a.inverse();
        let (axis, _) = rel.axis_angle().expect("a turn, not the identity");
        let m = nalgebra::Matrix3::identity() - rel.to_rotation_matrix().into_inner();
        let p0 = m
            .svd(true, true)
            .solve(&motion.translation.vector, 1e-9)
            .map_err(|e| SegmentFailure::Inconsistent(format!("no fixed axis: {e}")))?;
        let low = b.world.object.geometry.placed(&a).lowest_point().coords;
        let pivot: Pt3 = (p0 + axis.into_inner() * (low - p0).dot(&axis)).into();
        if (pivot.z - b.world.collision.table_top).abs() > 3e-3 {
            return Err(SegmentFailure::Inconsistent(format!(
                "the turn's axis is {:.1} mm off the table",
                1e3 * (pivot.z - b.world.collision.table_top)
            )));
        }
        let about = move |s: f64| {
            let r = rel.powf(s);
            Iso::translation(pivot.x, pivot.y, pivot.z)
                * Iso::from_parts(Default::default(), r)
                * Iso::translation(-pivot.x, -pivot.y, -pivot.z)
                * a
        };
        let end = about(1.0);
        if (end.translation.vector - c.translation.vector).norm() > 1e-3
            || turn(&end, &c) > 0.5f64.to_radians()
        {
            return Err(SegmentFailure::Inconsistent(format!(
                "a turn about the table contact misses the next pose by {:.1} mm",
                1e3 * (end.translation.vector - c.translation.vector).norm()
            )));
        }
        Box::new(about)
    };
    let object_from_tcp = g.object_from_tcp();
    let path = move |s: f64| {
        let o = object_path(s);
        Ok((o * object_from_tcp, o))
    };
    let q0 = b.last().joints;
    follow(b, &q0, &path, g.width, Grip::Closed, true)
}

/// The object pose when the TCP is at `tcp` and the object has turned in hand by
/// `φ` about the jaw axis (TCP y through `jaw_point`, TCP frame) from
/// `tcp_from_object`, with `φ` chosen (nearest `guess`) so that the object's lowest
/// point touches the table.
pub(super) fn droop_object(
    b: &Builder,
    tcp: &Iso,
    jaw_point: &Pt3,
    tcp_from_object: &Iso,
    range: (f64, f64),
    guess: f64,
) -> Option<Iso> {
    let top = b.world.collision.table_top;
    let j = jaw_point.coords;
    let pose = |phi: f64| {
        tcp * Iso::translation(j.x, j.y, j.z)
            * Iso::rotation(Vec3::y() * phi)
            * Iso::translation(-j.x, -j.y, -j.z)
            * tcp_from_object
    };
    let f = |phi: f64| b.world.object.geometry.placed(&pose(phi)).lowest_point().z - top;
    let (lo, hi) = range;
    let n = 48;
    let xs: Vec<f64> = (0..=n).map(|k| lo + (hi - lo) * k as f64 / n as f64).collect();
    let fs: Vec<f64> = xs.iter().map(|&x| f(x)).collect();
    let mut best: Option<(f64, f64)> = None;
    // Touching without crossing (a flat object turned about a line on its own
    // axis only goes deeper either way): a sample within 1 µm is a root.
    for k in 0..=n {
        if fs[k].abs() <= 1e-6 && best.is_none_or(|(r, _)| (xs[k] - guess).abs() < (r - guess).abs()) {
            best = Some((xs[k], 0.0));
        }
    }
    for k in 0..n {
        if fs[k].signum() != fs[k + 1].signum() {
            let (mut a, mut c, fa) = (xs[k], xs[k + 1], fs[k]);
            for _ in 0..50 {
                let m = 0.5 * (a + c);
                if f(m).signum() == fa.signum() {
                    a = m;
                } else {
                    c = m;
                }
            }
            let root = 0.5 * (a + c);
            if best.is_none_or(|(r, _)| (root - guess).abs() < (r - guess).abs()) {
                best = Some((root, 0.0));
            }
        }
    }
    best.map(|(phi, _)| pose(phi))
}

/// A droop from `a` (grasp `ga`) to `c` (grasp `gb`, the next in `ga`'s rotation
/// family): the TCP moves on a line with its orientation kept, the object turns
/// in the soft grasp about the jaw axis, its far end on the table.
pub(super) fn droop(
    b: &mut Builder,
    a: &Iso,
    c: &Iso,
    ga: &Grasp,
    gb: &Grasp,
) -> Result<Vec<Waypoint>, SegmentFailure> {
    let (ta, tc) = (a * ga.object_from_tcp(), c * gb.object_from_tcp());
    let (fa, fc) = (ta.inverse() * a, tc.inverse() * c);
    // The in-hand turn from a to c: about the jaw axis (TCP y) through the grasp
    // point (the contacts' midpoint, which may sit off the TCP along z).
    let rel = fc * fa.inverse();
    let scaled = rel.rotation.scaled_axis();
    let phi_end = scaled.y;
    let jaw_point = fa * ga.grasp_point();
    if (scaled - Vec3::y() * phi_end).norm() > 1e-3 || (rel * jaw_point - jaw_point).norm() > 1e-4 {
        return Err(SegmentFailure::Inconsistent(
            "the two grasps do not differ by a turn about the jaw axis".into(),
        ));
    }
    let span = phi_end.abs().max(1e-3);
    let range = (phi_end.min(0.0) - 0.5 * span, phi_end.max(0.0) + 0.5 * span);
    let path = |s: f64| {
        let tcp = interpolate(&ta, &tc, s);
        droop_object(b, &tcp, &jaw_point, &fa, range, s * phi_end)
            .map(|o| (tcp, o))
            .ok_or(SegmentFailure::NoDroopAngle { at: 100.0 * s })
    };
    // `follow` needs the builder mutably; sample the path first through a shared view.
    let q0 = b.last().joints;
    let samples: Vec<(f64, Iso, Iso)> = {
        let n = 256;
        let mut v = Vec::with_capacity(n + 1);
        for k in 0..=n {
            let s = k as f64 / n as f64;
            let (t, o) = path(s)?;
            v.push((s, t, o));
        }
        v
    };
    let lookup = move |s: f64| -> Result<(Iso, Iso), SegmentFailure> {
        // Piecewise interpolation of the finely solved path.
        let x = s * (samples.len() - 1) as f64;
        let k = (x.floor() as usize).min(samples.len() - 2);
        let u = x - k as f64;
        Ok((
            interpolate(&samples[k].1, &samples[k + 1].1, u),
            interpolate(&samples[k].2, &samples[k + 1].2, u),
        ))
    };
    follow(b, &q0, &lookup, gb.width.max(ga.width), Grip::Soft, true)
}
