//! A local map of static structure: the cells of the fixed (odometry) frame that the laser has hit
//! for a long time. Walls, door frames and furniture swept by a moving laser give leg-shaped
//! segments that the classifier calls legs now and then; in the laser frame they move, in the
//! fixed frame they do not. Legs found in a static cell are dropped before they can start or feed a
//! track (as leg_tracker's local occupancy grid does, there by refusing to start tracks outside
//! free space).
//!
//! How it differs from a full occupancy grid: only cells that have been hit are stored (a sparse
//! map: memory grows with the structure in range, not with the area), and free space is learnt by
//! projecting each stored cell into the current scan (a beam that goes further than the cell saw
//! through it) instead of tracing every ray, so an update costs O(beams + stored cells).
//! Evidence is counted in seconds, not scans, so the same structure becomes static after the same
//! time at 7.5 Hz and at 40 Hz.
//!
//! People do not burn in: returns near a confirmed person track are not mapped, so a person who
//! walked and then stands still keeps being tracked.
//!
//! Invariants: every stored cell has log-odds in (0, `max_log_odds`]; cells further than
//! `max_range + 2 m` from the laser are forgotten.

use idtrack_core::{InputError, LaserScan, Pose2D};
use nalgebra::Point2;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;

/// The static-structure map's parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct StaticMapConfig {
    /// Off: legs are never dropped for lying on structure (the behaviour before the map).
    pub enabled: bool,
    /// Cell size, metres. 0.1 m: a leg is 0.1-0.15 m across, and odometry that drifts a few
    /// centimetres between scans still hits the same wall cell.
    pub cell_size: f64,
    /// Log-odds gained per second a cell is hit.
    pub hit_per_s: f64,
    /// Log-odds lost per second a beam sees through a cell. Larger than `hit_per_s`, so a door
    /// that opens or a chair moved away is free again in about a second.
    pub miss_per_s: f64,
    /// A cell is static at or above this log-odds: 2.0 with 1.0 per second is two seconds of
    /// being hit without being seen through. A leg's stance lasts about 0.4 s per step, so a
    /// walking person never reaches it.
    pub static_log_odds: f64,
    /// Log-odds are clamped here, so structure that leaves is forgotten in
    /// `max_log_odds / miss_per_s` seconds.
    pub max_log_odds: f64,
    /// Returns beyond this range are not mapped, metres (the leg detector's 12 m).
    pub max_range: f64,
    /// Returns within this distance of a confirmed person track are not mapped, metres.
    pub track_clearance: f64,
    /// A track that showed two legs but has not walked keeps its place out of the map only
    /// while no static cell (but its own) lies within this distance of it, metres; 0: always.
    /// A door jamb pairs as two legs at the end of its mapped wall; a person stands clear of
    /// structure. 0.1 m (one cell) is ours, measured in docs/tracker.md: it cuts the false
    /// tracks on structure, and costs a person who stands right against structure before
    /// they have walked.
    pub pair_structure_clearance: f64,
}

impl Default for StaticMapConfig {
    fn default() -> Self {
        StaticMapConfig {
            enabled: true,
            cell_size: 0.1,
            hit_per_s: 1.0,
            miss_per_s: 2.0,
            static_log_odds: 2.0,
            max_log_odds: 4.0,
            max_range: 12.0,
            track_clearance: 0.5,
            pair_structure_clearance: 0.1,
        }
    }
}

impl StaticMapConfig {
    pub fn validate(&self, source: &str) -> Result<(), InputError> {
        for (name, v, lo, hi) in [
            ("static_map.cell_size", self.cell_size, 0.01, 1.0),
            ("static_map.hit_per_s", self.hit_per_s, 1e-3, 1e3),
            ("static_map.miss_per_s", self.miss_per_s, 1e-3, 1e3),
            (
                "static_map.static_log_odds",
                self.static_log_odds,
                1e-3,
                1e3,
            ),
            ("static_map.max_log_odds", self.max_log_odds, 1e-3, 1e3),
            ("static_map.max_range", self.max_range, 0.1, 100.0),
            ("static_map.track_clearance", self.track_clearance, 0.0, 5.0),
            (
                "static_map.pair_structure_clearance",
                self.pair_structure_clearance,
                0.0,
                2.0,
            ),
        ] {
            if !(v.is_finite() && (lo..=hi).contains(&v)) {
                return Err(InputError::bad_field(
                    source,
                    name,
                    format!("must be in [{lo}, {hi}], got {v}"),
                ));
            }
        }
        if self.max_log_odds < self.static_log_odds {
            return Err(InputError::bad_field(
                source,
                "static_map.max_log_odds",
                format!(
                    "must be >= static_log_odds ({}), got {}",
                    self.static_log_odds, self.max_log_odds
                ),
            ));
        }
        Ok(())
    }
}

#[derive(Debug, Clone, Copy)]
struct Cell {
    log_odds: f32,
    /// The update that last hit it.
    hit_at: u64,
}

/// The map. Positions are in the fixed frame the tracker tracks in.
#[derive(Debug, Clone)]
pub struct StaticMap {
    config: StaticMapConfig,
    cells: HashMap<(i32, i32), Cell>,
    updates: u64,
}

impl StaticMap {
    pub fn new(config: StaticMapConfig) -> Self {
        StaticMap {
            config,
            cells: HashMap::new(),
            updates: 0,
        }
    }

    pub fn config(&self) -> &StaticMapConfig {
        &self.config
    }

    /// Cells stored (hit recently, not yet seen through).
    pub fn len(&self) -> usize {
        self.cells.len()
    }

    pub fn is_empty(&self) -> bool {
        self.cells.is_empty()
    }

    pub fn clear(&mut self) {
        self.cells.clear();
    }

    fn key(&self, p: Point2<f64>) -> Option<(i32, i32)> {
        let (i, j) = (p.x / self.config.cell_size, p.y / self.config.cell_size);
        let lim = i32::MAX as f64 / 2.0;
        (i.abs() < lim && j.abs() < lim).then(|| (i.floor() as i32, j.floor() as i32))
    }

    /// Whether `p` (fixed frame) lies on static structure.
    pub fn is_static(&self, p: Point2<f64>) -> bool {
        self.config.enabled
            && self
                .key(p)
                .and_then(|k| self.cells.get(&k))
                .is_some_and(|c| c.log_odds as f64 >= self.config.static_log_odds)
    }

    /// Whether a static cell other than `p`'s own lies within `r` metres of `p` (fixed frame):
    /// `p` touches mapped structure.
    pub fn touches_static(&self, p: Point2<f64>, r: f64) -> bool {
        let (Some(own), true) = (self.key(p), self.config.enabled) else {
            return false;
        };
        let cs = self.config.cell_size;
        let n = (r / cs).ceil() as i32;
        for di in -n..=n {
            for dj in -n..=n {
                let k = (own.0 + di, own.1 + dj);
                let Some(c) = self.cells.get(&k).filter(|_| k != own) else {
                    continue;
                };
                if (c.log_odds as f64) < self.config.static_log_odds {
                    continue;
                }
                // The cell's nearest point to p.
                let nx = p.x.clamp(k.0 as f64 * cs, (k.0 + 1) as f64 * cs);
                let ny = p.y.clamp(k.1 as f64 * cs, (k.1 + 1) as f64 * cs);
                if (nx - p.x).powi(2) + (ny - p.y).powi(2) <= r * r {
                    return true;
                }
            }
        }
        false
    }

    /// The cells at or above the static threshold, as cell centres (for drawing).
    pub fn static_cells(&self) -> Vec<Point2<f64>> {
        let cs = self.config.cell_size;
        let mut v: Vec<_> = self
            .cells
            .iter()
            .filter(|(_, c)| c.log_odds as f64 >= self.config.static_log_odds)
            .map(|(k, _)| Point2::new((k.0 as f64 + 0.5) * cs, (k.1 as f64 + 0.5) * cs))
            .collect();
        v.sort_by(|a, b| (a.x, a.y).partial_cmp(&(b.x, b.y)).unwrap());
        v
    }

    /// Adds one scan taken from `laser` (the laser's pose in the fixed frame), `dt` seconds after
    /// the previous one (clamped to [0, 0.5] s so a gap in the data is not read as a long look).
    /// Returns within `track_clearance` of any point of `keep_out` (confirmed people, fixed
    /// frame) are not mapped.
    pub fn update(&mut self, scan: &LaserScan, laser: Pose2D, dt: f64, keep_out: &[Point2<f64>]) {
        if !self.config.enabled {
            return;
        }
        let dt = if dt.is_finite() {
            dt.clamp(0.0, 0.5)
        } else {
            0.0
        };
        self.updates += 1;
        let now = self.updates;
        let cfg = self.config;
        let hit = (cfg.hit_per_s * dt) as f32;
        let miss = (cfg.miss_per_s * dt) as f32;
        let (lo_min, lo_max) = (scan.range_min.max(0.0) as f64, cfg.max_range);
        let clear_sq = cfg.track_clearance * cfg.track_clearance;
        let iso = laser.iso();
        let (a0, inc) = (scan.angle_min as f64, scan.angle_increment as f64);
        for (i, &r) in scan.ranges.iter().enumerate() {
            let r = r as f64;
            if !(r.is_finite() && r >= lo_min && r <= lo_max && r > 0.0) {
                continue;
            }
            let a = a0 + inc * i as f64;
            let p = iso * Point2::new(r * a.cos(), r * a.sin());
            if keep_out.iter().any(|k| (k - p).norm_squared() < clear_sq) {
                continue;
            }
            let Some(k) = self.key(p) else { continue };
            let c = self.cells.entry(k).or_insert(Cell {
                log_odds: 0.0,
                hit_at: 0,
            });
            if c.hit_at != now {
                c.hit_at = now;
                c.log_odds = (c.log_odds + hit).min(cfg.max_log_odds as f32);
            }
        }
        // Free space: a stored cell that a beam of this scan went past was seen through.
        let n = scan.ranges.len();
        let cs = cfg.cell_size;
        let forget = cfg.max_range + 2.0;
        let range_max = scan.range_max as f64;
        let valid_inc = inc.is_finite() && inc.abs() > 1e-9;
        self.cells.retain(|k, c| {
            let centre = Point2::new((k.0 as f64 + 0.5) * cs, (k.1 as f64 + 0.5) * cs);
            let local = iso.inverse_transform_point(&centre);
            let rho = local.coords.norm();
            if rho > forget {
                return false;
            }
            if c.hit_at == now || !valid_inc || rho > lo_max {
                return c.log_odds > 0.0;
            }
            let b = ((local.y.atan2(local.x) - a0) / inc).round();
            if b < 0.0 || b >= n as f64 {
                return true; // outside the field of view: no news
            }
            let r = scan.ranges[b as usize] as f64;
            // +inf is "nothing within range" (REP 117); a return beyond the cell passed it.
            let through = (r == f64::INFINITY || (r.is_finite() && r > range_max))
                || (r.is_finite() && r > rho + cs);
            if through {
                c.log_odds -= miss;
            }
            c.log_odds > 0.0
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use idtrack_core::{Frame, Stamp};

    /// A 360-beam scan from the origin with a wall at x = 3 and everything else out of range.
    fn scan_with(f: impl Fn(f64) -> f32) -> LaserScan {
        let n = 360;
        let inc = std::f64::consts::TAU / n as f64;
        LaserScan {
            stamp: Stamp::ZERO,
            frame: Frame::Laser,
            frame_id: String::new(),
            angle_min: -std::f32::consts::PI,
            angle_increment: inc as f32,
            time_increment: 0.0,
            scan_time: 0.1,
            range_min: 0.1,
            range_max: 20.0,
            ranges: (0..n)
                .map(|i| f(-std::f64::consts::PI + inc * i as f64))
                .collect(),
            intensities: vec![],
        }
    }

    fn wall(a: f64) -> f32 {
        if a.abs() < 0.5 {
            (3.0 / a.cos()) as f32
        } else {
            f32::INFINITY
        }
    }

    #[test]
    fn structure_becomes_static_after_seconds_at_any_rate() {
        for rate in [7.5, 40.0] {
            let mut m = StaticMap::new(StaticMapConfig::default());
            let s = scan_with(wall);
            let p = Point2::new(3.0, 0.05);
            let mut t = 0.0;
            while t < 1.8 {
                m.update(&s, Pose2D::default(), 1.0 / rate, &[]);
                t += 1.0 / rate;
            }
            assert!(!m.is_static(p), "static after 1.8 s at {rate} Hz");
            while t < 2.3 {
                m.update(&s, Pose2D::default(), 1.0 / rate, &[]);
                t += 1.0 / rate;
            }
            assert!(m.is_static(p), "not static after 2.3 s at {rate} Hz");
        }
    }

    #[test]
    fn seen_through_is_forgotten_and_moving_robot_keeps_the_wall_in_place() {
        let mut m = StaticMap::new(StaticMapConfig::default());
        for _ in 0..40 {
            m.update(&scan_with(wall), Pose2D::default(), 0.1, &[]);
        }
        assert!(m.is_static(Point2::new(3.0, 0.0)));
        // The robot drives 1 m towards the wall: the wall is 2 m away in its frame, same cells.
        for _ in 0..10 {
            let s = scan_with(|a| {
                if a.abs() < 0.5 {
                    (2.0 / a.cos()) as f32
                } else {
                    f32::INFINITY
                }
            });
            m.update(&s, Pose2D::new(1.0, 0.0, 0.0), 0.1, &[]);
        }
        assert!(m.is_static(Point2::new(3.0, 0.0)));
        // The wall is gone (a door opened): 2.5 s of seeing through forgets it.
        for _ in 0..25 {
            m.update(&scan_with(|_| f32::INFINITY), Pose2D::default(), 0.1, &[]);
        }
        assert!(!m.is_static(Point2::new(3.0, 0.0)));
        assert!(m.is_empty(), "{} cells left", m.len());
    }

    #[test]
    fn people_tracks_are_not_mapped_and_far_cells_are_dropped() {
        let mut m = StaticMap::new(StaticMapConfig::default());
        let person = Point2::new(3.0, 0.0);
        for _ in 0..40 {
            m.update(&scan_with(wall), Pose2D::default(), 0.1, &[person]);
        }
        assert!(!m.is_static(Point2::new(3.0, 0.0)));
        assert!(m.is_static(Point2::new(3.0, 1.0)));
        // Drive 30 m away: everything is forgotten (memory stays bounded).
        m.update(
            &scan_with(|_| f32::NAN),
            Pose2D::new(40.0, 0.0, 0.0),
            0.1,
            &[],
        );
        assert!(m.is_empty());
    }

    #[test]
    fn a_place_beside_mapped_structure_touches_it_one_clear_of_it_does_not() {
        let mut m = StaticMap::new(StaticMapConfig::default());
        for _ in 0..40 {
            m.update(&scan_with(wall), Pose2D::default(), 0.1, &[]);
        }
        // The wall's cells span x in [3.0, 3.1): a jamb-like place on the wall touches it, as
        // does one 5 cm in front; 0.4 m in front (a person by the wall) does not.
        assert!(m.touches_static(Point2::new(3.05, 0.05), 0.1));
        assert!(m.touches_static(Point2::new(2.95, 0.05), 0.1));
        assert!(!m.touches_static(Point2::new(2.6, 0.05), 0.1));
        // A place whose only static neighbour is its own cell does not touch anything.
        let mut one = StaticMap::new(StaticMapConfig::default());
        // One beam (at 5 degrees) hits a thin post 3.05 m away.
        let at = 5f64.to_radians();
        let post = |a: f64| {
            if (a - at).abs() < 0.005 {
                3.05
            } else {
                f32::INFINITY
            }
        };
        for _ in 0..40 {
            one.update(&scan_with(post), Pose2D::default(), 0.1, &[]);
        }
        let p = Point2::new(3.05 * at.cos(), 3.05 * at.sin());
        assert!(one.is_static(p));
        assert_eq!(one.static_cells().len(), 1);
        assert!(!one.touches_static(p, 0.1));
        let off = StaticMap::new(StaticMapConfig {
            enabled: false,
            ..Default::default()
        });
        assert!(!off.touches_static(Point2::new(3.05, 0.05), 0.1));
    }

    #[test]
    fn bad_config_is_named() {
        let c = StaticMapConfig {
            cell_size: f64::NAN,
            ..Default::default()
        };
        let e = c.validate("f.toml").unwrap_err().to_string();
        assert!(e.contains("static_map.cell_size"), "{e}");
    }
}
