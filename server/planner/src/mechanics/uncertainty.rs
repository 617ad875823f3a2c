//! The box of uncertain figures a plan must hold over, its corners, and the margin
//! by which a criterion holds at its worst corner.
//!
//! Every figure the mechanics use is an estimate: the pads' friction and how their
//! pressure spreads (torsion), the gripper's force calibration, the object–table
//! friction, the object's mass. A plan is right only if it holds over the whole box
//! of them, so each criterion is evaluated at the corner that is worst for it (the
//! stiffest pads for "it droops", the weakest for "it does not slip out"), not at
//! the nominal point with a factor on top.

use serde::{Deserialize, Serialize};

/// `[mechanics.uncertainty]`: each figure's range as factors of its nominal value.
/// The pads' torsion runs from `pad_torsion_low` × the uniform-pressure lever up to
/// the cap, the contact's farthest point ([`super::contact`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Uncertainty {
    /// Pad–object Coulomb friction, `[low, high]` × nominal.
    #[serde(default = "default_pad_friction")]
    pub pad_friction: [f64; 2],
    /// The weakest torsion lever, × the uniform-pressure figure (a contact that
    /// narrows to a point); the strongest is always the cap.
    #[serde(default = "default_pad_torsion_low")]
    pub pad_torsion_low: f64,
    /// The force the gripper actually applies, × the commanded force.
    #[serde(default = "default_grip_force")]
    pub grip_force: [f64; 2],
    /// Object–table friction, × nominal.
    #[serde(default = "default_table_friction")]
    pub table_friction: [f64; 2],
    /// Object mass, × nominal.
    #[serde(default = "default_mass")]
    pub mass: [f64; 2],
}

fn default_pad_friction() -> [f64; 2] {
    [0.7, 1.3]
}
fn default_pad_torsion_low() -> f64 {
    0.5
}
fn default_grip_force() -> [f64; 2] {
    [0.75, 1.25]
}
fn default_table_friction() -> [f64; 2] {
    [0.7, 1.3]
}
fn default_mass() -> [f64; 2] {
    [0.9, 1.1]
}

impl Default for Uncertainty {
    /// The ranges of `repose-verify --sweep`, which were chosen from the same
    /// sources: pad friction 0.8–1.2 measured for similar elastomers around 0.9,
    /// the 2F-85's force calibration ±25 %, wood on laminate 0.3–0.5, mass ±10 %.
    fn default() -> Self {
        Uncertainty {
            pad_friction: default_pad_friction(),
            pad_torsion_low: default_pad_torsion_low(),
            grip_force: default_grip_force(),
            table_friction: default_table_friction(),
            mass: default_mass(),
        }
    }
}

impl Uncertainty {
    /// No uncertainty: the box collapsed to the nominal point (uniform pressure).
    pub const NOMINAL: Uncertainty = Uncertainty {
        pad_friction: [1.0, 1.0],
        pad_torsion_low: 1.0,
        grip_force: [1.0, 1.0],
        table_friction: [1.0, 1.0],
        mass: [1.0, 1.0],
    };

    /// Whether this is [`Uncertainty::NOMINAL`].
    pub fn is_nominal(&self) -> bool {
        *self == Uncertainty::NOMINAL
    }

    /// All 2⁵ = 32 corners (fewer distinct ones when a range is a point).
    pub fn corners(&self) -> [Corner; 32] {
        std::array::from_fn(|bits| {
            let hi = |k: usize| (bits >> k) & 1 == 1;
            let pick = |k: usize, r: [f64; 2]| if hi(k) { r[1] } else { r[0] };
            Corner {
                pad_friction: pick(0, self.pad_friction),
                stiff_torsion: hi(1),
                grip_force: pick(2, self.grip_force),
                table_friction: pick(3, self.table_friction),
                mass: pick(4, self.mass),
            }
        })
    }

    /// The corner of the weakest grip: least pad friction, torsion and force.
    pub fn weakest_grip(&self) -> Corner {
        Corner {
            pad_friction: self.pad_friction[0],
            stiff_torsion: false,
            grip_force: self.grip_force[0],
            table_friction: self.table_friction[1],
            mass: self.mass[1],
        }
    }
}

/// One corner of the box: the factors applied to the nominal figures.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Corner {
    pub pad_friction: f64,
    /// The pads' torsion at its cap (else at the low end).
    pub stiff_torsion: bool,
    pub grip_force: f64,
    pub table_friction: f64,
    pub mass: f64,
}

impl std::fmt::Display for Corner {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "pad friction ×{}, pad torsion {}, grip force ×{}, table friction ×{}, mass ×{}",
            self.pad_friction,
            if self.stiff_torsion { "at its cap" } else { "at its low end" },
            self.grip_force,
            self.table_friction,
            self.mass
        )
    }
}

/// What a mechanical criterion asks of a motion.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Criterion {
    /// A droop droops: gravity beats the pads' torsion, the far end stays on the table.
    Droops,
    /// A drooping object does not slip out of the soft grip.
    SoftHold,
    /// A downward droop does not jam on the table's friction.
    NoJam,
    /// A slide or pivot does not slip in the firm grip.
    FirmSlide,
    /// A lifted object does not slip or turn in the firm grip.
    LiftedHold,
    /// The arm carries its share within its payload.
    Payload,
}

impl Criterion {
    pub fn as_str(&self) -> &'static str {
        match self {
            Criterion::Droops => "droops",
            Criterion::SoftHold => "soft hold",
            Criterion::NoJam => "no jam",
            Criterion::FirmSlide => "firm slide",
            Criterion::LiftedHold => "lifted hold",
            Criterion::Payload => "payload",
        }
    }
}

/// How surely a criterion holds: `1 − demand / capacity` at its worst corner (0: at
/// the limit; negative: it fails there).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Margin {
    pub value: f64,
    pub criterion: Criterion,
}

impl Margin {
    /// A criterion that nothing can fail (an edge without mechanics).
    pub const FREE: Margin = Margin { value: 1.0, criterion: Criterion::Payload };

    /// The smaller of two margins.
    pub fn min(self, other: Margin) -> Margin {
        if other.value < self.value { other } else { self }
    }
}
