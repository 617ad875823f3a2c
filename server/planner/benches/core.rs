//! Criterion benches of the foundation: IK (all branches), FK of every link, and a
//! full configuration check (arm + gripper + held object vs table, obstacle, self).

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use repose_planner::Scratch;
use repose_planner::bench::CheckWorkload;

fn kinematics(c: &mut Criterion) {
    let w = CheckWorkload::new();
    let poses: Vec<_> = w.configurations.iter().map(|q| w.robot.tcp(q)).collect();
    let mut i = 0;
    c.bench_function("ik_all_branches", |b| {
        b.iter(|| {
            i = (i + 1) % poses.len();
            black_box(w.robot.ik(black_box(&poses[i])))
        })
    });
    let mut links = Vec::new();
    c.bench_function("fk_all_links", |b| {
        b.iter(|| {
            i = (i + 1) % w.configurations.len();
            w.robot.link_poses(black_box(&w.configurations[i]), &mut links);
            black_box(&links);
        })
    });
    c.bench_function("fk_tcp_closed_form", |b| {
        b.iter(|| {
            i = (i + 1) % w.configurations.len();
            black_box(w.robot.tcp(black_box(&w.configurations[i])))
        })
    });
}

fn collision(c: &mut Criterion) {
    let w = CheckWorkload::new();
    let held = w.held();
    let mut scratch = Scratch::default();
    let mut i = 0;
    c.bench_function("full_check_report", |b| {
        b.iter(|| {
            i = (i + 1) % w.configurations.len();
            black_box(w.model.check(
                &w.robot,
                black_box(&w.configurations[i]),
                0.032,
                Some(&held),
                &mut scratch,
            ))
        })
    });
    c.bench_function("full_check_is_free", |b| {
        b.iter(|| {
            i = (i + 1) % w.configurations.len();
            black_box(w.model.is_free(
                &w.robot,
                black_box(&w.configurations[i]),
                0.032,
                Some(&held),
                &mut scratch,
            ))
        })
    });
}

fn grasps(c: &mut Criterion) {
    use repose_planner::grasp::{AnnotationSettings, annotate};
    use repose_planner::placement::{PlacementSettings, stable_placements};
    let w = CheckWorkload::new();
    let cell = repose_planner::bench::bench_cell();
    let settings = AnnotationSettings::default();
    for name in ["stick", "duckboard"] {
        let object = cell.object(name).expect("object");
        c.bench_function(&format!("annotate_{name}"), |b| {
            b.iter(|| black_box(annotate(object, &cell.spec.gripper, &w.robot, &w.model, &settings).unwrap()))
        });
        c.bench_function(&format!("placements_{name}"), |b| {
            b.iter(|| black_box(stable_placements(object, &PlacementSettings::default()).unwrap()))
        });
    }
}

criterion_group!(benches, kinematics, collision, grasps);
criterion_main!(benches);
