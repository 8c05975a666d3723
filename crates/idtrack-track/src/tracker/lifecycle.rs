//! Track lifecycle: a track starts tentative from an unmatched detection, is confirmed after
//! n-of-m detections with person evidence, coasts through misses, and is deleted; static clutter
//! (never moved) is reported only while it is seen often enough.

use super::association::{Measurement, TrackView};
use super::kalman::{self, KalmanConfig};
use nalgebra::{Matrix4, Point2, Vector2, Vector4};
use serde::{Deserialize, Serialize};

/// Track initiation, confirmation and deletion.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct LifecycleConfig {
    /// A track is confirmed after `confirm_hits` detections within its last `confirm_window` frames.
    pub confirm_hits: u32,
    pub confirm_window: u32,
    /// Confirmed tracks are predicted without detections for up to this many frames (and at most
    /// as many frames as they had detections), then deleted (2 s at a 10 Hz laser; the issue asks
    /// that a 1 s occlusion keeps the id).
    pub max_occluded_frames: u32,
    /// Unmatched detections below this confidence do not start tracks.
    pub min_new_track_confidence: f64,
    /// No new track within this distance of an existing one (a person's unpaired second leg), m.
    pub min_new_track_separation: f64,
    /// The running mean of detection confidence must reach this before a track is confirmed.
    pub min_track_confidence: f64,
    /// Static clutter (table and chair legs look like legs) is kept from becoming a person: a track
    /// is confirmed only with person evidence: two legs seen in at least `min_two_leg_hits` frames,
    /// or one depth (upper-body) detection, or `motion_evidence` metres travelled.
    pub require_person_evidence: bool,
    pub min_two_leg_hits: u32,
    pub motion_evidence: f64,
    /// A confirmed track that has not moved (`motion_evidence`) is reported only while it was detected in at least this fraction of its last
    /// `stationary_window` frames. Bins, pillars and chair legs that the classifier calls a leg in
    /// some scans only (they flicker as a moving robot sees them under changing beam angles) would
    /// otherwise be coasted through every gap as an "occluded person"; a person standing still is
    /// seen more often (on the simulator: people standing 3-4 m away in 48-86 % of scans, bins and
    /// a pillar at 4-4.5 m in 23-39 %; `idtrack track-sim` with 0.3 / 0.4 / 0.5 in docs/tracker.md).
    /// The track is kept (with its id) while not reported. 0 disables.
    pub stationary_min_hit_rate: f64,
    pub stationary_window: u32,
    /// A stationary track is reported through at most this many consecutive missed frames (a
    /// person standing still does not move while hidden; clutter's gaps are long). 0: no limit
    /// beyond the hit rate.
    pub stationary_max_coast: u32,
    /// Coast a confirmed track that has moved for at most as many frames as it had detections
    /// (on top of `max_occluded_frames`). Stationary tracks are kept for
    /// `max(max_occluded_frames, stationary_window)` frames instead (reported only while their
    /// detection rate holds).
    pub coast_limit_by_hits: bool,
    /// A confirmed track that has moved is updated by a weak leg detection (below
    /// `legs.min_confidence`, see `LegDetectorConfig::track_min_confidence`) within this
    /// distance of its prediction, metres, when no detection matched it ...
    pub weak_max_distance: f64,
    /// ... for at most this many frames in a row; then it coasts as without (and is deleted after
    /// `max_occluded_frames`), so a track that weak clutter (a chair leg at p 0.3) caught does
    /// not live on. 0 disables weak updates.
    pub max_weak_frames: u32,
}

impl Default for LifecycleConfig {
    fn default() -> Self {
        LifecycleConfig {
            confirm_hits: 3,
            confirm_window: 5,
            max_occluded_frames: 20,
            min_new_track_confidence: 0.4,
            min_new_track_separation: 0.45,
            min_track_confidence: 0.55,
            require_person_evidence: true,
            min_two_leg_hits: 3,
            motion_evidence: 0.5,
            stationary_min_hit_rate: 0.3,
            stationary_window: 30,
            stationary_max_coast: 6,
            coast_limit_by_hits: true,
            weak_max_distance: 0.5,
            max_weak_frames: 120,
        }
    }
}

impl LifecycleConfig {
    /// The frames of the confirmation window as a mask over a track's detection history.
    pub(crate) fn window_mask(&self) -> u32 {
        if self.confirm_window >= 32 {
            u32::MAX
        } else {
            (1u32 << self.confirm_window) - 1
        }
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
    /// Bit i set = detected i frames ago.
    pub history: u32,
    pub confirmed: bool,
    pub confidence: f64,
    pub two_leg_hits: u32,
    pub depth_hits: u32,
    pub origin: Point2<f64>,
    pub max_travel: f64,
    /// Consecutive frames updated by weak detections only.
    pub weak_run: u32,
}

impl TrackState {
    /// A tentative track started from `m`.
    pub fn start(id: u64, m: &Measurement, kc: &KalmanConfig) -> Self {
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
            history: 1,
            confirmed: false,
            confidence: d.confidence,
            two_leg_hits: (m.legs >= 2) as u32,
            depth_hits: d.modality.depth as u32,
            origin: Point2::new(d.x, d.y),
            max_travel: 0.0,
            weak_run: 0,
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
        self.history <<= 1;
    }

    /// Updated by a detection: all its evidence counts.
    pub fn detected(&mut self, m: &Measurement) {
        let d = &m.det;
        kalman::update(&mut self.x, &mut self.p, Vector2::new(d.x, d.y), m.var);
        self.weak_run = 0;
        self.hits += 1;
        self.misses = 0;
        self.history |= 1;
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
    pub fn detected_weak(&mut self, m: &Measurement) {
        kalman::update(
            &mut self.x,
            &mut self.p,
            Vector2::new(m.det.x, m.det.y),
            m.var,
        );
        self.weak_run += 1;
        self.hits += 1;
        self.misses = 0;
        self.history |= 1;
    }

    pub fn missed(&mut self) {
        self.misses += 1;
    }

    /// Whether a confirmed track without a detection may take a weak one.
    pub fn wants_weak(&self, lc: &LifecycleConfig) -> bool {
        self.confirmed
            && self.max_travel >= lc.motion_evidence
            && self.weak_run < lc.max_weak_frames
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
    pub fn try_confirm(&mut self, lc: &LifecycleConfig) -> bool {
        if self.confirmed {
            return false;
        }
        let recent = (self.history & lc.window_mask()).count_ones();
        if recent >= lc.confirm_hits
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

    /// Whether the track lives on after this frame's misses.
    pub fn keep(&self, lc: &LifecycleConfig) -> bool {
        if self.confirmed {
            // Never predicted for longer than it was observed: a track confirmed from a few
            // detections (often clutter that slid along a wall) does not fly on for 2 s.
            let stationary =
                lc.stationary_min_hit_rate > 0.0 && self.max_travel < lc.motion_evidence;
            let limit = if stationary {
                // Kept (unreported once its rate drops) for a whole window, so that the
                // detection rate of flickering clutter is measured over the window rather
                // than restarting with every new burst.
                lc.max_occluded_frames.max(lc.stationary_window)
            } else if lc.coast_limit_by_hits {
                lc.max_occluded_frames.min(self.hits)
            } else {
                lc.max_occluded_frames
            };
            self.misses <= limit
        } else {
            // Tentative: keep while it can still collect hits; once it has collected them but
            // lacks person evidence, keep while it is seen (it may start walking).
            let recent = (self.history & lc.window_mask()).count_ones();
            let remaining = lc
                .confirm_window
                .saturating_sub(self.age.min(lc.confirm_window));
            recent + remaining >= lc.confirm_hits
                || (self.misses <= 2 && self.hits >= lc.confirm_hits)
        }
    }

    /// Whether a confirmed track is reported: see [`LifecycleConfig::stationary_min_hit_rate`].
    pub fn reportable(&self, lc: &LifecycleConfig) -> bool {
        if lc.stationary_min_hit_rate <= 0.0 || self.max_travel >= lc.motion_evidence {
            return true;
        }
        // Over the track's life while it is younger than the window, but over at least 10 frames
        // (frames before it was born count as misses), so a burst of 3 detections in 5 frames is
        // not a rate of 60 %; a new person seen in every frame is reported at confirmation anyway.
        let w = lc.stationary_window.min(self.age + 1).clamp(1, 32);
        let mask = if w >= 32 { u32::MAX } else { (1u32 << w) - 1 };
        if lc.stationary_max_coast > 0 && self.misses > lc.stationary_max_coast {
            return false;
        }
        let denom = w.max(10.min(lc.stationary_window));
        (self.history & mask).count_ones() as f64 >= lc.stationary_min_hit_rate * denom as f64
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
