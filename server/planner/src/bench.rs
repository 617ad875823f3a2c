//! Workloads shared by the criterion benches and `repose-server bench`: the same inputs,
//! so the two report comparable figures.

use crate::cell::{ObstacleSection, ShapeSpec};
use crate::math::{Iso, Vec3};
use crate::robot::Joints;
use crate::{Cell, CollisionModel, CollisionSettings, Held, ObjectGeometry, RobotModel};

/// The default cell plus one box obstacle beside the arm, so that a full check
/// exercises every kind of pair.
pub fn bench_cell() -> Cell {
    let mut cell = Cell::builtin();
    cell.spec.obstacles.push(ObstacleSection {
        name: "bench-box".into(),
        pose: repose_proto::Pose { p: [0.25, -0.30, 0.10], q: [1.0, 0.0, 0.0, 0.0] },
        shape: ShapeSpec::Box { size: [0.10, 0.10, 0.20] },
    });
    cell
}

/// A fixed, seeded spread of arm configurations over the joint ranges a planner
/// visits (an LCG: the library carries no RNG).
pub fn configurations(n: usize) -> Vec<Joints> {
    let mut state: u64 = 0x9e37_79b9_7f4a_7c15;
    let mut next = || {
        state = state.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..n)
        .map(|_| std::array::from_fn(|i| if i == 2 { -3.0 + 6.0 * next() } else { -3.1 + 6.2 * next() }))
        .collect()
}

/// Everything a full configuration check needs: the robot, the collision model,
/// the stick held 0.25 m from its centre, and configurations whose TCP lies above
/// the table (so the held stick is near the table and culling cannot skip it).
pub struct CheckWorkload {
    pub robot: RobotModel,
    pub model: CollisionModel,
    pub stick: ObjectGeometry,
    pub tcp_from_object: Iso,
    pub configurations: Vec<Joints>,
}

impl CheckWorkload {
    pub fn new() -> CheckWorkload {
        let cell = bench_cell();
        let robot = RobotModel::from_cell(&cell).expect("builtin robot");
        let model =
            CollisionModel::new(&cell, &robot, CollisionSettings::default()).expect("builtin collision");
        let stick =
            ObjectGeometry::from_section(cell.object("stick").expect("stick")).expect("stick geometry");
        let tcp_from_object = Iso::translation(0.25, 0.0, 0.0);
        let configurations = configurations(4096)
            .into_iter()
            .filter(|q| {
                let t = robot.tcp(q).translation.vector;
                t.z > 0.02 && t.z < 0.3 && Vec3::new(t.x, t.y, 0.0).norm() > 0.15
            })
            .collect();
        CheckWorkload { robot, model, stick, tcp_from_object, configurations }
    }

    pub fn held(&self) -> Held<'_> {
        Held { object: &self.stick, tcp_from_object: self.tcp_from_object }
    }
}

impl Default for CheckWorkload {
    fn default() -> Self {
        CheckWorkload::new()
    }
}
