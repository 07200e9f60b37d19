//! No code. This crate only turns on dependency features so that `cargo build`, `cargo test`
//! and the ROS 2 build of the workspace compile each dependency with one feature set (see its
//! `Cargo.toml`).
