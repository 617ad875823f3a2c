//! The checked-in JSON Schemas (`proto/schema/`) are the ones the types generate.
//! `REPOSE_BLESS=1 cargo test -p repose-proto` rewrites them after a deliberate
//! change of the contract. (That real messages are instances of them is
//! `tests/tests/wire_json.rs`.)

use std::path::PathBuf;

use repose_proto::schema;

fn dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("schema")
}

#[test]
fn checked_in_schemas_match_the_types() {
    let bless = std::env::var_os("REPOSE_BLESS").is_some();
    for d in schema::all() {
        let path = dir().join(d.file);
        let want = schema::text(&d);
        if bless {
            std::fs::write(&path, &want).unwrap();
            continue;
        }
        let have = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert!(have == want, "{} is stale: REPOSE_BLESS=1 cargo test -p repose-proto", d.file);
    }
    let listed: Vec<_> = schema::all().iter().map(|d| d.file).collect();
    for entry in std::fs::read_dir(dir()).unwrap() {
        let name = entry.unwrap().file_name().into_string().unwrap();
        assert!(listed.contains(&name.as_str()) || name == "README.md", "{name} is not generated");
    }
}
