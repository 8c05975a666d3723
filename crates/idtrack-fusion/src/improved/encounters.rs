//! Close encounters: two tracks closer than `swap_radius_m` may have swapped identities in the
//! anonymous tracker.
//!
//! When a pair with a name between them comes close, `swap_mix` of each one's evidence moves to
//! the other (one face can then flip the names back). When the pair parts, each track's position
//! (odometry frame) is compared with where its velocity at the start would have taken it: ids kept
//! by `swap_motion_margin_m`, nothing more; ids swapped by the margin, the evidence is exchanged
//! and the pair is in doubt; ambiguous, or longer than `swap_motion_max_s`, in doubt. A pair in
//! doubt reports both names with at most `swap_confidence` until a face is assigned to one of
//! them while they are apart (or the appearance cue settles it). Invariants: after each tracker
//! output only live tracks are in doubt, and a track put in doubt teaches the appearance cue
//! again only after a new face.

use super::evidence::Evidence;
use super::ImprovedFusion;
use idtrack_core::{Stamp, Track};

impl ImprovedFusion {
    /// Whether a track's name is in doubt after a close encounter (see `swap_radius_m`).
    pub fn in_doubt(&self, track_id: u64) -> bool {
        self.doubt.contains_key(&track_id)
    }

    /// Close encounters (see `swap_radius_m`): mix the evidence of a pair when it comes close;
    /// when it parts, check the motion. Tracks that are gone leave the doubt table.
    pub(super) fn encounters(&mut self, stamp: Stamp, tracks: &[Track]) {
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
            // is measured afresh from here.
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

    /// A face assigned to `track_id` settles the doubt of its encounter pair, once the two are
    /// apart again (a face during the encounter may still be matched to the wrong one).
    pub(super) fn settle(&mut self, track_id: u64) {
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
}
