//! An improved track/face fusion, scored beside the paper's SNNTS ([`crate::Snnts`]).
//!
//! Each change addresses one weakness of SNNTS; the experiment report measures what each moves:
//!
//! 1. **Assignment, not per-track argmin.** Within one image a face names at most one track and a
//!    track takes at most one face: a minimum-cost assignment (SciPy's `linear_sum_assignment`, via
//!    `lsap`) over gated pairs. With SNNTS two people side by side can both take the one visible face.
//! 2. **Distance-dependent gate.** The angular gate is `atan(lateral_tolerance / range)` clamped to
//!    `[min_gate_deg, max_gate_deg]`: at 1 m a person spans ~20 degrees, at 6 m ~4, so the paper's
//!    fixed 15 degrees is too tight up close and far too loose at range.
//! 3. **Range from the face size.** A face box `h` pixels tall is at about `f_y * face_size / h`
//!    metres; pairs whose track range disagrees by more than a factor `face_size_tolerance` are
//!    rejected, and the log-ratio enters the cost. This separates two people at the same heading.
//! 4. **Occlusion.** A track whose head is hidden behind a nearer track at the same heading cannot be
//!    the owner of a face seen there.
//! 5. **Evidence instead of last-writer-wins.** Each track holds a score per name. An assigned face
//!    adds to its name's score and scales down the track's other names and that name on every other
//!    track (`exclusion`): a face of A at one place is evidence that A is not elsewhere. Scores
//!    decay with a half-life, so stale evidence yields to new. One misrecognition no longer renames a
//!    track; two consistent faces do.
//! 6. **Unique names.** Names are given to tracks by a maximum-evidence assignment, so two tracks never
//!    carry the same name, and each name has a confidence (its score against the runner-up).
//! 7. **Re-identification.** When a named track ends, its evidence is kept for `handover_max_gap_s`;
//!    a track that starts (or started shortly before) within a velocity-grown radius of the lost
//!    track's predicted position inherits it. The tracker losing someone in a crowd no longer loses
//!    the name until the next face.
//! 8. **Elimination.** A person recognised earlier in the session whose name no track holds now is
//!    most likely one of the tracks that hold no name (their track was lost beyond the handover,
//!    or their evidence was worn down by other people's faces). Those names go to the unnamed
//!    tracks as *guesses* with a low confidence (`elimination_confidence`, below the follower's
//!    threshold: it will not follow a guess, but it looks at that person first), by the tracks'
//!    weak evidence and by where each name was last seen; a guess stays on its track while it is
//!    still free (no hopping between tracks). SNNTS does the same by accident (the last face
//!    near a track names it); here it is explicit and scored by its confidence. Elimination
//!    assumes the person is still among the tracks, which holds only for a while: a name is
//!    guessed onto a track only if a track held it at most `elimination_max_unheld_s` ago
//!    (Exp 5, 6 seeds: without the limit 45 % of the guesses' scans were wrong, most of them
//!    names last held more than 20 s before put on clutter or on another person whose name was
//!    lost too; the wrong guesses made 80 % of that experiment's position error). Nor is a
//!    name guessed onto a track that was seen, detected, farther than `swap_radius_m` from a
//!    track holding that name by evidence (`elimination_apart`): one person is on one track at
//!    a time, so a bystander the tracker followed all along is not the person who just left.
//!    A holder later renamed by faces was not that person, and its marks are withdrawn
//!    (`elimination_apart_revoke`).
//! 9. **Close encounters.** Where two people meet (tracks closer than `swap_radius_m`) the
//!    anonymous tracker may swap their ids, and the names swap with them. Seen in Exp 5: three
//!    people meet beside the robot, Obama's name moves to Kit's track with full confidence and the
//!    robot follows Kit for 13 s. So at the start of an encounter the pair exchanges `swap_mix` of
//!    its evidence (one face can then flip the names back), and when the two part their motion
//!    is checked: each track against where its velocity at the start would have taken it. If
//!    the ids kept explain it, nothing happens (people walking past each other cost nothing); if
//!    swapped ids explain it, the evidence is exchanged; then, and when motion cannot tell,
//!    both names are reported with at most `swap_confidence`, below the follower's
//!    threshold, until a face is assigned to one of the two: the follower stops driving and looks
//!    at the target's track (the search), which brings a face into view. Measured (measured face
//!    model, Hungarian tracker association, Exp 5 seeds 1-3): target-correct 86.4/96.4/96.5 % ->
//!    96.5/96.4/93.5 %, MOTA 90.4/87.5/89.4 -> 91.8/89.5/90.4, following at the end unchanged
//!    (seeds 1 and 3); putting the names in doubt for the whole encounter instead cost 5-10 MOTA
//!    points in closed loop (the robot stopped at every meeting).
//! 10. **Faces before their track.** The tracker confirms a track only after several
//!     detections, so the first face of someone who has just come into view (of everyone, at
//!     start-up) was recognised before there was a track to name, and was lost. Such a face now
//!     waits `pending_face_s` and is assigned to a track confirmed meanwhile, at its state at
//!     the face's stamp (Exp 2, seeds 1 and 5: Biden named at 0.2 s instead of 8 s).
//! 12. **Appearance** (`appearance`, off by default; the paper's own suggestion: clothing
//!     colour; measured in docs/experiments.md, "Appearance cue (change 12)"). The colour of
//!     each track's shirt and trousers is measured in every colour image, at the track's depth
//!     ([`crate::appearance`]). While a face confidently names a track (a face was assigned to
//!     that track, its name's confidence is at least `appearance_learn_min_confidence`, it is not
//!     in doubt and no other track is within `swap_radius_m`), the name's appearance is learnt
//!     from it. A track that holds no name by evidence (someone who comes back from behind the
//!     screens, or whose track was lost) is compared with every learnt name: if its recent
//!     appearance is within `appearance_max_distance` of one name and at least
//!     `appearance_margin` nearer to it than to any other, and that name is free (no track holds
//!     it by evidence, and this track was not seen apart from its holder), each such image adds
//!     `appearance_evidence` for it, up to `appearance_max_evidence` (one face is worth more, so
//!     a face always overrides the colour). And (`appearance_settles_doubt`) a pair in doubt
//!     after a close encounter is settled by the two tracks' appearances once they are apart,
//!     when both names' appearances are learnt: names kept, or exchanged.

use crate::appearance::{extract, AppearanceConfig, AppearanceDescriptor, AppearanceMean};
use crate::geometry::{head_height, CameraGeometry};
use crate::history::TrackHistory;
use crate::snnts::{non_negative, positive};
use crate::IdentityFusion;
use idtrack_core::{
    wrap_angle, DepthImage, FaceObservation, IdentifiedPerson, InputError, Pose2D, RgbImage, Stamp,
    Track,
};
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BTreeSet, HashMap};

/// Parameters of [`ImprovedFusion`]. The paper has none of these; defaults are ours, chosen from
/// body sizes and the simulator experiments (see docs/experiments.md).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ImprovedConfig {
    /// One face per track and one track per face (change 1). Off: the paper's per-track argmin.
    pub assignment: bool,
    /// Names unique among tracks (change 6). Off: each track takes its own best name.
    pub unique_names: bool,
    /// Lateral distance at which a face still belongs to a track (half a shoulder width plus
    /// tracker error), metres.
    pub lateral_tolerance_m: f64,
    pub min_gate_deg: f64,
    pub max_gate_deg: f64,
    /// Use the face box height as a range cue.
    pub use_face_size: bool,
    /// Height of a face box in the world, metres (chin to brow, as detectors draw it).
    pub face_size_m: f64,
    /// Largest ratio between the range from the face size and the track's range.
    pub face_size_tolerance: f64,
    /// Weight of the range term against the heading term in the cost.
    pub face_size_weight: f64,
    /// Reject faces for tracks hidden behind a nearer track.
    pub occlusion_check: bool,
    /// Half width of a head, metres (for the occlusion check).
    pub head_half_width_m: f64,
    /// Evidence one assigned face adds.
    pub evidence_per_face: f64,
    /// Factor by which a face of name N scales down N on other tracks and other names on its track.
    pub exclusion: f64,
    /// Half-life of evidence, seconds.
    pub evidence_half_life_s: f64,
    /// Evidence is capped here so that a long-held name can still be corrected.
    pub max_evidence: f64,
    /// Least evidence for a track to be named.
    pub min_evidence: f64,
    /// Evidence-equivalent of doubt in the confidence `e / (e + e_rival + prior)`.
    pub confidence_prior: f64,
    /// How long a lost track's identity waits for a successor, seconds.
    pub handover_max_gap_s: f64,
    /// Handover radius at zero gap, metres.
    pub handover_radius_m: f64,
    /// Speed by which the handover radius grows with the gap, m/s.
    pub handover_speed_mps: f64,
    pub handover_max_radius_m: f64,
    /// Share of the evidence a successor inherits.
    pub handover_keep: f64,
    /// Give the names seen this session that no track holds to the unnamed tracks, as guesses.
    pub elimination: bool,
    /// Confidence reported with a guess (keep it below the follower's `min_name_confidence`).
    pub elimination_confidence: f64,
    /// Evidence a name must have gathered in the session to be guessed.
    pub elimination_min_session_evidence: f64,
    /// Half-life of the session memory of names, seconds (people leave for good eventually).
    pub elimination_half_life_s: f64,
    /// A name is guessed onto a new track only if some track held it by its faces' evidence (or
    /// a face of it was assigned) at most this long ago, seconds. Elimination assumes the person
    /// is still among the tracks; someone not held for longer may have walked out of the
    /// sensors' reach (at 1 m/s, 30 s is several laps of the 8 m room), and the only unnamed
    /// tracks left are then other people whose names are also lost, or clutter. Measured in Exp 5
    /// (6 seeds, before this limit): guesses of a name held less than 5 s before were right in
    /// 90 % of their scans, 10-20 s before 60 %, 20-40 s 44 %, more than 40 s 28 % (the rest on
    /// another person or on a track with nobody there). 20 s cut Exp 5's incorrect frames as well
    /// (21.6 -> 7.7 %) but dropped two right guesses of names held 25 and 28 s before (Exp 2
    /// strict MOTA -2.3, exp5_crossing MOTA -1.3); 30 s keeps those (21.6 -> 8.1 %, nothing else
    /// worse by more than 0.3 points; docs/experiments.md). A stale name still takes part in the
    /// assignment of guesses, it is only not reported (so it cannot pass its track to a recent
    /// name), and a guess already made stays on its track while the name is free, however long
    /// ago it was held. `f64::INFINITY`: no limit.
    pub elimination_max_unheld_s: f64,
    /// A track that was seen apart from the holder of a name cannot be that person: one person
    /// is on one track at a time. When a detected track holds a name by evidence, every other
    /// track farther than `swap_radius_m` from it (too far for the anonymous tracker to have
    /// swapped the two) is marked as not that person, and that name is never guessed onto it; a
    /// track that comes within `swap_radius_m` of the holder loses the mark (it may have taken
    /// over the person in a swap). Without it, when a named person walked out of the tracker's
    /// reach their name was guessed onto a bystander the tracker had followed all along (Exp 3
    /// with the screens, seed 4 at 29-38 s: the target's name on Biden's track, whose face was
    /// never recognised; the robot held its search on him for 8 s while the target stood
    /// behind it).
    pub elimination_apart: bool,
    /// A mark of `elimination_apart` is only as good as its holder: when a track that held a
    /// name is still tracked but is now named otherwise by evidence (faces showed it was someone
    /// else), the marks it made for that name are withdrawn. Without it, a holder carrying the
    /// name wrongly after a swap marks the real person's track, and when a face later corrects
    /// the holder the name cannot be guessed back where it belongs (`exp5_crossing` seed 1,
    /// 26-31 s: Obama's name on Biden's track marked Obama's own track; Obama walked unnamed
    /// from 31 s to 87 s while the robot searched; target-correct 47.6 % -> 92.8 % with this).
    /// A holder whose track ends, or whose name merely fades, keeps its marks: that person may
    /// well have left.
    pub elimination_apart_revoke: bool,
    /// Two tracks closer than this may have swapped identities in the tracker (people meeting or
    /// crossing: the anonymous tracker's association is ambiguous there), metres. At the start of
    /// such an encounter `swap_mix` of each track's evidence moves to the other. When the two
    /// part, their motion is checked (`swap_motion_margin_m`); unless it shows the ids kept, the
    /// names of both are reported with at most `swap_confidence` until a face is assigned to one
    /// of the pair (a follower then looks instead of driving after a possibly wrong person).
    /// 0.8 m: two shoulder widths, where a tracker with a 1 m gate confuses people walking past
    /// each other (Exp 5 swapped at about 0.5 m). 0 = off.
    pub swap_radius_m: f64,
    /// Share of evidence exchanged between the two tracks of an encounter (0 = none, 0.5 = the
    /// two become indistinguishable). 0.3 keeps the names but lets one face flip them back.
    pub swap_mix: f64,
    /// Highest confidence reported for a name while its track is in doubt (keep it below the
    /// follower's `min_name_confidence`, 0.4).
    pub swap_confidence: f64,
    /// Motion consistency: when the pair parts, each track's position is compared with where its
    /// velocity at the start of the encounter would have taken it. If keeping the ids explains
    /// the motion better than swapping them by this margin (summed over both, metres), the doubt
    /// ends without a face; if swapping explains it better by the margin, the pair's evidence is
    /// exchanged (the tracker swapped them) and the doubt stays until a face.
    pub swap_motion_margin_m: f64,
    /// Encounters longer than this are left to faces (constant velocity says little), seconds.
    pub swap_motion_max_s: f64,
    /// A recognised face that no confirmed track takes is kept this long, seconds, and assigned
    /// to a track confirmed later, at that track's state at the face's stamp. The tracker confirms
    /// a track only after several detections, so the first face of someone who has just appeared
    /// (everyone, at start-up) came before there was a track to name, and was lost: in Exp 2
    /// (seeds 1 and 5) Biden's face was recognised at t = 0 and he stayed unnamed until his next
    /// recognised face, 8 s later. Evidence still goes to confirmed tracks only (a tentative track
    /// may be clutter); a face waits for its track instead. At most `history_s` (the track
    /// states at the face's stamp must still be known). 0 = off.
    pub pending_face_s: f64,
    /// Clothing colour as a cue where no face is (change 12; [`crate::appearance`]). Needs the
    /// colour and depth images ([`ImprovedFusion::on_images`]). Measured in docs/experiments.md
    /// ("Appearance cue"), where the choice of default is justified.
    pub appearance: bool,
    /// How the colour regions are cut out of the images.
    pub appearance_regions: AppearanceConfig,
    /// A name's appearance is learnt from a track only while the name's confidence is at least
    /// this (well above the follower's 0.4: a doubtful name would teach the wrong colours).
    pub appearance_learn_min_confidence: f64,
    /// Images a name's appearance must be learnt from before it is used (30: one second of
    /// views at the camera's 30 Hz, several body poses).
    pub appearance_min_name_images: usize,
    /// Images of a track its recent appearance is taken from, and the fewest before it is
    /// compared (10: a third of a second; the mean of 10 images of one person varies as little
    /// as single images, docs/experiments.md).
    pub appearance_track_images: usize,
    /// A name's appearance is an exponential mean over this many images once it has them (a
    /// long session follows slow changes).
    pub appearance_name_images: usize,
    /// Largest distance ([`AppearanceDescriptor::distance`], in units of one person's spread)
    /// from a track's appearance to a name's for the track to be that person. Chosen from the
    /// measured distances (docs/experiments.md, "Appearance cue"; means of 10 images, people at
    /// their true positions, 6 scenarios x 6 seeds): one person 99 % below 0.54, largest 3.8;
    /// the only different people below 2.6 are Exp 4's grey and black shirts (0.9), whom
    /// `appearance_margin` keeps from deciding between each other.
    pub appearance_max_distance: f64,
    /// The nearest name must be at least this much nearer than the second nearest (people
    /// dressed alike are told apart by faces only).
    pub appearance_margin: f64,
    /// Evidence one matching image adds (a face adds `evidence_per_face`, 1).
    pub appearance_evidence: f64,
    /// Appearance adds evidence only up to this (below one face's worth).
    pub appearance_max_evidence: f64,
    /// With `appearance`: a pair of tracks in doubt after an encounter is settled by their
    /// appearances once apart, when both names' appearances are learnt and the two tracks match
    /// them (as they are, or exchanged) by `appearance_margin`. Without it only a face does.
    pub appearance_settles_doubt: bool,
    pub history_s: f64,
    pub max_extrapolation_s: f64,
    pub require_confirmed: bool,
}

impl Default for ImprovedConfig {
    fn default() -> Self {
        ImprovedConfig {
            assignment: true,
            unique_names: true,
            lateral_tolerance_m: 0.4,
            min_gate_deg: 4.0,
            max_gate_deg: 20.0,
            use_face_size: true,
            face_size_m: 0.2,
            face_size_tolerance: 2.0,
            face_size_weight: 0.5,
            occlusion_check: true,
            head_half_width_m: 0.12,
            evidence_per_face: 1.0,
            exclusion: 0.5,
            evidence_half_life_s: 60.0,
            max_evidence: 8.0,
            min_evidence: 0.3,
            confidence_prior: 0.3,
            handover_max_gap_s: 4.0,
            handover_radius_m: 0.6,
            handover_speed_mps: 0.8,
            handover_max_radius_m: 2.0,
            handover_keep: 0.8,
            elimination: true,
            elimination_confidence: 0.2,
            elimination_min_session_evidence: 1.5,
            elimination_half_life_s: 300.0,
            elimination_max_unheld_s: 30.0,
            elimination_apart: true,
            elimination_apart_revoke: true,
            swap_radius_m: 0.8,
            swap_mix: 0.3,
            swap_confidence: 0.3,
            swap_motion_margin_m: 0.3,
            swap_motion_max_s: 3.0,
            pending_face_s: 2.0,
            appearance: false,
            appearance_regions: AppearanceConfig::default(),
            appearance_learn_min_confidence: 0.6,
            appearance_min_name_images: 30,
            appearance_track_images: 10,
            appearance_name_images: 300,
            appearance_max_distance: 3.0,
            appearance_margin: 2.0,
            appearance_evidence: 0.05,
            appearance_max_evidence: 0.8,
            appearance_settles_doubt: true,
            history_s: 2.0,
            max_extrapolation_s: 0.3,
            require_confirmed: true,
        }
    }
}

impl ImprovedConfig {
    pub fn validate(&self) -> Result<(), InputError> {
        let src = "improved fusion config";
        for (f, v) in [
            ("lateral_tolerance_m", self.lateral_tolerance_m),
            ("min_gate_deg", self.min_gate_deg),
            ("max_gate_deg", self.max_gate_deg),
            ("face_size_m", self.face_size_m),
            ("face_size_weight", self.face_size_weight),
            ("head_half_width_m", self.head_half_width_m),
            ("evidence_per_face", self.evidence_per_face),
            ("evidence_half_life_s", self.evidence_half_life_s),
            ("max_evidence", self.max_evidence),
            ("min_evidence", self.min_evidence),
            ("confidence_prior", self.confidence_prior),
            ("handover_max_gap_s", self.handover_max_gap_s),
            ("handover_radius_m", self.handover_radius_m),
            ("handover_max_radius_m", self.handover_max_radius_m),
            ("history_s", self.history_s),
            (
                "elimination_min_session_evidence",
                self.elimination_min_session_evidence,
            ),
            ("elimination_half_life_s", self.elimination_half_life_s),
            ("swap_motion_margin_m", self.swap_motion_margin_m),
            ("swap_motion_max_s", self.swap_motion_max_s),
        ] {
            positive(src, f, v)?;
        }
        if self.max_gate_deg < self.min_gate_deg {
            return Err(InputError::bad_field(
                src,
                "max_gate_deg",
                "must be >= min_gate_deg",
            ));
        }
        if !(self.face_size_tolerance.is_finite() && self.face_size_tolerance > 1.0) {
            return Err(InputError::bad_field(
                src,
                "face_size_tolerance",
                format!("must be > 1, got {}", self.face_size_tolerance),
            ));
        }
        if self.elimination_max_unheld_s.is_nan() || self.elimination_max_unheld_s <= 0.0 {
            return Err(InputError::bad_field(
                src,
                "elimination_max_unheld_s",
                format!(
                    "must be > 0 (infinite = no limit), got {}",
                    self.elimination_max_unheld_s
                ),
            ));
        }
        if !(self.pending_face_s.is_finite()
            && (0.0..=self.history_s).contains(&self.pending_face_s))
        {
            return Err(InputError::bad_field(
                src,
                "pending_face_s",
                format!(
                    "must be in [0, history_s = {}] (0 = off), got {}",
                    self.history_s, self.pending_face_s
                ),
            ));
        }
        if !(self.swap_radius_m.is_finite() && self.swap_radius_m >= 0.0) {
            return Err(InputError::bad_field(
                src,
                "swap_radius_m",
                format!("must be >= 0 (0 = off), got {}", self.swap_radius_m),
            ));
        }
        if !(0.0..=0.5).contains(&self.swap_mix) {
            return Err(InputError::bad_field(
                src,
                "swap_mix",
                format!("must be in [0, 0.5], got {}", self.swap_mix),
            ));
        }
        self.appearance_regions
            .validate()
            .map_err(|e| InputError::bad_field(src, "appearance_regions", e.to_string()))?;
        for (f, v) in [
            ("appearance_max_distance", self.appearance_max_distance),
            ("appearance_evidence", self.appearance_evidence),
            ("appearance_max_evidence", self.appearance_max_evidence),
        ] {
            positive(src, f, v)?;
        }
        non_negative(src, "appearance_margin", self.appearance_margin)?;
        for (f, v) in [
            (
                "appearance_min_name_images",
                self.appearance_min_name_images,
            ),
            ("appearance_track_images", self.appearance_track_images),
            ("appearance_name_images", self.appearance_name_images),
        ] {
            if v == 0 {
                return Err(InputError::bad_field(src, f, "must be >= 1"));
            }
        }
        for (f, v) in [
            (
                "appearance_learn_min_confidence",
                self.appearance_learn_min_confidence,
            ),
            ("exclusion", self.exclusion),
            ("handover_keep", self.handover_keep),
            ("elimination_confidence", self.elimination_confidence),
            ("swap_confidence", self.swap_confidence),
        ] {
            if !(0.0..=1.0).contains(&v) {
                return Err(InputError::bad_field(
                    src,
                    f,
                    format!("must be in [0, 1], got {v}"),
                ));
            }
        }
        Ok(())
    }
}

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
    /// Colour + depth image pairs used for appearance (change 12).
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

type Evidence = BTreeMap<String, f64>;

/// What the session remembers of a name: how much evidence it gathered, and where and when a
/// track last held it by evidence (or a face of it was assigned), in the odometry frame (the
/// base frame moves with the robot; see [`ImprovedFusion::set_odometry`]).
#[derive(Debug, Clone)]
struct SeenName {
    evidence: f64,
    x: f64,
    y: f64,
    held: Stamp,
}

/// Recognised faces of one image that no confirmed track took (see `pending_face_s`).
#[derive(Debug, Clone)]
struct PendingFaces {
    stamp: Stamp,
    faces: Vec<FaceObservation>,
    camera: CameraGeometry,
}

#[derive(Debug, Clone)]
struct Lost {
    evidence: Evidence,
    last: Track,
    stamp: Stamp,
}

/// The improved fusion. Same inputs and output as [`crate::Snnts`].
#[derive(Debug, Clone)]
pub struct ImprovedFusion {
    cfg: ImprovedConfig,
    history: TrackHistory,
    evidence: HashMap<u64, Evidence>,
    first_seen: HashMap<u64, Stamp>,
    lost: Vec<Lost>,
    labels: HashMap<u64, (String, f64)>,
    /// Names recognised this session (for elimination).
    session: BTreeMap<String, SeenName>,
    /// The guess each track holds (kept while it stays free).
    guesses: HashMap<u64, String>,
    /// Per track: names it cannot carry, having been seen apart from their holder
    /// (`elimination_apart`), each with the holder tracks that saw it apart.
    apart: HashMap<u64, BTreeMap<String, BTreeSet<u64>>>,
    /// The names held by evidence at the last `note_apart` (holder track -> name), to notice a
    /// holder renamed (`elimination_apart_revoke`).
    apart_holders: HashMap<u64, String>,
    /// Pairs of tracks (smaller id first) in a close encounter now.
    close: Vec<(u64, u64)>,
    /// Where an encounter started: both tracks (smaller id first) and the stamp.
    encounter_start: HashMap<(u64, u64), (Track, Track, Stamp)>,
    /// Tracks whose identity may have swapped with their partner's (an encounter that motion did
    /// not settle), until a face settles it.
    doubt: HashMap<u64, u64>,
    /// Faces waiting for a track to be confirmed.
    pending: Vec<PendingFaces>,
    /// Per name: its learnt appearance (change 12).
    name_looks: BTreeMap<String, AppearanceMean>,
    /// Per track: its recent appearance.
    track_looks: HashMap<u64, AppearanceMean>,
    /// Tracks a face was assigned to (the only ones a name's appearance is learnt from).
    face_named: std::collections::HashSet<u64>,
    last_decay: Option<Stamp>,
    /// The robot's odometry pose (see [`ImprovedFusion::set_odometry`]).
    odom: Pose2D,
    pub stats: ImprovedStats,
}

impl ImprovedFusion {
    pub fn new(cfg: ImprovedConfig) -> Result<Self, InputError> {
        cfg.validate()?;
        Ok(ImprovedFusion {
            history: TrackHistory::new(cfg.history_s, cfg.max_extrapolation_s),
            cfg,
            evidence: HashMap::new(),
            first_seen: HashMap::new(),
            lost: Vec::new(),
            labels: HashMap::new(),
            session: BTreeMap::new(),
            guesses: HashMap::new(),
            apart: HashMap::new(),
            apart_holders: HashMap::new(),
            close: Vec::new(),
            encounter_start: HashMap::new(),
            doubt: HashMap::new(),
            pending: Vec::new(),
            name_looks: BTreeMap::new(),
            track_looks: HashMap::new(),
            face_named: Default::default(),
            last_decay: None,
            odom: Pose2D::default(),
            stats: ImprovedStats::default(),
        })
    }

    /// The robot's pose in the odometry frame at the next tracker output. The motion check of
    /// close encounters compares where people went in this fixed frame: in the base frame a
    /// robot that turns (following, searching at up to 1.2 rad/s) moves everyone, and the check
    /// said "swapped" or "cannot tell" for pairs that kept their ids (Exp 5 seed 1, 20 s run:
    /// 1 of 3 encounters judged swapped, the target's name then in doubt and the robot stopped
    /// 2.1 m from it). Without odometry the base frame is used (a robot that stands).
    pub fn set_odometry(&mut self, pose: Pose2D) {
        self.odom = pose;
    }

    /// A track in the odometry frame (position and velocity).
    fn in_odom(&self, t: &Track) -> Track {
        let p = self.odom.transform_point(nalgebra::Point2::new(t.x, t.y));
        let (s, c) = self.odom.theta.sin_cos();
        Track {
            x: p.x,
            y: p.y,
            vx: c * t.vx - s * t.vy,
            vy: s * t.vx + c * t.vy,
            ..t.clone()
        }
    }

    pub fn config(&self) -> &ImprovedConfig {
        &self.cfg
    }

    /// The current name and its confidence for a track.
    pub fn label_of(&self, track_id: u64) -> Option<(&str, f64)> {
        self.labels.get(&track_id).map(|(n, c)| (n.as_str(), *c))
    }

    /// The evidence a track holds for a name.
    pub fn evidence_of(&self, track_id: u64, name: &str) -> f64 {
        self.evidence
            .get(&track_id)
            .and_then(|e| e.get(name))
            .copied()
            .unwrap_or(0.0)
    }

    /// What the session remembers of a name (elimination): its session evidence and when a track
    /// last held it. For diagnostics.
    pub fn session_name(&self, name: &str) -> Option<(f64, Stamp)> {
        self.session.get(name).map(|s| (s.evidence, s.held))
    }

    /// Whether a track's name is in doubt after a close encounter (see `swap_radius_m`).
    pub fn in_doubt(&self, track_id: u64) -> bool {
        self.doubt.contains_key(&track_id)
    }

    /// The colour image and the depth image of one stamp (change 12, `appearance`): each
    /// track's appearance at that stamp, learnt for its name or matched against the names'.
    /// Images that cannot be used (different sizes or stamps, a size other than the camera's)
    /// are skipped and counted (`appearance_bad_images`); the error says why. Does nothing
    /// when `appearance` is off.
    pub fn on_images(
        &mut self,
        rgb: &RgbImage,
        depth: &DepthImage,
        camera: &CameraGeometry,
    ) -> Result<(), InputError> {
        if !self.cfg.appearance {
            return Ok(());
        }
        let tracks = self.usable_tracks_at(rgb.stamp);
        let looks = match extract(rgb, depth, camera, &tracks, &self.cfg.appearance_regions) {
            Ok(l) => l,
            Err(e) => {
                self.stats.appearance_bad_images += 1;
                return Err(e);
            }
        };
        self.stats.appearance_images += 1;
        let mut found = Vec::new();
        for (id, l) in looks {
            match l {
                Ok(d) => found.push((id, d)),
                Err(crate::appearance::NoDescriptor::TooFewPixels) => {
                    self.stats.appearance_no_descriptor += 1
                }
                Err(_) => {}
            }
        }
        self.on_appearance(rgb.stamp, &found);
        Ok(())
    }

    /// Tracks' appearances measured in an image taken at `stamp` (see [`Self::on_images`]).
    pub fn on_appearance(&mut self, stamp: Stamp, looks: &[(u64, AppearanceDescriptor)]) {
        if !self.cfg.appearance || looks.is_empty() {
            return;
        }
        let tracks = self.usable_tracks_at(stamp);
        // By evidence (not guesses): who holds which name now.
        let held: HashMap<&str, u64> = self
            .labels
            .iter()
            .filter(|(id, _)| !self.guesses.contains_key(id))
            .map(|(id, (n, _))| (n.as_str(), *id))
            .collect();
        let mut add: Vec<(u64, String)> = Vec::new();
        for (id, d) in looks {
            let Some(t) = tracks.iter().find(|t| t.id == *id) else {
                continue;
            };
            // Beside someone else the regions may mix, and the tracker may swap the two.
            let crowded = tracks
                .iter()
                .any(|o| o.id != t.id && (o.x - t.x).hypot(o.y - t.y) < self.cfg.swap_radius_m);
            if crowded || !d.torso.chroma.iter().all(|c| c.is_finite()) {
                continue;
            }
            self.stats.appearance_descriptors += 1;
            let n = self.cfg.appearance_track_images;
            let look = self
                .track_looks
                .entry(t.id)
                .or_insert_with(|| AppearanceMean::new(n));
            look.add(d);
            let look = *look;
            let own = held
                .iter()
                .find(|(_, h)| **h == t.id)
                .map(|(n, _)| *n)
                .and_then(|n| self.labels.get(&t.id).map(|(_, c)| (n, *c)));
            if let Some((name, conf)) = own {
                let learn = conf >= self.cfg.appearance_learn_min_confidence
                    && self.face_named.contains(&t.id)
                    && !self.in_doubt(t.id)
                    && t.misses == 0;
                if learn {
                    let m = self.cfg.appearance_name_images;
                    self.name_looks
                        .entry(name.to_string())
                        .or_insert_with(|| AppearanceMean::new(m))
                        .add(d);
                    self.stats.appearance_learnt += 1;
                }
                continue;
            }
            if look.samples < n {
                continue;
            }
            let Some(mine) = look.descriptor() else {
                continue;
            };
            let mut ds: Vec<(f64, &String)> = self
                .name_looks
                .iter()
                .filter(|(_, m)| m.samples >= self.cfg.appearance_min_name_images)
                .filter_map(|(nm, m)| Some((mine.distance(&m.descriptor()?), nm)))
                .collect();
            ds.sort_by(|a, b| a.0.total_cmp(&b.0));
            let Some(&(d1, best)) = ds.first() else {
                continue;
            };
            let d2 = ds.get(1).map_or(f64::INFINITY, |x| x.0);
            let apart = self.apart.get(&t.id).is_some_and(|a| a.contains_key(best));
            if d1 <= self.cfg.appearance_max_distance
                && d2 - d1 >= self.cfg.appearance_margin
                && !held.contains_key(best.as_str())
                && !apart
            {
                add.push((t.id, best.clone()));
            }
        }
        for (id, name) in add {
            let e = self
                .evidence
                .entry(id)
                .or_default()
                .entry(name)
                .or_default();
            if *e < self.cfg.appearance_max_evidence {
                let was = *e;
                *e = (*e + self.cfg.appearance_evidence).min(self.cfg.appearance_max_evidence);
                self.stats.appearance_matches += 1;
                if was < self.cfg.min_evidence && *e >= self.cfg.min_evidence {
                    self.stats.appearance_namings += 1;
                }
            }
        }
        if self.cfg.appearance_settles_doubt {
            self.settle_by_appearance();
        }
        self.relabel();
    }

    /// A pair in doubt after an encounter (see `swap_radius_m`), apart again, whose two names
    /// both have a learnt appearance: if the tracks' appearances since they parted match the
    /// names as they are by `appearance_margin` (summed over both), the doubt ends; if they
    /// match the names exchanged, the evidence is exchanged and the doubt ends. Otherwise a face
    /// settles it, as without the cue.
    fn settle_by_appearance(&mut self) {
        let pairs: Vec<(u64, u64)> = self
            .doubt
            .iter()
            .filter(|(a, b)| a < b && !self.close.contains(&(**a, **b)))
            .map(|(a, b)| (*a, *b))
            .collect();
        for (a, b) in pairs {
            let look = |s: &Self, id: u64| {
                s.track_looks
                    .get(&id)
                    .filter(|m| m.samples >= s.cfg.appearance_track_images)
                    .and_then(|m| m.descriptor())
            };
            let name = |s: &Self, id: u64| {
                s.evidence.get(&id).and_then(|e| {
                    e.iter()
                        .filter(|(_, v)| **v >= s.cfg.min_evidence)
                        .max_by(|x, y| x.1.total_cmp(y.1))
                        .map(|(n, _)| n.clone())
                })
            };
            let model = |s: &Self, n: &str| {
                s.name_looks
                    .get(n)
                    .filter(|m| m.samples >= s.cfg.appearance_min_name_images)
                    .and_then(|m| m.descriptor())
            };
            let (Some(la), Some(lb), Some(na), Some(nb)) =
                (look(self, a), look(self, b), name(self, a), name(self, b))
            else {
                continue;
            };
            let (Some(ma), Some(mb)) = (model(self, &na), model(self, &nb)) else {
                continue;
            };
            if na == nb {
                continue;
            }
            let kept = [la.distance(&ma), lb.distance(&mb)];
            let swapped = [la.distance(&mb), lb.distance(&ma)];
            let max = self.cfg.appearance_max_distance;
            let m = self.cfg.appearance_margin;
            let fits = |d: [f64; 2]| d[0] <= max && d[1] <= max;
            if fits(kept) && kept[0] + kept[1] + m <= swapped[0] + swapped[1] {
                self.stats.appearance_doubt_kept += 1;
            } else if fits(swapped) && swapped[0] + swapped[1] + m <= kept[0] + kept[1] {
                self.stats.appearance_doubt_swapped += 1;
                self.exchange_evidence(a, b);
            } else {
                continue;
            }
            self.doubt.remove(&a);
            self.doubt.remove(&b);
        }
    }

    /// The learnt appearance of a name and how many images it was learnt from (change 12).
    pub fn name_appearance(&self, name: &str) -> Option<(AppearanceDescriptor, usize)> {
        let m = self.name_looks.get(name)?;
        Some((m.descriptor()?, m.samples))
    }

    /// Close encounters (see `swap_radius_m`): mix the evidence of a pair when it comes close;
    /// when it parts, check the motion. Tracks that are gone leave the doubt table.
    fn encounters(&mut self, stamp: Stamp, tracks: &[Track]) {
        let r = self.cfg.swap_radius_m;
        let usable: Vec<&Track> = tracks.iter().filter(|t| self.usable(t)).collect();
        let mut close = Vec::new();
        if r > 0.0 {
            for (i, a) in usable.iter().enumerate() {
                for b in &usable[i + 1..] {
                    if (a.x - b.x).hypot(a.y - b.y) < r {
                        close.push((a.id.min(b.id), a.id.max(b.id)));
                    }
                }
            }
        }
        let named = |s: &Self, id: u64| {
            s.evidence
                .get(&id)
                .is_some_and(|e| e.values().any(|v| *v >= s.cfg.min_evidence))
        };
        for &(a, b) in &close {
            if self.close.contains(&(a, b)) || !(named(self, a) || named(self, b)) {
                continue;
            }
            self.stats.encounters += 1;
            if let (Some(ta), Some(tb)) = (
                tracks.iter().find(|t| t.id == a),
                tracks.iter().find(|t| t.id == b),
            ) {
                let (ta, tb) = (self.in_odom(ta), self.in_odom(tb));
                self.encounter_start.insert((a, b), (ta, tb, stamp));
            }
            let m = self.cfg.swap_mix;
            let ea = self.evidence.get(&a).cloned().unwrap_or_default();
            let eb = self.evidence.get(&b).cloned().unwrap_or_default();
            let mut names: Vec<&String> = ea.keys().chain(eb.keys()).collect();
            names.sort();
            names.dedup();
            let (mut na, mut nb) = (Evidence::new(), Evidence::new());
            for n in names {
                let (va, vb) = (
                    ea.get(n).copied().unwrap_or(0.0),
                    eb.get(n).copied().unwrap_or(0.0),
                );
                na.insert(n.clone(), (1.0 - m) * va + m * vb);
                nb.insert(n.clone(), (1.0 - m) * vb + m * va);
            }
            self.evidence.insert(a, na);
            self.evidence.insert(b, nb);
        }
        let ended: Vec<(u64, u64)> = self
            .close
            .iter()
            .filter(|p| !close.contains(p))
            .copied()
            .collect();
        for pair in ended {
            self.motion_check(stamp, pair, tracks);
        }
        self.close = close;
        let close = &self.close;
        self.encounter_start.retain(|p, _| close.contains(p));
        let alive: Vec<u64> = tracks.iter().map(|t| t.id).collect();
        self.doubt.retain(|id, _| alive.contains(id));
    }

    /// The end of an encounter: do the tracks' motions say the ids were kept or swapped? Kept:
    /// nothing to doubt. Swapped: exchange the evidence, and doubt. Ambiguous, or too long to
    /// tell: doubt. (A pair that ends because a track is gone is left to the handover.)
    fn motion_check(&mut self, stamp: Stamp, (a, b): (u64, u64), tracks: &[Track]) {
        let Some((a0, b0, t0)) = self.encounter_start.remove(&(a, b)) else {
            return;
        };
        let dt = stamp.secs_since(t0);
        let (Some(ta), Some(tb)) = (
            tracks.iter().find(|t| t.id == a),
            tracks.iter().find(|t| t.id == b),
        ) else {
            return;
        };
        let (ta, tb) = (&self.in_odom(ta), &self.in_odom(tb));
        let doubt = |s: &mut Self| {
            s.doubt.insert(a, b);
            s.doubt.insert(b, a);
            // Their names are learnt from again only after a new face, and their appearance
            // is measured afresh from here (change 12).
            s.face_named.remove(&a);
            s.face_named.remove(&b);
            s.track_looks.remove(&a);
            s.track_looks.remove(&b);
        };
        if !(0.0..=self.cfg.swap_motion_max_s).contains(&dt) {
            doubt(self);
            return;
        }
        let ahead = |t: &Track| (t.x + t.vx * dt, t.y + t.vy * dt);
        let (pa, pb) = (ahead(&a0), ahead(&b0));
        let d = |t: &Track, p: (f64, f64)| (t.x - p.0).hypot(t.y - p.1);
        let kept = d(ta, pa) + d(tb, pb);
        let swapped = d(ta, pb) + d(tb, pa);
        let m = self.cfg.swap_motion_margin_m;
        if kept + m < swapped {
            self.stats.encounters_kept_by_motion += 1;
            for (x, y) in [(a, b), (b, a)] {
                if self.doubt.get(&x) == Some(&y) {
                    self.doubt.remove(&x);
                }
            }
        } else if swapped + m < kept {
            doubt(self);
            self.stats.encounters_swapped_by_motion += 1;
            self.exchange_evidence(a, b);
        } else {
            doubt(self);
        }
    }

    /// Two tracks' identities were swapped (by the tracker): exchange their evidence.
    fn exchange_evidence(&mut self, a: u64, b: u64) {
        let ea = self.evidence.remove(&a);
        let eb = self.evidence.remove(&b);
        if let Some(e) = ea {
            self.evidence.insert(b, e);
        }
        if let Some(e) = eb {
            self.evidence.insert(a, e);
        }
    }

    /// A face assigned to `track_id` settles the doubt of its encounter pair, once the two are
    /// apart again (a face during the encounter may still be matched to the wrong one).
    fn settle(&mut self, track_id: u64) {
        let Some(&partner) = self.doubt.get(&track_id) else {
            return;
        };
        let pair = (track_id.min(partner), track_id.max(partner));
        if self.close.contains(&pair) {
            return;
        }
        self.doubt.remove(&track_id);
        if self.doubt.get(&partner) == Some(&track_id) {
            self.doubt.remove(&partner);
        }
    }

    fn decay_to(&mut self, stamp: Stamp) {
        let Some(last) = self.last_decay else {
            self.last_decay = Some(stamp);
            return;
        };
        let dt = stamp.secs_since(last);
        if dt <= 0.0 {
            return;
        }
        self.last_decay = Some(stamp);
        let k = 0.5f64.powf(dt / self.cfg.evidence_half_life_s);
        for e in self.evidence.values_mut() {
            e.values_mut().for_each(|v| *v *= k);
        }
        for l in &mut self.lost {
            l.evidence.values_mut().for_each(|v| *v *= k);
        }
        let ks = 0.5f64.powf(dt / self.cfg.elimination_half_life_s);
        self.session.values_mut().for_each(|n| n.evidence *= ks);
    }

    /// The names the tracks hold by evidence now (`labels`, before any guess): where and when
    /// each was last held (the anchor of elimination).
    fn note_held(&mut self, stamp: Stamp, tracks: &[Track]) {
        for t in tracks {
            let Some((n, _)) = self.labels.get(&t.id) else {
                continue;
            };
            let o = self.in_odom(t);
            if let Some(seen) = self.session.get_mut(n) {
                seen.x = o.x;
                seen.y = o.y;
                seen.held = seen.held.max(stamp);
            }
        }
    }

    /// Which tracks were seen apart from the holder of a name (`elimination_apart`): after
    /// `labels` by evidence, before the guesses.
    fn note_apart(&mut self, tracks: &[Track]) {
        let alive: Vec<u64> = tracks.iter().map(|t| t.id).collect();
        self.apart.retain(|id, _| alive.contains(id));
        if !self.cfg.elimination_apart {
            return;
        }
        let before = std::mem::take(&mut self.apart_holders);
        for (id, (n, _)) in &self.labels {
            self.apart_holders.insert(*id, n.clone());
        }
        if self.cfg.elimination_apart_revoke {
            for (h, n) in before {
                let renamed =
                    alive.contains(&h) && self.labels.get(&h).is_some_and(|(now, _)| *now != n);
                if renamed {
                    self.revoke_marks(h, &n);
                }
            }
        }
        let r = self.cfg.swap_radius_m;
        for h in tracks.iter().filter(|h| h.misses == 0) {
            let Some((n, _)) = self.labels.get(&h.id) else {
                continue;
            };
            for t in tracks.iter().filter(|t| t.id != h.id) {
                if (t.x - h.x).hypot(t.y - h.y) > r {
                    let marks = self.apart.entry(t.id).or_default();
                    marks.entry(n.clone()).or_default().insert(h.id);
                } else if let Some(a) = self.apart.get_mut(&t.id) {
                    a.remove(n);
                }
            }
        }
    }

    /// Withdraw the marks "not `name`" that `holder` made (`elimination_apart_revoke`); a mark
    /// that another holder made too stays.
    fn revoke_marks(&mut self, holder: u64, name: &str) {
        for marks in self.apart.values_mut() {
            if let Some(by) = marks.get_mut(name) {
                by.remove(&holder);
                if by.is_empty() {
                    marks.remove(name);
                }
            }
        }
        self.stats.apart_revoked += 1;
    }

    /// Elimination (change 8): free names of the session onto unnamed tracks, as guesses.
    fn guess(&mut self, stamp: Stamp, tracks: &[&Track]) {
        let before = std::mem::take(&mut self.guesses);
        if !self.cfg.elimination {
            return;
        }
        let held: Vec<&str> = self.labels.values().map(|(n, _)| n.as_str()).collect();
        let mut free: Vec<&String> = self
            .session
            .iter()
            .filter(|(n, s)| {
                s.evidence >= self.cfg.elimination_min_session_evidence
                    && !held.contains(&n.as_str())
            })
            .map(|(n, _)| n)
            .collect();
        // New guesses only for names held recently (`elimination_max_unheld_s`); a guess
        // already made keeps its name below while it stays free. A stale name still takes part
        // in the assignment (it may well be the person on that track), it is only not reported:
        // dropping it beforehand would hand its track to a recent name instead.
        let recent = |s: &Self, n: &str| {
            s.session
                .get(n)
                .is_some_and(|x| stamp.secs_since(x.held) <= s.cfg.elimination_max_unheld_s)
        };
        let mut open: Vec<&Track> = tracks
            .iter()
            .copied()
            .filter(|t| !self.labels.contains_key(&t.id))
            .collect();
        if free.is_empty() || open.is_empty() {
            return;
        }
        let mut guesses = HashMap::new();
        // A guess stays on its track while the name is still free.
        open.retain(|t| match before.get(&t.id) {
            Some(g) if free.contains(&g) => {
                free.retain(|n| *n != g);
                guesses.insert(t.id, g.clone());
                false
            }
            _ => true,
        });
        if !free.is_empty() && !open.is_empty() {
            let (nr, nc) = (open.len(), free.len());
            let mut m = vec![0.0; nr * nc];
            const APART: f64 = -1e6;
            for (i, t) in open.iter().enumerate() {
                let o = self.in_odom(t);
                let apart = self.apart.get(&t.id);
                for (j, n) in free.iter().enumerate() {
                    if apart.is_some_and(|a| a.contains_key(n.as_str())) {
                        m[i * nc + j] = APART;
                        continue;
                    }
                    let weak = self.evidence_of(t.id, n);
                    let seen = &self.session[n.as_str()];
                    let d = (o.x - seen.x).hypot(o.y - seen.y);
                    // Evidence first; among equals, nearer to where the name was last held.
                    m[i * nc + j] = 10.0 * weak + 1.0 / (1.0 + d);
                }
            }
            if let Ok((rows, cols)) = lsap::solve(nr, nc, &m, true) {
                for (r, c) in rows.into_iter().zip(cols) {
                    if m[r * nc + c] > APART && recent(self, free[c]) {
                        guesses.insert(open[r].id, free[c].clone());
                        self.stats.guesses += 1;
                    }
                }
            }
        }
        for (id, n) in &guesses {
            self.labels
                .insert(*id, (n.clone(), self.cfg.elimination_confidence));
        }
        self.guesses = guesses;
    }

    /// Assign recognised faces seen at `stamp` to `tracks` (their states at that stamp) and add
    /// their evidence (changes 1-5). Returns which faces were assigned.
    fn assign_faces(
        &mut self,
        stamp: Stamp,
        known: &[&FaceObservation],
        camera: &CameraGeometry,
        tracks: &[Track],
    ) -> Vec<bool> {
        if tracks.is_empty() {
            return vec![false; known.len()];
        }
        let geo: Vec<(f64, f64)> = tracks
            .iter()
            .map(|t| {
                (
                    camera.point_heading(t.x, t.y, head_height(t.z)),
                    camera.range(t.x, t.y),
                )
            })
            .collect();
        // Tracks whose head is hidden behind a nearer one.
        let hidden: Vec<bool> = (0..tracks.len())
            .map(|i| {
                self.cfg.occlusion_check
                    && (0..tracks.len()).any(|j| {
                        j != i && geo[j].1 + 0.3 < geo[i].1 && {
                            let half = (self.cfg.head_half_width_m / geo[j].1).atan()
                                + (self.cfg.head_half_width_m / geo[i].1).atan();
                            wrap_angle(geo[i].0 - geo[j].0).abs() < half * 0.8
                        }
                    })
            })
            .collect();
        const FORBIDDEN: f64 = 1e6;
        let (nr, nc) = (known.len(), tracks.len());
        let mut cost = vec![FORBIDDEN; nr * nc];
        let ln_tol = self.cfg.face_size_tolerance.ln();
        for (i, f) in known.iter().enumerate() {
            let theta_f = camera.column_heading(f.u);
            for (j, &(theta_p, range)) in geo.iter().enumerate() {
                let gate = self.gate_rad(range);
                let d = wrap_angle(theta_p - theta_f).abs();
                if d > gate {
                    continue;
                }
                let mut c = (d / gate).powi(2);
                if self.cfg.use_face_size && f.bbox.h.is_finite() && f.bbox.h > 1.0 {
                    let face_range = camera.info.fy * self.cfg.face_size_m / f.bbox.h;
                    let lr = (face_range / range.max(0.1)).ln();
                    if lr.abs() > ln_tol {
                        self.stats.rejected_by_size += 1;
                        continue;
                    }
                    c += self.cfg.face_size_weight * (lr / ln_tol).powi(2);
                }
                if hidden[j] {
                    self.stats.rejected_by_occlusion += 1;
                    continue;
                }
                cost[i * nc + j] = c;
            }
        }
        let (rows, cols) = if self.cfg.assignment {
            match lsap::solve(nr, nc, &cost, false) {
                Ok(rc) => rc,
                Err(_) => return vec![false; nr],
            }
        } else {
            // Ablation: each track takes its nearest gated face, as SNNTS does.
            (0..nc)
                .filter_map(|c| {
                    (0..nr)
                        .min_by(|&a, &b| cost[a * nc + c].total_cmp(&cost[b * nc + c]))
                        .map(|r| (r, c))
                })
                .unzip()
        };
        let mut taken = vec![false; nr];
        for (r, c) in rows.into_iter().zip(cols) {
            let k = cost[r * nc + c];
            if k >= FORBIDDEN {
                continue;
            }
            taken[r] = true;
            let name = known[r].name.clone();
            let id = tracks[c].id;
            // Closer matches count more (1 at the centre of the gate, 0.5 at its edge).
            let w = self.cfg.evidence_per_face * (1.0 - 0.5 * k.min(1.0));
            let keep = 1.0 - self.cfg.exclusion;
            for (&other, e) in self.evidence.iter_mut() {
                if other != id {
                    if let Some(v) = e.get_mut(&name) {
                        *v *= keep;
                    }
                }
            }
            for l in &mut self.lost {
                if let Some(v) = l.evidence.get_mut(&name) {
                    *v *= keep;
                }
            }
            let o = self.in_odom(&tracks[c]);
            let seen = self.session.entry(name.clone()).or_insert(SeenName {
                evidence: 0.0,
                x: 0.0,
                y: 0.0,
                held: stamp,
            });
            seen.evidence += w;
            seen.x = o.x;
            seen.y = o.y;
            seen.held = seen.held.max(stamp);
            let e = self.evidence.entry(id).or_default();
            for (n, v) in e.iter_mut() {
                if *n != name {
                    *v *= keep;
                }
            }
            let v = e.entry(name).or_default();
            *v = (*v + w).min(self.cfg.max_evidence);
            self.face_named.insert(id);
            self.settle(id);
        }
        taken
    }

    /// Faces that no confirmed track took (`pending_face_s`), offered to the tracks confirmed in
    /// this tracker output, at their states at each face's stamp.
    fn late_faces(&mut self, stamp: Stamp, before: &[Track], latest: &[Track]) {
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

    fn usable(&self, t: &Track) -> bool {
        !self.cfg.require_confirmed || t.confirmed
    }

    /// The usable tracks' states at a stamp (see [`TrackHistory::tracks_at`]).
    fn usable_tracks_at(&self, stamp: Stamp) -> Vec<Track> {
        let mut t = self.history.tracks_at(stamp);
        t.retain(|t| self.usable(t));
        t
    }

    /// Angular gate at a range from the camera.
    pub fn gate_rad(&self, range_m: f64) -> f64 {
        let g = (self.cfg.lateral_tolerance_m / range_m.max(0.05)).atan();
        g.clamp(
            self.cfg.min_gate_deg.to_radians(),
            self.cfg.max_gate_deg.to_radians(),
        )
    }

    fn handover(&mut self, stamp: Stamp, tracks: &[Track]) {
        if self.lost.is_empty() {
            return;
        }
        // Candidates: tracks seen for at most the handover gap that hold no evidence.
        let need_confirmed = self.cfg.require_confirmed;
        for t in tracks.iter().filter(|t| !need_confirmed || t.confirmed) {
            let young = self
                .first_seen
                .get(&t.id)
                .is_some_and(|s| stamp.secs_since(*s) <= self.cfg.handover_max_gap_s);
            let holds = self
                .evidence
                .get(&t.id)
                .is_some_and(|e| e.values().any(|v| *v >= self.cfg.min_evidence));
            if !young || holds {
                continue;
            }
            let born = self.first_seen[&t.id];
            let mut best: Option<(usize, f64)> = None;
            for (i, l) in self.lost.iter().enumerate() {
                // The successor must appear after (or shortly before) the loss.
                let gap = born.secs_since(l.stamp);
                if gap > self.cfg.handover_max_gap_s || gap < -self.cfg.handover_max_gap_s {
                    continue;
                }
                let dt = stamp.secs_since(l.stamp).max(0.0);
                let horizon = dt.min(1.0);
                let px = l.last.x + l.last.vx * horizon;
                let py = l.last.y + l.last.vy * horizon;
                let radius = (self.cfg.handover_radius_m + self.cfg.handover_speed_mps * dt)
                    .min(self.cfg.handover_max_radius_m);
                let d = (t.x - px).hypot(t.y - py);
                if d <= radius && !matches!(best, Some((_, bd)) if bd <= d) {
                    best = Some((i, d));
                }
            }
            if let Some((i, _)) = best {
                let l = self.lost.swap_remove(i);
                let e = self.evidence.entry(t.id).or_default();
                for (n, v) in l.evidence {
                    *e.entry(n).or_default() += v * self.cfg.handover_keep;
                }
                self.stats.handovers += 1;
            }
        }
    }

    /// Give names to tracks by maximum total evidence, one name per track, one track per name.
    fn relabel(&mut self) {
        self.labels.clear();
        let Some((stamp, tracks)) = self.history.latest() else {
            return;
        };
        let ids: Vec<u64> = tracks
            .iter()
            .filter(|t| self.usable(t))
            .map(|t| t.id)
            .collect();
        let mut names: Vec<&String> = ids
            .iter()
            .filter_map(|id| self.evidence.get(id))
            .flat_map(|e| e.iter())
            .filter(|(_, v)| **v >= self.cfg.min_evidence)
            .map(|(n, _)| n)
            .collect();
        names.sort();
        names.dedup();
        let usable: Vec<Track> = tracks.iter().filter(|t| self.usable(t)).cloned().collect();
        if ids.is_empty() || names.is_empty() {
            self.guess(stamp, &usable.iter().collect::<Vec<_>>());
            return;
        }
        let ev = |id: u64, n: &str| -> f64 {
            self.evidence
                .get(&id)
                .and_then(|e| e.get(n))
                .copied()
                .unwrap_or(0.0)
        };
        let (nr, nc) = (ids.len(), names.len());
        let mut m = vec![0.0; nr * nc];
        for (i, &id) in ids.iter().enumerate() {
            for (j, n) in names.iter().enumerate() {
                let v = ev(id, n);
                m[i * nc + j] = if v >= self.cfg.min_evidence { v } else { 0.0 };
            }
        }
        let (rows, cols) = if self.cfg.unique_names {
            match lsap::solve(nr, nc, &m, true) {
                Ok(rc) => rc,
                Err(_) => return,
            }
        } else {
            // Ablation: each track its own best name, duplicates allowed.
            (0..nr)
                .filter_map(|r| {
                    (0..nc)
                        .max_by(|&a, &b| m[r * nc + a].total_cmp(&m[r * nc + b]))
                        .map(|c| (r, c))
                })
                .unzip()
        };
        let mut labels = HashMap::new();
        for (r, c) in rows.into_iter().zip(cols) {
            let v = m[r * nc + c];
            if v < self.cfg.min_evidence {
                continue;
            }
            let id = ids[r];
            let name = names[c].as_str();
            // Rival: the best other name on this track, or this name on another track.
            let other_name = names
                .iter()
                .filter(|n| n.as_str() != name)
                .map(|n| ev(id, n))
                .fold(0.0, f64::max);
            let other_track = ids
                .iter()
                .filter(|&&o| o != id)
                .map(|&o| ev(o, name))
                .fold(0.0, f64::max);
            let conf = v / (v + other_name.max(other_track) + self.cfg.confidence_prior);
            labels.insert(id, (name.to_string(), conf));
        }
        self.labels = labels;
        self.note_held(stamp, &usable);
        self.note_apart(&usable);
        self.guess(stamp, &usable.iter().collect::<Vec<_>>());
    }
}

impl IdentityFusion for ImprovedFusion {
    fn on_odometry(&mut self, pose: Pose2D) {
        self.set_odometry(pose);
    }
    fn wants_images(&self) -> bool {
        self.cfg.appearance
    }
    fn on_images(
        &mut self,
        rgb: &RgbImage,
        depth: &DepthImage,
        camera: &CameraGeometry,
    ) -> Result<(), InputError> {
        ImprovedFusion::on_images(self, rgb, depth, camera)
    }
    fn stats(&self) -> std::collections::BTreeMap<String, f64> {
        crate::stats_map(&self.stats)
    }
    fn as_any(&self) -> Option<&dyn std::any::Any> {
        Some(self)
    }
    fn on_tracks(&mut self, stamp: Stamp, tracks: &[Track]) {
        let before: Vec<Track> = self
            .history
            .latest()
            .map(|(_, t)| t.to_vec())
            .unwrap_or_default();
        let resets = self.history.resets;
        self.history.push(stamp, tracks);
        if self.history.resets != resets {
            // Time went backwards: start over.
            self.evidence.clear();
            self.first_seen.clear();
            self.lost.clear();
            self.session.clear();
            self.guesses.clear();
            self.apart.clear();
            self.apart_holders.clear();
            self.close.clear();
            self.encounter_start.clear();
            self.doubt.clear();
            self.pending.clear();
            self.name_looks.clear();
            self.track_looks.clear();
            self.face_named.clear();
            self.last_decay = None;
        }
        self.decay_to(stamp);
        let now: Vec<u64> = self
            .history
            .latest()
            .map(|(_, t)| t.iter().map(|t| t.id).collect())
            .unwrap_or_default();
        for t in &before {
            if !now.contains(&t.id) {
                self.first_seen.remove(&t.id);
                self.track_looks.remove(&t.id);
                self.face_named.remove(&t.id);
                if let Some(e) = self.evidence.remove(&t.id) {
                    if e.values().any(|v| *v >= self.cfg.min_evidence) {
                        self.lost.push(Lost {
                            evidence: e,
                            last: t.clone(),
                            stamp,
                        });
                    }
                }
            }
        }
        for &id in &now {
            self.first_seen.entry(id).or_insert(stamp);
        }
        let gap = self.cfg.handover_max_gap_s;
        self.lost.retain(|l| stamp.secs_since(l.stamp) <= gap);
        let latest: Vec<Track> = self
            .history
            .latest()
            .map(|(_, t)| t.to_vec())
            .unwrap_or_default();
        self.handover(stamp, &latest);
        self.late_faces(stamp, &before, &latest);
        self.encounters(stamp, &latest);
        self.relabel();
    }

    fn on_faces(&mut self, stamp: Stamp, faces: &[FaceObservation], camera: &CameraGeometry) {
        self.stats.face_steps += 1;
        let known: Vec<&FaceObservation> = faces
            .iter()
            .filter(|f| f.is_known() && f.u.is_finite())
            .collect();
        self.stats.known_faces += known.len();
        if known.is_empty() {
            return;
        }
        let tracks = self.usable_tracks_at(stamp);
        let taken = self.assign_faces(stamp, &known, camera, &tracks);
        let assigned = taken.iter().filter(|a| **a).count();
        self.stats.assigned_faces += assigned;
        self.stats.unassigned_faces += known.len() - assigned;
        // Faces no confirmed track took wait for a tentative track to be confirmed (see
        // `pending_face_s`).
        if self.cfg.require_confirmed && self.cfg.pending_face_s > 0.0 && assigned < known.len() {
            let left: Vec<FaceObservation> = known
                .iter()
                .zip(&taken)
                .filter(|(_, a)| !**a)
                .map(|(f, _)| (*f).clone())
                .collect();
            self.pending.push(PendingFaces {
                stamp,
                faces: left,
                camera: *camera,
            });
        }
        self.relabel();
    }

    fn people(&self) -> Vec<IdentifiedPerson> {
        let Some((stamp, tracks)) = self.history.latest() else {
            return Vec::new();
        };
        tracks
            .iter()
            .filter(|t| self.usable(t))
            .map(|t| {
                let label = self.labels.get(&t.id);
                IdentifiedPerson {
                    stamp,
                    name: label.map(|(n, _)| n.clone()),
                    track_id: Some(t.id),
                    x: t.x,
                    y: t.y,
                    z: t.z,
                    name_confidence: label.map_or(0.0, |(_, c)| {
                        if self.in_doubt(t.id) {
                            c.min(self.cfg.swap_confidence)
                        } else {
                            *c
                        }
                    }),
                }
            })
            .collect()
    }
}
