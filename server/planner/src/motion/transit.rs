//! Joint-space transit: RRT-Connect (seeded, so a plan is reproducible) with
//! shortcutting, and densification of its straight joint-space edges into points
//! within the Cartesian step limits.

use std::collections::HashMap;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::{Builder, Jaws, Motion, SegmentFailure, Waypoint};
use crate::math::Iso;
use crate::robot::Joints;

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TransitSettings {
    pub seed: u64,
    pub max_iterations: usize,
    /// Iterations of a transit whose ends have the wrist on different sides
    /// ([`crate::robot::ur::wrist_side`]): one that turns the hand over.
    pub turning_wrist_iterations: usize,
    /// Tree extension step, radians (max-norm).
    pub step: f64,
    /// Edges are checked at this joint resolution, radians (max-norm).
    pub resolution: f64,
    /// Shortcut attempts on a found path.
    pub shortcuts: usize,
    /// Samples lie within this margin around the box of start and goal, radians.
    pub sample_margin: f64,
}

impl Default for TransitSettings {
    fn default() -> Self {
        TransitSettings {
            seed: 1,
            // A transit that fails runs every iteration, and the duck-board's
            // fail often (its board is a wide obstacle; the two ends in IK
            // branches no path joins), each a re-search: 3000 made its plans
            // 250 ms. With the lift gate, of the 116 transits RRT-Connect
            // found over `task_level`'s 200 seeded tasks (100 stick, 100
            // duck-board, motion on, capped at 5000), the slowest took 670
            // iterations, 2 (both duck-board) took over 400, none of the
            // stick's over 300; the 54 that failed on the duck-board's 19
            // planned tasks failed at 20,000 as well. At 400 the same tasks
            // plan (re-searching past the two), in 9.7 ms p50, not 16.
            max_iterations: 400,
            // Of the 427 transits the 100 + 100 bench tasks (`out/bench`,
            // motion on) asked for, capped at 5000, every one of the 116 that
            // failed turned the wrist over. Of the 151 that turned it, 35
            // succeeded: 25 in a straight line, 6 within 100 iterations, 4 in
            // 128–241. Not one that kept the wrist's side failed. At 100, with
            // the other turning takes of a hub blocked once one fails there
            // ([`super::solve`]), the duck-board plans one task more, with 44
            // re-searches instead of 76; the stick plans the same.
            turning_wrist_iterations: 100,
            step: 0.35,
            resolution: 0.03,
            shortcuts: 80,
            sample_margin: 1.2,
        }
    }
}

fn max_norm(a: &Joints, b: &Joints) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

fn lerp(a: &Joints, b: &Joints, s: f64) -> Joints {
    std::array::from_fn(|i| a[i] + (b[i] - a[i]) * s)
}

type Free<'f> = dyn FnMut(&mut Builder, &Joints) -> bool + 'f;

/// Whether the straight joint-space edge from `a` to `c` is free at every
/// `resolution` step. The steps are checked far end first, then by halving
/// (the midpoint, the quarters, …): the same points as in order, so the same
/// answer, but a blocked edge, the common case of a transit that fails, is
/// found blocked after a few checks rather than most of them.
fn edge_free(b: &mut Builder, free: &mut Free, a: &Joints, c: &Joints) -> bool {
    let n = (max_norm(a, c) / b.settings.transit.resolution).ceil().max(1.0) as usize;
    bisection_order(n).all(|k| free(b, &lerp(a, c, k as f64 / n as f64)))
}

/// `1..=n`, each once: `n`, then the odd multiples of each power of two below
/// it, largest power first.
fn bisection_order(n: usize) -> impl Iterator<Item = usize> {
    let top = n.next_power_of_two();
    std::iter::once(n).chain(
        std::iter::successors(Some(top), |&s| (s > 1).then_some(s / 2))
            .flat_map(move |s| (s..n).step_by(2 * s)),
    )
}

struct Tree {
    q: Vec<Joints>,
    parent: Vec<usize>,
}

enum Extend {
    Trapped,
    Advanced(usize),
    Reached(usize),
}

impl Tree {
    fn nearest(&self, q: &Joints) -> usize {
        (0..self.q.len())
            .min_by(|&a, &b| max_norm(&self.q[a], q).total_cmp(&max_norm(&self.q[b], q)))
            .unwrap()
    }

    fn extend(&mut self, b: &mut Builder, free: &mut Free, target: &Joints) -> Extend {
        let near = self.nearest(target);
        let from = self.q[near];
        let d = max_norm(&from, target);
        let step = b.settings.transit.step;
        let (to, reached) = if d <= step { (*target, true) } else { (lerp(&from, target, step / d), false) };
        if !edge_free(b, free, &from, &to) {
            return Extend::Trapped;
        }
        self.q.push(to);
        self.parent.push(near);
        let i = self.q.len() - 1;
        if reached { Extend::Reached(i) } else { Extend::Advanced(i) }
    }

    fn path_to_root(&self, mut i: usize) -> Vec<Joints> {
        let mut out = vec![self.q[i]];
        while i != 0 {
            i = self.parent[i];
            out.push(self.q[i]);
        }
        out
    }
}

/// The transits one query has planned, with their outcomes, across its
/// re-searches: a re-search's plan repeats most of the last one's segments, and
/// RRT-Connect is seeded, so the same transit always ends the same way. (A take
/// tries the IK branches in turn, and a failing branch's transit runs all its
/// iterations: on 100 duck-board tasks one failed 103 times over.)
/// It keeps the last plan's motion too (`LastMotion`).
#[derive(Default)]
pub struct Memo {
    transits: HashMap<Key, Result<Vec<Joints>, SegmentFailure>>,
    pub(super) last: Option<super::LastMotion>,
}

impl Memo {
    /// How many transits are remembered.
    pub fn len(&self) -> usize {
        self.transits.len()
    }

    pub fn is_empty(&self) -> bool {
        self.transits.is_empty()
    }

    /// Forgets the last plan's motion, keeping the transits: the next plan's
    /// motion is planned step by step, its transits from memory.
    pub fn forget_last_plan(&mut self) {
        self.last = None;
    }
}

/// A transit: its ends, and what its collision check depends on.
#[derive(PartialEq, Eq, Hash)]
struct Key {
    from: [u64; 6],
    to: [u64; 6],
    context: [u64; 9],
}

/// What a transit's collision check depends on, as bits: the object resting at
/// `object` with the jaws at `width`.
pub(super) fn resting_context(object: &Iso, width: f64) -> [u64; 9] {
    let (t, q) = (object.translation.vector, object.rotation.quaternion());
    let pose = [width, t.x, t.y, t.z, q.w, q.i, q.j, q.k].map(f64::to_bits);
    std::array::from_fn(|i| if i == 0 { 1 } else { pose[i - 1] })
}

/// The same, for the object held by grasp `grasp` at jaw `width`.
pub(super) fn held_context(grasp: u32, width: f64) -> [u64; 9] {
    [2, grasp as u64, width.to_bits(), 0, 0, 0, 0, 0, 0]
}

/// [`connect`], remembered in `b`'s [`Memo`] under `context` (which must name
/// everything `free` depends on). A transit cut short by the request's
/// deadline is remembered as failed too: the re-search loop stops on the
/// deadline before it could ask again.
pub(super) fn connect_remembered(
    b: &mut Builder,
    from: &Joints,
    to: &Joints,
    context: [u64; 9],
    free: impl FnMut(&mut Builder, &Joints) -> bool,
) -> Result<Vec<Joints>, SegmentFailure> {
    let key = Key { from: from.map(f64::to_bits), to: to.map(f64::to_bits), context };
    if let Some(known) = b.transits.transits.get(&key) {
        return known.clone();
    }
    let path = connect(b, from, to, free);
    b.transits.transits.insert(key, path.clone());
    path
}

/// A collision-free joint path from `from` to `to` (both assumed free).
pub(super) fn connect(
    b: &mut Builder,
    from: &Joints,
    to: &Joints,
    mut free: impl FnMut(&mut Builder, &Joints) -> bool,
) -> Result<Vec<Joints>, SegmentFailure> {
    let free: &mut Free = &mut free;
    if !free(b, from) {
        return Err(SegmentFailure::Collision { at: 0.0, what: "transit start".into() });
    }
    if !free(b, to) {
        return Err(SegmentFailure::Collision { at: 100.0, what: "transit goal".into() });
    }
    if edge_free(b, free, from, to) {
        return Ok(vec![*from, *to]);
    }
    let s = b.settings.transit;
    let limits = b.world.robot.limits;
    let lo: Joints = std::array::from_fn(|i| (from[i].min(to[i]) - s.sample_margin).max(limits.lower[i]));
    let hi: Joints = std::array::from_fn(|i| (from[i].max(to[i]) + s.sample_margin).min(limits.upper[i]));
    let mut rng = ChaCha8Rng::seed_from_u64(s.seed);
    let mut a = Tree { q: vec![*from], parent: vec![0] };
    let mut c = Tree { q: vec![*to], parent: vec![0] };
    let mut a_is_start = true;
    let deadline = b.settings.deadline;
    // A transit that turns the wrist over has the hand swing through a half
    // turn beside the resting object: it mostly fails, and a failure runs
    // every iteration.
    let turns_wrist = crate::robot::ur::wrist_side(from) != crate::robot::ur::wrist_side(to);
    let iterations =
        if turns_wrist { s.turning_wrist_iterations.min(s.max_iterations) } else { s.max_iterations };
    for k in 0..iterations {
        // A failing transit runs all its iterations (hundreds of milliseconds on the
        // duck-board): past the request's deadline it gives up, and the re-search
        // loop answers `DeadlineExceeded`.
        if k % 32 == 0 && deadline.is_some_and(|d| std::time::Instant::now() > d) {
            return Err(SegmentFailure::NoTransit);
        }
        let sample: Joints = std::array::from_fn(|i| rng.random_range(lo[i]..=hi[i]));
        let new = match a.extend(b, free, &sample) {
            Extend::Trapped => None,
            Extend::Advanced(i) | Extend::Reached(i) => Some(i),
        };
        if let Some(i) = new {
            let target = a.q[i];
            loop {
                match c.extend(b, free, &target) {
                    Extend::Advanced(_) => continue,
                    Extend::Trapped => break,
                    Extend::Reached(j) => {
                        let (mut head, tail) = (a.path_to_root(i), c.path_to_root(j));
                        head.reverse();
                        head.extend(tail.into_iter().skip(1));
                        if !a_is_start {
                            head.reverse();
                        }
                        return Ok(shortcut(b, free, head, &mut rng));
                    }
                }
            }
        }
        std::mem::swap(&mut a, &mut c);
        a_is_start = !a_is_start;
    }
    Err(SegmentFailure::NoTransit)
}

/// Random shortcuts of `path`. A short path offers few pairs, and the draws
/// repeat them (a three-point path has one): a pair found blocked is not
/// checked again until the path changes, which leaves the draws, and so the
/// result, as they were.
fn shortcut(b: &mut Builder, free: &mut Free, mut path: Vec<Joints>, rng: &mut ChaCha8Rng) -> Vec<Joints> {
    let mut blocked: Vec<(usize, usize)> = Vec::new();
    for _ in 0..b.settings.transit.shortcuts {
        if path.len() < 3 {
            break;
        }
        let i = rng.random_range(0..path.len() - 2);
        let j = rng.random_range(i + 2..path.len());
        if blocked.contains(&(i, j)) {
            continue;
        }
        if edge_free(b, free, &path[i], &path[j]) {
            path.drain(i + 1..j);
            blocked.clear();
        } else {
            blocked.push((i, j));
        }
    }
    path
}

/// How finely [`densify`] splits a joint path's edges at first.
#[derive(Clone, Copy, PartialEq)]
pub(super) enum Split {
    /// Every 0.01 rad of the edge (max-norm), halved until within the step
    /// limits: a held object's transfer, whose frames a physics replay follows
    /// (a reader interpolates linearly between them, so every frame is a small
    /// change of velocity, and fewer frames would make each one larger).
    Fine,
    /// As few as the step limits allow: the open hand's transit, which moves
    /// nothing but the arm.
    Coarse,
}

/// Points along the joint path, each edge split so that the TCP moves at most
/// `max_step` and turns at most `max_turn_deg` between points, starting from
/// `split`; `object_at` gives the object pose for a TCP pose (fixed when
/// resting, rigid when held).
pub(super) fn densify(
    b: &Builder,
    path: &[Joints],
    object_at: impl Fn(&Iso) -> Iso,
    jaws: Jaws,
    split: Split,
) -> Vec<Waypoint> {
    let robot = b.world.robot;
    let st = b.settings;
    let max_turn = st.max_turn_deg.to_radians();
    let point = |q: Joints| {
        let tcp = robot.tcp(&q);
        Waypoint {
            t: 0.0,
            joints: q,
            tcp,
            width: jaws.width,
            grip: jaws.grip,
            force: jaws.force,
            object: object_at(&tcp),
            motion: Motion::Transit,
            grasp: None,
        }
    };
    // How much of the step limits a step from `a` to `c` takes (1: all of it).
    let usage = |a: &Waypoint, c: &Waypoint| {
        ((c.tcp.translation.vector - a.tcp.translation.vector).norm() / st.max_step)
            .max(c.tcp.rotation.angle_to(&a.tcp.rotation) / max_turn)
            .max(c.object.rotation.angle_to(&a.object.rotation) / max_turn)
    };
    let mut out = vec![point(path[0])];
    for w in path.windows(2) {
        let from = *out.last().expect("non-empty");
        let mut n = match split {
            Split::Fine => (max_norm(&w[0], &w[1]) / 0.01).ceil().max(1.0) as usize,
            // The chord's share, 5 % spare for the TCP's arc.
            Split::Coarse => (1.05 * usage(&from, &point(w[1]))).ceil().max(1.0) as usize,
        };
        let pts = loop {
            let pts: Vec<Waypoint> =
                (1..=n).map(|k| point(lerp(&w[0], &w[1], k as f64 / n as f64))).collect();
            let mut prev = from;
            let worst = pts.iter().fold(0.0f64, |worst, p| {
                let u = usage(&prev, p);
                prev = *p;
                worst.max(u)
            });
            if worst <= 1.0 || n > 1 << 14 {
                break pts;
            }
            n = match split {
                Split::Fine => 2 * n,
                // The steps shrink about as the split grows.
                Split::Coarse => (n + 1).max((1.05 * worst * n as f64).ceil() as usize),
            };
        };
        out.extend(pts);
    }
    out
}

#[cfg(test)]
mod tests {
    /// Every step of an edge is checked exactly once, whatever its length.
    #[test]
    fn bisection_order_visits_each_step_once() {
        for n in 1..200 {
            let mut seen: Vec<usize> = super::bisection_order(n).collect();
            assert_eq!(seen[0], n, "the far end first");
            seen.sort_unstable();
            assert_eq!(seen, (1..=n).collect::<Vec<_>>(), "n = {n}");
        }
    }
}
