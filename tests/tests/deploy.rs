//! The deployment of `deploy/` on loopback, for real: the `zenohd` router users
//! run, started with `deploy/router.json5` (TLS with mutual authentication,
//! access control by certificate common name); two `repose-server` processes in
//! client mode behind it with `deploy/server.json5`; thin clients through it with
//! `deploy/client.json5`. The certificates come from `deploy/tls/make-certs.sh`.
//!
//! Checked: both servers serve both built-in cells (the UR3 and the UR5); the
//! second fetches each cell's graph from the first through the router; plan
//! queries are shared between the two and each computed once; a client plans on
//! either cell; a client with the client certificate cannot write a grasp
//! database (the router refuses it and nothing changes); the admin certificate's
//! write is validated and rebuilds the graphs of every cell with that gripper on
//! both servers; a client with another
//! certificate of the same CA connects but gets no answer (the ACL); one without
//! a certificate cannot connect (mTLS).
//!
//! `zenohd` is found through `REPOSE_ZENOHD`, then `PATH`, then `~/.cargo/bin`
//! (`.ci/run` installs it). Without it the router is a zenoh session opened in
//! this process from the same file, and a note says so, unless
//! `REPOSE_REQUIRE_ZENOHD=1` (set by `.ci/run`), which makes its absence a failure.

use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

use repose_client::{Client, ClientError, zenoh};
use repose_proto::PlanRequest;
use repose_tests::router::Router;
use repose_tests::server::Server;

/// A deploy/ configuration with its certificate paths pointed at `certs` and its
/// endpoint at `port`.
fn config_text(file: &str, certs: &Path, port: u16, cert: &str) -> String {
    let text = std::fs::read_to_string(repose_tests::workspace().join("deploy").join(file)).unwrap();
    assert!(text.contains("deploy/tls/out/") && text.contains("tls/127.0.0.1:7447"), "{file}");
    text.replace("deploy/tls/out/", &format!("{}/", certs.display()))
        .replace("tls/127.0.0.1:7447", &format!("tls/127.0.0.1:{port}"))
        .replace("/client.pem", &format!("/{cert}.pem"))
        .replace("/client.key", &format!("/{cert}.key"))
}

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port()
}

#[test]
fn two_servers_behind_zenohd_with_tls_and_access_control() {
    let dir = std::env::temp_dir().join(format!("repose-deploy-{}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    let certs = dir.join("certs");
    let made = Command::new("bash")
        .arg(repose_tests::workspace().join("deploy/tls/make-certs.sh"))
        .arg(&certs)
        .status()
        .unwrap();
    assert!(made.success());
    let port = free_port();
    let rt = tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build().unwrap();

    // The router, from deploy/router.json5 as it stands (paths and port aside).
    let router_config = dir.join("router.json5");
    std::fs::write(&router_config, config_text("router.json5", &certs, port, "client")).unwrap();
    let mut router = Router::start(&router_config, port, &rt);

    // Two servers behind it, from deploy/server.json5, each serving both cells
    // (the UR3 and the UR5); the second fetches the first's graphs, one per
    // cell, through the router instead of building them.
    let server_config = dir.join("server.json5");
    std::fs::write(&server_config, config_text("server.json5", &certs, port, "client")).unwrap();
    let endpoint = format!("tls/127.0.0.1:{port}");
    let cells = ["--cell", "ur3-2f85", "--cell", "ur5-2f85"];
    repose_tests::server::warm_cache(&dir.join("cache-a"), &["stick"]);
    let ur5 = repose_planner::Cell::builtin_named("ur5-2f85").unwrap();
    repose_tests::server::warm_cache_of(&dir.join("cache-a"), &ur5, &["stick"]);
    let start = |cache: &str| {
        Server::start_configured_with(&server_config, &dir.join(cache), &["stick"], &endpoint, &cells)
    };
    let (a, seen) = start("cache-a");
    for cell in ["ur3-2f85", "ur5-2f85"] {
        assert!(
            seen.iter().any(|l| l.contains(&format!("{cell}/stick: graph loaded from the cache"))),
            "{seen:?}"
        );
    }
    let (b, seen) = start("cache-b");
    for cell in ["ur3-2f85", "ur5-2f85"] {
        assert!(
            seen.iter().any(|l| l.contains(&format!("{cell}/stick: graph fetched from a peer"))),
            "{seen:?}"
        );
    }

    let client =
        |cert: &str| zenoh::Config::from_json5(&config_text("client.json5", &certs, port, cert)).unwrap();
    rt.block_on(async {
        // The client certificate: plans, lists, sees both servers' tokens.
        let c = Client::with_config(client("client"), "ur3-2f85").await.unwrap();
        let t = Instant::now();
        while c.server_status().await.unwrap().len() < 2 || c.servers().await.unwrap().len() < 2 {
            assert!(t.elapsed() < Duration::from_secs(20), "the client never saw both servers");
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
        let mut r = PlanRequest::scenario("stick-one-transition");
        r.options.motion = false;
        let (before, resent_before) = (c.server_status().await.unwrap(), c.resent());
        for _ in 0..60 {
            assert!(c.plan(&r).await.unwrap().primitives.len() >= 2);
        }
        let after = c.server_status().await.unwrap();
        // Matched by id: the two status replies may come in either order.
        let served: Vec<u64> = after
            .iter()
            .map(|a| a.served - before.iter().find(|b| b.id == a.id).map_or(0, |b| b.served))
            .collect();
        // Once each, but for a query the client asked again (its server's
        // liveliness token dropped, or no answer): that one may have been
        // computed by both. A broadcast would read 120.
        let (sum, resent) = (served.iter().sum::<u64>(), c.resent() - resent_before);
        assert!(
            (60..=60 + resent).contains(&sum) && resent <= 3,
            "each query computed once: {served:?}, asked again {resent}"
        );
        assert!(served.iter().all(|&s| s > 0), "both servers take a share: {served:?}");
        assert_eq!(c.objects().await.unwrap().objects.len(), 2);

        // Writes: a robot's put of a grasp database is refused by the router and
        // changes nothing; an admin's is validated and rebuilds the graph on both.
        let digests = |lists: Vec<repose_proto::ObjectList>| -> Vec<String> {
            let d = lists
                .into_iter()
                .map(|l| l.objects.into_iter().find(|o| o.name == "stick").and_then(|o| o.graph).unwrap());
            d.collect()
        };
        let c5 = Client::with_config(client("client"), "ur5-2f85").await.unwrap();
        let before = digests(c.listings().await.unwrap());
        let before5 = digests(c5.listings().await.unwrap());
        assert_eq!((before.len(), before5.len()), (2, 2), "both servers list both cells");
        assert_eq!(before[0], before[1], "the fetched graph is the built one");
        assert_eq!(before5[0], before5[1], "the UR5's too");
        assert_ne!(before[0], before5[0], "graphs stay per cell");
        let h = std::f64::consts::FRAC_PI_4;
        let (start, goal) = (
            repose_proto::Pose { p: [0.45, -0.10, 0.016], q: [h.cos(), 0.0, 0.0, h.sin()] },
            repose_proto::Pose { p: [0.40, 0.20, 0.016], q: [1.0, 0.0, 0.0, 0.0] },
        );
        let mut r5 = PlanRequest::new("stick", start, goal, repose_proto::Mode::Combined);
        r5.options.motion = false;
        assert!(c5.plan(&r5).await.unwrap().primitives.len() >= 2, "the UR5 plans through the router");
        let own = c.grasps("robotiq-2f85", "stick").await.unwrap();
        let mut db =
            repose_planner::grasp::db::GraspDb::from_bytes(&own.bytes, Path::new("got"), None).unwrap();
        // A quarter: the put rebuilds four graphs (two cells on two servers).
        db.grasps.truncate(db.grasps.len() / 4);
        let half = db.to_bytes().unwrap();
        let mut robot = Client::with_config(client("client"), "ur3-2f85").await.unwrap();
        robot.timeout = Duration::from_secs(3);
        match robot.put_grasps("robotiq-2f85", "stick", half.clone()).await {
            Err(ClientError::NoReply(..)) => {}
            other => panic!("a robot's write got {other:?}"),
        }
        robot.close().await.unwrap();
        assert_eq!(digests(c.listings().await.unwrap()), before, "the refused put changed nothing");
        let admin = Client::with_config(client("admin"), "ur3-2f85").await.unwrap();
        let put = admin.put_grasps("robotiq-2f85", "stick", half).await.unwrap();
        assert_eq!(put.grasps as usize, db.grasps.len());
        let rebuilt = digests(c.listings().await.unwrap());
        assert_eq!(rebuilt.len(), 2);
        assert!(rebuilt.iter().all(|d| !before.contains(d)), "the admin's put rebuilt both: {rebuilt:?}");
        // The one database serves every cell with its gripper: the UR5's graphs
        // are rebuilt from it on both servers too (the put's answer waits for the
        // first cell's replies only, so they are looked at until they change).
        let t = Instant::now();
        loop {
            let now = digests(c5.listings().await.unwrap());
            if now.len() == 2 && now.iter().all(|d| !before5.contains(d)) {
                assert_eq!(now[0], now[1], "both servers rebuilt the UR5's graph alike");
                break;
            }
            assert!(t.elapsed() < Duration::from_secs(240), "the UR5's graphs were not rebuilt: {now:?}");
            tokio::time::sleep(Duration::from_millis(500)).await;
        }
        c5.close().await.unwrap();
        admin.close().await.unwrap();
        c.close().await.unwrap();

        // Another certificate of the same CA: connected, but the ACL answers nothing.
        let mut intruder = Client::with_config(client("intruder"), "ur3-2f85").await.unwrap();
        intruder.timeout = Duration::from_secs(3);
        match intruder.objects().await {
            Err(ClientError::NoReply(..)) => {}
            other => panic!("the intruder got {other:?}"),
        }
        assert!(intruder.servers().await.unwrap().is_empty(), "no tokens for the intruder");
        intruder.close().await.unwrap();

        // No client certificate: mutual TLS refuses the connection.
        let text = config_text("client.json5", &certs, port, "client");
        let text: Vec<&str> = text
            .lines()
            .filter(|l| !l.contains("connect_certificate") && !l.contains("connect_private_key"))
            .collect();
        let bare = zenoh::Config::from_json5(&text.join("\n")).unwrap();
        assert!(Client::with_config(bare, "ur3-2f85").await.is_err(), "connected without a certificate");
    });

    a.stop();
    b.stop();
    router.stop(&rt);
    std::fs::remove_dir_all(&dir).ok();
}

/// The deployment files size their links as the library's own sessions do
/// (`repose_client::large_messages`): a router or a server left at Zenoh's two
/// queued batches would take a megabyte's reply at half the speed.
#[test]
fn deployment_links_sized_as_the_library() {
    let mut ours = zenoh::Config::default();
    repose_client::large_messages(&mut ours).unwrap();
    let defaults = zenoh::Config::default();
    for key in ["transport/link/tx/queue/size/data", "transport/link/rx/buffer_size"] {
        assert_ne!(ours.get_json(key).unwrap(), defaults.get_json(key).unwrap(), "{key} is Zenoh's default");
        for file in ["router.json5", "server.json5", "client.json5"] {
            let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../deploy").join(file);
            let c = zenoh::Config::from_file(&path).unwrap();
            assert_eq!(c.get_json(key).unwrap(), ours.get_json(key).unwrap(), "{file}: {key}");
        }
    }
}
