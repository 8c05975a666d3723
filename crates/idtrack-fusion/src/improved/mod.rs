//! An improved track/face fusion, scored beside the paper's SNNTS ([`crate::Snnts`]).
//!
//! Same inputs and output as SNNTS. Each mechanism addresses one weakness of SNNTS, has a switch
//! or a parameter in [`ImprovedConfig`] (so it can be turned off to measure it), and lives in a
//! file of its own:
//!
//! * **Face-to-track assignment** (`faces.rs`). Within one image a face names at most one track
//!   and a track takes at most one face: a minimum-cost assignment (SciPy's
//!   `linear_sum_assignment`, via `lsap`) over gated pairs. With SNNTS's per-track argmin two
//!   people side by side can both take the one visible face. The gate is angular,
//!   `atan(lateral_tolerance_m / range)` clamped to `[min_gate_deg, max_gate_deg]`: a person spans
//!   about 20 degrees at 1 m and 4 at 6 m, so one fixed angle is too tight up close and too loose
//!   far away. The face box's height gives a second range (`f_y * face_size_m / h`); a pair whose
//!   two ranges disagree by more than a factor `face_size_tolerance` is rejected, and the
//!   log-ratio enters the cost: this separates two people at the same heading. A track whose head
//!   is hidden behind a nearer track at that heading cannot own the face (`occlusion_check`).
//! * **Evidence** (`evidence.rs`). Each track holds a score per name, instead of SNNTS's last
//!   writer wins. An assigned face adds to its name on its track (more at the centre of the gate)
//!   and scales down the track's other names and that name on every other track (`exclusion`): a
//!   face of A at one place is evidence that A is not elsewhere. Scores decay with a half-life, so
//!   stale evidence yields to new. One misrecognition does not rename a track; two consistent
//!   faces do.
//! * **Unique names** (`naming.rs`). Names go to tracks by a maximum-evidence assignment, so two
//!   tracks never carry the same name, and each name has a confidence: its evidence against the
//!   runner-up (another name on its track, or the name on another track).
//! * **Handover** (`handover.rs`). When a named track ends, its evidence waits
//!   `handover_max_gap_s` for a successor: a track that starts (or started shortly before) within
//!   a radius of the lost track's predicted position, growing with the gap, inherits it. A person
//!   the tracker loses in a crowd keeps their name without waiting for the next face.
//! * **Elimination** (`elimination.rs`). A person recognised earlier in the session whose name no
//!   track holds now is most likely on one of the tracks that hold no name (their track was lost
//!   beyond the handover, or their evidence was worn down by other people's faces). Those names
//!   go to the unnamed tracks as *guesses* with a low confidence (`elimination_confidence`, below
//!   the follower's threshold: it does not follow a guess, but looks at that person first), by the
//!   tracks' weak evidence and by where each name was last held; a guess stays on its track while
//!   the name is still free (no hopping between tracks). SNNTS does the same implicitly (the last
//!   face near a track names it); here it is explicit and marked by its confidence. Elimination
//!   assumes the person is still among the tracks, which holds only for a while: a name is
//!   guessed only if a track held it at most `elimination_max_unheld_s` ago, and never onto a
//!   track that was seen, detected, farther than `swap_radius_m` from the name's holder
//!   (`elimination_apart`: one person is on one track at a time). A holder later renamed by faces
//!   was not that person, and its marks are withdrawn (`elimination_apart_revoke`).
//! * **Close encounters** (`encounters.rs`). Where two tracks come closer than `swap_radius_m`
//!   the anonymous tracker may swap their ids, and the names would swap with them. At the start of
//!   an encounter the pair exchanges `swap_mix` of its evidence (one face can then flip the names
//!   back); when the two part, each track's position is compared with where its velocity at the
//!   start would have taken it, in the odometry frame ([`ImprovedFusion::set_odometry`]). If the
//!   ids kept explain the motion, nothing happens (people walking past each other cost nothing);
//!   if swapped ids explain it, the evidence is exchanged; then, and when motion cannot tell,
//!   both names are reported with at most `swap_confidence`, below the follower's threshold,
//!   until a face is assigned to one of the two: the follower stops driving and looks at the
//!   target's track, which brings a face into view. The doubt starts when the pair parts, not
//!   when it meets: a robot that stopped at every meeting would follow badly.
//! * **Pending faces** (`pending.rs`). The tracker confirms a track only after several
//!   detections, so the first face of someone who has just come into view (of everyone, at
//!   start-up) comes before there is a track to name. Such a face waits `pending_face_s` and is
//!   assigned to a track confirmed meanwhile, at its state at the face's stamp.
//! * **Appearance** (`appearance_cue.rs`, off by default; the paper's conclusion suggests
//!   clothing colour). The colour of each track's shirt and trousers is measured in every colour
//!   image, at the track's depth ([`crate::appearance`]). While a face confidently names a track
//!   (a face was assigned to that track, its name's confidence is at least
//!   `appearance_learn_min_confidence`, it is not in doubt, it is detected, and no other track is
//!   within `swap_radius_m`), the name's appearance is learnt from it. A track that holds no name
//!   by evidence is compared with every learnt name: if its recent appearance is within
//!   `appearance_max_distance` of one name and at least `appearance_margin` nearer to it than to
//!   any other, and that name is free (no track holds it by evidence, and this track was not seen
//!   apart from its holder), each such image adds `appearance_evidence` for it, up to
//!   `appearance_max_evidence` (less than one face, so a face always overrides the colour). With
//!   `appearance_settles_doubt` a pair in doubt after a close encounter is settled by the two
//!   tracks' appearances once they are apart: names kept, or exchanged.
//!
//! Invariants:
//! * Faces are matched to the tracks' states *at the face's stamp* ([`TrackHistory`]), in the
//!   camera's frame ([`CameraGeometry`]).
//! * With `require_confirmed`, only confirmed tracks receive evidence, names or guesses, and only
//!   they are reported.
//! * With `unique_names`, no two tracks carry the same name: guesses are of names no track holds
//!   by evidence, each onto at most one track that holds none.
//! * Evidence is never negative; a face raises a name on its track to at most `max_evidence`,
//!   the appearance cue to at most `appearance_max_evidence`.
//! * A guess is reported with `elimination_confidence`; a track in doubt with at most
//!   `swap_confidence`.
//! * A tracker output stamped before the previous one (time went backwards: a looping
//!   recording) clears every memory of tracks and names: the fusion starts over.
//! * Nothing here reads ground truth.

mod appearance_cue;
mod config;
mod elimination;
mod encounters;
mod evidence;
mod faces;
mod handover;
mod naming;
mod pending;
mod stats;

pub use config::ImprovedConfig;
pub use stats::ImprovedStats;

use crate::appearance::AppearanceMean;
use crate::geometry::CameraGeometry;
use crate::history::TrackHistory;
use crate::IdentityFusion;
use elimination::SeenName;
use evidence::Evidence;
use handover::Lost;
use idtrack_core::{
    DepthImage, FaceObservation, IdentifiedPerson, InputError, Pose2D, RgbImage, Stamp, Track,
};
use pending::PendingFaces;
use std::collections::{BTreeMap, BTreeSet, HashMap, HashSet};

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
    /// Per name: its learnt appearance (the appearance cue).
    name_looks: BTreeMap<String, AppearanceMean>,
    /// Per track: its recent appearance.
    track_looks: HashMap<u64, AppearanceMean>,
    /// Tracks a face was assigned to (the only ones a name's appearance is learnt from).
    face_named: HashSet<u64>,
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
    /// robot that turns (following, or searching at up to 1.2 rad/s) moves everyone, and pairs
    /// that kept their ids would look swapped. Without odometry the base frame is used (right
    /// for a robot that stands).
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

    fn usable(&self, t: &Track) -> bool {
        !self.cfg.require_confirmed || t.confirmed
    }

    /// The usable tracks' states at a stamp (see [`TrackHistory::tracks_at`]).
    fn usable_tracks_at(&self, stamp: Stamp) -> Vec<Track> {
        let mut t = self.history.tracks_at(stamp);
        t.retain(|t| self.usable(t));
        t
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
    fn held(&self) -> std::collections::BTreeMap<String, usize> {
        [
            ("history", self.history.len()),
            ("evidence", self.evidence.len()),
            ("first_seen", self.first_seen.len()),
            ("lost", self.lost.len()),
            ("labels", self.labels.len()),
            ("session", self.session.len()),
            ("guesses", self.guesses.len()),
            ("apart", self.apart.values().map(|m| m.len()).sum()),
            ("apart_holders", self.apart_holders.len()),
            ("close", self.close.len()),
            ("encounter_start", self.encounter_start.len()),
            ("doubt", self.doubt.len()),
            ("pending", self.pending.len()),
            ("name_looks", self.name_looks.len()),
            ("track_looks", self.track_looks.len()),
            ("face_named", self.face_named.len()),
        ]
        .into_iter()
        .map(|(k, v)| (k.to_string(), v))
        .collect()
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
        self.keep_unassigned(stamp, &known, &taken, camera);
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
