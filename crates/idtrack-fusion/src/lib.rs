//! Who is who, and whom to follow.
//!
//! The anonymous tracker says *where* people are ([`Track`]s, base frame, laser rate); the face
//! recogniser says *who* is at which pixel column ([`FaceObservation`]s, camera rate). This crate
//! joins the two into [`IdentifiedPerson`]s and turns those into velocity commands:
//!
//! * [`Snnts`]: the paper's Sequential Nearest Neighbour with Thresholding Selection, as its text
//!   describes it (our reading where the text leaves it open is listed in its module).
//! * [`ImprovedFusion`]: assignment, distance gate, face-size range cue, occlusion, evidence with
//!   decay, unique names and re-identification after track loss (each documented in its module).
//! * [`appearance`]: clothing colour of tracks from the RGB-D camera (the improved fusion's cue
//!   for naming a track whose face is not visible).
//! * Baselines from the paper: [`FaceDepth`] (faces placed by depth, no tracker) and
//!   [`FirstFrameIds`] (tracker named by hand once).
//! * [`FollowController`]: identified people and the laser's obstacles in, a velocity command out
//!   (pure; the runtime crate `idtrack-pipeline` wires it behind the fusion).
//!
//! Faces are matched to the tracks *at the face's stamp* ([`TrackHistory`]), in the camera's frame
//! ([`CameraGeometry`]).

pub mod appearance;
pub mod baselines;
pub mod follow;
pub mod geometry;
pub mod history;
pub mod improved;
pub mod snnts;

pub use appearance::{
    AppearanceConfig, AppearanceDescriptor, AppearanceMean, NoDescriptor, RegionColour,
};
pub use baselines::{
    FaceDepth, FaceDepthConfig, FaceDepthFusion, FaceDepthStats, FirstFrameConfig, FirstFrameIds,
};
pub use follow::{FollowConfig, FollowController, FollowMode, Obstacles, SearchPhase};
pub use geometry::CameraGeometry;
pub use history::TrackHistory;
pub use improved::{ImprovedConfig, ImprovedFusion, ImprovedStats};
pub use snnts::{Snnts, SnntsConfig, SnntsStats};

use idtrack_core::{
    DepthImage, FaceObservation, IdentifiedPerson, InputError, Pose2D, RgbImage, Stamp, Track,
};
use std::collections::{BTreeMap, HashMap};

/// People from tracks named by a plain map (methods without a notion of confidence: 1 when named).
pub(crate) fn named_tracks(
    stamp: Stamp,
    tracks: &[Track],
    names: &HashMap<u64, String>,
    require_confirmed: bool,
) -> Vec<IdentifiedPerson> {
    tracks
        .iter()
        .filter(|t| !require_confirmed || t.confirmed)
        .map(|t| {
            let name = names.get(&t.id).cloned();
            IdentifiedPerson {
                stamp,
                name_confidence: if name.is_some() { 1.0 } else { 0.0 },
                name,
                track_id: Some(t.id),
                x: t.x,
                y: t.y,
                z: t.z,
            }
        })
        .collect()
}

/// The numeric counters of a stats struct by field name (for reports; non-numeric fields are
/// left out).
pub fn stats_map<T: serde::Serialize>(stats: &T) -> BTreeMap<String, f64> {
    let mut out = BTreeMap::new();
    if let Ok(serde_json::Value::Object(m)) = serde_json::to_value(stats) {
        for (k, v) in m {
            if let Some(x) = v.as_f64() {
                out.insert(k, x);
            }
        }
    }
    out
}

/// A fusion of anonymous tracks and recognised faces. Calls may interleave in any order of stamps
/// within the history window; `people` reports the latest tracker output with names.
///
/// The runtime holds every method as a `Box<dyn IdentityFusion>`: the inputs only some methods
/// use (odometry, image pairs, depth images, an operator's labels) have default methods that
/// ignore them, so the runtime hands every method everything and each takes what it needs.
pub trait IdentityFusion {
    /// One tracker output: every track at `stamp`.
    fn on_tracks(&mut self, stamp: Stamp, tracks: &[Track]);
    /// The faces recognised in one image taken at `stamp` (possibly none).
    fn on_faces(&mut self, stamp: Stamp, faces: &[FaceObservation], camera: &CameraGeometry);
    /// The people of the latest tracker output, named where known.
    fn people(&self) -> Vec<IdentifiedPerson>;
    /// The people as of `now` (methods whose output ages without a tracker override it).
    fn people_at(&self, now: Stamp) -> Vec<IdentifiedPerson> {
        let _ = now;
        self.people()
    }
    /// Whether the method reads the anonymous tracker's output (the face + depth baseline
    /// does not, and then no tracker runs).
    fn uses_tracker(&self) -> bool {
        true
    }
    /// A laser scan arrived at `stamp` (before the tracker's output of it).
    fn on_scan(&mut self, stamp: Stamp) {
        let _ = stamp;
    }
    /// The robot's odometry pose, for the next tracker output.
    fn on_odometry(&mut self, pose: Pose2D) {
        let _ = pose;
    }
    /// A depth image aligned to the colour camera.
    fn on_depth(&mut self, depth: &DepthImage) {
        let _ = depth;
    }
    /// Whether [`Self::on_images`] wants the colour and depth images of each stamp (pairing
    /// them costs a copy, so the runtime does it only when asked).
    fn wants_images(&self) -> bool {
        false
    }
    /// The colour and the depth image of one stamp. An image the method cannot use is an error
    /// (counted by the method); the runtime goes on.
    fn on_images(
        &mut self,
        rgb: &RgbImage,
        depth: &DepthImage,
        camera: &CameraGeometry,
    ) -> Result<(), InputError> {
        let _ = (rgb, depth, camera);
        Ok(())
    }
    /// Whether the method waits for an operator to name the people it tracks (now).
    fn wants_labels(&self) -> bool {
        false
    }
    /// The operator's labels: people at base-frame positions `(name, x, y)`.
    fn label(&mut self, people: &[(String, f64, f64)]) {
        let _ = people;
    }
    /// What the method did, as named counters (for reports).
    fn stats(&self) -> BTreeMap<String, f64> {
        BTreeMap::new()
    }
    /// The method itself, for diagnostics that read its internals (downcast to its type).
    fn as_any(&self) -> Option<&dyn std::any::Any> {
        None
    }
    /// Entries held in each of the method's collections, by name: what a long run must keep
    /// bounded (the soak test watches these).
    fn held(&self) -> BTreeMap<String, usize> {
        BTreeMap::new()
    }
}
