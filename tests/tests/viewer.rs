//! The 3D viewer page in a real browser: `repose-server plan --scenario … --html`
//! writes one self-contained HTML file; headless Chromium opens it from disk
//! (with networking off) at chosen times (`#t=SECONDS`) and takes screenshots.
//! At each time, the object's colour is where the replay puts the object's centre
//! and the arm's colour where the project's own kinematics put points inside the
//! arm links, projected with the page's camera by this test's own pinhole model;
//! a point of bare table shows neither. The page has no script, stylesheet,
//! image or frame from outside itself, and Chromium runs with every host
//! unresolvable and a dead proxy: what it shows came from the file.
//!
//! Chromium is `REPOSE_CHROMIUM`, else `/usr/bin/chromium` (`.ci/run` installs
//! Debian's package). Without it the test says so and passes, unless
//! `REPOSE_REQUIRE_CHROMIUM=1` (set by `.ci/run`). `REPOSE_VIEWER_SHOT=FILE`
//! keeps the mid-motion shot (the guide's `docs/images/viewer.png`).

use std::path::{Path, PathBuf};
use std::process::Command;

use nalgebra::{Matrix4, Point3, Vector3};
use repose_planner::export::viewer::CAMERA;
use serde_json::Value;

const SIZE: (u32, u32) = (960, 640);

fn chromium() -> Option<PathBuf> {
    let exe =
        std::env::var_os("REPOSE_CHROMIUM").map(PathBuf::from).unwrap_or_else(|| "/usr/bin/chromium".into());
    exe.is_file().then_some(exe)
}

fn screenshot(exe: &Path, page: &Path, t: f64, out: &Path, profile: &Path) -> resvg::tiny_skia::Pixmap {
    let status = Command::new(exe)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--use-angle=swiftshader",
            "--enable-unsafe-swiftshader",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--no-first-run",
            // No network at all: whatever the page shows, it had on disk.
            "--host-resolver-rules=MAP * ~NOTFOUND",
            "--proxy-server=127.0.0.1:9",
            "--hide-scrollbars",
            "--virtual-time-budget=5000",
            &format!("--window-size={},{}", SIZE.0, SIZE.1),
            &format!("--user-data-dir={}", profile.display()),
            &format!("--screenshot={}", out.display()),
            &format!("file://{}#t={t}", page.display()),
        ])
        .output()
        .unwrap();
    assert!(status.status.success(), "chromium: {}", String::from_utf8_lossy(&status.stderr));
    resvg::tiny_skia::Pixmap::load_png(out).unwrap()
}

/// World point → pixel, with the page's camera (eye, target, z up, vertical fov).
fn project(p: &Point3<f64>) -> (f64, f64) {
    let eye = Point3::from(CAMERA.eye);
    let view = Matrix4::look_at_rh(&eye, &Point3::from(CAMERA.target), &Vector3::z());
    let aspect = SIZE.0 as f64 / SIZE.1 as f64;
    let proj = Matrix4::new_perspective(aspect, CAMERA.fov_deg.to_radians(), 0.01, 30.0);
    let clip = proj * view * p.to_homogeneous();
    let ndc = clip.xyz() / clip.w;
    ((ndc.x + 1.0) / 2.0 * SIZE.0 as f64, (1.0 - ndc.y) / 2.0 * SIZE.1 as f64)
}

#[derive(Debug, PartialEq)]
enum Seen {
    Object,
    Arm,
    Other,
}

/// What colour family the 3×3 pixels around `(u, v)` mostly are: the object's
/// orange (#d2691e, lit), the arm's blue (#5b7fb8, lit), or neither.
fn seen(p: &resvg::tiny_skia::Pixmap, (u, v): (f64, f64)) -> Seen {
    let mut votes = [0; 3];
    for du in -1..=1 {
        for dv in -1..=1 {
            let Some(c) = p.pixel((u as i32 + du) as u32, (v as i32 + dv) as u32) else { continue };
            let (r, g, b) = (c.red() as i32, c.green() as i32, c.blue() as i32);
            let k = if r > g + 40 && g > b + 15 {
                0
            } else if b > r + 35 && b > g {
                1
            } else {
                2
            };
            votes[k] += 1;
        }
    }
    match votes.iter().enumerate().max_by_key(|(_, n)| **n).unwrap().0 {
        0 => Seen::Object,
        1 => Seen::Arm,
        _ => Seen::Other,
    }
}

#[test]
fn the_viewer_shows_the_plan_in_chromium() {
    let Some(exe) = chromium() else {
        assert!(
            std::env::var_os("REPOSE_REQUIRE_CHROMIUM").is_none(),
            "REPOSE_REQUIRE_CHROMIUM is set but there is no chromium (REPOSE_CHROMIUM, /usr/bin/chromium)"
        );
        eprintln!("note: no chromium (bash .ci/run installs it); the viewer was not tested in a browser");
        return;
    };
    let dir = std::env::temp_dir().join(format!("repose-viewer-{}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    std::fs::create_dir_all(&dir).unwrap();
    let (page, replay_path) = (dir.join("plan.html"), dir.join("plan.replay.json"));
    let out = Command::new(repose_tests::server_binary())
        .args(["plan", "--scenario", "stick-one-transition", "--html"])
        .arg(&page)
        .arg("--replay")
        .arg(&replay_path)
        .arg("--out")
        .arg(&dir)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let html = std::fs::read_to_string(&page).unwrap();
    assert!(html.len() < 3 << 20, "the page is {} bytes", html.len());
    // The header says how the plan fares over the uncertainty box.
    // The page says how the plan fares over the uncertainty box.
    assert!(
        html.contains("robust: margin") && html.contains("over the uncertainty box"),
        "no robustness in the page"
    );
    for outside in ["<script src", "<link ", "<img ", "<iframe", "@import"] {
        assert!(!html.contains(outside), "the page refers outside itself: {outside}");
    }
    let replay: Value = serde_json::from_str(&std::fs::read_to_string(&replay_path).unwrap()).unwrap();
    let frames = replay["frames"].as_array().unwrap();
    let (_, robot) = repose_tests::default_robot();
    let link = |name: &str| robot.chain.link_index(name).unwrap();
    let inside = [
        ("upper_arm_link", "forearm_link"),
        ("forearm_link", "wrist_1_link"),
        ("wrist_1_link", "wrist_2_link"),
    ];
    let mut poses = Vec::new();
    let mut centres = Vec::new();
    // A resting frame near the start, one mid-motion (the plan pivots the stick up
    // in a firm grip: its first tilted slide), one after.
    let n = frames.len();
    let first_droop = frames
        .iter()
        .position(|f| {
            f["primitive"] == "droop"
                || (f["primitive"] == "slide" && f["object"]["p"][2].as_f64().unwrap() > 0.05)
        })
        .unwrap_or(n / 2);
    for (k, f) in [(3, &frames[3]), (first_droop + 5, &frames[first_droop + 5]), (n - 20, &frames[n - 20])] {
        let t = f["t"].as_f64().unwrap();
        let shot = screenshot(&exe, &page, t, &dir.join(format!("shot-{k}.png")), &dir.join("profile"));
        let p =
            |v: &Value| Point3::new(v[0].as_f64().unwrap(), v[1].as_f64().unwrap(), v[2].as_f64().unwrap());
        let centre = project(&p(&f["object"]["p"]));
        assert_eq!(seen(&shot, centre), Seen::Object, "t {t}: object centre at {centre:?}");
        let q: [f64; 6] = std::array::from_fn(|j| f["joints"][j].as_f64().unwrap());
        robot.link_poses(&q, &mut poses);
        let arm = inside
            .iter()
            .filter(|(a, b)| {
                let mid = Point3::from(
                    (poses[link(a)].translation.vector + poses[link(b)].translation.vector) / 2.0,
                );
                seen(&shot, project(&mid)) == Seen::Arm
            })
            .count();
        assert!(arm >= 2, "t {t}: {arm} of 3 arm points show the arm");
        // Bare table, off to the right: neither colour (the checks can fail).
        assert_eq!(seen(&shot, project(&Point3::new(0.7, 0.2, 0.0))), Seen::Other, "t {t}: the table");
        // The guide's picture of the viewer is this shot, mid-motion, checked as
        // above: `REPOSE_VIEWER_SHOT=docs/images/viewer.png` keeps it.
        if let Some(keep) = std::env::var_os("REPOSE_VIEWER_SHOT")
            && centres.len() == 1
        {
            std::fs::copy(dir.join(format!("shot-{k}.png")), repose_tests::workspace().join(keep)).unwrap();
        }
        centres.push(centre);
    }
    // The object moved between the first and last shots, and the checks saw it.
    let (a, b) = (centres[0], centres[2]);
    assert!(((a.0 - b.0).powi(2) + (a.1 - b.1).powi(2)).sqrt() > 40.0, "{a:?} → {b:?}");
    std::fs::remove_dir_all(&dir).ok();
}
