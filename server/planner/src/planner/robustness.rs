//! How surely a plan holds over the uncertainty box at the task level, and why no
//! plan holds over it when only nominal ones exist: the mechanics of the weakest
//! step, quoted.

use crate::graph::build::{World, droop_samples};
use crate::graph::{Graph, Mode, Node, Plan, Primitive, Query, QueryOptions};
use crate::math::{Iso, Pt3, iso_from_wire};
use crate::mechanics::{Criterion, Margin, MechanicsFailure};

/// The criterion an edge of `primitive` is mostly bound by (the graph keeps each
/// edge's margin, not its criterion).
fn criterion_of(primitive: Primitive) -> Criterion {
    match primitive {
        Primitive::Droop => Criterion::Droops,
        Primitive::Lift | Primitive::Place => Criterion::LiftedHold,
        _ => Criterion::FirmSlide,
    }
}

/// The plan's step (index) whose graph edge has the least margin, and that margin.
fn weakest_step(graph: &Graph, plan: &Plan) -> Option<(usize, Margin)> {
    plan.steps
        .windows(2)
        .enumerate()
        .filter_map(|(k, w)| {
            let (from, to) = (w[0].node?, w[1].node?);
            let e = graph.out_edges(from).iter().filter(|e| e.to == to).max_by_key(|e| e.margin_milli())?;
            Some((k + 1, Margin { value: e.margin(), criterion: criterion_of(e.primitive()) }))
        })
        .min_by(|a, b| a.1.value.total_cmp(&b.1.value))
}

/// The least margin over the box of the graph edges `plan` takes ([`Margin::FREE`]
/// when it takes none with mechanics).
pub(super) fn task_margin(graph: &Graph, plan: &Plan) -> Margin {
    weakest_step(graph, plan).map_or(Margin::FREE, |(_, m)| m.min(Margin::FREE))
}

/// Why a robust search found nothing, when a nominal one finds a plan: its weakest
/// step and what the mechanics say of it over the box. Empty when no nominal plan
/// exists either.
pub(super) fn why_not_robust(
    graph: &Graph,
    world: &World,
    (start, goal): (&Iso, &Iso),
    options: QueryOptions,
    mode: Mode,
) -> String {
    let q = Query::with_options(graph, world, start, goal, options).nominal();
    let Ok(plan) = q.search(mode, &Default::default()) else { return String::new() };
    let Some((k, margin)) = weakest_step(graph, &plan) else { return String::new() };
    let step = &plan.steps[k];
    let primitive = step.primitive.map_or("step".into(), |p| format!("{p:?}").to_lowercase());
    let why = step_failure(graph, world, &plan, k).map_or_else(String::new, |f| format!(": {f}"));
    format!(
        "; no plan holds over the uncertainty box: the best nominal plan's weakest step, {k} ({primitive}), \
         keeps {:.2} of its capacity at the worst corner{why}",
        margin.value
    )
}

/// What the mechanics over the box say of step `k` of `plan`.
fn step_failure(graph: &Graph, world: &World, plan: &Plan, k: usize) -> Option<MechanicsFailure> {
    let (a, b) = (&plan.steps[k - 1], &plan.steps[k]);
    let m = world.mechanics;
    let section = world.cell.object(&world.object.name)?;
    let com = Pt3::from(section.com);
    let grasp = |id: Option<u32>| id.map(|g| &world.grasps[g as usize]);
    match b.primitive? {
        Primitive::Droop => {
            let pose = |n: Option<u32>| match graph.nodes[n? as usize] {
                Node::Held { pose, .. } => Some(&graph.poses[pose as usize]),
                _ => None,
            };
            let (pa, pb) = (pose(a.node)?, pose(b.node)?);
            let (samples, up) =
                droop_samples((pa, pb), (grasp(a.grasp)?, grasp(b.grasp)?), &com, &m, world.pad_contact())?;
            m.droop_force(&samples, up).err()
        }
        Primitive::Slide => {
            let g = grasp(a.grasp)?;
            [a, b].into_iter().find_map(|s| {
                let o = iso_from_wire(&s.object);
                world.slide_mechanics(&m, &o, g, crate::motion::rests_stably(world, &o)).err()
            })
        }
        Primitive::Lift | Primitive::Place => {
            let g = grasp(a.grasp.or(b.grasp))?;
            m.hold_margin((com - g.grasp_point()).norm(), &world.torsion(g)).err()
        }
        _ => None,
    }
}
