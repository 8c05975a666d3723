//! Track lifecycle: a track starts tentative from an unmatched detection, is confirmed after
//! n detections within a time window with person evidence, coasts through misses, and is deleted;
//! static clutter (never moved) is reported only while it is seen often enough. Windows are in
//! seconds; where a rule needs a number of scans (the scans a window holds) it takes the measured
//! scan period ([`ScanPeriod`]).

use super::association::{Measurement, TrackView};
use super::kalman::{self, KalmanConfig};
use idtrack_core::Stamp;
use nalgebra::{Matrix4, Point2, Vector2, Vector4};
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;

/// Track initiation, confirmation and deletion. Every duration is in seconds of the detections'
/// stamps, so the tracker behaves the same with any scan rate (5-40 Hz); the defaults are the
/// frame counts this tracker was tuned with on the simulator's 12 Hz laser, put half-way between
/// two scans so that stamp jitter does not move a boundary (at 12 Hz the tracker does exactly
/// what it did with frame counts).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct LifecycleConfig {
    /// A track is confirmed after `confirm_hits` detections (a count) within the last
    /// `confirm_window_s` seconds, the current scan's included. 3 in 0.375 s: 3 of the last 5
    /// scans at 12 Hz.
    pub confirm_hits: u32,
    pub confirm_window_s: f64,
    /// Confirmed tracks are predicted without detections for up to this long after their last
    /// detection (and at most as long as they had detections), then deleted. 1.7 s: 20 scans at
    /// 12 Hz (the issue asks that a 1 s occlusion keeps the id).
    pub max_occluded_s: f64,
    /// Unmatched detections below this confidence do not start tracks.
    pub min_new_track_confidence: f64,
    /// No new track within this distance of an existing one (a person's unpaired second leg), m.
    pub min_new_track_separation: f64,
    /// The running mean of detection confidence must reach this before a track is confirmed.
    pub min_track_confidence: f64,
    /// Static clutter (table and chair legs look like legs) is kept from becoming a person: a track
    /// is confirmed only with person evidence: two legs seen in at least `min_two_leg_hits`
    /// detections (a count, like `confirm_hits`), or one depth (upper-body) detection, or
    /// `motion_evidence` metres travelled.
    pub require_person_evidence: bool,
    pub min_two_leg_hits: u32,
    pub motion_evidence: f64,
    /// A confirmed track that has not moved (`motion_evidence`) is reported only while it was
    /// detected in at least this fraction of the scans of its last `stationary_window_s` seconds
    /// (of its life while it is younger, but at least [`STATIONARY_MIN_SPAN_S`]). Bins, pillars
    /// and chair legs that the classifier calls a leg in some scans only (they flicker as a moving
    /// robot sees them under changing beam angles) would otherwise be coasted through every gap as
    /// an "occluded person"; a person standing still is seen more often (on the simulator: people
    /// standing 3-4 m away in 48-86 % of scans, bins and a pillar at 4-4.5 m in 23-39 %;
    /// `idtrack track-sim` with 0.3 / 0.4 / 0.5 in docs/tracker.md). The track is kept (with its
    /// id) while not reported. 0 disables. 2.45 s: the last 30 scans at 12 Hz.
    pub stationary_min_hit_rate: f64,
    pub stationary_window_s: f64,
    /// A stationary track is reported only while its last detection is at most this old (a
    /// person standing still does not move while hidden; clutter's gaps are long). 0: no limit
    /// beyond the hit rate. 0.55 s: 6 missed scans at 12 Hz.
    pub stationary_max_coast_s: f64,
    /// Coast a confirmed track that has moved for at most as long as it had detections (its
    /// detections times the scan period, on top of `max_occluded_s`). Stationary tracks are kept
    /// until their last detection has left the stationary window (or `max_occluded_s`, if longer),
    /// reported only while their detection rate holds.
    pub coast_limit_by_hits: bool,
    /// A confirmed track that has moved is updated by a weak leg detection (below
    /// `legs.min_confidence`, see `LegDetectorConfig::track_min_confidence`) within this
    /// distance of its prediction, metres, when no detection matched it ...
    pub weak_max_distance: f64,
    /// ... for at most this many seconds of weak-only scans since its last detection; then it
    /// coasts as without (and is deleted after `max_occluded_s`), so a track that weak clutter (a
    /// chair leg at p 0.3) caught does not live on. 0 disables weak updates. 9.95 s: 119 scans at
    /// 12 Hz (weak updates stopped at the 120th).
    pub max_weak_s: f64,
}

/// The shortest span a stationary track's detection rate is measured over, seconds: a burst of 3
/// detections in 5 scans is not a rate of 60 %. 0.8 s: 10 scans at 12 Hz.
pub const STATIONARY_MIN_SPAN_S: f64 = 0.8;

/// Fields that counted frames, and the fields in seconds that replaced them: a config file that
/// still sets an old one is refused with the new name.
pub const RENAMED_FIELDS: [(&str, &str); 5] = [
    ("confirm_window", "confirm_window_s"),
    ("max_occluded_frames", "max_occluded_s"),
    ("stationary_window", "stationary_window_s"),
    ("stationary_max_coast", "stationary_max_coast_s"),
    ("max_weak_frames", "max_weak_s"),
];

impl Default for LifecycleConfig {
    fn default() -> Self {
        LifecycleConfig {
            confirm_hits: 3,
            confirm_window_s: 0.375,
            max_occluded_s: 1.7,
            min_new_track_confidence: 0.4,
            min_new_track_separation: 0.45,
            min_track_confidence: 0.55,
            require_person_evidence: true,
            min_two_leg_hits: 3,
            motion_evidence: 0.5,
            stationary_min_hit_rate: 0.3,
            stationary_window_s: 2.45,
            stationary_max_coast_s: 0.55,
            coast_limit_by_hits: true,
            weak_max_distance: 0.5,
            max_weak_s: 9.95,
        }
    }
}

impl LifecycleConfig {
    /// How long a track keeps the stamps of its detections: the longest window that counts them.
    fn horizon(&self) -> f64 {
        self.confirm_window_s.max(self.stationary_window_s)
    }
}

/// The time of the current scan, for the lifecycle rules.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Clock {
    pub now: Stamp,
    /// Seconds since the previous scan (0 for the first).
    pub dt: f64,
    /// The scan period, seconds ([`ScanPeriod`]): how many scans a window holds.
    pub period: f64,
}

impl Clock {
    fn since(&self, s: Stamp) -> f64 {
        self.now.secs_since(s)
    }

    /// The confirmation rule at this scan rate: `confirm_hits` of `confirm_hits + 2` scans, as
    /// the defaults are at 12 Hz (3 of 5), whatever the rate. The window is `confirm_window_s`,
    /// or longer at a slow laser so that it holds `confirm_hits + 2` scans (at 7.5 Hz 0.375 s
    /// holds only 3: 3 of 3 would miss anyone not seen in every scan); the hits needed are the
    /// same share of the scans the window holds, so a fast laser (10 scans in 0.375 s at 25 Hz)
    /// needs 6 of them, not 3.
    pub(crate) fn confirm_rule(&self, lc: &LifecycleConfig) -> (f64, u32) {
        let n = lc.confirm_hits.max(1) as f64;
        let p = self.period.max(1e-6);
        let window = lc.confirm_window_s.max((n + 1.5) * p);
        let scans = (window / p + 1e-9).floor() + 1.0;
        let share = n / (n + 2.0);
        let hits = ((share * scans) - 1e-9).ceil().max(n);
        (window, hits as u32)
    }
    /// Scans in `secs` seconds, rounded up.
    fn scans_in(&self, secs: f64) -> f64 {
        (secs / self.period).ceil().max(0.0)
    }
}

/// The scan period, as the median of the last [`ScanPeriod::LEN`] intervals between scans: one
/// late scan or a gap in a recording does not change it.
#[derive(Debug, Clone, Default)]
pub(crate) struct ScanPeriod {
    recent: VecDeque<f64>,
}

impl ScanPeriod {
    const LEN: usize = 15;
    /// Before two scans were seen, seconds.
    const UNKNOWN: f64 = 0.1;

    /// Takes the interval `dt` since the previous scan (ignored unless > 0) and returns the
    /// current estimate.
    pub fn push(&mut self, dt: f64) -> f64 {
        if dt.is_finite() && dt > 0.0 {
            if self.recent.len() == Self::LEN {
                self.recent.pop_front();
            }
            self.recent.push_back(dt);
        }
        if self.recent.is_empty() {
            return Self::UNKNOWN;
        }
        let mut v: Vec<f64> = self.recent.iter().copied().collect();
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    }
}

/// One track: its Kalman state (odometry frame) and what its lifecycle rules count.
#[derive(Debug, Clone)]
pub(crate) struct TrackState {
    pub id: u64,
    pub x: Vector4<f64>,
    pub p: Matrix4<f64>,
    pub z: f64,
    pub age: u32,
    pub hits: u32,
    pub misses: u32,
    pub born: Stamp,
    pub last_hit: Stamp,
    /// Stamps of its detections within the config's longest window, oldest first.
    pub hit_stamps: VecDeque<Stamp>,
    pub confirmed: bool,
    pub confidence: f64,
    pub two_leg_hits: u32,
    pub depth_hits: u32,
    pub origin: Point2<f64>,
    pub max_travel: f64,
    /// Seconds of scans that updated it with weak detections only, since its last detection.
    pub weak_time: f64,
}

/// Stamps a track keeps at most, whatever the rate: memory stays bounded.
const MAX_HIT_STAMPS: usize = 4096;

impl TrackState {
    /// A tentative track started from `m`.
    pub fn start(id: u64, m: &Measurement, kc: &KalmanConfig, now: Stamp) -> Self {
        let d = &m.det;
        let (x, p) = kc.initial(d.x, d.y, m.var);
        TrackState {
            id,
            x,
            p,
            z: if d.modality.depth { d.z } else { 0.0 },
            age: 0,
            hits: 1,
            misses: 0,
            born: now,
            last_hit: now,
            hit_stamps: VecDeque::from([now]),
            confirmed: false,
            confidence: d.confidence,
            two_leg_hits: (m.legs >= 2) as u32,
            depth_hits: d.modality.depth as u32,
            origin: Point2::new(d.x, d.y),
            max_travel: 0.0,
            weak_time: 0.0,
        }
    }

    pub fn view(&self) -> TrackView {
        TrackView {
            id: self.id,
            position: Point2::new(self.x[0], self.x[1]),
            velocity: Vector2::new(self.x[2], self.x[3]),
            covariance: self.p.fixed_view::<2, 2>(0, 0).into_owned(),
            confirmed: self.confirmed,
        }
    }

    /// After the prediction of a new frame.
    pub fn predicted(&mut self, pred: &kalman::Prediction) {
        pred.apply(&mut self.x, &mut self.p);
        self.age += 1;
    }

    /// A detection (weak or not) at `now`.
    fn hit(&mut self, lc: &LifecycleConfig, now: Stamp) {
        self.hits += 1;
        self.misses = 0;
        self.last_hit = now;
        let horizon = lc.horizon();
        while self.hit_stamps.len() >= MAX_HIT_STAMPS
            || self
                .hit_stamps
                .front()
                .is_some_and(|s| now.secs_since(*s) > horizon)
        {
            self.hit_stamps.pop_front();
        }
        self.hit_stamps.push_back(now);
    }

    /// Detections within the last `window` seconds, the current scan's included.
    fn hits_within(&self, clock: &Clock, window: f64) -> u32 {
        self.hit_stamps
            .iter()
            .rev()
            .take_while(|s| clock.since(**s) <= window)
            .count() as u32
    }

    /// Updated by a detection: all its evidence counts.
    pub fn detected(&mut self, m: &Measurement, lc: &LifecycleConfig, clock: &Clock) {
        let d = &m.det;
        kalman::update(&mut self.x, &mut self.p, Vector2::new(d.x, d.y), m.var);
        self.weak_time = 0.0;
        self.hit(lc, clock.now);
        self.confidence = 0.7 * self.confidence + 0.3 * d.confidence;
        if m.legs >= 2 {
            self.two_leg_hits += 1;
        }
        if d.modality.depth {
            self.depth_hits += 1;
            self.z = if self.z > 0.0 {
                0.7 * self.z + 0.3 * d.z
            } else {
                d.z
            };
        }
        let travel = (Point2::new(self.x[0], self.x[1]) - self.origin).norm();
        self.max_travel = self.max_travel.max(travel);
    }

    /// Updated by a weak detection: position and hit only, no confidence, evidence or travel.
    pub fn detected_weak(&mut self, m: &Measurement, lc: &LifecycleConfig, clock: &Clock) {
        kalman::update(
            &mut self.x,
            &mut self.p,
            Vector2::new(m.det.x, m.det.y),
            m.var,
        );
        self.weak_time += clock.dt;
        self.hit(lc, clock.now);
    }

    pub fn missed(&mut self) {
        self.misses += 1;
    }

    /// Whether a confirmed track without a detection may take a weak one.
    pub fn wants_weak(&self, lc: &LifecycleConfig) -> bool {
        self.confirmed && self.max_travel >= lc.motion_evidence && self.weak_time < lc.max_weak_s
    }

    /// Person evidence for confirmation (see [`LifecycleConfig::require_person_evidence`]);
    /// `with_motion`: travelled distance counts too.
    fn has_evidence(&self, lc: &LifecycleConfig, with_motion: bool) -> bool {
        !lc.require_person_evidence
            || self.two_leg_hits >= lc.min_two_leg_hits
            || self.depth_hits > 0
            || (with_motion && self.max_travel >= lc.motion_evidence)
    }

    /// Confirms a tentative track with enough recent hits, confidence and evidence. Returns
    /// whether it was confirmed now.
    pub fn try_confirm(&mut self, lc: &LifecycleConfig, clock: &Clock) -> bool {
        if self.confirmed {
            return false;
        }
        let (window, hits) = clock.confirm_rule(lc);
        let recent = self.hits_within(clock, window);
        if recent >= hits
            && self.confidence >= lc.min_track_confidence
            && self.has_evidence(lc, true)
        {
            self.confirmed = true;
            return true;
        }
        false
    }

    /// Confirms a track born this frame when one hit is enough (`confirm_hits` 1).
    pub fn try_confirm_at_birth(&mut self, lc: &LifecycleConfig) -> bool {
        if !self.confirmed
            && lc.confirm_hits <= 1
            && self.confidence >= lc.min_track_confidence
            && self.has_evidence(lc, false)
        {
            self.confirmed = true;
            return true;
        }
        false
    }

    /// Whether the track lives on after this scan's misses.
    pub fn keep(&self, lc: &LifecycleConfig, clock: &Clock) -> bool {
        let unseen = clock.since(self.last_hit);
        if self.confirmed {
            // Never predicted for longer than it was observed: a track confirmed from a few
            // detections (often clutter that slid along a wall) does not fly on for 2 s.
            let stationary =
                lc.stationary_min_hit_rate > 0.0 && self.max_travel < lc.motion_evidence;
            let limit = if stationary {
                // Kept (unreported once its rate drops) until its last detection has left the
                // window, so that the detection rate of flickering clutter is measured over the
                // window rather than restarting with every new burst.
                lc.max_occluded_s.max(lc.stationary_window_s + clock.period)
            } else if lc.coast_limit_by_hits {
                // Half a period of margin for stamp jitter.
                lc.max_occluded_s
                    .min((self.hits as f64 + 0.5) * clock.period)
            } else {
                lc.max_occluded_s
            };
            unseen <= limit
        } else {
            // Tentative: keep while it can still collect hits in the scans left of its first
            // confirmation window; once it has collected them but lacks person evidence, keep
            // while it is seen (within half a window: it may start walking).
            let (window, hits) = clock.confirm_rule(lc);
            let recent = self.hits_within(clock, window) as f64;
            let remaining = clock.scans_in(window - clock.since(self.born));
            recent + remaining >= hits as f64 || (unseen <= window / 2.0 && self.hits >= hits)
        }
    }

    /// Whether a confirmed track is reported: see [`LifecycleConfig::stationary_min_hit_rate`].
    pub fn reportable(&self, lc: &LifecycleConfig, clock: &Clock) -> bool {
        if lc.stationary_min_hit_rate <= 0.0 || self.max_travel >= lc.motion_evidence {
            return true;
        }
        if lc.stationary_max_coast_s > 0.0 && clock.since(self.last_hit) > lc.stationary_max_coast_s
        {
            return false;
        }
        // The scans of the window, or of the track's life while it is younger (scans before it
        // was born count as misses up to the minimum span), so a burst of 3 detections in 5
        // scans is not a rate of 60 %; a new person seen in every scan is reported at
        // confirmation anyway.
        let window = clock.scans_in(lc.stationary_window_s);
        let lived = (clock.since(self.born) / clock.period).round() + 1.0;
        let min_span = clock.scans_in(STATIONARY_MIN_SPAN_S).min(window);
        let denom = window.min(lived).max(min_span);
        self.hits_within(clock, lc.stationary_window_s) as f64 >= lc.stationary_min_hit_rate * denom
    }
}

/// Whether an unmatched detection starts a track: confident enough, and not next to an existing
/// track (a person's unpaired second leg).
pub(crate) fn starts_track(m: &Measurement, tracks: &[TrackState], lc: &LifecycleConfig) -> bool {
    let d = &m.det;
    // Written as `c < min` (not `c >= min`): a NaN confidence is not filtered out here.
    if d.confidence < lc.min_new_track_confidence {
        return false;
    }
    !tracks
        .iter()
        .any(|t| (t.x[0] - d.x).hypot(t.x[1] - d.y) < lc.min_new_track_separation)
}

#[cfg(test)]
mod confirm_rule_tests {
    use super::*;

    /// 3 of 5 scans' share at any rate: the window holds at least 5 scans, the hits scale.
    #[test]
    fn the_confirmation_rule_keeps_its_share_of_scans_at_any_rate() {
        let lc = LifecycleConfig::default();
        let rule = |hz: f64| {
            Clock {
                now: Stamp::ZERO,
                dt: 1.0 / hz,
                period: 1.0 / hz,
            }
            .confirm_rule(&lc)
        };
        let (w, h) = rule(12.0);
        assert!((w - 0.375).abs() < 1e-12 && h == 3, "12 Hz: {w} {h}");
        let (w, h) = rule(7.5);
        assert!((w - 0.6).abs() < 1e-9 && h == 3, "7.5 Hz: {w} {h}");
        let (w, h) = rule(25.0);
        assert!((w - 0.375).abs() < 1e-12 && h == 6, "25 Hz: {w} {h}");
        let (_, h) = rule(40.0);
        assert_eq!(h, 10, "40 Hz: 16 scans in 0.375 s");
    }
}
