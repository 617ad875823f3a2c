//! No code: this crate exists for its `Cargo.toml`, which pins the features of a few
//! registry crates to what the whole workspace's test build turns on, so that the main
//! job's build and the test build share every compiled registry crate.
