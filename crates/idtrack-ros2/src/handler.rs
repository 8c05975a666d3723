//! One received scan through the pipeline to its `People` message (no DDS here, so it is
//! tested on its own).

use crate::counts::Counts;
use crate::msg::{LaserScan, People, ScanProblem};
use crate::people_out::people_message;
use idtrack_core::{SensorMessage, SensorMount};
use idtrack_pipeline::{Pipeline, PipelineConfig};

/// The pipeline, laser only, and the counts of what it was given.
pub struct ScanHandler {
    pipeline: Pipeline,
    laser: SensorMount,
    /// The scan topic's name, for error messages.
    topic: String,
    pub counts: Counts,
    /// The first skipped scan's reason, for the summary.
    pub first_problem: Option<String>,
}

impl ScanHandler {
    pub fn new(cfg: &PipelineConfig, topic: &str) -> Result<Self, idtrack_pipeline::ConfigError> {
        Ok(ScanHandler {
            pipeline: Pipeline::new(cfg)?,
            laser: cfg.mounts.laser,
            topic: topic.into(),
            counts: Counts::default(),
            first_problem: None,
        })
    }

    /// A scan message the decoder refused.
    pub fn undecodable(&mut self, why: &str) {
        self.counts.scans_received += 1;
        self.counts.undecodable += 1;
        self.note(format!("{}: undecodable message: {why}", self.topic));
    }

    /// One decoded scan: the people as of its stamp, in its frame, or `None` (counted) when the
    /// scan cannot be used.
    ///
    /// Laser only, every message of a stamp is in once its scan is, so the answer goes out at
    /// once (with images, the pipeline's `push` would hold it until a later stamp).
    pub fn on_scan(&mut self, msg: &LaserScan) -> Option<People> {
        self.counts.scans_received += 1;
        let scan = match msg.to_scan(&self.topic) {
            Ok(s) => s,
            Err(p) => {
                match &p {
                    ScanProblem::Empty => self.counts.empty += 1,
                    ScanProblem::BadStamp(_) => self.counts.bad_stamp += 1,
                    ScanProblem::BadField(_) => self.counts.bad_fields += 1,
                }
                self.note(format!("{}: scan skipped: {p}", self.topic));
                return None;
            }
        };
        let stamp = scan.stamp;
        let errors_before = self.pipeline.errors.bad_scans;
        self.pipeline.on_message(&SensorMessage::Scan(scan));
        if self.pipeline.errors.bad_scans != errors_before {
            self.counts.tracker_errors += 1;
            let e = self.pipeline.errors.last_error.clone().unwrap_or_default();
            self.note(format!("{}: scan skipped: {e}", self.topic));
            return None;
        }
        let tracker = self.pipeline.tracker();
        self.counts.beams_without_return = tracker.map_or(0, |t| t.stats().dropped_beams);
        let tracks = tracker.map_or(&[][..], |t| t.tracks());
        let people = self.pipeline.people(stamp);
        Some(people_message(
            stamp,
            &msg.header.frame_id,
            &people,
            tracks,
            &self.laser,
        ))
    }

    fn note(&mut self, why: String) {
        if self.first_problem.is_none() {
            self.first_problem = Some(why);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msg::{Header, Time};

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

    #[test]
    fn every_usable_scan_is_answered_and_bad_ones_are_counted() {
        let mut h = ScanHandler::new(&PipelineConfig::default(), "/scan").unwrap();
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
        h.undecodable("truncated");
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
}
