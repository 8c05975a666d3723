//! The thin adapter that closes the loop: a perception pipeline and a [`FollowController`] behind the
//! simulator's (or a robot's) [`Controller`] hook.
//!
//! Perception sees every message except ground truth; the controller is asked for a command on each
//! laser scan (the tracker's rate), with the closest laser return as the safety input; odometry
//! (`SensorMessage::Robot`) goes to the controller's search memory. Nothing here reads
//! [`ControlInput::ground_truth`] (nor the true pose in `RobotState`).

use crate::follow::{FollowController, Obstacles};
use idtrack_core::{
    ControlInput, Controller, FollowCommand, IdentifiedPerson, LaserScan, SensorMessage,
    SensorMount, Stamp, Twist,
};
use nalgebra::Point3;

/// A perception pipeline: sensor messages in, identified people (base frame) out.
pub trait Perception {
    /// Feed one message. Ground-truth messages are never passed in.
    fn on_message(&mut self, msg: &SensorMessage);
    /// The identified people as of `now`.
    fn people(&self, now: Stamp) -> Vec<IdentifiedPerson>;
}

/// Distance from the base origin (in the ground plane) to the closest valid laser return, metres.
/// Beams that are no return (inf, NaN, 0, out of range) are ignored.
pub fn closest_return_m(scan: &LaserScan, laser_mount: &SensorMount) -> Option<f64> {
    closest_m(returns_in_base(scan, laser_mount))
}

/// Distance from the base origin to the closest of `points` (base frame), metres.
fn closest_m(points: impl IntoIterator<Item = (f64, f64)>) -> Option<f64> {
    points
        .into_iter()
        .map(|(x, y)| x.hypot(y))
        .min_by(f64::total_cmp)
}

/// The scan's valid returns in the base frame (ground plane), metres.
pub fn returns_in_base(
    scan: &LaserScan,
    laser_mount: &SensorMount,
) -> impl Iterator<Item = (f64, f64)> {
    let iso = laser_mount.body_to_base();
    let (pts, _) = scan.points();
    pts.into_iter().map(move |(_, p)| {
        let q = iso * Point3::new(p.x, p.y, 0.0);
        (q.x, q.y)
    })
}

/// A robot that perceives with `P` and moves with a [`FollowController`].
pub struct FollowingRobot<P> {
    pub perception: P,
    pub controller: FollowController,
    laser_mount: SensorMount,
    /// Every command issued, in order (for scoring: stops, safety events).
    pub commands: Vec<FollowCommand>,
    /// Closest laser return ever seen while moving, metres.
    pub closest_return_seen_m: f64,
}

impl<P: Perception> FollowingRobot<P> {
    pub fn new(perception: P, controller: FollowController, laser_mount: SensorMount) -> Self {
        FollowingRobot {
            perception,
            controller,
            laser_mount,
            commands: Vec::new(),
            closest_return_seen_m: f64::INFINITY,
        }
    }

    /// Feed a message and, on a scan, compute a command.
    pub fn step(&mut self, msg: &SensorMessage) -> Option<Twist> {
        if matches!(msg, SensorMessage::GroundTruth(_)) {
            return None;
        }
        self.perception.on_message(msg);
        if let SensorMessage::Robot(r) = msg {
            self.controller.set_odometry(r.odom);
        }
        let SensorMessage::Scan(scan) = msg else {
            return None;
        };
        // The scan's returns in the base frame, once: for the closest-return record and the
        // safety corridor.
        let returns: Vec<(f64, f64)> = returns_in_base(scan, &self.laser_mount).collect();
        if let Some(c) = closest_m(returns.iter().copied()) {
            self.closest_return_seen_m = self.closest_return_seen_m.min(c);
        }
        let people = self.perception.people(scan.stamp);
        let obstacles = Obstacles::from_points(
            returns,
            self.controller.config().safety_corridor_half_width_m,
        );
        let cmd = self
            .controller
            .command_with(scan.stamp, &people, &obstacles);
        self.commands.push(cmd);
        Some(cmd.twist)
    }
}

impl<P: Perception> Controller for FollowingRobot<P> {
    fn on_message(&mut self, input: &ControlInput<'_>) -> Option<Twist> {
        self.step(input.message)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{FollowConfig, FollowMode};
    use idtrack_core::{Frame, GroundTruthFrame, Pose2D};

    fn scan(stamp: Stamp, ranges: Vec<f32>) -> LaserScan {
        LaserScan {
            stamp,
            frame: Frame::Laser,
            angle_min: 0.0,
            angle_increment: std::f32::consts::FRAC_PI_2,
            time_increment: 0.0,
            scan_time: 0.1,
            range_min: 0.1,
            range_max: 20.0,
            ranges,
            intensities: vec![],
        }
    }

    #[test]
    fn closest_return_is_from_the_base_origin_and_skips_bad_beams() {
        // Laser 0.2 m ahead of the base; beams at 0, 90, 180, 270 degrees.
        let m = SensorMount {
            x: 0.2,
            y: 0.0,
            z: 0.3,
            yaw: 0.0,
            pitch: 0.0,
        };
        let s = scan(Stamp::ZERO, vec![f32::NAN, 0.0, 0.5, f32::INFINITY]);
        // The 180-degree return at 0.5 m from the laser is 0.3 m behind the base origin.
        assert!((closest_return_m(&s, &m).unwrap() - 0.3).abs() < 1e-6);
        assert_eq!(closest_return_m(&scan(Stamp::ZERO, vec![]), &m), None);
    }

    struct Fixed(Vec<IdentifiedPerson>, usize);
    impl Perception for Fixed {
        fn on_message(&mut self, msg: &SensorMessage) {
            assert!(!matches!(msg, SensorMessage::GroundTruth(_)));
            self.1 += 1;
        }
        fn people(&self, _: Stamp) -> Vec<IdentifiedPerson> {
            self.0.clone()
        }
    }

    #[test]
    fn commands_on_scans_and_never_shows_ground_truth_to_perception() {
        let alice = IdentifiedPerson {
            stamp: Stamp::ZERO,
            name: Some("alice".into()),
            track_id: Some(1),
            x: 3.0,
            y: 0.0,
            z: 1.6,
            name_confidence: 1.0,
        };
        let ctl = FollowController::new(FollowConfig::with_mode(FollowMode::FollowTarget(
            "alice".into(),
        )))
        .unwrap();
        let mut robot = FollowingRobot::new(
            Fixed(vec![alice], 0),
            ctl,
            SensorMount {
                x: 0.0,
                y: 0.0,
                z: 0.3,
                yaw: 0.0,
                pitch: 0.0,
            },
        );
        let gt = SensorMessage::GroundTruth(GroundTruthFrame {
            stamp: Stamp::ZERO,
            robot: Pose2D::default(),
            people: vec![],
        });
        assert_eq!(robot.step(&gt), None);
        let mut last = None;
        for k in 1..20 {
            last = robot.step(&SensorMessage::Scan(scan(
                Stamp::from_secs_f64(k as f64 * 0.1),
                vec![2.9, 5.0, 5.0, 5.0],
            )));
        }
        assert!(last.unwrap().linear > 0.5);
        assert_eq!(robot.perception.1, 19);
        assert_eq!(robot.commands.len(), 19);
        assert!((robot.closest_return_seen_m - 2.9).abs() < 1e-6);
    }
}
