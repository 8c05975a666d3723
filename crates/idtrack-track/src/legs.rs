//! Laser leg detection (segment, describe, classify) and pairing of legs into people.

use crate::connect::MAX_CELL;
use crate::features::{compute_scan_features, FeatureScan, LegFeatures};
use crate::forest::{LegClassifier, RandomForest};
use crate::segment::{segment_scan, SegmentConfig, Segmentation};
use idtrack_core::{
    DroppedBeams, InputError, LaserScan, LegDetection, Modality, PersonDetection, Stamp,
};
use nalgebra::Point2;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// Leg detector parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct LegDetectorConfig {
    pub segment: SegmentConfig,
    /// Segments whose leg probability is below this are not legs. 0.4 for the committed forest:
    /// among the thresholds whose false-positive rate in cross-validation over the training blocks
    /// stays at or below the previous model's at 0.5 (0.083), the one with the highest F1
    /// (docs/tracker.md). A model trained otherwise may want its own.
    pub min_confidence: f64,
    /// Segments whose leg probability is at least this but below `min_confidence` are "weak legs"
    /// ([`LegScan::weak_legs`]): too unsure to start or confirm a track, but the tracker uses them
    /// to keep updating a confirmed, moving person's track (hysteresis, as trackers do with two
    /// detection thresholds). On the simulator's scanner, people at 2-5 m show no leg at
    /// p >= 0.4 in half to three quarters of the scans, and a third of their legs lie at p 0.2-0.4
    /// (`idtrack diagnose miss-causes`). `min_confidence` or more: off.
    pub track_min_confidence: f64,
    /// Segments further than this from the sensor are ignored, metres (few beams hit a leg there).
    pub max_range: f64,
    /// Segments wider than this (first to last return) are not legs and are not classified, metres.
    /// Saves the feature and forest time of walls; the widest leg_tracker positives (two legs merged
    /// into one segment) are about 0.4 m.
    pub max_segment_width: f64,
}

impl Default for LegDetectorConfig {
    fn default() -> Self {
        LegDetectorConfig {
            segment: SegmentConfig::default(),
            min_confidence: 0.4,
            track_min_confidence: 0.2,
            max_range: 12.0,
            max_segment_width: 0.8,
        }
    }
}

/// What the leg detector found in one scan, plus what it discarded.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LegScan {
    /// Legs in the scan (laser) frame.
    pub legs: Vec<LegDetection>,
    /// Width (first-to-last return) of each leg's segment, metres: a segment much wider than a leg
    /// is both legs of a person standing with their feet together, merged into one segment.
    pub widths: Vec<f64>,
    /// Segments with `track_min_confidence <= p < min_confidence`, scan frame, and their widths.
    pub weak_legs: Vec<LegDetection>,
    pub weak_widths: Vec<f64>,
    pub segments: usize,
    pub dropped: DroppedBeams,
    pub rejected_segments: usize,
}

/// Segmentation + features + classifier.
#[derive(Clone)]
pub struct LegDetector {
    pub config: LegDetectorConfig,
    classifier: Arc<dyn LegClassifier>,
}

impl std::fmt::Debug for LegDetector {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LegDetector")
            .field("config", &self.config)
            .finish_non_exhaustive()
    }
}

impl LegDetector {
    pub fn new(config: LegDetectorConfig, classifier: Arc<dyn LegClassifier>) -> Self {
        LegDetector { config, classifier }
    }
    /// With the committed forest trained on the leg_tracker data.
    pub fn with_default_model(config: LegDetectorConfig) -> Self {
        Self::new(config, Arc::new(RandomForest::default_model()))
    }

    /// Segments and features of a scan (what training uses).
    pub fn describe(
        &self,
        scan: &LaserScan,
        source: &str,
    ) -> Result<(Segmentation, Vec<LegFeatures>), InputError> {
        let seg = segment_scan(scan, &self.config.segment, source)?;
        let fs = FeatureScan::new(scan);
        let f = seg
            .segments
            .iter()
            .map(|s| compute_scan_features(s, &fs))
            .collect();
        Ok((seg, f))
    }

    pub fn detect(&self, scan: &LaserScan, source: &str) -> Result<LegScan, InputError> {
        let seg = segment_scan(scan, &self.config.segment, source)?;
        let mut legs = Vec::new();
        let mut widths = Vec::new();
        let mut weak_legs = Vec::new();
        let mut weak_widths = Vec::new();
        let fs = FeatureScan::new(scan);
        for s in &seg.segments {
            let n = s.len();
            if n == 0 || (s.points[0] - s.points[n - 1]).norm() > self.config.max_segment_width {
                continue;
            }
            let c = s.centroid();
            if c.coords.norm() > self.config.max_range {
                continue;
            }
            let f = compute_scan_features(s, &fs);
            let p = self.classifier.probability(&f);
            let leg = LegDetection {
                x: c.x,
                y: c.y,
                confidence: p,
            };
            if p >= self.config.min_confidence {
                legs.push(leg);
                widths.push(f.0[3]);
            } else if p >= self.config.track_min_confidence {
                weak_legs.push(leg);
                weak_widths.push(f.0[3]);
            }
        }
        Ok(LegScan {
            legs,
            widths,
            weak_legs,
            weak_widths,
            segments: seg.segments.len(),
            dropped: seg.dropped,
            rejected_segments: seg.rejected_segments,
        })
    }
}

/// Leg pairing parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct PairingConfig {
    /// Two legs further apart than this are not one person, metres (leg_tracker's
    /// `max_leg_pairing_dist` is 0.8 m; a walking stride seen by the laser rarely exceeds 0.7 m).
    pub max_leg_distance: f64,
    /// A leg without a partner (the other one occluded) makes a person only above this confidence.
    pub single_leg_min_confidence: f64,
    /// Confidence of a single-leg person relative to its leg's confidence.
    pub single_leg_factor: f64,
    /// A leg segment at least this wide is two legs merged (feet together, or legs 10 cm apart with
    /// the 0.13 m jump distance): a person on its own, counted as seen with both legs. Metres; a
    /// leg seen by a laser is 0.08-0.15 m wide.
    pub merged_pair_min_width: f64,
    /// A segment that wide counts as two legs only from this leg probability on; below it, it is
    /// one leg (a person only as a single leg). One segment claiming two legs is stronger
    /// evidence than one leg, and the round clutter that looks most like two merged legs (bins,
    /// pillars of 0.12-0.15 m radius) sits at p 0.5-0.8 where real merged pairs are at 0.73-0.97
    /// (10th-90th percentile of the leg_tracker positives at least 0.22 m wide). 0.6 was chosen
    /// on the simulator (`idtrack track-sim`, docs/tracker.md).
    pub merged_pair_min_confidence: f64,
}

impl Default for PairingConfig {
    fn default() -> Self {
        PairingConfig {
            max_leg_distance: 0.7,
            single_leg_min_confidence: 0.6,
            single_leg_factor: 0.7,
            merged_pair_min_width: 0.22,
            merged_pair_min_confidence: 0.6,
        }
    }
}

/// A person seen by the laser, and from how many legs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LaserPerson {
    pub detection: PersonDetection,
    pub legs: u8,
}

/// Pairs legs greedily, closest pair first; each leg is used once. A pair becomes a person at the
/// midpoint with confidence `1 - (1 - c1)(1 - c2)` (two independent pieces of evidence); a segment
/// as wide as two legs (`widths[i] >= merged_pair_min_width`) is a person by itself with its leg
/// confidence; a remaining single leg becomes a person at the leg with `c * single_leg_factor`.
/// `widths` may be empty (no merged pairs). Positions stay in the legs' frame.
pub fn pair_legs(
    legs: &[LegDetection],
    widths: &[f64],
    stamp: Stamp,
    cfg: &PairingConfig,
) -> Vec<LaserPerson> {
    // Too wide to pair with another leg; a person by itself when confident enough.
    let wide = |i: usize| {
        widths
            .get(i)
            .is_some_and(|w| *w >= cfg.merged_pair_min_width)
    };
    let merged = |i: usize| wide(i) && legs[i].confidence >= cfg.merged_pair_min_confidence;
    let narrow: Vec<usize> = (0..legs.len()).filter(|&i| !wide(i)).collect();
    let pairs = close_pairs(legs, &narrow, cfg.max_leg_distance);
    let mut used = vec![false; legs.len()];
    let mut out = Vec::new();
    let modality = Modality {
        laser: true,
        depth: false,
    };
    let person = |x: f64, y: f64, confidence: f64, legs: u8| LaserPerson {
        detection: PersonDetection {
            stamp,
            x,
            y,
            z: 0.0,
            confidence,
            modality,
        },
        legs,
    };
    for (_, i, j) in pairs {
        if used[i] || used[j] {
            continue;
        }
        used[i] = true;
        used[j] = true;
        let (a, b) = (&legs[i], &legs[j]);
        let c = 1.0 - (1.0 - a.confidence) * (1.0 - b.confidence);
        out.push(person(0.5 * (a.x + b.x), 0.5 * (a.y + b.y), c, 2));
    }
    for (i, l) in legs.iter().enumerate() {
        if merged(i) {
            out.push(person(l.x, l.y, l.confidence, 2));
        } else if !used[i] && l.confidence >= cfg.single_leg_min_confidence {
            out.push(person(l.x, l.y, l.confidence * cfg.single_leg_factor, 1));
        }
    }
    out
}

/// Every pair `(d, i, j)`, `i < j` both in `narrow` (ascending), of legs at most `max` apart, in
/// the order of `(d, i, j)`: closest first, ties as a stable sort of the pairs in index order
/// would leave them. Legs are found in a grid of cells of side `max`, so this costs the legs and
/// their close pairs, not all pairs; legs off the grid (non-finite or absurd positions) and a
/// `max` that is not a positive finite distance are tested against every leg.
fn close_pairs(legs: &[LegDetection], narrow: &[usize], max: f64) -> Vec<(f64, usize, usize)> {
    let mut pairs = Vec::new();
    let mut test = |a: usize, b: usize| {
        let (i, j) = (a.min(b), a.max(b));
        let d = (legs[i].x - legs[j].x).hypot(legs[i].y - legs[j].y);
        if d <= max {
            pairs.push((d, i, j));
        }
    };
    // Slightly over `max`, so that rounding never puts two legs `max` apart two cells apart.
    let side = max * (1.0 + 1e-6);
    let mut cells: Vec<((i64, i64), usize)> = Vec::with_capacity(narrow.len());
    let mut off: Vec<bool> = vec![false; legs.len()];
    for &i in narrow {
        let (cx, cy) = ((legs[i].x / side).floor(), (legs[i].y / side).floor());
        if max > 0.0 && side.is_finite() && cx.abs() < MAX_CELL && cy.abs() < MAX_CELL {
            cells.push(((cx as i64, cy as i64), i));
        } else {
            off[i] = true;
        }
    }
    for &i in narrow.iter().filter(|&&i| off[i]) {
        for &j in narrow.iter().filter(|&&j| j != i && (!off[j] || j > i)) {
            test(i, j);
        }
    }
    cells.sort_unstable();
    let keys: Vec<(i64, i64)> = cells.iter().map(|c| c.0).collect();
    for (k, &((kx, ky), i)) in cells.iter().enumerate() {
        // The rest of this cell, then the cells after it in key order (each pair of cells once).
        for &(key, j) in &cells[k + 1..] {
            if key != (kx, ky) {
                break;
            }
            test(i, j);
        }
        for (dx, dy) in [(0, 1), (1, -1), (1, 0), (1, 1)] {
            let key = (kx + dx, ky + dy);
            let start = keys.partition_point(|c| *c < key);
            for &(_, j) in cells[start..].iter().take_while(|c| c.0 == key) {
                test(i, j);
            }
        }
    }
    pairs.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
    pairs
}

/// Map a point of the laser frame into the base frame with the mount's planar part.
pub fn laser_to_base(mount: &idtrack_core::SensorMount, x: f64, y: f64) -> Point2<f64> {
    let (s, c) = mount.yaw.sin_cos();
    Point2::new(mount.x + c * x - s * y, mount.y + s * x + c * y)
}

/// Inverse of [`laser_to_base`].
pub fn base_to_laser(mount: &idtrack_core::SensorMount, x: f64, y: f64) -> Point2<f64> {
    let (s, c) = mount.yaw.sin_cos();
    let (dx, dy) = (x - mount.x, y - mount.y);
    Point2::new(c * dx + s * dy, -s * dx + c * dy)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn leg(x: f64, y: f64, confidence: f64) -> LegDetection {
        LegDetection { x, y, confidence }
    }

    #[test]
    fn legs_pair_and_wide_segments_need_confidence_to_count_as_two_legs() {
        let cfg = PairingConfig::default();
        // Two narrow legs 0.3 m apart: one person between them, two legs.
        let p = pair_legs(
            &[leg(2.0, 0.0, 0.9), leg(2.0, 0.3, 0.8)],
            &[0.1, 0.1],
            Stamp::ZERO,
            &cfg,
        );
        assert_eq!(p.len(), 1);
        assert_eq!(p[0].legs, 2);
        assert!((p[0].detection.y - 0.15).abs() < 1e-12);
        assert!((p[0].detection.confidence - 0.98).abs() < 1e-12);
        // A confident wide segment is a merged pair and does not pair with the narrow leg 0.3 m
        // away, which is a person on one leg; an unsure wide one (a bin?) is one leg below the
        // single-leg minimum: no person.
        let legs = [leg(3.0, 0.0, 0.9), leg(3.0, 0.3, 0.7), leg(1.0, 1.0, 0.55)];
        let p = pair_legs(&legs, &[0.3, 0.1, 0.3], Stamp::ZERO, &cfg);
        assert_eq!(p.len(), 2, "{p:?}");
        assert_eq!((p[0].legs, p[0].detection.y), (2, 0.0));
        assert_eq!((p[1].legs, p[1].detection.y), (1, 0.3));
        assert!((p[1].detection.confidence - 0.7 * cfg.single_leg_factor).abs() < 1e-12);
        // The unsure wide one counts as a leg only when single legs are allowed that low.
        let low = PairingConfig {
            single_leg_min_confidence: 0.5,
            ..cfg
        };
        let p = pair_legs(&legs[2..], &[0.3], Stamp::ZERO, &low);
        assert_eq!(p.len(), 1);
        assert_eq!(p[0].legs, 1);
    }

    /// The pairing as it was before the grid: every pair of narrow legs, stably sorted by distance.
    fn all_pairs(legs: &[LegDetection], narrow: &[usize], max: f64) -> Vec<(f64, usize, usize)> {
        let mut pairs = Vec::new();
        for (k, &i) in narrow.iter().enumerate() {
            for &j in &narrow[k + 1..] {
                let d = (legs[i].x - legs[j].x).hypot(legs[i].y - legs[j].y);
                if d <= max {
                    pairs.push((d, i, j));
                }
            }
        }
        pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
        pairs
    }

    #[test]
    fn close_pairs_are_all_pairs_within_reach_in_the_same_order() {
        let mut rng = crate::forest::SplitMix(3);
        let mut unit = || (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
        let mut total = 0;
        for case in 0..300 {
            let n = 1 + case % 60;
            let spread = [0.5, 3.0, 20.0][case % 3];
            let mut legs: Vec<LegDetection> = (0..n)
                .map(|_| {
                    // Positions on a 5 cm lattice now and then, so that equal distances tie.
                    let (x, y) = (unit() * spread, unit() * spread);
                    if case % 4 == 0 {
                        leg((x * 20.0).round() / 20.0, (y * 20.0).round() / 20.0, 0.5)
                    } else {
                        leg(x, y, 0.5)
                    }
                })
                .collect();
            if case % 7 == 0 {
                legs[0].x = f64::NAN;
                legs[n - 1].y = f64::INFINITY;
                legs[n / 2].x = 1e30;
            }
            let narrow: Vec<usize> = (0..n).filter(|i| i % 5 != 3).collect();
            for max in [0.7, 0.05, 0.0, f64::INFINITY, -1.0] {
                let want = all_pairs(&legs, &narrow, max);
                let got = close_pairs(&legs, &narrow, max);
                assert_eq!(
                    got.iter()
                        .map(|p| (p.0.to_bits(), p.1, p.2))
                        .collect::<Vec<_>>(),
                    want.iter()
                        .map(|p| (p.0.to_bits(), p.1, p.2))
                        .collect::<Vec<_>>(),
                    "case {case}, max {max}"
                );
                total += got.len();
            }
        }
        assert!(total > 10_000, "{total} pairs");
    }
}
