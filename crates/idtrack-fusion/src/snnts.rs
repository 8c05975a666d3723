//! SNNTS, *Sequential Nearest Neighbour with Thresholding Selection*, the paper's fusion of the
//! anonymous tracker with the face recogniser (Sec. III-C).
//!
//! **From the paper's text.** Track headings are `theta_p = atan2(y, x)` (Eq. 3) and face
//! headings `theta_f = atan2(u, f_x)` (Eq. 4). For each tracked person the recognised face with
//! the closest heading is selected, and only correspondences within `theta_thres` are considered;
//! a tracked person with no corresponding face at time `t` keeps the name it had at `t - 1`, so a
//! person who turns away stays named. `theta_thres` "can be chosen to be distance-dependent", but
//! the paper sets it to 15 degrees, empirically. The paper also gives the method as Algorithms 1
//! and 2, but those are figures whose content the text does not contain: nothing here comes from
//! them.
//!
//! **Our reading, where the text leaves it open:**
//! 1. the headings are taken in the camera's body frame (the camera is not at the base origin;
//!    see [`crate::geometry`]), the track's at its head height; the paper calls `u` the box
//!    centre's pixel row, but a heading needs the column, so `u` is the column, measured from the
//!    principal point with left positive: `theta_f = atan2(-(u - c_x), f_x)`;
//! 2. a face is matched to the tracks' states *at the face's stamp* (the track history is
//!    interpolated to it, [`TrackHistory`]), not to the latest tracker output;
//! 3. "within `theta_thres`" is a strict `|theta_p - theta_f| < theta_thres`;
//! 4. the selection is per track and nothing stops two tracks from selecting the same face, so
//!    one face may name several tracks in one step, and two tracks may carry the same name;
//! 5. only confirmed tracks are named and reported (`require_confirmed`), faces named
//!    [`idtrack_core::UNKNOWN`] or with a non-finite column are skipped, and a track that ends
//!    forgets its name (one that is re-created starts unnamed).
//!
//! So it keeps the weaknesses that [`crate::ImprovedFusion`] addresses: one wrong recognition
//! renames a track (last writer wins), the gate is the same at 1 m and at 6 m, and a track lost
//! and re-created has no name until the next face.

use crate::geometry::{head_height, CameraGeometry};
use crate::history::TrackHistory;
use crate::IdentityFusion;
use idtrack_core::{FaceObservation, IdentifiedPerson, InputError, Stamp, Track};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;

/// SNNTS parameters. Deserialises from a partial table (missing fields take their defaults); an
/// unknown field is an error.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SnntsConfig {
    /// Largest heading difference at which a face may name a track, degrees (`theta_thres`).
    /// Default 15: the paper's value (Sec. III-C, set empirically).
    pub theta_thres_deg: f64,
    /// How long tracker outputs are kept for matching late faces, seconds. Default 2: ours (the
    /// paper matches "the current" outputs; we match at the face's stamp, and a slow recogniser's
    /// faces arrive late).
    pub history_s: f64,
    /// How far a track may be extrapolated to a face stamp outside the history, seconds. Default
    /// 0.3: ours, a few tracker periods; at walking speed farther is a guess.
    pub max_extrapolation_s: f64,
    /// Only confirmed tracks are named and reported. Default on: ours (a tentative track may be
    /// clutter).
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
    /// Every field in its range; the error names the first field that is not.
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
    fn held(&self) -> std::collections::BTreeMap<String, usize> {
        [
            ("history".to_string(), self.history.len()),
            ("names".to_string(), self.names.len()),
        ]
        .into()
    }
}
