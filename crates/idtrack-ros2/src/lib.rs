//! idtrack as a live ROS 2 node, in pure Rust: DDS through `ros2-client` on RustDDS, so no ROS
//! install is needed, and it talks to ROS 2 nodes on Cyclone DDS or Fast DDS.
//!
//! It subscribes `sensor_msgs/msg/LaserScan` on
//! `/scan` (best effort, as sensor drivers publish), `nav_msgs/msg/Odometry` on `/odom` and
//! `tf2_msgs/msg/TFMessage` on `/tf` and `/tf_static`, and answers each usable scan with one
//! `people_msgs/msg/People` on `/people`, stamped with the scan's stamp, in the odometry (or
//! fixed) frame once there is odometry, else in the scan's frame. `/diagnostics` reports the
//! counts once a second. Topics and the pipeline config come from a ROS 2 parameter file and
//! remappings ([`params`]); bad input is skipped and counted ([`Counts`]).
//!
//! * [`msg`]: the messages, hand-written serde structs in ROS 2 wire order;
//! * [`handler`]: messages through the pipeline, each scan to its answer (no DDS);
//! * [`people_out`]: the answer as `People`, placed in the output frame;
//! * [`diagnostics`]: the `/diagnostics` report;
//! * [`live`]: the DDS loop;
//! * [`hri`], [`markers`], [`person_topics`]: the REP 155 identity topics and the RViz markers
//!   (settings in [`output_settings`]).

pub mod camera;
pub mod camera_params;
pub mod counts;
pub mod cpu;
pub mod diagnostics;
pub mod face_worker;
pub mod follow_io;
pub mod follow_out;
pub mod follow_params;
pub mod handler;
pub mod hri;
pub mod latency;
pub mod live;
pub mod markers;
pub mod msg;
pub mod output_settings;
pub mod params;
pub mod people_out;
pub mod person_topics;

pub use counts::Counts;
pub use live::{domain_id_from_env, run, RunOptions, RunSummary};
pub use params::{NodeSettings, ParamsError};

/// The ROS 2 distribution whose discovery format this build speaks (cargo features `jazzy`,
/// the default, or `humble`).
pub fn ros_distro() -> &'static str {
    ros2_client::COMPILED_ROS_DISTRO.as_str()
}
