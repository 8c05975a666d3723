//! The ROS 2 messages the node speaks, written by hand with serde (no ROS install, no generated
//! code). Field order is the wire order: CDR has no field names, so a struct here must list its
//! fields exactly as the `.msg` file does, with the same types (`int32` is `i32`, `float32[]` is
//! `Vec<f32>`, `string[]` is `Vec<String>`, `byte` is `u8`, a nested message is its struct).
//!
//! Checked against bytes that Cyclone DDS's Python binding encodes (`tests/golden.rs`).

mod diagnostics;
mod geometry;
mod header;
mod hri;
mod image;
mod laser_scan;
mod marker;
mod odometry;
mod people;
mod tf;

pub use diagnostics::{DiagnosticArray, DiagnosticStatus, KeyValue};
pub use geometry::{
    rotation, Covariance, Point, Pose, PoseWithCovariance, Quaternion, Transform, TransformStamped,
    Twist, TwistWithCovariance, Vector3, QUATERNION_TOLERANCE,
};
pub use header::{Header, Time};
pub use hri::{BoolMsg, Float32Msg, IdsList, StringMsg};
pub use image::{
    Bytes, CameraInfo, Image, ImageProblem, RegionOfInterest, COLOUR_ENCODINGS, DEPTH_ENCODINGS,
};
pub use laser_scan::{LaserScan, ScanProblem};
pub use marker::{
    ColorRgba, CompressedImage, Duration, Marker, MarkerArray, MeshFile, UvCoordinate,
};
pub use odometry::Odometry;
pub use people::{People, Person};
pub use tf::{TfMessage, Transforms};
