//! `repose bench --requests FILE` over seeded random tasks written by
//! `repose-server capability --export-requests FILE`: the poses a user would send,
//! not a scenario's. The exported poses are held to the table by the test's own
//! geometry (the stick's lowest rim point on the table top, the start flat, the
//! goal flat or tilted 15–60°), the file to the checked-in request schema, and the
//! bench's count of answers to the requests sent: every one a plan or a typed
//! planning answer, none a rejection of the pose itself.

use std::process::Command;

use repose_planner::math::{Vec3, iso_from_wire};
use repose_proto::PlanRequest;
use repose_tests::server::Server;

#[test]
fn exported_random_tasks_rest_on_the_table_and_are_all_answered() {
    let dir = std::env::temp_dir().join(format!("repose-bench-requests-{}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("requests.json");
    let n = 6;
    let out = Command::new(repose_tests::server_binary())
        .args([
            "capability",
            "--object",
            "stick",
            "--tasks",
            &n.to_string(),
            "--seed",
            "5",
            "--export-requests",
        ])
        .arg(&file)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));

    let text = std::fs::read_to_string(&file).unwrap();
    let schema = repose_tests::json_schema::load("plan-request.json");
    let json: serde_json::Value = serde_json::from_str(&text).unwrap();
    for r in json.as_array().unwrap() {
        repose_tests::json_schema::check(r, &schema).unwrap_or_else(|e| panic!("{e}: {r}"));
    }
    let requests: Vec<PlanRequest> = serde_json::from_str(&text).unwrap();
    assert_eq!(requests.len(), n);

    let cell = repose_tests::default_cell();
    let object = cell.object("stick").unwrap();
    let top = cell.spec.table.top_z;
    let (mut tilted, mut flat) = (0, 0);
    for r in &requests {
        assert_eq!(r.object, "stick");
        for (end, pose) in [("start", &r.start), ("goal", &r.goal)] {
            let iso = iso_from_wire(pose);
            let low =
                repose_tests::statics::table_contact(&object.shape, &iso, &iso.translation.vector.into());
            assert!((low.z - top).abs() < 1e-6, "{end} {pose:?}: lowest point {:.6} m, table {top}", low.z);
            let pitch = (iso.rotation * Vec3::x()).z.abs().asin().to_degrees();
            if end == "start" {
                assert!(pitch < 1e-6, "a start lies flat: pitch {pitch}°");
            } else if pitch > 1e-6 {
                assert!((15.0 - 1e-6..=60.0 + 1e-6).contains(&pitch), "goal pitch {pitch}°");
                tilted += 1;
            } else {
                flat += 1;
            }
        }
    }
    assert!(tilted > 0 && flat > 0, "half the goals are tilted: {tilted} tilted, {flat} flat");

    repose_tests::server::warm_cache(&dir.join("cache"), &["stick"]);
    let (server, _) = Server::start(&dir.join("cache"), &["stick"], &[]);
    let out = Command::new(env!("CARGO_BIN_EXE_repose"))
        .args(["--connect", &server.endpoint, "bench", "--task-only", "--clients", "2", "--queries"])
        .arg(n.to_string())
        .arg("--requests")
        .arg(&file)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{stdout}{}", String::from_utf8_lossy(&out.stderr));
    // `answers: NoPath 1, planned 5`: every request answered, by kind.
    let answers = stdout.lines().find_map(|l| l.trim().strip_prefix("answers: ")).expect("an answers line");
    let mut total = 0;
    for part in answers.split(", ") {
        let (kind, count) = part.rsplit_once(' ').unwrap();
        assert!(
            ["planned", "NoPath", "StartUnreachable", "GoalUnreachable"].contains(&kind),
            "{kind}: the server refused an exported pose ({stdout})"
        );
        total += count.parse::<usize>().unwrap();
    }
    assert_eq!(total, n, "{stdout}");
    assert!(answers.contains("planned"), "the stick plans most random tasks: {stdout}");

    // Into a pipe already closed (`repose bench | head` once `head` is done):
    // the program ends quietly by SIGPIPE, as a Unix tool does, not by a panic.
    let mut child = Command::new(env!("CARGO_BIN_EXE_repose"))
        .args(["--connect", &server.endpoint, "bench", "--task-only", "--clients", "1", "--queries", "2"])
        .arg("--requests")
        .arg(&file)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("panicked"), "{stderr}");
    #[cfg(unix)]
    {
        use std::os::unix::process::ExitStatusExt;
        assert_eq!(out.status.signal(), Some(libc::SIGPIPE), "{:?}: {stderr}", out.status);
    }
    drop(server);
    std::fs::remove_dir_all(&dir).ok();
}
