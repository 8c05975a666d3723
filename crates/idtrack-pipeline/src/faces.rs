//! Where recognised faces come from, and how often the pipeline asks.

use crate::config::FaceSettings;
use crate::face_guided::{FaceNetworks, GuidedSearch, SearchStats};
use crate::face_search::TrackHint;
use idtrack_core::{FaceObservation, RgbImage, Stamp, UNKNOWN};
use idtrack_fusion::CameraGeometry;
use serde::Serialize;

/// A face recogniser: the faces in one colour image. Sources see the image, the camera and the
/// tracker's confirmed tracks, never ground truth.
pub trait FaceSource {
    /// The faces in the image taken at `img.stamp`. An error skips the image (counted).
    fn faces(
        &mut self,
        img: &RgbImage,
        camera: &CameraGeometry,
    ) -> anyhow::Result<Vec<FaceObservation>>;
    /// The faces of the image given the tracker's confirmed tracks at its stamp (a source that
    /// can use them looks there first); by default the whole image. [`Self::faces`] is for
    /// callers without a tracker.
    fn faces_near(
        &mut self,
        img: &RgbImage,
        camera: &CameraGeometry,
        tracks: &[TrackHint],
    ) -> anyhow::Result<Vec<FaceObservation>> {
        let _ = tracks;
        self.faces(img, camera)
    }
    /// What a guided search did so far (zero for sources without one).
    fn search_stats(&self) -> SearchStats {
        SearchStats::default()
    }
}

impl<N: FaceNetworks> FaceSource for GuidedSearch<N> {
    fn faces(
        &mut self,
        img: &RgbImage,
        camera: &CameraGeometry,
    ) -> anyhow::Result<Vec<FaceObservation>> {
        GuidedSearch::faces_near(self, img, camera, None)
    }
    fn faces_near(
        &mut self,
        img: &RgbImage,
        camera: &CameraGeometry,
        tracks: &[TrackHint],
    ) -> anyhow::Result<Vec<FaceObservation>> {
        GuidedSearch::faces_near(self, img, camera, Some(tracks))
    }
    fn search_stats(&self) -> SearchStats {
        self.stats
    }
}

/// The networks behind the search and embedding rule `s` asks for.
pub fn guided<N: FaceNetworks>(nets: N, s: &FaceSettings) -> GuidedSearch<N> {
    GuidedSearch::new(nets, s.search, s.tracks.clone(), s.once.clone())
}

#[cfg(feature = "faces")]
impl FaceSource for idtrack_face::FaceRecogniser {
    fn faces(
        &mut self,
        img: &RgbImage,
        camera: &CameraGeometry,
    ) -> anyhow::Result<Vec<FaceObservation>> {
        self.recognise(img, &camera.info)
    }
}

/// What the face source did (printed by the commands, written in their JSON).
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct FaceStats {
    /// Colour images seen.
    pub images: u64,
    /// Images handed to the face source (at most `faces.rate_hz` a second).
    pub images_recognised: u64,
    /// Images the face source failed on (skipped).
    pub recognition_failures: u64,
    pub faces: u64,
    pub named_faces: u64,
    /// Wall-clock time spent in the face source, seconds (a cost report; nothing depends on it).
    pub face_seconds: f64,
    /// The search's regions and the embeddings it made and skipped.
    #[serde(flatten)]
    pub search: SearchStats,
    /// The first failure: the image's stamp and the error.
    #[serde(skip)]
    pub first_failure: Option<(Stamp, String)>,
}

/// The schedule of the face source: which images go through it.
#[derive(Debug, Clone, Default)]
pub struct FaceSchedule {
    rate_hz: Option<f64>,
    last: Option<Stamp>,
}

impl FaceSchedule {
    pub fn new(s: &FaceSettings) -> Self {
        FaceSchedule {
            rate_hz: s.rate_hz,
            last: None,
        }
    }

    /// Whether the image at `stamp` is due (and, if it is, remember it).
    pub fn due(&mut self, stamp: Stamp) -> bool {
        let due = match (self.rate_hz, self.last) {
            (Some(r), Some(t)) => stamp.secs_since(t) >= 1.0 / r - 1e-6,
            _ => true,
        };
        if due {
            self.last = Some(stamp);
        }
        due
    }
}

/// Run `source` on `img` (with the confirmed `tracks` at its stamp, `None` without a tracker),
/// counting into `stats`; the faces, or none when it failed.
pub(crate) fn recognise(
    source: &mut dyn FaceSource,
    img: &RgbImage,
    camera: &CameraGeometry,
    tracks: Option<&[TrackHint]>,
    stats: &mut FaceStats,
) -> Option<Vec<FaceObservation>> {
    let t = std::time::Instant::now();
    let found = match tracks {
        Some(t) => source.faces_near(img, camera, t),
        None => source.faces(img, camera),
    };
    stats.search = source.search_stats();
    let out = match found {
        Ok(faces) => {
            stats.images_recognised += 1;
            stats.faces += faces.len() as u64;
            stats.named_faces += faces.iter().filter(|f| f.name != UNKNOWN).count() as u64;
            Some(faces)
        }
        Err(e) => {
            stats.recognition_failures += 1;
            if stats.first_failure.is_none() {
                stats.first_failure = Some((img.stamp, format!("{e:#}")));
            }
            None
        }
    };
    stats.face_seconds += t.elapsed().as_secs_f64();
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_rate_lets_through_one_image_per_period() {
        let mut s = FaceSchedule::new(&FaceSettings {
            rate_hz: Some(5.0),
            ..Default::default()
        });
        let due: Vec<bool> = (0..10)
            .map(|k| s.due(Stamp::from_secs_f64(k as f64 / 30.0 * 2.0)))
            .collect();
        // Images every 1/15 s, at most 5 a second: every third.
        assert_eq!(
            due,
            [true, false, false, true, false, false, true, false, false, true]
        );
        let mut all = FaceSchedule::new(&FaceSettings::default());
        assert!((0..5).all(|k| all.due(Stamp::from_secs_f64(k as f64 * 0.001))));
    }
}
