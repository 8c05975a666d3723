//! Multi-person tracker: a constant-velocity Kalman filter per person, nearest-neighbour data
//! association with a Mahalanobis gate (the paper's; global nearest neighbour as an option), n-of-m
//! initiation, and coasting through occlusions with the motion model for a configured time, as
//! the paper describes SPENCER's tracker (which counts frames; here every duration is in seconds).
//!
//! Tracks live in the odometry frame when odometry is given (so a turning robot does not smear
//! them) and are reported in the base frame.

mod association;
mod config;
mod kalman;
mod lifecycle;

pub use association::{
    AssociationConfig, AssociationMethod, EuclideanDistance, MahalanobisDistance, TrackDistance,
    TrackView,
};
pub use config::TrackerConfig;
pub use kalman::KalmanConfig;
pub use lifecycle::{LifecycleConfig, RENAMED_FIELDS, STATIONARY_MIN_SPAN_S};

use crate::depth::UpperBodyDetector;
use crate::forest::LegClassifier;
use crate::fusion::{fuse_detections, FusedDetection};
use crate::legs::{laser_to_base, pair_legs, LegDetector, LegScan, PairingConfig};
use crate::static_map::StaticMap;
use crate::visibility::ScanView;
use association::{associate, associate_weak, Measurement};
use idtrack_core::{
    CameraInfo, DepthImage, InputError, LaserScan, PersonDetection, Pose2D, SensorMount, Stamp,
    Track,
};
use kalman::Prediction;
use lifecycle::{starts_track, Clock, ScanPeriod, TrackState};
use nalgebra::{Matrix2, Point2, Vector2};
use serde::{Deserialize, Serialize};
use std::sync::Arc;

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
    /// Legs dropped for lying on static structure ([`crate::static_map`]).
    pub static_legs: u64,
    /// Track-scans not reported because the track coasted where the scan showed nobody
    /// ([`crate::visibility`]).
    pub withheld_unseen: u64,
}

/// Legs of the laser frame in the base frame.
fn legs_in_base(
    mount: &SensorMount,
    legs: &[idtrack_core::LegDetection],
) -> Vec<idtrack_core::LegDetection> {
    legs.iter()
        .map(|l| {
            let p = laser_to_base(mount, l.x, l.y);
            idtrack_core::LegDetection {
                x: p.x,
                y: p.y,
                confidence: l.confidence,
            }
        })
        .collect()
}

/// The laser's pose in the odometry frame, from the base's and the mount.
fn laser_pose(base: Pose2D, mount: &SensorMount) -> Pose2D {
    Pose2D::from_iso(&(base.iso() * Pose2D::new(mount.x, mount.y, mount.yaw).iso()))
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
    period: ScanPeriod,
    last_odom: Pose2D,
    /// Buffered depth detections, odometry frame.
    depth_buffer: Vec<PersonDetection>,
    output: Vec<Track>,
    /// The detections of the last update, base frame (diagnostics, as SPENCER publishes them).
    last_detections: Vec<FusedDetection>,
    static_map: StaticMap,
    /// Stamp of the last scan, for the static map's seconds of evidence.
    last_scan: Option<Stamp>,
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
            period: ScanPeriod::default(),
            last_odom: Pose2D::default(),
            depth_buffer: Vec::new(),
            output: Vec::new(),
            last_detections: Vec::new(),
            static_map: StaticMap::new(config.static_map),
            last_scan: None,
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
    /// The map of static structure, odometry frame.
    pub fn static_map(&self) -> &StaticMap {
        &self.static_map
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
        self.static_map.clear();
        self.last_scan = None;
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
        let mut ls = self.legs.detect(scan, "scan")?;
        let odom_now = odom.unwrap_or(self.last_odom);
        if self.static_map.config().enabled {
            self.apply_static_map(scan, &mut ls, laser_mount, odom_now);
        }
        self.stats.scans += 1;
        self.stats.dropped_beams += ls.dropped.total() as u64;
        self.stats.rejected_segments += ls.rejected_segments as u64;
        self.stats.legs += ls.legs.len() as u64;
        let legs_base = legs_in_base(laser_mount, &ls.legs);
        let people = pair_legs(&legs_base, &ls.widths, scan.stamp, &self.config.pairing);
        self.stats.laser_people += people.len() as u64;
        let weak = self.weak_people(&people, &legs_base, &ls, laser_mount, scan.stamp);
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
        let laser = laser_pose(odom_now, laser_mount);
        Ok(self.update(scan.stamp, &fused, &weak, odom, Some((scan, laser))))
    }

    /// Drops the legs (strong and weak) that lie on static structure, then adds this scan to the
    /// map, leaving out returns near confirmed tracks.
    fn apply_static_map(
        &mut self,
        scan: &LaserScan,
        ls: &mut LegScan,
        laser_mount: &SensorMount,
        odom: Pose2D,
    ) {
        let before = ls.legs.len() + ls.weak_legs.len();
        let (raw_legs, raw_widths) = (ls.legs.clone(), ls.widths.clone());
        let map = &self.static_map;
        let on_structure = |l: &idtrack_core::LegDetection| {
            map.is_static(odom.transform_point(laser_to_base(laser_mount, l.x, l.y)))
        };
        // Keeps the legs off structure (with their widths).
        let keep = |legs: &mut Vec<idtrack_core::LegDetection>, widths: &mut Vec<f64>| {
            let mut k = 0;
            for i in 0..legs.len() {
                if !on_structure(&legs[i]) {
                    legs.swap(k, i);
                    widths.swap(k, i);
                    k += 1;
                }
            }
            legs.truncate(k);
            widths.truncate(k);
        };
        keep(&mut ls.legs, &mut ls.widths);
        keep(&mut ls.weak_legs, &mut ls.weak_widths);

        self.stats.static_legs += (before - ls.legs.len() - ls.weak_legs.len()) as u64;
        let laser = laser_pose(odom, laser_mount);
        let dt = match self.last_scan {
            Some(l) => scan.stamp.secs_since(l),
            None if scan.scan_time > 0.0 => scan.scan_time as f64,
            None => 0.1,
        };
        self.last_scan = Some(scan.stamp);
        // People, not structure: confirmed tracks that have walked or that the upper-body
        // detector saw (a track that started on a wall before the wall was mapped has done
        // neither, so it cannot keep its wall out of the map), tracks that showed two legs, and
        // this scan's leg pairs (a person standing still shows two legs; a wall seldom does), so
        // a person who stands before the tracker has confirmed them is not mapped either.
        // With `pair_structure_clearance`, two legs beside mapped structure are not enough.
        let motion = self.config.lifecycle.motion_evidence;
        let clear = map.config().pair_structure_clearance;
        let free = |p: Point2<f64>| clear <= 0.0 || !map.touches_static(p, clear);
        let mut people: Vec<Point2<f64>> = self
            .tracks
            .iter()
            .filter(|t| {
                (t.confirmed && (t.max_travel >= motion || t.depth_hits > 0))
                    || (t.two_leg_hits > 0 && free(Point2::new(t.x[0], t.x[1])))
            })
            .map(|t| Point2::new(t.x[0], t.x[1]))
            .collect();
        let base = legs_in_base(laser_mount, &raw_legs);
        people.extend(
            pair_legs(&base, &raw_widths, scan.stamp, &self.config.pairing)
                .iter()
                .filter(|p| p.legs == 2)
                .map(|p| odom.transform_point(Point2::new(p.detection.x, p.detection.y))),
        );
        self.static_map.update(scan, laser, dt, &people);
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
        legs.extend(legs_in_base(laser_mount, &ls.weak_legs));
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
        self.update(stamp, detections, weak, odom, None)
    }

    /// The tracking step; `scan`, when the detections came from one, is the scan and the laser's
    /// pose in the odometry frame, to withhold coasting tracks it shows empty.
    fn update(
        &mut self,
        stamp: Stamp,
        detections: &[FusedDetection],
        weak: &[FusedDetection],
        odom: Option<Pose2D>,
        scan: Option<(&LaserScan, Pose2D)>,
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
        let clock = Clock {
            now: stamp,
            dt,
            period: self.period.push(dt),
        };

        // Detections into the odometry frame, with their measurement variance.
        let kc = self.config.kalman;
        let to_odom = |detections: &[FusedDetection]| -> Vec<Measurement> {
            detections
                .iter()
                .filter(|d| d.detection.x.is_finite() && d.detection.y.is_finite())
                .map(|d| {
                    let p = odom.transform_point(Point2::new(d.detection.x, d.detection.y));
                    Measurement {
                        det: PersonDetection {
                            x: p.x,
                            y: p.y,
                            ..d.detection
                        },
                        var: kc.measurement_var(d.legs),
                        legs: d.legs,
                    }
                })
                .collect()
        };
        let dets = to_odom(detections);
        let weak = to_odom(weak);

        let prediction = Prediction::new(dt, kc.accel_std);
        for t in self.tracks.iter_mut() {
            t.predicted(&prediction);
        }

        let views: Vec<TrackView> = self.tracks.iter().map(|t| t.view()).collect();
        let (assignment, det_used) = associate(
            &views,
            &dets,
            self.distance.as_ref(),
            self.config.association.method,
        );
        // Weak detections, for moving confirmed tracks still without one.
        let lc = self.config.lifecycle;
        let weak_assignment = if weak.is_empty() {
            vec![None; self.tracks.len()]
        } else {
            let candidates: Vec<usize> = (0..self.tracks.len())
                .filter(|&i| assignment[i].is_none() && self.tracks[i].wants_weak(&lc))
                .collect();
            associate_weak(
                &views,
                &candidates,
                &weak,
                self.distance.as_ref(),
                lc.weak_max_distance,
            )
        };

        for (k, (t, a)) in self.tracks.iter_mut().zip(&assignment).enumerate() {
            match (a, weak_assignment[k]) {
                (Some(j), _) => t.detected(&dets[*j], &lc, &clock),
                (None, Some(j)) => t.detected_weak(&weak[j], &lc, &clock),
                (None, None) => t.missed(),
            }
        }
        let mut newly_confirmed = 0;
        for t in self.tracks.iter_mut() {
            if t.try_confirm(&lc, &clock) {
                newly_confirmed += 1;
            }
        }
        self.stats.tracks_confirmed += newly_confirmed;
        self.tracks.retain(|t| t.keep(&lc, &clock));

        // Start tracks from unused detections.
        for (j, m) in dets.iter().enumerate() {
            if det_used[j] || !starts_track(m, &self.tracks, &lc) {
                continue;
            }
            self.tracks
                .push(TrackState::start(self.next_id, m, &kc, stamp));
            self.next_id += 1;
            self.stats.tracks_created += 1;
        }
        for t in self.tracks.iter_mut() {
            if t.try_confirm_at_birth(&lc) {
                self.stats.tracks_confirmed += 1;
            }
        }

        let view = scan
            .filter(|_| self.config.visibility.enabled)
            .map(|(scan, laser)| ScanView {
                scan,
                laser,
                map: &self.static_map,
                config: self.config.visibility,
            });
        let mut withheld = 0;
        self.output = self
            .tracks
            .iter()
            .filter(|t| t.confirmed && t.reportable(&lc, &clock))
            .filter(|t| {
                // A coasting track the scan shows empty: kept (a person may come back out of a
                // door), not reported.
                let unseen = t.misses > 0
                    && view
                        .as_ref()
                        .is_some_and(|v| v.config.withholds(v.at(Point2::new(t.x[0], t.x[1]))));
                withheld += unseen as u64;
                !unseen
            })
            .map(|t| self.to_base(t, stamp))
            .collect();
        self.stats.withheld_unseen += withheld;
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
