//! The arm's trajectory shaped as ROS 2 `trajectory_msgs/JointTrajectory`: what a
//! ROS 2 bridge hands a `joint_trajectory_controller`. The replay interpolates
//! linearly in joint space between frames, so each stretch has one velocity; a
//! point's velocity is the mean of the stretches on either side (zero at the two
//! ends, and half a stretch's where the arm stops for the jaws), which keeps a
//! controller's cubic spline through the points close to the planned motion.
//! Points whose time does not advance (a jaw command at the same instant) are
//! merged: ROS requires `time_from_start` to increase strictly.

use repose_proto::{Header, JointTrajectory, JointTrajectoryPoint, RosTime};

use crate::Cell;
use crate::motion::Trajectory;

/// `trajectory` as a `JointTrajectory` with the cell's URDF joint names.
pub fn joint_trajectory(cell: &Cell, trajectory: &Trajectory) -> JointTrajectory {
    let mut kept: Vec<(f64, [f64; 6])> = Vec::with_capacity(trajectory.points.len());
    for w in &trajectory.points {
        match kept.last_mut() {
            // Within a nanosecond: the same instant (the later joints win).
            Some(last) if w.t - last.0 < 1e-9 => last.1 = w.joints,
            _ => kept.push((w.t, w.joints)),
        }
    }
    let stretch = |i: usize| -> [f64; 6] {
        let ((t0, a), (t1, b)) = (kept[i], kept[i + 1]);
        std::array::from_fn(|j| (b[j] - a[j]) / (t1 - t0))
    };
    let n = kept.len();
    let points = (0..n)
        .map(|i| {
            let velocities = if i == 0 || i + 1 == n {
                vec![0.0; 6]
            } else {
                let (before, after) = (stretch(i - 1), stretch(i));
                (0..6).map(|j| 0.5 * (before[j] + after[j])).collect()
            };
            JointTrajectoryPoint {
                positions: kept[i].1.to_vec(),
                velocities,
                accelerations: Vec::new(),
                effort: Vec::new(),
                time_from_start: RosTime::from_secs(kept[i].0),
            }
        })
        .collect();
    JointTrajectory {
        // A zero stamp: "start when received"; joint positions need no frame.
        header: Header { stamp: RosTime::default(), frame_id: String::new() },
        joint_names: cell.spec.robot.joints.clone(),
        points,
    }
}
