//! The follower stage: identified people and the scan's returns in, a [`FollowCommand`] out.
//!
//! The controller is asked for a command on each laser scan (the tracker's rate), with the scan's
//! returns as obstacles; odometry goes to the controller's search memory.

use idtrack_core::{FollowCommand, IdentifiedPerson, LaserScan, Pose2D, SensorMount, StopReason};
use idtrack_fusion::{FollowController, Obstacles};
use nalgebra::Point3;
use serde::Serialize;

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

/// What the follower did over a run (counts, not a log: memory stays flat).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FollowStats {
    pub commands: u64,
    pub stopped_target_lost: u64,
    pub stopped_identity_uncertain: u64,
    pub stopped_safety: u64,
    /// Stops because no scan came for `follow.max_scan_age_s`.
    pub stopped_sensor_stale: u64,
    /// Closest laser return ever seen, metres (infinity before any).
    pub closest_return_seen_m: f64,
}

impl Default for FollowStats {
    fn default() -> Self {
        FollowStats {
            commands: 0,
            stopped_target_lost: 0,
            stopped_identity_uncertain: 0,
            stopped_safety: 0,
            stopped_sensor_stale: 0,
            closest_return_seen_m: f64::INFINITY,
        }
    }
}

impl FollowStats {
    /// Share of the commands that were stops for `reason`.
    pub fn share(&self, reason: StopReason) -> f64 {
        let n = match reason {
            StopReason::TargetLost => self.stopped_target_lost,
            StopReason::IdentityUncertain => self.stopped_identity_uncertain,
            StopReason::SafetyStop => self.stopped_safety,
            StopReason::SensorStale => self.stopped_sensor_stale,
        };
        n as f64 / self.commands.max(1) as f64
    }
}

/// The controller and the laser's mount.
pub struct Follower {
    pub controller: FollowController,
    laser_mount: SensorMount,
    pub stats: FollowStats,
}

impl Follower {
    pub fn new(controller: FollowController, laser_mount: SensorMount) -> Self {
        Follower {
            controller,
            laser_mount,
            stats: FollowStats::default(),
        }
    }

    /// The laser moved on the robot (a mount learnt from the robot's transform tree).
    pub fn set_laser_mount(&mut self, m: SensorMount) {
        self.laser_mount = m;
    }

    pub fn on_odometry(&mut self, pose: Pose2D) {
        self.controller.set_odometry(pose);
    }

    /// A stop at `stamp` because the scans stopped coming (counted).
    pub fn stale(&mut self, stamp: idtrack_core::Stamp) -> FollowCommand {
        self.stats.commands += 1;
        self.stats.stopped_sensor_stale += 1;
        FollowCommand {
            stamp,
            twist: idtrack_core::Twist::ZERO,
            stop: Some(StopReason::SensorStale),
        }
    }

    /// The command for `scan`, given the people identified as of its stamp.
    pub fn on_scan(&mut self, scan: &LaserScan, people: &[IdentifiedPerson]) -> FollowCommand {
        // The scan's returns in the base frame, once: for the closest-return record and the
        // safety corridor.
        let returns: Vec<(f64, f64)> = returns_in_base(scan, &self.laser_mount).collect();
        if let Some(c) = closest_m(returns.iter().copied()) {
            self.stats.closest_return_seen_m = self.stats.closest_return_seen_m.min(c);
        }
        let obstacles = Obstacles::from_points(
            returns,
            self.controller.config().safety_corridor_half_width_m,
        );
        let cmd = self.controller.command_with(scan.stamp, people, &obstacles);
        self.stats.commands += 1;
        match cmd.stop {
            Some(StopReason::TargetLost) => self.stats.stopped_target_lost += 1,
            Some(StopReason::IdentityUncertain) => self.stats.stopped_identity_uncertain += 1,
            Some(StopReason::SafetyStop) => self.stats.stopped_safety += 1,
            Some(StopReason::SensorStale) => self.stats.stopped_sensor_stale += 1,
            None => {}
        }
        cmd
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use idtrack_core::{Frame, Stamp};

    pub(crate) fn scan(stamp: Stamp, ranges: Vec<f32>) -> LaserScan {
        LaserScan {
            stamp,
            frame: Frame::Laser,
            frame_id: String::new(),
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
}
