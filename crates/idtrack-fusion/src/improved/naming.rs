//! Unique names: names go to the latest output's tracks by a maximum-evidence assignment.
//!
//! Only evidence of at least `min_evidence` counts. With `unique_names` each name goes to at most
//! one track and each track takes at most one name; without it each track takes its own best name.
//! A name's confidence is `e / (e + rival + confidence_prior)`, the rival being the best other
//! name on its track or the same name on another track. After the names by evidence, the
//! session's memory and the "seen apart" marks are updated, then elimination adds its guesses.

use super::ImprovedFusion;
use idtrack_core::Track;
use std::collections::HashMap;

impl ImprovedFusion {
    /// Give names to tracks by maximum total evidence, one name per track, one track per name.
    pub(super) fn relabel(&mut self) {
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
