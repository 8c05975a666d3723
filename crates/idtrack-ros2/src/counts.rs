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
    pub publish_errors: u64,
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
             stamp, {} bad fields, {} tracker errors), {} beams without return, {} publish errors",
            self.scans_received,
            self.people_published,
            self.skipped(),
            self.undecodable,
            self.empty,
            self.bad_stamp,
            self.bad_fields,
            self.tracker_errors,
            self.beams_without_return,
            self.publish_errors
        )
    }
}
