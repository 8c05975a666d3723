//! The paper's two comparison methods (Sec. V).
//!
//! * [`FaceDepth`] ("FaceNet" in the paper's tables): each recognised face is placed in the world
//!   from the depth pixels of its box; no tracker, no memory beyond the last image.
//! * [`FirstFrameIds`] ("SPENCER"): the anonymous tracker, with identities given by hand at the
//!   first frame and never corrected.

use crate::geometry::CameraGeometry;
use crate::snnts::{non_negative, positive};
use crate::IdentityFusion;
use idtrack_core::{DepthImage, FaceObservation, IdentifiedPerson, InputError, Stamp, Track};
use nalgebra::Point3;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;

/// Parameters of [`FaceDepth`]. The paper clusters the point cloud in the face region and takes
/// the centroid (Sec. V); it notes that edge pixels mix in the background. We take the nearest
/// depth mode (people are in front of what is behind them) and its median, which is what one
/// would build; every value is ours. Deserialises from a partial table (missing fields take their
/// defaults); an unknown field is an error.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FaceDepthConfig {
    /// Histogram bin for finding depth modes, metres. Default 0.1: ours.
    pub bin_m: f64,
    /// A mode needs at least this share of the box's valid pixels, in 0..=1. Default 0.15: ours.
    pub min_mode_fraction: f64,
    /// Pixels within this distance of the mode are the cluster, metres. Default 0.15: ours.
    pub cluster_half_width_m: f64,
    /// Share of the box (centred) whose pixels are used, in (0, 1]; the edges are mostly
    /// background. Default 0.7: ours.
    pub box_core: f64,
    /// The face surface is this far in front of the head centre, metres. Default 0.09: about a
    /// head's half depth.
    pub head_radius_m: f64,
    /// Nearest depth used, metres. Default 0.2: ours.
    pub min_depth_m: f64,
    /// Farthest depth used, metres (> `min_depth_m`). Default 8: ours, beyond the room.
    pub max_depth_m: f64,
    /// Least valid pixels in the box. Default 4: ours.
    pub min_pixels: usize,
    /// Largest time between the face's image and the depth image, seconds. Default 0.1: ours,
    /// three frames at 30 Hz.
    pub max_depth_offset_s: f64,
    /// How long an image's result is reported, seconds. Default 0.25: ours, about one camera
    /// period.
    pub hold_s: f64,
}

impl Default for FaceDepthConfig {
    fn default() -> Self {
        FaceDepthConfig {
            bin_m: 0.1,
            min_mode_fraction: 0.15,
            cluster_half_width_m: 0.15,
            box_core: 0.7,
            head_radius_m: 0.09,
            min_depth_m: 0.2,
            max_depth_m: 8.0,
            min_pixels: 4,
            max_depth_offset_s: 0.1,
            hold_s: 0.25,
        }
    }
}

impl FaceDepthConfig {
    /// Every field in its range; the error names the first field that is not.
    pub fn validate(&self) -> Result<(), InputError> {
        let src = "face-depth config";
        for (f, v) in [
            ("bin_m", self.bin_m),
            ("cluster_half_width_m", self.cluster_half_width_m),
            ("box_core", self.box_core),
            ("max_depth_m", self.max_depth_m),
            ("hold_s", self.hold_s),
        ] {
            positive(src, f, v)?;
        }
        for (f, v) in [
            ("head_radius_m", self.head_radius_m),
            ("min_depth_m", self.min_depth_m),
            ("max_depth_offset_s", self.max_depth_offset_s),
        ] {
            non_negative(src, f, v)?;
        }
        for (f, v) in [
            ("min_mode_fraction", self.min_mode_fraction),
            ("box_core", self.box_core),
        ] {
            if !(0.0..=1.0).contains(&v) {
                return Err(InputError::bad_field(
                    src,
                    f,
                    format!("must be in [0, 1], got {v}"),
                ));
            }
        }
        if self.max_depth_m <= self.min_depth_m {
            return Err(InputError::bad_field(
                src,
                "max_depth_m",
                "must be greater than min_depth_m",
            ));
        }
        Ok(())
    }
}

/// Counters for [`FaceDepth`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct FaceDepthStats {
    pub frames: usize,
    pub located: usize,
    /// Recognised faces whose box had too few valid depth pixels.
    pub no_depth: usize,
    /// Faces dropped because another face in the image had the same name and a higher score.
    pub duplicate_names: usize,
    /// Frames without a depth image close enough in time.
    pub no_depth_image: usize,
}

/// Baseline (a): recognised faces placed by depth.
#[derive(Debug, Clone)]
pub struct FaceDepth {
    cfg: FaceDepthConfig,
    latest: Vec<IdentifiedPerson>,
    latest_stamp: Option<Stamp>,
    pub stats: FaceDepthStats,
}

impl FaceDepth {
    pub fn new(cfg: FaceDepthConfig) -> Result<Self, InputError> {
        cfg.validate()?;
        Ok(FaceDepth {
            cfg,
            latest: Vec::new(),
            latest_stamp: None,
            stats: FaceDepthStats::default(),
        })
    }

    /// Optical-axis depth of the nearest depth cluster in a face box, metres.
    pub fn face_depth(
        &self,
        face: &FaceObservation,
        depth: &DepthImage,
        camera: &CameraGeometry,
    ) -> Option<f64> {
        if depth.validate("depth").is_err() || depth.width == 0 || camera.info.width == 0 {
            return None;
        }
        // Aligned depth may come at another resolution: scale pixel coordinates.
        let sx = depth.width as f64 / camera.info.width as f64;
        let sy = depth.height as f64 / camera.info.height as f64;
        let b = face.bbox;
        let (cu, cv) = (b.x + b.w / 2.0, b.y + b.h / 2.0);
        let hw = b.w * self.cfg.box_core / 2.0;
        let hh = b.h * self.cfg.box_core / 2.0;
        if ![cu, cv, hw, hh].iter().all(|v| v.is_finite()) {
            return None;
        }
        let u0 = ((cu - hw) * sx).floor().max(0.0) as u32;
        let u1 = (((cu + hw) * sx).ceil().max(0.0) as u32).min(depth.width.saturating_sub(1));
        let v0 = ((cv - hh) * sy).floor().max(0.0) as u32;
        let v1 = (((cv + hh) * sy).ceil().max(0.0) as u32).min(depth.height.saturating_sub(1));
        let mut d: Vec<f64> = Vec::new();
        for v in v0..=v1 {
            for u in u0..=u1 {
                if let Some(m) = depth.metres(u, v) {
                    let m = m as f64;
                    if m >= self.cfg.min_depth_m && m <= self.cfg.max_depth_m {
                        d.push(m);
                    }
                }
            }
        }
        nearest_mode_median(&mut d, &self.cfg)
    }

    /// Base-frame head position of one face, from the depth image.
    pub fn locate(
        &self,
        face: &FaceObservation,
        depth: &DepthImage,
        camera: &CameraGeometry,
    ) -> Option<Point3<f64>> {
        let z = self.face_depth(face, depth, camera)?;
        let p = camera.info.unproject(face.u, face.v, z);
        // The depth is of the face surface; the person is a head radius further along the ray.
        let n = p.coords.norm();
        let p = Point3::from(p.coords * ((n + self.cfg.head_radius_m) / n));
        Some(camera.mount.optical_to_base() * p)
    }

    /// Process one image's faces with the depth image nearest in time (`None` if there is none).
    pub fn on_frame(
        &mut self,
        stamp: Stamp,
        faces: &[FaceObservation],
        depth: Option<&DepthImage>,
        camera: &CameraGeometry,
    ) {
        self.stats.frames += 1;
        self.latest_stamp = Some(stamp);
        self.latest.clear();
        let depth = match depth {
            Some(d) if d.stamp.secs_since(stamp).abs() <= self.cfg.max_depth_offset_s => d,
            _ => {
                self.stats.no_depth_image += 1;
                return;
            }
        };
        // One person per name: the best-scoring face of each name.
        let mut best: HashMap<&str, &FaceObservation> = HashMap::new();
        for f in faces.iter().filter(|f| f.is_known()) {
            match best.get(f.name.as_str()) {
                Some(o) if o.score >= f.score => self.stats.duplicate_names += 1,
                Some(_) => {
                    self.stats.duplicate_names += 1;
                    best.insert(&f.name, f);
                }
                None => {
                    best.insert(&f.name, f);
                }
            }
        }
        let mut names: Vec<&&str> = best.keys().collect();
        names.sort();
        for n in names {
            let f = best[*n];
            match self.locate(f, depth, camera) {
                Some(p) => {
                    self.stats.located += 1;
                    self.latest.push(IdentifiedPerson {
                        stamp,
                        name: Some(f.name.clone()),
                        track_id: None,
                        x: p.x,
                        y: p.y,
                        z: p.z,
                        name_confidence: 1.0,
                    });
                }
                None => self.stats.no_depth += 1,
            }
        }
    }

    /// The people of the last image, if it is recent.
    pub fn people(&self, now: Stamp) -> Vec<IdentifiedPerson> {
        match self.latest_stamp {
            Some(s) if now.secs_since(s) <= self.cfg.hold_s => self.latest.clone(),
            _ => Vec::new(),
        }
    }
}

/// [`FaceDepth`] in a stream of messages: each image's faces are placed with the depth image of
/// the same stamp, which usually comes right after the colour image. Faces wait for it; a laser
/// scan with faces still waiting means it never came, and they are placed without depth (counted
/// as `no_depth_image`).
#[derive(Debug, Clone)]
pub struct FaceDepthFusion {
    pub inner: FaceDepth,
    last_depth: Option<DepthImage>,
    /// Faces waiting for the depth image of their stamp.
    pending: Option<(Stamp, Vec<FaceObservation>)>,
    camera: Option<CameraGeometry>,
}

impl FaceDepthFusion {
    pub fn new(cfg: FaceDepthConfig) -> Result<Self, InputError> {
        Ok(FaceDepthFusion {
            inner: FaceDepth::new(cfg)?,
            last_depth: None,
            pending: None,
            camera: None,
        })
    }

    fn flush(&mut self, force: bool) {
        let Some(camera) = self.camera else { return };
        if let Some((stamp, faces)) = self.pending.take() {
            let depth = self.last_depth.as_ref();
            if force || depth.is_some_and(|d| d.stamp >= stamp) {
                self.inner.on_frame(stamp, &faces, depth, &camera);
            } else {
                self.pending = Some((stamp, faces));
            }
        }
    }
}

impl IdentityFusion for FaceDepthFusion {
    fn on_tracks(&mut self, _: Stamp, _: &[Track]) {}
    fn on_faces(&mut self, stamp: Stamp, faces: &[FaceObservation], camera: &CameraGeometry) {
        self.camera = Some(*camera);
        let near = self
            .last_depth
            .as_ref()
            .filter(|d| d.stamp.secs_since(stamp).abs() < 1e-6);
        if let Some(d) = near {
            self.inner.on_frame(stamp, faces, Some(d), camera);
        } else {
            self.pending = Some((stamp, faces.to_vec()));
        }
    }
    /// The people of the last image, as of its stamp.
    fn people(&self) -> Vec<IdentifiedPerson> {
        match self.inner.latest_stamp {
            Some(s) => self.inner.people(s),
            None => Vec::new(),
        }
    }
    fn people_at(&self, now: Stamp) -> Vec<IdentifiedPerson> {
        self.inner.people(now)
    }
    fn uses_tracker(&self) -> bool {
        false
    }
    fn on_scan(&mut self, _: Stamp) {
        self.flush(true);
    }
    fn on_depth(&mut self, depth: &DepthImage) {
        self.last_depth = Some(depth.clone());
        self.flush(false);
    }
    fn stats(&self) -> std::collections::BTreeMap<String, f64> {
        crate::stats_map(&self.inner.stats)
    }
}

/// Median of the cluster around the nearest depth mode; `None` when there are too few pixels.
fn nearest_mode_median(d: &mut [f64], cfg: &FaceDepthConfig) -> Option<f64> {
    if d.len() < cfg.min_pixels.max(1) {
        return None;
    }
    d.sort_by(f64::total_cmp);
    let lo = d[0];
    let nbins = (((d[d.len() - 1] - lo) / cfg.bin_m).floor() as usize + 1).min(1000);
    let mut hist = vec![0usize; nbins];
    for &x in d.iter() {
        hist[(((x - lo) / cfg.bin_m) as usize).min(nbins - 1)] += 1;
    }
    let need =
        ((d.len() as f64 * cfg.min_mode_fraction).ceil() as usize).max(cfg.min_pixels.max(1));
    // Nearest bin that, with its neighbours, holds enough pixels and is a local maximum.
    let window = |i: usize| {
        hist[i.saturating_sub(1)..(i + 2).min(nbins)]
            .iter()
            .sum::<usize>()
    };
    let mode = (0..nbins).find(|&i| {
        window(i) >= need && (i + 1 >= nbins || hist[i] >= hist[i + 1]) && hist[i] > 0
    })?;
    let centre = lo + (mode as f64 + 0.5) * cfg.bin_m;
    let cluster: Vec<f64> = d
        .iter()
        .copied()
        .filter(|x| (x - centre).abs() <= cfg.cluster_half_width_m + cfg.bin_m / 2.0)
        .collect();
    if cluster.len() < cfg.min_pixels.max(1) {
        return None;
    }
    Some(cluster[cluster.len() / 2])
}

/// Parameters of [`FirstFrameIds`]. The paper names the tracks by hand "at the first frame"
/// (Sec. V); the values are ours. Deserialises from a partial table (missing fields take their
/// defaults); an unknown field is an error.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FirstFrameConfig {
    /// Time after the first tracker output at which the operator labels the tracks, seconds (>=
    /// 0). Default 1: ours, the tracker needs a few scans to confirm a track.
    pub label_delay_s: f64,
    /// A person is given to the nearest track within this distance, metres. Default 1: ours.
    pub gate_m: f64,
    /// Only confirmed tracks are named and reported. Default on: ours (a tentative track may be
    /// clutter).
    pub require_confirmed: bool,
}

impl Default for FirstFrameConfig {
    fn default() -> Self {
        FirstFrameConfig {
            label_delay_s: 1.0,
            gate_m: 1.0,
            require_confirmed: true,
        }
    }
}

impl FirstFrameConfig {
    /// Every field in its range; the error names the first field that is not.
    pub fn validate(&self) -> Result<(), InputError> {
        let src = "first-frame-ids config";
        positive(src, "gate_m", self.gate_m)?;
        non_negative(src, "label_delay_s", self.label_delay_s)
    }
}

/// Baseline (b): anonymous tracks named by hand once, at the first frame, never corrected.
///
/// The hand labelling is [`FirstFrameIds::label`]: the caller (an operator, or the experiment
/// harness reading ground truth once, which stands in for the operator) names the people at their
/// positions. Nothing else ever reads ground truth.
#[derive(Debug, Clone)]
pub struct FirstFrameIds {
    cfg: FirstFrameConfig,
    names: HashMap<u64, String>,
    first_output: Option<Stamp>,
    labelled: bool,
    latest: Option<(Stamp, Vec<Track>)>,
}

impl FirstFrameIds {
    pub fn new(cfg: FirstFrameConfig) -> Result<Self, InputError> {
        cfg.validate()?;
        Ok(FirstFrameIds {
            cfg,
            names: HashMap::new(),
            first_output: None,
            labelled: false,
            latest: None,
        })
    }

    /// Whether it is time for the hand labelling (once, `label_delay_s` after the first tracks).
    pub fn wants_labels(&self) -> bool {
        match (&self.latest, self.first_output) {
            (Some((s, _)), Some(first)) => {
                !self.labelled && s.secs_since(first) >= self.cfg.label_delay_s
            }
            _ => false,
        }
    }

    pub fn is_labelled(&self) -> bool {
        self.labelled
    }

    /// Name the current tracks from people at known base-frame positions `(name, x, y)`: each
    /// person goes to the nearest free track within the gate (closest pairs first).
    pub fn label(&mut self, people: &[(String, f64, f64)]) {
        self.labelled = true;
        let Some((_, tracks)) = &self.latest else {
            return;
        };
        let mut pairs = Vec::new();
        for (pi, (_, x, y)) in people.iter().enumerate() {
            for t in tracks
                .iter()
                .filter(|t| !self.cfg.require_confirmed || t.confirmed)
            {
                let d = (t.x - x).hypot(t.y - y);
                if d <= self.cfg.gate_m {
                    pairs.push((d, pi, t.id));
                }
            }
        }
        pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut used_p = vec![false; people.len()];
        for (_, pi, id) in pairs {
            if used_p[pi] || self.names.contains_key(&id) {
                continue;
            }
            used_p[pi] = true;
            self.names.insert(id, people[pi].0.clone());
        }
    }
}

impl IdentityFusion for FirstFrameIds {
    fn wants_labels(&self) -> bool {
        FirstFrameIds::wants_labels(self)
    }
    fn label(&mut self, people: &[(String, f64, f64)]) {
        FirstFrameIds::label(self, people)
    }
    fn on_tracks(&mut self, stamp: Stamp, tracks: &[Track]) {
        if self.first_output.is_none() && !tracks.is_empty() {
            self.first_output = Some(stamp);
        }
        self.latest = Some((stamp, tracks.to_vec()));
    }

    fn on_faces(&mut self, _: Stamp, _: &[FaceObservation], _: &CameraGeometry) {}

    fn people(&self) -> Vec<IdentifiedPerson> {
        let Some((stamp, tracks)) = &self.latest else {
            return Vec::new();
        };
        crate::named_tracks(*stamp, tracks, &self.names, self.cfg.require_confirmed)
    }
}
