//! Received messages through the pipeline, each scan to its `People` message (no DDS here, so
//! it is tested on its own).

use crate::counts::{Counts, SCAN_GAP};
use crate::diagnostics::Snapshot;
use crate::follow_out::FollowStep;
use crate::msg::{LaserScan, Odometry, People, ScanProblem, TfMessage};
use crate::params::NodeSettings;
use crate::people_out::{people_message, Placement};
use idtrack_core::{SensorMessage, Stamp};
use idtrack_pipeline::{Pipeline, PipelineConfig};
use std::time::{Duration, Instant};

/// The topics the node takes in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Input {
    Scan,
    Odometry,
    Tf,
    TfStatic,
}

/// The pipeline, laser only, and the counts of what it was given.
pub struct Handler {
    pub(crate) pipeline: Pipeline,
    /// `[frames] fixed_frame` (empty: the odometry messages' frame).
    fixed_frame: String,
    /// The frame of the last usable odometry message.
    odom_frame: Option<String>,
    pub(crate) settings: NodeSettings,
    /// The newest scan stamp, the diagnostics' clock.
    pub last_scan_stamp: Option<Stamp>,
    /// The frame the last `People` went out in.
    pub people_frame: String,
    pub counts: Counts,
    /// The first skipped input's reason, for the summary.
    pub first_problem: Option<String>,
    /// The follower's steps since they were last taken ([`crate::follow_io`] drains them).
    pub follow_steps: Vec<FollowStep>,
    /// The camera topics and the faces ([`crate::camera`]).
    pub camera: crate::camera::CameraState,
    /// Each scan taken from DDS to its `People` published (wall clock).
    pub scan_latency: crate::latency::Latency,
    /// When the last scan message was taken from DDS (the gap and silence checks).
    pub last_scan_at: Option<Instant>,
}

impl Handler {
    pub fn new(
        cfg: &PipelineConfig,
        settings: &NodeSettings,
    ) -> Result<Self, idtrack_pipeline::ConfigError> {
        Ok(Handler {
            pipeline: Pipeline::new(cfg)?,
            fixed_frame: cfg.frames.fixed_frame.clone(),
            odom_frame: None,
            settings: settings.clone(),
            last_scan_stamp: None,
            people_frame: String::new(),
            counts: Counts::default(),
            first_problem: None,
            follow_steps: Vec::new(),
            camera: Default::default(),
            scan_latency: Default::default(),
            last_scan_at: None,
        })
    }

    fn topic(&self, input: Input) -> &str {
        let s = &self.settings;
        match input {
            Input::Scan => &s.scan_topic,
            Input::Odometry => &s.odom_topic,
            Input::Tf => &s.tf_topic,
            Input::TfStatic => &s.tf_static_topic,
        }
    }

    /// A message the decoder refused.
    pub fn undecodable(&mut self, input: Input, why: &str) {
        let c = &mut self.counts;
        match input {
            Input::Scan => {
                c.scans_received += 1;
                c.undecodable += 1;
            }
            Input::Odometry => {
                c.odometry_received += 1;
                c.bad_odometry += 1;
            }
            Input::Tf | Input::TfStatic => {
                c.tf_messages += 1;
                c.bad_transforms += 1;
            }
        }
        let why = format!("{}: undecodable message: {why}", self.topic(input));
        self.note(why);
    }

    /// One odometry message into the pipeline, or skipped and counted.
    pub fn on_odometry(&mut self, msg: &Odometry) {
        self.counts.odometry_received += 1;
        match msg.to_odometry(self.topic(Input::Odometry)) {
            Ok(o) => {
                let cmd = self.pipeline.on_message(&SensorMessage::Odometry(o));
                self.stale_step(cmd);
                self.odom_frame = Some(msg.header.frame_id.clone());
            }
            Err(e) => {
                self.counts.bad_odometry += 1;
                self.note(format!("odometry skipped: {e}"));
            }
        }
    }

    /// One `/tf` or `/tf_static` message: its usable transforms into the pipeline, the others
    /// skipped and counted.
    pub fn on_tf(&mut self, msg: &TfMessage, input: Input) {
        self.counts.tf_messages += 1;
        let t = msg.to_transforms(self.topic(input));
        self.counts.transforms += t.transforms.len() as u64;
        self.counts.bad_transforms += t.skipped;
        if let Some(p) = t.first_problem {
            self.note(format!("transform skipped: {p}"));
        }
        if !t.transforms.is_empty() {
            let cmd = self.pipeline.on_message(&SensorMessage::Transforms {
                stamp: t.stamp,
                transforms: t.transforms,
                is_static: input == Input::TfStatic,
            });
            self.stale_step(cmd);
        }
    }

    /// Where this scan's people go: the fixed frame (the `fixed_frame` parameter, else the
    /// odometry's frame) once the pipeline has a base pose in it, else the scan's frame.
    fn placement(&self, scan_frame: &str) -> Placement {
        let fixed = if self.fixed_frame.is_empty() {
            self.odom_frame.clone()
        } else {
            Some(self.fixed_frame.clone())
        };
        match (fixed, self.pipeline.base_pose()) {
            (Some(frame_id), Some(base)) => Placement::Fixed { frame_id, base },
            _ => Placement::Laser {
                frame_id: scan_frame.into(),
                mount: self.pipeline.laser_mount(),
            },
        }
    }

    /// A scan message was taken from DDS at `now`: after a silence over [`SCAN_GAP`] (the
    /// driver died and came back) the gap is counted.
    pub fn scan_arrived(&mut self, now: Instant) {
        if self
            .last_scan_at
            .is_some_and(|t| now.duration_since(t) > SCAN_GAP)
        {
            self.counts.scan_gaps += 1;
        }
        self.last_scan_at = Some(now);
    }

    /// How long the scan topic has been silent, once scans came and for over [`SCAN_GAP`].
    pub fn scan_silence(&self, now: Instant) -> Option<Duration> {
        let age = now.duration_since(self.last_scan_at?);
        (age > SCAN_GAP).then_some(age)
    }

    /// One decoded scan: the people as of its stamp ([`Handler::placement`]), or `None`
    /// (counted) when the scan cannot be used.
    ///
    /// Laser only, every message of a stamp is in once its scan is, so the answer goes out at
    /// once (with images, the pipeline's `push` would hold it until a later stamp).
    pub fn on_scan(&mut self, msg: &LaserScan) -> Option<People> {
        self.counts.scans_received += 1;
        let topic = self.settings.scan_topic.clone();
        let beams = msg.ranges.len().max(msg.intensities.len()) as u64;
        if beams > self.settings.max_scan_beams {
            self.counts.oversized += 1;
            self.note(format!(
                "{topic}: scan skipped: {beams} beams, over max_scan_beams ({})",
                self.settings.max_scan_beams
            ));
            return None;
        }
        let scan = match msg.to_scan(&topic) {
            Ok(s) => s,
            Err(p) => {
                match &p {
                    ScanProblem::Empty => self.counts.empty += 1,
                    ScanProblem::BadStamp(_) => self.counts.bad_stamp += 1,
                    ScanProblem::BadField(_) => self.counts.bad_fields += 1,
                }
                self.note(format!("{topic}: scan skipped: {p}"));
                return None;
            }
        };
        let stamp = scan.stamp;
        if self.last_scan_stamp.is_some_and(|s| stamp < s) {
            // The tracker forgets its tracks on it; the scan is answered, the clock follows it.
            self.counts.stamp_jumps_back += 1;
            self.note(format!(
                "{topic}: scan stamp {:.3} s before the last one: tracks reset",
                self.last_scan_stamp.unwrap().secs_since(stamp)
            ));
            self.last_scan_stamp = Some(stamp);
        }
        self.last_scan_stamp = Some(self.last_scan_stamp.map_or(stamp, |s| s.max(stamp)));
        let errors_before = self.pipeline.errors.bad_scans;
        let cmd = self.pipeline.on_message(&SensorMessage::Scan(scan));
        let step = FollowStep::new(&self.pipeline, stamp, cmd, true);
        self.follow_steps.push(step);
        if self.pipeline.errors.bad_scans != errors_before {
            self.counts.tracker_errors += 1;
            let e = self.pipeline.errors.last_error.clone().unwrap_or_default();
            self.note(format!("{topic}: scan skipped: {e}"));
            return None;
        }
        let tracker = self.pipeline.tracker();
        self.counts.beams_without_return = tracker.map_or(0, |t| t.stats().dropped_beams);
        let tracks = tracker.map_or(&[][..], |t| t.tracks());
        let people = self.pipeline.people(stamp);
        let placement = self.placement(&msg.header.frame_id);
        if !self.fixed_frame.is_empty() && matches!(placement, Placement::Laser { .. }) {
            self.counts.not_in_fixed_frame += 1;
        }
        self.people_frame = placement.frame_id().into();
        Some(people_message(stamp, &placement, &people, tracks))
    }

    /// The totals for `/diagnostics`.
    pub fn snapshot(&self) -> Snapshot {
        Snapshot {
            counts: self.counts,
            frames: self.pipeline.frames().stats(),
            static_legs: self.pipeline.tracker().map_or(0, |t| t.stats().static_legs),
            scan_silence: self.scan_silence(Instant::now()),
        }
    }

    /// The pipeline's stop at a message other than a scan (the last scan too old), if any.
    fn stale_step(&mut self, cmd: Option<idtrack_core::FollowCommand>) {
        if let Some(c) = cmd {
            let step = FollowStep::new(&self.pipeline, c.stamp, cmd, false);
            self.follow_steps.push(step);
        }
    }

    /// The pipeline, to change what it follows.
    pub fn pipeline_mut(&mut self) -> &mut Pipeline {
        &mut self.pipeline
    }

    pub(crate) fn note(&mut self, why: String) {
        if self.first_problem.is_none() {
            self.first_problem = Some(why);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msg::{Header, Quaternion, Time, TransformStamped};

    fn scan(t: i32, ranges: Vec<f32>) -> LaserScan {
        LaserScan {
            header: Header {
                stamp: Time { sec: t, nanosec: 0 },
                frame_id: "base_scan".into(),
            },
            angle_min: -std::f32::consts::FRAC_PI_2,
            angle_max: std::f32::consts::FRAC_PI_2,
            angle_increment: std::f32::consts::PI / (ranges.len() as f32 - 1.0).max(1.0),
            range_min: 0.05,
            range_max: 10.0,
            ranges,
            ..Default::default()
        }
    }

    fn handler(cfg: &PipelineConfig) -> Handler {
        Handler::new(cfg, &NodeSettings::default()).unwrap()
    }

    #[test]
    fn every_usable_scan_is_answered_and_bad_ones_are_counted() {
        let mut h = handler(&PipelineConfig::default());
        let good = h.on_scan(&scan(1, vec![4.0; 181])).expect("an answer");
        assert_eq!(good.header.frame_id, "base_scan");
        assert_eq!(good.header.stamp, Time { sec: 1, nanosec: 0 });
        assert!(good.people.is_empty());
        // No-return beams are fine: the scan is used, the beams counted.
        let mut nan = vec![4.0; 181];
        nan[..10].fill(f32::NAN);
        assert!(h.on_scan(&scan(2, nan)).is_some());
        assert_eq!(h.counts.beams_without_return, 10);
        assert!(h.on_scan(&scan(3, vec![])).is_none());
        let mut inc = scan(4, vec![4.0; 181]);
        inc.angle_increment = 0.0;
        assert!(h.on_scan(&inc).is_none());
        let mut sizes = scan(5, vec![4.0; 181]);
        sizes.intensities = vec![1.0; 180];
        assert!(h.on_scan(&sizes).is_none());
        let mut stamp = scan(6, vec![4.0; 181]);
        stamp.header.stamp.nanosec = u32::MAX;
        assert!(h.on_scan(&stamp).is_none());
        h.undecodable(Input::Scan, "truncated");
        let c = h.counts;
        assert_eq!((c.scans_received, c.skipped()), (7, 5), "{c:?}");
        assert_eq!(
            (c.empty, c.bad_fields, c.bad_stamp, c.undecodable),
            (1, 2, 1, 1)
        );
        assert!(h.first_problem.as_deref().unwrap().contains("empty"));
        // Still alive after all that.
        assert!(h.on_scan(&scan(7, vec![4.0; 181])).is_some());
    }

    fn odom(sec: i32, x: f64, yaw: f64) -> Odometry {
        let mut o = Odometry {
            header: Header {
                stamp: Time { sec, nanosec: 0 },
                frame_id: "odom".into(),
            },
            child_frame_id: "base_link".into(),
            ..Default::default()
        };
        o.pose.pose.position.x = x;
        o.pose.pose.orientation = Quaternion::from_yaw(yaw);
        o
    }

    fn tf(parent: &str, child: &str, x: f64, q: Quaternion) -> TransformStamped {
        let mut t = TransformStamped {
            header: Header {
                stamp: Time { sec: 0, nanosec: 0 },
                frame_id: parent.into(),
            },
            child_frame_id: child.into(),
            ..Default::default()
        };
        t.transform.translation.x = x;
        t.transform.rotation = q;
        t
    }

    #[test]
    fn with_odometry_people_go_out_in_its_frame_and_the_static_mount_is_used() {
        let mut h = handler(&PipelineConfig::default());
        // The mount from /tf_static, with a broken one beside it (skipped, counted).
        let zero = Quaternion {
            w: 0.0,
            ..Default::default()
        };
        h.on_tf(
            &TfMessage {
                transforms: vec![
                    tf("base_link", "base_scan", 0.4, Quaternion::default()),
                    tf("base_link", "", 0.4, Quaternion::default()),
                    tf("base_link", "camera", 0.1, zero),
                ],
            },
            Input::TfStatic,
        );
        assert_eq!((h.counts.transforms, h.counts.bad_transforms), (1, 2));
        // Before odometry: the scan's frame.
        let m = h.on_scan(&scan(1, vec![4.0; 181])).unwrap();
        assert_eq!(m.header.frame_id, "base_scan");
        assert_eq!(h.pipeline.laser_mount().x, 0.4, "the /tf_static mount");
        // Bad odometry is skipped; good odometry puts the people in its frame.
        h.on_odometry(&odom(2, f64::NAN, 0.0));
        let mut empty = odom(2, 1.0, 0.0);
        empty.header.frame_id.clear();
        h.on_odometry(&empty);
        let mut q = odom(2, 1.0, 0.0);
        q.pose.pose.orientation = zero;
        h.on_odometry(&q);
        assert_eq!(h.counts.bad_odometry, 3);
        let m = h.on_scan(&scan(2, vec![4.0; 181])).unwrap();
        assert_eq!(m.header.frame_id, "base_scan", "no usable odometry yet");
        h.on_odometry(&odom(3, 2.0, 1.0));
        let m = h.on_scan(&scan(3, vec![4.0; 181])).unwrap();
        assert_eq!(m.header.frame_id, "odom");
        assert_eq!(h.people_frame, "odom");
        let base = h.pipeline.base_pose().unwrap();
        assert!((base.x - 2.0).abs() < 1e-12 && (base.theta - 1.0).abs() < 1e-12);
        let s = h.snapshot();
        assert_eq!(
            (s.counts.odometry_received, s.frames.odometry_messages),
            (4, 1)
        );
        assert!(h
            .first_problem
            .as_deref()
            .unwrap()
            .contains("transforms[1]"));
    }

    #[test]
    fn a_fixed_frame_names_the_people_frame_once_the_tree_holds_it() {
        let mut cfg = PipelineConfig::default();
        cfg.frames.fixed_frame = "map".into();
        let mut h = handler(&cfg);
        assert_eq!(
            h.on_scan(&scan(1, vec![4.0; 181])).unwrap().header.frame_id,
            "base_scan"
        );
        for sec in [1, 2] {
            let mut t = tf("map", "base_link", sec as f64, Quaternion::default());
            t.header.stamp.sec = sec;
            h.on_tf(
                &TfMessage {
                    transforms: vec![t],
                },
                Input::Tf,
            );
        }
        let m = h.on_scan(&scan(2, vec![4.0; 181])).unwrap();
        assert_eq!(m.header.frame_id, "map");
        assert_eq!(h.pipeline.base_pose().unwrap().x, 2.0);
        h.undecodable(Input::Tf, "truncated");
        h.undecodable(Input::Odometry, "truncated");
        assert_eq!((h.counts.bad_transforms, h.counts.bad_odometry), (1, 1));
    }

    #[test]
    fn oversized_scans_are_skipped_backward_stamps_reset_and_gaps_are_counted() {
        let mut h = handler(&PipelineConfig::default());
        assert!(h.on_scan(&scan(5, vec![4.0; 181])).is_some());
        // Ten million beams: refused on the length alone.
        let huge = scan(6, vec![4.0; 10_000_000]);
        assert!(h.on_scan(&huge).is_none());
        assert_eq!((h.counts.oversized, h.counts.skipped()), (1, 1));
        assert!(h
            .first_problem
            .as_deref()
            .unwrap()
            .contains("max_scan_beams"));
        // A stamp before the newest: answered, counted once, the clock follows it back.
        assert!(h.on_scan(&scan(7, vec![4.0; 181])).is_some());
        assert!(h.on_scan(&scan(2, vec![4.0; 181])).is_some());
        assert!(h.on_scan(&scan(3, vec![4.0; 181])).is_some());
        assert_eq!(h.counts.stamp_jumps_back, 1);
        assert_eq!(h.pipeline.tracker().unwrap().stats().resets, 1);
        assert_eq!(h.last_scan_stamp.unwrap().secs_f64(), 3.0);
        // Wall-clock gaps: one silence over a second, then scans again.
        let t = Instant::now();
        h.scan_arrived(t);
        h.scan_arrived(t + Duration::from_millis(100));
        assert_eq!(h.scan_silence(t + Duration::from_millis(900)), None);
        assert!(h.scan_silence(t + Duration::from_secs(3)).is_some());
        h.scan_arrived(t + Duration::from_secs(3));
        assert_eq!(h.counts.scan_gaps, 1);
    }

    #[test]
    fn with_a_fixed_frame_and_no_tf_people_stay_in_the_scan_frame_counted() {
        let mut cfg = PipelineConfig::default();
        cfg.frames.fixed_frame = "map".into();
        let mut h = handler(&cfg);
        for t in 1..=3 {
            let m = h.on_scan(&scan(t, vec![4.0; 181])).unwrap();
            assert_eq!(m.header.frame_id, "base_scan");
        }
        // Odometry does not stand in for the missing map -> base_link transform.
        h.on_odometry(&odom(4, 1.0, 0.0));
        assert_eq!(
            h.on_scan(&scan(4, vec![4.0; 181])).unwrap().header.frame_id,
            "base_scan"
        );
        assert_eq!(h.counts.not_in_fixed_frame, 4);
    }
}
