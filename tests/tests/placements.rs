//! Stable placements: a box has all six (three opposite pairs), the duck-board its
//! faces and long edges but not its ends, the stick a rolling family but not its
//! ends; every placement rests on the table with its COM over the support.

use repose_planner::cell::{ObjectSection, ShapeSpec};
use repose_planner::math::{Pt3, Vec3, iso_from_wire};
use repose_planner::placement::{Placement, PlacementSettings, Support, stable_placements};
use repose_tests::default_cell;

fn object(shape: ShapeSpec, com: [f64; 3]) -> ObjectSection {
    ObjectSection {
        name: "test".into(),
        shape,
        mass: 1.0,
        com,
        friction: 0.4,
        table_friction: None,
        graph_reach: None,
        graph_branches: None,
    }
}

/// The placed object's lowest points are on z = 0 and its COM is at `com_height`
/// straight above the origin.
fn assert_rests(p: &Placement, o: &ObjectSection, corners: &[Pt3]) {
    let pose = iso_from_wire(&p.pose);
    let com = pose * Pt3::from(o.com);
    assert!(com.x.abs() < 1e-9 && com.y.abs() < 1e-9, "COM not above the origin: {com:?}");
    assert!((com.z - p.com_height).abs() < 1e-9);
    let low = corners.iter().map(|c| (pose * c).z).fold(f64::INFINITY, f64::min);
    assert!(low.abs() < 1e-9, "lowest point at z = {low}");
    // The support normal points down.
    assert!((pose.rotation * Vec3::from(p.normal) + Vec3::z()).norm() < 1e-9);
}

fn box_corners(size: [f64; 3]) -> Vec<Pt3> {
    let h = Vec3::from(size) / 2.0;
    (0..8)
        .map(|k| {
            Pt3::new(
                h.x * if k & 1 != 0 { 1.0 } else { -1.0 },
                h.y * if k & 2 != 0 { 1.0 } else { -1.0 },
                h.z * if k & 4 != 0 { 1.0 } else { -1.0 },
            )
        })
        .collect()
}

#[test]
fn a_box_has_six_placements_in_three_opposite_pairs() {
    let size = [0.2, 0.12, 0.08];
    let o = object(ShapeSpec::Box { size }, [0.0; 3]);
    let ps = stable_placements(&o, &PlacementSettings::default()).unwrap();
    assert_eq!(ps.len(), 6);
    for p in &ps {
        assert_rests(p, &o, &box_corners(size));
        let n = Vec3::from(p.normal);
        assert!(ps.iter().any(|q| (Vec3::from(q.normal) + n).norm() < 1e-9), "no opposite of {n:?}");
        // Margin: half the smaller in-plane side.
        let axis = (0..3).max_by(|&a, &b| n[a].abs().total_cmp(&n[b].abs())).unwrap();
        let others: Vec<f64> = (0..3).filter(|&k| k != axis).map(|k| size[k] / 2.0).collect();
        assert!((p.margin - others[0].min(others[1])).abs() < 1e-6, "margin {} on {n:?}", p.margin);
        assert!((p.com_height - size[axis] / 2.0).abs() < 1e-6);
    }
}

#[test]
fn an_off_centre_com_loses_the_faces_it_overhangs() {
    // COM 45 mm along x in a 100 mm cube: the faces normal to y and z keep a 5 mm
    // margin, the ±x faces keep 50 mm; with a 10 mm minimum margin only ±x remain.
    let o = object(ShapeSpec::Box { size: [0.1, 0.1, 0.1] }, [0.045, 0.0, 0.0]);
    let s = PlacementSettings { min_margin: 0.01, ..Default::default() };
    let ps = stable_placements(&o, &s).unwrap();
    assert_eq!(ps.len(), 2, "{ps:?}");
    assert!(ps.iter().all(|p| p.normal[0].abs() > 0.99));
}

#[test]
fn the_duckboard_rests_on_faces_and_long_edges_not_ends() {
    let cell = default_cell();
    let o = cell.object("duckboard").unwrap();
    let ps = stable_placements(o, &PlacementSettings::default()).unwrap();
    let normals: Vec<Vec3> = ps.iter().map(|p| Vec3::from(p.normal)).collect();
    assert_eq!(ps.len(), 4, "{normals:?}");
    for (n, p) in normals.iter().zip(&ps) {
        assert!(n.x.abs() < 1e-9, "an end (normal {n:?}) tips at {:.1}°", p.tip_angle.to_degrees());
        assert_rests(p, o, &box_corners([0.75, 0.33, 0.035]));
    }
    assert_eq!(normals.iter().filter(|n| n.z.abs() > 0.99).count(), 2, "both large faces");
    assert_eq!(normals.iter().filter(|n| n.y.abs() > 0.99).count(), 2, "both long edges");
}

#[test]
fn the_stick_rolls_but_does_not_stand() {
    let cell = default_cell();
    let o = cell.object("stick").unwrap();
    let s = PlacementSettings::default();
    let ps = stable_placements(o, &s).unwrap();
    assert_eq!(ps.len(), (360.0 / s.roll_step_deg) as usize);
    for p in &ps {
        assert!(matches!(p.support, Support::Roll(_)), "standing on an end: {p:?}");
        assert!((p.com_height - 0.016).abs() < 1e-9);
        let pose = iso_from_wire(&p.pose);
        // Axis horizontal, lowest side point on the table.
        assert!((pose.rotation * Vec3::x()).z.abs() < 1e-9);
        let Support::Roll(a) = p.support else { unreachable!() };
        let side = Pt3::new(0.3, 0.016 * a.cos(), 0.016 * a.sin());
        assert!((pose * side).z.abs() < 1e-9);
    }
}

#[test]
fn a_mesh_gets_every_facet_of_its_hull() {
    // An STL cube written here (two triangles per face): its six faces, merged.
    let dir = std::env::temp_dir().join(format!("repose-placements-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("cube.stl");
    let c = box_corners([0.1, 0.1, 0.1]);
    let quads = [[0, 2, 6, 4], [1, 5, 7, 3], [0, 4, 5, 1], [2, 3, 7, 6], [0, 1, 3, 2], [4, 6, 7, 5]];
    let mut tris = Vec::new();
    for q in quads {
        for t in [[q[0], q[1], q[2]], [q[0], q[2], q[3]]] {
            let v = t.map(|i: usize| stl_vertex(&c[i]));
            tris.push(stl_io::Triangle { normal: stl_io::Normal::new([0.0, 0.0, 0.0]), vertices: v });
        }
    }
    let mut f = std::fs::File::create(&path).unwrap();
    stl_io::write_stl(&mut f, tris.iter()).unwrap();
    let o = object(ShapeSpec::Mesh { path: path.clone(), scale: 1.0 }, [0.0; 3]);
    let ps = stable_placements(&o, &PlacementSettings::default()).unwrap();
    assert_eq!(ps.len(), 6);
    for p in &ps {
        assert_rests(p, &o, &c);
        assert!((p.margin - 0.05).abs() < 1e-6);
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

fn stl_vertex(p: &Pt3) -> stl_io::Vertex {
    stl_io::Vertex::new([p.x as f32, p.y as f32, p.z as f32])
}
