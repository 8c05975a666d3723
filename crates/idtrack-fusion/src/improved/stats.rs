//! The counters of [`crate::ImprovedFusion`]: what it did with its input.

use serde::{Deserialize, Serialize};

/// What the improved fusion did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct ImprovedStats {
    pub face_steps: usize,
    pub known_faces: usize,
    /// Faces assigned to a track.
    pub assigned_faces: usize,
    /// Faces with no track inside their gate.
    pub unassigned_faces: usize,
    /// Of those, faces assigned later to a track confirmed after them (`pending_face_s`).
    pub late_assigned_faces: usize,
    /// Pairs inside the heading gate rejected by the face-size check.
    pub rejected_by_size: usize,
    /// Pairs rejected because the track's head was hidden behind a nearer track.
    pub rejected_by_occlusion: usize,
    /// Identities carried from a lost track to a new one.
    pub handovers: usize,
    /// Guesses by elimination made (a name put on a track that held none).
    pub guesses: usize,
    /// Close encounters of two tracks (possible identity swaps in the tracker).
    pub encounters: usize,
    /// Encounters whose motion showed the ids kept (doubt ended without a face).
    pub encounters_kept_by_motion: usize,
    /// Encounters whose motion showed the ids swapped (evidence exchanged).
    pub encounters_swapped_by_motion: usize,
    /// Colour + depth image pairs used for the appearance cue.
    pub appearance_images: usize,
    /// Image pairs that could not be used (sizes, stamps, no camera info), skipped.
    pub appearance_bad_images: usize,
    /// Track appearances measured.
    pub appearance_descriptors: usize,
    /// Tracks in view without one (too few pixels at the track's depth: hidden, or not a person).
    pub appearance_no_descriptor: usize,
    /// Images a name's appearance was learnt from.
    pub appearance_learnt: usize,
    /// Images in which a track's appearance matched a free name (evidence added).
    pub appearance_matches: usize,
    /// Tracks that became named by appearance (their evidence for a name reached `min_evidence`).
    pub appearance_namings: usize,
    /// Encounter doubts ended by appearance: names as they were, names exchanged.
    pub appearance_doubt_kept: usize,
    pub appearance_doubt_swapped: usize,
    /// Holders renamed by evidence whose "seen apart" marks were withdrawn
    /// (`elimination_apart_revoke`).
    pub apart_revoked: usize,
}
