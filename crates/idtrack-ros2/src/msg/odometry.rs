//! `nav_msgs/msg/Odometry`, and its conversion to the pipeline's planar odometry.

use super::geometry::{rotation, PoseWithCovariance, TwistWithCovariance};
use super::Header;
use idtrack_core::{Pose2D, Twist};
use serde::{Deserialize, Serialize};

/// `nav_msgs/msg/Odometry`: `std_msgs/Header header`, `string child_frame_id`,
/// `geometry_msgs/PoseWithCovariance pose` (in `header.frame_id`),
/// `geometry_msgs/TwistWithCovariance twist` (in `child_frame_id`).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Odometry {
    pub header: Header,
    pub child_frame_id: String,
    pub pose: PoseWithCovariance,
    pub twist: TwistWithCovariance,
}

impl Odometry {
    /// The planar odometry: x, y, the yaw of the orientation (whatever its roll and pitch), the
    /// forward speed and the yaw rate. Refused (the reason names `topic` and the field): a bad
    /// stamp, an empty `header.frame_id` (the node publishes people in that frame), a
    /// non-finite value the pipeline reads, a quaternion tf2 would refuse.
    pub fn to_odometry(&self, topic: &str) -> Result<idtrack_core::Odometry, String> {
        let stamp = self
            .header
            .stamp
            .to_stamp()
            .map_err(|e| format!("{topic}: header.stamp: {e}"))?;
        if self.header.frame_id.is_empty() {
            return Err(format!("{topic}: header.frame_id is empty"));
        }
        let p = &self.pose.pose;
        let t = &self.twist.twist;
        for (field, v) in [
            ("pose.pose.position.x", p.position.x),
            ("pose.pose.position.y", p.position.y),
            ("twist.twist.linear.x", t.linear.x),
            ("twist.twist.angular.z", t.angular.z),
        ] {
            if !v.is_finite() {
                return Err(format!("{topic}: {field} is {v}"));
            }
        }
        let r =
            rotation(&p.orientation).map_err(|e| format!("{topic}: pose.pose.orientation: {e}"))?;
        Ok(idtrack_core::Odometry {
            stamp,
            odom: Pose2D::new(p.position.x, p.position.y, r.euler_angles().2),
            twist: Twist::new(t.linear.x, t.angular.z),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msg::{Quaternion, Time};

    fn odom(x: f64, yaw: f64) -> Odometry {
        let mut o = Odometry {
            header: Header {
                stamp: Time { sec: 3, nanosec: 0 },
                frame_id: "odom".into(),
            },
            child_frame_id: "base_link".into(),
            ..Default::default()
        };
        o.pose.pose.position.x = x;
        o.pose.pose.orientation = Quaternion::from_yaw(yaw);
        o.twist.twist.linear.x = 0.4;
        o.twist.twist.angular.z = -0.1;
        o
    }

    #[test]
    fn odometry_converts_and_bad_messages_are_refused_with_their_field() {
        let o = odom(1.5, 2.0).to_odometry("/odom").unwrap();
        assert_eq!(o.stamp.nanos(), 3_000_000_000);
        assert!((o.odom.x - 1.5).abs() < 1e-12 && (o.odom.theta - 2.0).abs() < 1e-12);
        assert_eq!((o.twist.linear, o.twist.angular), (0.4, -0.1));
        // Unread fields may be anything.
        let mut z = odom(1.5, 2.0);
        z.pose.pose.position.z = f64::NAN;
        z.pose.covariance[0][0] = f64::NAN;
        assert!(z.to_odometry("/odom").is_ok());

        let err = |o: Odometry| o.to_odometry("/odom").unwrap_err();
        assert!(err(odom(f64::NAN, 0.0)).contains("pose.pose.position.x"));
        let mut q = odom(0.0, 0.0);
        q.pose.pose.orientation = Quaternion {
            w: 0.0,
            ..Default::default()
        };
        assert!(err(q).contains("orientation"));
        let mut f = odom(0.0, 0.0);
        f.header.frame_id.clear();
        assert!(err(f).contains("frame_id"));
        let mut s = odom(0.0, 0.0);
        s.header.stamp.nanosec = 1_000_000_000;
        assert!(err(s).contains("header.stamp"));
        let mut v = odom(0.0, 0.0);
        v.twist.twist.angular.z = f64::INFINITY;
        assert!(err(v).starts_with("/odom: twist.twist.angular.z"));
    }
}
