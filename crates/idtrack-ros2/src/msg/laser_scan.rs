//! `sensor_msgs/msg/LaserScan`, and its conversion to the tracker's scan.

use super::Header;
use idtrack_core::Frame;
use serde::{Deserialize, Serialize};

/// `sensor_msgs/msg/LaserScan` (ROS 2): header, then `float32 angle_min, angle_max,
/// angle_increment, time_increment, scan_time, range_min, range_max`, `float32[] ranges`,
/// `float32[] intensities`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct LaserScan {
    pub header: Header,
    pub angle_min: f32,
    pub angle_max: f32,
    pub angle_increment: f32,
    pub time_increment: f32,
    pub scan_time: f32,
    pub range_min: f32,
    pub range_max: f32,
    pub ranges: Vec<f32>,
    pub intensities: Vec<f32>,
}

/// Why a received scan was skipped (each kind is counted on its own).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ScanProblem {
    #[error("empty scan (no ranges)")]
    Empty,
    #[error("{0}")]
    BadStamp(String),
    /// A header field the tracker cannot trust, or `intensities` of another length than `ranges`.
    #[error("{0}")]
    BadField(String),
}

impl LaserScan {
    /// The tracker's scan. Beams with NaN, infinite, zero or out-of-range values are kept: they
    /// mean "no return", and the tracker drops and counts them. A scan is refused when it has no
    /// beams, a bad stamp, or header fields that would place beams wrongly.
    pub fn to_scan(&self, topic: &str) -> Result<idtrack_core::LaserScan, ScanProblem> {
        if self.ranges.is_empty() {
            return Err(ScanProblem::Empty);
        }
        let stamp = self
            .header
            .stamp
            .to_stamp()
            .map_err(|e| ScanProblem::BadStamp(format!("{topic}: header.stamp: {e}")))?;
        let scan = idtrack_core::LaserScan {
            stamp,
            frame: Frame::Laser,
            frame_id: self.header.frame_id.clone(),
            angle_min: self.angle_min,
            angle_increment: self.angle_increment,
            time_increment: self.time_increment,
            scan_time: self.scan_time,
            range_min: self.range_min,
            range_max: self.range_max,
            ranges: self.ranges.clone(),
            intensities: self.intensities.clone(),
        };
        scan.validate(topic)
            .map_err(|e| ScanProblem::BadField(e.to_string()))?;
        Ok(scan)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msg::Time;

    fn scan() -> LaserScan {
        LaserScan {
            header: Header {
                stamp: Time {
                    sec: 12,
                    nanosec: 500_000_000,
                },
                frame_id: "laser".into(),
            },
            angle_min: -1.5,
            angle_max: 1.5,
            angle_increment: 1.0,
            range_min: 0.1,
            range_max: 10.0,
            ranges: vec![1.0, f32::NAN, f32::INFINITY, 2.0],
            ..Default::default()
        }
    }

    #[test]
    fn a_scan_converts_with_its_no_return_beams_and_bad_ones_are_refused() {
        let s = scan().to_scan("/scan").unwrap();
        assert_eq!(s.stamp.nanos(), 12_500_000_000);
        // The frame id goes along: the pipeline looks the laser's mount up by it.
        assert_eq!(s.frame_id, "laser");
        assert_eq!(s.ranges.len(), 4);
        assert!(s.ranges[1].is_nan());

        let mut empty = scan();
        empty.ranges.clear();
        assert_eq!(empty.to_scan("/scan"), Err(ScanProblem::Empty));

        let mut stamp = scan();
        stamp.header.stamp.nanosec = 2_000_000_000;
        assert!(
            matches!(stamp.to_scan("/scan"), Err(ScanProblem::BadStamp(m)) if m.contains("header.stamp"))
        );

        let mut inc = scan();
        inc.angle_increment = f32::NAN;
        assert!(
            matches!(inc.to_scan("/scan"), Err(ScanProblem::BadField(m)) if m.contains("angle_increment"))
        );

        let mut sizes = scan();
        sizes.intensities = vec![1.0; 3];
        assert!(
            matches!(sizes.to_scan("/scan"), Err(ScanProblem::BadField(m)) if m.contains("intensities"))
        );
    }
}
