//! The ROS 2 messages the node speaks, written by hand with serde (no ROS install, no generated
//! code). Field order is the wire order: CDR has no field names, so a struct here must list its
//! fields exactly as the `.msg` file does, with the same types (`int32` is `i32`, `float32[]` is
//! `Vec<f32>`, `string[]` is `Vec<String>`, a nested message is its struct).
//!
//! Checked against bytes that Cyclone DDS's Python binding encodes (`tests/golden.rs`).

mod header;
mod laser_scan;
mod people;

pub use header::{Header, Time};
pub use laser_scan::{LaserScan, ScanProblem};
pub use people::{People, Person, Point};
