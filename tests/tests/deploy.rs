//! The deployment of `deploy/` on loopback, for real: a Zenoh router opened from
//! `deploy/router.json5` (TLS with mutual authentication, access control by
//! certificate common name), a `repose-server` process in client mode behind it
//! with `deploy/server.json5`, and thin clients with `deploy/client.json5`. The
//! certificates come from `deploy/tls/make-certs.sh`. A client with the client
//! certificate plans but cannot write a grasp database (the router refuses it and
//! nothing changes); the admin certificate's write is validated and rebuilds the
//! graph; a client with another certificate of the same CA connects but gets no
//! answer (the ACL); one without a certificate cannot connect (mTLS).

use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Duration;

use repose_client::{Client, ClientError, zenoh};
use repose_proto::PlanRequest;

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

/// A child process killed when dropped (a failed assertion must not leave a
/// server running).
struct Reaped(std::process::Child);

impl Drop for Reaped {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

#[test]
fn router_with_tls_and_access_control() {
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
    let router_config =
        zenoh::Config::from_json5(&config_text("router.json5", &certs, port, "client")).unwrap();
    let router = rt.block_on(async { zenoh::open(router_config).await }).unwrap();

    // The server behind it, from deploy/server.json5.
    let server_config = dir.join("server.json5");
    std::fs::write(&server_config, config_text("server.json5", &certs, port, "client")).unwrap();
    let mut child = Reaped(
        Command::new(repose_tests::server_binary())
            .args(["serve", "--object", "stick", "--zenoh-config"])
            .arg(&server_config)
            .arg("--cache")
            .arg(dir.join("cache"))
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    );
    let mut lines = BufReader::new(child.0.stdout.take().unwrap()).lines();
    let mut seen = Vec::new();
    loop {
        let line = lines.next().unwrap_or_else(|| panic!("server exited; saw {seen:?}")).unwrap();
        let done = line.contains("serving cell");
        seen.push(line);
        if done {
            break;
        }
    }

    let client =
        |cert: &str| zenoh::Config::from_json5(&config_text("client.json5", &certs, port, cert)).unwrap();
    rt.block_on(async {
        // The client certificate: plans, lists, sees the server's token.
        let c = Client::with_config(client("client"), "ur3-2f85").await.unwrap();
        let mut r = PlanRequest::scenario("stick-one-transition");
        r.options.motion = false;
        let p = c.plan(&r).await.unwrap();
        assert_eq!(p.droop_runs, 1);
        assert_eq!(c.objects().await.unwrap().objects.len(), 2);
        assert_eq!(c.servers().await.unwrap().len(), 1);

        // Writes: a robot's put of a grasp database is refused by the router and
        // changes nothing; an admin's is validated and rebuilds the graph.
        let digest = |list: repose_proto::ObjectList| {
            list.objects.into_iter().find(|o| o.name == "stick").and_then(|o| o.graph).unwrap()
        };
        let before = digest(c.objects().await.unwrap());
        let own = c.grasps("robotiq-2f85", "stick").await.unwrap();
        let mut db =
            repose_planner::grasp::db::GraspDb::from_bytes(&own.bytes, Path::new("got"), None).unwrap();
        db.grasps.truncate(db.grasps.len() / 2);
        let half = db.to_bytes().unwrap();
        let mut robot = Client::with_config(client("client"), "ur3-2f85").await.unwrap();
        robot.timeout = Duration::from_secs(3);
        match robot.put_grasps("robotiq-2f85", "stick", half.clone()).await {
            Err(ClientError::NoReply(..)) => {}
            other => panic!("a robot's write got {other:?}"),
        }
        robot.close().await.unwrap();
        assert_eq!(digest(c.objects().await.unwrap()), before, "the refused put changed nothing");
        let admin = Client::with_config(client("admin"), "ur3-2f85").await.unwrap();
        let put = admin.put_grasps("robotiq-2f85", "stick", half).await.unwrap();
        assert_eq!(put.grasps as usize, db.grasps.len());
        assert_ne!(digest(c.objects().await.unwrap()), before, "the admin's put rebuilt the graph");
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

    Command::new("kill").arg(child.0.id().to_string()).status().unwrap();
    assert!(child.0.wait().unwrap().success(), "graceful shutdown");
    rt.block_on(async { router.close().await }).unwrap();
    std::fs::remove_dir_all(&dir).ok();
}
