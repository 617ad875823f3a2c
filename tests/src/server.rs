//! A `repose-server serve` process for the tests, on a free loopback port, with
//! its standard output read line by line.

use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::Duration;

/// Puts the built-in cell's grasp databases and graphs of `objects` into the server
/// cache `cache` (copies of [`crate::built`]'s files, built there first if need
/// be), so that a server started on it loads instead of building: for the tests
/// that are about something else than a cold start. A cache test keeps its folder
/// empty. Copies, not links: a test that corrupts its cache must not corrupt the
/// store.
pub fn warm_cache(cache: &Path, objects: &[&str]) {
    warm_cache_of(cache, &repose_planner::Cell::builtin(), objects);
}

/// [`warm_cache`] for any cell's objects ([`crate::built_files_of`]): several
/// cells may share one cache, as a server serving them does.
pub fn warm_cache_of(cache: &Path, cell: &repose_planner::Cell, objects: &[&str]) {
    for object in objects {
        for file in crate::built_files_of(cell, object) {
            let kind = file.parent().and_then(|p| p.file_name()).expect("graphs/ or grasps/");
            let to = cache.join(kind).join(file.file_name().expect("a file"));
            std::fs::create_dir_all(to.parent().unwrap()).unwrap();
            std::fs::copy(&file, &to).unwrap();
        }
    }
}

pub struct Server {
    pub child: Child,
    pub endpoint: String,
    lines: mpsc::Receiver<String>,
}

impl Server {
    /// Starts a server and waits until it serves; returns it and its start-up lines.
    pub fn start(cache: &Path, objects: &[&str], peers: &[&str]) -> (Server, Vec<String>) {
        Self::start_with(cache, objects, peers, &[])
    }

    /// [`Server::start`] with more `serve` flags (`--workers 1`, `--verify`).
    pub fn start_with(
        cache: &Path,
        objects: &[&str],
        peers: &[&str],
        flags: &[&str],
    ) -> (Server, Vec<String>) {
        let port = std::net::TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port();
        let endpoint = format!("tcp/127.0.0.1:{port}");
        let mut args = vec!["--listen".to_string(), endpoint.clone()];
        for p in peers {
            args.extend(["--peer".to_string(), p.to_string()]);
        }
        args.extend(flags.iter().map(|f| f.to_string()));
        Self::spawn(cache, objects, &args, endpoint)
    }

    /// A server with a Zenoh configuration file (client mode behind a router,
    /// `deploy/server.json5`); `endpoint` is the router's.
    pub fn start_configured(
        config: &Path,
        cache: &Path,
        objects: &[&str],
        endpoint: &str,
    ) -> (Server, Vec<String>) {
        Self::start_configured_with(config, cache, objects, endpoint, &[])
    }

    /// [`Server::start_configured`] with more `serve` flags (`--cell …`).
    pub fn start_configured_with(
        config: &Path,
        cache: &Path,
        objects: &[&str],
        endpoint: &str,
        flags: &[&str],
    ) -> (Server, Vec<String>) {
        let mut args = vec!["--zenoh-config".to_string(), config.display().to_string()];
        args.extend(flags.iter().map(|f| f.to_string()));
        Self::spawn(cache, objects, &args, endpoint.to_string())
    }

    fn spawn(cache: &Path, objects: &[&str], args: &[String], endpoint: String) -> (Server, Vec<String>) {
        let mut cmd = Command::new(crate::server_binary());
        cmd.arg("serve").arg("--cache").arg(cache);
        // The default cell only, unless the test names its cells: a server serves
        // every built-in cell by default, and the UR5's graphs take a minute to build.
        if !args.iter().any(|a| a == "--cell") {
            cmd.args(["--cell", "ur3-2f85"]);
        }
        for o in objects {
            cmd.args(["--object", o]);
        }
        cmd.args(args);
        let mut child = cmd.stdout(Stdio::piped()).stderr(Stdio::null()).spawn().unwrap();
        let stdout = child.stdout.take().unwrap();
        let (tx, lines) = mpsc::channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stdout).lines().map_while(Result::ok) {
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        let mut server = Server { child, endpoint, lines };
        let startup = server.wait_for("serving cell");
        (server, startup)
    }

    pub fn wait_for(&mut self, what: &str) -> Vec<String> {
        let mut seen = Vec::new();
        loop {
            match self.lines.recv_timeout(Duration::from_secs(300)) {
                Ok(l) => {
                    let done = l.contains(what);
                    seen.push(l);
                    if done {
                        return seen;
                    }
                }
                Err(e) => panic!("server never printed `{what}` ({e}); saw {seen:?}"),
            }
        }
    }

    pub fn stop(mut self) {
        // SIGTERM: a graceful shutdown.
        Command::new("kill").arg(self.child.id().to_string()).status().unwrap();
        let status = self.child.wait().unwrap();
        assert!(status.success(), "graceful shutdown exits 0, got {status}");
    }
}

impl Server {
    /// SIGKILL: no shutdown at all.
    pub fn kill(mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}
