//! `repose-server verify`: a replay through the independent physics check of
//! `repose-verify`. Exit 0 when every file passes, 1 when one fails, 2 when one cannot
//! be read (a typed error naming the field). The last line is the verdict.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;
use repose_verify::{Corner, Model, Replay, Report, VerifyError};

#[derive(Args)]
pub struct VerifyArgs {
    /// `repose-replay/1` files.
    #[arg(required = true)]
    files: Vec<PathBuf>,
    /// Also replay at the 32 corners of the uncertain figures (pad friction ×0.7/1.3,
    /// pad torsion ×0.5/3, grip force ±25 %, table friction ±30 %, mass ±10 %).
    #[arg(long)]
    sweep: bool,
    /// Print the full report as JSON (one document per file) before the verdict.
    #[arg(long)]
    json: bool,
    /// Write the JSON report to this file (of the last file given).
    #[arg(long)]
    report: Option<PathBuf>,
    /// Pad–object friction coefficient (the verifier's own estimate by default).
    #[arg(long, default_value_t = Model::default().pad_friction)]
    pad_friction: f64,
    /// Simulation timestep, seconds.
    #[arg(long, default_value_t = Model::default().dt)]
    dt: f64,
    /// Replay at one corner of the sweep instead of the nominal figures: its five
    /// factors, as `--sweep` prints them (pad friction, pad torsion, grip force,
    /// table friction, mass), e.g. `0.7,0.5,0.75,1.3,0.9`. With `TRACE=1` the run
    /// prints the in-hand turn at every frame.
    #[arg(long, value_parser = parse_corner)]
    corner: Option<Corner>,
}

fn parse_corner(text: &str) -> Result<Corner, String> {
    let f: Vec<f64> = text
        .split(',')
        .map(|t| t.trim().parse::<f64>().map_err(|e| format!("{t:?}: {e}")))
        .collect::<Result<_, _>>()?;
    match f[..] {
        [pad_friction, torsion, force, table_friction, mass]
            if f.iter().all(|x| x.is_finite() && *x > 0.0) =>
        {
            Ok(Corner { pad_friction, torsion, force, table_friction, mass })
        }
        _ => Err(format!("five positive factors, comma-separated, not {text:?}")),
    }
}

pub fn run(args: &VerifyArgs) -> ExitCode {
    let mut model = Model { pad_friction: args.pad_friction, dt: args.dt, ..Model::default() };
    if let Some(corner) = &args.corner {
        model = corner.apply(&model);
    }
    let mut code = ExitCode::SUCCESS;
    let mut verdicts = Vec::new();
    for file in &args.files {
        match verify_file(file, &model, args) {
            Ok(report) => {
                if !report.passed() && code == ExitCode::SUCCESS {
                    code = ExitCode::from(1);
                }
                verdicts.push(format!("{}: {}", file.display(), report.verdict()));
            }
            Err(e) => {
                code = ExitCode::from(2);
                verdicts.push(format!("{}: error: {e}", file.display()));
            }
        }
    }
    for line in verdicts {
        println!("{line}");
    }
    code
}

fn verify_file(file: &std::path::Path, model: &Model, args: &VerifyArgs) -> Result<Report, VerifyError> {
    let replay = Replay::load(file)?;
    let report = Report::make(&replay, model, args.sweep)?;
    let json = || serde_json::to_string_pretty(&report).expect("a report serialises");
    if args.json {
        println!("{}", json());
    }
    if let Some(path) = &args.report {
        repose_planner::codec::write_atomic(path, json().as_bytes()).map_err(|e| VerifyError::Io {
            path: path.clone(),
            source: std::io::Error::other(e.to_string()),
        })?;
    }
    Ok(report)
}

/// The physics check a server runs before answering a plan (`verify` in a
/// request, `serve --verify`): `trajectory` exported as a replay and simulated at
/// the nominal figures. A failure names its frame, for the planner to re-search
/// around the edge whose motion holds it ([`repose_planner::Planner::plan_checked`]).
pub fn physics_check(
    cell: &repose_planner::Cell,
    object: &str,
    trajectory: &repose_planner::motion::Trajectory,
) -> Result<(), (usize, String)> {
    let internal = |e: String| (0, format!("cannot verify: {e}"));
    let replay = repose_planner::export::replay::Replay::new(cell, object, trajectory)
        .map_err(|e| internal(e.to_string()))?;
    let json = serde_json::to_string(&replay).map_err(|e| internal(e.to_string()))?;
    let replay = Replay::parse(&json).map_err(|e| internal(e.to_string()))?;
    let outcome = repose_verify::simulate(&replay, &Model::default()).map_err(|e| internal(e.to_string()))?;
    match outcome.failure {
        None => Ok(()),
        Some(f) => Err((f.frame, format!("physics replay: {f}"))),
    }
}
