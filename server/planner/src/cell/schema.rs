//! The cell file's schema: what each section holds, in SI units.
//!
//! Unknown fields are rejected, so a misspelt key is an error rather than a silently
//! ignored default.

use std::path::PathBuf;

use repose_proto::Pose;
use serde::{Deserialize, Serialize};

/// A whole cell file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CellFile {
    /// A short name for the cell (used in cache keys and Zenoh key expressions).
    pub name: String,
    pub robot: RobotSection,
    pub table: TableSection,
    pub gripper: GripperSection,
    /// The mechanical model's cell-level figures (optional section).
    #[serde(default)]
    pub mechanics: MechanicsSection,
    #[serde(default)]
    pub obstacles: Vec<ObstacleSection>,
    pub objects: Vec<ObjectSection>,
}

/// The arm: its description file and where it stands.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotSection {
    pub name: String,
    /// URDF path, relative to the cell file.
    pub urdf: PathBuf,
    /// The link whose world pose is `base` (the controller's base frame).
    pub base_link: String,
    /// The flange link (`tool0` on UR arms); the TCP is given relative to it.
    pub flange_link: String,
    /// The six arm joints, base to wrist.
    pub joints: Vec<String>,
    /// World pose of `base_link`.
    pub base: Pose,
    /// Rated payload at the flange, kg (gripper included).
    pub payload: f64,
    /// Link pairs never tested against each other (SRDF `disable_collisions`):
    /// only for pairs the arm's construction keeps apart.
    #[serde(default)]
    pub disable_collisions: Vec<[String; 2]>,
    /// Denavit–Hartenberg parameters of a UR-type arm, for the analytic IK; checked
    /// against the URDF on load.
    pub ur_dh: UrDh,
}

/// UR Denavit–Hartenberg lengths, metres (UR's published table).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UrDh {
    pub d1: f64,
    pub a2: f64,
    pub a3: f64,
    pub d4: f64,
    pub d5: f64,
    pub d6: f64,
}

/// The support surface: a slab whose top face is at `top_z`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TableSection {
    pub top_z: f64,
    /// Centre of the top face in x, y.
    pub center: [f64; 2],
    /// Extent of the top face in x, y.
    pub size: [f64; 2],
    pub thickness: f64,
    /// Coulomb friction between the table and objects.
    pub friction: f64,
}

/// The parallel gripper and its pads.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GripperSection {
    pub name: String,
    /// Jaw opening range `[min, max]`, metres.
    pub stroke: [f64; 2],
    /// Pad contact face `[width, length]`: width across the finger, length along the
    /// approach axis, metres.
    pub pad_size: [f64; 2],
    /// Grip force range `[min, max]`, newtons.
    pub grip_force: [f64; 2],
    /// Coulomb friction between pad and object.
    pub pad_friction: f64,
    /// How far the pads' rubber yields into the object under grip, metres: the
    /// width of a cylinder's contact strip and which facets a mesh touches
    /// ([`crate::mechanics::contact`]). Default 0.5 mm.
    #[serde(default = "default_pad_compliance")]
    pub pad_compliance: f64,
    /// No longer read: the pads' torsion is computed from their contact with the
    /// object. Kept so that an old cell file gets an explanation, not "unknown field".
    #[serde(default, skip_serializing)]
    pub pad_torsional_friction: Option<f64>,
    /// Gripper + coupling mass, kg.
    pub mass: f64,
    /// Flange-to-TCP transform (TCP: z approach, y jaw opening, x = y × z).
    pub tcp: Pose,
    /// The box enclosing one finger, in the TCP frame of a gripper at width `w`:
    /// y from `w/2` to `w/2 + thickness`, x within `±width/2`, z in `[z_min, z_max]`.
    pub finger: FingerBox,
}

fn default_pad_compliance() -> f64 {
    0.0005
}

/// `[mechanics]`: how uncertain the planner's figures are, and how much margin it keeps.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MechanicsSection {
    /// The box of uncertain figures every criterion must hold over.
    #[serde(default)]
    pub uncertainty: crate::mechanics::Uncertainty,
    /// The share of its capacity each criterion keeps to spare at its worst corner
    /// of the box (default 0.05).
    #[serde(default = "default_min_margin")]
    pub min_margin: f64,
    /// No longer read: the uncertainty box replaced the safety factor. Kept so that
    /// an old cell file gets an explanation.
    #[serde(default, skip_serializing)]
    pub safety: Option<f64>,
    /// Grip forces a droop may be commanded at, `[min, max]` N (default: the
    /// gripper's whole range); the planner picks the softest that works.
    #[serde(default)]
    pub soft_force: Option<[f64; 2]>,
}

impl Default for MechanicsSection {
    fn default() -> Self {
        MechanicsSection {
            uncertainty: Default::default(),
            min_margin: default_min_margin(),
            safety: None,
            soft_force: None,
        }
    }
}

fn default_min_margin() -> f64 {
    0.05
}

/// See [`GripperSection::finger`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FingerBox {
    pub thickness: f64,
    pub width: f64,
    pub z_min: f64,
    pub z_max: f64,
}

/// A fixed obstacle of the cell.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObstacleSection {
    pub name: String,
    pub pose: Pose,
    pub shape: ShapeSpec,
}

/// An object the cell can repose.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectSection {
    pub name: String,
    /// Geometry in the object frame (origin at the geometric centre, long axis x).
    pub shape: ShapeSpec,
    pub mass: f64,
    /// Centre of mass in the object frame, metres.
    pub com: [f64; 3],
    /// Coulomb friction of the object's surface.
    pub friction: f64,
    /// The object–table pair's friction coefficient (default: the larger of
    /// `friction` and `table.friction`, the conservative side: friction resists
    /// every contact motion the planner makes).
    #[serde(default)]
    pub table_friction: Option<f64>,
    /// Outer radius of the band of table points the graph samples for this
    /// object, metres (default: the graph settings'). A long board is held near
    /// its edges, so its poses extend beyond the arm's reach.
    #[serde(default)]
    pub graph_reach: Option<f64>,
    /// IK branches kept per (pose, grasp) node of this object's graph (default:
    /// the graph settings' `max_branches`). Near the edge of the arm's reach
    /// neighbouring poses are held in different branches, and only more branches
    /// per pose let a slide follow one continuously.
    #[serde(default)]
    pub graph_branches: Option<usize>,
}

/// A shape: primitives in their own frame, or a mesh file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum ShapeSpec {
    /// A cylinder whose axis is local x.
    Cylinder { radius: f64, length: f64 },
    /// A box of `size = [sx, sy, sz]`.
    Box { size: [f64; 3] },
    /// A sphere.
    Sphere { radius: f64 },
    /// A triangle mesh (STL or OBJ), path relative to the cell file; `scale`
    /// multiplies its coordinates (0.001 for millimetres).
    Mesh {
        path: PathBuf,
        #[serde(default = "unit_scale")]
        scale: f64,
    },
}

impl ObjectSection {
    /// Whether turning the object about its long axis (local x) changes nothing
    /// physical: a cylinder whose centre of mass lies on its axis (within 1 µm).
    pub fn axisymmetric(&self) -> bool {
        matches!(self.shape, ShapeSpec::Cylinder { .. }) && self.com[1].hypot(self.com[2]) < 1e-6
    }

    /// The local axes (0 = x, 1 = y, 2 = z) a half turn about which maps the object
    /// onto itself, centre of mass included (within 1 µm): the same shape, mass and
    /// friction everywhere, so the same physical state. A box has all three when its
    /// centre of mass is at its centre; a cylinder the two across its axis (its roll
    /// about x is [`ObjectSection::axisymmetric`]'s); a mesh none (not examined).
    pub fn half_turn_axes(&self) -> Vec<usize> {
        let c = self.com;
        // A half turn about axis `a` negates the other two coordinates.
        let keeps_com = |a: usize| (0..3).filter(|&k| k != a).all(|k| c[k].abs() < 1e-6);
        let axes: &[usize] = match self.shape {
            ShapeSpec::Box { .. } => &[0, 1, 2],
            ShapeSpec::Cylinder { .. } => &[1, 2],
            ShapeSpec::Sphere { .. } | ShapeSpec::Mesh { .. } => &[],
        };
        axes.iter().copied().filter(|&a| keeps_com(a)).collect()
    }
}

fn unit_scale() -> f64 {
    1.0
}
