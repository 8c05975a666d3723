//! CLEAR-MOT and IDF1, accumulated frame by frame exactly as py-motmetrics'
//! `MOTAccumulator.update` and `metrics.py` compute them.
//!
//! Per frame (Bernardin & Stiefelhagen 2008, as implemented by py-motmetrics 1.4):
//! 1. every object whose hypothesis of the last match is present again, at a finite (gated)
//!    distance, is matched to it again (`MATCH`), even if a closer hypothesis appeared;
//! 2. the remaining objects and hypotheses are paired by a minimum-cost assignment (maximum number
//!    of pairs, then minimum total distance); a pair whose object was last matched to a different
//!    hypothesis is a `SWITCH` (also `ASCEND` when the hypothesis is new), and a pair whose
//!    hypothesis last covered a different object is also a `TRANSFER` (`MIGRATE` when the object
//!    was never matched before);
//! 3. unpaired objects are `MISS`es, unpaired hypotheses are false positives (`FP`).
//!
//! The accumulator keeps only counters (no event log), so it runs online for hours of data.

use crate::assign::{max_weight_matching, min_cost_assignment};
use crate::distance::{euclidean_matrix, iou_matrix};
use crate::error::EvalError;
use idtrack_core::BoundingBox;
use nalgebra::Point2;
use serde::{Deserialize, Serialize};
use std::collections::{HashMap, HashSet};
use std::hash::{BuildHasherDefault, Hasher};

/// A fast hasher for the integer ids the accumulator looks up several times per object per frame
/// (FxHash's multiply-rotate; ids are not attacker-controlled, so SipHash's protection is moot).
#[derive(Default, Clone, Copy)]
pub(crate) struct IdHasher(u64);

impl Hasher for IdHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.write_u64(b as u64);
        }
    }
    fn write_u64(&mut self, v: u64) {
        self.0 = (self.0.rotate_left(5) ^ v).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }
    fn write_i64(&mut self, v: i64) {
        self.write_u64(v as u64);
    }
    fn write_usize(&mut self, v: usize) {
        self.write_u64(v as u64);
    }
}

pub(crate) type IdMap<K, V> = HashMap<K, V, BuildHasherDefault<IdHasher>>;
type IdSet<K> = HashSet<K, BuildHasherDefault<IdHasher>>;

/// Ground-truth object id (for example `GroundTruthPerson::id`).
pub type ObjId = u64;
/// Hypothesis id (for example `Track::id`, or an interned name, see [`crate::NameIds`]).
pub type HypId = u64;

/// Matching thresholds. Defaults: 0.75 m, the distance the leg_tracker benchmarks score people
/// with; 1 - IoU <= 0.5, the MOTChallenge convention.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct MotConfig {
    /// Largest ground-plane distance (metres) at which an object and a hypothesis can be paired.
    pub max_dist: f64,
    /// Largest `1 - IoU` at which two boxes can be paired (py-motmetrics `max_iou`).
    pub max_iou: f64,
    /// py-motmetrics `max_switch_time`: a changed pairing counts as a switch only if the object was
    /// last seen at most this many frame ids ago. `None` = no limit (py-motmetrics' default).
    pub max_switch_time: Option<f64>,
}

impl Default for MotConfig {
    fn default() -> Self {
        MotConfig {
            max_dist: 0.75,
            max_iou: 0.5,
            max_switch_time: None,
        }
    }
}

impl MotConfig {
    pub fn validate(&self) -> Result<(), EvalError> {
        if !(self.max_dist.is_finite() && self.max_dist >= 0.0) {
            return Err(EvalError::Config {
                field: "max_dist",
                message: format!("must be a finite distance >= 0, got {}", self.max_dist),
            });
        }
        if !(self.max_iou.is_finite() && (0.0..=1.0).contains(&self.max_iou)) {
            return Err(EvalError::Config {
                field: "max_iou",
                message: format!("must be in [0, 1], got {}", self.max_iou),
            });
        }
        if let Some(t) = self.max_switch_time {
            if t.is_nan() || t < 0.0 {
                return Err(EvalError::Config {
                    field: "max_switch_time",
                    message: format!("must be >= 0, got {t}"),
                });
            }
        }
        Ok(())
    }
}

/// py-motmetrics event types (`RAW` events are not produced; their counts are kept internally).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "UPPERCASE")]
pub enum MotEventKind {
    Match,
    Switch,
    Miss,
    #[serde(rename = "FP")]
    FalsePositive,
    Transfer,
    Ascend,
    Migrate,
}

/// One event of one frame, as a row of py-motmetrics' `mot_events` table.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MotEvent {
    pub kind: MotEventKind,
    pub oid: Option<ObjId>,
    pub hid: Option<HypId>,
    /// Distance of the pair (`None` for misses and false positives).
    pub distance: Option<f64>,
}

/// The events one `update` produced.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FrameEvents {
    pub frame: i64,
    pub events: Vec<MotEvent>,
}

impl FrameEvents {
    pub fn count(&self, kind: MotEventKind) -> usize {
        self.events.iter().filter(|e| e.kind == kind).count()
    }
    /// The hypothesis matched (or switched) to `oid` in this frame, if any.
    pub fn hyp_of(&self, oid: ObjId) -> Option<HypId> {
        self.events
            .iter()
            .find(|e| {
                matches!(e.kind, MotEventKind::Match | MotEventKind::Switch) && e.oid == Some(oid)
            })
            .and_then(|e| e.hid)
    }
}

/// The metrics, named and defined as py-motmetrics names and defines them (`metrics.py`).
/// Ratios whose denominator is zero are `NaN` (as numpy gives), serialised as JSON `null`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MotMetrics {
    pub num_frames: u64,
    pub num_matches: u64,
    pub num_switches: u64,
    pub num_transfer: u64,
    pub num_ascend: u64,
    pub num_migrate: u64,
    pub num_false_positives: u64,
    pub num_misses: u64,
    /// Matches plus switches.
    pub num_detections: u64,
    /// Object appearances summed over frames.
    pub num_objects: u64,
    /// Hypothesis appearances summed over frames.
    pub num_predictions: u64,
    pub num_unique_objects: u64,
    /// Objects tracked (matched or switched) in at least 80 % of the frames they appear in.
    pub mostly_tracked: u64,
    /// Objects tracked in at least 20 % and less than 80 % of their frames.
    pub partially_tracked: u64,
    /// Objects tracked in less than 20 % of their frames.
    pub mostly_lost: u64,
    /// Changes from tracked to missed between an object's first and last tracked frame.
    pub num_fragmentations: u64,
    /// Mean distance of matches and switches (metres for Euclidean, `1 - IoU` for boxes).
    pub motp: f64,
    /// `1 - (misses + switches + false positives) / objects`.
    pub mota: f64,
    pub precision: f64,
    pub recall: f64,
    pub idfp: u64,
    pub idfn: u64,
    pub idtp: u64,
    pub idp: f64,
    pub idr: f64,
    pub idf1: f64,
}

#[derive(Debug, Clone, Default)]
struct ObjStats {
    present: u64,
    tracked: u64,
    frags: u64,
    last_tracked: bool,
    open_gap: bool,
}

impl ObjStats {
    fn record(&mut self, tracked: bool) {
        self.present += 1;
        if tracked {
            self.tracked += 1;
            if self.open_gap {
                self.frags += 1;
                self.open_gap = false;
            }
        } else if self.last_tracked {
            self.open_gap = true;
        }
        self.last_tracked = tracked;
    }
}

/// Compensated (Neumaier) sum, so that MOTP over millions of matches stays exact to ~1e-16.
#[derive(Debug, Clone, Copy, Default)]
struct Sum {
    s: f64,
    c: f64,
}

impl Sum {
    fn add(&mut self, x: f64) {
        let t = self.s + x;
        if self.s.abs() >= x.abs() {
            self.c += (self.s - t) + x;
        } else {
            self.c += (x - t) + self.s;
        }
        self.s = t;
    }
    fn value(&self) -> f64 {
        self.s + self.c
    }
}

/// Online CLEAR-MOT / IDF1 accumulator. Call one `update_*` per frame, `metrics()` at any time.
#[derive(Debug, Clone)]
pub struct MotAccumulator {
    cfg: MotConfig,
    last_frame: Option<i64>,
    num_frames: u64,
    /// Object -> hypothesis of its last match (py `m`).
    m: IdMap<ObjId, HypId>,
    /// Hypothesis -> object it was last assigned to by step 2 (py `res_m`).
    res_m: IdMap<HypId, ObjId>,
    last_occurrence: IdMap<ObjId, i64>,
    /// Objects matched at least once (py `last_match` keys).
    ever_matched: IdSet<ObjId>,
    /// Hypotheses matched at least once (py `hypHistory` keys).
    hyp_history: IdSet<HypId>,
    objects: IdMap<ObjId, ObjStats>,
    hyp_frames: IdMap<HypId, u64>,
    /// Frames in which (object, hypothesis) were within the gate (py RAW events with a distance).
    pairs: IdMap<(ObjId, HypId), u64>,
    matches: u64,
    switches: u64,
    transfers: u64,
    ascends: u64,
    migrates: u64,
    misses: u64,
    false_positives: u64,
    sum_d: Sum,
    // Scratch buffers reused between frames.
    costs: Vec<f64>,
}

impl MotAccumulator {
    /// # Errors
    /// When a threshold in `cfg` is out of range.
    pub fn new(cfg: MotConfig) -> Result<Self, EvalError> {
        cfg.validate()?;
        Ok(MotAccumulator {
            cfg,
            last_frame: None,
            num_frames: 0,
            m: IdMap::default(),
            res_m: IdMap::default(),
            last_occurrence: IdMap::default(),
            ever_matched: IdSet::default(),
            hyp_history: IdSet::default(),
            objects: IdMap::default(),
            hyp_frames: IdMap::default(),
            pairs: IdMap::default(),
            matches: 0,
            switches: 0,
            transfers: 0,
            ascends: 0,
            migrates: 0,
            misses: 0,
            false_positives: 0,
            sum_d: Sum::default(),
            costs: Vec::new(),
        })
    }

    pub fn config(&self) -> &MotConfig {
        &self.cfg
    }

    pub fn num_frames(&self) -> u64 {
        self.num_frames
    }

    fn next_frame(&self) -> i64 {
        self.last_frame.map_or(0, |f| f + 1)
    }

    /// One frame of ground-plane positions (metres), gated at `max_dist`. Frame id = previous + 1.
    pub fn update_points(
        &mut self,
        gt: &[(ObjId, Point2<f64>)],
        hyps: &[(HypId, Point2<f64>)],
    ) -> Result<FrameEvents, EvalError> {
        self.update_points_at(self.next_frame(), gt, hyps)
    }

    /// [`update_points`](Self::update_points) with an explicit, increasing frame id.
    pub fn update_points_at(
        &mut self,
        frame: i64,
        gt: &[(ObjId, Point2<f64>)],
        hyps: &[(HypId, Point2<f64>)],
    ) -> Result<FrameEvents, EvalError> {
        let max = self.cfg.max_dist;
        self.update_geometry(
            frame,
            gt,
            hyps,
            |p| p.x.is_finite() && p.y.is_finite(),
            |o, h| euclidean_matrix(o, h, max),
        )
    }

    /// One frame of image boxes, gated at `1 - IoU <= max_iou`. Frame id = previous + 1.
    pub fn update_boxes(
        &mut self,
        gt: &[(ObjId, BoundingBox)],
        hyps: &[(HypId, BoundingBox)],
    ) -> Result<FrameEvents, EvalError> {
        self.update_boxes_at(self.next_frame(), gt, hyps)
    }

    /// [`update_boxes`](Self::update_boxes) with an explicit, increasing frame id.
    pub fn update_boxes_at(
        &mut self,
        frame: i64,
        gt: &[(ObjId, BoundingBox)],
        hyps: &[(HypId, BoundingBox)],
    ) -> Result<FrameEvents, EvalError> {
        let max = self.cfg.max_iou;
        self.update_geometry(
            frame,
            gt,
            hyps,
            |b| [b.x, b.y, b.w, b.h].iter().all(|v| v.is_finite()),
            |o, h| iou_matrix(o, h, max),
        )
    }

    /// Validate the geometries, build the gated distance matrix and score the frame.
    fn update_geometry<T: Copy + std::fmt::Debug>(
        &mut self,
        frame: i64,
        gt: &[(ObjId, T)],
        hyps: &[(HypId, T)],
        finite: impl Fn(&T) -> bool,
        matrix: impl Fn(&[T], &[T]) -> Vec<f64>,
    ) -> Result<FrameEvents, EvalError> {
        for (side, list) in [("ground truth", gt), ("hypothesis", hyps)] {
            if let Some((id, g)) = list.iter().find(|(_, g)| !finite(g)) {
                return Err(EvalError::bad(
                    format!("frame {frame}: {side} {id}"),
                    format!("{g:?} is not finite"),
                ));
            }
        }
        let o: Vec<T> = gt.iter().map(|g| g.1).collect();
        let h: Vec<T> = hyps.iter().map(|g| g.1).collect();
        let d = matrix(&o, &h);
        let oids: Vec<ObjId> = gt.iter().map(|g| g.0).collect();
        let hids: Vec<HypId> = hyps.iter().map(|g| g.0).collect();
        self.update_distances_at(frame, &oids, &hids, &d)
    }

    /// One frame given a row-major `oids x hids` distance matrix; a non-finite entry means
    /// "cannot be paired" (py-motmetrics' NaN). Frame id = previous + 1.
    pub fn update_distances(
        &mut self,
        oids: &[ObjId],
        hids: &[HypId],
        dists: &[f64],
    ) -> Result<FrameEvents, EvalError> {
        self.update_distances_at(self.next_frame(), oids, hids, dists)
    }

    /// [`update_distances`](Self::update_distances) with an explicit frame id, which must be
    /// greater than the previous one (it matters only for `max_switch_time`).
    pub fn update_distances_at(
        &mut self,
        frame: i64,
        oids: &[ObjId],
        hids: &[HypId],
        dists: &[f64],
    ) -> Result<FrameEvents, EvalError> {
        let (no, nh) = (oids.len(), hids.len());
        if dists.len() != no * nh {
            return Err(EvalError::bad(
                format!("frame {frame}: distance matrix"),
                format!(
                    "has {} entries, expected {no} objects x {nh} hypotheses",
                    dists.len()
                ),
            ));
        }
        if let Some(prev) = self.last_frame {
            if frame <= prev {
                return Err(EvalError::FrameOrder {
                    frame,
                    previous: prev,
                });
            }
        }
        check_unique(frame, "ground truth", oids)?;
        check_unique(frame, "hypothesis", hids)?;

        self.last_frame = Some(frame);
        self.num_frames += 1;
        let mut events = Vec::with_capacity(no.max(nh) + 2);

        // RAW events: what IDF1 counts.
        for &h in hids {
            *self.hyp_frames.entry(h).or_insert(0) += 1;
        }
        for (i, &o) in oids.iter().enumerate() {
            for (j, &h) in hids.iter().enumerate() {
                if dists[i * nh + j].is_finite() {
                    *self.pairs.entry((o, h)).or_insert(0) += 1;
                }
            }
        }

        let mut o_done = vec![false; no];
        let mut h_done = vec![false; nh];
        if no > 0 && nh > 0 {
            // 1. Carry matches over from previous frames.
            for i in 0..no {
                let Some(&hprev) = self.m.get(&oids[i]) else {
                    continue;
                };
                let Some(j) = (0..nh).find(|&j| !h_done[j] && hids[j] == hprev) else {
                    continue;
                };
                let d = dists[i * nh + j];
                if d.is_finite() {
                    o_done[i] = true;
                    h_done[j] = true;
                    self.ever_matched.insert(oids[i]);
                    self.hyp_history.insert(hids[j]);
                    self.record_pair(MotEventKind::Match, oids[i], hids[j], d, &mut events);
                }
            }

            // 2. Minimum-cost assignment of the rest.
            self.costs.clear();
            for i in 0..no {
                for j in 0..nh {
                    self.costs.push(if o_done[i] || h_done[j] {
                        f64::NAN
                    } else {
                        dists[i * nh + j]
                    });
                }
            }
            let costs = std::mem::take(&mut self.costs);
            for (i, j) in min_cost_assignment(no, nh, &costs) {
                let (o, h, d) = (oids[i], hids[j], costs[i * nh + j]);
                let is_switch = match self.m.get(&o) {
                    Some(&prev) if prev != h => match self.cfg.max_switch_time {
                        None => true,
                        Some(t) => ((frame - self.last_occurrence[&o]).abs() as f64) <= t,
                    },
                    _ => false,
                };
                if is_switch && !self.hyp_history.contains(&h) {
                    self.ascends += 1;
                    events.push(pair_event(MotEventKind::Ascend, o, h, d));
                }
                if matches!(self.res_m.get(&h), Some(&prev) if prev != o) {
                    if !self.ever_matched.contains(&o) {
                        self.migrates += 1;
                        events.push(pair_event(MotEventKind::Migrate, o, h, d));
                    }
                    self.transfers += 1;
                    events.push(pair_event(MotEventKind::Transfer, o, h, d));
                }
                self.hyp_history.insert(h);
                self.ever_matched.insert(o);
                let kind = if is_switch {
                    MotEventKind::Switch
                } else {
                    MotEventKind::Match
                };
                self.record_pair(kind, o, h, d, &mut events);
                o_done[i] = true;
                h_done[j] = true;
                self.m.insert(o, h);
                self.res_m.insert(h, o);
            }
            self.costs = costs;
        }

        // 3. Misses; 4. false positives.
        for i in (0..no).filter(|&i| !o_done[i]) {
            self.misses += 1;
            self.objects.entry(oids[i]).or_default().record(false);
            events.push(MotEvent {
                kind: MotEventKind::Miss,
                oid: Some(oids[i]),
                hid: None,
                distance: None,
            });
        }
        for j in (0..nh).filter(|&j| !h_done[j]) {
            self.false_positives += 1;
            events.push(MotEvent {
                kind: MotEventKind::FalsePositive,
                oid: None,
                hid: Some(hids[j]),
                distance: None,
            });
        }
        // 5. Occurrences.
        if self.cfg.max_switch_time.is_some() {
            for &o in oids {
                self.last_occurrence.insert(o, frame);
            }
        }
        Ok(FrameEvents { frame, events })
    }

    fn record_pair(
        &mut self,
        kind: MotEventKind,
        o: ObjId,
        h: HypId,
        d: f64,
        events: &mut Vec<MotEvent>,
    ) {
        if kind == MotEventKind::Switch {
            self.switches += 1;
        } else {
            self.matches += 1;
        }
        self.sum_d.add(d);
        self.objects.entry(o).or_default().record(true);
        events.push(pair_event(kind, o, h, d));
    }

    /// The metrics over all frames so far.
    pub fn metrics(&self) -> MotMetrics {
        let num_detections = self.matches + self.switches;
        let num_objects = num_detections + self.misses;
        let num_predictions = num_detections + self.false_positives;
        let (mut mt, mut pt, mut ml, mut frags) = (0, 0, 0, 0);
        for s in self.objects.values() {
            let r = s.tracked as f64 / s.present as f64;
            if r >= 0.8 {
                mt += 1;
            } else if r >= 0.2 {
                pt += 1;
            } else {
                ml += 1;
            }
            frags += s.frags;
        }

        // IDF1: the global min-cost matching of trajectories has cost
        // sum(object frames) + sum(hypothesis frames) - 2 * (frames shared by matched pairs), so it
        // is a maximum-weight matching on the shared-frame counts.
        let mut oidx: IdMap<ObjId, usize> = IdMap::default();
        let mut hidx: IdMap<HypId, usize> = IdMap::default();
        let mut edges = Vec::with_capacity(self.pairs.len());
        for (&(o, h), &n) in &self.pairs {
            let k = oidx.len();
            let r = *oidx.entry(o).or_insert(k);
            let k = hidx.len();
            let c = *hidx.entry(h).or_insert(k);
            edges.push((r, c, n));
        }
        let matched = max_weight_matching(oidx.len(), hidx.len(), &edges);
        let idfn = num_objects - matched;
        let idfp = num_predictions - matched;
        let idtp = matched;
        let div = |a: u64, b: u64| a as f64 / b as f64;

        MotMetrics {
            num_frames: self.num_frames,
            num_matches: self.matches,
            num_switches: self.switches,
            num_transfer: self.transfers,
            num_ascend: self.ascends,
            num_migrate: self.migrates,
            num_false_positives: self.false_positives,
            num_misses: self.misses,
            num_detections,
            num_objects,
            num_predictions,
            num_unique_objects: self.objects.len() as u64,
            mostly_tracked: mt,
            partially_tracked: pt,
            mostly_lost: ml,
            num_fragmentations: frags,
            motp: self.sum_d.value() / num_detections as f64,
            mota: 1.0
                - div(
                    self.misses + self.switches + self.false_positives,
                    num_objects,
                ),
            precision: div(num_detections, self.false_positives + num_detections),
            recall: div(num_detections, num_objects),
            idfp,
            idfn,
            idtp,
            idp: div(idtp, idtp + idfp),
            idr: div(idtp, idtp + idfn),
            idf1: div(2 * idtp, num_objects + num_predictions),
        }
    }
}

fn pair_event(kind: MotEventKind, o: ObjId, h: HypId, d: f64) -> MotEvent {
    MotEvent {
        kind,
        oid: Some(o),
        hid: Some(h),
        distance: Some(d),
    }
}

fn check_unique(frame: i64, side: &'static str, ids: &[u64]) -> Result<(), EvalError> {
    let dup = if ids.len() <= 32 {
        ids.iter()
            .enumerate()
            .find(|(i, a)| ids[..*i].contains(a))
            .map(|(_, a)| *a)
    } else {
        let mut seen = IdSet::default();
        ids.iter().find(|a| !seen.insert(**a)).copied()
    };
    match dup {
        Some(id) => Err(EvalError::DuplicateId { frame, side, id }),
        None => Ok(()),
    }
}
