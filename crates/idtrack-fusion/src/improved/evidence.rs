//! Evidence: each track's score per name, what a face adds to it, and its decay.
//!
//! Invariants: evidence is never negative; a face raises its name on its track to at most
//! `max_evidence`; a face of a name lowers that name everywhere else (other tracks and lost
//! tracks waiting for a successor) and the other names on its track, each by the share
//! `exclusion`. All evidence (held and lost) decays with `evidence_half_life_s`, the session's
//! memory of names with `elimination_half_life_s`, both from the last tracker output's stamp.

use super::ImprovedFusion;
use idtrack_core::{Stamp, Track};
use std::collections::BTreeMap;

/// Evidence per name (sorted, so that every walk over it is in one order).
pub(super) type Evidence = BTreeMap<String, f64>;

impl ImprovedFusion {
    /// A face of `name` assigned to `track`, worth `w`: raise it there, lower it elsewhere and
    /// lower the track's other names, and remember where the name was seen.
    pub(super) fn add_face(&mut self, stamp: Stamp, name: String, track: &Track, w: f64) {
        let id = track.id;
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
        self.remember_face(stamp, &name, track, w);
        let e = self.evidence.entry(id).or_default();
        for (n, v) in e.iter_mut() {
            if *n != name {
                *v *= keep;
            }
        }
        let v = e.entry(name).or_default();
        *v = (*v + w).min(self.cfg.max_evidence);
    }

    /// Two tracks' identities were swapped (by the tracker): exchange their evidence.
    pub(super) fn exchange_evidence(&mut self, a: u64, b: u64) {
        let ea = self.evidence.remove(&a);
        let eb = self.evidence.remove(&b);
        if let Some(e) = ea {
            self.evidence.insert(b, e);
        }
        if let Some(e) = eb {
            self.evidence.insert(a, e);
        }
    }

    /// Decay all evidence to `stamp` (a stamp not after the last one changes nothing).
    pub(super) fn decay_to(&mut self, stamp: Stamp) {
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
}
