//! `--sweep`: the replay at every corner of the uncertainty box of [`crate::model`],
//! in parallel. A plan is robust when it passes at all of them.

use rayon::prelude::*;
use serde::Serialize;

use crate::VerifyError;
use crate::model::{Corner, Model};
use crate::replay::Replay;
use crate::run::{Outcome, simulate};

#[derive(Debug, Clone, Serialize)]
pub struct CornerOutcome {
    pub corner: Corner,
    pub outcome: Outcome,
}

#[derive(Debug, Clone, Serialize)]
pub struct Sweep {
    pub corners: Vec<CornerOutcome>,
    /// Index into `corners` of the worst: the earliest failure, else the largest final
    /// position error.
    pub worst: usize,
}

impl Sweep {
    pub fn robust(&self) -> bool {
        self.corners.iter().all(|c| c.outcome.passed())
    }

    pub fn failed(&self) -> usize {
        self.corners.iter().filter(|c| !c.outcome.passed()).count()
    }

    pub fn worst(&self) -> &CornerOutcome {
        &self.corners[self.worst]
    }
}

pub fn sweep(replay: &Replay, nominal: &Model) -> Result<Sweep, VerifyError> {
    let corners = Corner::all()
        .into_par_iter()
        .map(|corner| {
            simulate(replay, &corner.apply(nominal)).map(|outcome| CornerOutcome { corner, outcome })
        })
        .collect::<Result<Vec<_>, _>>()?;
    let badness = |c: &CornerOutcome| match &c.outcome.failure {
        Some(f) => (0, -f.t),
        None => (1, -c.outcome.final_error.map_or(0.0, |e| e[0])),
    };
    let worst = (0..corners.len())
        .min_by(|&a, &b| badness(&corners[a]).partial_cmp(&badness(&corners[b])).unwrap())
        .unwrap_or(0);
    Ok(Sweep { corners, worst })
}
