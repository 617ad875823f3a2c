//! Pictures of a plan, like the paper's figures: a **storyboard** of the critical
//! poses (arm, gripper, object and table from a fixed isometric camera, each panel
//! labelled with its pose number and primitive, start and goal marked) and the
//! **graph figure** (the combined graph by object pose and grasp: regrasp, drooping
//! and connecting nodes in distinct colours, the planned path highlighted, a
//! legend, node and edge counts). Both are SVG; [`to_png`] rasterises with resvg.

use std::fmt::Write;

use crate::collision::ObjectGeometry;
use crate::graph::{Graph, Node, Plan, PoseKind};
use crate::grasp::Grasp;
use crate::math::{Iso, Pt3, Vec3, iso_from_wire};
use crate::robot::{Joints, RobotModel};

/// Colours: what the tests look for in the pixels.
pub const OBJECT_COLOUR: [u8; 3] = [0xd2, 0x69, 0x1e];
pub const PATH_COLOUR: &str = "#f5c400";
const REGRASP_COLOUR: &str = "#3b7dd8";
const DROOP_COLOUR: &str = "#2ca05a";
const CONNECT_COLOUR: &str = "#c03bd8";

/// Storyboard panel size, pixels, and the isometric scale, pixels per metre.
pub const PANEL: (f64, f64) = (360.0, 300.0);
const SCALE: f64 = 300.0;
const COLUMNS: usize = 3;

/// Where a world point lands in panel `k` of the storyboard.
pub fn project(k: usize, p: &Pt3) -> (f64, f64) {
    let (c30, s30) = (30f64.to_radians().cos(), 30f64.to_radians().sin());
    // Camera looking from (+x, −y, +z) towards the cell: world x to the lower right.
    let (x, y, z) = (p.x - 0.3, p.y, p.z);
    let u = (x + y) * c30 * SCALE;
    let v = ((x - y) * s30 - z) * SCALE;
    let (col, row) = ((k % COLUMNS) as f64, (k / COLUMNS) as f64);
    (col * PANEL.0 + PANEL.0 / 2.0 + u, row * PANEL.1 + PANEL.1 * 0.62 + v)
}

/// The object's drawing: its outline's world points (a cylinder by its two end
/// centres, a box by its eight corners), in the object frame.
fn object_points(object: &ObjectGeometry, shape: &crate::cell::ShapeSpec) -> (Vec<Pt3>, f64) {
    use crate::cell::ShapeSpec;
    match shape {
        ShapeSpec::Cylinder { radius, length } => {
            (vec![Pt3::new(-length / 2.0, 0.0, 0.0), Pt3::new(length / 2.0, 0.0, 0.0)], *radius)
        }
        ShapeSpec::Box { size } => {
            let h = Vec3::from(*size) / 2.0;
            let mut v = Vec::new();
            for sx in [-1.0, 1.0] {
                for sy in [-1.0, 1.0] {
                    for sz in [-1.0, 1.0] {
                        v.push(Pt3::new(sx * h.x, sy * h.y, sz * h.z));
                    }
                }
            }
            (v, 0.0)
        }
        _ => {
            let r = object.geometry.placed(&Iso::identity()).lowest_point().z.abs().max(0.01);
            (vec![Pt3::origin()], r)
        }
    }
}

fn hex(c: [u8; 3]) -> String {
    format!("#{:02x}{:02x}{:02x}", c[0], c[1], c[2])
}

/// The arm configuration shown for each critical pose: the step's own, else the
/// nearest earlier one, else `ready`.
fn configurations(plan: &Plan, ready: &Joints) -> Vec<Joints> {
    let mut last = *ready;
    plan.steps
        .iter()
        .map(|s| {
            if let Some(q) = s.joints {
                last = q;
            }
            last
        })
        .collect()
}

/// Indices (in `plan.steps`) of the critical poses.
fn critical_indices(plan: &Plan) -> Vec<usize> {
    let crit: Vec<*const crate::graph::PlanStep> =
        plan.critical().into_iter().map(|s| s as *const _).collect();
    (0..plan.steps.len()).filter(|&i| crit.contains(&(&plan.steps[i] as *const _))).collect()
}

/// The object pose shown for step `i`: the step's own, or for a lifted hub (the
/// object in the air, no table pose) where the grasp holds it at the arm's
/// configuration.
fn shown_object(robot: &RobotModel, grasps: &[Grasp], plan: &Plan, qs: &[Joints], i: usize) -> Iso {
    let step = &plan.steps[i];
    match (step.node.is_some() && step.joints.is_none(), step.grasp) {
        (true, Some(g)) => robot.tcp(&qs[i]) * grasps[g as usize].object_from_tcp().inverse(),
        _ => iso_from_wire(&step.object),
    }
}

/// Where the object's centre is drawn in each storyboard panel (critical poses in
/// order): what a test checks in the pixels.
pub fn object_centres(robot: &RobotModel, grasps: &[Grasp], plan: &Plan, ready: &Joints) -> Vec<(f64, f64)> {
    let qs = configurations(plan, ready);
    critical_indices(plan)
        .into_iter()
        .enumerate()
        .map(|(k, i)| project(k, &Pt3::from(shown_object(robot, grasps, plan, &qs, i).translation.vector)))
        .collect()
}

/// The storyboard of `plan`'s critical poses.
pub fn storyboard(
    robot: &RobotModel,
    cell: &crate::Cell,
    grasps: &[Grasp],
    object: &str,
    plan: &Plan,
    ready: &Joints,
    title: &str,
) -> String {
    let section = cell.object(object).expect("the plan's object is in the cell");
    let geometry = ObjectGeometry::from_section(section).expect("a valid object");
    let (outline, radius) = object_points(&geometry, &section.shape);
    let qs = configurations(plan, ready);
    let critical = critical_indices(plan);
    let rows = critical.len().div_ceil(COLUMNS);
    let (w, h) = (PANEL.0 * COLUMNS as f64, PANEL.1 * rows as f64 + 30.0);
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}">"#
    );
    let _ = writeln!(s, r##"<rect width="{w}" height="{h}" fill="#ffffff"/>"##);
    let _ = writeln!(
        s,
        r##"<text x="8" y="{}" font-family="sans-serif" font-size="14" fill="#222">{title}</text>"##,
        h - 10.0
    );
    let t = &cell.spec.table;
    let mut links = Vec::new();
    for (k, &i) in critical.iter().enumerate() {
        let step = &plan.steps[i];
        let (ox, oy) = ((k % COLUMNS) as f64 * PANEL.0, (k / COLUMNS) as f64 * PANEL.1);
        let _ = writeln!(
            s,
            r##"<clipPath id="clip-{k}"><rect x="{ox}" y="{oy}" width="{w}" height="{h}"/></clipPath><g id="panel-{k}" clip-path="url(#clip-{k})"><rect x="{ox}" y="{oy}" width="{w}" height="{h}" fill="none" stroke="#ccc"/>"##,
            w = PANEL.0,
            h = PANEL.1
        );
        // The table top.
        let corners = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)].map(|(a, b)| {
            project(
                k,
                &Pt3::new(t.center[0] + a * t.size[0] / 2.0, t.center[1] + b * t.size[1] / 2.0, t.top_z),
            )
        });
        let pts: Vec<String> = corners.iter().map(|(u, v)| format!("{u:.1},{v:.1}")).collect();
        let _ = writeln!(s, r##"<polygon points="{}" fill="#e8e4da" stroke="#b8b0a0"/>"##, pts.join(" "));
        // The arm: every link joined to its parent.
        robot.link_poses(&qs[i], &mut links);
        for (j, l) in robot.chain.links.iter().enumerate() {
            if let Some(p) = l.parent {
                let (a, b) = (
                    project(k, &Pt3::from(links[p].translation.vector)),
                    project(k, &Pt3::from(links[j].translation.vector)),
                );
                if (a.0 - b.0).hypot(a.1 - b.1) > 0.5 {
                    let _ = writeln!(
                        s,
                        r##"<line x1="{:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="#5a6270" stroke-width="9" stroke-linecap="round"/>"##,
                        a.0, a.1, b.0, b.1
                    );
                }
            }
        }
        // The object, drawn last so nothing hides it.
        let pose = shown_object(robot, grasps, plan, &qs, i);
        let colour = hex(OBJECT_COLOUR);
        let world: Vec<(f64, f64)> = outline.iter().map(|p| project(k, &(pose * p))).collect();
        if world.len() == 2 {
            let width = (2.0 * radius * SCALE).max(6.0);
            let _ = writeln!(
                s,
                r#"<line class="object" x1="{:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="{colour}" stroke-width="{width:.1}" stroke-linecap="round"/>"#,
                world[0].0, world[0].1, world[1].0, world[1].1
            );
        } else if world.len() == 8 {
            // The six faces of the box, back to front is not needed: one colour.
            for face in [[0, 1, 3, 2], [4, 5, 7, 6], [0, 1, 5, 4], [2, 3, 7, 6], [0, 2, 6, 4], [1, 3, 7, 5]] {
                let pts: Vec<String> =
                    face.iter().map(|&c| format!("{:.1},{:.1}", world[c].0, world[c].1)).collect();
                let _ = writeln!(
                    s,
                    r#"<polygon class="object" points="{}" fill="{colour}" stroke="{colour}"/>"#,
                    pts.join(" ")
                );
            }
        } else {
            let _ = writeln!(
                s,
                r#"<circle class="object" cx="{:.1}" cy="{:.1}" r="{:.1}" fill="{colour}"/>"#,
                world[0].0,
                world[0].1,
                radius * SCALE
            );
        }
        let label = match (k, step.primitive) {
            (0, _) => "start".to_string(),
            (_, Some(p)) => format!("{p:?}").to_lowercase(),
            _ => String::new(),
        };
        let goal = if k + 1 == critical.len() { " — goal" } else { "" };
        let _ = writeln!(
            s,
            r##"<text x="{}" y="{}" font-family="sans-serif" font-size="16" fill="#111">({}) {label}{goal}</text>"##,
            ox + 10.0,
            oy + 22.0,
            k + 1
        );
        if let Some(g) = step.grasp {
            let _ = writeln!(
                s,
                r##"<text x="{}" y="{}" font-family="sans-serif" font-size="12" fill="#555">grasp {g}</text>"##,
                ox + 10.0,
                oy + 40.0
            );
        }
        let _ = writeln!(s, "</g>");
    }
    let _ = writeln!(s, "</svg>");
    s
}

/// The graph figure: object poses along x (flat placements, then bouquets by
/// pitch), grasps along y, each cell of a 480 × 300 grid coloured by the kind of
/// node most common in it; the plan's critical poses on top in the path colour.
pub fn graph_figure(graph: &Graph, plan: &Plan, title: &str) -> String {
    let (gw, gh) = (480usize, 300usize);
    let (mx, my) = (60.0, 40.0);
    let (w, h) = (gw as f64 * 1.5 + 2.0 * mx + 200.0, gh as f64 * 1.5 + 2.0 * my + 40.0);
    // Pose order: flat placements, then bouquets by pitch.
    let rank = |p: &crate::graph::ObjectPose| match p.kind {
        PoseKind::Flat { .. } => 0u32,
        PoseKind::Bouquet { pitch, .. } => 1 + pitch as u32,
    };
    let mut order: Vec<usize> = (0..graph.poses.len()).collect();
    order.sort_by_key(|&i| (rank(&graph.poses[i]), i));
    let mut column = vec![0usize; graph.poses.len()];
    for (c, &i) in order.iter().enumerate() {
        column[i] = c;
    }
    let grasps = graph
        .nodes
        .iter()
        .filter_map(|n| if let Node::Held { grasp, .. } = n { Some(*grasp) } else { None })
        .max()
        .map_or(1, |g| g as usize + 1);
    let at = |pose: usize, grasp: u32| -> (usize, usize) {
        let x = column[pose] * gw / graph.poses.len().max(1);
        let y = grasp as usize * gh / grasps;
        (x.min(gw - 1), y.min(gh - 1))
    };
    let kind = |pose: usize| match graph.poses[pose].kind {
        PoseKind::Flat { .. } => 0usize,
        PoseKind::Bouquet { pitch: 0, .. } => 2,
        PoseKind::Bouquet { .. } => 1,
    };
    let mut counts = vec![[0u32; 3]; gw * gh];
    let mut by_kind = [0usize; 3];
    for n in &graph.nodes {
        if let Node::Held { pose, grasp, .. } = *n {
            let (x, y) = at(pose as usize, grasp);
            let k = kind(pose as usize);
            counts[y * gw + x][k] += 1;
            by_kind[k] += 1;
        }
    }
    let colours = [REGRASP_COLOUR, DROOP_COLOUR, CONNECT_COLOUR];
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}">"#
    );
    let _ = writeln!(s, r##"<rect width="{w}" height="{h}" fill="#ffffff"/>"##);
    let _ = writeln!(
        s,
        r##"<text x="{mx}" y="24" font-family="sans-serif" font-size="16" fill="#111">{title}</text>"##
    );
    // Each row's cells as runs of one colour: one rectangle per run.
    for y in 0..gh {
        let kind_at = |x: usize| {
            let c = counts[y * gw + x];
            (c.iter().sum::<u32>() > 0).then(|| (0..3).max_by_key(|&k| c[k]).expect("three kinds"))
        };
        let mut x = 0;
        while x < gw {
            let Some(k) = kind_at(x) else {
                x += 1;
                continue;
            };
            let start = x;
            while x < gw && kind_at(x) == Some(k) {
                x += 1;
            }
            let _ = writeln!(
                s,
                r#"<rect x="{:.1}" y="{:.1}" width="{:.1}" height="1.5" fill="{}"/>"#,
                mx + start as f64 * 1.5,
                my + y as f64 * 1.5,
                (x - start) as f64 * 1.5,
                colours[k]
            );
        }
    }
    // The path: its critical poses, connected, in the path colour; start and goal
    // (not graph nodes) at the margins.
    let crit = plan.critical();
    let points: Vec<(f64, f64)> = crit
        .iter()
        .enumerate()
        .map(|(i, st)| match st.node.map(|n| graph.nodes[n as usize]) {
            Some(Node::Held { pose, grasp, .. }) => {
                let (x, y) = at(pose as usize, grasp);
                (mx + x as f64 * 1.5, my + y as f64 * 1.5)
            }
            _ => {
                let y = st.grasp.map_or(0.0, |g| g as f64 * gh as f64 / grasps as f64);
                let x = if i == 0 {
                    -20.0
                } else if i + 1 == crit.len() {
                    gw as f64 * 1.5 + 20.0
                } else {
                    gw as f64 * 0.75
                };
                (mx + x, my + y * 1.5)
            }
        })
        .collect();
    let path: Vec<String> = points.iter().map(|(x, y)| format!("{x:.1},{y:.1}")).collect();
    let _ = writeln!(
        s,
        r#"<polyline points="{}" fill="none" stroke="{PATH_COLOUR}" stroke-width="2.5"/>"#,
        path.join(" ")
    );
    for (i, (x, y)) in points.iter().enumerate() {
        let _ = writeln!(
            s,
            r##"<circle class="path-node" cx="{x:.1}" cy="{y:.1}" r="6" fill="{PATH_COLOUR}" stroke="#222"/>"##
        );
        let _ = writeln!(
            s,
            r##"<text x="{:.1}" y="{:.1}" font-family="sans-serif" font-size="11" fill="#111">({})</text>"##,
            x + 7.0,
            y - 7.0,
            i + 1
        );
    }
    // Legend and counts.
    let lx = mx + gw as f64 * 1.5 + 50.0;
    let hubs = graph.nodes.iter().filter(|n| !matches!(n, Node::Held { .. })).count();
    let entries = [
        (REGRASP_COLOUR, format!("regrasp nodes: {}", by_kind[0])),
        (DROOP_COLOUR, format!("drooping nodes: {}", by_kind[1])),
        (CONNECT_COLOUR, format!("connecting nodes: {}", by_kind[2])),
        (PATH_COLOUR, format!("planned path: {} critical poses", crit.len())),
    ];
    for (i, (c, t)) in entries.iter().enumerate() {
        let y = my + 20.0 * i as f64;
        let _ = writeln!(
            s,
            r##"<rect x="{lx}" y="{}" width="12" height="12" fill="{c}" stroke="#222"/>"##,
            y - 10.0
        );
        let _ = writeln!(
            s,
            r##"<text x="{}" y="{y}" font-family="sans-serif" font-size="12" fill="#111">{t}</text>"##,
            lx + 18.0
        );
    }
    let _ = writeln!(
        s,
        r##"<text x="{lx}" y="{}" font-family="sans-serif" font-size="12" fill="#111">{} hubs, {} edges</text>"##,
        my + 90.0,
        hubs,
        graph.edges.len()
    );
    let _ = writeln!(
        s,
        r##"<text x="{mx}" y="{}" font-family="sans-serif" font-size="12" fill="#555">object poses (flat placements, then bouquets by pitch) →</text>"##,
        my + gh as f64 * 1.5 + 20.0
    );
    let _ = writeln!(
        s,
        r##"<text x="12" y="{my}" font-family="sans-serif" font-size="12" fill="#555" transform="rotate(90 12 {my})">grasps →</text>"##
    );
    let _ = writeln!(s, "</svg>");
    s
}

pub use repose_raster::RasterError;

/// The SVG rasterised to PNG bytes, its text in the bundled DejaVu Sans
/// (`repose_raster`): the labels show on a machine without fonts.
pub fn to_png(svg: &str) -> Result<Vec<u8>, RasterError> {
    repose_raster::to_png(svg)
}
