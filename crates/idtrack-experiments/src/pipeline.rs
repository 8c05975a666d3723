//! One method's perception: sensor messages (and recognised faces) in, identified people out.
//!
//! The three tracker-based methods run the same anonymous tracker ([`PersonTracker`], laser legs
//! plus depth upper bodies) and differ only in the fusion behind it; the face + depth baseline runs
//! no tracker. Faces are handed in by the caller ([`Pipeline::on_faces`]) because they come from a
//! face source (the real networks, or the statistical model) that is shared by all methods of a run.

use crate::Method;
use idtrack_core::{
    CameraInfo, DepthImage, FaceObservation, IdentifiedPerson, Pose2D, RgbImage, SensorMessage,
    SensorMount, Stamp,
};
use idtrack_fusion::{
    CameraGeometry, FaceDepth, FaceDepthConfig, FirstFrameConfig, FirstFrameIds, IdentityFusion,
    ImprovedConfig, ImprovedFusion, Perception, Snnts, SnntsConfig,
};
use idtrack_track::{AssociationMethod, PersonTracker, TrackerConfig};

enum Fusion {
    FaceDepth(FaceDepth),
    FirstFrame(FirstFrameIds),
    Snnts(Box<Snnts>),
    Improved(Box<ImprovedFusion>),
}

/// Counts of inputs a pipeline could not use (reported, never silently dropped).
#[derive(Debug, Clone, Default, PartialEq, Eq, serde::Serialize)]
pub struct PipelineErrors {
    pub bad_scans: u64,
    pub bad_depth: u64,
    pub faces_before_camera_info: u64,
    /// Colour or depth images the appearance cue dropped because the other image of their stamp
    /// never came (improved fusion with `appearance` only).
    pub unpaired_images: u64,
    pub last_error: Option<String>,
}

/// The anonymous tracker every tracker-based method runs (the same for all, so the comparison
/// stays fair): the tracker's defaults with global-nearest-neighbour (Hungarian) association, as
/// SPENCER's tracker (the paper's) associates globally. Measured against greedy (fusion2, 11:55
/// UTC, measured face model): Exp 1-4 seed 1 identical; Exp 5 seeds 1-3 identical except seed 3
/// SNNTS target-correct 55 -> 70 %, MOTA 81 -> 90, and seed 1 improved MOTA 89.3 -> 90.4.
pub fn tracker_config() -> TrackerConfig {
    let mut cfg = TrackerConfig::new();
    cfg.association.method = AssociationMethod::Hungarian;
    cfg
}

/// A method's perception pipeline.
pub struct Pipeline {
    pub method: Method,
    tracker: Option<PersonTracker>,
    fusion: Fusion,
    laser_mount: SensorMount,
    camera_mount: SensorMount,
    camera: Option<CameraGeometry>,
    odom: Option<Pose2D>,
    last_depth: Option<DepthImage>,
    /// Faces waiting for the depth image of their stamp (face + depth baseline).
    pending_faces: Option<(Stamp, Vec<FaceObservation>)>,
    /// The improved fusion's appearance cue: the colour or depth image that came first, waiting
    /// for the other one of its stamp.
    pending_rgb: Option<RgbImage>,
    pending_depth: Option<DepthImage>,
    pub errors: PipelineErrors,
}

impl Pipeline {
    pub fn new(
        method: Method,
        laser_mount: SensorMount,
        camera_mount: SensorMount,
    ) -> anyhow::Result<Self> {
        let fusion = match method {
            Method::FaceDepth => Fusion::FaceDepth(FaceDepth::new(FaceDepthConfig::default())?),
            Method::FirstFrameIds => {
                Fusion::FirstFrame(FirstFrameIds::new(FirstFrameConfig::default())?)
            }
            Method::Snnts => Fusion::Snnts(Box::new(Snnts::new(SnntsConfig::default())?)),
            Method::Improved => {
                Fusion::Improved(Box::new(ImprovedFusion::new(ImprovedConfig::default())?))
            }
        };
        let tracker = match method {
            Method::FaceDepth => None,
            _ => Some(PersonTracker::new(tracker_config())?),
        };
        Ok(Pipeline {
            method,
            tracker,
            fusion,
            laser_mount,
            camera_mount,
            camera: None,
            odom: None,
            last_depth: None,
            pending_faces: None,
            pending_rgb: None,
            pending_depth: None,
            errors: PipelineErrors::default(),
        })
    }

    /// The improved fusion with a given configuration (ablations: `examples/ablation.rs`).
    pub fn improved_with(
        cfg: ImprovedConfig,
        laser_mount: SensorMount,
        camera_mount: SensorMount,
    ) -> anyhow::Result<Self> {
        let mut p = Pipeline::new(Method::Improved, laser_mount, camera_mount)?;
        p.fusion = Fusion::Improved(Box::new(ImprovedFusion::new(cfg)?));
        Ok(p)
    }

    pub fn camera(&self) -> Option<&CameraGeometry> {
        self.camera.as_ref()
    }

    pub fn set_camera_info(&mut self, info: CameraInfo) {
        self.camera = Some(CameraGeometry::new(info, self.camera_mount));
    }

    /// The hand labelling of the first-frame baseline: `Some` while it waits for it.
    pub fn first_frame_ids(&mut self) -> Option<&mut FirstFrameIds> {
        match &mut self.fusion {
            Fusion::FirstFrame(f) => Some(f),
            _ => None,
        }
    }

    /// The anonymous tracker (`None` for the face + depth baseline), for diagnostics.
    pub fn tracker(&self) -> Option<&PersonTracker> {
        self.tracker.as_ref()
    }

    /// Diagnostics of the improved fusion.
    pub fn improved(&self) -> Option<&ImprovedFusion> {
        match &self.fusion {
            Fusion::Improved(f) => Some(f),
            _ => None,
        }
    }

    /// Counters of the fusion stage (what each method did with its input), for the report.
    pub fn diagnostics(&self) -> std::collections::BTreeMap<String, f64> {
        let v = match &self.fusion {
            Fusion::FaceDepth(f) => serde_json::to_value(f.stats),
            Fusion::FirstFrame(_) => Ok(serde_json::json!({})),
            Fusion::Snnts(f) => serde_json::to_value(f.stats),
            Fusion::Improved(f) => serde_json::to_value(f.stats),
        }
        .unwrap_or_default();
        let mut out = std::collections::BTreeMap::new();
        if let serde_json::Value::Object(m) = v {
            for (k, v) in m {
                if let Some(x) = v.as_f64() {
                    out.insert(k, x);
                }
            }
        }
        out.insert("bad_scans".into(), self.errors.bad_scans as f64);
        out.insert("bad_depth".into(), self.errors.bad_depth as f64);
        if self.wants_images() {
            out.insert("unpaired_images".into(), self.errors.unpaired_images as f64);
        }
        out
    }

    /// Recognised faces of the image taken at `stamp`.
    pub fn on_faces(&mut self, stamp: Stamp, faces: &[FaceObservation]) {
        let Some(camera) = self.camera else {
            self.errors.faces_before_camera_info += 1;
            return;
        };
        match &mut self.fusion {
            Fusion::FaceDepth(fd) => {
                let near = self
                    .last_depth
                    .as_ref()
                    .filter(|d| d.stamp.secs_since(stamp).abs() < 1e-6);
                if let Some(d) = near {
                    fd.on_frame(stamp, faces, Some(d), &camera);
                } else {
                    // The depth image of this stamp usually comes right after the colour image.
                    self.pending_faces = Some((stamp, faces.to_vec()));
                }
            }
            Fusion::FirstFrame(f) => f.on_faces(stamp, faces, &camera),
            Fusion::Snnts(f) => f.on_faces(stamp, faces, &camera),
            Fusion::Improved(f) => f.on_faces(stamp, faces, &camera),
        }
    }

    /// Whether this pipeline's fusion uses the colour images (the improved fusion's appearance
    /// cue); the other methods never look at them.
    fn wants_images(&self) -> bool {
        matches!(&self.fusion, Fusion::Improved(f) if f.config().appearance)
    }

    /// A colour or depth image for the appearance cue: paired with the other image of its stamp
    /// (whichever came first waits; a newer stamp replaces it) and handed to the improved fusion.
    /// Pairs the fusion cannot use are counted by it (`appearance_bad_images`).
    fn appearance_image(&mut self, rgb: Option<&RgbImage>, depth: Option<&DepthImage>) {
        let (Some(camera), Fusion::Improved(f)) = (self.camera, &mut self.fusion) else {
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
            if let Err(e) = f.on_images(&c, &d, &camera) {
                self.errors.last_error = Some(e.to_string());
            }
        }
    }

    fn flush_pending(&mut self, force: bool) {
        let Some(camera) = self.camera else { return };
        if let Fusion::FaceDepth(fd) = &mut self.fusion {
            if let Some((stamp, faces)) = self.pending_faces.take() {
                let depth = self.last_depth.as_ref();
                let fresh = depth.is_some_and(|d| d.stamp >= stamp);
                if fresh || force {
                    fd.on_frame(stamp, &faces, depth, &camera);
                } else {
                    self.pending_faces = Some((stamp, faces));
                }
            }
        }
    }
}

impl Perception for Pipeline {
    fn on_message(&mut self, msg: &SensorMessage) {
        match msg {
            SensorMessage::CameraInfo { info, .. } => self.set_camera_info(*info),
            SensorMessage::Robot(r) => {
                self.odom = Some(r.odom);
                if let Fusion::Improved(f) = &mut self.fusion {
                    f.set_odometry(r.odom);
                }
            }
            SensorMessage::Scan(scan) => {
                // A scan with faces still pending means their depth image never came.
                self.flush_pending(true);
                let Some(tracker) = self.tracker.as_mut() else {
                    return;
                };
                match tracker.process_scan(scan, &self.laser_mount, self.odom) {
                    Ok(tracks) => match &mut self.fusion {
                        Fusion::FirstFrame(f) => f.on_tracks(scan.stamp, &tracks),
                        Fusion::Snnts(f) => f.on_tracks(scan.stamp, &tracks),
                        Fusion::Improved(f) => f.on_tracks(scan.stamp, &tracks),
                        Fusion::FaceDepth(_) => {}
                    },
                    Err(e) => {
                        self.errors.bad_scans += 1;
                        self.errors.last_error = Some(e.to_string());
                    }
                }
            }
            SensorMessage::Depth(d) => {
                if let (Some(tracker), Some(cam)) = (self.tracker.as_mut(), self.camera) {
                    if let Err(e) = tracker.add_depth(d, &cam.info, &self.camera_mount, self.odom) {
                        self.errors.bad_depth += 1;
                        self.errors.last_error = Some(e.to_string());
                    }
                }
                if matches!(self.fusion, Fusion::FaceDepth(_)) {
                    self.last_depth = Some(d.clone());
                    self.flush_pending(false);
                }
                if self.wants_images() {
                    self.appearance_image(None, Some(d));
                }
            }
            SensorMessage::Rgb(img) => {
                if self.wants_images() {
                    self.appearance_image(Some(img), None);
                }
            }
            SensorMessage::GroundTruth(_) | SensorMessage::Command { .. } => {}
        }
    }

    fn people(&self, now: Stamp) -> Vec<IdentifiedPerson> {
        match &self.fusion {
            Fusion::FaceDepth(f) => f.people(now),
            Fusion::FirstFrame(f) => f.people(),
            Fusion::Snnts(f) => f.people(),
            Fusion::Improved(f) => f.people(),
        }
    }
}
