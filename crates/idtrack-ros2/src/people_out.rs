//! The pipeline's answer to one scan as a `people_msgs/msg/People`.
//!
//! The pipeline works in the base frame. With odometry (or a `/tf` fixed frame) the people go
//! out in that fixed frame, moved by the base pose the scan was tracked with, so they stay put
//! while the robot drives (what Nav2's social layers expect). Without, the only frame the node
//! can name is the scan's own `frame_id`: positions and velocities are moved into the laser
//! frame with the laser mount, a rotation by its yaw and a shift by its position, heights
//! measured from the laser's plane.

use crate::msg::{Header, People, Person, Point, Time};
use idtrack_core::{IdentifiedPerson, Pose2D, SensorMount, Stamp, Track};
use idtrack_track::legs::base_to_laser;
use nalgebra::Point2;

/// Tag names every person carries, in this order.
pub const TAG_TRACK_ID: &str = "track_id";
pub const TAG_NAME_CONFIDENCE: &str = "name_confidence";

/// The frame people go out in, and how base-frame positions get there.
#[derive(Debug, Clone, PartialEq)]
pub enum Placement {
    /// The scan's frame, through the laser's mount in the base frame.
    Laser {
        frame_id: String,
        mount: SensorMount,
    },
    /// A fixed frame (odometry's, or `/tf`'s), with the base's pose in it.
    Fixed { frame_id: String, base: Pose2D },
}

impl Placement {
    pub fn frame_id(&self) -> &str {
        match self {
            Placement::Laser { frame_id, .. } | Placement::Fixed { frame_id, .. } => frame_id,
        }
    }

    fn position(&self, x: f64, y: f64, z: f64) -> Point {
        match self {
            Placement::Laser { mount, .. } => {
                let p = base_to_laser(mount, x, y);
                Point {
                    x: p.x,
                    y: p.y,
                    z: z - mount.z,
                }
            }
            Placement::Fixed { base, .. } => {
                let p = base.transform_point(Point2::new(x, y));
                Point { x: p.x, y: p.y, z }
            }
        }
    }

    /// A velocity turns with the frame but does not shift.
    fn velocity(&self, vx: f64, vy: f64) -> Point {
        let (s, c) = match self {
            Placement::Laser { mount, .. } => (-mount.yaw).sin_cos(),
            Placement::Fixed { base, .. } => base.theta.sin_cos(),
        };
        Point {
            x: c * vx - s * vy,
            y: s * vx + c * vy,
            z: 0.0,
        }
    }
}

/// One `People` message: `people` (base frame) at `stamp`, placed by `placement`. `tracks` are
/// the tracker's current tracks (base frame), for velocity and reliability; a person without a
/// track (the face + depth baseline has none) gets zero velocity and reliability 1.
pub fn people_message(
    stamp: Stamp,
    placement: &Placement,
    people: &[IdentifiedPerson],
    tracks: &[Track],
) -> People {
    let people = people
        .iter()
        .map(|p| {
            let track = p.track_id.and_then(|id| tracks.iter().find(|t| t.id == id));
            let (vx, vy) = track.map_or((0.0, 0.0), |t| (t.vx, t.vy));
            Person {
                name: p.name.clone().unwrap_or_default(),
                position: placement.position(p.x, p.y, p.z),
                velocity: placement.velocity(vx, vy),
                reliability: track.map_or(1.0, reliability),
                tagnames: vec![TAG_TRACK_ID.into(), TAG_NAME_CONFIDENCE.into()],
                tags: vec![
                    p.track_id.map(|id| id.to_string()).unwrap_or_default(),
                    format!("{}", p.name_confidence),
                ],
            }
        })
        .collect();
    People {
        header: Header {
            stamp: Time::from_stamp(stamp),
            frame_id: placement.frame_id().into(),
        },
        people,
    }
}

/// The share of the track's frames in which it was detected, in (0, 1]: 1 for a person seen in
/// every scan, falling while the track coasts through an occlusion.
fn reliability(t: &Track) -> f64 {
    (t.hits as f64 / (t.age as f64 + 1.0)).clamp(0.0, 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn track(id: u64, vx: f64, vy: f64) -> Track {
        Track {
            id,
            stamp: Stamp::ZERO,
            x: 0.0,
            y: 0.0,
            z: 0.0,
            vx,
            vy,
            covariance: [0.0; 4],
            age: 3,
            hits: 2,
            misses: 1,
            is_occluded: true,
            confirmed: true,
        }
    }

    #[test]
    fn people_move_into_the_laser_frame_with_their_tags() {
        // The laser 0.2 m ahead of the base at 0.3 m, turned left by 90 degrees.
        let laser = SensorMount {
            x: 0.2,
            y: 0.0,
            z: 0.3,
            yaw: std::f64::consts::FRAC_PI_2,
            pitch: 0.0,
        };
        let people = [
            IdentifiedPerson {
                stamp: Stamp::ZERO,
                name: Some("alice".into()),
                track_id: Some(7),
                x: 1.2,
                y: 0.5,
                z: 1.0,
                name_confidence: 0.75,
            },
            IdentifiedPerson {
                stamp: Stamp::ZERO,
                name: None,
                track_id: None,
                x: 0.2,
                y: -2.0,
                z: 0.0,
                name_confidence: 0.0,
            },
        ];
        let m = people_message(
            Stamp::from_nanos(1_500_000_000),
            &Placement::Laser {
                frame_id: "front_laser".into(),
                mount: laser,
            },
            &people,
            &[track(7, 1.0, 0.0)],
        );
        assert_eq!(m.header.frame_id, "front_laser");
        assert_eq!(
            (m.header.stamp.sec, m.header.stamp.nanosec),
            (1, 500_000_000)
        );
        let a = &m.people[0];
        assert_eq!(a.name, "alice");
        // 1 m ahead and 0.5 m left of the laser is, for a laser looking left, 0.5 m ahead and
        // 1 m to its right.
        assert!((a.position.x - 0.5).abs() < 1e-12 && (a.position.y + 1.0).abs() < 1e-12);
        assert!((a.position.z - 0.7).abs() < 1e-12);
        // Walking forward in the base frame is walking right for the laser.
        assert!(a.velocity.x.abs() < 1e-12 && (a.velocity.y + 1.0).abs() < 1e-12);
        assert_eq!(a.reliability, 0.5);
        assert_eq!(a.tag(TAG_TRACK_ID), Some("7"));
        assert_eq!(a.tag(TAG_NAME_CONFIDENCE), Some("0.75"));
        let b = &m.people[1];
        assert_eq!(b.name, "");
        assert_eq!(b.tag(TAG_TRACK_ID), Some(""));
        assert_eq!((b.velocity, b.reliability), (Point::default(), 1.0));
        assert!((b.position.x + 2.0).abs() < 1e-12 && b.position.y.abs() < 1e-12);

        // The same people in the odometry frame, the base at (1, 2) turned left by 90 degrees:
        // 1.2 m ahead and 0.5 m left of it is 0.5 m west and 1.2 m north of it.
        let m = people_message(
            Stamp::from_nanos(1_500_000_000),
            &Placement::Fixed {
                frame_id: "odom".into(),
                base: Pose2D::new(1.0, 2.0, std::f64::consts::FRAC_PI_2),
            },
            &people,
            &[track(7, 1.0, 0.0)],
        );
        assert_eq!(m.header.frame_id, "odom");
        let a = &m.people[0];
        assert!((a.position.x - 0.5).abs() < 1e-12 && (a.position.y - 3.2).abs() < 1e-12);
        // Heights stay the base frame's (its origin is on the floor plane of the fixed frame).
        assert_eq!(a.position.z, 1.0);
        // Walking forward in the base frame is walking north.
        assert!(a.velocity.x.abs() < 1e-12 && (a.velocity.y - 1.0).abs() < 1e-12);
        assert_eq!(m.people[1].velocity, Point::default());
    }
}
