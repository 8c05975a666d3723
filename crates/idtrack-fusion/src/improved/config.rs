//! The parameters of [`crate::ImprovedFusion`] and their validation.
//!
//! The paper has none of these: every default is ours. Each field says where its default comes
//! from (a body size, a sensor rate, or a choice measured on the simulator experiments, whose
//! figures are in `docs/decisions.md`).

use crate::appearance::AppearanceConfig;
use crate::snnts::{non_negative, positive};
use idtrack_core::InputError;
use serde::{Deserialize, Serialize};

/// Parameters of [`crate::ImprovedFusion`]. Deserialises from a partial table (missing fields
/// take their defaults); an unknown field is an error.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ImprovedConfig {
    /// One face per track and one track per face within an image (a minimum-cost assignment).
    /// Off: the paper's per-track argmin, for ablation. Default on.
    pub assignment: bool,
    /// Names unique among tracks (a maximum-evidence assignment). Off: each track takes its own
    /// best name, duplicates allowed, for ablation. Default on.
    pub unique_names: bool,
    /// Lateral distance at which a face still belongs to a track, metres; the angular gate is
    /// `atan(lateral_tolerance_m / range)`. Default 0.4: half a shoulder width plus tracker error.
    pub lateral_tolerance_m: f64,
    /// Narrowest angular gate, degrees (far away). Default 4: the gate of 0.4 m at about 6 m,
    /// the far end of the face detector's reach.
    pub min_gate_deg: f64,
    /// Widest angular gate, degrees (up close). Default 20: at 1 m a person spans about 20
    /// degrees.
    pub max_gate_deg: f64,
    /// Use the face box height as a range cue. Default on.
    pub use_face_size: bool,
    /// Height of a face box in the world, metres. Default 0.2: chin to brow, as face detectors
    /// draw the box.
    pub face_size_m: f64,
    /// Largest ratio (> 1) between the range from the face size and the track's range. Default 2:
    /// boxes vary with head pose and detector, but a person at 2 m is still told from one at 4 m.
    pub face_size_tolerance: f64,
    /// Weight of the range term against the heading term in the cost. Default 0.5: the heading
    /// is the more precise cue, the range breaks ties at one heading.
    pub face_size_weight: f64,
    /// Reject faces for tracks whose head is hidden behind a nearer track. Default on.
    pub occlusion_check: bool,
    /// Half width of a head, metres (for the occlusion check). Default 0.12: ours, a head's half
    /// width with hair and some tracker error.
    pub head_half_width_m: f64,
    /// Evidence one assigned face adds at the centre of its gate (half of it at the edge).
    /// Default 1: the unit in which the other evidence parameters are counted.
    pub evidence_per_face: f64,
    /// Share (0..=1) by which a face of name N scales down N on other tracks and other names on
    /// its track: a face of N at one place is evidence that N is not elsewhere. Default 0.5:
    /// ours, so that two consistent faces outweigh one earlier face.
    pub exclusion: f64,
    /// Half-life of evidence, seconds. Default 60: ours, long against the seconds a face is
    /// turned away, short against a session.
    pub evidence_half_life_s: f64,
    /// Evidence is capped here when a face adds it, so that a long-held name can still be
    /// corrected by a few faces. Default 8: ours.
    pub max_evidence: f64,
    /// Least evidence for a track to be named. Default 0.3: below one face at the edge of its
    /// gate (0.5), so that one face names a track.
    pub min_evidence: f64,
    /// Evidence-equivalent of doubt in the confidence `e / (e + e_rival + prior)`. Default 0.3:
    /// ours; one face alone gives a confidence of about 0.77.
    pub confidence_prior: f64,
    /// How long a lost track's identity waits for a successor, seconds. Default 4: ours, about
    /// how long the tracker takes to lose and re-create a person behind an occluder.
    pub handover_max_gap_s: f64,
    /// Handover radius at zero gap, metres. Default 0.6: ours, tracker error plus a step.
    pub handover_radius_m: f64,
    /// Speed by which the handover radius grows with the gap, m/s. Default 0.8: ours, a brisk
    /// walk.
    pub handover_speed_mps: f64,
    /// Largest handover radius, metres. Default 2: ours, beyond it another person is as likely.
    pub handover_max_radius_m: f64,
    /// Share (0..=1) of the evidence a successor inherits. Default 0.8: ours, a successor is
    /// less certain than its predecessor.
    pub handover_keep: f64,
    /// Give the names seen this session that no track holds to the unnamed tracks, as guesses.
    /// Default on.
    pub elimination: bool,
    /// Confidence reported with a guess, in 0..=1. Default 0.2: below the follower's
    /// `min_name_confidence` (0.4), so the robot looks at a guess but does not follow it.
    pub elimination_confidence: f64,
    /// Evidence a name must have gathered in the session to be guessed. Default 1.5: ours, more
    /// than one face (one misrecognition does not enter the session).
    pub elimination_min_session_evidence: f64,
    /// Half-life of the session memory of names, seconds (people leave for good eventually).
    /// Default 300: ours, several minutes.
    pub elimination_half_life_s: f64,
    /// A name is guessed onto a new track only if some track held it by its faces' evidence (or
    /// a face of it was assigned) at most this long ago, seconds. Elimination assumes the person
    /// is still among the tracks; someone not held for longer may have walked out of the
    /// sensors' reach, and the only unnamed tracks left are then other people whose names are
    /// also lost, or clutter. A stale name still takes part in the assignment of guesses, it is
    /// only not reported (so it cannot pass its track to a recent name), and a guess already made
    /// stays on its track while the name is free, however long ago it was held. Must be > 0;
    /// `f64::INFINITY`: no limit. Default 30: measured on the simulator (the shortest limit that
    /// kept the right guesses; `docs/decisions.md`).
    pub elimination_max_unheld_s: f64,
    /// A track that was seen apart from the holder of a name cannot be that person: one person
    /// is on one track at a time. When a detected track holds a name by evidence, every other
    /// track farther than `swap_radius_m` from it (too far for the anonymous tracker to have
    /// swapped the two) is marked as not that person, and that name is never guessed onto it; a
    /// track that comes within `swap_radius_m` of the holder loses the mark (it may have taken
    /// over the person in a swap). So a bystander the tracker followed all along does not get the
    /// name of someone who walked out of reach. Default on.
    pub elimination_apart: bool,
    /// A mark of `elimination_apart` is only as good as its holder: when a track that held a
    /// name is still tracked but is now named otherwise by evidence (faces showed it was someone
    /// else), the marks it made for that name are withdrawn, so that the name can be guessed back
    /// onto the track it belongs to. A holder whose track ends, or whose name merely fades, keeps
    /// its marks: that person may well have left. Default on.
    pub elimination_apart_revoke: bool,
    /// Two tracks closer than this may have swapped identities in the tracker (people meeting or
    /// crossing: the anonymous tracker's association is ambiguous there), metres. At the start of
    /// such an encounter `swap_mix` of each track's evidence moves to the other. When the two
    /// part, their motion is checked (`swap_motion_margin_m`); unless it shows the ids kept, the
    /// names of both are reported with at most `swap_confidence` until a face is assigned to one
    /// of the pair (a follower then looks instead of driving after a possibly wrong person).
    /// 0 = off. Default 0.8: two shoulder widths, where a tracker with a 1 m gate confuses people
    /// walking past each other.
    pub swap_radius_m: f64,
    /// Share of evidence exchanged between the two tracks of an encounter, in 0..=0.5 (0 = none,
    /// 0.5 = the two become indistinguishable). Default 0.3: keeps the names but lets one face
    /// flip them back.
    pub swap_mix: f64,
    /// Highest confidence (0..=1) reported for a name while its track is in doubt. Default 0.3:
    /// below the follower's `min_name_confidence` (0.4), so the robot looks instead of driving.
    pub swap_confidence: f64,
    /// Motion consistency: when the pair parts, each track's position is compared with where its
    /// velocity at the start of the encounter would have taken it. If keeping the ids explains
    /// the motion better than swapping them by this margin (summed over both, metres), the doubt
    /// ends without a face; if swapping explains it better by the margin, the pair's evidence is
    /// exchanged (the tracker swapped them) and the doubt stays until a face. Default 0.3: ours,
    /// about twice the tracker's position error.
    pub swap_motion_margin_m: f64,
    /// Encounters longer than this are left to faces (constant velocity says little), seconds.
    /// Default 3: ours, a few steps.
    pub swap_motion_max_s: f64,
    /// A recognised face that no confirmed track takes is kept this long, seconds, and assigned
    /// to a track confirmed later, at that track's state at the face's stamp. The tracker confirms
    /// a track only after several detections, so the first face of someone who has just appeared
    /// (everyone, at start-up) comes before there is a track to name. Evidence still goes to
    /// confirmed tracks only (a tentative track may be clutter); a face waits for its track
    /// instead. In `[0, history_s]` (the track states at the face's stamp must still be known);
    /// 0 = off. Default 2: the whole history, longer than the tracker takes to confirm a track.
    pub pending_face_s: f64,
    /// Clothing colour as a cue where no face is ([`crate::appearance`]). Needs the colour and
    /// depth images ([`crate::ImprovedFusion::on_images`]). Default off: on the simulator it made
    /// the following experiments better on the whole but one row worse in closed loop, and a
    /// change is on by default only where it makes nothing worse (`docs/decisions.md`).
    pub appearance: bool,
    /// How the colour regions are cut out of the images (defaults: [`AppearanceConfig`]).
    pub appearance_regions: AppearanceConfig,
    /// A name's appearance is learnt from a track only while the name's confidence is at least
    /// this, in 0..=1. Default 0.6: well above the follower's 0.4, a doubtful name would teach
    /// the wrong colours.
    pub appearance_learn_min_confidence: f64,
    /// Images a name's appearance must be learnt from before it is used (>= 1). Default 30: one
    /// second of views at the camera's 30 Hz, several body poses.
    pub appearance_min_name_images: usize,
    /// Images of a track its recent appearance is taken from, and the fewest before it is
    /// compared (>= 1). Default 10: a third of a second; the mean of 10 images of one person
    /// varies as little as single images.
    pub appearance_track_images: usize,
    /// A name's appearance is an exponential mean over this many images once it has them (a
    /// long session follows slow changes; >= 1). Default 300: ten seconds of views.
    pub appearance_name_images: usize,
    /// Largest distance ([`crate::AppearanceDescriptor::distance`], in units of one person's
    /// spread) from a track's appearance to a name's for the track to be that person. Default 3:
    /// chosen from the distances measured on the simulator between images of one person and of
    /// different people (`docs/decisions.md`).
    pub appearance_max_distance: f64,
    /// The nearest name must be at least this much nearer than the second nearest (people
    /// dressed alike are told apart by faces only). Default 2: ours, see
    /// `appearance_max_distance`.
    pub appearance_margin: f64,
    /// Evidence one matching image adds. Default 0.05: at 30 Hz about one face's worth in
    /// two-thirds of a second, capped by `appearance_max_evidence`.
    pub appearance_evidence: f64,
    /// Appearance adds evidence only up to this. Default 0.8: below one face's worth (1), so a
    /// face always overrides the colour.
    pub appearance_max_evidence: f64,
    /// With `appearance`: a pair of tracks in doubt after an encounter is settled by their
    /// appearances once apart, when both names' appearances are learnt and the two tracks match
    /// them (as they are, or exchanged) by `appearance_margin`. Without it only a face does.
    /// Default on.
    pub appearance_settles_doubt: bool,
    /// How long tracker outputs are kept for matching late faces, seconds. Default 2: ours, as
    /// [`crate::SnntsConfig::history_s`].
    pub history_s: f64,
    /// How far a track may be extrapolated to a face stamp outside the history, seconds.
    /// Default 0.3: ours, as [`crate::SnntsConfig::max_extrapolation_s`].
    pub max_extrapolation_s: f64,
    /// Only confirmed tracks are named and reported (a tentative track may be clutter). Default
    /// on.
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
    /// Every field in its range; the error names the first field that is not.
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
        for (f, v) in [
            ("appearance_margin", self.appearance_margin),
            ("handover_speed_mps", self.handover_speed_mps),
            ("max_extrapolation_s", self.max_extrapolation_s),
        ] {
            non_negative(src, f, v)?;
        }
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
