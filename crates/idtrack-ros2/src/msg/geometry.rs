//! `geometry_msgs`: the points, rotations, poses and transforms the other messages are made of,
//! and the one check every rotation a peer sends goes through ([`rotation`]).

use nalgebra::{Isometry3, Quaternion as NaQuaternion, Translation3, UnitQuaternion};
use serde::{Deserialize, Serialize};

/// `geometry_msgs/msg/Point`: `float64 x, y, z`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Point {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

/// `geometry_msgs/msg/Vector3`: `float64 x, y, z` (same layout as `Point`, another meaning).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Vector3 {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

/// `geometry_msgs/msg/Quaternion`: `float64 x, y, z, w` (`w` defaults to 1 in the .msg file).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub w: f64,
}

impl Default for Quaternion {
    fn default() -> Self {
        Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        }
    }
}

impl Quaternion {
    /// The rotation by `yaw` about z.
    pub fn from_yaw(yaw: f64) -> Quaternion {
        let (s, c) = (yaw / 2.0).sin_cos();
        Quaternion {
            x: 0.0,
            y: 0.0,
            z: s,
            w: c,
        }
    }
}

/// How far `|q|²` may be from 1, as tf2's `setTransform` allows before it refuses a transform
/// (its `QUATERNION_NORMALIZATION_TOLERANCE`); within it the quaternion is normalised.
pub const QUATERNION_TOLERANCE: f64 = 1e-2;

/// The rotation of `q`, or why it is not one (a non-finite component, or a norm off 1: a zero
/// quaternion from a driver that never set its orientation is the usual case).
pub fn rotation(q: &Quaternion) -> Result<UnitQuaternion<f64>, String> {
    let v = [q.x, q.y, q.z, q.w];
    if !v.iter().all(|c| c.is_finite()) {
        return Err(format!("quaternion {v:?} is not finite"));
    }
    let n2: f64 = v.iter().map(|c| c * c).sum();
    if (n2 - 1.0).abs() > QUATERNION_TOLERANCE {
        return Err(format!(
            "quaternion {v:?} is not normalised (|q|² = {n2}; tf2 refuses beyond ±{QUATERNION_TOLERANCE})"
        ));
    }
    Ok(UnitQuaternion::from_quaternion(NaQuaternion::new(
        q.w, q.x, q.y, q.z,
    )))
}

/// `geometry_msgs/msg/Pose`: `Point position`, `Quaternion orientation`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    pub position: Point,
    pub orientation: Quaternion,
}

/// `geometry_msgs/msg/Twist`: `Vector3 linear`, `Vector3 angular`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Twist {
    pub linear: Vector3,
    pub angular: Vector3,
}

/// A 6x6 row-major covariance, `float64[36]` on the wire: serde has no impl for `[f64; 36]`, and
/// nested fixed arrays encode in CDR exactly as the flat one (no length, no padding between
/// rows), which the golden bytes check.
pub type Covariance = [[f64; 6]; 6];

/// `geometry_msgs/msg/PoseWithCovariance`: `Pose pose`, `float64[36] covariance`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct PoseWithCovariance {
    pub pose: Pose,
    pub covariance: Covariance,
}

/// `geometry_msgs/msg/TwistWithCovariance`: `Twist twist`, `float64[36] covariance`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct TwistWithCovariance {
    pub twist: Twist,
    pub covariance: Covariance,
}

/// `geometry_msgs/msg/Transform`: `Vector3 translation`, `Quaternion rotation`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Transform {
    pub translation: Vector3,
    pub rotation: Quaternion,
}

impl Transform {
    /// The rigid transform, or why it is not one (see [`rotation`]; a non-finite translation).
    pub fn to_iso(&self) -> Result<Isometry3<f64>, String> {
        let t = self.translation;
        if ![t.x, t.y, t.z].iter().all(|v| v.is_finite()) {
            return Err(format!(
                "translation [{}, {}, {}] is not finite",
                t.x, t.y, t.z
            ));
        }
        Ok(Isometry3::from_parts(
            Translation3::new(t.x, t.y, t.z),
            rotation(&self.rotation)?,
        ))
    }
}

/// `geometry_msgs/msg/TransformStamped`: `std_msgs/Header header`, `string child_frame_id`,
/// `Transform transform` (the pose of `child_frame_id` in `header.frame_id`).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct TransformStamped {
    pub header: super::Header,
    pub child_frame_id: String,
    pub transform: Transform,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotations_are_checked_as_tf2_does() {
        let yaw = 0.7;
        let r = rotation(&Quaternion::from_yaw(yaw)).unwrap();
        assert!((r.euler_angles().2 - yaw).abs() < 1e-12);
        // Slightly off 1 (a float32 round trip) is normalised, as tf2 does.
        let mut q = Quaternion::from_yaw(yaw);
        q.w *= 1.001;
        assert!((rotation(&q).unwrap().euler_angles().2 - yaw).abs() < 1e-3);
        for bad in [
            Quaternion {
                w: 0.0,
                ..Default::default()
            },
            Quaternion {
                x: f64::NAN,
                ..Default::default()
            },
            Quaternion {
                w: f64::INFINITY,
                ..Default::default()
            },
            Quaternion {
                w: 1.2,
                ..Default::default()
            },
        ] {
            assert!(rotation(&bad).is_err(), "{bad:?}");
        }
        let mut t = Transform::default();
        assert!(t.to_iso().is_ok());
        t.translation.y = f64::NEG_INFINITY;
        assert!(t.to_iso().unwrap_err().contains("translation"));
    }
}
