//! The appearance cue (`appearance`): clothing colour names a track where no face is.
//!
//! A name's appearance is learnt only from a track a face was assigned to, while its name's
//! confidence is at least `appearance_learn_min_confidence`, it is not in doubt, it is detected
//! this scan and no other track is within `swap_radius_m` (where colour regions mix and the
//! tracker may swap ids). A track that holds no name by evidence gathers evidence for the nearest
//! learnt name that is within `appearance_max_distance`, at least `appearance_margin` nearer than
//! the next name, free (no track holds it by evidence) and not marked apart from this track.
//! Invariant: the cue raises a name's evidence to at most `appearance_max_evidence`, below one
//! face, so a face always overrides the colour.

use super::ImprovedFusion;
use crate::appearance::{extract, AppearanceDescriptor, AppearanceMean};
use crate::geometry::CameraGeometry;
use idtrack_core::{DepthImage, InputError, RgbImage, Stamp};
use std::collections::HashMap;

impl ImprovedFusion {
    /// The colour image and the depth image of one stamp (the appearance cue): each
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

    /// The learnt appearance of a name and how many images it was learnt from.
    pub fn name_appearance(&self, name: &str) -> Option<(AppearanceDescriptor, usize)> {
        let m = self.name_looks.get(name)?;
        Some((m.descriptor()?, m.samples))
    }
}
