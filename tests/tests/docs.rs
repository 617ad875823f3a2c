//! The user's pages stay true: `docs/check_docs.py` (Python's standard library
//! only) resolves every relative link, image and `#anchor` of README.md,
//! CHANGELOG.md, ARCHITECTURE.md, ros/README.md and docs/*.md, and holds every
//! command those pages show against the built binaries' own `--help`. And the
//! README's quick start is the brief's contract: its first code block is two
//! command lines, the main job and the test command, and `.ci/run` ends with
//! that same test command.

use std::process::Command;

#[test]
fn every_link_resolves_and_every_command_matches_its_help() {
    let root = repose_tests::workspace();
    let server = repose_tests::server_binary();
    let cli = server.with_file_name("repose");
    assert!(cli.exists(), "{} not built (run `cargo test --workspace`)", cli.display());
    let mut check = Command::new("python3");
    check.arg(root.join("docs/check_docs.py")).env("REPOSE_BIN", &cli).env("REPOSE_SERVER_BIN", &server);
    if let Some(python) = std::env::var_os("REPOSE_PYTHON") {
        check.env("REPOSE_PYTHON", python);
    }
    let out = check.output().expect("python3 runs the docs check");
    let text = String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr);
    eprintln!("{text}");
    assert!(out.status.success(), "the docs check failed:\n{text}");
    assert!(text.contains("every link resolves"), "{text}");
}

#[test]
fn the_quick_start_is_two_commands_and_ci_runs_the_second() {
    let root = repose_tests::workspace();
    let readme = std::fs::read_to_string(root.join("README.md")).unwrap();
    let section = readme.split("\n## Quick start\n").nth(1).expect("a `## Quick start` section");
    let block = section.split("```").nth(1).expect("a code block in the quick start");
    let lines: Vec<&str> = block.lines().skip(1).filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(lines.len(), 2, "two command lines: {lines:?}");
    assert!(lines[0].contains("repose-server") && lines[0].contains("demo"), "the main job first: {lines:?}");
    let ci = std::fs::read_to_string(root.join(".ci/run")).unwrap();
    let last = ci.lines().rev().find(|l| !l.trim().is_empty() && !l.starts_with('#')).unwrap();
    assert_eq!(last.trim(), lines[1].trim(), ".ci/run ends with the README's test command");
}
