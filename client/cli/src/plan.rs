//! `repose plan`: solve a named scenario with the task-level planner and print the
//! sequence of critical poses.

use std::collections::HashSet;
use std::time::Instant;

use anyhow::{Context, Result};
use repose_planner::graph::build::World;
use repose_planner::graph::{GraphSettings, Mode, Plan};
use repose_planner::scenario::Scenario;
use repose_planner::{Cell, CollisionModel, CollisionSettings, RobotModel};

pub fn describe(plan: &Plan) -> String {
    let mut lines = vec![format!(
        "{:?}: cost {:.1}, {} steps, {} regrasps; primitives {:?}",
        plan.mode,
        plan.cost,
        plan.steps.len(),
        plan.regrasps(),
        plan.primitives()
    )];
    for (i, s) in plan.critical().iter().enumerate() {
        lines.push(format!(
            "  ({}) {:<8} grasp {:<6} object p [{:.3} {:.3} {:.3}] q [{:.3} {:.3} {:.3} {:.3}]",
            i + 1,
            s.primitive.map(|p| format!("{p:?}")).unwrap_or_else(|| "start".into()),
            s.grasp.map(|g| g.to_string()).unwrap_or_else(|| "-".into()),
            s.object.p[0],
            s.object.p[1],
            s.object.p[2],
            s.object.q[0],
            s.object.q[1],
            s.object.q[2],
            s.object.q[3]
        ));
    }
    lines.join("\n")
}

pub fn run(name: &str, mode: Option<&str>) -> Result<()> {
    let scenario = Scenario::load(name)?;
    let cell = scenario.cell(&Cell::builtin());
    let section = cell
        .object(&scenario.object)
        .ok_or_else(|| anyhow::anyhow!("no object `{}` in the cell", scenario.object))?;
    let settings = GraphSettings::for_object(section);
    let mode = match mode {
        None => scenario.mode.into(),
        Some("regrasp-only") => Mode::RegraspOnly,
        Some("droop-only") => Mode::DroopOnly,
        Some("combined") => Mode::Combined,
        Some(other) => anyhow::bail!("unknown mode `{other}` (regrasp-only, droop-only, combined)"),
    };
    let (db, graph, seconds) = crate::graph::build_graph(&cell, &scenario.object, &settings)?;
    crate::graph::print_stats(&graph, db.grasps.len(), seconds);
    let robot = RobotModel::from_cell(&cell)?;
    let collision = CollisionModel::new(&cell, &robot, CollisionSettings::default())?;
    let world = World::new(&cell, &robot, &collision, &scenario.object, &db.grasps, settings.home)?;
    let (start, goal) = scenario.poses(&cell, &settings)?;
    let t = Instant::now();
    let plan = scenario
        .query(&graph, &world, &start, &goal)
        .search(mode, &HashSet::new())
        .with_context(|| format!("scenario {}", scenario.name))?;
    println!("{}: {}", scenario.name, scenario.why);
    println!("{}", describe(&plan));
    println!("  searched in {:.1} ms", t.elapsed().as_secs_f64() * 1e3);
    Ok(())
}
