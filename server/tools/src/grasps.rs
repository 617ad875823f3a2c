//! `repose grasps`: build a grasp database for an object of a cell, and inspect one.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result};
use repose_planner::grasp::AnnotationSettings;
use repose_planner::grasp::db::GraspDb;
use repose_planner::{Cell, CollisionModel, CollisionSettings, RobotModel};

/// The cell: a built-in one by name (`ur5-2f85`) where no such file exists, else
/// the cell file; the built-in UR3's when none is given.
pub fn load_cell(cell: Option<&Path>) -> Result<Cell> {
    let Some(path) = cell else { return Ok(Cell::builtin()) };
    if !path.exists()
        && let Some(builtin) = path.to_str().and_then(Cell::builtin_named)
    {
        return Ok(builtin);
    }
    Ok(Cell::load(path)?)
}

/// The database path for `object` of `cell` under `out`.
pub fn db_path(out: &Path, cell: &Cell, object: &str) -> PathBuf {
    out.join("grasps").join(format!("{}.{object}.grasps", cell.spec.name))
}

/// Builds and writes the database; returns it with the annotation time.
pub fn build(
    cell: &Cell,
    object: &str,
    settings: &AnnotationSettings,
    out: &Path,
) -> Result<(GraspDb, f64, PathBuf)> {
    let robot = RobotModel::from_cell(cell).context("building the robot model")?;
    let collision = CollisionModel::new(cell, &robot, CollisionSettings::default())?;
    let start = Instant::now();
    let db = GraspDb::build(cell, &robot, &collision, object, settings)?;
    let seconds = start.elapsed().as_secs_f64();
    let path = db_path(out, cell, object);
    db.save(&path)?;
    Ok((db, seconds, path))
}

pub fn print_summary(db: &GraspDb) {
    let s = db.summary();
    println!(
        "{} on {}: {} grasps in {} contact families (digest {})",
        db.gripper,
        db.object,
        s.grasps,
        s.families,
        &db.digest[..16]
    );
    let bins: Vec<String> = s.width_mm_histogram.iter().map(|(mm, n)| format!("{mm}mm:{n}")).collect();
    println!("  width histogram (1 mm bins): {}", bins.join(" "));
    let step = db.settings.rotation_step_deg;
    let rot: Vec<String> =
        s.per_rotation.iter().enumerate().map(|(k, n)| format!("{:.0}°:{n}", k as f64 * step)).collect();
    println!("  per rotation about the jaw axis: {}", rot.join(" "));
}

pub fn run_build(cell: Option<&Path>, object: &str, settings: &AnnotationSettings, out: &Path) -> Result<()> {
    let cell = load_cell(cell)?;
    let (db, seconds, path) = build(&cell, object, settings, out)?;
    print_summary(&db);
    println!("  annotated in {:.1} ms; wrote {}", seconds * 1e3, path.display());
    Ok(())
}

pub fn run_inspect(path: &Path) -> Result<()> {
    let db = GraspDb::load(path, None)?;
    print_summary(&db);
    Ok(())
}
