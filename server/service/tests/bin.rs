//! The `repose-server` binary's command line (this file also makes `cargo test`
//! build the binary that `tests/tests/service.rs` runs as a separate process).

use std::process::Command;

#[test]
fn unknown_commands_fail_with_usage_and_version_prints() {
    let exe = env!("CARGO_BIN_EXE_repose-server");
    let out = Command::new(exe).arg("no-such-command").output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("Usage"));
    let out = Command::new(exe).arg("--version").output().unwrap();
    assert!(out.status.success());
    assert!(String::from_utf8_lossy(&out.stdout).starts_with("repose-server "));
}
