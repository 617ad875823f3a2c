//! The segments where the hand changes what it does with the object: a take
//! (transit to the pre-grasp pose beside the resting object, approach, close),
//! a release (open, depart) and a lifted transfer (lift, transit with the
//! object held, lower). Each tries the IK branches at its far end nearest the
//! arm first ([`reach_branch`]); the transits are remembered per query
//! ([`transit::Memo`]).

use super::{Builder, Jaws, Motion, SegmentFailure, Waypoint, cartesian, transit};
use crate::collision::Held;
use crate::grasp::Grasp;
use crate::math::Iso;
use crate::robot::Joints;

/// The collision check of configuration `q` with the object resting at `object`
/// (not held): the arm, palm and fingers at jaw `width` all clear of it.
fn free_with_resting(b: &mut Builder, q: &Joints, object: &Iso, width: f64) -> bool {
    let resting = crate::collision::Resting { object: &b.world.object, pose: *object };
    b.world.collision.is_free_beside(b.world.robot, q, width, &resting, &mut b.scratch)
}

/// Whether the fingers open from grasp `g` (or close onto it) clear of the
/// resting object ([`World::jaws_clear`]).
fn jaws_clear(b: &mut Builder, q: &Joints, object: &Iso, g: &Grasp) -> bool {
    b.world.jaws_clear(object, g, q, &mut b.scratch)
}

/// The IK branches at `tcp`, nearest `from` first, with the graph node's own
/// configuration `node` among them: the transit tries them in that order, since
/// the branch nearest the current arm is the one a short transit reaches.
fn branches_near(b: &Builder, tcp: &Iso, from: &Joints, node: &Joints) -> Vec<Joints> {
    let mut sols: Vec<Joints> = b.world.robot.ik_near(tcp, from).as_slice().to_vec();
    if !sols.iter().any(|q| crate::robot::ur::joint_distance2(q, node) < 1e-12) {
        sols.push(*node);
    }
    sols.sort_by(|a, c| {
        crate::robot::ur::joint_distance2(a, from).total_cmp(&crate::robot::ur::joint_distance2(c, from))
    });
    sols
}

/// The first IK branch at `tcp` (in [`branches_near`]'s order) that is free
/// (`free_at`), whose straight leg (planned outward from it by `leg`) succeeds, and
/// that a transit from `from` to the leg's far end reaches (checked by `free`,
/// which depends on what `context` names: [`transit::connect_remembered`]):
/// that leg and the transit path.
fn reach_branch(
    b: &mut Builder,
    from: &Joints,
    tcp: &Iso,
    node: &Joints,
    mut free_at: impl FnMut(&mut Builder, &Joints) -> bool,
    mut leg: impl FnMut(&mut Builder, &Joints) -> Result<Vec<Waypoint>, SegmentFailure>,
    (context, free): ([u64; 9], impl FnMut(&mut Builder, &Joints) -> bool + Clone),
) -> Result<(Vec<Waypoint>, Vec<Joints>), SegmentFailure> {
    let mut failure = SegmentFailure::NoTransit;
    // Whether every transit tried turned the wrist over from the arm's side:
    // the re-search then blocks the hub's other turning edges too.
    let side = crate::robot::ur::wrist_side(from);
    let (mut tried, mut only_turns) = (false, true);
    for target in branches_near(b, tcp, from, node) {
        if !free_at(b, &target) {
            continue;
        }
        let t = std::time::Instant::now();
        let leg = match leg(b, &target) {
            Ok(l) => l,
            Err(e) => {
                failure = e;
                continue;
            }
        };
        b.cartesian_seconds.push(t.elapsed().as_secs_f64());
        let end = leg.last().expect("non-empty").joints;
        tried = true;
        only_turns &= crate::robot::ur::wrist_side(&end) != side;
        let t = std::time::Instant::now();
        let path = transit::connect_remembered(b, from, &end, context, free.clone());
        b.transit_seconds.push(t.elapsed().as_secs_f64());
        match path {
            Ok(p) => return Ok((leg, p)),
            Err(e) => failure = e,
        }
    }
    if failure == SegmentFailure::NoTransit && tried && only_turns {
        failure = SegmentFailure::NoTransitTurningWrist { arm_side: side };
    }
    Err(failure)
}

/// Transit to the pre-grasp pose of `g` on the object resting at `object`,
/// approach, close: at the graph node's pose (`node`: its configuration), in the
/// collision-free IK branch nearest the arm that a transit reaches.
pub(super) fn take(b: &mut Builder, object: &Iso, g: &Grasp, node: &Joints) -> Result<(), SegmentFailure> {
    let open = b.world.cell.spec.gripper.stroke[1];
    let tcp = object * g.object_from_tcp();
    let back = tcp * Iso::translation(0.0, 0.0, -b.settings.approach_distance);
    let from = b.last().joints;
    // The approach, planned backwards from the grasp: straight out along -z.
    let (retreat, path) = reach_branch(
        b,
        &from,
        &tcp,
        node,
        |b, q| jaws_clear(b, q, object, g),
        |b, q| cartesian::straight(b, q, (&tcp, &back), object, Jaws::open(open)),
        (transit::resting_context(object, open), |b, q| free_with_resting(b, q, object, open)),
    )?;
    let dense = transit::densify(b, &path, |_| *object, b.open(), transit::Split::Coarse);
    let scale = b.settings.velocity_scale;
    b.append(Motion::Transit, dense, scale);
    let approach: Vec<Waypoint> = retreat.into_iter().rev().collect();
    b.append(Motion::Approach, approach, scale);
    let firm = b.firm(g.width);
    b.jaws(Motion::Grasp, firm, Some(g.id));
    Ok(())
}

/// Open fully (the fingers clear of the object at every width on the way),
/// depart along the approach axis.
pub(super) fn release(b: &mut Builder, g: &Grasp) -> Result<(), SegmentFailure> {
    let at = *b.last();
    if !jaws_clear(b, &at.joints, &at.object, g) {
        return Err(SegmentFailure::Collision {
            at: 0.0,
            what: "the opening fingers touch the object".into(),
        });
    }
    let open = b.open();
    b.jaws(Motion::Release, open, None);
    let last = *b.last();
    let back = last.tcp * Iso::translation(0.0, 0.0, -b.settings.approach_distance);
    let t = std::time::Instant::now();
    let path = cartesian::straight(b, &last.joints, (&last.tcp, &back), &last.object, open)?;
    b.cartesian_seconds.push(t.elapsed().as_secs_f64());
    let scale = b.settings.velocity_scale;
    b.append(Motion::Depart, path, scale);
    Ok(())
}

/// The straight lift of the held object by grasp `g` from where the arm is.
pub(super) fn lift(b: &mut Builder, g: &Grasp) -> Result<Vec<Waypoint>, SegmentFailure> {
    let up = Iso::translation(0.0, 0.0, b.settings.lift_height);
    let last = *b.last();
    let t = std::time::Instant::now();
    let firm = b.firm(g.width);
    let lift = cartesian::straight(b, &last.joints, (&last.tcp, &(up * last.tcp)), &last.object, firm)?;
    b.cartesian_seconds.push(t.elapsed().as_secs_f64());
    Ok(lift)
}

/// After `lift`, transit with the object held by `g`, lower onto `object` (at
/// the graph node's configuration `node` or another branch nearer the arm).
pub(super) fn transfer(
    b: &mut Builder,
    lift: Vec<Waypoint>,
    object: &Iso,
    g: &Grasp,
    node: &Joints,
) -> Result<(), SegmentFailure> {
    let up = Iso::translation(0.0, 0.0, b.settings.lift_height);
    let firm = b.firm(g.width);
    let from = lift.last().expect("non-empty").joints;
    let tcp_from_object = g.object_from_tcp().inverse();
    let tcp = object * g.object_from_tcp();
    let held = move |b: &mut Builder, q: &Joints| {
        let h = Held { object: &b.world.object, tcp_from_object };
        b.world.collision.is_free(b.world.robot, q, g.width, Some(&h), &mut b.scratch)
    };
    // The descent, planned backwards from the table pose: straight up.
    let (lower_rev, path) = reach_branch(
        b,
        &from,
        &tcp,
        node,
        held,
        |b, q| cartesian::straight(b, q, (&tcp, &(up * tcp)), object, firm),
        (transit::held_context(g.id, g.width), held),
    )?;
    let dense = transit::densify(b, &path, |tcp| tcp * tcp_from_object, firm, transit::Split::Fine);
    // The grip holds the lifted object at every orientation it passes through
    // (the whole lever), with the acceleration the timing gives it.
    let section = b.world.cell.object(&b.world.object.name).expect("the world's object is in its cell");
    let com = crate::math::Pt3::from(section.com);
    let lever = (com - g.grasp_point()).norm();
    let torsion = b.world.torsion(g);
    let scale = b.settings.velocity_scale;
    let first = b.points.len() - 1;
    b.append(Motion::Transfer, lift, scale);
    b.append(Motion::Transfer, dense, scale);
    b.append(Motion::Transfer, lower_rev.into_iter().rev().collect(), scale);
    let accel = peak_acceleration(&b.points[first..], &com);
    let (robust, nominal) = (b.world.mechanics, b.world.mechanics.nominal());
    b.judge(robust.hold_assess(lever, &torsion, accel), || nominal.hold_assess(lever, &torsion, accel), 0.0)
}

/// The largest acceleration of the object's COM (`com`, object frame) between the
/// timed points `points`, m/s² (central differences).
fn peak_acceleration(points: &[super::Waypoint], com: &crate::math::Pt3) -> f64 {
    let at = |w: &super::Waypoint| (w.t, w.object * com);
    points
        .windows(3)
        .filter_map(|w| {
            let ((t0, p0), (t1, p1), (t2, p2)) = (at(&w[0]), at(&w[1]), at(&w[2]));
            let (d0, d1) = (t1 - t0, t2 - t1);
            (d0 > 1e-9 && d1 > 1e-9).then(|| (2.0 * ((p2 - p1) / d1 - (p1 - p0) / d0) / (d0 + d1)).norm())
        })
        .fold(0.0, f64::max)
}
