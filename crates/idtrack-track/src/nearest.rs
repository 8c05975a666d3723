//! The nearest return to a point among a range of beams, for the neighbourhood features.
//!
//! Visiting every beam of the range costs the beams within a metre of bearing of each segment,
//! which grows with the beam density (quadratic in the beams over a scan). [`ReturnGrid`] files the
//! usable returns of a scan into cells of the search radius, each cell in beam order, so a query
//! costs only the returns of the 3 x 3 cells around the point that lie in the beam range. The
//! result is the same number: the same distances, computed the same way, folded with `min` (exact
//! in any order), and returns left out are at least the radius away, where the search is capped.

use crate::connect::MAX_CELL;
use idtrack_core::LaserScan;
use nalgebra::Vector2;

/// Usable returns of one scan, by cell of side `radius` and, within a cell, by beam.
pub(crate) struct ReturnGrid {
    side: f64,
    keys: Vec<(i64, i64)>,
    /// `members[spans[k].0..spans[k].1]` are the returns of cell `keys[k]`.
    spans: Vec<(usize, usize)>,
    members: Vec<(usize, Vector2<f64>)>,
}

impl ReturnGrid {
    /// A grid for searches of radius `radius` (> 0) over the usable returns of `scan`.
    pub(crate) fn new(scan: &LaserScan, radius: f64) -> Self {
        // Slightly over the radius, so that rounding in `p / side` never puts a return within
        // the radius more than one cell away.
        let side = radius * (1.0 + 1e-6);
        let (pts, _) = scan.points();
        let mut cells: Vec<((i64, i64), usize, Vector2<f64>)> = pts
            .into_iter()
            .filter_map(|(j, p)| {
                let (cx, cy) = ((p.x / side).floor(), (p.y / side).floor());
                (cx.abs() < MAX_CELL && cy.abs() < MAX_CELL).then_some((
                    (cx as i64, cy as i64),
                    j,
                    p.coords,
                ))
            })
            .collect();
        cells.sort_unstable_by_key(|c| (c.0, c.1));
        let mut keys = Vec::new();
        let mut spans: Vec<(usize, usize)> = Vec::new();
        for (k, c) in cells.iter().enumerate() {
            if keys.last() != Some(&c.0) {
                keys.push(c.0);
                spans.push((k, k + 1));
            } else if let Some(s) = spans.last_mut() {
                s.1 = k + 1;
            }
        }
        ReturnGrid {
            side,
            keys,
            spans,
            members: cells.into_iter().map(|c| (c.1, c.2)).collect(),
        }
    }

    fn cell(&self, p: Vector2<f64>) -> (f64, f64) {
        ((p.x / self.side).floor(), (p.y / self.side).floor())
    }

    /// Whether [`Self::nearest`] is exact around `p`: every return within the radius of `p` is
    /// in the grid (returns at [`MAX_CELL`] cells or more are left out; only ranges over 10^9 m).
    pub(crate) fn covers(&self, p: Vector2<f64>) -> bool {
        let (cx, cy) = self.cell(p);
        cx.abs() < MAX_CELL - 2.0 && cy.abs() < MAX_CELL - 2.0
    }

    /// `min(cap, distance from p to the nearest return of a beam in one of `beams`)` (inclusive
    /// beam index ranges), for `cap` at most the grid's radius and `p` that [`Self::covers`].
    pub(crate) fn nearest(&self, p: Vector2<f64>, beams: &[(usize, usize)], cap: f64) -> f64 {
        let (cx, cy) = self.cell(p);
        let (cx, cy) = (cx as i64, cy as i64);
        let mut best = cap;
        for dx in -1..=1 {
            for dy in -1..=1 {
                let Ok(k) = self.keys.binary_search(&(cx + dx, cy + dy)) else {
                    continue;
                };
                let cell = &self.members[self.spans[k].0..self.spans[k].1];
                for &(lo, hi) in beams {
                    let start = cell.partition_point(|m| m.0 < lo);
                    for m in cell[start..].iter().take_while(|m| m.0 <= hi) {
                        best = best.min((m.1 - p).norm());
                    }
                }
            }
        }
        best
    }
}
