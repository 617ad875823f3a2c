//! One `repose-server` process serving two cells, the UR3 and the UR5 (the
//! built-in ones), on one Zenoh session: every key per cell, each cell its own
//! ROS 2 node; a stick 0.68 m out is beyond the UR3 (a typed `StartUnreachable`)
//! and planned by the UR5, whose replay names its own arm; a pose both reach is
//! planned by both, each with its own joints. The two cells share one grasp
//! database per object (one file in the cache, one digest, which depends on the
//! gripper and not the arm). Bad `--cell` and `--object` values are refused at
//! start with the reason.

use std::process::Command;
use std::time::Duration;

use repose_client::blocking::Client;
use repose_client::{ClientError, zenoh};
use repose_proto::{Mode, PlanError, PlanRequest, Pose};
use repose_tests::server::Server;
use serde_json::Value;

fn yaw(x: f64, y: f64, deg: f64) -> Pose {
    let h = deg.to_radians() / 2.0;
    Pose { p: [x, y, 0.016], q: [h.cos(), 0.0, 0.0, h.sin()] }
}

#[test]
fn one_server_serves_the_ur3_and_the_ur5() {
    let cache = std::env::temp_dir().join(format!("repose-cells-{}", std::process::id()));
    std::fs::remove_dir_all(&cache).ok();
    repose_tests::server::warm_cache(&cache, &["stick"]);
    let ur5 = repose_planner::Cell::builtin_named("ur5-2f85").unwrap();
    repose_tests::server::warm_cache_of(&cache, &ur5, &["stick"]);
    let (server, startup) =
        Server::start_with(&cache, &["stick"], &[], &["--cell", "ur3-2f85", "--cell", "ur5-2f85"]);
    assert!(startup.iter().any(|l| l.contains("serving cells ur3-2f85, ur5-2f85")), "{startup:?}");

    // One grasp database for both cells: the digest leaves the arm out, and the
    // cache holds one file, by gripper and object.
    let (cell3, cell5) =
        (repose_planner::Cell::builtin(), repose_planner::Cell::builtin_named("ur5-2f85").unwrap());
    let settings = repose_planner::grasp::AnnotationSettings::default();
    let digest = |c: &repose_planner::Cell| repose_planner::grasp::db::digest(c, "stick", &settings).unwrap();
    assert_eq!(digest(&cell3), digest(&cell5));
    assert_ne!(cell3.urdf_text, cell5.urdf_text);
    let files: Vec<String> = std::fs::read_dir(cache.join("grasps"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".grasps"))
        .collect();
    assert_eq!(files, ["robotiq-2f85.stick.own.grasps"], "one database for the two cells");

    let ur3 = Client::connect(&server.endpoint, "ur3-2f85").unwrap();
    let ur5 = Client::connect(&server.endpoint, "ur5-2f85").unwrap();
    let mut graphs = Vec::new();
    for (client, cell) in [(&ur3, "ur3-2f85"), (&ur5, "ur5-2f85")] {
        let list = client.objects().unwrap();
        assert_eq!(list.cell, cell);
        let stick = list.objects.iter().find(|o| o.name == "stick").unwrap();
        assert!(stick.graph.is_some(), "{cell}: the stick's graph is ready");
        assert_eq!(stick.grasps, ur3.grasps("robotiq-2f85", "stick").unwrap().grasps);
        graphs.push(stick.graph.clone());
    }
    assert_ne!(graphs[0], graphs[1], "graphs stay per cell");

    // Beyond the UR3, within the UR5.
    let mut far = PlanRequest::new("stick", yaw(0.68, -0.05, 90.0), yaw(0.60, 0.25, 0.0), Mode::Combined);
    far.options.motion = true;
    match ur3.plan(&far) {
        Err(ClientError::Plan(PlanError::StartUnreachable(why))) => assert!(why.contains("beyond"), "{why}"),
        other => panic!("the UR3 cannot reach 0.68 m: {other:?}"),
    }
    let plan = ur5.plan(&far).unwrap();
    let replay: Value = serde_json::from_str(&plan.replay_json).unwrap();
    assert_eq!(replay["robot"]["name"], "ur5");
    assert!(plan.points > 10);

    // Within both: two plans, two arms.
    let near = PlanRequest::new("stick", yaw(0.45, -0.10, 90.0), yaw(0.40, 0.20, 0.0), Mode::Combined);
    let (a, b) = (ur3.plan(&near).unwrap(), ur5.plan(&near).unwrap());
    let first =
        |p: &repose_proto::PlanResult| p.joint_trajectory.as_ref().unwrap().points[0].positions.clone();
    assert_ne!(first(&a), first(&b), "each cell plans with its own arm");
    let end = |p: &repose_proto::PlanResult| p.critical.last().unwrap().object.p;
    for (x, y) in end(&a).iter().zip(end(&b)) {
        assert!((x - y).abs() < 2e-3, "both end at the goal");
    }

    // Two ROS 2 nodes on the one session, each with its own ids.
    let rt = tokio::runtime::Builder::new_multi_thread().worker_threads(1).enable_all().build().unwrap();
    let nodes = rt.block_on(async {
        let session = zenoh::open(repose_client::client_config(&server.endpoint).unwrap()).await.unwrap();
        let replies =
            session.liveliness().get("@ros2_lv/0/**").timeout(Duration::from_secs(5)).await.unwrap();
        let mut nodes = Vec::new();
        while let Ok(r) = replies.recv_async().await {
            let key = r.result().unwrap().key_expr().as_str().to_string();
            let parts: Vec<&str> = key.split('/').collect();
            if parts[5] == "NN" {
                nodes.push((parts[3].to_string(), parts[8].to_string()));
            }
        }
        session.close().await.unwrap();
        nodes.sort();
        nodes
    });
    assert_eq!(nodes, [("0".to_string(), "ur3_2f85".to_string()), ("3".to_string(), "ur5_2f85".to_string())]);
    // The CLI lists per cell: every served cell unless `--cell` picks one.
    let cli = |args: &[&str]| {
        let out = Command::new(repose_tests::server_binary().with_file_name("repose"))
            .args(["--connect", &server.endpoint])
            .args(args)
            .output()
            .unwrap();
        assert!(out.status.success(), "repose {args:?}: {}", String::from_utf8_lossy(&out.stderr));
        String::from_utf8(out.stdout).unwrap()
    };
    let objects = cli(&["objects"]);
    let n = ur3.grasps("robotiq-2f85", "stick").unwrap().grasps;
    for cell in ["ur3-2f85", "ur5-2f85"] {
        assert!(objects.contains(&format!("{cell} / stick: {n} grasps (own), graph ")), "{objects}");
    }
    assert!(!cli(&["objects", "--cell", "ur5-2f85"]).contains("ur3-2f85"));
    let servers = cli(&["servers"]);
    let lines: Vec<&str> = servers.lines().collect();
    assert_eq!(lines.len(), 4, "a heading and one server per cell: {servers}");
    for (k, cell) in [(0, "ur3-2f85"), (2, "ur5-2f85")] {
        assert_eq!(lines[k], format!("{cell}:"), "{servers}");
        assert!(
            lines[k + 1].starts_with(&format!("  {cell}-")) && lines[k + 1].contains("workers 2"),
            "{servers}"
        );
    }
    drop((ur3, ur5));
    server.stop();

    // Refused at start, with the reason.
    for (args, why) in [
        (&["--cell", "ur7-2f85"][..], "nor a built-in cell (ur3-2f85, ur5-2f85)"),
        (&["--cell", "ur3-2f85", "--cell", "ur3-2f85"][..], "given twice"),
        (&["--cell", "ur3-2f85", "--object", "piano"][..], "--object piano: no served cell"),
    ] {
        let out = Command::new(repose_tests::server_binary())
            .args(["serve", "--listen", "tcp/127.0.0.1:0", "--cache"])
            .arg(&cache)
            .args(args)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success() && err.contains(why), "{args:?}: {err}");
    }
    std::fs::remove_dir_all(&cache).ok();
}
