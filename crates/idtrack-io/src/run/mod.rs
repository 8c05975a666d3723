//! Recording and replay of whole runs as MCAP files that open in Foxglove.
//!
//! One channel per stream. Sensor streams use ROS1 encodings (`ros1msg` schema with the `.msg`
//! text, `ros1` message encoding) so Foxglove and ROS tools display them as they would a real robot's
//! recording; streams that have no ROS type carrying all our fields are JSON with a JSON Schema.
//! See `docs/recording.md` for the per-channel schema.
//!
//! The round trip is lossless for what the core types carry: f32 ranges and f64 poses bit-exact
//! (NaN and inf included; JSON numbers are printed shortest-round-trip and parsed exactly), stamps
//! exact to the nanosecond, message order kept. The same messages give the same bytes.

use crate::ros1;
use serde_json::json;

mod reader;
mod writer;

pub use reader::RunReader;
pub(crate) use writer::mcap_err;
pub use writer::{ChunkCompression, RunSummary, RunWriter, RunWriterOptions};

/// Topic names of a recorded run (the RealSense ROS driver's names for the camera streams).
pub mod topics {
    /// `sensor_msgs/LaserScan`.
    pub const SCAN: &str = "/scan";
    /// `sensor_msgs/Image`, `rgb8`.
    pub const RGB: &str = "/camera/color/image_raw";
    /// `sensor_msgs/Image`, `16UC1` (mm) or `32FC1` (m), aligned to the colour image.
    pub const DEPTH: &str = "/camera/aligned_depth_to_color/image_raw";
    /// `sensor_msgs/CameraInfo` of the colour (and aligned depth) image.
    pub const CAMERA_INFO: &str = "/camera/color/camera_info";
    /// JSON `idtrack/Odometry`: odometry pose and twist (authoritative; older runs also hold the
    /// true pose here, which readers ignore: it is in `/ground_truth`).
    pub const ROBOT_STATE: &str = "/robot_state";
    /// `nav_msgs/Odometry` copy of the odometry pose and twist, for viewing only (not read back).
    pub const ODOM: &str = "/odom";
    /// `tf2_msgs/TFMessage`: `world` -> `base_link` from the ground truth's robot pose, for
    /// viewing only.
    pub const TF: &str = "/tf";
    /// `tf2_msgs/TFMessage`: sensor mounts (`base_link` -> `laser`, -> `camera_color_optical_frame`),
    /// written by [`super::RunWriter::write_mounts`], for viewing only.
    pub const TF_STATIC: &str = "/tf_static";
    /// `geometry_msgs/Twist`, velocity commands; the stamp is the MCAP log time.
    pub const CMD_VEL: &str = "/cmd_vel";
    /// JSON `idtrack/GroundTruthFrame`: robot pose and all people.
    pub const GROUND_TRUTH: &str = "/ground_truth";
}

/// MCAP metadata record that marks a file as an idtrack run.
pub(crate) const METADATA_NAME: &str = "idtrack";
pub(crate) const FORMAT_VERSION: &str = "1";

/// The streams of a run, one MCAP channel each.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub(crate) enum Stream {
    Scan,
    Rgb,
    Depth,
    CameraInfo,
    RobotState,
    Odom,
    CmdVel,
    GroundTruth,
    Tf,
    TfStatic,
}

pub(crate) const STREAMS: [Stream; 10] = [
    Stream::Scan,
    Stream::Rgb,
    Stream::Depth,
    Stream::CameraInfo,
    Stream::RobotState,
    Stream::Odom,
    Stream::CmdVel,
    Stream::GroundTruth,
    Stream::Tf,
    Stream::TfStatic,
];

impl Stream {
    pub(crate) fn topic(self) -> &'static str {
        match self {
            Stream::Scan => topics::SCAN,
            Stream::Rgb => topics::RGB,
            Stream::Depth => topics::DEPTH,
            Stream::CameraInfo => topics::CAMERA_INFO,
            Stream::RobotState => topics::ROBOT_STATE,
            Stream::Odom => topics::ODOM,
            Stream::CmdVel => topics::CMD_VEL,
            Stream::GroundTruth => topics::GROUND_TRUTH,
            Stream::Tf => topics::TF,
            Stream::TfStatic => topics::TF_STATIC,
        }
    }
    /// (schema name, schema encoding, schema text, message encoding)
    pub(crate) fn schema(self) -> (&'static str, &'static str, String, &'static str) {
        let ros = |name, def: String| (name, "ros1msg", def, "ros1");
        let js = |name, schema: serde_json::Value| {
            (
                name,
                "jsonschema",
                serde_json::to_string_pretty(&schema).expect("static schema"),
                "json",
            )
        };
        match self {
            Stream::Scan => ros("sensor_msgs/LaserScan", ros1::laser_scan_definition()),
            Stream::Rgb | Stream::Depth => ros("sensor_msgs/Image", ros1::image_definition()),
            Stream::CameraInfo => ros("sensor_msgs/CameraInfo", ros1::camera_info_definition()),
            Stream::Odom => ros("nav_msgs/Odometry", ros1::odometry_definition()),
            Stream::CmdVel => ros("geometry_msgs/Twist", ros1::twist_definition()),
            Stream::Tf | Stream::TfStatic => {
                ros("tf2_msgs/TFMessage", ros1::tf_message_definition())
            }
            Stream::RobotState => js("idtrack/Odometry", robot_state_schema()),
            Stream::GroundTruth => js("idtrack/GroundTruthFrame", ground_truth_schema()),
        }
    }
}

fn pose2d_schema(what: &str) -> serde_json::Value {
    json!({
        "type": "object",
        "description": what,
        "properties": {
            "x": {"type": "number", "description": "metres"},
            "y": {"type": "number", "description": "metres"},
            "theta": {"type": "number", "description": "yaw, radians, counter-clockwise from +x"}
        },
        "required": ["x", "y", "theta"]
    })
}

/// JSON Schema of `/robot_state` (serde form of `idtrack_core::Odometry`).
pub fn robot_state_schema() -> serde_json::Value {
    json!({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "idtrack/Odometry",
        "type": "object",
        "properties": {
            "stamp": {"type": "integer", "description": "nanoseconds since the run's epoch"},
            "odom": pose2d_schema("odometry pose (may drift from the true pose)"),
            "twist": {
                "type": "object",
                "description": "current velocity",
                "properties": {
                    "linear": {"type": "number", "description": "forward speed, m/s"},
                    "angular": {"type": "number", "description": "yaw rate, rad/s, counter-clockwise"}
                },
                "required": ["linear", "angular"]
            }
        },
        "required": ["stamp", "odom", "twist"]
    })
}

/// JSON Schema of `/ground_truth` (serde form of `idtrack_core::GroundTruthFrame`).
pub fn ground_truth_schema() -> serde_json::Value {
    json!({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "idtrack/GroundTruthFrame",
        "type": "object",
        "properties": {
            "stamp": {"type": "integer", "description": "nanoseconds since the run's epoch"},
            "robot": pose2d_schema("true robot pose in the world frame"),
            "people": {
                "type": "array",
                "items": {
                    "type": "object",
                    "properties": {
                        "id": {"type": "integer", "description": "stable id (index in the scenario)"},
                        "name": {"type": "string", "description": "identity, as in the face gallery"},
                        "x": {"type": "number", "description": "body centre, world frame, metres"},
                        "y": {"type": "number", "description": "body centre, world frame, metres"},
                        "z": {"type": "number", "description": "head centre height above ground, metres"},
                        "body_yaw": {"type": "number", "description": "torso yaw, world frame, radians"},
                        "head_yaw": {"type": "number", "description": "head (face) yaw, world frame, radians"},
                        "visible_to_laser": {"type": "boolean"},
                        "visible_to_camera": {"type": "boolean"},
                        "face_visible": {"type": "boolean", "description": "face pasted into the RGB image"}
                    },
                    "required": ["id", "name", "x", "y", "z", "body_yaw", "head_yaw",
                                 "visible_to_laser", "visible_to_camera", "face_visible"]
                }
            }
        },
        "required": ["stamp", "robot", "people"]
    })
}
