//! Pictures of a plan: the storyboard and the graph figure parse as SVG; the
//! rasterised storyboard has the object's colour where the plan puts the object
//! (start and goal panels); the graph figure has one path-coloured node per
//! critical pose. Every label of both pictures is drawn in the PNG: its box
//! differs from the same picture rasterised without that one `<text>` (the
//! bundled font; no system fonts are loaded).

use std::collections::HashSet;

use repose_planner::export::pictures::{self, OBJECT_COLOUR};
use repose_planner::motion;
use repose_planner::scenario::Scenario;

#[test]
fn storyboard_and_graph_figure() {
    for name in ["stick-one-transition", "stick-slide-regrasp-droop"] {
        let scenario = Scenario::load(name).unwrap();
        let b = repose_tests::built(&scenario.object);
        let s = b.graph.settings;
        let world = b.world();
        let (start, goal) = scenario.poses(&b.cell, &s).unwrap();
        let plan = scenario
            .query(&b.graph, &world, &start, &goal)
            .search(scenario.mode.into(), &HashSet::new())
            .unwrap();
        let ready = motion::ready(&world);
        let svg =
            pictures::storyboard(&b.robot, &b.cell, &b.db.grasps, &scenario.object, &plan, &ready, name);
        let png = pictures::to_png(&svg).unwrap();
        let pixmap = resvg::tiny_skia::Pixmap::decode_png(&png).unwrap();
        let centres = pictures::object_centres(&b.robot, &b.db.grasps, &plan, &ready);
        assert_eq!(centres.len(), plan.critical().len());
        for k in [0, centres.len() - 1] {
            let (u, v) = centres[k];
            let px = pixmap.pixel(u.round() as u32, v.round() as u32).unwrap();
            assert_eq!(
                [px.red(), px.green(), px.blue()],
                OBJECT_COLOUR,
                "{name}: panel {k} at ({u:.0}, {v:.0})"
            );
        }
        // A panel's corner is background, not object: the check can fail.
        let px = pixmap.pixel(3, 3).unwrap();
        assert_ne!([px.red(), px.green(), px.blue()], OBJECT_COLOUR);

        let figure = pictures::graph_figure(&b.graph, &plan, name);
        pictures::to_png(&figure).unwrap();
        let labels = labels_drawn(&svg) + labels_drawn(&figure);
        assert!(labels >= 10, "{name}: {labels} labels");
        assert_eq!(figure.matches(r#"class="path-node""#).count(), plan.critical().len(), "{name}");
        assert!(figure.contains(&format!("{} edges", b.graph.edges.len())));
    }
}

/// Checks that every unrotated `<text x y font-size>` of `svg` leaves ink in its
/// box of the PNG (pixels that differ from the picture without it); the count.
fn labels_drawn(svg: &str) -> usize {
    let pixmap = |svg: &str| resvg::tiny_skia::Pixmap::decode_png(&pictures::to_png(svg).unwrap()).unwrap();
    let full = pixmap(svg);
    let attr = |tag: &str, name: &str| -> Option<f64> {
        let at = tag.find(&format!(" {name}=\""))? + name.len() + 3;
        tag[at..].split('"').next()?.parse().ok()
    };
    let mut checked = 0;
    let mut from = 0;
    while let Some(start) = svg[from..].find("<text ").map(|i| i + from) {
        let end = svg[start..].find("</text>").unwrap() + start + "</text>".len();
        from = end;
        let tag = &svg[start..svg[start..].find('>').unwrap() + start];
        let text = &svg[start + tag.len() + 1..end - "</text>".len()];
        if tag.contains("transform") || text.trim().is_empty() {
            continue;
        }
        let (x, y, size) =
            (attr(tag, "x").unwrap(), attr(tag, "y").unwrap(), attr(tag, "font-size").unwrap());
        let anchored_middle = tag.contains("text-anchor=\"middle\"");
        let width = 0.7 * size * text.chars().count() as f64;
        let x0 = if anchored_middle { x - width / 2.0 } else { x };
        let without = pixmap(&format!("{}{}", &svg[..start], &svg[end..]));
        let mut ink = 0;
        for v in (y - size).max(0.0) as u32..((y + 0.3 * size) as u32).min(full.height()) {
            for u in x0.max(0.0) as u32..((x0 + width) as u32).min(full.width()) {
                if full.pixel(u, v) != without.pixel(u, v) {
                    ink += 1;
                }
            }
        }
        assert!(ink >= 10, "label `{text}` at ({x}, {y}) left {ink} pixels of ink");
        checked += 1;
    }
    checked
}
