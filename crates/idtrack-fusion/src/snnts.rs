//! SNNTS, *Sequential Nearest Neighbour with Thresholding Selection*, exactly as the paper
//! describes it (its Algorithms 1 and 2).
//!
//! At each face step `t` (one image's recognised faces):
//! 1. every track's heading `theta_p = atan2(y, x)` is taken at the face stamp (the track history is
//!    interpolated to it) in the camera body frame (see [`crate::geometry`]);
//! 2. every recognised face's heading is `theta_f = atan2(-(u - c_x), f_x)`;
//! 3. for each track, the recognised face with the nearest heading is selected, and only if
//!    `|theta_p - theta_f| < theta_thres` (15 degrees) the track takes that face's name;
//! 4. otherwise the track keeps the name it had at `t - 1` (the memory that lets a person turn away).
//!
//! Faithful to the paper, and therefore with its known weaknesses (which [`crate::ImprovedFusion`]
//! addresses): one face may name several tracks in the same step (per-track argmin, no assignment),
//! two tracks may carry the same name, one wrong recognition renames a track (last writer wins), the
//! gate is the same at 1 m and at 6 m, and a track that is lost and re-created starts unnamed.
//! Faces named [`idtrack_core::UNKNOWN`] are not considered.

use crate::geometry::{head_height, CameraGeometry};
use crate::history::TrackHistory;
use crate::IdentityFusion;
use idtrack_core::{FaceObservation, IdentifiedPerson, InputError, Stamp, Track};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;

/// SNNTS parameters. `Default` is the paper's (theta_thres = 15 degrees, Sec. III-C); the history
/// lengths are ours (the paper matches "the current" outputs; we match at the face stamp).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SnntsConfig {
    /// Largest heading difference at which a face may name a track, degrees.
    pub theta_thres_deg: f64,
    /// How long tracker outputs are kept for matching late faces, seconds.
    pub history_s: f64,
    /// How far a track may be extrapolated to a face stamp outside the history, seconds.
    pub max_extrapolation_s: f64,
    /// Only confirmed tracks are named and reported.
    pub require_confirmed: bool,
}

impl Default for SnntsConfig {
    fn default() -> Self {
        SnntsConfig {
            theta_thres_deg: 15.0,
            history_s: 2.0,
            max_extrapolation_s: 0.3,
            require_confirmed: true,
        }
    }
}

impl SnntsConfig {
    pub fn validate(&self) -> Result<(), InputError> {
        let src = "snnts config";
        positive(src, "theta_thres_deg", self.theta_thres_deg)?;
        positive(src, "history_s", self.history_s)?;
        non_negative(src, "max_extrapolation_s", self.max_extrapolation_s)?;
        Ok(())
    }
}

pub(crate) fn positive(src: &str, field: &str, v: f64) -> Result<(), InputError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(InputError::bad_field(
            src,
            field,
            format!("must be a finite number > 0, got {v}"),
        ))
    }
}

/// A config value that must be a finite number >= 0 (0 allowed, unlike [`positive`]).
pub(crate) fn non_negative(src: &str, field: &str, v: f64) -> Result<(), InputError> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(InputError::bad_field(
            src,
            field,
            format!("must be >= 0, got {v}"),
        ))
    }
}

/// Counters that say what SNNTS did with its input.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct SnntsStats {
    pub face_steps: usize,
    /// Recognised faces offered.
    pub known_faces: usize,
    /// Faces skipped: unknown name, or a non-finite pixel.
    pub skipped_faces: usize,
    /// Track namings (including re-confirming the same name).
    pub namings: usize,
    /// Namings that changed a track's name.
    pub renames: usize,
    /// Face steps with no track state at the face stamp.
    pub steps_without_tracks: usize,
}

/// The paper's SNNTS fusion. Feed it tracker outputs and face observations in any interleaving;
/// read [`Snnts::people`] at any time.
#[derive(Debug, Clone)]
pub struct Snnts {
    cfg: SnntsConfig,
    history: TrackHistory,
    names: HashMap<u64, String>,
    pub stats: SnntsStats,
}

impl Snnts {
    pub fn new(cfg: SnntsConfig) -> Result<Self, InputError> {
        cfg.validate()?;
        Ok(Snnts {
            history: TrackHistory::new(cfg.history_s, cfg.max_extrapolation_s),
            cfg,
            names: HashMap::new(),
            stats: SnntsStats::default(),
        })
    }

    pub fn config(&self) -> &SnntsConfig {
        &self.cfg
    }

    /// The name SNNTS currently gives a track.
    pub fn name_of(&self, track_id: u64) -> Option<&str> {
        self.names.get(&track_id).map(String::as_str)
    }

    fn usable<'a>(&self, tracks: &'a [Track]) -> impl Iterator<Item = &'a Track> {
        let need = self.cfg.require_confirmed;
        tracks.iter().filter(move |t| !need || t.confirmed)
    }
}

impl IdentityFusion for Snnts {
    fn on_tracks(&mut self, stamp: Stamp, tracks: &[Track]) {
        self.history.push(stamp, tracks);
        // Forget names of tracks that no longer exist anywhere in the history.
        let live: Vec<u64> = tracks.iter().map(|t| t.id).collect();
        self.names.retain(|id, _| live.contains(id));
    }

    fn on_faces(&mut self, stamp: Stamp, faces: &[FaceObservation], camera: &CameraGeometry) {
        self.stats.face_steps += 1;
        let known: Vec<(f64, &FaceObservation)> = faces
            .iter()
            .filter_map(|f| {
                if f.is_known() && f.u.is_finite() {
                    Some((camera.column_heading(f.u), f))
                } else {
                    self.stats.skipped_faces += 1;
                    None
                }
            })
            .collect();
        self.stats.known_faces += known.len();
        if known.is_empty() {
            return;
        }
        let tracks = self.history.tracks_at(stamp);
        if tracks.is_empty() {
            self.stats.steps_without_tracks += 1;
            return;
        }
        let thres = self.cfg.theta_thres_deg.to_radians();
        let mut updates = Vec::new();
        for t in self.usable(&tracks) {
            let theta_p = camera.point_heading(t.x, t.y, head_height(t.z));
            let best = known
                .iter()
                .map(|(theta_f, f)| (idtrack_core::wrap_angle(theta_p - theta_f).abs(), *f))
                .min_by(|a, b| a.0.total_cmp(&b.0));
            if let Some((d, f)) = best {
                if d < thres {
                    updates.push((t.id, f.name.clone()));
                }
            }
        }
        for (id, name) in updates {
            self.stats.namings += 1;
            let old = self.names.insert(id, name.clone());
            if old.as_deref() != Some(name.as_str()) {
                self.stats.renames += 1;
            }
        }
    }

    fn people(&self) -> Vec<IdentifiedPerson> {
        let Some((stamp, tracks)) = self.history.latest() else {
            return Vec::new();
        };
        crate::named_tracks(stamp, tracks, &self.names, self.cfg.require_confirmed)
    }

    fn stats(&self) -> std::collections::BTreeMap<String, f64> {
        crate::stats_map(&self.stats)
    }
}
