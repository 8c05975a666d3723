//! The message stream a robot (real, replayed or simulated) produces, and the controller hook that
//! closes the loop.

use crate::geometry::Twist;
use crate::sensor::{CameraInfo, DepthImage, LaserScan, RgbImage};
use crate::time::Stamp;
use crate::world::{GroundTruthFrame, RobotState};
use serde::{Deserialize, Serialize};

/// One timestamped message of a run. Streams have their own rates; a run is these in stamp order.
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
    /// Odometry and true robot state.
    Robot(RobotState),
    /// Ground truth of all people at this stamp (not visible to perception methods).
    GroundTruth(GroundTruthFrame),
    /// A velocity command sent to the base.
    Command {
        stamp: Stamp,
        twist: Twist,
    },
}

impl SensorMessage {
    pub fn stamp(&self) -> Stamp {
        match self {
            SensorMessage::Scan(m) => m.stamp,
            SensorMessage::Rgb(m) => m.stamp,
            SensorMessage::Depth(m) => m.stamp,
            SensorMessage::CameraInfo { stamp, .. } => *stamp,
            SensorMessage::Robot(m) => m.stamp,
            SensorMessage::GroundTruth(m) => m.stamp,
            SensorMessage::Command { stamp, .. } => *stamp,
        }
    }
}

/// What the robot knows when a controller is asked for a command.
pub struct ControlInput<'a> {
    pub stamp: Stamp,
    /// The sensor message that just arrived (scan, image, odometry, ...).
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
