//! Multi-person tracker: a constant-velocity Kalman filter per person, nearest-neighbour data
//! association with a Mahalanobis gate (the paper's; global nearest neighbour as an option), n-of-m
//! initiation, and coasting through occlusions with the motion model for a configured number of
//! frames, as the paper describes SPENCER's tracker.
//!
//! Tracks live in the odometry frame when odometry is given (so a turning robot does not smear
//! them) and are reported in the base frame.

use crate::depth::{UpperBodyConfig, UpperBodyDetector};
use crate::forest::LegClassifier;
use crate::fusion::{fuse_detections, FusedDetection, FusionConfig};
use crate::legs::{laser_to_base, pair_legs, LegDetector, LegDetectorConfig, PairingConfig};
use idtrack_core::{
    CameraInfo, DepthImage, InputError, LaserScan, PersonDetection, Pose2D, SensorMount, Stamp,
    Track,
};
use nalgebra::{Matrix2, Matrix4, Point2, Vector2, Vector4};
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// Kalman filter noise model.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct KalmanConfig {
    /// White-noise acceleration, m/s^2 (people start, stop and turn within about a second).
    pub accel_std: f64,
    /// Position noise of laser (leg-pair) detections, m.
    pub laser_std: f64,
    /// Position noise of a single leg (the person centre is up to a leg radius + half a stride off), m.
    pub single_leg_std: f64,
    /// Position noise of depth-only detections, m (D435 depth error grows with range).
    pub depth_std: f64,
    /// Initial velocity uncertainty of a new track, m/s (walking speed).
    pub initial_velocity_std: f64,
}

impl Default for KalmanConfig {
    fn default() -> Self {
        KalmanConfig {
            accel_std: 1.5,
            laser_std: 0.08,
            single_leg_std: 0.15,
            depth_std: 0.2,
            initial_velocity_std: 1.0,
        }
    }
}

/// Data association method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AssociationMethod {
    /// Greedy nearest neighbour: cheapest pair first (the paper's / SPENCER's default).
    #[default]
    Greedy,
    /// Global nearest neighbour: minimum total cost assignment (Hungarian / Jonker-Volgenant).
    Hungarian,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct AssociationConfig {
    pub method: AssociationMethod,
    /// Gate on the squared Mahalanobis distance (9.21 = chi-square 99% with 2 degrees of freedom).
    pub gate_mahalanobis_sq: f64,
    /// Hard Euclidean gate, metres, so that a long-coasting track with a big covariance does not
    /// grab detections far away.
    pub max_distance: f64,
}

impl Default for AssociationConfig {
    fn default() -> Self {
        AssociationConfig {
            method: AssociationMethod::Greedy,
            gate_mahalanobis_sq: 9.21,
            max_distance: 1.0,
        }
    }
}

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

/// The tracker's single configuration, one nested config per stage.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct TrackerConfig {
    pub legs: LegDetectorConfig,
    pub pairing: PairingConfig,
    pub upper_body: UpperBodyConfig,
    pub fusion: FusionConfig,
    pub kalman: KalmanConfig,
    pub association: AssociationConfig,
    pub lifecycle: LifecycleConfig,
    /// Depth detections are fused with the scan whose stamp is within this many seconds of theirs.
    pub depth_max_age: f64,
}

impl Default for TrackerConfig {
    /// The same as [`TrackerConfig::new`] (so a JSON config with missing fields gets 0.2 s too).
    fn default() -> Self {
        Self::new()
    }
}

impl TrackerConfig {
    /// The defaults, with `depth_max_age` 0.2 s (two 10 Hz scans).
    pub fn new() -> Self {
        TrackerConfig {
            legs: LegDetectorConfig::default(),
            pairing: PairingConfig::default(),
            upper_body: UpperBodyConfig::default(),
            fusion: FusionConfig::default(),
            kalman: KalmanConfig::default(),
            association: AssociationConfig::default(),
            lifecycle: LifecycleConfig::default(),
            depth_max_age: 0.2,
        }
    }
    pub fn validate(&self, source: &str) -> Result<(), InputError> {
        self.legs.segment.validate(source)?;
        self.upper_body.validate(source)?;
        let pos = |name: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(InputError::bad_field(
                    source,
                    name,
                    format!("must be > 0, got {v}"),
                ))
            }
        };
        pos("kalman.accel_std", self.kalman.accel_std)?;
        pos("kalman.laser_std", self.kalman.laser_std)?;
        pos("kalman.single_leg_std", self.kalman.single_leg_std)?;
        pos("kalman.depth_std", self.kalman.depth_std)?;
        pos(
            "kalman.initial_velocity_std",
            self.kalman.initial_velocity_std,
        )?;
        pos(
            "association.gate_mahalanobis_sq",
            self.association.gate_mahalanobis_sq,
        )?;
        pos("association.max_distance", self.association.max_distance)?;
        pos("fusion.gate", self.fusion.gate)?;
        pos(
            "lifecycle.weak_max_distance",
            self.lifecycle.weak_max_distance,
        )?;
        let tm = self.legs.track_min_confidence;
        if !(0.0..=1.0).contains(&tm) {
            return Err(InputError::bad_field(
                source,
                "legs.track_min_confidence",
                format!("must be in [0, 1], got {tm}"),
            ));
        }
        let l = &self.lifecycle;
        if !(0.0..=1.0).contains(&l.stationary_min_hit_rate) {
            return Err(InputError::bad_field(
                source,
                "lifecycle.stationary_min_hit_rate",
                format!("must be in [0, 1], got {}", l.stationary_min_hit_rate),
            ));
        }
        if l.stationary_window == 0 || l.stationary_window > 32 {
            return Err(InputError::bad_field(
                source,
                "lifecycle.stationary_window",
                format!("need 1..=32 frames, got {}", l.stationary_window),
            ));
        }
        if l.confirm_hits == 0 || l.confirm_window < l.confirm_hits || l.confirm_window > 32 {
            return Err(InputError::bad_field(
                source,
                "lifecycle.confirm_hits/confirm_window",
                format!(
                    "need 1 <= confirm_hits <= confirm_window <= 32, got {} of {}",
                    l.confirm_hits, l.confirm_window
                ),
            ));
        }
        if !(self.depth_max_age.is_finite() && self.depth_max_age >= 0.0) {
            return Err(InputError::bad_field(
                source,
                "depth_max_age",
                format!("must be >= 0, got {}", self.depth_max_age),
            ));
        }
        Ok(())
    }
}

/// What a distance function sees of a track: its predicted state (odometry frame).
#[derive(Debug, Clone, Copy)]
pub struct TrackView {
    pub id: u64,
    pub position: Point2<f64>,
    pub velocity: Vector2<f64>,
    /// Predicted position covariance.
    pub covariance: Matrix2<f64>,
    pub confirmed: bool,
}

/// A swappable association cost (as norfair's distance functions): `None` when outside the gate.
/// `measurement_var` is the variance of the detection's position noise, m^2.
pub trait TrackDistance: Send + Sync {
    fn cost(&self, track: &TrackView, det: &PersonDetection, measurement_var: f64) -> Option<f64>;
}

/// Squared Mahalanobis distance with the innovation covariance, gated (the default).
#[derive(Debug, Clone, Copy)]
pub struct MahalanobisDistance {
    pub gate_sq: f64,
    pub max_distance: f64,
}

impl TrackDistance for MahalanobisDistance {
    fn cost(&self, t: &TrackView, d: &PersonDetection, var: f64) -> Option<f64> {
        let nu = Vector2::new(d.x - t.position.x, d.y - t.position.y);
        if nu.norm() > self.max_distance {
            return None;
        }
        let s = t.covariance + Matrix2::identity() * var;
        let m = nu.dot(&(s.try_inverse()? * nu));
        (m <= self.gate_sq).then_some(m)
    }
}

/// Plain Euclidean distance with a gate, metres.
#[derive(Debug, Clone, Copy)]
pub struct EuclideanDistance {
    pub gate: f64,
}

impl TrackDistance for EuclideanDistance {
    fn cost(&self, t: &TrackView, d: &PersonDetection, _var: f64) -> Option<f64> {
        let e = (d.x - t.position.x).hypot(d.y - t.position.y);
        (e <= self.gate).then_some(e)
    }
}

#[derive(Debug, Clone)]
struct TrackState {
    id: u64,
    x: Vector4<f64>,
    p: Matrix4<f64>,
    z: f64,
    age: u32,
    hits: u32,
    misses: u32,
    /// Bit i set = detected i frames ago.
    history: u32,
    confirmed: bool,
    confidence: f64,
    two_leg_hits: u32,
    depth_hits: u32,
    origin: Point2<f64>,
    max_travel: f64,
    /// Consecutive frames updated by weak detections only.
    weak_run: u32,
}

impl TrackState {
    fn view(&self) -> TrackView {
        TrackView {
            id: self.id,
            position: Point2::new(self.x[0], self.x[1]),
            velocity: Vector2::new(self.x[2], self.x[3]),
            covariance: self.p.fixed_view::<2, 2>(0, 0).into_owned(),
            confirmed: self.confirmed,
        }
    }
}

/// Counters of what the tracker threw away or did, for diagnostics.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct TrackerStats {
    pub scans: u64,
    pub dropped_beams: u64,
    pub rejected_segments: u64,
    pub legs: u64,
    pub laser_people: u64,
    pub depth_frames: u64,
    pub depth_people: u64,
    /// Buffered depth detections dropped unused (an older frame than the one fused, or too old).
    pub depth_expired: u64,
    pub resets: u64,
    pub tracks_created: u64,
    pub tracks_confirmed: u64,
}

/// The person tracker: laser legs + depth upper bodies -> fused detections -> tracks.
pub struct PersonTracker {
    config: TrackerConfig,
    legs: LegDetector,
    upper: UpperBodyDetector,
    distance: Box<dyn TrackDistance>,
    tracks: Vec<TrackState>,
    next_id: u64,
    last_stamp: Option<Stamp>,
    last_odom: Pose2D,
    /// Buffered depth detections, odometry frame.
    depth_buffer: Vec<PersonDetection>,
    output: Vec<Track>,
    /// The detections of the last update, base frame (diagnostics, as SPENCER publishes them).
    last_detections: Vec<FusedDetection>,
    stats: TrackerStats,
}

impl std::fmt::Debug for PersonTracker {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PersonTracker")
            .field("config", &self.config)
            .field("tracks", &self.tracks.len())
            .finish_non_exhaustive()
    }
}

impl PersonTracker {
    /// A tracker with the committed default leg model.
    pub fn new(config: TrackerConfig) -> Result<Self, InputError> {
        Self::with_classifier(
            config,
            Arc::new(crate::forest::RandomForest::default_model()),
        )
    }

    pub fn with_classifier(
        config: TrackerConfig,
        classifier: Arc<dyn LegClassifier>,
    ) -> Result<Self, InputError> {
        config.validate("TrackerConfig")?;
        let a = config.association;
        Ok(PersonTracker {
            legs: LegDetector::new(config.legs, classifier),
            upper: UpperBodyDetector::new(config.upper_body),
            distance: Box::new(MahalanobisDistance {
                gate_sq: a.gate_mahalanobis_sq,
                max_distance: a.max_distance,
            }),
            config,
            tracks: Vec::new(),
            next_id: 1,
            last_stamp: None,
            last_odom: Pose2D::default(),
            depth_buffer: Vec::new(),
            output: Vec::new(),
            last_detections: Vec::new(),
            stats: TrackerStats::default(),
        })
    }

    /// Replace the association cost (for example [`EuclideanDistance`]).
    pub fn with_distance(mut self, d: Box<dyn TrackDistance>) -> Self {
        self.distance = d;
        self
    }

    pub fn config(&self) -> &TrackerConfig {
        &self.config
    }
    pub fn stats(&self) -> TrackerStats {
        self.stats
    }
    pub fn leg_detector(&self) -> &LegDetector {
        &self.legs
    }
    pub fn upper_body_detector(&self) -> &UpperBodyDetector {
        &self.upper
    }

    /// Confirmed tracks after the last update, base frame.
    pub fn tracks(&self) -> &[Track] {
        &self.output
    }

    /// The fused detections the last update associated, base frame (for diagnostics and
    /// visualisation; SPENCER publishes the same on its detection topic).
    pub fn last_detections(&self) -> &[FusedDetection] {
        &self.last_detections
    }

    /// All tracks including tentative ones, base frame of the last update.
    pub fn all_tracks(&self) -> Vec<Track> {
        let stamp = self.last_stamp.unwrap_or_default();
        self.tracks.iter().map(|t| self.to_base(t, stamp)).collect()
    }

    /// Forget all tracks (ids keep counting up, so an id is never reused).
    pub fn reset(&mut self) {
        self.tracks.clear();
        self.depth_buffer.clear();
        self.output.clear();
        self.last_detections.clear();
        self.last_stamp = None;
        self.stats.resets += 1;
    }

    /// One laser scan: detect legs, pair them, fuse with buffered depth detections, track.
    /// `odom` is the base pose in the odometry frame at the scan's stamp (`None`: the robot has not
    /// moved since the last call that gave one). Returns the confirmed tracks, base frame.
    pub fn process_scan(
        &mut self,
        scan: &LaserScan,
        laser_mount: &SensorMount,
        odom: Option<Pose2D>,
    ) -> Result<Vec<Track>, InputError> {
        let ls = self.legs.detect(scan, "scan")?;
        self.stats.scans += 1;
        self.stats.dropped_beams += ls.dropped.total() as u64;
        self.stats.rejected_segments += ls.rejected_segments as u64;
        self.stats.legs += ls.legs.len() as u64;
        let legs_base: Vec<_> = ls
            .legs
            .iter()
            .map(|l| {
                let p = laser_to_base(laser_mount, l.x, l.y);
                idtrack_core::LegDetection {
                    x: p.x,
                    y: p.y,
                    confidence: l.confidence,
                }
            })
            .collect();
        let people = pair_legs(&legs_base, &ls.widths, scan.stamp, &self.config.pairing);
        self.stats.laser_people += people.len() as u64;
        let weak = self.weak_people(&people, &legs_base, &ls, laser_mount, scan.stamp);
        let odom_now = odom.unwrap_or(self.last_odom);
        // The depth frame nearest in time to the scan (within the window) is fused; it and every
        // older frame are then dropped, so each depth frame is used at most once.
        let window = self.config.depth_max_age;
        let best = self
            .depth_buffer
            .iter()
            .map(|d| d.stamp)
            .filter(|s| scan.stamp.secs_since(*s).abs() <= window)
            .min_by(|a, b| {
                scan.stamp
                    .secs_since(*a)
                    .abs()
                    .total_cmp(&scan.stamp.secs_since(*b).abs())
            });
        let depth_now: Vec<PersonDetection> = self
            .depth_buffer
            .iter()
            .filter(|d| Some(d.stamp) == best)
            .map(|d| {
                let p = odom_now.inverse_transform_point(Point2::new(d.x, d.y));
                PersonDetection {
                    x: p.x,
                    y: p.y,
                    ..*d
                }
            })
            .collect();
        let cut = best.map_or(scan.stamp, |b| b.max(scan.stamp));
        let before = self.depth_buffer.len();
        self.depth_buffer.retain(|d| d.stamp > cut);
        let unused = before - self.depth_buffer.len() - depth_now.len();
        self.stats.depth_expired += unused as u64;
        let fused = fuse_detections(&people, &depth_now, &self.config.fusion);
        Ok(self.process_detections_with_weak(scan.stamp, &fused, &weak, odom))
    }

    /// What the legs that made no person say: the weak legs (below `legs.min_confidence`) and
    /// the confident legs pairing left out (a lone leg below `single_leg_min_confidence`), paired
    /// down to `legs.track_min_confidence`, away (> fusion gate) from every person found.
    /// Base frame.
    fn weak_people(
        &self,
        people: &[crate::legs::LaserPerson],
        strong_base: &[idtrack_core::LegDetection],
        ls: &crate::legs::LegScan,
        laser_mount: &SensorMount,
        stamp: Stamp,
    ) -> Vec<FusedDetection> {
        let lc = &self.config.legs;
        if lc.track_min_confidence >= lc.min_confidence || ls.weak_legs.is_empty() {
            return Vec::new();
        }
        let mut legs = strong_base.to_vec();
        let mut widths = ls.widths.clone();
        legs.extend(ls.weak_legs.iter().map(|l| {
            let p = laser_to_base(laser_mount, l.x, l.y);
            idtrack_core::LegDetection {
                x: p.x,
                y: p.y,
                confidence: l.confidence,
            }
        }));
        widths.extend_from_slice(&ls.weak_widths);
        let relaxed = PairingConfig {
            single_leg_min_confidence: lc.track_min_confidence,
            ..self.config.pairing
        };
        let gate = self.config.fusion.gate;
        pair_legs(&legs, &widths, stamp, &relaxed)
            .into_iter()
            .filter(|w| {
                people.iter().all(|p| {
                    (p.detection.x - w.detection.x).hypot(p.detection.y - w.detection.y) > gate
                })
            })
            .map(FusedDetection::from)
            .collect()
    }

    /// Runs the upper-body detector on a depth frame and buffers its detections; they are fused
    /// with the next scan within `depth_max_age`. Returns the number of detections.
    pub fn add_depth(
        &mut self,
        depth: &DepthImage,
        info: &CameraInfo,
        camera_mount: &SensorMount,
        odom: Option<Pose2D>,
    ) -> Result<usize, InputError> {
        let dets = self
            .upper
            .detect(depth, info, camera_mount, "depth image")?;
        self.stats.depth_frames += 1;
        self.stats.depth_people += dets.len() as u64;
        let o = odom.unwrap_or(self.last_odom);
        for d in &dets {
            let p = o.transform_point(Point2::new(d.x, d.y));
            self.depth_buffer.push(PersonDetection {
                x: p.x,
                y: p.y,
                ..*d
            });
        }
        Ok(dets.len())
    }

    /// Depth-only tracking: detect upper bodies and update the tracks at the image's stamp.
    pub fn process_depth(
        &mut self,
        depth: &DepthImage,
        info: &CameraInfo,
        camera_mount: &SensorMount,
        odom: Option<Pose2D>,
    ) -> Result<Vec<Track>, InputError> {
        let dets = self
            .upper
            .detect(depth, info, camera_mount, "depth image")?;
        self.stats.depth_frames += 1;
        self.stats.depth_people += dets.len() as u64;
        let fused: Vec<_> = dets.into_iter().map(FusedDetection::depth_only).collect();
        Ok(self.process_detections(depth.stamp, &fused, odom))
    }

    /// The tracking step on ready detections (base frame at `stamp`). Returns confirmed tracks.
    pub fn process_detections(
        &mut self,
        stamp: Stamp,
        detections: &[FusedDetection],
        odom: Option<Pose2D>,
    ) -> Vec<Track> {
        self.process_detections_with_weak(stamp, detections, &[], odom)
    }

    /// [`Self::process_detections`] plus `weak` detections (base frame), which only update
    /// confirmed tracks that have moved (`lifecycle.motion_evidence`) and found no detection:
    /// they never start, confirm or raise the confidence of a track, and never keep static
    /// clutter reported (its hit rate counts only real detections).
    pub fn process_detections_with_weak(
        &mut self,
        stamp: Stamp,
        detections: &[FusedDetection],
        weak: &[FusedDetection],
        odom: Option<Pose2D>,
    ) -> Vec<Track> {
        if let Some(last) = self.last_stamp {
            if stamp < last {
                // A bag that loops, or a clock reset: old tracks cannot be predicted backwards.
                self.reset();
            }
        }
        let odom = odom.unwrap_or(self.last_odom);
        self.last_odom = odom;
        self.last_detections.clear();
        self.last_detections.extend_from_slice(detections);
        let dt = self
            .last_stamp
            .map(|l| stamp.secs_since(l))
            .unwrap_or(0.0)
            .max(0.0);
        self.last_stamp = Some(stamp);

        // Detections into the odometry frame, with their measurement variance.
        let kc = self.config.kalman;
        let to_odom = |detections: &[FusedDetection]| -> Vec<(PersonDetection, f64, u8)> {
            detections
                .iter()
                .filter(|d| d.detection.x.is_finite() && d.detection.y.is_finite())
                .map(|d| {
                    let p = odom.transform_point(Point2::new(d.detection.x, d.detection.y));
                    let std = if d.legs >= 2 {
                        kc.laser_std
                    } else if d.legs == 1 {
                        kc.single_leg_std
                    } else {
                        kc.depth_std
                    };
                    (
                        PersonDetection {
                            x: p.x,
                            y: p.y,
                            ..d.detection
                        },
                        std * std,
                        d.legs,
                    )
                })
                .collect()
        };
        let dets = to_odom(detections);
        let weak = to_odom(weak);

        // Predict.
        let f = Matrix4::new(
            1.0, 0.0, dt, 0.0, 0.0, 1.0, 0.0, dt, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0,
        );
        let q = {
            let a2 = kc.accel_std * kc.accel_std;
            let (d2, d3, d4) = (dt * dt, dt * dt * dt / 2.0, dt.powi(4) / 4.0);
            Matrix4::new(
                d4, 0.0, d3, 0.0, 0.0, d4, 0.0, d3, d3, 0.0, d2, 0.0, 0.0, d3, 0.0, d2,
            ) * a2
        };
        for t in self.tracks.iter_mut() {
            t.x = f * t.x;
            t.p = f * t.p * f.transpose() + q;
            t.age += 1;
            t.history <<= 1;
        }

        // Associate: confirmed tracks first, so a tentative track cannot steal a person's detection.
        let mut det_used = vec![false; dets.len()];
        let mut assignment: Vec<Option<usize>> = vec![None; self.tracks.len()];
        for pass_confirmed in [true, false] {
            let ti: Vec<usize> = (0..self.tracks.len())
                .filter(|&i| self.tracks[i].confirmed == pass_confirmed)
                .collect();
            let di: Vec<usize> = (0..dets.len()).filter(|&j| !det_used[j]).collect();
            let mut costs: Vec<Option<f64>> = Vec::with_capacity(ti.len() * di.len());
            for &i in &ti {
                let v = self.tracks[i].view();
                for &j in &di {
                    costs.push(self.distance.cost(&v, &dets[j].0, dets[j].1));
                }
            }
            let pairs = match self.config.association.method {
                AssociationMethod::Greedy => greedy(&costs, ti.len(), di.len()),
                AssociationMethod::Hungarian => hungarian(&costs, ti.len(), di.len()),
            };
            for (a, b) in pairs {
                assignment[ti[a]] = Some(di[b]);
                det_used[di[b]] = true;
            }
        }

        // Weak detections, for moving confirmed tracks still without one.
        let lc = self.config.lifecycle;
        let mut weak_assignment: Vec<Option<usize>> = vec![None; self.tracks.len()];
        if !weak.is_empty() {
            let ti: Vec<usize> = (0..self.tracks.len())
                .filter(|&i| {
                    let t = &self.tracks[i];
                    t.confirmed
                        && assignment[i].is_none()
                        && t.max_travel >= lc.motion_evidence
                        && t.weak_run < lc.max_weak_frames
                })
                .collect();
            let mut costs: Vec<Option<f64>> = Vec::with_capacity(ti.len() * weak.len());
            for &i in &ti {
                let v = self.tracks[i].view();
                for w in &weak {
                    let near =
                        (w.0.x - v.position.x).hypot(w.0.y - v.position.y) <= lc.weak_max_distance;
                    costs.push(self.distance.cost(&v, &w.0, w.1).filter(|_| near));
                }
            }
            for (a, b) in greedy(&costs, ti.len(), weak.len()) {
                weak_assignment[ti[a]] = Some(b);
            }
        }

        // Update.
        for (k, (t, a)) in self.tracks.iter_mut().zip(&assignment).enumerate() {
            match a {
                Some(j) => {
                    let (d, var, legs) = &dets[*j];
                    kalman_update(t, Vector2::new(d.x, d.y), *var);
                    t.weak_run = 0;
                    t.hits += 1;
                    t.misses = 0;
                    t.history |= 1;
                    t.confidence = 0.7 * t.confidence + 0.3 * d.confidence;
                    if *legs >= 2 {
                        t.two_leg_hits += 1;
                    }
                    if d.modality.depth {
                        t.depth_hits += 1;
                        t.z = if t.z > 0.0 {
                            0.7 * t.z + 0.3 * d.z
                        } else {
                            d.z
                        };
                    }
                    let travel = (Point2::new(t.x[0], t.x[1]) - t.origin).norm();
                    t.max_travel = t.max_travel.max(travel);
                }
                None => match weak_assignment[k] {
                    Some(j) => {
                        let (d, var, _) = &weak[j];
                        kalman_update(t, Vector2::new(d.x, d.y), *var);
                        t.weak_run += 1;
                        t.hits += 1;
                        t.misses = 0;
                        t.history |= 1;
                    }
                    None => t.misses += 1,
                },
            }
        }
        let window_mask = if lc.confirm_window >= 32 {
            u32::MAX
        } else {
            (1u32 << lc.confirm_window) - 1
        };
        let mut newly_confirmed = 0;
        for t in self.tracks.iter_mut() {
            if !t.confirmed {
                let recent = (t.history & window_mask).count_ones();
                let evidence = !lc.require_person_evidence
                    || t.two_leg_hits >= lc.min_two_leg_hits
                    || t.depth_hits > 0
                    || t.max_travel >= lc.motion_evidence;
                if recent >= lc.confirm_hits && t.confidence >= lc.min_track_confidence && evidence
                {
                    t.confirmed = true;
                    newly_confirmed += 1;
                }
            }
        }
        self.stats.tracks_confirmed += newly_confirmed;
        self.tracks.retain(|t| {
            if t.confirmed {
                // Never predicted for longer than it was observed: a track confirmed from a few
                // detections (often clutter that slid along a wall) does not fly on for 2 s.
                let stationary =
                    lc.stationary_min_hit_rate > 0.0 && t.max_travel < lc.motion_evidence;
                let limit = if stationary {
                    // Kept (unreported once its rate drops) for a whole window, so that the
                    // detection rate of flickering clutter is measured over the window rather
                    // than restarting with every new burst.
                    lc.max_occluded_frames.max(lc.stationary_window)
                } else if lc.coast_limit_by_hits {
                    lc.max_occluded_frames.min(t.hits)
                } else {
                    lc.max_occluded_frames
                };
                t.misses <= limit
            } else {
                // Tentative: keep while it can still collect hits; once it has collected them but
                // lacks person evidence, keep while it is seen (it may start walking).
                let recent = (t.history & window_mask).count_ones();
                let remaining = lc
                    .confirm_window
                    .saturating_sub(t.age.min(lc.confirm_window));
                recent + remaining >= lc.confirm_hits
                    || (t.misses <= 2 && t.hits >= lc.confirm_hits)
            }
        });

        // Start tracks from unused detections.
        for (j, (d, var, legs)) in dets.iter().enumerate() {
            if det_used[j] || d.confidence < lc.min_new_track_confidence {
                continue;
            }
            let near = self
                .tracks
                .iter()
                .any(|t| (t.x[0] - d.x).hypot(t.x[1] - d.y) < lc.min_new_track_separation);
            if near {
                continue;
            }
            let v0 = kc.initial_velocity_std.powi(2);
            let mut p = Matrix4::zeros();
            p[(0, 0)] = *var;
            p[(1, 1)] = *var;
            p[(2, 2)] = v0;
            p[(3, 3)] = v0;
            self.tracks.push(TrackState {
                id: self.next_id,
                x: Vector4::new(d.x, d.y, 0.0, 0.0),
                p,
                z: if d.modality.depth { d.z } else { 0.0 },
                age: 0,
                hits: 1,
                misses: 0,
                history: 1,
                confirmed: false,
                confidence: d.confidence,
                two_leg_hits: (*legs >= 2) as u32,
                depth_hits: d.modality.depth as u32,
                origin: Point2::new(d.x, d.y),
                max_travel: 0.0,
                weak_run: 0,
            });
            self.next_id += 1;
            self.stats.tracks_created += 1;
        }
        // A track confirmed in one frame (confirm_hits = 1).
        for t in self.tracks.iter_mut() {
            if !t.confirmed && lc.confirm_hits <= 1 && t.confidence >= lc.min_track_confidence {
                let evidence = !lc.require_person_evidence
                    || t.two_leg_hits >= lc.min_two_leg_hits
                    || t.depth_hits > 0;
                if evidence {
                    t.confirmed = true;
                    self.stats.tracks_confirmed += 1;
                }
            }
        }

        self.output = self
            .tracks
            .iter()
            .filter(|t| t.confirmed && reportable(t, &lc))
            .map(|t| self.to_base(t, stamp))
            .collect();
        self.output.clone()
    }

    fn to_base(&self, t: &TrackState, stamp: Stamp) -> Track {
        let o = self.last_odom;
        let p = o.inverse_transform_point(Point2::new(t.x[0], t.x[1]));
        let (s, c) = o.theta.sin_cos();
        let r = Matrix2::new(c, -s, s, c);
        let v = r.transpose() * Vector2::new(t.x[2], t.x[3]);
        let cov = r.transpose() * t.p.fixed_view::<2, 2>(0, 0) * r;
        Track {
            id: t.id,
            stamp,
            x: p.x,
            y: p.y,
            z: t.z,
            vx: v.x,
            vy: v.y,
            covariance: [cov[(0, 0)], cov[(0, 1)], cov[(1, 0)], cov[(1, 1)]],
            age: t.age,
            hits: t.hits,
            misses: t.misses,
            is_occluded: t.misses > 0,
            confirmed: t.confirmed,
        }
    }
}

/// Whether a confirmed track is reported: see [`LifecycleConfig::stationary_min_hit_rate`].
fn reportable(t: &TrackState, lc: &LifecycleConfig) -> bool {
    if lc.stationary_min_hit_rate <= 0.0 || t.max_travel >= lc.motion_evidence {
        return true;
    }
    // Over the track's life while it is younger than the window, but over at least 10 frames
    // (frames before it was born count as misses), so a burst of 3 detections in 5 frames is
    // not a rate of 60 %; a new person seen in every frame is reported at confirmation anyway.
    let w = lc.stationary_window.min(t.age + 1).clamp(1, 32);
    let mask = if w >= 32 { u32::MAX } else { (1u32 << w) - 1 };
    if lc.stationary_max_coast > 0 && t.misses > lc.stationary_max_coast {
        return false;
    }
    let denom = w.max(10.min(lc.stationary_window));
    (t.history & mask).count_ones() as f64 >= lc.stationary_min_hit_rate * denom as f64
}

fn kalman_update(t: &mut TrackState, z: Vector2<f64>, var: f64) {
    let pxx = t.p.fixed_view::<2, 2>(0, 0).into_owned();
    let s = pxx + Matrix2::identity() * var;
    let Some(si) = s.try_inverse() else {
        return;
    };
    let pht = t.p.fixed_view::<4, 2>(0, 0).into_owned(); // P H^T
    let k = pht * si;
    let nu = z - Vector2::new(t.x[0], t.x[1]);
    t.x += k * nu;
    // Joseph form for numerical symmetry.
    let mut h = nalgebra::Matrix2x4::zeros();
    h[(0, 0)] = 1.0;
    h[(1, 1)] = 1.0;
    let ikh = Matrix4::identity() - k * h;
    t.p = ikh * t.p * ikh.transpose() + k * (Matrix2::identity() * var) * k.transpose();
}

/// Cheapest gated pair first.
fn greedy(costs: &[Option<f64>], nt: usize, nd: usize) -> Vec<(usize, usize)> {
    let mut c: Vec<(f64, usize, usize)> = Vec::new();
    for i in 0..nt {
        for j in 0..nd {
            if let Some(v) = costs[i * nd + j] {
                c.push((v, i, j));
            }
        }
    }
    c.sort_by(|a, b| a.0.total_cmp(&b.0));
    let (mut tu, mut du) = (vec![false; nt], vec![false; nd]);
    let mut out = Vec::new();
    for (_, i, j) in c {
        if !tu[i] && !du[j] {
            tu[i] = true;
            du[j] = true;
            out.push((i, j));
        }
    }
    out
}

/// Minimum-cost assignment over gated pairs; pairs outside the gate get a prohibitive cost and are
/// dropped from the answer.
fn hungarian(costs: &[Option<f64>], nt: usize, nd: usize) -> Vec<(usize, usize)> {
    if nt == 0 || nd == 0 || costs.iter().all(|c| c.is_none()) {
        return vec![];
    }
    let big = costs
        .iter()
        .flatten()
        .fold(0.0f64, |a, &b| a.max(b))
        .mul_add(2.0, 1.0)
        * (nt.max(nd) as f64 + 1.0);
    let m: Vec<f64> = costs.iter().map(|c| c.unwrap_or(big)).collect();
    match lsap::solve(nt, nd, &m, false) {
        Ok((rows, cols)) => rows
            .into_iter()
            .zip(cols)
            .filter(|&(i, j)| costs[i * nd + j].is_some())
            .collect(),
        Err(_) => greedy(costs, nt, nd),
    }
}
