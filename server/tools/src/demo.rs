//! `repose demo`: the foundation at work on a real question: can the arm take the
//! object lying on the table from above, at which points along it, with which IK
//! branches, and is each configuration collision-free?

use std::path::Path;

use anyhow::{Context, Result, bail};
use nalgebra::{Matrix3, Rotation3, Translation3, UnitQuaternion};
use repose_planner::math::{Iso, Vec3, iso_to_wire};
use repose_planner::{Cell, Held, ObjectGeometry, Scratch};
use serde::Serialize;

#[derive(Serialize)]
struct Branch {
    joints: [f64; 6],
    tcp_error_m: f64,
    collision_free: bool,
    overlaps: Vec<String>,
    object_table_gap_m: Option<f64>,
}

#[derive(Serialize)]
struct GraspReport {
    offset_along_object_m: f64,
    tcp: repose_proto::Pose,
    branches: Vec<Branch>,
}

#[derive(Serialize)]
struct Report {
    cell: String,
    object: String,
    object_pose: repose_proto::Pose,
    grasps: Vec<GraspReport>,
}

/// The lowest resting pose of an object's box/cylinder on the table: long axis
/// along world y, centred at `(x, y)`.
fn resting_pose(cell: &Cell, object: &repose_planner::cell::ObjectSection, x: f64, y: f64) -> Iso {
    use repose_planner::cell::ShapeSpec;
    let half_height = match &object.shape {
        ShapeSpec::Cylinder { radius, .. } => *radius,
        ShapeSpec::Box { size } => size[2] / 2.0,
        ShapeSpec::Sphere { radius } => *radius,
        ShapeSpec::Mesh { .. } => 0.0,
    };
    let rot = UnitQuaternion::from_axis_angle(&Vec3::z_axis(), std::f64::consts::FRAC_PI_2);
    Iso::from_parts(Translation3::new(x, y, cell.spec.table.top_z + half_height), rot)
}

pub fn run(cell_path: Option<&Path>, object_name: &str, out: &Path) -> Result<()> {
    let cell = crate::grasps::load_cell(cell_path)?;
    let planner = repose_planner::Planner::new(cell.clone()).context("building the cell's models")?;
    let (robot, collision) = (&planner.robot, &planner.collision);
    let Some(section) = cell.object(object_name) else {
        bail!(
            "{}: no object named `{object_name}` (have: {})",
            cell.label.display(),
            cell.spec.objects.iter().map(|o| o.name.as_str()).collect::<Vec<_>>().join(", ")
        );
    };
    let object = ObjectGeometry::from_section(section)?;
    let object_pose = resting_pose(&cell, section, 0.30, 0.0);
    let half_length = match &section.shape {
        repose_planner::cell::ShapeSpec::Cylinder { length, .. } => length / 2.0,
        repose_planner::cell::ShapeSpec::Box { size } => size[0] / 2.0,
        _ => 0.0,
    };
    // Top-down grasps: approach −z (world), jaws across the long axis.
    let long_axis = object_pose.rotation * Vec3::x();
    let jaw = long_axis.cross(&Vec3::z()).normalize();
    let approach = -Vec3::z();
    let tcp_rot =
        UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[
            jaw.cross(&approach),
            jaw,
            approach,
        ])));
    let width = cell.spec.gripper.stroke[1].min(0.04);
    // Raise the TCP until the fingertips clear the table by 2 mm; the pads still
    // straddle the object's widest section as long as the lift stays within half
    // the pad length.
    let g = &cell.spec.gripper;
    let axis_height = object_pose.translation.vector.z;
    let tcp_height = axis_height.max(cell.spec.table.top_z + g.finger.z_max + 0.002);
    if tcp_height - axis_height > g.pad_size[1] / 2.0 {
        bail!("the object is too thin for a top grasp that keeps the fingertips off the table");
    }
    let mut scratch = Scratch::default();
    let mut grasps = Vec::new();
    let steps = 9;
    for k in 0..steps {
        let s = -0.9 * half_length + 1.8 * half_length * k as f64 / (steps - 1) as f64;
        let mut center = object_pose * nalgebra::Point3::new(s, 0.0, 0.0);
        center.z = tcp_height;
        let tcp = Iso::from_parts(Translation3::from(center.coords), tcp_rot);
        let held = Held { object: &object, tcp_from_object: tcp.inverse() * object_pose };
        let sols = robot.ik(&tcp);
        let branches = sols
            .as_slice()
            .iter()
            .map(|q| {
                let fk = robot.tcp(q);
                let report = collision.check(robot, q, width, Some(&held), &mut scratch);
                Branch {
                    joints: *q,
                    tcp_error_m: (fk.translation.vector - tcp.translation.vector).norm(),
                    collision_free: report.is_free(),
                    overlaps: report
                        .overlaps
                        .iter()
                        .map(|o| {
                            format!(
                                "{} x {} ({:.1} mm)",
                                collision.part_name(o.a, Some(object_name)),
                                collision.part_name(o.b, Some(object_name)),
                                o.depth * 1e3
                            )
                        })
                        .collect(),
                    object_table_gap_m: report.object_table.map(|c| c.gap),
                }
            })
            .collect();
        grasps.push(GraspReport { offset_along_object_m: s, tcp: iso_to_wire(&tcp), branches });
    }

    println!(
        "cell {} ({}), object {object_name} at {:?}",
        cell.spec.name,
        cell.label.display(),
        object_pose.translation.vector.as_slice()
    );
    println!("{:>10} {:>9} {:>6}  first overlap of a blocked branch", "offset(m)", "branches", "free");
    for g in &grasps {
        let free = g.branches.iter().filter(|b| b.collision_free).count();
        let why = g.branches.iter().find_map(|b| b.overlaps.first()).map(String::as_str).unwrap_or("");
        println!("{:>10.3} {:>9} {:>6}  {why}", g.offset_along_object_m, g.branches.len(), free);
    }
    let report = Report {
        cell: cell.spec.name.clone(),
        object: object_name.to_owned(),
        object_pose: iso_to_wire(&object_pose),
        grasps,
    };
    let path = out.join("demo.json");
    repose_planner::codec::write_atomic(&path, serde_json::to_string_pretty(&report)?.as_bytes())?;
    println!("wrote {}", path.display());

    // Grasp databases and stable placements of every object of the cell.
    let settings = repose_planner::grasp::AnnotationSettings::default();
    let placement_settings = repose_planner::placement::PlacementSettings::default();
    for o in &cell.spec.objects {
        let (db, seconds, path) = crate::grasps::build(&cell, &o.name, &settings, out)?;
        crate::grasps::print_summary(&db);
        println!("  annotated in {:.1} ms; wrote {}", seconds * 1e3, path.display());
        let placements = repose_planner::placement::stable_placements(o, &placement_settings)?;
        let path = out.join("placements").join(format!("{}.{}.json", cell.spec.name, o.name));
        repose_planner::codec::write_atomic(&path, serde_json::to_string_pretty(&placements)?.as_bytes())?;
        println!("{}: {} stable placements; wrote {}", o.name, placements.len(), path.display());
    }

    // The task and motion levels: the stick's regrasp + drooping graph and the
    // paper's three stick scenarios, each written as a replay and a URScript.
    if cell_path.is_none() {
        let prepared = crate::graph::prepare(&planner, "stick")?;
        let path = out.join("graphs").join(format!("{}.stick.graph", cell.spec.name));
        prepared.graph.save(&path)?;
        planner.install(prepared);
        for name in ["stick-one-transition", "stick-two-transitions", "stick-slide-regrasp-droop"] {
            let scenario = repose_planner::scenario::Scenario::load(name)?;
            println!("{}: {}", scenario.name, scenario.why);
            let dir = out.join("plans");
            let (replay, script) =
                (dir.join(format!("{name}.replay.json")), dir.join(format!("{name}.script")));
            let outputs =
                crate::plan::Outputs { replay: &replay, script: &script, pictures: Some(&dir), html: None };
            crate::plan::solve_and_write(&planner, &scenario, scenario.mode.into(), &outputs)?;
        }
    }
    Ok(())
}
