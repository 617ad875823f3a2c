//! `repose-server demo`, the main job: a server on loopback with the built-in
//! cells (peer mode, no router, cache under `OUT/cache`; the UR5 with its
//! duck-board only), the paper's four scenarios planned on the UR3 and one
//! duck-board task beyond the UR3's reach on the UR5, each through the thin
//! client over Zenoh; a summary table, the replays, URScripts, pictures and
//! viewer pages written under `OUT/plans/`, then a clean shutdown.

use std::path::Path;
use std::time::Instant;

use anyhow::{Context, Result};
use repose_proto::PlanRequest;

use crate::serve::ServeSettings;

/// The paper's four experiments, in its order.
pub const PAPER_SCENARIOS: [&str; 4] =
    ["stick-one-transition", "stick-two-transitions", "stick-slide-regrasp-droop", "duckboard-slide-droop"];

/// A free loopback TCP port for this run (so a demo never collides with a
/// server already listening on the default port).
pub fn free_endpoint() -> Result<String> {
    let port = std::net::TcpListener::bind("127.0.0.1:0")?.local_addr()?.port();
    Ok(format!("tcp/127.0.0.1:{port}"))
}

/// The main job's duck-board task for the UR5 cell: lying 0.60 m out in front,
/// to propped on its end 0.58 m out on the left (seed 1's task 1 of
/// `repose-server capability --cell ur5-2f85 --object duckboard`). Beyond the
/// UR3's reach: the job asks the UR3 too and prints its typed answer.
fn ur5_duckboard_task() -> PlanRequest {
    let start = repose_proto::Pose {
        p: [0.6015264734812468, -0.04098028667747478, 0.165],
        q: [0.6582212539074069, -0.6582212539074068, 0.25835011303376854, -0.2583501130337686],
    };
    let goal = repose_proto::Pose {
        p: [0.5822935816973166, 0.34129099114416867, 0.3194297634593276],
        q: [0.6939495016324967, -0.6782978406335183, -0.19977997745496448, -0.1357721959165779],
    };
    PlanRequest::new("duckboard", start, goal, repose_proto::Mode::Combined)
}

/// The UR5 row's name (its files under `plans/` too).
const UR5_TASK: &str = "ur5-duckboard-far";

pub async fn run(out: &Path) -> Result<()> {
    let t0 = Instant::now();
    let settings = ServeSettings {
        listen: free_endpoint()?,
        cache: out.join("cache"),
        objects: vec!["stick".into(), "duckboard".into()],
        ..Default::default()
    };
    // The UR5 cell beside it on the same session, for its one task: the board only.
    let settings5 = ServeSettings { objects: vec!["duckboard".into()], ..settings.clone() };
    println!(
        "starting a server for the built-in cells ur3-2f85 and ur5-2f85 on {} (cache {})",
        settings.listen,
        settings.cache.display()
    );
    let session = zenoh::open(crate::serve::zenoh_config(&settings)?)
        .await
        .map_err(|e| anyhow::anyhow!("zenoh: {e}"))?;
    let ur5 = repose_planner::Cell::builtin_named("ur5-2f85").context("the built-in UR5 cell")?;
    let servers = crate::serve::start_all(
        &session,
        vec![(repose_planner::Cell::builtin(), settings.clone()), (ur5, settings5)],
    )
    .await?;
    println!("  ready in {:.1} s", t0.elapsed().as_secs_f64());
    let client = repose_client::Client::connect(&settings.listen, servers[0].cell.name()).await?;
    let client5 = repose_client::Client::connect(&settings.listen, servers[1].cell.name()).await?;
    let dir = out.join("plans");
    println!();
    println!(
        "| scenario | sequence | regrasps | droop runs | points | motion | margin (criterion) | plan (server) | round trip | physics (nominal) | robust (corners passed) |"
    );
    println!("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |");
    let mut failures = 0;
    let mut notes = Vec::new();
    for name in PAPER_SCENARIOS {
        let mut request = PlanRequest::scenario(name);
        request.options.pictures = true;
        failures += usize::from(!plan_row(&client, name, &request, &dir, &mut notes).await?);
    }
    let mut far = ur5_duckboard_task();
    far.options.pictures = true;
    failures += usize::from(!plan_row(&client5, UR5_TASK, &far, &dir, &mut notes).await?);
    far.options.motion = false;
    match client.plan(&far).await {
        Ok(_) => notes.push(format!("{UR5_TASK}: the UR3 plans it too")),
        Err(e) => notes.push(format!("{UR5_TASK} on the UR3 cell: {e}")),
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
    client5.close().await?;
    crate::serve::shutdown_all(servers).await?;
    println!(
        "done in {:.1} s ({failures} of {} plans missing)",
        t0.elapsed().as_secs_f64(),
        PAPER_SCENARIOS.len() + 1
    );
    Ok(())
}

/// Plans `request` through `client`, prints its table row and writes its files
/// under `dir` (replay, URScript, pictures, viewer page): whether it planned.
async fn plan_row(
    client: &repose_client::Client,
    name: &str,
    request: &PlanRequest,
    dir: &Path,
    notes: &mut Vec<String>,
) -> Result<bool> {
    let t = Instant::now();
    let mut request = request.clone();
    request.options.viewer = true;
    let p = match client.plan(&request).await {
        Ok(p) => p,
        Err(e) => {
            println!("| {name} | **failed**: {e} | | | | | | | {:.0} ms |", t.elapsed().as_secs_f64() * 1e3);
            return Ok(false);
        }
    };
    let rtt = t.elapsed().as_secs_f64() * 1e3;
    let (nominal, robust) = verify(&p.replay_json, name, notes);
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
    let write = |ext: &str, bytes: &[u8]| {
        repose_planner::codec::write_atomic(&dir.join(format!("{name}.{ext}")), bytes)
    };
    write("replay.json", p.replay_json.as_bytes())?;
    write("script", p.urscript.as_bytes())?;
    repose_tools::plan::write_pictures(dir, name, &p.storyboard_svg, &p.graph_svg)?;
    write("html", p.viewer_html.as_bytes())?;
    Ok(true)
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
