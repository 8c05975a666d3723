//! What the node received, published and skipped: counted, never a panic, and summed up in one
//! line when it stops.

use serde::Serialize;
use std::time::Duration;

/// A silence of the scan topic this long is a gap (counted when scans come again) and a WARN
/// on `/diagnostics` while it lasts: lidars publish at 5 to 40 Hz.
pub const SCAN_GAP: Duration = Duration::from_secs(1);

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
    /// Scans of more than `max_scan_beams` beams (skipped before they are copied).
    pub oversized: u64,
    /// Scans stamped before the newest one so far (a restarted driver or bag, a clock reset):
    /// used, after the tracker forgot its tracks, which cannot be predicted backwards.
    pub stamp_jumps_back: u64,
    /// Silences of the scan topic over [`SCAN_GAP`] after which scans came again (a driver that
    /// died and was restarted).
    pub scan_gaps: u64,
    /// Scans answered in the scan's own frame although `fixed_frame` is set: the transform
    /// tree had no base pose in it yet (TF missing).
    pub not_in_fixed_frame: u64,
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
        self.undecodable
            + self.empty
            + self.bad_stamp
            + self.bad_fields
            + self.tracker_errors
            + self.oversized
    }
}

impl std::fmt::Display for Counts {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} scans received, {} People published, {} skipped ({} undecodable, {} empty, {} bad \
             stamp, {} bad fields, {} tracker errors, {} oversized), {} stamps back, {} scan gaps, \
             {} not in the fixed frame, {} beams without return, {} odometry \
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
            self.oversized,
            self.stamp_jumps_back,
            self.scan_gaps,
            self.not_in_fixed_frame,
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
