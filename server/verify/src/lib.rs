//! Independent physics verification of `repose-replay/1` plans.
//!
//! A plan is replayed in rapier3d from the replay file alone: this crate shares no
//! mechanics, motion or geometry code with the planner (it does not depend on it), so
//! that a wrong planner cannot pass by agreeing with itself.
//!
//! The model ([`scene`], [`grasp`]):
//! * the table is a fixed box with the replay's object–table friction;
//! * the object is a dynamic body with the replay's shape, mass and COM;
//! * the hand is a kinematic body on the replay's TCP, interpolated between frames;
//! * while the hand is open, its two flat pads are kinematic boxes at the jaw width:
//!   they push whatever they meet, and pressing into the object fails the plan;
//! * a closed or soft grip is a friction joint between hand and object whose
//!   tangential, torsional and tilting capacities come from the pads' contact patch
//!   at the frame's grip force (see [`grasp`] for the equations). The arm itself is
//!   not simulated: its clearance is the planner's collision model's job.
//!
//! The checks ([`run`]): no fall off the table, no slip out of the grasp, no turn in
//! a closed grip, the table kept during slides and droops, no overlap deeper than
//! 1 cm, the object within 4 cm / 10° of the plan at every frame and 2 cm / 5° at the
//! end (a cylinder's roll about its axis ignored). [`sweep`] repeats the run at the
//! corners of the uncertain figures of [`model`].

pub mod grasp;
pub mod mesh;
pub mod model;
pub mod replay;
pub mod run;
pub mod scene;
pub mod sweep;

use std::path::PathBuf;

use serde::Serialize;

pub use model::{Corner, Model};
pub use replay::Replay;
pub use run::{Failure, Fault, Outcome, simulate};
pub use sweep::{Sweep, sweep};

/// Why a replay could not be verified at all (as opposed to failing verification).
#[derive(Debug, thiserror::Error)]
pub enum VerifyError {
    #[error("cannot read {}: {source}", path.display())]
    Io { path: PathBuf, source: std::io::Error },
    #[error("malformed replay: {field}: {reason}")]
    Malformed { field: String, reason: String },
}

/// A verification: the nominal run, and the sweep when asked for.
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    pub nominal: Outcome,
    pub sweep: Option<Sweep>,
}

impl Report {
    /// Verifies `replay` at the nominal model, and at every corner when `with_sweep`.
    pub fn make(replay: &Replay, nominal: &Model, with_sweep: bool) -> Result<Report, VerifyError> {
        let (nominal, sweep) = if with_sweep {
            let (a, b) = rayon::join(|| simulate(replay, nominal), || sweep(replay, nominal));
            (a?, Some(b?))
        } else {
            (simulate(replay, nominal)?, None)
        };
        Ok(Report { nominal, sweep })
    }

    /// Passed at the nominal figures (and at every corner, when swept).
    pub fn passed(&self) -> bool {
        self.nominal.passed() && self.sweep.as_ref().is_none_or(Sweep::robust)
    }

    /// One line: the verdict, with the first failing frame and its primitive.
    pub fn verdict(&self) -> String {
        let nominal = match &self.nominal.failure {
            Some(failure) => format!("FAIL at {failure}"),
            None => {
                let [p, a] = self.nominal.final_error.unwrap_or([0.0; 2]);
                format!("PASS: ends {:.1} mm / {a:.1}° off the plan", p * 1e3)
            }
        };
        match &self.sweep {
            None => nominal,
            Some(s) if s.robust() => format!("{nominal}; ROBUST at all {} corners", s.corners.len()),
            Some(s) => {
                let worst = s.worst();
                let why = worst.outcome.failure.as_ref().map(ToString::to_string).unwrap_or_default();
                format!(
                    "{nominal}; NOT ROBUST: {} of {} corners fail, worst ({}) at {why}",
                    s.failed(),
                    s.corners.len(),
                    worst.corner
                )
            }
        }
    }
}
