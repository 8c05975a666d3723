//! Scoring one method on one run, frame by frame, with idtrack-eval.
//!
//! A frame is one laser scan (the tracker's rate): the method's identified people at the scan's
//! stamp against the ground truth at the same stamp, both in the robot base frame (ground truth is
//! moved into it with the true robot pose). Every person of the scenario counts in every frame,
//! seen or not, as in the paper ("account for all people surrounding the robot at all times").
//!
//! * CLEAR-MOT / IDF1 over the **named** estimates, with the name as the hypothesis id
//!   ([`idtrack_eval::NameIds`]): this scores identity-specific tracking, the paper's output
//!   `[name, x, y, z]`. Unnamed tracks are not output. A second estimate with a name already used
//!   in the frame gets its own id (it is a false positive or a switch, not hidden).
//! * `mota_strict`: CLEAR-MOT where an estimate may only be matched to the person whose name it
//!   carries (a wrongly named track is a false positive plus a miss, not a match).
//! * The paper's identity metrics ([`idtrack_eval::IdentityScorer`]), with the target for Exp 3/5.

use idtrack_core::{GroundTruthFrame, IdentifiedPerson, UNKNOWN};
use idtrack_eval::{
    IdentityConfig, IdentityMetrics, IdentityScorer, MotAccumulator, MotConfig, MotMetrics, NameIds,
};
use nalgebra::Point2;
use serde::{Deserialize, Serialize};

/// Per-run scorer of one method.
pub struct RunScorer {
    mot: MotAccumulator,
    strict: MotAccumulator,
    anonymous: MotAccumulator,
    saw_tracks: bool,
    ident: IdentityScorer,
    names: NameIds,
    max_dist: f64,
    frames: u64,
}

/// A run's metrics for one method.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunMetrics {
    pub mot: MotMetrics,
    pub mota_strict: f64,
    /// CLEAR-MOT of the anonymous tracks (all estimates with a track id, names ignored): how good
    /// the tracker under the fusion is. `None` for methods without a tracker.
    pub tracker_mot: Option<MotMetrics>,
    pub identity: IdentityMetrics,
    pub frames: u64,
}

fn named(p: &IdentifiedPerson) -> Option<&str> {
    p.name.as_deref().filter(|n| !n.is_empty() && *n != UNKNOWN)
}

impl RunScorer {
    pub fn new(target: Option<String>) -> anyhow::Result<Self> {
        let cfg = MotConfig::default();
        Ok(RunScorer {
            mot: MotAccumulator::new(cfg)?,
            strict: MotAccumulator::new(cfg)?,
            anonymous: MotAccumulator::new(cfg)?,
            saw_tracks: false,
            ident: IdentityScorer::new(IdentityConfig {
                gate: cfg.max_dist,
                target,
            })?,
            names: NameIds::new(),
            max_dist: cfg.max_dist,
            frames: 0,
        })
    }

    /// Score one frame. Estimates with non-finite positions are dropped (and would be a bug).
    pub fn update(
        &mut self,
        gt: &GroundTruthFrame,
        people: &[IdentifiedPerson],
    ) -> anyhow::Result<()> {
        self.frames += 1;
        let gtb = gt.people_in_base();
        let objs: Vec<(u64, Point2<f64>)> = gtb
            .iter()
            .map(|(id, _, x, y)| (*id as u64, Point2::new(*x, *y)))
            .collect();
        let est: Vec<&IdentifiedPerson> = people
            .iter()
            .filter(|p| p.x.is_finite() && p.y.is_finite())
            .collect();
        let mut hyps: Vec<(u64, Point2<f64>, &str)> = Vec::new();
        for p in &est {
            if let Some(n) = named(p) {
                let mut id = self.names.id(n);
                let mut k = 1;
                while hyps.iter().any(|h| h.0 == id) {
                    id = self.names.id(n) + 1_000_000 * k;
                    k += 1;
                }
                hyps.push((id, Point2::new(p.x, p.y), n));
            }
        }
        let hp: Vec<(u64, Point2<f64>)> = hyps.iter().map(|h| (h.0, h.1)).collect();
        self.mot.update_points(&objs, &hp)?;
        // Strict: a pair is allowed only when the estimate carries the person's name.
        let oids: Vec<u64> = objs.iter().map(|o| o.0).collect();
        let hids: Vec<u64> = hyps.iter().map(|h| h.0).collect();
        let mut d = Vec::with_capacity(oids.len() * hids.len());
        for (i, (_, gname, _, _)) in gtb.iter().enumerate() {
            for h in &hyps {
                let dist = (objs[i].1 - h.1).norm();
                d.push(if h.2 == *gname && dist <= self.max_dist {
                    dist
                } else {
                    f64::NAN
                });
            }
        }
        self.strict.update_distances(&oids, &hids, &d)?;
        let tracks: Vec<(u64, Point2<f64>)> = est
            .iter()
            .filter_map(|p| p.track_id.map(|id| (id, Point2::new(p.x, p.y))))
            .collect();
        self.saw_tracks |= !tracks.is_empty();
        self.anonymous.update_points(&objs, &tracks)?;
        let g: Vec<(&str, Point2<f64>)> = gtb
            .iter()
            .map(|(_, n, x, y)| (*n, Point2::new(*x, *y)))
            .collect();
        let e: Vec<(Option<&str>, Point2<f64>)> = est
            .iter()
            .map(|p| (p.name.as_deref(), Point2::new(p.x, p.y)))
            .collect();
        self.ident.update(&g, &e)?;
        Ok(())
    }

    pub fn metrics(&self) -> RunMetrics {
        RunMetrics {
            mot: self.mot.metrics(),
            mota_strict: self.strict.metrics().mota,
            tracker_mot: self.saw_tracks.then(|| self.anonymous.metrics()),
            identity: self.ident.metrics(),
            frames: self.frames,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use idtrack_core::{GroundTruthPerson, Pose2D, Stamp};

    fn gt(people: &[(&str, f64, f64)]) -> GroundTruthFrame {
        GroundTruthFrame {
            stamp: Stamp::ZERO,
            robot: Pose2D::new(0.0, 0.0, 0.0),
            people: people
                .iter()
                .enumerate()
                .map(|(i, (n, x, y))| GroundTruthPerson {
                    id: i as u32,
                    name: n.to_string(),
                    x: *x,
                    y: *y,
                    z: 1.6,
                    body_yaw: 0.0,
                    head_yaw: 0.0,
                    visible_to_laser: true,
                    visible_to_camera: true,
                    face_visible: true,
                })
                .collect(),
        }
    }

    fn est(name: Option<&str>, x: f64, y: f64) -> IdentifiedPerson {
        IdentifiedPerson {
            stamp: Stamp::ZERO,
            name: name.map(str::to_string),
            track_id: None,
            x,
            y,
            z: 1.6,
            name_confidence: 1.0,
        }
    }

    #[test]
    fn correct_wrong_and_unnamed() {
        let mut s = RunScorer::new(Some("alice".into())).unwrap();
        let frame = gt(&[("alice", 2.0, 0.0), ("bob", 2.0, 2.0)]);
        // Frame 1: both right. Frame 2: names swapped. Frame 3: bob unnamed, alice missing.
        s.update(
            &frame,
            &[est(Some("alice"), 2.1, 0.0), est(Some("bob"), 2.0, 2.1)],
        )
        .unwrap();
        s.update(
            &frame,
            &[est(Some("bob"), 2.1, 0.0), est(Some("alice"), 2.0, 2.1)],
        )
        .unwrap();
        s.update(&frame, &[est(None, 2.0, 2.0)]).unwrap();
        let m = s.metrics();
        assert_eq!(m.frames, 3);
        assert_eq!(m.mot.num_objects, 6);
        assert_eq!(m.mot.num_switches, 2);
        assert_eq!(m.mot.num_misses, 2);
        // Standard MOTA: 1 - (2 misses + 2 switches) / 6; strict: the swapped frame is 2 FP + 2 misses.
        assert!((m.mot.mota - (1.0 - 4.0 / 6.0)).abs() < 1e-12);
        assert!((m.mota_strict - (1.0 - 6.0 / 6.0)).abs() < 1e-12);
        assert!((m.identity.frames_all_correct - 1.0 / 3.0).abs() < 1e-12);
        assert!((m.identity.frames_incorrect - 1.0 / 3.0).abs() < 1e-12);
        assert!((m.identity.target_frames_correct - 1.0 / 3.0).abs() < 1e-12);
    }

    #[test]
    fn duplicate_names_are_not_hidden() {
        let mut s = RunScorer::new(None).unwrap();
        let frame = gt(&[("alice", 2.0, 0.0)]);
        s.update(
            &frame,
            &[est(Some("alice"), 2.0, 0.0), est(Some("alice"), 4.0, 0.0)],
        )
        .unwrap();
        let m = s.metrics();
        assert_eq!(m.mot.num_false_positives, 1);
        assert_eq!(m.mot.num_matches, 1);
    }
}
