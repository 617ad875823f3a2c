//! The Python client (`client/python`, module `repose_client`) against a real
//! `repose-server` process: its unittest suite (`client/python/tests/`) plans a
//! scenario and a start/goal query, gets typed errors, lists objects and
//! servers, and runs `python -m repose_client`, checking answers against
//! `proto/schema/` with the `jsonschema` package.
//!
//! The interpreter is `REPOSE_PYTHON`, else `target/venv/bin/python` (what
//! `.ci/run` makes: a venv with `pip install ./client/python jsonschema`). The
//! working tree's package comes first on `PYTHONPATH`, so an edit is what runs.
//! Without such an interpreter the test says so and passes, unless
//! `REPOSE_REQUIRE_PYTHON=1` (set by `.ci/run`).

use std::path::PathBuf;
use std::process::Command;

use repose_tests::server::Server;

fn python() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("REPOSE_PYTHON") {
        return Some(PathBuf::from(p));
    }
    let venv = repose_tests::workspace().join("target/venv/bin/python");
    venv.is_file().then_some(venv)
}

#[test]
fn the_python_client_against_a_server() {
    let Some(python) = python() else {
        assert!(
            std::env::var_os("REPOSE_REQUIRE_PYTHON").is_none(),
            "REPOSE_REQUIRE_PYTHON is set but there is no REPOSE_PYTHON or target/venv/bin/python"
        );
        eprintln!("note: no Python venv (bash .ci/run makes target/venv); the Python client was not tested");
        return;
    };
    let has = |module: &str| {
        Command::new(&python).args(["-c", &format!("import {module}")]).status().is_ok_and(|s| s.success())
    };
    assert!(has("zenoh"), "{} has no eclipse-zenoh", python.display());
    if std::env::var_os("REPOSE_REQUIRE_PYTHON").is_some() {
        assert!(has("jsonschema"), "CI checks the answers against the schemas: install jsonschema");
    }
    let cache = std::env::temp_dir().join(format!("repose-python-{}", std::process::id()));
    std::fs::remove_dir_all(&cache).ok();
    repose_tests::server::warm_cache(&cache, &["stick"]);
    let (server, _) = Server::start(&cache, &["stick"], &[]);
    let package = repose_tests::workspace().join("client/python");
    let out = Command::new(&python)
        .args(["-m", "unittest", "discover", "-v", "-s", "tests"])
        .current_dir(&package)
        .env("PYTHONPATH", &package)
        .env("REPOSE_CONNECT", &server.endpoint)
        .output()
        .unwrap();
    let log = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "the Python client's tests failed:\n{log}");
    assert!(log.contains("Ran 6 tests") && log.trim_end().ends_with("OK"), "{log}");
    server.stop();
    std::fs::remove_dir_all(&cache).ok();
}
