//! Grasp annotation and the grasp database: every stored grasp re-checked
//! independently, contacts on the surface, widths within the stroke, the stick's
//! end and middle grasps and rotation families, determinism, and damaged files.

use repose_planner::grasp::annotate::antipodal_quality;
use repose_planner::grasp::db::{GraspDb, GraspDbError, digest};
use repose_planner::grasp::{AnnotationSettings, Grasp};
use repose_planner::math::{Pt3, Vec3};
use repose_planner::surface::Surface;
use repose_planner::{CollisionModel, CollisionSettings};
use repose_tests::default_robot;

fn build(object: &str, settings: &AnnotationSettings) -> GraspDb {
    let (cell, robot) = default_robot();
    let collision = CollisionModel::new(&cell, &robot, CollisionSettings::default()).unwrap();
    GraspDb::build(&cell, &robot, &collision, object, settings).unwrap()
}

fn tcp_axes(g: &Grasp) -> (Pt3, Vec3, Vec3) {
    let t = g.object_from_tcp();
    (Pt3::from(t.translation.vector), t.rotation * Vec3::y(), t.rotation * Vec3::z())
}

#[test]
fn every_grasp_passes_an_independent_antipodal_check() {
    let (cell, _) = default_robot();
    let settings = AnnotationSettings::default();
    let g = &cell.spec.gripper;
    let cone = (g.pad_friction / settings.friction_safety).atan();
    for object in ["stick", "duckboard"] {
        let db = build(object, &settings);
        assert!(!db.grasps.is_empty());
        let surface = Surface::new(&cell.object(object).unwrap().shape).unwrap();
        for grasp in &db.grasps {
            let [p, q] = grasp.contacts.map(Pt3::from);
            // Contacts on the surface within 0.1 mm, normals recomputed from the
            // exact primitive (not the stored ones).
            for c in [&p, &q] {
                assert!(
                    surface.distance(c) < 1e-4,
                    "{object}: contact {c:?} is {:.2e} m off",
                    surface.distance(c)
                );
            }
            let (n, m) = (surface.normal_at(&p).unwrap(), surface.normal_at(&q).unwrap());
            assert!(
                antipodal_quality(&p, &n, &q, &m, cone).is_some(),
                "{object} grasp {}: outside the cones",
                grasp.id
            );
            // The contacts' midpoint is on the TCP's approach axis, at one of the
            // configured offsets towards the fingertips (so within the pads), its y
            // along the jaw, its frame orthonormal.
            let (c, y, z) = tcp_axes(grasp);
            let ahead = nalgebra::center(&p, &q) - c;
            assert!(
                settings.contact_offsets.iter().any(|o| (ahead - z * *o).norm() < 1e-9),
                "contacts {ahead:?} off the pads"
            );
            assert!(settings.contact_offsets.iter().all(|o| o.abs() <= g.pad_size[1] / 2.0));
            assert!(((q - p).normalize() - y).norm() < 1e-9);
            assert!(y.dot(&z).abs() < 1e-9);
            assert!((grasp.width - (q - p).norm()).abs() < 1e-12);
            assert!(grasp.width <= g.stroke[1] && grasp.width >= g.stroke[0]);
            assert!((0.0..=1.0).contains(&grasp.quality));
        }
    }
}

#[test]
fn the_cone_test_rejects_what_a_sign_error_would_accept() {
    let cone = (0.9f64 / 1.5).atan();
    let (p, q) = (Pt3::new(0.0, -0.016, 0.0), Pt3::new(0.0, 0.016, 0.0));
    // A proper pair: outward normals opposite along the jaw.
    assert!(antipodal_quality(&p, &-Vec3::y(), &q, &Vec3::y(), cone).is_some());
    // Normals pointing the same way (a pad pulling, not pushing): rejected.
    assert!(antipodal_quality(&p, &Vec3::y(), &q, &Vec3::y(), cone).is_none());
    // 45° off at one contact, beyond a 31° cone: rejected.
    let tilted = Vec3::new(1.0, 1.0, 0.0).normalize();
    assert!(antipodal_quality(&p, &-Vec3::y(), &q, &tilted, cone).is_none());
}

#[test]
fn the_stick_has_end_and_middle_grasps_in_rotation_families() {
    let settings = AnnotationSettings::default();
    let db = build("stick", &settings);
    let step = settings.rotation_step_deg.to_radians();
    let half = 0.328;
    let (mut ends, mut middle, mut axial) = (0, 0, 0);
    let mut families = std::collections::BTreeMap::<u32, Vec<&Grasp>>::new();
    for g in &db.grasps {
        let (_, y, z) = tcp_axes(g);
        let c = g.grasp_point();
        if c.x.abs() > half - 0.04 {
            ends += 1
        } else if c.x.abs() < 0.2 {
            middle += 1
        }
        // Approaching along the stick's axis is only possible at its ends.
        if z.x.abs() > 0.95 {
            axial += 1;
            assert!(c.x.abs() > half - 0.05, "axial approach at x = {:.3}", c.x);
            // ...and from beyond the nearer end, not across the stick.
            assert!(z.x * c.x.signum() < 0.0, "approach towards the end at x = {:.3}", c.x);
        }
        assert!(y.x.abs() < 1e-6, "the stick is grasped across its axis");
        families.entry(g.family).or_default().push(g);
    }
    assert!(ends > 20 && middle > 500 && axial > 4, "ends {ends}, middle {middle}, axial {axial}");
    // Members of a family share contacts and differ by whole steps about the jaw axis.
    let mut multi = 0;
    for members in families.values() {
        let r0 = members[0].object_from_tcp().rotation;
        for g in members {
            assert_eq!(g.contacts, members[0].contacts);
            let dr = r0.inverse() * g.object_from_tcp().rotation;
            let (axis, angle) = dr.axis_angle().map_or((Vec3::y(), 0.0), |(a, t)| (a.into_inner(), t));
            if angle > 1e-9 {
                assert!(axis.cross(&Vec3::y()).norm() < 1e-6, "rotation about the jaw axis");
            }
            let expect = (g.rotation as f64 - members[0].rotation as f64) * step;
            let wrapped = (angle * axis.y.signum() - expect).rem_euclid(std::f64::consts::TAU);
            assert!(
                !(1e-6..=std::f64::consts::TAU - 1e-6).contains(&wrapped),
                "family step off by {wrapped}"
            );
        }
        multi += (members.len() > 1) as usize;
    }
    assert!(multi > 100, "{multi} families with several rotations");
}

#[test]
fn same_seed_same_bytes_other_seed_other_grasps() {
    let s = AnnotationSettings::default();
    let a = build("stick", &s).to_bytes().unwrap();
    let b = build("stick", &s).to_bytes().unwrap();
    assert_eq!(a, b);
    let c = build("stick", &AnnotationSettings { seed: 2, ..s }).to_bytes().unwrap();
    assert_ne!(a, c);
}

#[test]
fn files_round_trip_and_damage_is_rejected() {
    let s = AnnotationSettings::default();
    let db = build("duckboard", &s);
    let dir = std::env::temp_dir().join(format!("repose-grasps-{}", std::process::id()));
    let path = dir.join("board.grasps");
    db.save(&path).unwrap();
    let (cell, _) = default_robot();
    let expected = digest(&cell, "duckboard", &s).unwrap();
    assert_eq!(GraspDb::load(&path, Some(&expected)).unwrap(), db);
    // No temporary file is left beside it.
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);

    let bytes = std::fs::read(&path).unwrap();
    let truncated = GraspDb::from_bytes(&bytes[..bytes.len() - 7], &path, None).unwrap_err();
    assert!(truncated.to_string().contains("truncated"), "{truncated}");
    let mut flipped = bytes.clone();
    let k = bytes.len() - 100;
    flipped[k] ^= 0x40;
    let corrupt = GraspDb::from_bytes(&flipped, &path, None).unwrap_err();
    assert!(corrupt.to_string().contains("corrupt"), "{corrupt}");
    // Built from other inputs: another seed, or another gripper friction.
    let other = digest(&cell, "duckboard", &AnnotationSettings { seed: 9, ..s }).unwrap();
    assert!(matches!(GraspDb::load(&path, Some(&other)), Err(GraspDbError::Mismatch { .. })));
    let mut cell2 = cell.clone();
    cell2.spec.gripper.pad_friction = 0.5;
    assert_ne!(digest(&cell2, "duckboard", &s).unwrap(), expected);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn mesh_objects_are_annotated_from_their_triangles() {
    // A 40 mm cube as an STL mesh (both windings mixed: normals are re-derived).
    let dir = std::env::temp_dir().join(format!("repose-grasp-mesh-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("cube.stl");
    let h = 0.02;
    let c: Vec<[f32; 3]> = (0..8)
        .map(|k| {
            [
                if k & 1 != 0 { h } else { -h },
                if k & 2 != 0 { h } else { -h },
                if k & 4 != 0 { h } else { -h },
            ]
        })
        .collect();
    let quads = [[0, 2, 6, 4], [1, 5, 7, 3], [0, 4, 5, 1], [2, 3, 7, 6], [0, 1, 3, 2], [4, 6, 7, 5]];
    let mut tris = Vec::new();
    for (k, q) in quads.iter().enumerate() {
        for t in [[q[0], q[1], q[2]], [q[0], q[2], q[3]]] {
            let t = if k % 2 == 0 { t } else { [t[0], t[2], t[1]] };
            tris.push(stl_io::Triangle {
                normal: stl_io::Normal::new([0.0; 3]),
                vertices: t.map(|i: usize| stl_io::Vertex::new(c[i])),
            });
        }
    }
    stl_io::write_stl(&mut std::fs::File::create(&path).unwrap(), tris.iter()).unwrap();
    let (cell, robot) = default_robot();
    let collision = CollisionModel::new(&cell, &robot, CollisionSettings::default()).unwrap();
    let object = repose_planner::cell::ObjectSection {
        name: "cube".into(),
        shape: repose_planner::cell::ShapeSpec::Mesh { path: path.clone(), scale: 1.0 },
        mass: 0.1,
        com: [0.0; 3],
        friction: 0.5,
        table_friction: None,
        graph_reach: None,
        graph_branches: None,
    };
    let grasps = repose_planner::grasp::annotate(
        &object,
        &cell.spec.gripper,
        &robot,
        &collision,
        &AnnotationSettings::default(),
    )
    .unwrap();
    assert!(grasps.len() > 100, "{} grasps", grasps.len());
    let surface = Surface::new(&object.shape).unwrap();
    for g in &grasps {
        let [n, m] = g.normals.map(Vec3::from);
        // Outward face normals of a cube: axis-aligned and opposite.
        assert!(
            (n + m).norm() < 1e-5 && n.iter().filter(|x| x.abs() > 0.999).count() == 1,
            "normals {n:?} {m:?}"
        );
        for p in g.contacts {
            assert!(surface.distance(&Pt3::from(p)) < 1e-4);
            // The contact's face is the one its normal names.
            let k = (0..3).max_by(|&a, &b| n[a].abs().total_cmp(&n[b].abs())).unwrap();
            assert!((p[k].abs() - h as f64).abs() < 1e-5);
        }
        assert!((g.width - 0.04).abs() < 1e-5);
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
