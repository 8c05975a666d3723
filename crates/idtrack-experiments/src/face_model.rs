//! A fast statistical model of the face recogniser, for `--faces model`.
//!
//! Running MTCNN and the embedder on every simulated image costs ~50-100 ms a frame on this
//! machine; the five experiments over several seeds are ~10^5 frames. The model replaces the
//! rendered image plus the networks by what they do, measured on the simulator's own images
//! (`idtrack experiments calibrate-faces`, see [`crate::calibrate`]): for a face the simulator pastes
//! into the image (`GroundTruthPerson::face_visible`), the probability that it is detected, and if
//! detected, that it is named correctly, named as someone else, or `unknown`, each as a function
//! of the distance to the camera and of the face's yaw away from the camera; plus the pixel error
//! of the box centre and the ratio of box height to the head's projected size, and the rate of
//! detections that are no face at all.
//!
//! Outcomes of one person are correlated in time. The simulator pastes ONE photo of a person for
//! as long as their face stays in view (an *episode*), and the real networks recognise some photos
//! far better than others: measured in closed loop, a person's outcome stays the same through a
//! whole episode more often than per-image draws give. So each person carries a pair of uniform
//! draws (detection, naming) that decide the outcome through the bin's rates (a draw below
//! `detect` is detected, ...); the marginal rates per bin are exactly the table's. From one image
//! to the next the pair is kept with probability `persistence` (per `persistence_interval_s`),
//! else redrawn: with probability `episode_weight` back to the episode's own pair (drawn when the
//! face came into view: the photo), else fresh. The calibration measures `episode_weight` from
//! repeats of outcomes in the same bin and episode at least [`EPISODE_LAG_S`] apart and
//! `persistence` from consecutive images, each as the excess of repeats over chance.
//!
//! The box centre: the simulator draws the face on the front of the head, so the box sits off
//! the projected head centre by the face surface's shift (head radius along the head yaw), scaled
//! by the measured `u_surface_gain`; the rest is a per-distance-bin noise whose correlation from one
//! image to the next (`u_corr`, AR(1)) the calibration measures too.

use idtrack_core::{wrap_angle, BoundingBox, FaceObservation, GroundTruthFrame, Stamp, UNKNOWN};
use idtrack_fusion::CameraGeometry;
use nalgebra::Point2;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::path::Path;

/// The measured parameters. Tables are `[distance bin][yaw bin]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FaceModelParams {
    /// Where these numbers come from (the command and data that measured them).
    pub source: String,
    /// Upper edges of the distance bins, metres (the last bin extends to infinity).
    pub distance_edges_m: Vec<f64>,
    /// Upper edges of the face-yaw bins, degrees away from facing the camera.
    pub yaw_edges_deg: Vec<f64>,
    /// P(detected | face visible).
    pub detect: Vec<Vec<f64>>,
    /// P(named correctly | detected).
    pub correct: Vec<Vec<f64>>,
    /// P(named as another gallery person | detected). The rest is `unknown`.
    pub wrong: Vec<Vec<f64>>,
    /// Standard deviation of the box centre column, pixels, per distance bin (about the head
    /// centre's column plus `u_surface_gain` times the face surface's shift).
    pub u_sigma_px: Vec<f64>,
    /// Box centre column shift per pixel of the face surface's shift from the projected head
    /// centre (see [`FaceView::surface_shift_px`]). 0 in files measured before it existed.
    #[serde(default)]
    pub u_surface_gain: f64,
    /// Correlation of the column noise between images `persistence_interval_s` apart (AR(1),
    /// restarted when a face comes into view); 0: independent per image.
    #[serde(default)]
    pub u_corr: f64,
    /// Box height over the projected height of a 0.2 m face (mean).
    pub box_scale: f64,
    /// Detections per image that match no person (reported as `unknown` or, at `wrong` rates,
    /// a random name).
    pub false_detections_per_frame: f64,
    /// Probability of keeping the last image's draws (so its outcome, in the same bin), for
    /// images `persistence_interval_s` apart.
    pub persistence: f64,
    /// Probability that a redraw returns to the draws of the face's episode (its photo) instead
    /// of fresh ones; its square is the share of same-bin outcomes of one episode, far apart in
    /// time, that repeat beyond chance. 0 in files measured before it existed.
    #[serde(default)]
    pub episode_weight: f64,
    /// The image interval at which `persistence` was measured, seconds; at another interval `dt`
    /// the model uses `persistence^(dt / interval)` (the same correlation time at any camera rate).
    /// 0: use `persistence` per frame as it is.
    #[serde(default)]
    pub persistence_interval_s: f64,
    /// Per identity (ground-truth name): its P(detected) over the bin's, and its P(named correctly
    /// | detected) over the bin's (the networks recognise some people's photos far better than
    /// others'); the bins' rates and these ratios are fitted together so that both the bins' and
    /// the identities' totals are reproduced. A name not listed: 1. Empty in files measured
    /// before they existed.
    #[serde(default)]
    pub identity_detect_ratio: std::collections::BTreeMap<String, f64>,
    #[serde(default)]
    pub identity_correct_ratio: std::collections::BTreeMap<String, f64>,
    /// Faces measured per bin (0 for placeholder parameters).
    pub samples: Vec<Vec<u64>>,
    /// Recognition scores reported for correct / wrong / unknown faces.
    pub score_known: f64,
    pub score_unknown: f64,
}

impl FaceModelParams {
    /// Placeholder parameters, used only when no measured file is given: shaped like MTCNN +
    /// MobileFaceNet on 640x480 images (detection falls off past ~4 m as faces go below ~25 px,
    /// recognition falls off with yaw), but NOT measured. Reports using them say so.
    pub fn placeholder() -> Self {
        let d = vec![1.5, 2.5, 3.5, 4.5, 6.0, 1e9];
        let y = vec![15.0, 30.0, 45.0, 1e9];
        // Rates as a product of a distance profile and a yaw profile.
        let table = |by_d: [f64; 6], by_y: [f64; 4], combine: fn(f64, f64) -> f64| {
            by_d.iter()
                .map(|a| {
                    by_y.iter()
                        .map(|b| combine(*a, *b).clamp(0.0, 1.0))
                        .collect()
                })
                .collect::<Vec<Vec<f64>>>()
        };
        let detect = table(
            [0.97, 0.95, 0.9, 0.75, 0.45, 0.15],
            [1.0, 0.96, 0.85, 0.6],
            |a, b| a * b,
        );
        let correct = table(
            [0.95, 0.93, 0.88, 0.78, 0.6, 0.4],
            [1.0, 0.96, 0.83, 0.6],
            |a, b| a * b,
        );
        let wrong = table(
            [0.01, 0.015, 0.02, 0.04, 0.07, 0.1],
            [0.0, 0.01, 0.03, 0.07],
            |a, b| a + b,
        );
        FaceModelParams {
            source:
                "PLACEHOLDER: not measured; shaped like MTCNN + MobileFaceNet, see face_model.rs"
                    .into(),
            samples: vec![vec![0; y.len()]; d.len()],
            distance_edges_m: d,
            yaw_edges_deg: y,
            detect,
            correct,
            wrong,
            u_sigma_px: vec![2.0, 2.0, 2.5, 3.0, 3.0, 3.0],
            u_surface_gain: 0.0,
            u_corr: 0.0,
            box_scale: 1.0,
            false_detections_per_frame: 0.01,
            persistence: 0.6,
            episode_weight: 0.0,
            identity_detect_ratio: Default::default(),
            identity_correct_ratio: Default::default(),
            persistence_interval_s: 0.0,
            score_known: 0.7,
            score_unknown: 0.3,
        }
    }

    pub fn is_placeholder(&self) -> bool {
        self.source.starts_with("PLACEHOLDER")
    }

    /// Read a parameter file; the error names the file and the field.
    pub fn load(path: &Path) -> anyhow::Result<Self> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
        let p: FaceModelParams =
            serde_json::from_str(&text).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
        p.validate()
            .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
        Ok(p)
    }

    /// The parameters measured on the simulator's images and shipped with the crate.
    pub fn measured() -> Option<Self> {
        let text = include_str!("../data/face_model.json");
        let p: FaceModelParams = serde_json::from_str(text).ok()?;
        p.validate().ok()?;
        (!p.is_placeholder()).then_some(p)
    }

    /// The shipped measured parameters, or the placeholder.
    pub fn default_params() -> Self {
        Self::measured().unwrap_or_else(Self::placeholder)
    }

    pub fn validate(&self) -> Result<(), String> {
        let (nd, ny) = (self.distance_edges_m.len(), self.yaw_edges_deg.len());
        if nd == 0 || ny == 0 {
            return Err("field `distance_edges_m`/`yaw_edges_deg`: empty".into());
        }
        for (name, t) in [
            ("detect", &self.detect),
            ("correct", &self.correct),
            ("wrong", &self.wrong),
        ] {
            if t.len() != nd || t.iter().any(|r| r.len() != ny) {
                return Err(format!("field `{name}`: must be {nd} x {ny}"));
            }
            if t.iter().flatten().any(|p| !(0.0..=1.0).contains(p)) {
                return Err(format!("field `{name}`: probabilities must be in [0, 1]"));
            }
        }
        for i in 0..nd {
            for j in 0..ny {
                if self.correct[i][j] + self.wrong[i][j] > 1.0 + 1e-9 {
                    return Err(format!("field `correct`+`wrong` at [{i}][{j}] exceeds 1"));
                }
            }
        }
        if self.u_sigma_px.len() != nd
            || self
                .u_sigma_px
                .iter()
                .any(|s| !(s.is_finite() && *s >= 0.0))
        {
            return Err(format!("field `u_sigma_px`: must be {nd} values >= 0"));
        }
        if !(self.box_scale.is_finite() && self.box_scale > 0.0) {
            return Err("field `box_scale`: must be > 0".into());
        }
        for (name, v) in [
            ("persistence", self.persistence),
            ("episode_weight", self.episode_weight),
        ] {
            if !(0.0..=1.0).contains(&v) {
                return Err(format!("field `{name}`: must be in [0, 1]"));
            }
        }
        for (field, m) in [
            ("identity_detect_ratio", &self.identity_detect_ratio),
            ("identity_correct_ratio", &self.identity_correct_ratio),
        ] {
            if let Some((n, r)) = m
                .iter()
                .find(|(_, r)| !(r.is_finite() && **r >= 0.0 && **r <= 20.0))
            {
                return Err(format!("field `{field}`: `{n}` is {r}, must be in [0, 20]"));
            }
        }
        if !(-1.0..1.0).contains(&self.u_corr) {
            return Err("field `u_corr`: must be in (-1, 1)".into());
        }
        if !(self.u_surface_gain.is_finite() && self.u_surface_gain.abs() <= 3.0) {
            return Err("field `u_surface_gain`: must be finite, |gain| <= 3".into());
        }
        if !(self.persistence_interval_s.is_finite() && self.persistence_interval_s >= 0.0) {
            return Err("field `persistence_interval_s`: must be >= 0".into());
        }
        if !(self.false_detections_per_frame.is_finite() && self.false_detections_per_frame >= 0.0)
        {
            return Err("field `false_detections_per_frame`: must be >= 0".into());
        }
        Ok(())
    }

    /// Bins measured on fewer than `min_samples` faces may not be better than the bin one step
    /// nearer or one step more frontal (detection and recognition do not improve as a face gets
    /// smaller or turns away): without this, a far bin borrowing from a near one would be easier
    /// than its measured neighbour.
    pub fn bound_unmeasured(&mut self, min_samples: u64) {
        let (nd, ny) = (self.distance_edges_m.len(), self.yaw_edges_deg.len());
        for i in 0..nd {
            for j in 0..ny {
                if self.samples[i][j] >= min_samples {
                    continue;
                }
                for (di, dj) in [(1, 0), (0, 1)] {
                    if i < di || j < dj {
                        continue;
                    }
                    let (a, b) = (i - di, j - dj);
                    self.detect[i][j] = self.detect[i][j].min(self.detect[a][b]);
                    self.correct[i][j] = self.correct[i][j].min(self.correct[a][b]);
                }
                self.wrong[i][j] = self.wrong[i][j].min(1.0 - self.correct[i][j]);
            }
        }
    }

    /// Bin of a distance and a yaw (degrees).
    pub fn bin(&self, distance_m: f64, yaw_deg: f64) -> (usize, usize) {
        let find =
            |edges: &[f64], v: f64| edges.iter().position(|e| v < *e).unwrap_or(edges.len() - 1);
        (
            find(&self.distance_edges_m, distance_m),
            find(&self.yaw_edges_deg, yaw_deg.abs()),
        )
    }
}

/// What the recogniser did with one visible face.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FaceOutcome {
    NotDetected,
    Correct,
    Wrong,
    Unknown,
}

/// Geometry of one person's face as seen by the camera.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FaceView {
    /// Pixel of the head centre.
    pub u: f64,
    pub v: f64,
    /// Horizontal distance camera to head, metres.
    pub distance_m: f64,
    /// How far the face is turned away from the camera, degrees (0 = looking at it).
    pub yaw_deg: f64,
    /// Projected height of a 0.2 m face, pixels.
    pub face_px: f64,
    /// Column of the face surface (the head centre moved one head radius along the head yaw,
    /// where the simulator draws the face) minus `u`, pixels; 0 when it does not project.
    pub surface_shift_px: f64,
}

/// Where a ground-truth person's face is in the image (None when behind or outside the image).
pub fn face_view(
    gt: &GroundTruthFrame,
    person: usize,
    camera: &CameraGeometry,
) -> Option<FaceView> {
    let p = &gt.people[person];
    let q = gt.robot.inverse_transform_point(Point2::new(p.x, p.y));
    let (u, v) = camera.project(q.x, q.y, p.z)?;
    let distance_m = camera.range(q.x, q.y);
    // Camera position in the world, and the bearing from the head to it.
    let cam = gt
        .robot
        .transform_point(Point2::new(camera.mount.x, camera.mount.y));
    let to_cam = (cam.y - p.y).atan2(cam.x - p.x);
    let yaw_deg = wrap_angle(p.head_yaw - to_cam).to_degrees();
    let r = idtrack_sim::world::HEAD_RADIUS;
    let s = gt.robot.inverse_transform_point(Point2::new(
        p.x + r * p.head_yaw.cos(),
        p.y + r * p.head_yaw.sin(),
    ));
    let surface_shift_px = camera.project(s.x, s.y, p.z).map_or(0.0, |(us, _)| us - u);
    Some(FaceView {
        u,
        v,
        distance_m,
        yaw_deg,
        face_px: camera.info.fy * 0.2 / distance_m.max(0.1),
        surface_shift_px,
    })
}

/// A person whose face the simulator pasted into the image: index in the frame, view, model bin.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BinnedView {
    pub person: usize,
    pub view: FaceView,
    pub bin: (usize, usize),
}

impl FaceModelParams {
    /// Every visible face of `gt` in the image with its distance/yaw bin (the one place the
    /// model and the calibration tally decide what is a trial and which bin it falls in).
    pub fn visible_faces(&self, gt: &GroundTruthFrame, camera: &CameraGeometry) -> Vec<BinnedView> {
        (0..gt.people.len())
            .filter(|&k| gt.people[k].face_visible)
            .filter_map(|k| {
                let view = face_view(gt, k, camera)?;
                Some(BinnedView {
                    person: k,
                    view,
                    bin: self.bin(view.distance_m, view.yaw_deg),
                })
            })
            .collect()
    }
}

/// Keep the last outcomes only of the people whose face is in this image (an outcome persists
/// only while the face stays in view).
pub fn forget_hidden<T>(last: &mut HashMap<u32, T>, gt: &GroundTruthFrame, views: &[BinnedView]) {
    last.retain(|id, _| views.iter().any(|v| gt.people[v.person].id == *id));
}

/// Minimum time between two images of one episode for their repeats to measure
/// `episode_weight` (the short-time `persistence` has died out by then), seconds.
pub const EPISODE_LAG_S: f64 = 3.0;

/// One person's state while their face is in view.
#[derive(Debug, Clone, Copy)]
struct PersonState {
    /// The episode's own (detection, naming) draws: the photo.
    episode: (f64, f64),
    /// The current draws.
    current: (f64, f64),
    /// Column noise, in units of the bin's sigma (AR(1)).
    noise: f64,
    stamp: Stamp,
}

/// The statistical recogniser. Deterministic for a seed.
#[derive(Debug, Clone)]
pub struct FaceModel {
    params: FaceModelParams,
    rng: ChaCha8Rng,
    last: HashMap<u32, PersonState>,
}

impl FaceModel {
    pub fn new(params: FaceModelParams, seed: u64) -> Self {
        use rand::SeedableRng;
        FaceModel {
            params,
            rng: ChaCha8Rng::seed_from_u64(seed ^ 0xFACE_0DE1),
            last: HashMap::new(),
        }
    }

    pub fn params(&self) -> &FaceModelParams {
        &self.params
    }

    fn gauss(&mut self) -> f64 {
        // Box-Muller.
        let u1: f64 = self.rng.gen_range(1e-12..1.0);
        let u2: f64 = self.rng.gen_range(0.0..1.0);
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }

    /// A per-interval correlation `c` over `now - then`: `c^(dt / interval)`.
    fn per_time(&self, c: f64, now: Stamp, then: Stamp) -> f64 {
        let p = &self.params;
        let dt = now.secs_since(then).max(0.0);
        if p.persistence_interval_s > 0.0 {
            c.powf(dt / p.persistence_interval_s)
        } else {
            c
        }
    }

    /// Probability of keeping draws made at `then` until `now`.
    fn keep(&self, now: Stamp, then: Stamp) -> f64 {
        self.per_time(self.params.persistence, now, then)
    }

    /// The outcome the draws `(rd, rn)` give in `bin` for the person `name`.
    fn outcome(&self, bin: (usize, usize), (rd, rn): (f64, f64), name: &str) -> FaceOutcome {
        let p = &self.params;
        let (i, j) = bin;
        let ratio =
            |m: &std::collections::BTreeMap<String, f64>| m.get(name).copied().unwrap_or(1.0);
        let pw = p.wrong[i][j];
        let pd = (p.detect[i][j] * ratio(&p.identity_detect_ratio)).min(1.0);
        let pc = (p.correct[i][j] * ratio(&p.identity_correct_ratio)).min(1.0 - pw);
        if rd >= pd {
            return FaceOutcome::NotDetected;
        }
        let r = rn;
        if r < pc {
            FaceOutcome::Correct
        } else if r < pc + pw {
            FaceOutcome::Wrong
        } else {
            FaceOutcome::Unknown
        }
    }

    /// The faces "recognised" in the image taken at `stamp` with ground truth `gt`. `gallery` is
    /// the enrolled names (wrong names are drawn from it).
    pub fn observe(
        &mut self,
        stamp: Stamp,
        gt: &GroundTruthFrame,
        camera: &CameraGeometry,
        gallery: &[String],
    ) -> Vec<FaceObservation> {
        let mut out = Vec::new();
        let views = self.params.visible_faces(gt, camera);
        forget_hidden(&mut self.last, gt, &views);
        for BinnedView { person, view, bin } in views {
            let person = &gt.people[person];
            let state = match self.last.get(&person.id).copied() {
                Some(mut s) => {
                    if self.rng.gen::<f64>() >= self.keep(stamp, s.stamp) {
                        s.current = if self.rng.gen::<f64>() < self.params.episode_weight {
                            s.episode
                        } else {
                            (self.rng.gen(), self.rng.gen())
                        };
                    }
                    let a = self.per_time(self.params.u_corr, stamp, s.stamp);
                    s.noise = a * s.noise + (1.0 - a * a).max(0.0).sqrt() * self.gauss();
                    s.stamp = stamp;
                    s
                }
                None => {
                    // A face coming into view: a new episode (the simulator picks a new photo).
                    let episode = (self.rng.gen(), self.rng.gen());
                    let current = if self.rng.gen::<f64>() < self.params.episode_weight {
                        episode
                    } else {
                        (self.rng.gen(), self.rng.gen())
                    };
                    PersonState {
                        episode,
                        current,
                        noise: self.gauss(),
                        stamp,
                    }
                }
            };
            self.last.insert(person.id, state);
            let outcome = self.outcome(bin, state.current, &person.name);
            let name = match outcome {
                FaceOutcome::NotDetected => continue,
                FaceOutcome::Correct => person.name.clone(),
                FaceOutcome::Unknown => UNKNOWN.to_string(),
                FaceOutcome::Wrong => {
                    let others: Vec<&String> =
                        gallery.iter().filter(|n| **n != person.name).collect();
                    if others.is_empty() {
                        UNKNOWN.to_string()
                    } else {
                        others[self.rng.gen_range(0..others.len())].clone()
                    }
                }
            };
            let sigma = self.params.u_sigma_px[bin.0];
            let u =
                view.u + self.params.u_surface_gain * view.surface_shift_px + sigma * state.noise;
            let v = view.v + sigma * self.gauss();
            let h = view.face_px * self.params.box_scale;
            out.push(self.observation(stamp, name, u, v, h));
        }
        // Detections of no face.
        let n_false = self.params.false_detections_per_frame;
        if n_false > 0.0 && self.rng.gen::<f64>() < n_false.min(1.0) {
            let u = self.rng.gen_range(0.0..camera.info.width as f64);
            let v = self.rng.gen_range(0.0..camera.info.height as f64 / 2.0);
            let h = self.rng.gen_range(15.0..60.0);
            let wrong = self.params.wrong[0][0];
            let name = if !gallery.is_empty() && self.rng.gen::<f64>() < wrong {
                gallery[self.rng.gen_range(0..gallery.len())].clone()
            } else {
                UNKNOWN.to_string()
            };
            out.push(self.observation(stamp, name, u, v, h));
        }
        out
    }

    fn observation(&self, stamp: Stamp, name: String, u: f64, v: f64, h: f64) -> FaceObservation {
        let score = if name == UNKNOWN {
            self.params.score_unknown
        } else {
            self.params.score_known
        };
        FaceObservation {
            stamp,
            name,
            score,
            u,
            v,
            bbox: BoundingBox {
                x: u - h * 0.4,
                y: v - h / 2.0,
                w: h * 0.8,
                h,
            },
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use idtrack_core::{CameraInfo, GroundTruthPerson, Pose2D, SensorMount};

    /// A D435 at 1.2 m, 5 cm ahead of the base, looking forward.
    pub(crate) fn cam() -> CameraGeometry {
        CameraGeometry::new(
            CameraInfo::d435_640x480(),
            SensorMount {
                x: 0.05,
                y: 0.0,
                z: 1.2,
                yaw: 0.0,
                pitch: 0.0,
            },
        )
    }

    fn gt(x: f64, head_yaw: f64, visible: bool) -> GroundTruthFrame {
        GroundTruthFrame {
            stamp: Stamp::ZERO,
            robot: Pose2D::new(0.0, 0.0, 0.0),
            people: vec![GroundTruthPerson {
                id: 0,
                name: "obama".into(),
                x,
                y: 0.0,
                z: 1.65,
                body_yaw: head_yaw,
                head_yaw,
                visible_to_laser: true,
                visible_to_camera: true,
                face_visible: visible,
            }],
        }
    }

    #[test]
    fn view_geometry() {
        // A person 2 m ahead, looking back at the robot (yaw pi).
        let v = face_view(&gt(2.05, std::f64::consts::PI, true), 0, &cam()).unwrap();
        assert!((v.distance_m - 2.0).abs() < 1e-9);
        assert!(v.yaw_deg.abs() < 1e-9);
        assert!((v.u - cam().info.cx).abs() < 1e-9);
        let side = face_view(&gt(2.05, std::f64::consts::FRAC_PI_2, true), 0, &cam()).unwrap();
        assert!((side.yaw_deg.abs() - 90.0).abs() < 1e-9);
    }

    #[test]
    fn rates_follow_the_table() {
        let mut p = FaceModelParams::placeholder();
        p.persistence = 0.0;
        p.false_detections_per_frame = 0.0;
        let gallery = vec!["obama".to_string(), "biden".to_string()];
        let mut m = FaceModel::new(p.clone(), 1);
        let frame = gt(2.05, std::f64::consts::PI, true);
        let (mut det, mut ok, mut wrong) = (0, 0, 0);
        let n = 20000;
        for _ in 0..n {
            for f in m.observe(Stamp::ZERO, &frame, &cam(), &gallery) {
                det += 1;
                if f.name == "obama" {
                    ok += 1;
                } else if f.name == "biden" {
                    wrong += 1;
                }
            }
        }
        let (i, j) = p.bin(2.0, 0.0);
        let pd = det as f64 / n as f64;
        assert!((pd - p.detect[i][j]).abs() < 0.01, "{pd}");
        assert!((ok as f64 / det as f64 - p.correct[i][j]).abs() < 0.01);
        assert!((wrong as f64 / det as f64 - p.wrong[i][j]).abs() < 0.01);
        // An invisible face is never reported.
        let hidden = gt(2.05, std::f64::consts::PI, false);
        assert!(m.observe(Stamp::ZERO, &hidden, &cam(), &gallery).is_empty());
    }

    /// The shipped file is measured and says what the networks do on the simulator's images:
    /// near frontal faces are recognised, far ones mostly not, and names are rarely wrong.
    #[test]
    fn shipped_parameters_are_measured_and_plausible() {
        let p = FaceModelParams::measured().expect("data/face_model.json is measured");
        assert!(p.source.contains("calibrate-faces --out"), "{}", p.source);
        let near = p.bin(2.0, 0.0);
        let far = p.bin(5.0, 0.0);
        assert!(p.samples[near.0][near.1] >= 50);
        // (0.76 measured in closed loop, session 7: people close to the robot are named less
        // often than at 3 m, 0.94.)
        assert!(p.detect[near.0][near.1] * p.correct[near.0][near.1] > 0.7);
        assert!(p.detect[far.0][far.1] * p.correct[far.0][far.1] < 0.5);
        assert!(p.wrong.iter().flatten().all(|w| *w < 0.05));
        assert!(p.persistence_interval_s > 0.0);
        // The simulator draws the face on the front of the head: the measured boxes follow it.
        assert!(
            (0.5..1.5).contains(&p.u_surface_gain),
            "{}",
            p.u_surface_gain
        );
    }

    #[test]
    fn unmeasured_bins_are_no_better_than_nearer_ones() {
        let mut p = FaceModelParams::placeholder();
        p.samples = vec![vec![100; 4]; 6];
        p.samples[5] = vec![0; 4];
        p.detect[5] = vec![1.0; 4];
        p.correct[5] = vec![1.0; 4];
        p.bound_unmeasured(8);
        for j in 0..4 {
            assert!(p.detect[5][j] <= p.detect[4][j]);
            assert!(p.correct[5][j] <= p.correct[4][j]);
        }
        // Measured bins keep their values.
        assert_eq!(p.detect[4], FaceModelParams::placeholder().detect[4]);
    }

    #[test]
    fn persistence_is_per_time_not_per_frame() {
        let mut p = FaceModelParams::placeholder();
        p.persistence = 0.5;
        p.persistence_interval_s = 0.5;
        let m = FaceModel::new(p, 1);
        let t0 = Stamp::from_secs_f64(10.0);
        assert!((m.keep(Stamp::from_secs_f64(10.5), t0) - 0.5).abs() < 1e-9);
        assert!((m.keep(Stamp::from_secs_f64(10.05), t0) - 0.5f64.powf(0.1)).abs() < 1e-9);
    }

    #[test]
    fn shipped_or_placeholder_parameters_are_valid() {
        FaceModelParams::placeholder().validate().unwrap();
        FaceModelParams::default_params().validate().unwrap();
        let mut p = FaceModelParams::placeholder();
        p.detect[0].pop();
        assert!(p.validate().unwrap_err().contains("detect"));
    }
}
