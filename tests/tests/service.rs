//! The planning service over real Zenoh sessions on loopback, against separate
//! `repose-server` processes: plan round trips of the paper's scenarios, one verified by
//! the physics replay before the answer; typed errors for
//! malformed bytes, NaN poses, an unknown object and an off-table start, a scenario
//! named by file path, each followed by a served query; 32 concurrent clients × 20
//! queries; a restart served from the disk cache; a second server fetching the graph
//! from the first; precompute of an object the server had not prepared, with progress
//! reports; a server killed (SIGKILL) while building, and a corrupt cache file, both
//! repaired at the next start; grasp database get / put / delete and invalidation.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;

use repose_client::{Client, ClientError};
use repose_planner::grasp::db::GraspDb;
use repose_proto::{Mode, PlanError, PlanRequest, Pose};
use repose_tests::server::Server;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("repose-service-{}-{name}", std::process::id()));
    std::fs::remove_dir_all(&d).ok();
    d
}

fn runtime() -> tokio::runtime::Runtime {
    tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build().unwrap()
}

fn stick_flat(x: f64, y: f64) -> Pose {
    // The stick lying along world x, its axis 16 mm over the table.
    Pose { p: [x, y, 0.016], q: [1.0, 0.0, 0.0, 0.0] }
}

#[test]
fn the_service_over_zenoh() {
    let rt = runtime();
    let cache_a = tmp("a");
    // The stick built cold (what this test is about), the duck-board from a warm cache.
    repose_tests::server::warm_cache(&cache_a, &["duckboard"]);
    let (a, startup) = Server::start(&cache_a, &["stick", "duckboard"], &[]);
    assert!(startup.iter().any(|l| l.contains("stick: graph built")), "{startup:?}");
    assert!(startup.iter().any(|l| l.contains("duckboard: graph loaded from the cache")), "{startup:?}");
    rt.block_on(async {
        let c = Client::connect(&a.endpoint, "ur3-2f85").await.unwrap();

        // The paper's scenarios: structure as the scenario files expect.
        for name in [
            "stick-one-transition",
            "stick-two-transitions",
            "stick-slide-regrasp-droop",
            "duckboard-slide-droop",
        ] {
            let p = c.plan(&PlanRequest::scenario(name)).await.unwrap_or_else(|e| panic!("{name}: {e}"));
            let s = repose_planner::scenario::Scenario::load(name).unwrap();
            assert_eq!(p.droop_runs as usize, s.expect.droop_runs, "{name}");
            assert!(
                p.points > 100
                    && p.replay_json.contains("repose-replay/1")
                    && p.urscript.contains("def repose_plan")
            );
            let replay: serde_json::Value = serde_json::from_str(&p.replay_json).unwrap();
            assert_eq!(replay["frames"].as_array().unwrap().len(), p.points as usize);
        }

        // Verified before answering: the server says so, and the replay it sent
        // passes the physics check here too.
        let mut r = PlanRequest::scenario("stick-one-transition");
        r.options.verify = true;
        let p = c.plan(&r).await.unwrap();
        assert!(p.stats.verified && p.stats.verify_ms > 0.0, "{:?}", p.stats);
        let replay = repose_verify::Replay::parse(&p.replay_json).unwrap();
        assert!(repose_verify::simulate(&replay, &repose_verify::Model::default()).unwrap().passed());

        // A plan that takes longer than the client's per-try patience is not a
        // lost one: the live server computing it is not asked again (it was, and
        // computed every long plan twice). The server's own count says so.
        {
            let mut patient = Client::connect(&a.endpoint, "ur3-2f85").await.unwrap();
            patient.per_try = std::time::Duration::from_millis(1);
            let served = |s: Vec<repose_proto::ServerStatus>| s.iter().map(|s| s.served).sum::<u64>();
            let before = served(c.server_status().await.unwrap());
            let t = std::time::Instant::now();
            patient.plan(&r).await.unwrap();
            let took = t.elapsed();
            let after = served(c.server_status().await.unwrap());
            assert!(took > std::time::Duration::from_millis(20), "a verified plan takes a while: {took:?}");
            assert_eq!(after - before, 1, "one plan in {took:?}, served {} times", after - before);
            patient.close().await.unwrap();
        }

        // Bad input: typed errors, and the next query is served.
        let good = {
            let mut r = PlanRequest::scenario("stick-one-transition");
            r.options.motion = false;
            r
        };
        let bad: Vec<(&str, Result<repose_proto::PlanReply, ClientError>)> = vec![
            ("malformed", c.plan_raw(vec![0xff, 0x00, 0x13, 0x37]).await),
            ("nan", {
                let mut r =
                    PlanRequest::new("stick", stick_flat(0.3, 0.0), stick_flat(0.3, 0.1), Mode::Combined);
                r.start.p[0] = f64::NAN;
                c.plan_raw(repose_proto::codec::encode(&r)).await
            }),
            ("unknown object", {
                let r = PlanRequest::new("chair", stick_flat(0.3, 0.0), stick_flat(0.3, 0.1), Mode::Combined);
                c.plan_raw(repose_proto::codec::encode(&r)).await
            }),
            ("off the table", {
                let r = PlanRequest::new(
                    "stick",
                    stick_flat(0.3, 0.0).with_z(0.5),
                    stick_flat(0.3, 0.1),
                    Mode::Combined,
                );
                c.plan_raw(repose_proto::codec::encode(&r)).await
            }),
            ("too steep", {
                // Propped at 80° on its −x end: beyond the bouquets' 75°.
                let (a, r, l) = (80f64.to_radians(), 0.016, 0.656);
                let z = l / 2.0 * a.sin() + r * a.cos();
                let goal = Pose { p: [0.35, 0.0, z], q: [(a / 2.0).cos(), 0.0, -(a / 2.0).sin(), 0.0] };
                let r = PlanRequest::new("stick", stick_flat(0.3, 0.0), goal, Mode::Combined);
                c.plan_raw(repose_proto::codec::encode(&r)).await
            }),
            ("out of reach", {
                // Along y at the table's far edge, 0.95 m from the base.
                let h = std::f64::consts::FRAC_1_SQRT_2;
                let far = Pose { p: [0.95, 0.0, 0.016], q: [h, 0.0, 0.0, h] };
                let r = PlanRequest::new("stick", far, far, Mode::Combined);
                c.plan_raw(repose_proto::codec::encode(&r)).await
            }),
            ("old version", {
                let mut r = good.clone();
                r.version = 0;
                c.plan_raw(repose_proto::codec::encode(&r)).await
            }),
            // Beyond the server's 1 MB request limit: refused before decoding.
            ("too large", c.plan_raw(vec![0u8; 2 << 20]).await),
            // A scenario is a built-in name: the server reads no file a client names.
            ("scenario file", {
                let dir = repose_tests::workspace().join("assets/scenarios/stick-one-transition.toml");
                let r = PlanRequest::scenario(dir.to_str().unwrap());
                c.plan_raw(repose_proto::codec::encode(&r)).await
            }),
        ];
        for (what, reply) in bad {
            let err = reply.unwrap().expect_err(what);
            let ok = match what {
                "malformed" | "nan" => matches!(err, PlanError::InvalidRequest(_)),
                "scenario file" => matches!(&err, PlanError::InvalidRequest(m) if m.contains("built-in")),
                "unknown object" => matches!(err, PlanError::UnknownObject(..)),
                "off the table" => matches!(err, PlanError::StartNotOnTable(_)),
                "too large" => matches!(err, PlanError::TooLarge { bytes, limit } if bytes == 2 << 20 && limit == 1 << 20),
                "too steep" => matches!(&err, PlanError::GoalOutOfRange(m) if m.contains("80°")),
                "out of reach" => {
                    matches!(&err, PlanError::StartUnreachable(m) if m.starts_with("start: 0 of") && m.contains("beyond the arm's reach"))
                }
                _ => matches!(
                    err,
                    PlanError::VersionMismatch { server: repose_proto::PROTOCOL_VERSION, request: 0 }
                ),
            };
            assert!(ok, "{what}: {err:?}");
            assert!(c.plan(&good).await.is_ok(), "served after {what}");
        }

        // A deadline that passes mid-search or mid-motion is answered at once
        // (the search reads the clock every 256 nodes, the motion level per
        // segment), and the worker is free for the next query.
        // The deadlines are fractions of the plan's own time here (the fastest of
        // three runs): a faster machine must not make the plan beat them.
        let mut fastest = f64::INFINITY;
        for _ in 0..3 {
            let p = c.plan(&PlanRequest::scenario("stick-slide-regrasp-droop")).await.unwrap();
            fastest = fastest.min(p.stats.total_ms);
        }
        for deadline_ms in [1, (fastest / 4.0) as u32, (fastest / 2.0) as u32] {
            let deadline_ms = deadline_ms.max(1);
            let mut r = PlanRequest::scenario("stick-slide-regrasp-droop");
            r.deadline_ms = deadline_ms;
            let t = std::time::Instant::now();
            let err = c.plan(&r).await.expect_err("the plan takes longer than its deadline");
            let late = t.elapsed().as_secs_f64() * 1e3 - deadline_ms as f64;
            assert!(matches!(err, ClientError::Plan(PlanError::DeadlineExceeded(d)) if d == deadline_ms), "{err:?}");
            // Late by the round trip (≈ 3.5 ms in the dev build, whose network stack
            // is unoptimised: `repose bench --task-only` p50 5.7 ms against 2.3 ms of
            // search) and by the planner's check granularity (every 256 search nodes,
            // 16 motion points, before each droop's force search).
            assert!(late <= 30.0, "answered {late:.1} ms past its {deadline_ms} ms deadline");
            assert!(c.plan(&good).await.is_ok(), "served after a deadline");
        }

        // 32 concurrent clients × 20 queries, every answer right.
        let expected = c.plan(&good).await.unwrap().primitives;
        let mut tasks = Vec::new();
        for _ in 0..32 {
            let (endpoint, good, expected) = (a.endpoint.clone(), good.clone(), expected.clone());
            tasks.push(tokio::spawn(async move {
                let c = Client::connect(&endpoint, "ur3-2f85").await.unwrap();
                for _ in 0..20 {
                    let p = c.plan(&good).await.unwrap();
                    assert_eq!(p.primitives, expected);
                }
                c.close().await.unwrap();
            }));
        }
        for t in tasks {
            t.await.unwrap();
        }

        // Grasp databases: get, put (validated; a changed database changes the
        // graph's digest), a tampered one refused, delete restores the own.
        let own = c.grasps("robotiq-2f85", "stick").await.unwrap();
        let digest_before = graph_digest(&c, "stick").await;
        let mut db = GraspDb::from_bytes(&own.bytes, Path::new("got"), None).unwrap();
        assert_eq!(db.grasps.len() as u32, own.grasps);
        db.grasps.truncate(db.grasps.len() / 2);
        let half = db.to_bytes().unwrap();
        let put = c.put_grasps("robotiq-2f85", "stick", half).await.unwrap();
        assert_eq!(put.grasps as usize, db.grasps.len());
        let list = c.objects().await.unwrap();
        let stick = list.objects.iter().find(|o| o.name == "stick").unwrap();
        assert!(stick.uploaded_grasps && stick.grasps == put.grasps);
        assert_ne!(stick.graph.as_deref(), Some(digest_before.as_str()), "the graph was rebuilt");
        db.grasps[0].width = 0.5; // beyond the 85 mm stroke
        match c.put_grasps("robotiq-2f85", "stick", db.to_bytes().unwrap()).await {
            Err(ClientError::Grasp(repose_proto::GraspError::Invalid(m))) => {
                assert!(m.contains("stroke"), "{m}")
            }
            other => panic!("tampered put: {other:?}"),
        }
        let back = c.delete_grasps("robotiq-2f85", "stick").await.unwrap();
        assert_eq!(back.grasps, own.grasps);
        assert_eq!(graph_digest(&c, "stick").await, digest_before);

        // Liveliness.
        assert_eq!(c.servers().await.unwrap().len(), 1);
        c.close().await.unwrap();
    });

    // A second server with an empty cache, peered with the first: it fetches.
    let cache_b = tmp("b");
    let (b, startup) = Server::start(&cache_b, &["stick"], &[&a.endpoint]);
    assert!(startup.iter().any(|l| l.contains("stick: graph fetched from a peer")), "{startup:?}");
    rt.block_on(async {
        let c = Client::connect(&b.endpoint, "ur3-2f85").await.unwrap();
        assert!(c.plan(&PlanRequest::scenario("stick-one-transition")).await.is_ok());
        assert_eq!(c.servers().await.unwrap().len(), 2, "both servers alive");

        // Precompute: B started with the stick only; the duck-board is made ready
        // on request (its graph fetched from A), with progress reported meanwhile.
        // Both servers of the cell answer, each for itself.
        let mut reports = Vec::new();
        let long = Duration::from_secs(300);
        let done = c.precompute(&["duckboard".to_string()], long, |p| reports.push(p)).await.unwrap();
        assert_eq!(done.len(), 2, "{done:?}");
        let by = |source: &str| {
            done.iter().find(|d| d.prepared[0].source == source).unwrap_or_else(|| panic!("{done:?}"))
        };
        let (fetched, current) = (by("fetched from a peer"), by("already current"));
        assert_ne!(fetched.server, current.server);
        let p = &fetched.prepared[0];
        assert_eq!(p.object, "duckboard");
        assert!(p.held_nodes > 1000 && p.edges > p.held_nodes, "{p:?}");
        assert_eq!(p.graph, current.prepared[0].graph, "the same graph on both servers");
        let stages: Vec<(&str, u32, u32)> = reports
            .iter()
            .filter(|r| r.server == fetched.server)
            .map(|r| (r.stage.as_str(), r.done, r.total))
            .collect();
        assert_eq!(stages, [("graph", 0, 1), ("ready", 1, 1)], "{reports:?}");
        // Again: already current everywhere. An unknown object: typed.
        let again = c.precompute(&[], long, |_| {}).await.unwrap();
        assert!(again.iter().all(|d| d.prepared.len() == 2), "{again:?}");
        assert!(again.iter().flat_map(|d| &d.prepared).all(|p| p.source == "already current"), "{again:?}");
        match c.precompute(&["anvil".to_string()], long, |_| {}).await {
            Err(ClientError::Plan(PlanError::UnknownObject(o, _))) => assert_eq!(o, "anvil"),
            other => panic!("precompute anvil: {other:?}"),
        }
        c.close().await.unwrap();
    });
    b.stop();

    // A restart serves from the disk cache without building.
    a.stop();
    let (a, startup) = Server::start(&cache_a, &["stick"], &[]);
    assert!(startup.iter().any(|l| l.contains("stick: graph loaded from the cache")), "{startup:?}");
    a.stop();

    // A corrupt cache file (flipped bytes) is detected and rebuilt, never trusted.
    let graphs: Vec<PathBuf> =
        std::fs::read_dir(cache_a.join("graphs")).unwrap().map(|e| e.unwrap().path()).collect();
    for g in &graphs {
        let mut bytes = std::fs::read(g).unwrap();
        let n = bytes.len();
        bytes[n / 2] ^= 0xff;
        std::fs::write(g, &bytes).unwrap();
    }
    let (a, startup) = Server::start(&cache_a, &["stick"], &[]);
    assert!(startup.iter().any(|l| l.contains("stick: graph built")), "{startup:?}");
    a.stop();

    // SIGKILL while the graph file is being written (its temporary file exists):
    // no half-written file is left under a final name, and the next start removes
    // the temporary, rebuilds and serves (atomic writes: temporary file, then rename).
    let cache_c = tmp("c");
    let mut cmd = Command::new(repose_tests::server_binary());
    let port = std::net::TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port();
    let mut child = cmd
        .args(["serve", "--object", "stick", "--listen", &format!("tcp/127.0.0.1:{port}"), "--cache"])
        .arg(&cache_c)
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    let temporaries = |dir: &Path| -> Vec<PathBuf> {
        std::fs::read_dir(dir)
            .into_iter()
            .flatten()
            .filter_map(|e| Some(e.ok()?.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "tmp"))
            .collect()
    };
    let graphs_c = cache_c.join("graphs");
    let deadline = std::time::Instant::now() + Duration::from_secs(300);
    while temporaries(&graphs_c).is_empty() {
        assert!(std::time::Instant::now() < deadline, "the server never started writing its graph");
        assert!(child.try_wait().unwrap().is_none(), "the server exited before writing its graph");
        std::thread::sleep(Duration::from_micros(200));
    }
    child.kill().unwrap(); // SIGKILL, mid-write
    child.wait().unwrap();
    assert!(!temporaries(&graphs_c).is_empty(), "killed mid-write: the temporary is there");
    for dir in ["graphs", "grasps"] {
        for e in std::fs::read_dir(cache_c.join(dir)).into_iter().flatten() {
            let p = e.unwrap().path();
            let name = p.file_name().unwrap().to_string_lossy().into_owned();
            // Whatever is there under a final name is whole: it loads and verifies.
            if name.ends_with(".graph") {
                repose_planner::graph::Graph::load(&p).unwrap();
            }
            if name.ends_with(".grasps") {
                GraspDb::load(&p, None).unwrap();
            }
        }
    }
    let (c_server, _) = Server::start(&cache_c, &["stick"], &[]);
    rt.block_on(async {
        let c = Client::connect(&c_server.endpoint, "ur3-2f85").await.unwrap();
        assert!(c.plan(&PlanRequest::scenario("stick-one-transition")).await.is_ok());
        c.close().await.unwrap();
    });
    c_server.stop();
    assert!(temporaries(&graphs_c).is_empty(), "the restart removed the dead writer's temporary");
    for d in [cache_a, cache_b, cache_c] {
        std::fs::remove_dir_all(d).ok();
    }
}

async fn graph_digest(c: &Client, object: &str) -> String {
    c.objects().await.unwrap().objects.into_iter().find(|o| o.name == object).unwrap().graph.unwrap()
}

trait WithZ {
    fn with_z(self, z: f64) -> Self;
}

impl WithZ for Pose {
    fn with_z(mut self, z: f64) -> Pose {
        self.p[2] = z;
        self
    }
}
