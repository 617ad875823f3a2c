//! # repose-planner
//!
//! The planning core of repose: everything that decides *what* the robot does,
//! with no network and no async (the service layer wraps it).
//!
//! Data flows one way, and the modules follow it:
//!
//! * [`cell`]: the robot cell in data (robot, table, gripper, obstacles, objects),
//!   validated on load.
//! * [`mesh`], [`bounding`]: geometry read from STL/OBJ, and enclosing capsules
//!   fitted to it.
//! * [`robot`]: the arm from its URDF: forward kinematics of every link, closed-form
//!   UR inverse kinematics to the TCP.
//! * [`collision`]: arm, gripper, held object, table and obstacles, with object–table
//!   contact measured as a depth rather than forbidden.
//! * [`math`]: the pose type and the one place poses cross into parry's `f32` glam.
//!
//! Later stages (grasps and placements → graph → search → motion → plan) build on
//! these in the same direction.

pub mod bench;
pub mod bounding;
pub mod cell;
pub mod codec;
pub mod collision;
pub mod droop;
pub mod export;
pub mod graph;
pub mod grasp;
pub mod math;
pub mod mechanics;
pub mod mesh;
pub mod motion;
pub mod placement;
#[warn(missing_docs)]
pub mod planner;
pub mod robot;
pub mod scenario;
pub mod surface;

pub use cell::Cell;
pub use collision::{
    CollisionModel, CollisionReport, CollisionSettings, Held, ObjectGeometry, Resting, Scratch,
};
pub use planner::{NoStore, PlanOutcome, PlanQuery, Planner, Prepared, Store, StoreError};
pub use robot::{Joints, RobotModel};
