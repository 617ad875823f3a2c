//! Cell files: the default loads and carries the numbers the paper and the data
//! sheets give; bad files fail with the file and the field named.

use std::path::{Path, PathBuf};

use repose_planner::Cell;
use repose_planner::cell::CellError;
use repose_tests::{default_cell, default_cell_path, workspace};

#[test]
fn default_cell_matches_the_paper_and_data_sheets() {
    let cell = default_cell();
    let s = &cell.spec;
    assert_eq!(s.gripper.stroke, [0.0, 0.085]);
    assert_eq!(s.gripper.pad_size, [0.022, 0.0375]);
    assert_eq!(s.gripper.grip_force, [20.0, 235.0]);
    assert!((s.gripper.tcp.p[2] - 0.1541).abs() < 1e-12);
    let stick = cell.object("stick").unwrap();
    assert_eq!(stick.mass, 0.28);
    assert!(
        matches!(stick.shape, repose_planner::cell::ShapeSpec::Cylinder { radius, length } if radius == 0.016 && length == 0.656)
    );
    let board = cell.object("duckboard").unwrap();
    assert_eq!(board.mass, 0.92);
    assert!(
        matches!(board.shape, repose_planner::cell::ShapeSpec::Box { size } if size == [0.75, 0.33, 0.035])
    );
    // The embedded copy is the same file.
    assert_eq!(Cell::builtin().spec, cell.spec);
}

/// Writes `text` as a cell file next to the default one (so its relative URDF path
/// resolves), loads it, and removes it.
fn load_variant(name: &str, text: &str) -> Result<Cell, CellError> {
    let path: PathBuf =
        workspace().join("assets/cells").join(format!(".test-{name}-{}.toml", std::process::id()));
    std::fs::write(&path, text).unwrap();
    let r = Cell::load(&path);
    std::fs::remove_file(&path).unwrap();
    r
}

fn edit(from: &str, to: &str) -> String {
    let text = std::fs::read_to_string(default_cell_path()).unwrap();
    assert!(text.contains(from), "the default cell has `{from}`");
    text.replacen(from, to, 1)
}

fn expect_error(name: &str, text: &str, field: &str, words: &str) {
    let err = load_variant(name, text).expect_err("the bad cell is rejected");
    let msg = err.to_string();
    assert!(msg.contains(&format!(".test-{name}-")), "names the file: {msg}");
    assert!(msg.contains(field), "names `{field}`: {msg}");
    assert!(msg.contains(words), "says `{words}`: {msg}");
}

#[test]
fn missing_field_is_named() {
    expect_error(
        "missing",
        &edit("friction = 0.4\n\n[gripper]", "\n[gripper]"),
        "table",
        "missing field `friction`",
    );
}

#[test]
fn negative_mass_is_named() {
    expect_error("negmass", &edit("mass = 0.28", "mass = -0.28"), "objects[0].mass", "must be > 0");
}

#[test]
fn nan_is_named() {
    expect_error("nan", &edit("top_z = 0.0", "top_z = nan"), "table.top_z", "finite");
}

#[test]
fn unknown_mesh_path_is_named() {
    let text = edit(
        r#"shape = { kind = "box", size = [0.75, 0.33, 0.035] }"#,
        r#"shape = { kind = "mesh", path = "no/such/board.stl" }"#,
    );
    expect_error("mesh", &text, "objects[1].shape.path", "board.stl");
}

#[test]
fn non_unit_quaternion_and_bad_ranges_are_named() {
    expect_error(
        "quat",
        &edit("q = [1.0, 0.0, 0.0, 0.0] }", "q = [1.0, 0.5, 0.0, 0.0] }"),
        "robot.base.q",
        "unit quaternion",
    );
    expect_error(
        "force",
        &edit("grip_force = [20.0, 235.0]", "grip_force = [235.0, 20.0]"),
        "gripper.grip_force",
        "exceeds",
    );
    expect_error(
        "typo",
        &edit("pad_friction = 0.9", "pad_fricton = 0.9"),
        "gripper",
        "unknown field `pad_fricton`",
    );
}

#[test]
fn mesh_objects_load_from_stl_and_obj() {
    // The official 2F-85 meshes stand in for object meshes (STL in m, OBJ in mm).
    let shared = repose_tests::shared_assets();
    let stl = shared.join("robotiq_2f85/meshes/collision/robotiq_arg2f_base_link.stl");
    let obj = shared.join("robotiq_2f85/meshes/collision/robotiq_arg2f_85_inner_finger.obj");
    for (p, scale) in [(stl, 1.0), (obj, 0.001)] {
        let text = edit(
            r#"shape = { kind = "box", size = [0.75, 0.33, 0.035] }"#,
            &format!(r#"shape = {{ kind = "mesh", path = "{}", scale = {scale} }}"#, p.display()),
        );
        let cell = load_variant("meshobj", &text).expect("mesh object loads");
        let geom = repose_planner::ObjectGeometry::from_section(cell.object("duckboard").unwrap()).unwrap();
        let (_, r) = geom.geometry.bounding_sphere();
        assert!(r > 0.01 && r < 0.2, "{}: bounding radius {r} m", Path::new(&p).display());
    }
}

#[test]
fn the_uncertainty_box_is_checked_and_the_old_safety_factor_explained() {
    // A file from before the box gets what replaced its fields, not "unknown field";
    // a range that leaves out the nominal figure is refused.
    let cases = [
        ("safety", "min_margin = 0.05", "min_margin = 0.05\nsafety = 2.0", "mechanics.safety", "uncertainty"),
        (
            "gamma",
            "pad_compliance = 0.0005",
            "pad_compliance = 0.0005\npad_torsional_friction = 0.003",
            "gripper.pad_torsional_friction",
            "computed from their contact",
        ),
        (
            "box",
            "grip_force = [0.75, 1.25]",
            "grip_force = [1.1, 1.25]",
            "mechanics.uncertainty.grip_force",
            "must hold 1",
        ),
    ];
    for (name, from, to, field, words) in cases {
        expect_error(name, &edit(from, to), field, words);
    }
    // The loaded box is the file's.
    let cell = load_variant("ok", &edit("mass = [0.9, 1.1]", "mass = [0.8, 1.2]")).unwrap();
    assert_eq!(cell.spec.mechanics.uncertainty.mass, [0.8, 1.2]);
    assert_eq!(cell.spec.mechanics.uncertainty.pad_friction, [0.7, 1.3]);
}
