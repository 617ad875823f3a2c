//! `repose-server verify`: a replay through the independent physics check of
//! `repose-verify`. Exit 0 when every file passes, 1 when one fails, 2 when one cannot
//! be read (a typed error naming the field). The last line is the verdict.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;
use repose_verify::{Model, Replay, Report, VerifyError};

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
}

pub fn run(args: &VerifyArgs) -> ExitCode {
    let model = Model { pad_friction: args.pad_friction, dt: args.dt, ..Model::default() };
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
