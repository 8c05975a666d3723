//! Where the robot and its laser are: the base pose in a fixed frame at each stamp and the laser's
//! mount, from whatever the robot gives (wheel odometry messages, a `/tf` tree with a fixed frame
//! such as `odom`, `/tf_static` mounts), with odometry gaps and jumps counted and survived.
//!
//! The tracker tracks in the fixed frame, so static structure stays put while the robot drives
//! (issue: a laser swept over walls makes them look like moving people in the laser frame).
//!
//! Jumps: a real base's odometry is reset now and then (a driver restart, a localisation
//! correction published on the wrong frame). A pose that moved further between two lookups than
//! `max_speed` / `max_yaw_rate` allow is taken as a jump, not as motion: the correction from
//! then on keeps the pose continuous (the robot is taken not to have moved across it), so tracks
//! do not fly off. Each is counted.

use idtrack_core::{LaserScan, Pose2D, SensorMessage, SensorMount, Stamp, TfBuffer, TfError};
use idtrack_track::OdomBuffer;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Where the base pose comes from and what counts as an odometry fault.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FramesConfig {
    /// Track in this frame of the `/tf` tree (`odom`); empty: use odometry messages.
    pub fixed_frame: String,
    /// The robot's base frame in the `/tf` tree: the laser mount is looked up from it, and with a
    /// fixed frame the base pose is. ROS's REP 105 name.
    pub base_frame: String,
    /// Odometry messages further apart than this are a gap (counted), seconds.
    pub max_odom_gap: f64,
    /// Faster than this between two lookups is a jump, not motion: m/s and rad/s (about twice
    /// what indoor bases reach).
    pub max_speed: f64,
    pub max_yaw_rate: f64,
}

impl Default for FramesConfig {
    fn default() -> Self {
        FramesConfig {
            fixed_frame: String::new(),
            base_frame: "base_link".into(),
            max_odom_gap: 0.5,
            max_speed: 3.0,
            max_yaw_rate: 4.0,
        }
    }
}

/// What the frames did with the data.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct FrameStats {
    pub odometry_messages: u64,
    /// Non-finite odometry, refused.
    pub bad_odometry: u64,
    /// Odometry messages more than `max_odom_gap` apart (or a stamp going back).
    pub odom_gaps: u64,
    /// Poses that jumped further than the robot can move (see the module docs).
    pub odom_jumps: u64,
    /// Base-pose lookups in the fixed frame that failed (missing or stale `/tf`); the last
    /// pose is held.
    pub tf_failures: u64,
    /// Transforms refused by the transform tree (non-finite, empty names).
    pub bad_transforms: u64,
}

/// The robot's frames over time. Feed it every message in stamp order ([`Frames::on_message`]),
/// then ask for a stamp a little behind the newest message so that interpolation has the
/// message after it.
#[derive(Debug, Clone)]
pub struct Frames {
    config: FramesConfig,
    tf: TfBuffer,
    odom: OdomBuffer,
    last_odom: Option<Stamp>,
    /// The last odometry message's raw pose and the pose given out for it.
    last_odom_pose: Option<(Pose2D, Pose2D)>,
    /// Correction applied to raw odometry after jumps (`None` until the first: poses are then
    /// given out bit for bit as they came).
    odom_correction: Option<Pose2D>,
    /// Correction applied to fixed-frame lookups after jumps (identity until the first).
    correction: Pose2D,
    last_pose: Option<(Stamp, Pose2D, Pose2D)>,
    /// Laser mounts found in the tree, by the scan's frame id.
    mounts: BTreeMap<String, SensorMount>,
    last_tf_error: Option<TfError>,
    stats: FrameStats,
}

fn wrap(a: f64) -> f64 {
    idtrack_core::wrap_angle(a)
}

/// `a * b` for planar poses.
fn compose(a: Pose2D, b: Pose2D) -> Pose2D {
    Pose2D::from_iso(&(a.iso() * b.iso()))
}

/// A mount from a 3D transform (the sensor frame's pose in the base frame): x, y, z, the yaw,
/// and the pitch (positive looks down, as [`SensorMount`] has it).
pub fn mount_from_iso(t: &nalgebra::Isometry3<f64>) -> SensorMount {
    let (_roll, pitch, yaw) = t.rotation.euler_angles();
    SensorMount {
        x: t.translation.x,
        y: t.translation.y,
        z: t.translation.z,
        yaw,
        pitch,
    }
}

impl Frames {
    pub fn new(config: FramesConfig) -> Self {
        Frames {
            config,
            tf: TfBuffer::default(),
            odom: OdomBuffer::default(),
            last_odom: None,
            last_odom_pose: None,
            odom_correction: None,
            correction: Pose2D::default(),
            last_pose: None,
            mounts: BTreeMap::new(),
            last_tf_error: None,
            stats: FrameStats::default(),
        }
    }

    pub fn config(&self) -> &FramesConfig {
        &self.config
    }
    pub fn stats(&self) -> FrameStats {
        let mut s = self.stats;
        s.bad_transforms = self.tf.stats().rejected;
        s
    }
    /// Why the last fixed-frame lookup failed, if one did.
    pub fn last_tf_error(&self) -> Option<&TfError> {
        self.last_tf_error.as_ref()
    }
    pub fn tf(&self) -> &TfBuffer {
        &self.tf
    }
    fn uses_tf(&self) -> bool {
        !self.config.fixed_frame.is_empty()
    }

    /// Takes odometry and transforms; other messages are ignored.
    pub fn on_message(&mut self, m: &SensorMessage) {
        match m {
            SensorMessage::Odometry(o) => {
                if !o.values().iter().all(|v| v.is_finite()) {
                    self.stats.bad_odometry += 1;
                    return;
                }
                self.stats.odometry_messages += 1;
                let raw = o.odom;
                if let (Some(last), Some((last_raw, last_pose))) =
                    (self.last_odom, self.last_odom_pose)
                {
                    let dt = o.stamp.secs_since(last);
                    if !(0.0..=self.config.max_odom_gap).contains(&dt) {
                        self.stats.odom_gaps += 1;
                    }
                    if self.is_jump(last_raw, raw, dt.max(0.0)) {
                        self.stats.odom_jumps += 1;
                        // From now on raw poses map so that this one lands on the last pose.
                        self.odom_correction =
                            Some(compose(last_pose, Pose2D::from_iso(&raw.iso().inverse())));
                    }
                }
                let pose = match self.odom_correction {
                    Some(c) => compose(c, raw),
                    None => raw,
                };
                self.last_odom = Some(o.stamp);
                self.last_odom_pose = Some((raw, pose));
                self.odom.push(o.stamp, pose);
            }
            SensorMessage::Transforms {
                transforms,
                is_static,
                ..
            } => {
                for t in transforms {
                    self.tf.insert(t, *is_static);
                }
            }
            _ => {}
        }
    }

    /// Whether the base went from `a` to `b` in `dt` seconds faster than it can.
    fn is_jump(&self, a: Pose2D, b: Pose2D, dt: f64) -> bool {
        let step = compose(Pose2D::from_iso(&a.iso().inverse()), b);
        step.x.hypot(step.y) > self.config.max_speed * dt + 0.05
            || wrap(step.theta).abs() > self.config.max_yaw_rate * dt + 0.05
    }

    /// The pose of the last odometry message, jumps taken out (bit for bit the message's until
    /// the first jump).
    pub fn latest_odometry(&self) -> Option<Pose2D> {
        self.last_odom_pose.map(|(_, p)| p)
    }

    /// Whether anything has said how the robot moves (odometry, or the fixed frame's tree).
    pub fn has_motion(&self) -> bool {
        if self.uses_tf() {
            self.tf.has_frame(&self.config.fixed_frame)
        } else {
            !self.odom.is_empty()
        }
    }

    /// The laser's mount in the base frame from the transform tree (`base_frame` <- the scan's
    /// `frame_id`), once known; `None` when the tree does not hold it (then a configured mount
    /// is used). Found once per frame id: mounts do not move.
    pub fn laser_mount(&mut self, scan: &LaserScan) -> Option<SensorMount> {
        if scan.frame_id.is_empty() {
            return None;
        }
        if let Some(m) = self.mounts.get(&scan.frame_id) {
            return Some(*m);
        }
        let t = self
            .tf
            .lookup(&self.config.base_frame, &scan.frame_id, scan.stamp)
            .ok()?;
        let m = mount_from_iso(&t);
        self.mounts.insert(scan.frame_id.clone(), m);
        Some(m)
    }

    fn raw_pose(&mut self, stamp: Stamp) -> Option<Pose2D> {
        if !self.uses_tf() {
            return self.odom.at(stamp);
        }
        match self
            .tf
            .lookup(&self.config.fixed_frame, &self.config.base_frame, stamp)
        {
            Ok(t) => {
                self.last_tf_error = None;
                let (_, _, yaw) = t.rotation.euler_angles();
                Some(Pose2D::new(t.translation.x, t.translation.y, yaw))
            }
            Err(e) => {
                self.stats.tf_failures += 1;
                self.last_tf_error = Some(e);
                None
            }
        }
    }

    /// The base pose in the fixed frame at `stamp`, jumps taken out. `None` before any odometry
    /// (or while the fixed frame cannot be looked up at all): the tracker then holds the last.
    pub fn base_pose(&mut self, stamp: Stamp) -> Option<Pose2D> {
        let raw = self.raw_pose(stamp)?;
        if !self.uses_tf() {
            // Odometry messages had their jumps taken out as they came.
            return Some(raw);
        }
        let mut pose = compose(self.correction, raw);
        match self.last_pose {
            Some((last_stamp, last_raw, last_pose)) => {
                let dt = stamp.secs_since(last_stamp);
                if dt >= 0.0 {
                    if self.is_jump(last_raw, raw, dt) {
                        self.stats.odom_jumps += 1;
                        self.correction =
                            compose(last_pose, Pose2D::from_iso(&raw.iso().inverse()));
                        pose = last_pose;
                    }
                    self.last_pose = Some((stamp, raw, pose));
                }
            }
            None => self.last_pose = Some((stamp, raw, pose)),
        }
        Some(pose)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use idtrack_core::{FrameTransform, Odometry, Twist};
    use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

    fn odom(t: f64, x: f64, theta: f64) -> SensorMessage {
        SensorMessage::Odometry(Odometry {
            stamp: Stamp::from_secs_f64(t),
            odom: Pose2D::new(x, 0.0, theta),
            twist: Twist::ZERO,
        })
    }

    fn tf(t: f64, parent: &str, child: &str, x: f64, z: f64, yaw: f64) -> FrameTransform {
        FrameTransform {
            stamp: Stamp::from_secs_f64(t),
            parent: parent.into(),
            child: child.into(),
            transform: Isometry3::from_parts(
                Translation3::new(x, 0.0, z),
                UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw),
            ),
        }
    }

    #[test]
    fn odometry_gaps_and_jumps_are_counted_and_the_pose_stays_continuous() {
        let mut f = Frames::new(FramesConfig::default());
        assert!(f.base_pose(Stamp::from_secs_f64(1.0)).is_none());
        // 0.5 m/s along x at 50 Hz, a 1 s gap at 2 s, then at 4 s a reset to x = 0 (a driver
        // restart) while it drives on.
        let x = |t: f64| {
            if t < 4.0 {
                0.5 * (t - 1.0)
            } else {
                0.5 * (t - 4.0)
            }
        };
        let mut times: Vec<f64> = (0..=50).map(|k| 1.0 + 0.02 * k as f64).collect();
        times.extend((0..=100).map(|k| 3.0 + 0.02 * k as f64));
        let mut poses = vec![];
        for (i, &t) in times.iter().enumerate() {
            f.on_message(&odom(t, x(t), 0.0));
            // Ask 0.1 s behind the newest message, every 0.1 s, as a scan would.
            if i % 5 == 0 && t >= 1.1 {
                let at = t - 0.1;
                poses.push((at, f.base_pose(Stamp::from_secs_f64(at)).unwrap()));
            }
        }
        let s = f.stats();
        assert_eq!(s.odom_gaps, 1, "{s:?}");
        assert_eq!(s.odom_jumps, 1, "{s:?}");
        // Continuous through the gap, and through the reset: it drives on from where it was.
        for w in poses.windows(2) {
            let ((t0, a), (t1, b)) = (w[0], w[1]);
            assert!(
                (b.x - a.x).abs() <= 0.5 * (t1 - t0) + 1e-9,
                "{t0}: {a:?} -> {t1}: {b:?}"
            );
        }
        let (_, last) = poses.last().unwrap();
        // 1.45 m when the reset came (at 3.9 s), then 0.45 m more: at most one lookup's step
        // (0.05 m) is lost at the jump.
        assert!((last.x - 1.9).abs() < 0.06, "{last:?}");
        // NaN odometry is refused.
        f.on_message(&odom(4.0, f64::NAN, 0.0));
        assert_eq!(f.stats().bad_odometry, 1);
    }

    #[test]
    fn the_fixed_frame_and_the_mount_come_from_the_tree() {
        let mut f = Frames::new(FramesConfig {
            fixed_frame: "odom".into(),
            ..Default::default()
        });
        let stat = SensorMessage::Transforms {
            stamp: Stamp::from_secs_f64(0.0),
            transforms: vec![
                tf(0.0, "base_footprint", "base_link", 0.0, 0.1, 0.0),
                tf(
                    0.0,
                    "base_link",
                    "base_laser",
                    0.2,
                    0.3,
                    std::f64::consts::PI,
                ),
            ],
            is_static: true,
        };
        f.on_message(&stat);
        for k in 0..=10 {
            let t = 1.0 + 0.1 * k as f64;
            f.on_message(&SensorMessage::Transforms {
                stamp: Stamp::from_secs_f64(t),
                transforms: vec![tf(t, "odom", "base_footprint", t, 0.0, 0.0)],
                is_static: false,
            });
        }
        assert!(f.has_motion());
        let p = f.base_pose(Stamp::from_secs_f64(1.55)).unwrap();
        assert!((p.x - 1.55).abs() < 1e-9, "{p:?}");
        let scan = LaserScan {
            stamp: Stamp::from_secs_f64(1.55),
            frame: idtrack_core::Frame::Laser,
            frame_id: "base_laser".into(),
            angle_min: 0.0,
            angle_increment: 0.01,
            time_increment: 0.0,
            scan_time: 0.0,
            range_min: 0.1,
            range_max: 10.0,
            ranges: vec![],
            intensities: vec![],
        };
        let m = f.laser_mount(&scan).unwrap();
        assert!(
            (m.x - 0.2).abs() < 1e-9 && (m.z - 0.3).abs() < 1e-9,
            "{m:?}"
        );
        assert!((wrap(m.yaw) - std::f64::consts::PI).abs() < 1e-9, "{m:?}");
        // Far past the tree's data: the lookup fails and is counted.
        assert!(f.base_pose(Stamp::from_secs_f64(9.0)).is_none());
        assert_eq!(f.stats().tf_failures, 1);
        assert!(f.last_tf_error().is_some());
    }
}
