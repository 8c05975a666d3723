//! The message stream a robot (real, replayed or simulated) produces, and the controller hook that
//! closes the loop.

use crate::geometry::{Pose2D, Twist};
use crate::sensor::{CameraInfo, DepthImage, LaserScan, RgbImage};
use crate::tf::FrameTransform;
use crate::time::Stamp;
use crate::world::GroundTruthFrame;
use serde::{Deserialize, Serialize};

/// Wheel odometry: the base's pose in the odometry frame (it drifts from the true one) and its
/// velocity.
///
/// The pose field is named `odom` so that recordings whose `/robot_state` also held the
/// simulator's true pose read as they are.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Odometry {
    pub stamp: Stamp,
    /// Pose of the base in the odometry frame.
    pub odom: Pose2D,
    /// Velocity of the base (its own frame).
    pub twist: Twist,
}

impl Odometry {
    /// Every number (pose, twist) in a fixed order, for finiteness checks and round trips.
    pub fn values(&self) -> [f64; 5] {
        [
            self.odom.x,
            self.odom.y,
            self.odom.theta,
            self.twist.linear,
            self.twist.angular,
        ]
    }
}

/// One timestamped message from the robot's sensors: all that perception ever sees. Streams have
/// their own rates; a run is these in stamp order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum SensorMessage {
    Scan(LaserScan),
    Rgb(RgbImage),
    Depth(DepthImage),
    /// Camera intrinsics (sent once at the start and whenever they change).
    CameraInfo {
        stamp: Stamp,
        info: CameraInfo,
    },
    Odometry(Odometry),
    /// Coordinate-frame transforms, as `tf2_msgs/TFMessage`: `/tf` (stamped, interpolated by
    /// [`crate::TfBuffer`]) or `/tf_static` (`is_static`, fixed mounts). `stamp` is the
    /// message's: its newest transform's stamp.
    Transforms {
        stamp: Stamp,
        transforms: Vec<FrameTransform>,
        is_static: bool,
    },
}

impl SensorMessage {
    pub fn stamp(&self) -> Stamp {
        match self {
            SensorMessage::Scan(m) => m.stamp,
            SensorMessage::Rgb(m) => m.stamp,
            SensorMessage::Depth(m) => m.stamp,
            SensorMessage::CameraInfo { stamp, .. } => *stamp,
            SensorMessage::Odometry(m) => m.stamp,
            SensorMessage::Transforms { stamp, .. } => *stamp,
        }
    }
}

/// One timestamped entry of a recorded or simulated run: a sensor message, or what lies beside
/// the sensors (ground truth, the velocity commands sent to the base). Readers and the simulator
/// give these; only [`RunMessage::Sensor`] goes to perception.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum RunMessage {
    Sensor(SensorMessage),
    /// Ground truth of the robot and all people at this stamp, for scoring and oracles.
    GroundTruth(GroundTruthFrame),
    /// A velocity command sent to the base.
    Command {
        stamp: Stamp,
        twist: Twist,
    },
}

impl RunMessage {
    pub fn stamp(&self) -> Stamp {
        match self {
            RunMessage::Sensor(m) => m.stamp(),
            RunMessage::GroundTruth(m) => m.stamp,
            RunMessage::Command { stamp, .. } => *stamp,
        }
    }

    /// The sensor message, if this is one.
    pub fn sensor(&self) -> Option<&SensorMessage> {
        match self {
            RunMessage::Sensor(m) => Some(m),
            _ => None,
        }
    }
}

impl From<SensorMessage> for RunMessage {
    fn from(m: SensorMessage) -> Self {
        RunMessage::Sensor(m)
    }
}

/// What the robot knows when a controller is asked for a command.
pub struct ControlInput<'a> {
    pub stamp: Stamp,
    /// The sensor message that just arrived (scan, image, odometry, ...). Controllers are asked
    /// once per sensor message, never for ground truth or commands.
    pub message: &'a SensorMessage,
    /// Ground truth at this instant. Only ground-truth controllers (used to drive scenarios before
    /// perception exists, and as an oracle in tests) may read it; perception-based controllers must
    /// ignore it.
    pub ground_truth: &'a GroundTruthFrame,
}

/// The hook that maps what the robot perceives to a twist. The simulator calls it for every message
/// in stamp order and holds the last returned twist until a new one comes.
pub trait Controller {
    fn on_message(&mut self, input: &ControlInput<'_>) -> Option<Twist>;
}

/// A controller that never moves (Exp 1, Exp 2).
#[derive(Debug, Default, Clone, Copy)]
pub struct Stationary;

impl Controller for Stationary {
    fn on_message(&mut self, _input: &ControlInput<'_>) -> Option<Twist> {
        None
    }
}
