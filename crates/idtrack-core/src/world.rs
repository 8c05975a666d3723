//! Ground truth: what the simulator (our Vicon room) knows exactly.

use crate::geometry::Pose2D;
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
