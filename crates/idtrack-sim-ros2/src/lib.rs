//! The idtrack simulator as a ROS 2 peer (`idtrack sim --ros2`): it steps
//! [`idtrack_sim::Simulator`] paced to the wall clock, publishes what a robot's drivers publish
//! and drives its robot from `/cmd_vel`, so the closed-loop experiments run with `idtrack node`
//! in another process, over DDS, as with Gazebo and a robot stack.
//!
//! * [`cmd_vel`]: the robot's controller, the latest `/cmd_vel` with a base's command timeout;
//! * [`raw`]: messages already encoded by idtrack-io's exporter, published as they are;
//! * [`bridge`]: the DDS loop.
//!
//! The perception crates do not depend on this one: it only takes the node's message types and
//! DDS helpers (`idtrack-ros2`) and the exporter's encoders (`idtrack-io`).

pub mod bridge;
pub mod cmd_vel;
pub mod raw;

pub use bridge::{run, BridgeOptions, BridgeSummary, Topics};
pub use cmd_vel::{CmdVelController, CMD_VEL_TIMEOUT_S};
