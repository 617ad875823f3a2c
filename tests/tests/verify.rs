//! `repose-server verify` as a user runs it: a plan the planner made passes (exit 0),
//! the same plan with its droop done in a closed grip fails naming the droop (exit 1),
//! and a replay with a broken field is refused naming it (exit 2).

use std::process::Command;

use repose_planner::export::replay::Replay;
use repose_planner::motion::{self, MotionSettings};
use repose_planner::scenario::Scenario;

fn verify(path: &std::path::Path) -> (i32, String) {
    let out = Command::new(repose_tests::server_binary()).arg("verify").arg(path).output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout).to_string();
    (out.status.code().unwrap_or(-1), stdout.lines().last().unwrap_or_default().to_string())
}

#[test]
fn verify_exit_codes_and_verdicts() {
    let scenario = Scenario::load("duckboard-slide-droop").unwrap();
    let b = repose_tests::built(&scenario.object);
    let world = b.world();
    let (start, goal) = scenario.poses(&b.cell, &b.graph.settings).unwrap();
    let query = scenario.query(&b.graph, &world, &start, &goal);
    let (_, t, _) =
        motion::solve(&query, &world, scenario.mode.into(), &MotionSettings::default(), 200).unwrap();
    let dir = std::env::temp_dir().join(format!("repose-verify-cli-{}", std::process::id()));
    let good = dir.join("good.replay.json");
    Replay::new(&b.cell, &scenario.object, &t).unwrap().write(&b.cell, &good).unwrap();

    let (code, verdict) = verify(&good);
    assert_eq!(code, 0, "{verdict}");
    assert!(verdict.contains("PASS"), "{verdict}");

    // The droop in a closed grip at full force: the board is lifted level instead.
    let mut doc: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&good).unwrap()).unwrap();
    for f in doc["frames"].as_array_mut().unwrap() {
        if f["primitive"] == "droop" {
            f["grip"] = "closed".into();
            f["force"] = 235.0.into();
        }
    }
    let closed = dir.join("closed-droop.replay.json");
    std::fs::write(&closed, doc.to_string()).unwrap();
    let (code, verdict) = verify(&closed);
    assert_eq!(code, 1, "{verdict}");
    assert!(verdict.contains("FAIL") && verdict.contains("(droop"), "{verdict}");

    doc["frames"][7]["width"] = "wide".into();
    let broken = dir.join("broken.replay.json");
    std::fs::write(&broken, doc.to_string()).unwrap();
    let (code, verdict) = verify(&broken);
    assert_eq!(code, 2, "{verdict}");
    assert!(verdict.contains("frames[7].width"), "{verdict}");
    std::fs::remove_dir_all(&dir).ok();
}
