//! Handover (re-identification after track loss): the evidence of a named track that ended
//! waits `handover_max_gap_s` for a successor.
//!
//! A successor is a usable track first seen at most `handover_max_gap_s` ago that holds no name by
//! evidence, born at most that long after (or before) the loss, within a radius of the lost
//! track's position predicted with its velocity (for at most 1 s); the radius grows from
//! `handover_radius_m` by `handover_speed_mps` per second of gap, up to `handover_max_radius_m`.
//! The nearest lost track wins; the successor inherits `handover_keep` of its evidence, and the
//! lost identity is used once.

use super::evidence::Evidence;
use super::ImprovedFusion;
use idtrack_core::{Stamp, Track};

/// A named track that ended: its evidence, its last state and when it was lost.
#[derive(Debug, Clone)]
pub(super) struct Lost {
    pub(super) evidence: Evidence,
    pub(super) last: Track,
    pub(super) stamp: Stamp,
}

impl ImprovedFusion {
    /// Give the identities of lost tracks to the successors among `tracks` (the latest output).
    pub(super) fn handover(&mut self, stamp: Stamp, tracks: &[Track]) {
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
}
