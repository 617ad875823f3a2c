//! The physical figures the verifier assumes beyond what a replay states, and the
//! corners of their plausible range that `--sweep` visits.
//!
//! A replay gives the object's shape, mass, COM and table friction and the grip force
//! per frame. It does not give the pads' friction, how much they resist turning, or
//! how soft they are: those are this module's own estimates, written down here and
//! nowhere else, so that the verifier stays independent of the planner's figures.

use serde::Serialize;

/// The uncertain figures of one simulation run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Model {
    /// Coulomb friction between a pad and the object. Silicone-rubber pads on wood or
    /// painted surfaces measure 0.8-1.2 in published tests of similar elastomers.
    pub pad_friction: f64,
    /// Scales the pads' torsional (soft-finger) resistance computed from the contact
    /// patch: 1 is uniform pressure over the patch; 0.5 a point-like contact, 3 a
    /// stiff strip, capped where all the pressure would sit at the patch's rim.
    pub torsion_scale: f64,
    /// Scales every frame's grip force (the controller's force is ±25 % off).
    pub force_scale: f64,
    /// Scales the replay's object–table friction.
    pub table_friction_scale: f64,
    /// Scales the replay's object mass.
    pub mass_scale: f64,
    /// How far a pad's rubber yields into the object, m: pad grid points whose gap to
    /// the object is within this depth of the first touch carry pressure. 0.5 mm is
    /// the 2F-85's 4 mm-thick silicone pad compressed ~12 % under a 20-235 N grip.
    pub pad_compliance: f64,
    /// The pad's thickness behind its face, m: the official URDF's inner_finger_pad
    /// is 6.35 mm thick.
    pub pad_thickness: f64,
    /// Simulation timestep, s. At the plans' TCP speeds (≤ 0.25 m/s) one step moves
    /// a pad ≤ 0.5 mm, a tenth of its thickness, and the stiffest motion (a 0.3 kg
    /// object on friction motors at 235 N) is resolved by the implicit joint solver;
    /// halving it changes the final poses of the built-in plans by < 1 mm.
    pub dt: f64,
}

impl Default for Model {
    fn default() -> Self {
        Model {
            pad_friction: 0.9,
            torsion_scale: 1.0,
            force_scale: 1.0,
            table_friction_scale: 1.0,
            mass_scale: 1.0,
            pad_compliance: 0.0005,
            pad_thickness: 0.00635,
            dt: 1.0 / 500.0,
        }
    }
}

/// One corner of the uncertainty box: the five factors of [`Model`] that `--sweep`
/// moves, each at its low or high end.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Corner {
    pub pad_friction: f64,
    pub torsion: f64,
    pub force: f64,
    pub table_friction: f64,
    pub mass: f64,
}

/// The ranges of the sweep: pad friction ×0.7–1.3, pad torsion ×0.5–3 (point against
/// strip contact), grip force ±25 %, table friction ±30 %, mass ±10 %.
pub const RANGES: [[f64; 2]; 5] = [[0.7, 1.3], [0.5, 3.0], [0.75, 1.25], [0.7, 1.3], [0.9, 1.1]];

impl Corner {
    /// All 2⁵ = 32 corners.
    pub fn all() -> Vec<Corner> {
        (0..32u32)
            .map(|bits| {
                let pick = |k: usize| RANGES[k][((bits >> k) & 1) as usize];
                Corner {
                    pad_friction: pick(0),
                    torsion: pick(1),
                    force: pick(2),
                    table_friction: pick(3),
                    mass: pick(4),
                }
            })
            .collect()
    }

    /// `nominal` moved to this corner.
    pub fn apply(&self, nominal: &Model) -> Model {
        Model {
            pad_friction: nominal.pad_friction * self.pad_friction,
            torsion_scale: nominal.torsion_scale * self.torsion,
            force_scale: nominal.force_scale * self.force,
            table_friction_scale: nominal.table_friction_scale * self.table_friction,
            mass_scale: nominal.mass_scale * self.mass,
            ..*nominal
        }
    }
}

impl std::fmt::Display for Corner {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "pad friction ×{}, pad torsion ×{}, grip force ×{}, table friction ×{}, mass ×{}",
            self.pad_friction, self.torsion, self.force, self.table_friction, self.mass
        )
    }
}
