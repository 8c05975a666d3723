//! Geometric features of a laser segment for leg classification.
//!
//! The set of Arras, Mozos and Burgard, "Using Boosted Features for the Detection of People in 2D
//! Range Data" (ICRA 2007), with the extensions leg_tracker (Leigh et al., ICRA 2015) added
//! (inscribed angle statistics, distance, occlusion flags). Jump distances to the neighbouring
//! segments are left out on purpose, as leg_tracker does: they describe the background, not the leg.
//! All lengths are metres, angles radians; every feature is finite for any segment of >= 1 point.

use crate::nearest::ReturnGrid;
use crate::segment::Segment;
use idtrack_core::LaserScan;
use nalgebra::{Matrix2, Point2, Vector2};
use serde::{Deserialize, Serialize};
use std::cell::{Cell, OnceCell};

/// Number of features in [`LegFeatures`].
pub const NUM_FEATURES: usize = 24;

/// Names of the features, in vector order (stable: the model file depends on it).
pub const FEATURE_NAMES: [&str; NUM_FEATURES] = [
    // Arras et al. 2007
    "num_points",              // n: number of returns
    "std_dev",                 // sqrt(sum |p - mean|^2 / (n - 1)): spread around the centroid
    "mean_median_dev",         // mean |p - median| (component-wise median): robust spread
    "width",                   // |p_first - p_last|: chord length
    "linearity",               // sum of squared distances to the total-least-squares line
    "circularity",             // sum of squared residuals (r - |p - c|)^2 of the fitted circle
    "radius",                  // radius of the fitted circle (clamped to 5 m)
    "boundary_length",         // sum |p_{i+1} - p_i|: length of the polyline
    "boundary_regularity",     // std of |p_{i+1} - p_i|
    "mean_curvature", // mean signed curvature 4A/(abc) of consecutive triples (+ = bulges toward sensor)
    "mean_angular_difference", // mean angle at p_i between p_{i-1} and p_{i+1}, oriented, [0, 2pi)
    // leg_tracker / Xavier et al. 2005
    "inscribed_angle_mean", // mean angle at p_i subtended by p_first and p_last (a circle gives a constant)
    "inscribed_angle_std",  // std of that angle
    "distance",             // range of the median point: features change with distance
    "occluded_left", // 1 when the beam before the segment hits something closer (the segment may be cut)
    "occluded_right", // 1 when the beam after the segment hits something closer
    // ours
    "arc_extent", // (beam span) * |angle_increment| * distance: the angular size in metres, independent of resolution
    // scale-normalised shape (ours): the sums above grow with the point count, so the same leg
    // looks different at 1 m and at 4 m; per-point RMS values do not
    "line_rms",           // sqrt(linearity / n): RMS distance to the fitted line, metres
    "circle_rms",         // sqrt(circularity / n): RMS residual of the fitted circle, metres
    "distance_per_point", // distance / n (leg_tracker)
    // neighbourhood (Arras et al.'s jump distances; leg_tracker leaves them out): capped at 1 m,
    // 1 m when there is no return there
    "jump_prev", // distance from the first return to the return of the beam before the segment
    "jump_next", // distance from the last return to the return of the beam after the segment
    "nearest_return", // distance from the centroid to the nearest return outside the segment's beams
    "nearest_return_far_side", // the same on the side (before / after the segment) where it is further
];

/// Cap of the neighbourhood features, metres (what lies further away says nothing about a leg).
const NEIGHBOUR_CAP: f64 = 1.0;

/// The feature vector of one segment (order of [`FEATURE_NAMES`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LegFeatures(pub [f64; NUM_FEATURES]);

impl LegFeatures {
    pub fn get(&self, name: &str) -> Option<f64> {
        FEATURE_NAMES
            .iter()
            .position(|n| *n == name)
            .map(|i| self.0[i])
    }
}

fn cross(a: Vector2<f64>, b: Vector2<f64>) -> f64 {
    a.x * b.y - a.y * b.x
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    let n = v.len();
    if n == 0 {
        0.0
    } else if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// Algebraic (Kasa) circle fit: centre and radius; `None` for collinear or too few points.
pub fn fit_circle(points: &[Point2<f64>]) -> Option<(Point2<f64>, f64)> {
    if points.len() < 3 {
        return None;
    }
    // Centre the data for conditioning, then solve the 3x3 normal equations of
    // x^2 + y^2 + D x + E y + F = 0.
    let n = points.len() as f64;
    let m = points.iter().fold(Vector2::zeros(), |a, p| a + p.coords) / n;
    let mut ata = nalgebra::Matrix3::<f64>::zeros();
    let mut atb = nalgebra::Vector3::<f64>::zeros();
    for p in points {
        let q = p.coords - m;
        let row = nalgebra::Vector3::new(q.x, q.y, 1.0);
        let rhs = -(q.x * q.x + q.y * q.y);
        ata += row * row.transpose();
        atb += row * rhs;
    }
    let sol = ata.lu().solve(&atb)?;
    let (d, e, f) = (sol[0], sol[1], sol[2]);
    let cx = -d / 2.0;
    let cy = -e / 2.0;
    let r2 = cx * cx + cy * cy - f;
    if !(r2.is_finite() && r2 > 0.0) {
        return None;
    }
    Some((Point2::new(cx + m.x, cy + m.y), r2.sqrt()))
}

/// A scan prepared for the features of many of its segments. The nearest-return search visits
/// the beams of each segment's window until that has cost about four passes over the scan's beams;
/// then it builds a grid of the returns, once per scan, and searches that (so the cost stays
/// linear in the beams, and a usual scan never pays for the grid).
pub struct FeatureScan<'a> {
    scan: &'a LaserScan,
    grid: OnceCell<ReturnGrid>,
    /// Beams the windowed search may still visit.
    budget: Cell<usize>,
}

impl<'a> FeatureScan<'a> {
    pub fn new(scan: &'a LaserScan) -> Self {
        FeatureScan {
            scan,
            grid: OnceCell::new(),
            budget: Cell::new(4 * scan.ranges.len()),
        }
    }
    /// Whether a search of `beams` beams should visit them (else: the grid).
    fn visit(&self, beams: usize) -> bool {
        let b = self.budget.get();
        if beams <= DIRECT_MAX_BEAMS as usize || (self.grid.get().is_none() && beams <= b) {
            self.budget.set(b.saturating_sub(beams));
            true
        } else {
            false
        }
    }
    fn grid(&self) -> &ReturnGrid {
        self.grid
            .get_or_init(|| ReturnGrid::new(self.scan, NEIGHBOUR_CAP))
    }
}

/// Computes the features of `seg`, a segment of `scan`. For several segments of one scan use
/// [`compute_scan_features`], which prepares the scan once.
pub fn compute_features(seg: &Segment, scan: &LaserScan) -> LegFeatures {
    compute_scan_features(seg, &FeatureScan::new(scan))
}

/// Computes the features of `seg`, a segment of `scan.scan`.
pub fn compute_scan_features(seg: &Segment, scan: &FeatureScan) -> LegFeatures {
    let fs = scan;
    let scan = fs.scan;
    let p = &seg.points;
    let n = p.len();
    let mut f = [0.0; NUM_FEATURES];
    if n == 0 {
        return LegFeatures(f);
    }
    let nf = n as f64;
    let mean = p.iter().fold(Vector2::zeros(), |a, q| a + q.coords) / nf;
    let mut xs: Vec<f64> = p.iter().map(|q| q.x).collect();
    let mut ys: Vec<f64> = p.iter().map(|q| q.y).collect();
    let med = Vector2::new(median(&mut xs), median(&mut ys));
    let distance = med.norm();

    let sum_sq: f64 = p.iter().map(|q| (q.coords - mean).norm_squared()).sum();
    let std_dev = if n > 1 {
        (sum_sq / (nf - 1.0)).sqrt()
    } else {
        0.0
    };
    let mean_median_dev = p.iter().map(|q| (q.coords - med).norm()).sum::<f64>() / nf;
    let width = (p[0] - p[n - 1]).norm();

    // Linearity: smallest eigenvalue of the scatter matrix is the sum of squared orthogonal residuals.
    let mut scatter = Matrix2::zeros();
    for q in p {
        let d = q.coords - mean;
        scatter += d * d.transpose();
    }
    let eig = scatter.symmetric_eigenvalues();
    let linearity = eig.min().max(0.0);

    let (circularity, radius) = match fit_circle(p) {
        Some((c, r)) => (
            p.iter().map(|q| (r - (q - c).norm()).powi(2)).sum::<f64>(),
            r.min(5.0),
        ),
        None => (0.0, 5.0),
    };

    let steps: Vec<f64> = p.windows(2).map(|w| (w[1] - w[0]).norm()).collect();
    let boundary_length: f64 = steps.iter().sum();
    let boundary_regularity = if steps.len() > 1 {
        let m = boundary_length / steps.len() as f64;
        (steps.iter().map(|s| (s - m).powi(2)).sum::<f64>() / (steps.len() as f64 - 1.0)).sqrt()
    } else {
        0.0
    };

    // Orientation so that "bulging toward the sensor" is positive whatever the scan direction.
    let orient = if scan.angle_increment < 0.0 {
        1.0
    } else {
        -1.0
    };
    let mut curv = 0.0;
    let mut ang = 0.0;
    let mut triples = 0usize;
    for w in p.windows(3) {
        let a = w[0] - w[1];
        let b = w[2] - w[1];
        let c = w[2] - w[0];
        let (la, lb, lc) = (a.norm(), b.norm(), c.norm());
        let turn = cross(w[1] - w[0], w[2] - w[1]) * orient;
        if la * lb * lc > 1e-12 {
            let area2 = cross(a, b).abs(); // twice the triangle area
            curv += turn.signum() * 2.0 * area2 / (la * lb * lc);
        }
        let mut th = (cross(b, a) * orient).atan2(a.dot(&b));
        if th < 0.0 {
            th += std::f64::consts::TAU;
        }
        ang += th;
        triples += 1;
    }
    let (mean_curvature, mean_angular_difference) = if triples > 0 {
        (curv / triples as f64, ang / triples as f64)
    } else {
        (0.0, std::f64::consts::PI)
    };

    let (mut iav_sum, mut iav_sq, mut k) = (0.0, 0.0, 0usize);
    for q in p.iter().take(n.saturating_sub(1)).skip(1) {
        let a = p[0] - q;
        let b = p[n - 1] - q;
        let th = cross(a, b).abs().atan2(a.dot(&b));
        iav_sum += th;
        iav_sq += th * th;
        k += 1;
    }
    let (iav, iav_std) = if k > 0 {
        let m = iav_sum / k as f64;
        let var = if k > 1 {
            ((iav_sq - iav_sum * iav_sum / k as f64) / (k as f64 - 1.0)).max(0.0)
        } else {
            0.0
        };
        (m, var.sqrt())
    } else {
        (std::f64::consts::PI, 0.0)
    };

    let (occ_left, occ_right) = occlusion_flags(seg, scan);
    let inc = (scan.angle_increment as f64).abs();
    let nb = scan.ranges.len().max(1);
    let first = seg.beams[0];
    let last = seg.beams[n - 1];
    let span = if last >= first {
        last - first + 1
    } else {
        last + nb - first + 1
    };
    let arc_extent = span as f64 * inc * distance;

    f[0] = nf;
    f[1] = std_dev;
    f[2] = mean_median_dev;
    f[3] = width;
    f[4] = linearity;
    f[5] = circularity;
    f[6] = radius;
    f[7] = boundary_length;
    f[8] = boundary_regularity;
    f[9] = mean_curvature;
    f[10] = mean_angular_difference;
    f[11] = iav;
    f[12] = iav_std;
    f[13] = distance;
    f[14] = occ_left;
    f[15] = occ_right;
    f[16] = arc_extent;
    f[17] = (linearity / nf).sqrt();
    f[18] = (circularity / nf).sqrt();
    f[19] = distance / nf;
    let (jp, jn, near_prev, near_next) = neighbourhood(seg, fs, mean);
    f[20] = jp;
    f[21] = jn;
    f[22] = near_prev.min(near_next);
    f[23] = near_prev.max(near_next);
    for v in f.iter_mut() {
        if !v.is_finite() {
            *v = 0.0;
        }
    }
    LegFeatures(f)
}

/// Beam `j` (wrapped round a 360 degree scan, `None` past the ends of a narrower one) and its
/// range, when it has a usable return.
fn beam_return(scan: &LaserScan, j: isize) -> Option<(usize, f64)> {
    let nb = scan.ranges.len() as isize;
    let inc = (scan.angle_increment as f64).abs();
    let full = nb as f64 * inc >= std::f64::consts::TAU - 1.5 * inc;
    let j = if (0..nb).contains(&j) {
        j
    } else if full && nb > 0 {
        j.rem_euclid(nb)
    } else {
        return None;
    } as usize;
    let r = scan.ranges[j];
    scan.classify(r).ok().map(|_| (j, r as f64))
}

/// Whether the beams just outside the segment hit something closer than its end points. A dropped
/// beam (no return) does not occlude.
fn occlusion_flags(seg: &Segment, scan: &LaserScan) -> (f64, f64) {
    let nb = scan.ranges.len();
    let n = seg.len();
    if n == 0 || nb == 0 {
        return (0.0, 0.0);
    }
    let flag = |i: usize, step: isize, r: f64| match beam_return(scan, i as isize + step) {
        Some((_, rn)) if rn < r => 1.0,
        _ => 0.0,
    };
    (
        flag(seg.beams[0], -1, seg.ranges[0]),
        flag(seg.beams[n - 1], 1, seg.ranges[n - 1]),
    )
}

/// Beam ranges of up to this many beams are always searched beam by beam: cheaper than the grid.
const DIRECT_MAX_BEAMS: isize = 32;

/// Jump distances to the returns of the beams just outside the segment, and the distances from
/// `centre` to the nearest return before and after the segment's beam span (searched over the
/// beams that can lie within [`NEIGHBOUR_CAP`]). All capped at [`NEIGHBOUR_CAP`].
fn neighbourhood(seg: &Segment, fs: &FeatureScan, centre: Vector2<f64>) -> (f64, f64, f64, f64) {
    let scan = fs.scan;
    let nb = scan.ranges.len();
    let n = seg.len();
    if n == 0 || nb == 0 {
        return (NEIGHBOUR_CAP, NEIGHBOUR_CAP, NEIGHBOUR_CAP, NEIGHBOUR_CAP);
    }
    let inc = (scan.angle_increment as f64).abs();
    let full = nb as f64 * inc >= std::f64::consts::TAU - 1.5 * inc;
    let point = |j: isize| -> Option<Vector2<f64>> {
        let (j, r) = beam_return(scan, j)?;
        let a = scan.angle(j);
        Some(Vector2::new(r * a.cos(), r * a.sin()))
    };
    let first = seg.beams[0] as isize;
    let last = seg.beams[n - 1] as isize;
    let last = if last < first {
        last + nb as isize
    } else {
        last
    };
    let jump = |j: isize, p: Point2<f64>| {
        point(j).map_or(NEIGHBOUR_CAP, |q| (q - p.coords).norm().min(NEIGHBOUR_CAP))
    };
    let jp = jump(first - 1, seg.points[0]);
    let jn = jump(last + 1, seg.points[n - 1]);
    let d = centre.norm();
    let window = if d <= NEIGHBOUR_CAP {
        nb
    } else {
        (((NEIGHBOUR_CAP / d).asin() / inc).ceil() as usize).saturating_add(1)
    };
    // Never so far round a 360 degree scan that the search comes back into the segment.
    let span = (last - first + 1) as usize;
    let window = window.min(nb.saturating_sub(span) / 2) as isize;
    let near = |dir: isize, from: isize| {
        if !fs.visit(window as usize) && fs.grid().covers(centre) {
            let (lo, hi) = if dir < 0 {
                (from - window, from - 1)
            } else {
                (from + 1, from + window)
            };
            fs.grid()
                .nearest(centre, &beam_ranges(lo, hi, nb, full), NEIGHBOUR_CAP)
        } else {
            (1..=window)
                .filter_map(|k| point(from + dir * k))
                .map(|q| (q - centre).norm())
                .fold(NEIGHBOUR_CAP, f64::min)
        }
    };
    (jp, jn, near(-1, first), near(1, last))
}

/// The beams `lo..=hi` (`hi - lo < nb`) as inclusive ranges of beam indices: wrapped round a 360
/// degree scan (at most two ranges), cut at the ends of a narrower one (as [`beam_return`]).
fn beam_ranges(lo: isize, hi: isize, nb: usize, full: bool) -> Vec<(usize, usize)> {
    let nbi = nb as isize;
    if full {
        let start = lo.rem_euclid(nbi);
        let end = start + (hi - lo);
        if end < nbi {
            vec![(start as usize, end as usize)]
        } else {
            vec![(start as usize, nb - 1), (0, (end - nbi) as usize)]
        }
    } else {
        let (lo, hi) = (lo.max(0), hi.min(nbi - 1));
        if lo <= hi {
            vec![(lo as usize, hi as usize)]
        } else {
            Vec::new()
        }
    }
}
