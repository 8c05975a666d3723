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
//! * [`FollowController`] (pure) and [`FollowingRobot`] (the [`idtrack_core::Controller`] adapter).
//!
//! Faces are matched to the tracks *at the face's stamp* ([`TrackHistory`]), in the camera's frame
//! ([`CameraGeometry`]).

pub mod appearance;
pub mod baselines;
pub mod follow;
pub mod geometry;
pub mod history;
pub mod improved;
pub mod robot;
pub mod snnts;

pub use appearance::{
    AppearanceConfig, AppearanceDescriptor, AppearanceMean, NoDescriptor, RegionColour,
};
pub use baselines::{FaceDepth, FaceDepthConfig, FaceDepthStats, FirstFrameConfig, FirstFrameIds};
pub use follow::{FollowConfig, FollowController, FollowMode, Obstacles, SearchPhase};
pub use geometry::CameraGeometry;
pub use history::TrackHistory;
pub use improved::{ImprovedConfig, ImprovedFusion, ImprovedStats};
pub use robot::{closest_return_m, FollowingRobot, Perception};
pub use snnts::{Snnts, SnntsConfig, SnntsStats};

use idtrack_core::{FaceObservation, IdentifiedPerson, Stamp, Track};
use std::collections::HashMap;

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

/// A fusion of anonymous tracks and recognised faces. Calls may interleave in any order of stamps
/// within the history window; `people` reports the latest tracker output with names.
pub trait IdentityFusion {
    /// One tracker output: every track at `stamp`.
    fn on_tracks(&mut self, stamp: Stamp, tracks: &[Track]);
    /// The faces recognised in one image taken at `stamp` (possibly none).
    fn on_faces(&mut self, stamp: Stamp, faces: &[FaceObservation], camera: &CameraGeometry);
    /// The people of the latest tracker output, named where known.
    fn people(&self) -> Vec<IdentifiedPerson>;
}
