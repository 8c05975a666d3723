//! The small messages of the REP 155 (ROS4HRI) person topics: `hri_msgs/msg/IdsList` and the
//! `std_msgs` wrappers `Bool`, `String` and `Float32`.

use super::Header;
use serde::{Deserialize, Serialize};

/// `hri_msgs/msg/IdsList`: `std_msgs/Header header`, `string[] ids` (the ids currently tracked).
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct IdsList {
    pub header: Header,
    pub ids: Vec<String>,
}

/// `std_msgs/msg/Bool`: `bool data` (one octet on the wire).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct BoolMsg {
    pub data: bool,
}

/// `std_msgs/msg/String`: `string data`.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct StringMsg {
    pub data: String,
}

/// `std_msgs/msg/Float32`: `float32 data`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Float32Msg {
    pub data: f32,
}
