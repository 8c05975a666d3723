//! `/diagnostics`: one `diagnostic_msgs/DiagnosticStatus` named [`STATUS_NAME`] a period, with
//! the node's totals as key/values and its level from what the last period dropped.
//!
//! The period runs on the wall clock (a steady one), not on the data's stamps: a laser that
//! stopped publishing must still show up, as a report whose `scans received` no longer rises.
//! The header stamp is the newest scan's stamp (the node's only clock, sim time included), zero
//! before the first scan.

use crate::counts::Counts;
use crate::msg::{DiagnosticArray, DiagnosticStatus, Header, KeyValue, Time};
use idtrack_pipeline::FrameStats;
use std::time::{Duration, Instant};

/// The status's name, as `diagnostic_aggregator` analysers match it.
pub const STATUS_NAME: &str = "idtrack: tracker";

/// The totals one report is made of.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Snapshot {
    pub counts: Counts,
    pub frames: FrameStats,
    /// Legs dropped for lying on static structure (the tracker's map).
    pub static_legs: u64,
    /// How long the scan topic has been silent, when over [`crate::counts::SCAN_GAP`].
    pub scan_silence: Option<Duration>,
}

impl Snapshot {
    /// What was dropped so far, by kind: a period in which any of these rose is WARN.
    /// (Odometry gaps and jumps are survived, not dropped: counted, not warned about.)
    fn dropped(&self) -> [(&'static str, u64); 9] {
        let (c, f) = (&self.counts, &self.frames);
        [
            ("scans skipped", c.skipped()),
            ("scan stamps back", c.stamp_jumps_back),
            ("scan gaps", c.scan_gaps),
            ("scans not in the fixed frame", c.not_in_fixed_frame),
            ("odometry skipped", c.bad_odometry + f.bad_odometry),
            ("transforms skipped", c.bad_transforms + f.bad_transforms),
            ("tf lookups failed", f.tf_failures),
            ("publish errors", c.publish_errors),
            ("stale stops", c.stale_stops),
        ]
    }
}

/// The status for the totals `now`, the last report's being `last`, `period_s` seconds ago
/// (the rates); `people_frame` is the frame `/people` went out in last (empty before the first).
pub fn status(
    last: &Snapshot,
    now: &Snapshot,
    period_s: f64,
    people_frame: &str,
) -> DiagnosticStatus {
    let (c, f) = (&now.counts, &now.frames);
    let rose: Vec<String> = now
        .dropped()
        .iter()
        .zip(last.dropped())
        .filter(|((_, n), (_, l))| n > l)
        .map(|((what, n), (_, l))| format!("{what} {}", n - l))
        .collect();
    let mut warn = Vec::new();
    if !rose.is_empty() {
        warn.push(format!("since the last report: {}", rose.join(", ")));
    }
    if let Some(s) = now.scan_silence {
        warn.push(format!("no scan for {:.1} s", s.as_secs_f64()));
    }
    let rate = |n: u64, l: u64| KeyValue {
        key: String::new(),
        value: format!("{:.1}", n.saturating_sub(l) as f64 / period_s.max(1e-3)),
    };
    let (level, message) = if warn.is_empty() {
        (DiagnosticStatus::OK, "ok".to_string())
    } else {
        (DiagnosticStatus::WARN, warn.join("; "))
    };
    let n = |k: &str, v: u64| KeyValue {
        key: k.into(),
        value: v.to_string(),
    };
    let mut values = vec![
        KeyValue {
            key: "scans per s".into(),
            ..rate(c.scans_received, last.counts.scans_received)
        },
        KeyValue {
            key: "people per s".into(),
            ..rate(c.people_published, last.counts.people_published)
        },
        n("scans received", c.scans_received),
        n("scans answered", c.scans_received - c.skipped()),
        n("scans skipped", c.skipped()),
        n("scans skipped: undecodable", c.undecodable),
        n("scans skipped: empty", c.empty),
        n("scans skipped: bad stamp", c.bad_stamp),
        n("scans skipped: bad fields", c.bad_fields),
        n("scans skipped: tracker errors", c.tracker_errors),
        n("scans skipped: oversized", c.oversized),
        n("scan stamps back", c.stamp_jumps_back),
        n("scan gaps", c.scan_gaps),
        n("scans not in the fixed frame", c.not_in_fixed_frame),
        n("beams without return", c.beams_without_return),
        n("odometry messages", c.odometry_received),
        n("odometry skipped", c.bad_odometry + f.bad_odometry),
        n("odometry gaps", f.odom_gaps),
        n("odometry jumps", f.odom_jumps),
        n("transforms", c.transforms),
        n("transforms skipped", c.bad_transforms + f.bad_transforms),
        n("tf lookups failed", f.tf_failures),
        n("legs on static structure", now.static_legs),
        n("people published", c.people_published),
        n("publish errors", c.publish_errors),
        n("persons refused", c.persons_refused),
        n("cmd_vel published", c.cmd_vel_published),
        n("stale stops", c.stale_stops),
        n("follow targets", c.follow_targets),
        n("follow targets skipped", c.bad_follow_targets),
    ];
    values.push(KeyValue {
        key: "people frame".into(),
        value: people_frame.into(),
    });
    DiagnosticStatus {
        level,
        name: STATUS_NAME.into(),
        message,
        hardware_id: String::new(),
        values,
    }
}

/// When reports are due, and the totals of the last one.
#[derive(Debug, Clone)]
pub struct Reporter {
    period: Duration,
    next: Instant,
    last: Snapshot,
    last_at: Instant,
}

impl Reporter {
    /// The first report one `period` after `start`.
    pub fn new(start: Instant, period: Duration) -> Self {
        Reporter {
            period,
            next: start + period,
            last: Snapshot::default(),
            last_at: start,
        }
    }

    pub fn due(&self, now: Instant) -> bool {
        now >= self.next
    }

    /// The report for `snapshot`; the next is due one period after the one this was due at
    /// (one period after `now` if the loop fell behind by more than a period).
    pub fn report(
        &mut self,
        now: Instant,
        snapshot: Snapshot,
        stamp: Time,
        people_frame: &str,
    ) -> DiagnosticArray {
        self.next += self.period;
        if self.next <= now {
            self.next = now + self.period;
        }
        let period_s = now.duration_since(self.last_at).as_secs_f64();
        let s = status(&self.last, &snapshot, period_s, people_frame);
        self.last = snapshot;
        self.last_at = now;
        DiagnosticArray {
            header: Header {
                stamp,
                frame_id: String::new(),
            },
            status: vec![s],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_period_that_dropped_something_warns_and_the_totals_are_listed() {
        let start = Instant::now();
        let mut r = Reporter::new(start, Duration::from_secs(1));
        assert!(!r.due(start));
        let t1 = start + Duration::from_millis(1000);
        assert!(r.due(t1));
        let mut s = Snapshot::default();
        s.counts.scans_received = 10;
        s.counts.odometry_received = 50;
        s.frames.odom_gaps = 1;
        s.static_legs = 4;
        let a = r.report(t1, s, Time { sec: 5, nanosec: 0 }, "odom");
        assert_eq!(a.header.stamp, Time { sec: 5, nanosec: 0 });
        let st = &a.status[0];
        assert_eq!(
            (st.level, st.name.as_str()),
            (DiagnosticStatus::OK, STATUS_NAME)
        );
        assert_eq!(st.value("scans answered"), Some("10"));
        assert_eq!(
            st.value("scans per s"),
            Some("10.0"),
            "10 scans in the 1 s period"
        );
        assert_eq!(st.value("odometry gaps"), Some("1"));
        assert_eq!(st.value("legs on static structure"), Some("4"));
        assert_eq!(st.value("people frame"), Some("odom"));
        // The next period drops two scans and a transform: WARN, saying what.
        assert!(!r.due(t1 + Duration::from_millis(999)));
        s.counts.scans_received = 20;
        s.counts.bad_fields = 2;
        s.frames.bad_transforms = 1;
        let t2 = start + Duration::from_millis(2000);
        let st = r.report(t2, s, Time::default(), "odom").status.remove(0);
        assert_eq!(st.level, DiagnosticStatus::WARN);
        assert_eq!(
            st.message,
            "since the last report: scans skipped 2, transforms skipped 1"
        );
        assert_eq!(st.value("scans answered"), Some("18"));
        assert_eq!(st.value("scans skipped: bad fields"), Some("2"));
        // Nothing new dropped: OK again, the totals kept.
        let st = r
            .report(start + Duration::from_secs(3), s, Time::default(), "odom")
            .status
            .remove(0);
        assert_eq!(
            (st.level, st.message.as_str()),
            (DiagnosticStatus::OK, "ok")
        );
        assert_eq!(st.value("scans skipped"), Some("2"));
        // A silent laser is WARN while it lasts, without anything dropped.
        s.scan_silence = Some(Duration::from_millis(2500));
        let st = r
            .report(start + Duration::from_secs(4), s, Time::default(), "odom")
            .status
            .remove(0);
        assert_eq!(st.level, DiagnosticStatus::WARN);
        assert_eq!(st.message, "no scan for 2.5 s");
        assert_eq!(st.value("scans per s"), Some("0.0"));
        s.scan_silence = None;
        // A loop that fell far behind does not fire a burst of reports.
        let late = start + Duration::from_secs(10);
        r.report(late, s, Time::default(), "odom");
        assert!(!r.due(late + Duration::from_millis(500)));
    }
}
