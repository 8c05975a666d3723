//! The pipeline: sensor messages in stamp order in; named people and follow commands out.

use crate::config::{ConfigError, FusionMethod, PipelineConfig};
use crate::face_search::TrackHint;
use crate::faces::{recognise, FaceSchedule, FaceSource, FaceStats};
use crate::follower::Follower;
use crate::frames::Frames;
use idtrack_core::{
    CameraInfo, DepthImage, FaceObservation, FollowCommand, IdentifiedPerson, Pose2D, RgbImage,
    SensorMessage, SensorMount, Stamp, Track,
};
use idtrack_fusion::{
    CameraGeometry, FaceDepthFusion, FirstFrameIds, FollowConfig, FollowController, FollowMode,
    IdentityFusion, ImprovedFusion, Snnts,
};
use idtrack_track::PersonTracker;
use std::collections::BTreeMap;

/// Counts of inputs the pipeline could not use (reported, never silently dropped).
#[derive(Debug, Clone, Default, PartialEq, Eq, serde::Serialize)]
pub struct PipelineErrors {
    pub bad_scans: u64,
    pub bad_depth: u64,
    /// Odometry messages with a non-finite pose or twist (skipped).
    pub bad_odometry: u64,
    pub faces_before_camera_info: u64,
    /// Colour or depth images the fusion's image cue dropped because the other image of their
    /// stamp never came (only for fusions that want images).
    pub unpaired_images: u64,
    pub last_error: Option<String>,
}

/// The pipeline's answer to one laser scan.
#[derive(Debug, Clone, PartialEq)]
pub struct ScanOutput {
    pub stamp: Stamp,
    /// Who is where, base frame, as of the scan's stamp once every message of that stamp is in.
    pub people: Vec<IdentifiedPerson>,
    /// The follower's command at the scan (`None` when following is off).
    pub command: Option<FollowCommand>,
}

/// One configured pipeline: tracker, face source, identity fusion, follower.
///
/// Messages must come in stamp order (messages of one stamp in any order, camera info before
/// the images it describes). [`Pipeline::on_message`] is the step; [`Pipeline::push`] adds the
/// per-scan output for stream consumers.
pub struct Pipeline {
    method: FusionMethod,
    tracker: Option<PersonTracker>,
    /// The tracker's output of the last scan (what the face search is told).
    last_tracks: Vec<Track>,
    /// Below this name confidence a track's name is in doubt (the follower's threshold).
    doubt_below: f64,
    fusion: Box<dyn IdentityFusion>,
    follower: Option<Follower>,
    faces: Option<Box<dyn FaceSource>>,
    schedule: FaceSchedule,
    laser_mount: SensorMount,
    camera_mount: SensorMount,
    camera: Option<CameraGeometry>,
    odom: Option<Pose2D>,
    laser_from_tf: bool,
    frames: Frames,
    /// Stamp of the last scan, and how old it may get before the follower stops.
    last_scan: Option<Stamp>,
    max_scan_age_s: f64,
    /// The fusion's image cue: the colour or depth image that came first, waiting for the other
    /// one of its stamp.
    pending_rgb: Option<RgbImage>,
    pending_depth: Option<DepthImage>,
    /// The last scan whose output [`Pipeline::push`] has not given yet, with its command.
    pending_scan: Option<(Stamp, Option<FollowCommand>)>,
    pub errors: PipelineErrors,
    pub face_stats: FaceStats,
}

/// The fusion the config asks for.
fn build_fusion(cfg: &PipelineConfig) -> Result<Box<dyn IdentityFusion>, idtrack_core::InputError> {
    let f = &cfg.fusion;
    Ok(match f.method {
        FusionMethod::FaceDepth => Box::new(FaceDepthFusion::new(f.face_depth.clone())?),
        FusionMethod::FirstFrameIds => Box::new(FirstFrameIds::new(f.first_frame.clone())?),
        FusionMethod::Snnts => Box::new(Snnts::new(f.snnts.clone())?),
        FusionMethod::Improved => Box::new(ImprovedFusion::new(f.improved.clone())?),
    })
}

impl Pipeline {
    /// A pipeline without a face source (faces then come through [`Pipeline::on_faces`]).
    pub fn new(cfg: &PipelineConfig) -> Result<Self, ConfigError> {
        cfg.validate()?;
        let invalid = |section: &'static str| {
            move |error| ConfigError::Invalid {
                file: "built-in config".into(),
                section,
                error,
            }
        };
        let fusion = build_fusion(cfg).map_err(invalid("fusion"))?;
        let tracker = if fusion.uses_tracker() {
            Some(PersonTracker::new(cfg.tracker).map_err(invalid("tracker"))?)
        } else {
            None
        };
        let follower = match cfg.follow.follow_mode().map_err(invalid("follow"))? {
            None => None,
            Some(mode) => {
                let c = FollowController::new(FollowConfig {
                    mode,
                    ..cfg.follow.controller.clone()
                })
                .map_err(invalid("follow.controller"))?;
                Some(Follower::new(c, cfg.mounts.laser))
            }
        };
        Ok(Pipeline {
            method: cfg.fusion.method,
            tracker,
            last_tracks: Vec::new(),
            doubt_below: cfg.follow.controller.min_name_confidence,
            fusion,
            follower,
            faces: None,
            schedule: FaceSchedule::new(&cfg.faces),
            laser_mount: cfg.mounts.laser,
            camera_mount: cfg.mounts.camera,
            camera: None,
            odom: None,
            laser_from_tf: cfg.mounts.laser_from_tf,
            frames: Frames::new(cfg.frames.clone()),
            last_scan: None,
            max_scan_age_s: cfg.follow.max_scan_age_s,
            pending_rgb: None,
            pending_depth: None,
            pending_scan: None,
            errors: PipelineErrors::default(),
            face_stats: FaceStats::default(),
        })
    }

    /// The pipeline recognises faces itself: every due colour image goes through `source`.
    pub fn with_faces(mut self, source: Box<dyn FaceSource>) -> Self {
        self.faces = Some(source);
        self
    }

    /// The anonymous tracker with another one (a leg model from a file, say).
    pub fn with_tracker(mut self, tracker: PersonTracker) -> Self {
        if self.tracker.is_some() {
            self.tracker = Some(tracker);
        }
        self
    }

    pub fn method(&self) -> FusionMethod {
        self.method
    }

    pub fn camera(&self) -> Option<&CameraGeometry> {
        self.camera.as_ref()
    }

    pub fn set_camera_info(&mut self, info: CameraInfo) {
        self.camera = Some(CameraGeometry::new(info, self.camera_mount));
    }

    /// The camera's mount (a live robot's `/tf_static` one over the config's), for the camera
    /// info in hand and the ones to come.
    pub fn set_camera_mount(&mut self, m: SensorMount) {
        self.camera_mount = m;
        if let Some(c) = &mut self.camera {
            c.mount = m;
        }
    }

    /// The camera mount in use.
    pub fn camera_mount(&self) -> SensorMount {
        self.camera_mount
    }

    /// The anonymous tracker (`None` for the face + depth baseline), for diagnostics.
    pub fn tracker(&self) -> Option<&PersonTracker> {
        self.tracker.as_ref()
    }

    /// The fusion, for diagnostics.
    pub fn fusion(&self) -> &dyn IdentityFusion {
        self.fusion.as_ref()
    }

    /// The improved fusion's internals, for diagnostics (`None` for the other methods).
    pub fn improved(&self) -> Option<&ImprovedFusion> {
        self.fusion.as_any()?.downcast_ref()
    }

    /// The fusion, for an operator's labels ([`IdentityFusion::wants_labels`]).
    pub fn fusion_mut(&mut self) -> &mut dyn IdentityFusion {
        self.fusion.as_mut()
    }

    /// The follower (`None` when following is off).
    pub fn follower(&self) -> Option<&Follower> {
        self.follower.as_ref()
    }

    /// Counters of the fusion stage (what the method did with its input), for reports.
    pub fn diagnostics(&self) -> BTreeMap<String, f64> {
        let mut out = self.fusion.stats();
        out.insert("bad_scans".into(), self.errors.bad_scans as f64);
        out.insert("bad_depth".into(), self.errors.bad_depth as f64);
        if self.fusion.wants_images() {
            out.insert("unpaired_images".into(), self.errors.unpaired_images as f64);
        }
        out
    }

    /// Entries held in the pipeline's collections (the fusion's, the tracker's tracks and static
    /// map), by name: what must stay bounded over hours.
    pub fn held(&self) -> BTreeMap<String, usize> {
        let mut out: BTreeMap<String, usize> = self
            .fusion
            .held()
            .into_iter()
            .map(|(k, v)| (format!("fusion.{k}"), v))
            .collect();
        if let Some(t) = &self.tracker {
            out.insert("tracker.tracks".into(), t.all_tracks().len());
            out.insert("tracker.static_map_cells".into(), t.static_map().len());
        }
        out
    }

    /// The tracker's confirmed tracks of the last scan with what the fusion says of each (named,
    /// in doubt): what a face source searches by. Empty without a tracker.
    pub fn track_hints(&self) -> Vec<TrackHint> {
        if self.tracker.is_none() {
            return Vec::new();
        }
        let people = self.fusion.people();
        self.last_tracks
            .iter()
            .filter(|t| t.confirmed)
            .map(|t| {
                let conf = people
                    .iter()
                    .find(|p| p.track_id == Some(t.id) && p.name.is_some())
                    .map(|p| p.name_confidence);
                TrackHint::new(t, conf, self.doubt_below)
            })
            .collect()
    }

    /// The identified people as of `now` (base frame).
    pub fn people(&self, now: Stamp) -> Vec<IdentifiedPerson> {
        self.fusion.people_at(now)
    }

    /// Recognised faces of the image taken at `stamp` (from a face source outside the pipeline).
    pub fn on_faces(&mut self, stamp: Stamp, faces: &[FaceObservation]) {
        let Some(camera) = self.camera else {
            self.errors.faces_before_camera_info += 1;
            return;
        };
        self.fusion.on_faces(stamp, faces, &camera);
    }

    fn set_odom(&mut self, p: Pose2D) {
        self.odom = Some(p);
        self.fusion.on_odometry(p);
        if let Some(f) = &mut self.follower {
            f.on_odometry(p);
        }
    }

    fn set_laser_mount(&mut self, m: SensorMount) {
        self.laser_mount = m;
        if let Some(f) = &mut self.follower {
            f.set_laser_mount(m);
        }
    }

    /// What the frames did (odometry gaps and jumps, failed lookups).
    pub fn frames(&self) -> &Frames {
        &self.frames
    }

    /// The base pose in the fixed (odometry) frame as of the latest message (`None` before any
    /// odometry or fixed-frame pose). Right after a scan it is the pose the scan was tracked
    /// with, so it maps that scan's base-frame people into the fixed frame exactly.
    pub fn base_pose(&self) -> Option<Pose2D> {
        self.odom
    }

    /// Follows in another mode from now on (`None`: stops following; the next commands are
    /// none). The controller starts afresh (no search memory) with `controller`'s gains, the
    /// mode replaced by `mode`; the follower's counts carry over.
    pub fn set_follow_mode(
        &mut self,
        mode: Option<FollowMode>,
        controller: &FollowConfig,
    ) -> Result<(), idtrack_core::InputError> {
        let Some(mode) = mode else {
            self.follower = None;
            return Ok(());
        };
        let mut c = FollowController::new(FollowConfig {
            mode,
            ..controller.clone()
        })?;
        if let Some(p) = self.odom {
            c.set_odometry(p);
        }
        let stats = self.follower.as_ref().map(|f| f.stats).unwrap_or_default();
        let mut f = Follower::new(c, self.laser_mount);
        f.stats = stats;
        self.follower = Some(f);
        Ok(())
    }

    /// The laser mount in use: the configured one, or the transform tree's once found
    /// (`mounts.laser_from_tf`).
    pub fn laser_mount(&self) -> SensorMount {
        self.laser_mount
    }

    /// One message. On a laser scan with following on, the command; on any other message, a
    /// stop when the last scan is older than `follow.max_scan_age_s` (a laser that stopped, a
    /// driver that died), so the base never drives on a command made from an old view.
    pub fn on_message(&mut self, msg: &SensorMessage) -> Option<FollowCommand> {
        if !matches!(msg, SensorMessage::Scan(_)) {
            if let (Some(f), Some(last)) = (self.follower.as_mut(), self.last_scan) {
                let stamp = msg.stamp();
                if stamp.secs_since(last) > self.max_scan_age_s {
                    let stop = f.stale(stamp);
                    self.on_message_inner(msg);
                    return Some(stop);
                }
            }
        }
        self.on_message_inner(msg)
    }

    fn on_message_inner(&mut self, msg: &SensorMessage) -> Option<FollowCommand> {
        match msg {
            SensorMessage::CameraInfo { info, .. } => self.set_camera_info(*info),
            SensorMessage::Transforms { is_static, .. } => {
                self.frames.on_message(msg);
                // Static transforms are mounts, stamped 0 or whenever: no base pose from them.
                if !is_static && !self.frames.config().fixed_frame.is_empty() {
                    if let Some(p) = self.frames.base_pose(msg.stamp()) {
                        self.set_odom(p);
                    }
                }
            }
            SensorMessage::Odometry(_) if !self.frames.config().fixed_frame.is_empty() => {
                // With a fixed frame the tree says where the base is; odometry is counted only.
                self.frames.on_message(msg);
            }
            SensorMessage::Odometry(r) => {
                if !r.values().iter().all(|v| v.is_finite()) {
                    self.errors.bad_odometry += 1;
                    return None;
                }
                self.frames.on_message(msg);
                // Jumps (a driver restart) taken out; bit for bit `r.odom` until one comes.
                let pose = self.frames.latest_odometry().unwrap_or(r.odom);
                self.set_odom(pose);
            }
            SensorMessage::Scan(scan) => {
                self.last_scan = Some(scan.stamp);
                if self.laser_from_tf {
                    if let Some(m) = self.frames.laser_mount(scan) {
                        self.set_laser_mount(m);
                    }
                }
                self.fusion.on_scan(scan.stamp);
                if let Some(tracker) = self.tracker.as_mut() {
                    match tracker.process_scan(scan, &self.laser_mount, self.odom) {
                        Ok(tracks) => {
                            self.fusion.on_tracks(scan.stamp, &tracks);
                            self.last_tracks = tracks;
                        }
                        Err(e) => {
                            self.errors.bad_scans += 1;
                            self.errors.last_error = Some(e.to_string());
                        }
                    }
                }
                if let Some(f) = &mut self.follower {
                    let people = self.fusion.people_at(scan.stamp);
                    return Some(f.on_scan(scan, &people));
                }
            }
            SensorMessage::Depth(d) => {
                if let (Some(tracker), Some(cam)) = (self.tracker.as_mut(), self.camera) {
                    if let Err(e) = tracker.add_depth(d, &cam.info, &self.camera_mount, self.odom) {
                        self.errors.bad_depth += 1;
                        self.errors.last_error = Some(e.to_string());
                    }
                }
                self.fusion.on_depth(d);
                if self.fusion.wants_images() {
                    self.image_pair(None, Some(d));
                }
            }
            SensorMessage::Rgb(img) => {
                if self.fusion.wants_images() {
                    self.image_pair(Some(img), None);
                }
                self.face_stats.images += 1;
                let hints =
                    (self.faces.is_some() && self.tracker.is_some()).then(|| self.track_hints());
                if let (Some(source), Some(cam)) = (self.faces.as_mut(), self.camera) {
                    if self.schedule.due(img.stamp) {
                        let found = recognise(
                            source.as_mut(),
                            img,
                            &cam,
                            hints.as_deref(),
                            &mut self.face_stats,
                        );
                        if let Some(faces) = found {
                            self.on_faces(img.stamp, &faces);
                        }
                    }
                }
            }
        }
        None
    }

    /// One message of a stream; gives the output of the last scan once a message of a later
    /// stamp shows that every message of the scan's stamp is in.
    pub fn push(&mut self, msg: &SensorMessage) -> Option<ScanOutput> {
        let out = self.flush_before(msg.stamp());
        let cmd = self.on_message(msg);
        if let SensorMessage::Scan(s) = msg {
            self.pending_scan = Some((s.stamp, cmd));
        }
        out
    }

    /// The stamp of the scan whose output [`Pipeline::push`] still holds.
    pub fn pending_scan(&self) -> Option<Stamp> {
        self.pending_scan.map(|p| p.0)
    }

    /// The held scan's output if `stamp` is later than it.
    pub fn flush_before(&mut self, stamp: Stamp) -> Option<ScanOutput> {
        match self.pending_scan {
            Some((s, _)) if stamp > s => self.flush(),
            _ => None,
        }
    }

    /// The held scan's output now (at the end of a stream, or when the caller knows its stamp is
    /// complete).
    pub fn flush(&mut self) -> Option<ScanOutput> {
        let (stamp, command) = self.pending_scan.take()?;
        Some(ScanOutput {
            stamp,
            people: self.people(stamp),
            command,
        })
    }

    /// A colour or depth image for the fusion's image cue: paired with the other image of its
    /// stamp (whichever came first waits; a newer stamp replaces it) and handed to the fusion.
    fn image_pair(&mut self, rgb: Option<&RgbImage>, depth: Option<&DepthImage>) {
        let Some(camera) = self.camera else {
            return;
        };
        let pair = match (rgb, depth) {
            (Some(c), None) => match self.pending_depth.take() {
                Some(d) if d.stamp == c.stamp => Some((c.clone(), d)),
                other => {
                    self.errors.unpaired_images += other.is_some() as u64;
                    self.pending_rgb = Some(c.clone());
                    None
                }
            },
            (None, Some(d)) => match self.pending_rgb.take() {
                Some(c) if c.stamp == d.stamp => Some((c, d.clone())),
                other => {
                    self.errors.unpaired_images += other.is_some() as u64;
                    self.pending_depth = Some(d.clone());
                    None
                }
            },
            _ => None,
        };
        if let Some((c, d)) = pair {
            if let Err(e) = self.fusion.on_images(&c, &d, &camera) {
                self.errors.last_error = Some(e.to_string());
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{FollowKind, FusionMethod};
    use idtrack_core::{Frame, LaserScan, Odometry};

    /// A scan of 360 beams all at `range` metres (a round room, nobody in it).
    fn scan(t: f64, range: f32) -> SensorMessage {
        SensorMessage::Scan(LaserScan {
            stamp: Stamp::from_secs_f64(t),
            frame: Frame::Laser,
            frame_id: String::new(),
            angle_min: -std::f32::consts::PI,
            angle_increment: std::f32::consts::TAU / 360.0,
            time_increment: 0.0,
            scan_time: 0.1,
            range_min: 0.05,
            range_max: 20.0,
            ranges: vec![range; 360],
            intensities: vec![],
        })
    }

    fn rgb(t: f64) -> SensorMessage {
        SensorMessage::Rgb(RgbImage {
            stamp: Stamp::from_secs_f64(t),
            width: 4,
            height: 2,
            data: vec![0; 24],
        })
    }

    fn info() -> SensorMessage {
        SensorMessage::CameraInfo {
            stamp: Stamp::ZERO,
            info: CameraInfo {
                width: 4,
                height: 2,
                fx: 2.0,
                fy: 2.0,
                cx: 2.0,
                cy: 1.0,
            },
        }
    }

    /// Counts the images it is given; finds nobody; fails on every third.
    struct Counting(u64);
    impl FaceSource for Counting {
        fn faces(
            &mut self,
            _: &RgbImage,
            _: &CameraGeometry,
        ) -> anyhow::Result<Vec<FaceObservation>> {
            self.0 += 1;
            if self.0.is_multiple_of(3) {
                anyhow::bail!("network failed");
            }
            Ok(vec![])
        }
    }

    #[test]
    fn a_follower_answers_every_scan_and_the_stream_gives_one_output_per_scan() {
        let mut cfg = PipelineConfig::with_fusion(FusionMethod::Snnts);
        cfg.follow.mode = FollowKind::Target;
        cfg.follow.target = Some("alice".into());
        let mut p = Pipeline::new(&cfg).unwrap();
        let mut outputs = Vec::new();
        for k in 0..10 {
            let t = k as f64 * 0.1;
            let odom = SensorMessage::Odometry(Odometry {
                stamp: Stamp::from_secs_f64(t),
                ..Default::default()
            });
            for m in [odom, scan(t, 3.0 + k as f32)] {
                outputs.extend(p.push(&m));
            }
        }
        outputs.extend(p.flush());
        assert_eq!(outputs.len(), 10);
        for (k, o) in outputs.iter().enumerate() {
            assert_eq!(o.stamp, Stamp::from_secs_f64(k as f64 * 0.1));
            assert!(o.people.is_empty());
            // Nobody named alice: the robot does not drive towards anyone.
            let c = o.command.expect("a command per scan");
            assert!(c.twist.linear <= 0.0, "{c:?}");
        }
        let f = p.follower().unwrap().stats;
        assert_eq!(f.commands, 10);
        // The laser sits 0.12 m ahead of the base: the closest return is the first (3 m)
        // scan's beam straight behind, 2.88 m from the base origin.
        assert!((f.closest_return_seen_m - 2.88).abs() < 1e-3, "{f:?}");
    }

    #[test]
    fn following_off_gives_no_command_and_bad_odometry_is_counted() {
        let mut p = Pipeline::new(&PipelineConfig::default()).unwrap();
        assert!(p.follower().is_none());
        let bad = SensorMessage::Odometry(Odometry {
            stamp: Stamp::ZERO,
            odom: idtrack_core::Pose2D::new(f64::NAN, 0.0, 0.0),
            ..Default::default()
        });
        assert_eq!(p.on_message(&bad), None);
        assert_eq!(p.on_message(&scan(0.0, 4.0)), None);
        assert_eq!(p.errors.bad_odometry, 1);
    }

    #[test]
    fn the_follow_mode_changes_at_run_time_and_off_gives_no_command() {
        let mut p = Pipeline::new(&PipelineConfig::default()).unwrap();
        let ctl = FollowConfig::default();
        p.set_follow_mode(Some(FollowMode::FollowTarget("alice".into())), &ctl)
            .unwrap();
        let c = p
            .on_message(&scan(0.0, 4.0))
            .expect("a command once following");
        assert_eq!(c.stop, Some(idtrack_core::StopReason::TargetLost));
        assert_eq!(p.follower().unwrap().stats.commands, 1);
        // Another mode keeps the counts.
        p.set_follow_mode(Some(FollowMode::FollowClosest), &ctl)
            .unwrap();
        p.on_message(&scan(0.1, 4.0)).unwrap();
        assert_eq!(p.follower().unwrap().stats.commands, 2);
        p.set_follow_mode(None, &ctl).unwrap();
        assert!(p.follower().is_none());
        assert_eq!(p.on_message(&scan(0.2, 4.0)), None);
    }

    #[test]
    fn faces_run_at_the_configured_rate_and_failures_are_counted() {
        let mut cfg = PipelineConfig::default();
        cfg.faces.rate_hz = Some(10.0);
        let mut p = Pipeline::new(&cfg)
            .unwrap()
            .with_faces(Box::new(Counting(0)));
        // An image before any camera info cannot be placed: not recognised.
        p.on_message(&rgb(0.0));
        p.on_message(&info());
        // 30 Hz for one second: 10 due.
        for k in 1..=30 {
            p.on_message(&rgb(k as f64 / 30.0));
        }
        let s = &p.face_stats;
        assert_eq!(s.images, 31);
        assert_eq!(s.images_recognised + s.recognition_failures, 10, "{s:?}");
        assert_eq!(s.recognition_failures, 3);
        assert!(s
            .first_failure
            .as_ref()
            .unwrap()
            .1
            .contains("network failed"));
        // Faces handed in from outside before camera info are counted, not used.
        let mut q = Pipeline::new(&PipelineConfig::default()).unwrap();
        q.on_faces(Stamp::ZERO, &[]);
        assert_eq!(q.errors.faces_before_camera_info, 1);
    }
}
