//! `std_msgs/msg/String`: `string data`. The follow target comes in as one, the follow state
//! goes out as one.

use serde::{Deserialize, Serialize};

/// `std_msgs/msg/String` (DDS `std_msgs::msg::dds_::String_`).
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct StdString {
    pub data: String,
}
