//! Fingerprints what a built graph depends on (the planner's and the wire crate's
//! sources, the cells and robots, the locked dependency versions), so that
//! `repose_tests::built` can keep graphs on disk between test binaries and never
//! serve one that today's code would not build.

use std::hash::{DefaultHasher, Hash, Hasher};
use std::path::{Path, PathBuf};

const INPUTS: [&str; 5] = ["server/planner", "proto", "assets/cells", "assets/robots", "Cargo.lock"];

fn files(path: &Path, out: &mut Vec<PathBuf>) {
    if path.is_dir() {
        let mut entries: Vec<PathBuf> =
            std::fs::read_dir(path).expect("readable").map(|e| e.expect("an entry").path()).collect();
        entries.sort();
        for e in entries {
            files(&e, out);
        }
    } else {
        out.push(path.to_owned());
    }
}

fn main() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("tests/ has a parent").to_owned();
    let mut hasher = DefaultHasher::new();
    for input in INPUTS {
        let path = root.join(input);
        println!("cargo:rerun-if-changed={}", path.display());
        let mut all = Vec::new();
        files(&path, &mut all);
        for file in all {
            file.strip_prefix(&root).expect("under the root").hash(&mut hasher);
            std::fs::read(&file).expect("readable").hash(&mut hasher);
        }
    }
    println!("cargo:rustc-env=REPOSE_GRAPH_INPUTS={:016x}", hasher.finish());
}
