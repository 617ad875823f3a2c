//! The arm of a cell: its URDF tree, its joint limits, fast forward kinematics of
//! every link, and closed-form inverse kinematics to the TCP.
//!
//! [`chain`] evaluates any URDF; [`ur`] is the closed form for UR arms. A
//! [`RobotModel`] ties both to the cell: world pose of the base, the six arm joints,
//! the flange-to-TCP transform, and a check on load that the DH table and the URDF
//! describe the same arm.

pub mod chain;
pub mod fit;
pub mod ur;

pub use chain::{Chain, ChainError};
pub use ur::{IkSolutions, JointLimits, Joints, UrKinematics};

use crate::cell::Cell;
use crate::math::{Iso, iso_from_wire};

/// Largest disagreement tolerated between the DH table and the URDF, metres.
const DH_URDF_TOLERANCE: f64 = 1e-9;

/// Why a cell's robot could not be modelled.
#[derive(Debug, thiserror::Error)]
pub enum RobotError {
    #[error(transparent)]
    Chain(#[from] ChainError),
    #[error("{file}: robot.{field}: link `{link}` is not in the URDF")]
    MissingLink { file: String, field: &'static str, link: String },
    #[error("{file}: robot.joints: joint `{joint}` is not an actuated joint of the URDF")]
    MissingJoint { file: String, joint: String },
    #[error("{file}: robot.ur_dh: the DH table and the URDF disagree by {error:.3e} m at q = {q:?}")]
    DhMismatch { file: String, error: f64, q: Joints },
    #[error("{file}: robot.base_link: `{link}` moves with the joints; it must be fixed to the root")]
    MovingBase { file: String, link: String },
}

/// The robot of a cell, ready for kinematics.
#[derive(Debug, Clone)]
pub struct RobotModel {
    pub chain: Chain,
    /// Configuration-vector index of each arm joint.
    pub arm_variables: [usize; 6],
    pub limits: JointLimits,
    /// Joint velocity limits, rad/s.
    pub max_velocity: Joints,
    pub kinematics: UrKinematics,
    /// World pose of the base frame (`robot.base` of the cell).
    pub world_from_base: Iso,
    /// World pose of the URDF root (the base pose times root-in-base).
    pub world_from_root: Iso,
    /// Flange-to-TCP transform.
    pub flange_from_tcp: Iso,
    pub base_link: usize,
    pub flange_link: usize,
    /// For each configuration variable, the arm joint driving it (if any).
    arm_slot: Vec<Option<u8>>,
    /// Inverses kept for the IK hot path.
    base_from_world: Iso,
    tcp_from_flange: Iso,
}

impl RobotModel {
    /// Builds the robot of `cell` from the URDF it names.
    pub fn from_cell(cell: &Cell) -> Result<RobotModel, RobotError> {
        let chain =
            Chain::parse(&cell.urdf_text, &cell.label.with_file_name(&cell.spec.robot.urdf), &cell.urdf_dir)?;
        let r = &cell.spec.robot;
        let file = cell.label.display().to_string();
        let link = |field: &'static str, name: &str| {
            chain.link_index(name).ok_or_else(|| RobotError::MissingLink {
                file: file.clone(),
                field,
                link: name.to_owned(),
            })
        };
        let base_link = link("base_link", &r.base_link)?;
        let flange_link = link("flange_link", &r.flange_link)?;
        let mut arm_variables = [0; 6];
        for (i, name) in r.joints.iter().enumerate() {
            arm_variables[i] = chain
                .variable_index(name)
                .ok_or_else(|| RobotError::MissingJoint { file: file.clone(), joint: name.clone() })?;
        }
        let var = |i: usize| &chain.variables[arm_variables[i]];
        let limits = JointLimits {
            lower: std::array::from_fn(|i| var(i).lower),
            upper: std::array::from_fn(|i| var(i).upper),
        };
        let max_velocity = std::array::from_fn(|i| var(i).velocity);

        let mut poses = Vec::new();
        let zero = vec![0.0; chain.variables.len()];
        chain.forward(&zero, &mut poses);
        let root_from_base = poses[base_link];
        // The base must not move with any joint.
        let probe = vec![0.5; chain.variables.len()];
        chain.forward(&probe, &mut poses);
        if (poses[base_link].translation.vector - root_from_base.translation.vector).norm() > 1e-12
            || poses[base_link].rotation.angle_to(&root_from_base.rotation) > 1e-12
        {
            return Err(RobotError::MovingBase { file, link: r.base_link.clone() });
        }

        let world_from_base = iso_from_wire(&r.base);
        let model = RobotModel {
            arm_variables,
            limits,
            max_velocity,
            kinematics: UrKinematics::new(&r.ur_dh),
            world_from_base,
            world_from_root: world_from_base * root_from_base.inverse(),
            flange_from_tcp: iso_from_wire(&cell.spec.gripper.tcp),
            base_from_world: world_from_base.inverse(),
            tcp_from_flange: iso_from_wire(&cell.spec.gripper.tcp).inverse(),
            base_link,
            flange_link,
            arm_slot: (0..chain.variables.len())
                .map(|v| arm_variables.iter().position(|&a| a == v).map(|i| i as u8))
                .collect(),
            chain,
        };
        model.check_dh_against_urdf(&file)?;
        Ok(model)
    }

    /// Holds the closed-form FK against the URDF tree on a fixed spread of
    /// configurations (a quasi-random sequence: no RNG in the library).
    fn check_dh_against_urdf(&self, file: &str) -> Result<(), RobotError> {
        let mut poses = Vec::new();
        for k in 0..64 {
            let q: Joints = std::array::from_fn(|i| {
                let x = ((k as f64 + 1.0) * (0.618_033_988_75 + 0.137 * i as f64)).fract();
                -3.0 + 6.0 * x
            });
            let dh = self.kinematics.forward(&q);
            self.link_poses(&q, &mut poses);
            let urdf = self.world_from_base.inverse() * poses[self.flange_link];
            let error = (dh.translation.vector - urdf.translation.vector).norm()
                + dh.rotation.angle_to(&urdf.rotation) * 0.1;
            if error.is_nan() || error > DH_URDF_TOLERANCE {
                return Err(RobotError::DhMismatch { file: file.to_owned(), error, q });
            }
        }
        Ok(())
    }

    /// The full configuration vector of the URDF for arm joints `q` (other
    /// variables, such as a gripper's, at 0).
    pub fn configuration(&self, q: &Joints) -> Vec<f64> {
        let mut full = vec![0.0; self.chain.variables.len()];
        for i in 0..6 {
            full[self.arm_variables[i]] = q[i];
        }
        full
    }

    /// World poses of every URDF link at arm joints `q`.
    pub fn link_poses(&self, q: &Joints, out: &mut Vec<Iso>) {
        let slot = &self.arm_slot;
        self.chain.forward_from(&self.world_from_root, |v| slot[v].map_or(0.0, |i| q[i as usize]), out);
    }

    /// World pose of the flange (closed form).
    #[inline]
    pub fn flange(&self, q: &Joints) -> Iso {
        self.world_from_base * self.kinematics.forward(q)
    }

    /// World pose of the TCP (closed form).
    #[inline]
    pub fn tcp(&self, q: &Joints) -> Iso {
        self.flange(q) * self.flange_from_tcp
    }

    /// Every IK solution within joint limits for the TCP at `tcp` (world), each
    /// represented by its angles nearest zero.
    pub fn ik(&self, tcp: &Iso) -> IkSolutions {
        self.ik_near(tcp, &[0.0; 6])
    }

    /// Every IK solution within joint limits, each angle moved by whole turns to the
    /// representative nearest `seed`.
    pub fn ik_near(&self, tcp: &Iso, seed: &Joints) -> IkSolutions {
        let target = self.base_from_world * tcp * self.tcp_from_flange;
        let raw = self.kinematics.inverse(&target, seed[5]);
        let mut out = IkSolutions::default();
        for q in raw.as_slice() {
            if let Some(q) = self.limits.unwrap_near(q, seed) {
                out.q[out.len] = q;
                out.len += 1;
            }
        }
        out
    }

    /// The IK solution within limits nearest `seed` in joint space.
    pub fn ik_nearest(&self, tcp: &Iso, seed: &Joints) -> Option<Joints> {
        let sols = self.ik_near(tcp, seed);
        sols.as_slice()
            .iter()
            .min_by(|a, b| ur::joint_distance2(a, seed).total_cmp(&ur::joint_distance2(b, seed)))
            .copied()
    }
}
