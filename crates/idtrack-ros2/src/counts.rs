//! What the node received, published and skipped: counted, never a panic, and summed up in one
//! line when it stops.

use serde::Serialize;

#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct Counts {
    /// Messages taken from the scan topic, usable or not.
    pub scans_received: u64,
    /// `People` messages published (one per usable scan).
    pub people_published: u64,
    /// Scan messages the CDR decoder refused (truncated, wrong type on the topic).
    pub undecodable: u64,
    /// Scans with no beams.
    pub empty: u64,
    /// Scans whose stamp is not a time (`nanosec` >= 1e9).
    pub bad_stamp: u64,
    /// Scans with header fields the tracker cannot use (non-finite or zero angle increment,
    /// bad range limits) or `intensities` of another length than `ranges`.
    pub bad_fields: u64,
    /// Scans the tracker refused after the checks above.
    pub tracker_errors: u64,
    /// Beams without a return (NaN, infinite, zero or outside the range limits): dropped by the
    /// tracker, their scans used.
    pub beams_without_return: u64,
    /// Messages taken from the odometry topic, usable or not.
    pub odometry_received: u64,
    /// Odometry messages skipped: undecodable, a bad stamp, an empty frame, a non-finite pose or
    /// twist, a quaternion tf2 would refuse.
    pub bad_odometry: u64,
    /// Messages taken from `/tf` and `/tf_static`.
    pub tf_messages: u64,
    /// Transforms passed to the pipeline.
    pub transforms: u64,
    /// Transforms skipped (an empty or equal frame name, a non-finite number, a quaternion off
    /// unit length, a bad stamp), or whole messages that did not decode.
    pub bad_transforms: u64,
    /// `People` and `DiagnosticArray` messages DDS refused to send.
    pub publish_errors: u64,
    /// New persons left off the REP 155 topics: `hri.max_persons` ids were all in view.
    pub persons_refused: u64,
    /// `/cmd_vel` twists published (following on).
    pub cmd_vel_published: u64,
    /// Times the node stopped the robot because no usable scan came for
    /// `follow.max_scan_age_s` of wall time (one per stale spell).
    pub stale_stops: u64,
    /// Messages taken from the follow-target topic, and those refused (undecodable).
    pub follow_targets: u64,
    pub bad_follow_targets: u64,
}

impl Counts {
    /// Scans skipped for any reason.
    pub fn skipped(&self) -> u64 {
        self.undecodable + self.empty + self.bad_stamp + self.bad_fields + self.tracker_errors
    }
}

impl std::fmt::Display for Counts {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} scans received, {} People published, {} skipped ({} undecodable, {} empty, {} bad \
             stamp, {} bad fields, {} tracker errors), {} beams without return, {} odometry \
             messages ({} skipped), {} transforms ({} skipped), {} publish errors, {} persons \
             refused",
            self.scans_received,
            self.people_published,
            self.skipped(),
            self.undecodable,
            self.empty,
            self.bad_stamp,
            self.bad_fields,
            self.tracker_errors,
            self.beams_without_return,
            self.odometry_received,
            self.bad_odometry,
            self.transforms,
            self.bad_transforms,
            self.publish_errors,
            self.persons_refused
        )
    }
}
