//! A droop's in-hand angle, held against a brute-force search: for droop edges of
//! the stick's graph, at eleven points of the way, `DroopPath::at` finds the
//! angle that puts the object's lowest point on the table (to 1 µm), and the
//! same angle as a dense scan of 4,000 samples refined by plain bisection (the
//! root nearest the linear guess), to 1e-9 rad.

use repose_planner::droop::DroopPath;
use repose_planner::graph::{Node, Primitive};
use repose_planner::math::{Iso, Vec3};

/// The reference: the in-hand angle by a dense scan, nearest `guess`.
fn reference(f: impl Fn(f64) -> f64, lo: f64, hi: f64, guess: f64) -> Option<f64> {
    let n = 4000;
    let x = |k: usize| lo + (hi - lo) * k as f64 / n as f64;
    let mut best: Option<f64> = None;
    for k in 0..n {
        let (a, c) = (x(k), x(k + 1));
        let (fa, fc) = (f(a), f(c));
        let root = if fa.abs() <= 1e-6 {
            Some(a)
        } else if fa.signum() != fc.signum() {
            let (mut a, mut c) = (a, c);
            for _ in 0..60 {
                let m = 0.5 * (a + c);
                if f(m).signum() == fa.signum() { a = m } else { c = m }
            }
            Some(0.5 * (a + c))
        } else {
            None
        };
        if let Some(r) = root
            && best.is_none_or(|b| (r - guess).abs() < (b - guess).abs())
        {
            best = Some(r);
        }
    }
    best
}

#[test]
fn droop_angles_match_a_dense_search() {
    let b = repose_tests::built("stick");
    let world = b.world();
    let top = b.cell.spec.table.top_z;
    let mut checked = 0;
    'edges: for n in 0..b.graph.nodes.len() as u32 {
        let Node::Held { pose: pa, grasp: ga, .. } = b.graph.nodes[n as usize] else { continue };
        for e in b.graph.out_edges(n) {
            if e.primitive() != Primitive::Droop || checked >= 40 {
                continue;
            }
            let Node::Held { pose: pc, grasp: gc, .. } = b.graph.nodes[e.to as usize] else { continue };
            let (ia, ic) = (b.graph.poses[pa as usize].iso(), b.graph.poses[pc as usize].iso());
            let (g1, g2) = (&b.db.grasps[ga as usize], &b.db.grasps[gc as usize]);
            let d = DroopPath::new(&ia, &ic, g1, g2).expect("a droop edge is a droop");
            for k in 0..=10 {
                let s = k as f64 / 10.0;
                let (tcp, object) = d.at(s, &world.object, top).expect("the graph's droops touch down");
                let low = world.object.geometry.placed(&object).lowest_point().z;
                assert!((low - top).abs() < 1e-6, "s {s}: lowest point {low} off the table top {top}");
                // The same angle as the dense search. The start fixes the object in
                // the TCP frame; the turn is about TCP y through the grasp point.
                let (tcp_a, start) = d.at(0.0, &world.object, top).unwrap();
                let fa = tcp_a.inverse() * start;
                let phi = ((tcp.inverse() * object).rotation * fa.rotation.inverse()).scaled_axis().y;
                let span = d.phi_end.abs().max(1e-3);
                let (lo, hi) = (d.phi_end.min(0.0) - 0.5 * span, d.phi_end.max(0.0) + 0.5 * span);
                let j = (fa * g1.grasp_point()).coords;
                let pose = |phi: f64| {
                    tcp * Iso::translation(j.x, j.y, j.z)
                        * Iso::rotation(Vec3::y() * phi)
                        * Iso::translation(-j.x, -j.y, -j.z)
                        * fa
                };
                let want = reference(
                    |p| world.object.geometry.placed(&pose(p)).lowest_point().z - top,
                    lo,
                    hi,
                    s * d.phi_end,
                )
                .expect("the dense search finds one too");
                assert!((phi - want).abs() < 1e-9, "s {s}: {phi} against the dense search's {want}");
            }
            checked += 1;
            if checked >= 40 {
                break 'edges;
            }
        }
    }
    assert_eq!(checked, 40, "droop edges checked");
}
