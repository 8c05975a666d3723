//! Laser segmentation: split a scan into clusters of nearby returns.
//!
//! Two returns belong to the same segment when they are closer than the jump distance. As in
//! leg_tracker's `splitConnected`, a return is compared not only with its direct neighbour but with
//! every later return within the beam window that could possibly be that close
//! (`asin(jump / range) / angle_increment` beams). This keeps a leg in one piece when a single beam
//! in its middle is dropped or hits something else, which a plain consecutive-jump split would cut
//! in two. Scans that cover the full circle are joined across the seam.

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

struct Dsu(Vec<u32>);
impl Dsu {
    fn find(&mut self, mut i: usize) -> usize {
        while self.0[i] as usize != i {
            let p = self.0[i] as usize;
            self.0[i] = self.0[p];
            i = p;
        }
        i
    }
    fn union(&mut self, a: usize, b: usize) {
        let (a, b) = (self.find(a), self.find(b));
        if a != b {
            let (lo, hi) = if a < b { (a, b) } else { (b, a) };
            self.0[hi] = lo as u32;
        }
    }
}

/// Splits `scan` into segments. Bad beams (inf, NaN, 0, outside `[range_min, range_max]`) are
/// dropped and counted, never an error; a scan whose header is unusable is an error naming `source`.
pub fn segment_scan(
    scan: &LaserScan,
    cfg: &SegmentConfig,
    source: &str,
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
    let thr = cfg.jump_distance;
    let thr2 = thr * thr;
    let window = |r: f64| -> usize {
        // Beams further apart than this cannot be within `thr` (distance >= r sin(dtheta)).
        if r <= thr {
            n_beams
        } else {
            ((thr / r).asin() / inc).ceil() as usize + 1
        }
    };
    let ranges: Vec<f64> = pts.iter().map(|(i, _)| scan.ranges[*i] as f64).collect();
    let mut dsu = Dsu((0..m as u32).collect());
    for a in 0..m {
        let (ia, pa) = pts[a];
        let w = window(ranges[a]);
        for (b, (ib, pb)) in pts.iter().enumerate().skip(a + 1) {
            if *ib >= ia + w {
                break;
            }
            if (pa - pb).norm_squared() < thr2 {
                dsu.union(a, b);
            }
        }
    }
    // A 360 degree scan: join the end of the scan with its beginning.
    let full_circle = (n_beams as f64) * inc >= std::f64::consts::TAU - 1.5 * inc;
    if full_circle && m > 1 {
        for a in (0..m).rev() {
            let (ia, pa) = pts[a];
            let w = window(ranges[a]);
            if ia + w < n_beams {
                break;
            }
            for (b, (ib, pb)) in pts.iter().enumerate() {
                if b >= a || ib + n_beams >= ia + w {
                    break;
                }
                if (pa - pb).norm_squared() < thr2 {
                    dsu.union(a, b);
                }
            }
        }
    }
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
