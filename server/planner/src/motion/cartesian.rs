//! Cartesian segments: a TCP path (and the object pose it implies) sampled within
//! the step limits, IK continuous with the previous step, every point checked.

use super::{Builder, Grip, Jaws, Motion, SegmentFailure, Waypoint};
use crate::collision::{Held, Resting};
use crate::droop::{DroopPath, pivot_centre, pivot_path};
use crate::grasp::Grasp;
use crate::math::Iso;
use crate::mechanics::DroopSample;
use crate::robot::Joints;

pub use crate::math::interpolate;

fn turn(a: &Iso, b: &Iso) -> f64 {
    a.rotation.angle_to(&b.rotation)
}

/// Samples `path` (TCP and object pose at `s ∈ [0, 1]`) finely enough for the step
/// limits, follows it by IK from `q0`, checks every point. `contact`: the object
/// must stay on the table (within 3 mm). With the jaws open the object rests
/// (an obstacle to the whole hand), else it is held.
fn follow(
    b: &mut Builder,
    q0: &Joints,
    path: &dyn Fn(f64) -> Result<(Iso, Iso), SegmentFailure>,
    jaws: Jaws,
    contact: bool,
) -> Result<Vec<Waypoint>, SegmentFailure> {
    let (width, grip) = (jaws.width, jaws.grip);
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
        // A long slide or droop takes tens of milliseconds: a deadline is kept to
        // within a few points of it, not a whole segment.
        if k % 16 == 0 && st.deadline.is_some_and(|d| std::time::Instant::now() > d) {
            return Err(SegmentFailure::DeadlinePassed { at });
        }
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
            let c = b.world.collision;
            // The yes/no check counts touching as overlapping; the full check,
            // which measures depth, decides (the object resting on the table
            // touches by design).
            let report = if grip == Grip::Open {
                let resting = Resting { object: &b.world.object, pose: object };
                (!c.is_free_beside(robot, &best, width, &resting, &mut b.scratch))
                    .then(|| c.check_beside(robot, &best, width, &resting, &mut b.scratch))
            } else {
                let held = Held { object: &b.world.object, tcp_from_object: fk.inverse() * object };
                (!c.is_free(robot, &best, width, Some(&held), &mut b.scratch))
                    .then(|| c.check(robot, &best, width, Some(&held), &mut b.scratch))
            }
            .filter(|r| !r.is_free());
            if let Some(report) = report {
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
            force: jaws.force,
            object,
            motion: Motion::Transit,
            grasp: None,
        });
        prev = q;
    }
    Ok(out)
}

/// A straight TCP line from `from` to `to` starting at `q0`; the object moves
/// rigidly with the TCP if the jaws hold it, else rests at `object`.
pub(super) fn straight(
    b: &mut Builder,
    q0: &Joints,
    (from, to): (&Iso, &Iso),
    object: &Iso,
    jaws: Jaws,
) -> Result<Vec<Waypoint>, SegmentFailure> {
    let tcp_from_object = from.inverse() * object;
    let (from, to, object) = (*from, *to, *object);
    let held = jaws.grip != Grip::Open;
    let path = move |s: f64| {
        let tcp = interpolate(&from, &to, s);
        Ok((tcp, if held { tcp * tcp_from_object } else { object }))
    };
    follow(b, q0, &path, jaws, false)
}

/// A slide with grasp `g` from object pose `a` to `c`, the object kept on the
/// table: moved and turned about the vertical, or turned about its table contact
/// (a pivot across bouquet pitches; [`crate::droop::pivot_centre`]).
pub(super) fn slide(b: &mut Builder, a: &Iso, c: &Iso, g: &Grasp) -> Result<Vec<Waypoint>, SegmentFailure> {
    let q0 = b.last().joints;
    match slide_from(b, &q0, a, c, g) {
        Err(SegmentFailure::Inconsistent(why)) => {
            // Between poses of different pitch that are no single turn apart (a
            // query end off the bouquets' pitch grid): a pivot about the tilted
            // end's table contact to the other's pitch, and a slide; each order
            // the poses allow is tried.
            let mut failure = SegmentFailure::Inconsistent(why);
            for mid in split_pivots(b, a, c) {
                let legs = slide_from(b, &q0, a, &mid, g).and_then(|mut points| {
                    let q1 = points.last().expect("non-empty").joints;
                    let rest = slide_from(b, &q1, &mid, c, g)?;
                    points.extend(rest.into_iter().skip(1));
                    Ok(points)
                });
                match legs {
                    Ok(points) => return Ok(points),
                    Err(e) => failure = e,
                }
            }
            Err(failure)
        }
        other => other,
    }
}

/// The poses between `a` and `c` where a slide and a pivot meet: a tilted `c`
/// pivoted to `a`'s pitch about its own contact (slide, then pivot: how a goal
/// off the grid is entered), and a tilted `a` pivoted to `c`'s (pivot, then
/// slide: how a start off the grid leaves). A pose lying flat has no single
/// contact to pivot about, so it is never the one pivoted.
fn split_pivots(b: &Builder, a: &Iso, c: &Iso) -> Vec<Iso> {
    use crate::droop::{pitch_of, pitched};
    let tilted_contact =
        |p: &Iso| (pitch_of(p).abs() > 1e-6).then(|| b.world.object.geometry.placed(p).lowest_point());
    let planar = |x: &Iso, y: &Iso| {
        let rel = y.rotation * x.rotation.inverse();
        (rel * crate::math::Vec3::z() - crate::math::Vec3::z()).norm() < 1e-6
    };
    let slide_first = tilted_contact(c).and_then(|k| pitched(c, &k, pitch_of(a))).filter(|m| planar(a, m));
    let pivot_first = tilted_contact(a).and_then(|k| pitched(a, &k, pitch_of(c))).filter(|m| planar(m, c));
    slide_first.into_iter().chain(pivot_first).collect()
}

/// A slide from `a` to `c` starting with the arm at `q0` (see [`slide`]).
fn slide_from(
    b: &mut Builder,
    q0: &Joints,
    a: &Iso,
    c: &Iso,
    g: &Grasp,
) -> Result<Vec<Waypoint>, SegmentFailure> {
    let centre = pivot_centre(a, c, &b.world.object).map_err(SegmentFailure::Inconsistent)?;
    if let Some(pivot) = centre {
        if (pivot.z - b.world.collision.table_top).abs() > 3e-3 {
            return Err(SegmentFailure::Inconsistent(format!(
                "the turn's axis is {:.1} mm off the table",
                1e3 * (pivot.z - b.world.collision.table_top)
            )));
        }
        let end = pivot_path(a, c, centre, 1.0);
        if (end.translation.vector - c.translation.vector).norm() > 1e-3
            || turn(&end, c) > 0.5f64.to_radians()
        {
            return Err(SegmentFailure::Inconsistent(format!(
                "a turn about the table contact misses the next pose by {:.1} mm",
                1e3 * (end.translation.vector - c.translation.vector).norm()
            )));
        }
    }
    let (a, c) = (*a, *c);
    let object_from_tcp = g.object_from_tcp();
    let path = move |s: f64| {
        let o = pivot_path(&a, &c, centre, s);
        Ok((o * object_from_tcp, o))
    };
    let points = follow(b, q0, &path, b.firm(g.width), true)?;
    // The mechanics along the path actually executed, each point as it rests:
    // flat, or on one end (a pivot from flat is tilted after its first step).
    let (robust, nominal) = (b.world.mechanics, b.world.mechanics.nominal());
    for (k, w) in points.iter().enumerate() {
        let flat = super::rests_stably(b.world, &w.object);
        let world = b.world;
        b.judge(
            world.slide_assess(&robust, &w.object, g, flat),
            || world.slide_assess(&nominal, &w.object, g, flat),
            100.0 * k as f64 / (points.len() - 1).max(1) as f64,
        )?;
    }
    Ok(points)
}

/// A droop from `a` (grasp `ga`) to `c` (grasp `gb`, the next in `ga`'s rotation
/// family): the TCP moves on a line with its orientation kept, the object turns
/// in the soft grasp about the jaw axis, its far end on the table
/// ([`DroopPath`]).
pub(super) fn droop(
    b: &mut Builder,
    a: &Iso,
    c: &Iso,
    ga: &Grasp,
    gb: &Grasp,
) -> Result<Vec<Waypoint>, SegmentFailure> {
    let droop = DroopPath::new(a, c, ga, gb).ok_or_else(|| {
        SegmentFailure::Inconsistent("the two grasps do not differ by a turn about the jaw axis".into())
    })?;
    let top = b.world.collision.table_top;
    let path =
        |s: f64| droop.at(s, &b.world.object, top).ok_or(SegmentFailure::NoDroopAngle { at: 100.0 * s });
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
    // The mechanics along the path actually executed (the TCP's chord moves the
    // table contact), every fourth of its samples, the pads' torsion from their
    // contact at each in-hand angle: the force with the most margin.
    let section = b.world.cell.object(&b.world.object.name).expect("the world's object is in its cell");
    let com = crate::math::Pt3::from(section.com);
    let pads = b.world.pad_contact();
    let drooping: Option<Vec<DroopSample>> = samples
        .iter()
        .step_by(4)
        .map(|(_, t, o)| {
            let (grasp, com) = (o * ga.grasp_point(), o * com);
            let contact = crate::droop::table_contact(&b.world.object, o, &grasp, &com);
            DroopSample::at(&contact, &grasp, &com, pads.torsion(&(o.inverse() * t), ga.width))
        })
        .collect();
    let drooping =
        drooping.ok_or(SegmentFailure::Inconsistent("the grasp is above the table contact".into()))?;
    let up = samples.last().expect("sampled").1.translation.z > samples[0].1.translation.z;
    // The soft force is chosen over the whole box (milliseconds): not past a deadline.
    if b.settings.deadline.is_some_and(|d| std::time::Instant::now() > d) {
        return Err(SegmentFailure::DeadlinePassed { at: 0.0 });
    }
    let robust = b.world.mechanics;
    let (force, over_box) = if b.settings.robust {
        robust.droop_best(&drooping, up)
    } else {
        // Nominal: the force with the most nominal margin, judged over the box too.
        let (f, _) = robust.nominal().droop_best(&drooping, up);
        (f, robust.droop_margin(&drooping, up, f))
    };
    let nominal = || robust.nominal().droop_margin(&drooping, up, force);
    b.judge(over_box, nominal, 0.0).inspect_err(|_| {
        if std::env::var_os("REPOSE_DEBUG_MOTION").is_some() {
            eprintln!("droop samples (up {up}): first {:?} last {:?}", drooping.first(), drooping.last());
        }
    })?;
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
    let jaws = Jaws { width: gb.width.max(ga.width), grip: Grip::Soft, force };
    follow(b, &q0, &lookup, jaws, true)
}
