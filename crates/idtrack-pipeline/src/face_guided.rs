//! A face source that searches where the tracks are and recognises each track once, then
//! verifies.
//!
//! Embedding a face costs 10-13 ms on a laptop core (MobileFaceNet), so a stream of three people
//! at 30 Hz cannot embed every face. Most of those embeddings cannot change a decision: the face
//! belongs to a track the fusion has already named and nothing happened to it since. A face is
//! embedded when
//!
//! * it is in no track's head region, or two faces are in one track's region;
//! * its track is unnamed, or the fusion doubts its name (confidence below the follower's);
//! * its track is close in heading to another track (a crossing, where faces and tracks can be
//!   swapped), or has coasted since it was last embedded (an occlusion);
//! * its track was last embedded `reverify_period_s` ago or more.
//!
//! Every other face is reported with its track's last recognised name and score (counted in
//! [`SearchStats::embeddings_skipped`]), so the fusion keeps seeing the face where it is.

use crate::face_search::{
    crossing_ids, merge_overlapping, project_head, PixelRect, ProjectedHead, SearchKind, TrackHint,
    TrackSearchSettings,
};
use idtrack_core::{BoundingBox, FaceObservation, InputError, RgbImage, Stamp};
use idtrack_fusion::CameraGeometry;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BTreeSet};

/// The once-per-track rule (`[faces.once]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct OnceSettings {
    /// Embed a named, undisputed track's face only when the rule above asks; off: every face.
    pub enabled: bool,
    /// Re-embed a track's face at least this often, seconds of data time.
    pub reverify_period_s: f64,
    /// Tracks closer than this in heading from the camera are crossing, degrees.
    pub crossing_deg: f64,
}

impl Default for OnceSettings {
    fn default() -> Self {
        OnceSettings {
            enabled: false,
            reverify_period_s: 1.0,
            crossing_deg: 10.0,
        }
    }
}

impl OnceSettings {
    pub fn validate(&self, section: &str) -> Result<(), InputError> {
        for (field, v) in [
            ("reverify_period_s", self.reverify_period_s),
            ("crossing_deg", self.crossing_deg),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(InputError::bad_field(
                    section,
                    field,
                    format!("must be > 0, got {v}"),
                ));
            }
        }
        Ok(())
    }
}

/// The networks behind a [`GuidedSearch`]: a detector that runs on any image (a crop of the
/// camera's image included) and an embedder with a gallery.
pub trait FaceNetworks {
    type Detection: Clone;
    /// An error unless `img` is an image of `camera` the networks can take.
    fn check(&self, img: &RgbImage, camera: &CameraGeometry) -> anyhow::Result<()>;
    fn detect(&mut self, img: &RgbImage) -> anyhow::Result<Vec<Self::Detection>>;
    fn bbox(d: &Self::Detection) -> BoundingBox;
    /// The detection of a crop scaled by `scale` mapped into the image: divided by `scale`, then
    /// moved by `(dx, dy)` pixels.
    fn mapped(d: &Self::Detection, scale: f64, dx: f64, dy: f64) -> Self::Detection;
    /// The smallest face the detector looks for, pixels (a region is shrunk while its
    /// tracks' faces stay well above it).
    fn min_face_px(&self) -> f64;
    /// The gallery's name and score of each face of `img`, in order.
    fn identify(
        &mut self,
        img: &RgbImage,
        faces: &[Self::Detection],
    ) -> anyhow::Result<Vec<(String, f64)>>;
}

/// What a guided search did (reported beside the face statistics).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct SearchStats {
    /// Images the detector scanned whole.
    pub full_frames: u64,
    /// Images scanned in track regions only.
    pub region_frames: u64,
    pub regions: u64,
    /// Pixels the detector was given.
    pub pixels_scanned: u64,
    pub embeddings: u64,
    /// Faces reported with their track's last name instead of a new embedding.
    pub embeddings_skipped: u64,
}

/// What a track's face was last recognised as.
#[derive(Debug, Clone)]
struct Memory {
    name: String,
    score: f64,
    at: Stamp,
    /// Coasted since `at`: re-embed on the next face.
    dirty: bool,
}

/// Track-guided search with the once-per-track rule, over any [`FaceNetworks`].
pub struct GuidedSearch<N: FaceNetworks> {
    pub nets: N,
    search: SearchKind,
    tracks: TrackSearchSettings,
    once: OnceSettings,
    last_sweep: Option<Stamp>,
    memory: BTreeMap<u64, Memory>,
    pub stats: SearchStats,
}

impl<N: FaceNetworks> GuidedSearch<N> {
    pub fn new(
        nets: N,
        search: SearchKind,
        tracks: TrackSearchSettings,
        once: OnceSettings,
    ) -> Self {
        GuidedSearch {
            nets,
            search,
            tracks,
            once,
            last_sweep: None,
            memory: BTreeMap::new(),
            stats: SearchStats::default(),
        }
    }

    /// The faces of `img` given the confirmed tracks at its stamp; `None` when there is no
    /// tracker (the whole image is scanned and every face embedded).
    pub fn faces_near(
        &mut self,
        img: &RgbImage,
        camera: &CameraGeometry,
        hints: Option<&[TrackHint]>,
    ) -> anyhow::Result<Vec<FaceObservation>> {
        self.nets.check(img, camera)?;
        let stamp = img.stamp;
        let tracked = hints.is_some();
        let hints = hints.unwrap_or_default();
        let heads: Vec<ProjectedHead> = hints
            .iter()
            .filter_map(|h| project_head(h, stamp, camera, &self.tracks))
            .collect();
        let dets = self.detect(img, &heads, !tracked)?;
        self.forget_and_mark(hints);
        let crossing: BTreeSet<u64> = if self.once.enabled {
            crossing_ids(hints, stamp, camera, self.once.crossing_deg)
                .into_iter()
                .collect()
        } else {
            BTreeSet::new()
        };
        let owners: Vec<Option<u64>> = dets.iter().map(|d| owner(&N::bbox(d), &heads)).collect();
        let need: Vec<bool> = owners
            .iter()
            .map(|o| !tracked || self.must_embed(*o, &owners, hints, &crossing, stamp))
            .collect();
        let to_embed: Vec<N::Detection> = dets
            .iter()
            .zip(&need)
            .filter(|(_, n)| **n)
            .map(|(d, _)| d.clone())
            .collect();
        let mut found = self.nets.identify(img, &to_embed)?.into_iter();
        self.stats.embeddings += to_embed.len() as u64;
        let mut out = Vec::with_capacity(dets.len());
        for ((d, o), n) in dets.iter().zip(&owners).zip(&need) {
            let (name, score) = if *n {
                let (name, score) = found
                    .next()
                    .ok_or_else(|| anyhow::anyhow!("the embedder gave fewer faces than asked"))?;
                if let Some(id) = o {
                    self.memory.insert(
                        *id,
                        Memory {
                            name: name.clone(),
                            score,
                            at: stamp,
                            dirty: false,
                        },
                    );
                }
                (name, score)
            } else {
                self.stats.embeddings_skipped += 1;
                let m = &self.memory[&o.expect("a skipped face has a track")];
                (m.name.clone(), m.score)
            };
            let bbox = N::bbox(d);
            let (u, v) = bbox.centre();
            out.push(FaceObservation {
                stamp,
                name,
                score,
                u,
                v,
                bbox,
            });
        }
        Ok(out)
    }

    /// The detections of the full image (on a sweep) or of the merged head regions.
    fn detect(
        &mut self,
        img: &RgbImage,
        heads: &[ProjectedHead],
        whole: bool,
    ) -> anyhow::Result<Vec<N::Detection>> {
        let sweep = whole
            || match (self.search, self.last_sweep) {
                (SearchKind::Full, _) | (_, None) => true,
                (SearchKind::Tracks, Some(t)) => {
                    img.stamp.secs_since(t) >= self.tracks.sweep_period_s - 1e-6
                }
            };
        if sweep {
            self.last_sweep = Some(img.stamp);
            self.stats.full_frames += 1;
            self.stats.pixels_scanned += img.width as u64 * img.height as u64;
            return self.nets.detect(img);
        }
        self.stats.region_frames += 1;
        let mut out = Vec::new();
        let target = self.tracks.face_over_min * self.nets.min_face_px();
        for r in merge_overlapping(heads.iter().map(|h| h.rect).collect()) {
            // The smallest face of the tracks in the region sets how far it can be shrunk.
            let smallest = heads
                .iter()
                .filter(|h| h.rect.overlaps(&r))
                .map(|h| h.face_px)
                .fold(f64::INFINITY, f64::min);
            let scale = (target / smallest).clamp(0.05, 1.0);
            let mut crop = crop(img, &r);
            if scale < 1.0 {
                crop = scaled(&crop, scale);
            }
            self.stats.regions += 1;
            self.stats.pixels_scanned += crop.width as u64 * crop.height as u64;
            for d in self.nets.detect(&crop)? {
                out.push(N::mapped(&d, scale, r.x0 as f64, r.y0 as f64));
            }
        }
        Ok(out)
    }

    /// Forget tracks that are gone (the memory stays as small as the track list); mark the
    /// coasting ones for a re-embedding.
    fn forget_and_mark(&mut self, hints: &[TrackHint]) {
        self.memory
            .retain(|id, _| hints.iter().any(|h| h.id == *id));
        for h in hints.iter().filter(|h| h.coasting) {
            if let Some(m) = self.memory.get_mut(&h.id) {
                m.dirty = true;
            }
        }
    }

    fn must_embed(
        &self,
        owner: Option<u64>,
        owners: &[Option<u64>],
        hints: &[TrackHint],
        crossing: &BTreeSet<u64>,
        stamp: Stamp,
    ) -> bool {
        if !self.once.enabled {
            return true;
        }
        let Some(id) = owner else {
            return true;
        };
        let shared = owners.iter().filter(|o| **o == Some(id)).count() > 1;
        let Some(h) = hints.iter().find(|h| h.id == id) else {
            return true;
        };
        let Some(m) = self.memory.get(&id) else {
            return true;
        };
        shared
            || !h.named
            || h.in_doubt
            || crossing.contains(&id)
            || m.dirty
            || stamp.secs_since(m.at) >= self.once.reverify_period_s - 1e-6
    }
}

/// The track whose head region holds the face's centre, the one with the nearest centre column
/// when several do.
fn owner(b: &BoundingBox, heads: &[ProjectedHead]) -> Option<u64> {
    let (u, v) = b.centre();
    heads
        .iter()
        .filter(|h| h.rect.contains(u, v))
        .min_by(|a, b| (a.u - u).abs().total_cmp(&(b.u - u).abs()))
        .map(|h| h.id)
}

/// The pixels of `r` as an image of their own (same stamp).
pub fn crop(img: &RgbImage, r: &PixelRect) -> RgbImage {
    let (w, h) = (r.width() as usize, r.height() as usize);
    let mut data = Vec::with_capacity(w * h * 3);
    let stride = img.width as usize * 3;
    for y in r.y0 as usize..r.y1 as usize {
        let row = y * stride + r.x0 as usize * 3;
        data.extend_from_slice(&img.data[row..row + w * 3]);
    }
    RgbImage {
        stamp: img.stamp,
        width: w as u32,
        height: h as u32,
        data,
    }
}

/// `img` resized by `scale` (< 1; bilinear, same stamp).
pub fn scaled(img: &RgbImage, scale: f64) -> RgbImage {
    let (w, h) = (img.width as usize, img.height as usize);
    let nw = ((w as f64 * scale).round() as usize).max(1);
    let nh = ((h as f64 * scale).round() as usize).max(1);
    let mut data = Vec::with_capacity(nw * nh * 3);
    let px = |x: usize, y: usize, c: usize| img.data[(y * w + x) * 3 + c] as f64;
    for y in 0..nh {
        let sy = ((y as f64 + 0.5) / scale - 0.5).clamp(0.0, (h - 1) as f64);
        let (y0, fy) = (sy.floor() as usize, sy.fract());
        let y1 = (y0 + 1).min(h - 1);
        for x in 0..nw {
            let sx = ((x as f64 + 0.5) / scale - 0.5).clamp(0.0, (w - 1) as f64);
            let (x0, fx) = (sx.floor() as usize, sx.fract());
            let x1 = (x0 + 1).min(w - 1);
            for c in 0..3 {
                let top = px(x0, y0, c) * (1.0 - fx) + px(x1, y0, c) * fx;
                let bottom = px(x0, y1, c) * (1.0 - fx) + px(x1, y1, c) * fx;
                data.push((top * (1.0 - fy) + bottom * fy).round() as u8);
            }
        }
    }
    RgbImage {
        stamp: img.stamp,
        width: nw as u32,
        height: nh as u32,
        data,
    }
}

#[cfg(feature = "faces")]
impl FaceNetworks for idtrack_face::FaceRecogniser {
    type Detection = idtrack_face::FaceDetection;
    fn check(&self, img: &RgbImage, camera: &CameraGeometry) -> anyhow::Result<()> {
        idtrack_face::check_image(img, &camera.info)
    }
    fn detect(&mut self, img: &RgbImage) -> anyhow::Result<Vec<Self::Detection>> {
        self.pipeline.detector.detect(img)
    }
    fn bbox(d: &Self::Detection) -> BoundingBox {
        d.bbox
    }
    fn mapped(d: &Self::Detection, scale: f64, dx: f64, dy: f64) -> Self::Detection {
        let mut d = *d;
        d.bbox.x = d.bbox.x / scale + dx;
        d.bbox.y = d.bbox.y / scale + dy;
        d.bbox.w /= scale;
        d.bbox.h /= scale;
        for l in &mut d.landmarks {
            l[0] = l[0] / scale + dx;
            l[1] = l[1] / scale + dy;
        }
        d
    }
    fn min_face_px(&self) -> f64 {
        self.pipeline.detector.min_face_px()
    }
    fn identify(
        &mut self,
        img: &RgbImage,
        faces: &[Self::Detection],
    ) -> anyhow::Result<Vec<(String, f64)>> {
        let embs = self.pipeline.embed(img, faces)?;
        Ok(embs
            .iter()
            .map(|e| {
                let m = self.classify(e);
                (m.name, m.score as f64)
            })
            .collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Finds one face at a fixed image position when it is inside the image it is given;
    /// names faces by their column.
    struct Fake {
        face: BoundingBox,
        identified: u64,
    }
    impl FaceNetworks for Fake {
        type Detection = BoundingBox;
        fn check(&self, _: &RgbImage, _: &CameraGeometry) -> anyhow::Result<()> {
            Ok(())
        }
        fn detect(&mut self, _: &RgbImage) -> anyhow::Result<Vec<BoundingBox>> {
            // In image pixels whatever the crop (`shifted` leaves it): the tests give one
            // region at most.
            Ok(vec![self.face])
        }
        fn bbox(d: &BoundingBox) -> BoundingBox {
            *d
        }
        fn mapped(d: &BoundingBox, _: f64, _: f64, _: f64) -> BoundingBox {
            *d
        }
        fn min_face_px(&self) -> f64 {
            20.0
        }
        fn identify(
            &mut self,
            _: &RgbImage,
            f: &[BoundingBox],
        ) -> anyhow::Result<Vec<(String, f64)>> {
            self.identified += f.len() as u64;
            Ok(f.iter().map(|_| ("alice".to_string(), 0.9)).collect())
        }
    }

    fn camera() -> CameraGeometry {
        CameraGeometry::new(
            idtrack_core::CameraInfo::d435_640x480(),
            idtrack_core::SensorMount {
                x: 0.0,
                y: 0.0,
                z: 1.2,
                yaw: 0.0,
                pitch: 0.0,
            },
        )
    }

    fn hint(id: u64, y: f64, t: f64, named: bool, coasting: bool) -> TrackHint {
        TrackHint {
            id,
            x: 3.0,
            y,
            vx: 0.0,
            vy: 0.0,
            stamp: Stamp::from_secs_f64(t),
            named,
            in_doubt: false,
            coasting,
        }
    }

    fn image(t: f64) -> RgbImage {
        RgbImage {
            stamp: Stamp::from_secs_f64(t),
            width: 640,
            height: 480,
            data: vec![0; 640 * 480 * 3],
        }
    }

    #[test]
    fn a_shrunk_crop_keeps_its_picture() {
        // A left-to-right ramp, 8 x 4: halved, each pixel is the mean of the two it covers.
        let img = RgbImage {
            stamp: Stamp::ZERO,
            width: 8,
            height: 4,
            data: (0..4)
                .flat_map(|_| (0..8u8).flat_map(|x| [x * 30; 3]))
                .collect(),
        };
        let half = scaled(&img, 0.5);
        assert_eq!((half.width, half.height), (4, 2));
        let row: Vec<u8> = half.data.chunks(3).take(4).map(|p| p[0]).collect();
        assert_eq!(row, [15, 75, 135, 195]);
    }

    #[test]
    fn a_named_track_is_embedded_once_then_again_after_coasting_a_crossing_or_the_period() {
        let cam = camera();
        // The face of a person 3 m straight ahead.
        let face = BoundingBox {
            x: cam.info.cx - 15.0,
            y: 150.0,
            w: 30.0,
            h: 36.0,
        };
        let once = OnceSettings {
            enabled: true,
            reverify_period_s: 1.0,
            crossing_deg: 10.0,
        };
        let mut g = GuidedSearch::new(
            Fake {
                face,
                identified: 0,
            },
            SearchKind::Tracks,
            TrackSearchSettings::default(),
            once,
        );
        let mut run = |t: f64, hints: &[TrackHint]| {
            let f = g.faces_near(&image(t), &cam, Some(hints)).unwrap();
            assert_eq!(f.len(), 1);
            assert_eq!(f[0].name, "alice");
            g.nets.identified
        };
        // Unnamed: embedded every frame.
        assert_eq!(run(0.0, &[hint(1, 0.0, 0.0, false, false)]), 1);
        assert_eq!(run(0.1, &[hint(1, 0.0, 0.1, false, false)]), 2);
        // Named: the remembered name, no embedding, until the period is up.
        assert_eq!(run(0.2, &[hint(1, 0.0, 0.2, true, false)]), 2);
        assert_eq!(run(0.9, &[hint(1, 0.0, 0.9, true, false)]), 2);
        assert_eq!(run(1.1, &[hint(1, 0.0, 1.1, true, false)]), 3);
        assert_eq!(run(1.2, &[hint(1, 0.0, 1.2, true, false)]), 3);
        // It coasts (occluded) for a frame: the next face is embedded.
        assert_eq!(run(1.3, &[hint(1, 0.0, 1.3, true, true)]), 4);
        assert_eq!(run(1.4, &[hint(1, 0.0, 1.4, true, false)]), 4);
        // Another track crosses it in heading (0.2 m aside at 3 m: 4 degrees): embedded at once,
        // every frame of the crossing.
        let crossing = [
            hint(1, 0.0, 1.5, true, false),
            hint(2, 0.2, 1.5, true, false),
        ];
        assert_eq!(run(1.5, &crossing), 5);
        assert_eq!(run(1.5, &crossing), 6);
        // Apart again (track 2 out of view to the right): back to the remembered name.
        let apart = [
            hint(1, 0.0, 1.6, true, false),
            hint(2, -5.0, 1.6, true, false),
        ];
        assert_eq!(run(1.6, &apart), 6);
        assert_eq!(g.stats.embeddings, 6);
        // Skipped at 0.2, 0.9, 1.2, 1.4 and 1.6 s.
        assert_eq!(g.stats.embeddings_skipped, 5);
        // The first image was a full sweep, the rest scanned the regions.
        assert_eq!(g.stats.full_frames, 2, "{:?}", g.stats);
    }
}
