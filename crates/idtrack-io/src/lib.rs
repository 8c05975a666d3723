//! Recording, replay and import of robot data for idtrack.
//!
//! - [`bag`]: read ROS1 bags (`sensor_msgs/LaserScan`, `geometry_msgs/PoseArray`, images, camera
//!   info), streaming one chunk at a time.
//! - [`ros1`]: the ROS1 wire format and message definitions shared by bags and recordings.
//!
//! Every error names the file, and for a bad message the topic, message index and field.

pub mod bag;
pub mod error;
// Encoders are used by the MCAP recorder (next step).
#[allow(dead_code)]
pub mod ros1;

pub use bag::{
    list_topics, read_laser_scans, read_pose_arrays, Bag, BagItem, BagMessage, TopicInfo,
};
pub use error::{DecodeError, IoError};
