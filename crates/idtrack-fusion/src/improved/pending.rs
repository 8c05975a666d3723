//! Faces before their track (`pending_face_s`): a recognised face that no confirmed track takes
//! waits, and is offered to the tracks confirmed later, at their states at the face's stamp.
//!
//! The tracker confirms a track only after several detections, so without this the first face of
//! someone who has just come into view would be lost. Evidence still goes to confirmed tracks
//! only (a tentative track may be clutter): the face waits for its track instead. A face waits at
//! most `pending_face_s`, never longer than `history_s` (the tracks' states at its stamp must
//! still be known), and is offered only to tracks that became usable since the last output.

use super::ImprovedFusion;
use crate::geometry::CameraGeometry;
use idtrack_core::{FaceObservation, Stamp, Track};

/// Recognised faces of one image that no confirmed track took (see `pending_face_s`).
#[derive(Debug, Clone)]
pub(super) struct PendingFaces {
    stamp: Stamp,
    faces: Vec<FaceObservation>,
    camera: CameraGeometry,
}

impl ImprovedFusion {
    /// The faces of one image that no confirmed track took (`taken[i]` false) wait for a
    /// tentative track to be confirmed.
    pub(super) fn keep_unassigned(
        &mut self,
        stamp: Stamp,
        known: &[&FaceObservation],
        taken: &[bool],
        camera: &CameraGeometry,
    ) {
        let assigned = taken.iter().filter(|a| **a).count();
        if self.cfg.require_confirmed && self.cfg.pending_face_s > 0.0 && assigned < known.len() {
            let left: Vec<FaceObservation> = known
                .iter()
                .zip(taken)
                .filter(|(_, a)| !**a)
                .map(|(f, _)| (*f).clone())
                .collect();
            self.pending.push(PendingFaces {
                stamp,
                faces: left,
                camera: *camera,
            });
        }
    }

    /// Faces that no confirmed track took (`pending_face_s`), offered to the tracks confirmed in
    /// this tracker output, at their states at each face's stamp.
    pub(super) fn late_faces(&mut self, stamp: Stamp, before: &[Track], latest: &[Track]) {
        let keep = self.cfg.pending_face_s.min(self.cfg.history_s);
        self.pending.retain(|p| stamp.secs_since(p.stamp) <= keep);
        let new: Vec<u64> = latest
            .iter()
            .filter(|t| self.usable(t))
            .filter(|t| !before.iter().any(|b| b.id == t.id && self.usable(b)))
            .map(|t| t.id)
            .collect();
        if new.is_empty() || self.pending.is_empty() {
            return;
        }
        let mut pending = std::mem::take(&mut self.pending);
        for p in &mut pending {
            let tracks: Vec<Track> = self
                .history
                .tracks_at(p.stamp)
                .into_iter()
                .filter(|t| new.contains(&t.id))
                .collect();
            if tracks.is_empty() {
                continue;
            }
            let faces: Vec<&FaceObservation> = p.faces.iter().collect();
            let taken = self.assign_faces(p.stamp, &faces, &p.camera, &tracks);
            self.stats.late_assigned_faces += taken.iter().filter(|a| **a).count();
            let mut i = 0;
            p.faces.retain(|_| {
                i += 1;
                !taken[i - 1]
            });
        }
        pending.retain(|p| !p.faces.is_empty());
        self.pending = pending;
    }
}
