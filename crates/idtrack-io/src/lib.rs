//! Recording, replay and import of robot data for idtrack.
//!
//! - [`bag`]: read ROS1 bags (`sensor_msgs/LaserScan`, `geometry_msgs/PoseArray`, images, camera
//!   info), streaming one chunk at a time.
//! - [`run`]: record a whole run ([`RunWriter`]) as an MCAP file that opens in Foxglove, and
//!   replay it ([`RunReader`]) losslessly, in log-time order.
//! - [`any`]: laser scans from a bag or any MCAP file (ROS1 or ROS2/CDR encoded), for
//!   `idtrack track-bag`.
//! - [`reader`]: one time-ordered stream of a recording's sensor topics, whatever the container
//!   (ROS1 bag, MCAP with ROS1 or CDR channels, an idtrack run).
//! - [`cdr_msgs`]: ROS 2 images, camera info and odometry in CDR; [`cdr_write`] writes them.
//! - [`tf_msgs`]: `tf2_msgs/TFMessage` in both encodings.
//! - [`export`]: an idtrack run as a ROS1 bag ([`bag_writer`]) and as rosbag2 MCAP
//!   ([`ros2_mcap`]), with [`definitions`] (message definitions and ROS1 MD5 sums).
//! - [`ros1`]: the ROS1 wire format and message definitions shared by bags and recordings.
//!
//! Every error names the file, and for a bad message the topic, message index and field.

pub mod any;
pub mod bag;
pub mod bag_writer;
pub mod cdr;
pub mod cdr_msgs;
pub mod cdr_write;
pub mod definitions;
mod encode;
pub mod error;
pub mod export;
pub mod limits;
mod mcap_file;
mod partial;
pub mod peer_stream;
pub mod reader;
pub mod ros1;
pub mod ros2_mcap;
pub mod run;
pub mod tf_msgs;

pub use any::{
    file_kind, for_each_scan, list_topics_any, read_scans_any, scans_any, FileKind, ScanStream,
};
pub use bag::{
    list_topics, read_laser_scans, read_pose_arrays, Bag, BagItem, BagMessage, TopicInfo,
};
pub use bag_writer::BagWriter;
pub use error::{DecodeError, IoError};
pub use export::{export_run, ExportOptions, ExportSummary, ExportedTopic};
pub use reader::{for_each_message, ReadSummary, StreamKind, StreamSpec};
pub use ros2_mcap::Ros2McapWriter;
pub use run::{topics, ChunkCompression, RunReader, RunSummary, RunWriter, RunWriterOptions};
