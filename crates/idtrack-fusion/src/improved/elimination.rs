//! Elimination: names recognised this session that no track holds now are guessed onto the
//! tracks that hold no name.
//!
//! The session remembers each name's evidence (decaying with `elimination_half_life_s`) and where
//! and when a track last held it. After the names are given by evidence, the free names (enough
//! session evidence, held by no track) are assigned to the unnamed tracks by the tracks' weak
//! evidence for them, then by nearness to where each was last held. Invariants: a guess is only
//! ever of a free name and onto a track without a name, each name onto at most one track, so
//! names stay unique; a guess stays on its track while its name is free; a new guess is reported
//! only for a name held within `elimination_max_unheld_s`; no name is guessed onto a track marked
//! as seen apart from the name's holder (`elimination_apart`).

use super::ImprovedFusion;
use idtrack_core::{Stamp, Track};
use std::collections::HashMap;

/// What the session remembers of a name: how much evidence it gathered, and where and when a
/// track last held it by evidence (or a face of it was assigned), in the odometry frame (the
/// base frame moves with the robot; see [`ImprovedFusion::set_odometry`]).
#[derive(Debug, Clone)]
pub(super) struct SeenName {
    pub(super) evidence: f64,
    x: f64,
    y: f64,
    held: Stamp,
}

impl ImprovedFusion {
    /// What the session remembers of a name (elimination): its session evidence and when a track
    /// last held it. For diagnostics.
    pub fn session_name(&self, name: &str) -> Option<(f64, Stamp)> {
        self.session.get(name).map(|s| (s.evidence, s.held))
    }

    /// A face of `name` worth `w` was assigned to `track` at `stamp`: the session's memory of the
    /// name grows, and the name was held there and then.
    pub(super) fn remember_face(&mut self, stamp: Stamp, name: &str, track: &Track, w: f64) {
        let o = self.in_odom(track);
        let seen = self.session.entry(name.to_string()).or_insert(SeenName {
            evidence: 0.0,
            x: 0.0,
            y: 0.0,
            held: stamp,
        });
        seen.evidence += w;
        seen.x = o.x;
        seen.y = o.y;
        seen.held = seen.held.max(stamp);
    }

    /// The names the tracks hold by evidence now (`labels`, before any guess): where and when
    /// each was last held (the anchor of elimination).
    pub(super) fn note_held(&mut self, stamp: Stamp, tracks: &[Track]) {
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
    pub(super) fn note_apart(&mut self, tracks: &[Track]) {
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

    /// Elimination: free names of the session onto unnamed tracks, as guesses.
    pub(super) fn guess(&mut self, stamp: Stamp, tracks: &[&Track]) {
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
}
