//! Ground truth: what the simulator (our Vicon room) knows exactly.

use crate::geometry::{Pose2D, Twist};
use crate::time::Stamp;
use serde::{Deserialize, Serialize};

/// One person's true state, in the world frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GroundTruthPerson {
    /// Stable numeric id (index in the scenario).
    pub id: u32,
    /// Identity name, the same string the face gallery uses.
    pub name: String,
    /// Body centre on the ground plane, world frame, metres.
    pub x: f64,
    pub y: f64,
    /// Height of the head centre above the ground, metres.
    pub z: f64,
    /// Body (torso) yaw, world frame, radians.
    pub body_yaw: f64,
    /// Head yaw, world frame, radians (the way the face points).
    pub head_yaw: f64,
    /// Whether at least one leg is hit by a laser beam this frame.
    pub visible_to_laser: bool,
    /// Whether any part of the person is seen by the camera this frame.
    pub visible_to_camera: bool,
    /// Whether the face is pasted into the RGB image this frame (facing, unoccluded, in view).
    #[serde(default)]
    pub face_visible: bool,
}

/// The robot's true state.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct RobotState {
    pub stamp: Stamp,
    /// True pose in the world.
    pub pose: Pose2D,
    /// Odometry pose (may drift from the true one).
    pub odom: Pose2D,
    /// Current velocity.
    pub twist: Twist,
}

impl RobotState {
    /// Every number of the state (pose, odometry, twist) in a fixed order, for checks that must
    /// cover all of them at once (finiteness before recording, bit-exact round trips).
    pub fn values(&self) -> [f64; 8] {
        [
            self.pose.x,
            self.pose.y,
            self.pose.theta,
            self.odom.x,
            self.odom.y,
            self.odom.theta,
            self.twist.linear,
            self.twist.angular,
        ]
    }
}

/// Ground truth at one instant: the robot and all people.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GroundTruthFrame {
    pub stamp: Stamp,
    pub robot: Pose2D,
    pub people: Vec<GroundTruthPerson>,
}

impl GroundTruthFrame {
    /// People positions in the robot base frame `(id, name, x, y)`: what a perfect tracker reports.
    pub fn people_in_base(&self) -> Vec<(u32, &str, f64, f64)> {
        self.people
            .iter()
            .map(|p| {
                let q = self
                    .robot
                    .inverse_transform_point(nalgebra::Point2::new(p.x, p.y));
                (p.id, p.name.as_str(), q.x, q.y)
            })
            .collect()
    }
}
