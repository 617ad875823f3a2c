//! `repose-server demo`, the main job: a server on loopback with the built-in cell
//! (peer mode, no router, cache under `OUT/cache`), the paper's four scenarios
//! planned through the thin client over Zenoh, a summary table, the replays and
//! URScripts written under `OUT/plans/`, then a clean shutdown.

use std::path::Path;
use std::time::Instant;

use anyhow::Result;
use repose_proto::PlanRequest;

use crate::serve::{ServeSettings, Server};

/// The paper's four experiments, in its order.
pub const PAPER_SCENARIOS: [&str; 4] =
    ["stick-one-transition", "stick-two-transitions", "stick-slide-regrasp-droop", "duckboard-slide-droop"];

/// A free loopback TCP port for this run (so a demo never collides with a
/// server already listening on the default port).
pub fn free_endpoint() -> Result<String> {
    let port = std::net::TcpListener::bind("127.0.0.1:0")?.local_addr()?.port();
    Ok(format!("tcp/127.0.0.1:{port}"))
}

pub async fn run(out: &Path) -> Result<()> {
    let t0 = Instant::now();
    let settings = ServeSettings {
        listen: free_endpoint()?,
        cache: out.join("cache"),
        objects: vec!["stick".into(), "duckboard".into()],
        ..Default::default()
    };
    println!(
        "starting a server for the built-in cell on {} (cache {})",
        settings.listen,
        settings.cache.display()
    );
    let server = Server::start(repose_planner::Cell::builtin(), &settings).await?;
    println!("  ready in {:.1} s", t0.elapsed().as_secs_f64());
    let client = repose_client::Client::connect(&settings.listen, server.cell.name()).await?;
    let dir = out.join("plans");
    println!();
    println!(
        "| scenario | sequence | regrasps | droop runs | points | motion | margin (criterion) | plan (server) | round trip | physics (nominal) | robust (corners passed) |"
    );
    println!("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |");
    let mut failures = 0;
    let mut notes = Vec::new();
    for name in PAPER_SCENARIOS {
        let t = Instant::now();
        let mut request = PlanRequest::scenario(name);
        request.options.pictures = true;
        request.options.viewer = true;
        match client.plan(&request).await {
            Ok(p) => {
                let rtt = t.elapsed().as_secs_f64() * 1e3;
                let (nominal, robust) = verify(&p.replay_json, name, &mut notes);
                println!(
                    "| {name} | {} | {} | {} | {} | {:.1} s | {:.2} ({}) | {:.0} ms | {:.0} ms | {nominal} | {robust} |",
                    p.primitives.join(", "),
                    p.regrasps,
                    p.droop_runs,
                    p.points,
                    p.duration_s,
                    p.robustness.margin,
                    p.robustness.criterion,
                    p.stats.total_ms,
                    rtt
                );
                repose_planner::codec::write_atomic(
                    &dir.join(format!("{name}.replay.json")),
                    p.replay_json.as_bytes(),
                )?;
                repose_planner::codec::write_atomic(
                    &dir.join(format!("{name}.script")),
                    p.urscript.as_bytes(),
                )?;
                repose_tools::plan::write_pictures(&dir, name, &p.storyboard_svg, &p.graph_svg)?;
                repose_planner::codec::write_atomic(
                    &dir.join(format!("{name}.html")),
                    p.viewer_html.as_bytes(),
                )?;
            }
            Err(e) => {
                failures += 1;
                println!(
                    "| {name} | **failed**: {e} | | | | | | | {:.0} ms |",
                    t.elapsed().as_secs_f64() * 1e3
                );
            }
        }
    }
    println!();
    for note in notes {
        println!("- {note}");
    }
    println!(
        "(physics: each replay in rapier3d by `repose-server verify`, at the nominal figures and at the 32 \
         corners of pad friction ×0.7/1.3, pad torsion ×0.5/3, grip force ±25 %, table friction ±30 %, mass ±10 %)"
    );
    println!();
    println!(
        "wrote the replays, URScripts, 3D viewer pages (.html, open offline in a browser) and pictures (storyboard, graph; SVG and PNG) to {}",
        dir.display()
    );
    client.close().await?;
    server.shutdown().await?;
    println!(
        "done in {:.1} s ({failures} of {} scenarios without a plan)",
        t0.elapsed().as_secs_f64(),
        PAPER_SCENARIOS.len()
    );
    Ok(())
}

/// The independent physics check of a plan: the nominal verdict and the sweep's
/// count, with the first failures as notes under the table.
fn verify(replay_json: &str, name: &str, notes: &mut Vec<String>) -> (String, String) {
    let report = repose_verify::Replay::parse(replay_json)
        .and_then(|replay| repose_verify::Report::make(&replay, &repose_verify::Model::default(), true));
    let report = match report {
        Ok(report) => report,
        Err(e) => return (format!("error: {e}"), String::new()),
    };
    let nominal = match &report.nominal.failure {
        None => "pass".to_string(),
        Some(f) => {
            notes.push(format!("{name}, nominal: {f}"));
            format!("FAIL at frame {} ({})", f.frame, f.primitive)
        }
    };
    let sweep = report.sweep.as_ref().expect("swept");
    let passed = sweep.corners.len() - sweep.failed();
    if let Some(f) = &sweep.worst().outcome.failure {
        notes.push(format!("{name}, worst corner ({}): {f}", sweep.worst().corner));
    }
    (nominal, format!("{passed}/{}", sweep.corners.len()))
}
