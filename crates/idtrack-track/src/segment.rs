//! Laser segmentation: split a scan into clusters of nearby returns.
//!
//! Two returns belong to the same segment when they are closer than the jump distance. As in
//! leg_tracker's `splitConnected`, a return is compared not only with its direct neighbour but with
//! every later return within the beam window that could possibly be that close
//! (`asin(jump / range) / angle_increment` beams). This keeps a leg in one piece when a single beam
//! in its middle is dropped or hits something else, which a plain consecutive-jump split would cut
//! in two. Scans that cover the full circle are joined across the seam. The segments are found
//! without visiting every such pair (`connect`), so the cost stays linear in the beams however
//! dense the scan.

pub use crate::connect::Search;
use crate::connect::{connect, Links};
use idtrack_core::{DroppedBeams, InputError, LaserScan};
use nalgebra::Point2;
use serde::{Deserialize, Serialize};

/// Segmentation parameters. Defaults are leg_tracker's (`cluster_dist_euclid` 0.13 m,
/// `min_points_per_cluster` 3), which its published classifier was trained with.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SegmentConfig {
    /// Maximum Euclidean distance between two returns of one segment, metres.
    pub jump_distance: f64,
    /// Segments with fewer returns are discarded (and counted).
    pub min_points: usize,
    /// Segments with more returns are discarded (walls); `0` disables the limit.
    pub max_points: usize,
}

impl Default for SegmentConfig {
    fn default() -> Self {
        SegmentConfig {
            jump_distance: 0.13,
            min_points: 3,
            max_points: 0,
        }
    }
}

impl SegmentConfig {
    pub fn validate(&self, source: &str) -> Result<(), InputError> {
        if !(self.jump_distance.is_finite() && self.jump_distance > 0.0) {
            return Err(InputError::bad_field(
                source,
                "segment.jump_distance",
                format!("must be > 0, got {}", self.jump_distance),
            ));
        }
        if self.min_points < 1 {
            return Err(InputError::bad_field(
                source,
                "segment.min_points",
                "must be >= 1",
            ));
        }
        Ok(())
    }
}

/// One cluster of returns, in scan order.
#[derive(Debug, Clone, PartialEq)]
pub struct Segment {
    /// Beam index of each return (into `LaserScan::ranges`).
    pub beams: Vec<usize>,
    /// Returns in the scan frame, metres.
    pub points: Vec<Point2<f64>>,
    /// Range of each return, metres.
    pub ranges: Vec<f64>,
}

impl Segment {
    pub fn len(&self) -> usize {
        self.points.len()
    }
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }
    /// Mean of the returns (what leg_tracker calls the cluster position).
    pub fn centroid(&self) -> Point2<f64> {
        let n = self.points.len().max(1) as f64;
        let s = self
            .points
            .iter()
            .fold(nalgebra::Vector2::zeros(), |a, p| a + p.coords);
        Point2::from(s / n)
    }
}

/// The result of segmenting one scan: the segments and what was thrown away.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Segmentation {
    pub segments: Vec<Segment>,
    /// Beams without a usable return, by reason.
    pub dropped: DroppedBeams,
    /// Segments discarded for having fewer than `min_points` (or more than `max_points`) returns.
    pub rejected_segments: usize,
}

/// Splits `scan` into segments. Bad beams (inf, NaN, 0, outside `[range_min, range_max]`) are
/// dropped and counted, never an error; a scan whose header is unusable is an error naming `source`.
pub fn segment_scan(
    scan: &LaserScan,
    cfg: &SegmentConfig,
    source: &str,
) -> Result<Segmentation, InputError> {
    segment_scan_with(scan, cfg, source, Search::Auto)
}

/// [`segment_scan`] with a chosen search for the links (the same segments with any).
pub fn segment_scan_with(
    scan: &LaserScan,
    cfg: &SegmentConfig,
    source: &str,
    search: Search,
) -> Result<Segmentation, InputError> {
    scan.validate(source)?;
    cfg.validate(source)?;
    let (pts, dropped) = scan.points();
    let n_beams = scan.ranges.len();
    let m = pts.len();
    let mut out = Segmentation {
        dropped,
        ..Default::default()
    };
    if m == 0 {
        return Ok(out);
    }
    let inc = (scan.angle_increment as f64).abs();
    let ranges: Vec<f64> = pts.iter().map(|(i, _)| scan.ranges[*i] as f64).collect();
    let full_circle = (n_beams as f64) * inc >= std::f64::consts::TAU - 1.5 * inc;
    let links = Links::new(&pts, &ranges, n_beams, inc, cfg.jump_distance, full_circle);
    let mut dsu = connect(&links, search);
    // Collect clusters in order of their first member.
    let mut label = vec![usize::MAX; m];
    let mut groups: Vec<Vec<usize>> = Vec::new();
    for a in 0..m {
        let r = dsu.find(a);
        if label[r] == usize::MAX {
            label[r] = groups.len();
            groups.push(Vec::new());
        }
        groups[label[r]].push(a);
    }
    for g in groups.iter_mut() {
        // A segment that wraps the seam: put the tail of the scan before its head.
        let first = pts[g[0]].0;
        let last = pts[*g.last().unwrap_or(&g[0])].0;
        if full_circle && last - first > n_beams / 2 {
            g.sort_by_key(|&a| {
                let i = pts[a].0;
                if i < n_beams / 2 {
                    i + n_beams
                } else {
                    i
                }
            });
        }
    }
    for g in groups {
        if g.len() < cfg.min_points || (cfg.max_points > 0 && g.len() > cfg.max_points) {
            out.rejected_segments += 1;
            continue;
        }
        out.segments.push(Segment {
            beams: g.iter().map(|&a| pts[a].0).collect(),
            points: g.iter().map(|&a| pts[a].1).collect(),
            ranges: g.iter().map(|&a| ranges[a]).collect(),
        });
    }
    Ok(out)
}
