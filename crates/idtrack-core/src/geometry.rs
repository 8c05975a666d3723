//! Frames and rigid transforms.
//!
//! Conventions follow ROS REP 103/105: the robot base frame has x forward, y left, z up; the camera
//! optical frame has z forward, x right, y down. Planar poses are [`Pose2D`]; 3D mounts are
//! `nalgebra::Isometry3`.

use nalgebra::{
    Isometry2, Isometry3, Point2, Point3, Translation3, UnitQuaternion, Vector2, Vector3,
};
use serde::{Deserialize, Serialize};

/// Named coordinate frames. Data says which frame it is in; nothing is implied.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Frame {
    /// The fixed world (simulator / motion-capture) frame.
    World,
    /// The robot base, on the ground between the wheels.
    Base,
    /// The 2D laser scanner.
    Laser,
    /// The camera optical frame (z forward, x right, y down).
    CameraOptical,
}

impl Frame {
    /// The ROS `frame_id` string for this frame.
    pub fn ros_name(self) -> &'static str {
        match self {
            Frame::World => "world",
            Frame::Base => "base_link",
            Frame::Laser => "laser",
            Frame::CameraOptical => "camera_color_optical_frame",
        }
    }
}

/// A planar pose (x, y in metres, theta in radians, counter-clockwise from +x).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Pose2D {
    pub x: f64,
    pub y: f64,
    pub theta: f64,
}

impl Pose2D {
    pub fn new(x: f64, y: f64, theta: f64) -> Self {
        Pose2D { x, y, theta }
    }
    pub fn iso(&self) -> Isometry2<f64> {
        Isometry2::new(Vector2::new(self.x, self.y), self.theta)
    }
    pub fn from_iso(iso: &Isometry2<f64>) -> Self {
        Pose2D::new(iso.translation.x, iso.translation.y, iso.rotation.angle())
    }
    /// Map a point given in this pose's local frame into the parent frame.
    pub fn transform_point(&self, p: Point2<f64>) -> Point2<f64> {
        self.iso() * p
    }
    /// Map a point of the parent frame into this pose's local frame.
    pub fn inverse_transform_point(&self, p: Point2<f64>) -> Point2<f64> {
        self.iso().inverse_transform_point(&p)
    }
    /// The same pose as a 3D isometry on the ground plane (z = 0).
    pub fn iso3(&self) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::new(self.x, self.y, 0.0),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), self.theta),
        )
    }
}

/// A commanded or measured planar velocity of a differential-drive base (`geometry_msgs/Twist` with
/// only linear.x and angular.z).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Twist {
    /// Forward speed, m/s.
    pub linear: f64,
    /// Yaw rate, rad/s, counter-clockwise positive.
    pub angular: f64,
}

impl Twist {
    pub const ZERO: Twist = Twist {
        linear: 0.0,
        angular: 0.0,
    };
    pub fn new(linear: f64, angular: f64) -> Self {
        Twist { linear, angular }
    }
}

/// Wrap an angle to (-pi, pi].
pub fn wrap_angle(a: f64) -> f64 {
    let mut r = a.rem_euclid(std::f64::consts::TAU);
    if r > std::f64::consts::PI {
        r -= std::f64::consts::TAU;
    }
    r
}

/// Where a sensor sits on the robot: a fixed transform from the sensor frame to the base frame.
/// The default is a level sensor at the base origin.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct SensorMount {
    /// Position of the sensor origin in the base frame, metres.
    pub x: f64,
    pub y: f64,
    pub z: f64,
    /// Yaw of the sensor about the base z axis, radians.
    pub yaw: f64,
    /// Downward tilt (pitch) of the sensor's forward axis, radians; positive looks down.
    #[serde(default)]
    pub pitch: f64,
}

impl SensorMount {
    /// Transform from the sensor's body frame (x forward, y left, z up) to the base frame.
    pub fn body_to_base(&self) -> Isometry3<f64> {
        let rot = UnitQuaternion::from_euler_angles(0.0, self.pitch, self.yaw);
        Isometry3::from_parts(Translation3::new(self.x, self.y, self.z), rot)
    }

    /// Transform from a camera optical frame (z forward, x right, y down) mounted here to the base
    /// frame.
    pub fn optical_to_base(&self) -> Isometry3<f64> {
        self.body_to_base() * optical_to_body()
    }
}

/// Rotation that maps optical-frame axes (z fwd, x right, y down) to body axes (x fwd, y left, z up).
pub fn optical_to_body() -> Isometry3<f64> {
    // body x = optical z, body y = -optical x, body z = -optical y
    let m = nalgebra::Matrix3::new(0.0, 0.0, 1.0, -1.0, 0.0, 0.0, 0.0, -1.0, 0.0);
    let rot = UnitQuaternion::from_matrix(&m);
    Isometry3::from_parts(Translation3::identity(), rot)
}

/// Heading of a point in a planar frame, `atan2(y, x)`: the quantity SNNTS compares.
pub fn heading(x: f64, y: f64) -> f64 {
    y.atan2(x)
}

/// Convenience: a 3D point from a 2D one at height `z`.
pub fn lift(p: Point2<f64>, z: f64) -> Point3<f64> {
    Point3::new(p.x, p.y, z)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{FRAC_PI_2, PI};

    #[test]
    fn pose_round_trip() {
        let p = Pose2D::new(1.0, 2.0, FRAC_PI_2);
        let local = Point2::new(1.0, 0.0);
        let w = p.transform_point(local);
        assert!((w.x - 1.0).abs() < 1e-12 && (w.y - 3.0).abs() < 1e-12);
        let back = p.inverse_transform_point(w);
        assert!((back - local).norm() < 1e-12);
    }

    #[test]
    fn wrap() {
        assert!((wrap_angle(3.0 * PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(-3.0 * PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(0.5) - 0.5).abs() < 1e-12);
    }

    #[test]
    fn optical_axes() {
        let m = SensorMount {
            x: 0.1,
            y: 0.0,
            z: 1.2,
            yaw: 0.0,
            pitch: 0.0,
        };
        let t = m.optical_to_base();
        // A point 2 m straight ahead of the camera (optical +z) is 2 m ahead of the base at camera height.
        let p = t * Point3::new(0.0, 0.0, 2.0);
        assert!((p - Point3::new(2.1, 0.0, 1.2)).norm() < 1e-12);
        // Optical +x (image right) is base -y (robot's right).
        let r = t * Point3::new(1.0, 0.0, 0.0);
        assert!((r - Point3::new(0.1, -1.0, 1.2)).norm() < 1e-12);
        // Optical +y (image down) is base -z.
        let d = t * Point3::new(0.0, 1.0, 0.0);
        assert!((d - Point3::new(0.1, 0.0, 0.2)).norm() < 1e-12);
    }
}
