//! What the current scan says about a place where a track is predicted but was not detected:
//! the laser saw through it, something static stands in front of it or on it, or something
//! that is not structure hides it.
//!
//! Why: a track coasts through misses so that a person hidden by another person keeps their
//! track and id. From a moving robot most misses are of another kind: the person stepped through
//! a door or behind a desk, or the prediction drifted off into free space. Reporting those tracks
//! puts false people on walls and in empty corridors. The scan tells the cases apart: beams that
//! pass the predicted place mean nobody is there; returns in front of it from mapped structure
//! mean the person is behind a wall; a prediction inside a static cell is inside the structure.
//! Only a hider that is not structure (a person, a moving object) leaves the track reported.

use crate::static_map::StaticMap;
use idtrack_core::{LaserScan, Pose2D};
use nalgebra::Point2;
use serde::{Deserialize, Serialize};

/// What the scan says about one place.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Visibility {
    /// Every beam across the place went on past it: nobody is there.
    SeenThrough,
    /// The place lies in a static cell of the map.
    InStructure,
    /// Every beam across the place stopped short of it, most of them on static structure.
    BehindStructure,
    /// Something in front of or at the place that is not mapped structure (another person,
    /// a moving object), or a mix: the track may well be there.
    Hidden,
    /// Outside the scan's field of view, or beyond its range: the laser cannot see the place.
    OutOfView,
    /// No usable beam across the place (all invalid): the scan cannot say.
    Unknown,
}

impl Visibility {
    /// Whether the scan shows the place empty of people.
    pub fn shows_nobody(self) -> bool {
        matches!(
            self,
            Visibility::SeenThrough | Visibility::InStructure | Visibility::BehindStructure
        )
    }
}

/// When a coasting track is withheld from the output.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct VisibilityConfig {
    /// Off: coasting tracks are reported whatever the scan shows (the behaviour before).
    pub enabled: bool,
    /// Half the width of the band of beams checked across the predicted place, metres: a
    /// person's half-width (0.3 m), so a prediction a little off the person still meets them.
    pub half_width: f64,
    /// A beam counts as passing the place when it ends this much beyond it, and as stopping short
    /// when it ends this much before it, metres: a person's depth and the prediction's spread.
    pub margin: f64,
    /// Also withhold coasting tracks outside the laser's field of view or range. The laser
    /// cannot confirm them, and a benchmark annotated from the scan counts them as false people;
    /// a yaw-only follower turning towards someone behind it wants them.
    pub withhold_out_of_view: bool,
}

impl Default for VisibilityConfig {
    fn default() -> Self {
        VisibilityConfig {
            enabled: true,
            half_width: 0.3,
            margin: 0.3,
            withhold_out_of_view: true,
        }
    }
}

impl VisibilityConfig {
    pub fn validate(&self, source: &str) -> Result<(), idtrack_core::InputError> {
        for (name, v, lo, hi) in [
            ("visibility.half_width", self.half_width, 0.0, 2.0),
            ("visibility.margin", self.margin, 0.0, 2.0),
        ] {
            if !(v.is_finite() && (lo..=hi).contains(&v)) {
                return Err(idtrack_core::InputError::bad_field(
                    source,
                    name,
                    format!("must be in [{lo}, {hi}], got {v}"),
                ));
            }
        }
        Ok(())
    }
}

impl VisibilityConfig {
    /// Whether a coasting track at a place the scan shows as `v` is withheld.
    pub fn withholds(&self, v: Visibility) -> bool {
        v.shows_nobody() || (self.withhold_out_of_view && v == Visibility::OutOfView)
    }
}

/// One scan as seen from the fixed frame, to ask about places in it.
pub struct ScanView<'a> {
    pub scan: &'a LaserScan,
    /// The laser's pose in the fixed frame when the scan was taken.
    pub laser: Pose2D,
    pub map: &'a StaticMap,
    pub config: VisibilityConfig,
}

impl ScanView<'_> {
    /// What the scan says about `p` (fixed frame).
    pub fn at(&self, p: Point2<f64>) -> Visibility {
        if self.map.is_static(p) {
            return Visibility::InStructure;
        }
        let s = self.scan;
        let local = self.laser.inverse_transform_point(p);
        let range = local.x.hypot(local.y);
        let (inc, a0) = (s.angle_increment as f64, s.angle_min as f64);
        if !(range > 1e-3 && inc.is_finite() && inc.abs() > 1e-9 && a0.is_finite()) {
            return Visibility::Unknown;
        }
        let half = (self.config.half_width / range).min(std::f64::consts::FRAC_PI_2);
        let bearing = local.y.atan2(local.x);
        let n = s.ranges.len() as i64;
        // Beam indices across [bearing - half, bearing + half], whichever way the scan turns.
        let (i0, i1) = {
            let a = ((bearing - half - a0) / inc).round();
            let b = ((bearing + half - a0) / inc).round();
            (a.min(b), a.max(b))
        };
        if !(i0.is_finite() && i1.is_finite()) {
            return Visibility::Unknown;
        }
        if i1 < 0.0 || i0 > (n - 1) as f64 || range > s.range_max as f64 {
            return Visibility::OutOfView;
        }
        let (i0, i1) = ((i0 as i64).max(0), (i1 as i64).min(n - 1));
        let (rmin, rmax) = (s.range_min.max(0.0) as f64, s.range_max as f64);
        let m = self.config.margin;
        let (mut beyond, mut short, mut short_static, mut other) = (0usize, 0, 0, 0);
        let iso = self.laser.iso();
        for i in i0..=i1 {
            let r = s.ranges[i as usize] as f64;
            if r.is_nan() || r == 0.0 || r < rmin {
                continue; // no reading: says nothing
            }
            if r == f64::INFINITY || r > rmax {
                // Nothing within range: the beam went past the place if the place is in range.
                if range + m < rmax {
                    beyond += 1;
                }
                continue;
            }
            if r > range + m {
                beyond += 1;
            } else if r < range - m {
                short += 1;
                let a = a0 + inc * i as f64;
                let hit = iso * Point2::new(r * a.cos(), r * a.sin());
                if self.map.is_static(hit) {
                    short_static += 1;
                }
            } else {
                other += 1;
            }
        }
        let used = beyond + short + other;
        if used == 0 {
            Visibility::Unknown
        } else if beyond == used {
            Visibility::SeenThrough
        } else if short == used && 2 * short_static > short {
            Visibility::BehindStructure
        } else {
            Visibility::Hidden
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::static_map::StaticMapConfig;
    use idtrack_core::{Frame, Stamp};

    /// A 270° scan, 0.5° beams, every beam at `f(angle)`.
    fn scan(f: impl Fn(f64) -> f32) -> LaserScan {
        let inc = 0.5f64.to_radians();
        let a0 = -135f64.to_radians();
        LaserScan {
            stamp: Stamp::ZERO,
            frame: Frame::Laser,
            frame_id: String::new(),
            angle_min: a0 as f32,
            angle_increment: inc as f32,
            time_increment: 0.0,
            scan_time: 0.1,
            range_min: 0.05,
            range_max: 20.0,
            ranges: (0..541).map(|i| f(a0 + inc * i as f64)).collect(),
            intensities: vec![],
        }
    }

    fn view<'a>(s: &'a LaserScan, map: &'a StaticMap) -> ScanView<'a> {
        ScanView {
            scan: s,
            laser: Pose2D::new(1.0, 2.0, 0.5),
            map,
            config: VisibilityConfig::default(),
        }
    }

    /// A place 3 m ahead of the laser, in the fixed frame.
    fn ahead(v: &ScanView, r: f64, a: f64) -> Point2<f64> {
        v.laser
            .transform_point(Point2::new(r * a.cos(), r * a.sin()))
    }

    #[test]
    fn beams_past_the_place_see_through_it_and_a_closer_object_hides_it() {
        let map = StaticMap::new(StaticMapConfig::default());
        let far = scan(|_| 8.0);
        let v = view(&far, &map);
        assert_eq!(v.at(ahead(&v, 3.0, 0.2)), Visibility::SeenThrough);
        // A person-sized object 1.5 m out in front of the place: hidden, not structure.
        let blocked = scan(|a| if (a - 0.2).abs() < 0.2 { 1.5 } else { 8.0 });
        let v = view(&blocked, &map);
        assert_eq!(v.at(ahead(&v, 3.0, 0.2)), Visibility::Hidden);
        // Something at the place itself: the track may be there.
        let at = scan(|a| if (a - 0.2).abs() < 0.1 { 3.05 } else { 8.0 });
        let v = view(&at, &map);
        assert_eq!(v.at(ahead(&v, 3.0, 0.2)), Visibility::Hidden);
        // Behind the laser (outside 270°) or beyond its range: out of view.
        assert_eq!(v.at(ahead(&v, 3.0, 3.1)), Visibility::OutOfView);
        assert_eq!(v.at(ahead(&v, 21.0, 0.0)), Visibility::OutOfView);
        // No return within range counts as passing, unless the place is beyond the range.
        let empty = scan(|_| f32::INFINITY);
        let v = view(&empty, &map);
        assert_eq!(v.at(ahead(&v, 3.0, 0.0)), Visibility::SeenThrough);
        assert_eq!(v.at(ahead(&v, 25.0, 0.0)), Visibility::OutOfView);
        let nan = scan(|_| f32::NAN);
        let v = view(&nan, &map);
        assert_eq!(v.at(ahead(&v, 3.0, 0.0)), Visibility::Unknown);
    }

    #[test]
    fn a_mapped_wall_in_front_puts_the_place_behind_structure_and_a_wall_cell_holds_nobody() {
        let mut map = StaticMap::new(StaticMapConfig::default());
        let laser = Pose2D::new(1.0, 2.0, 0.5);
        // A wall 2 m ahead across the whole view, seen for 3 s: it is mapped.
        let wall = scan(|a| (2.0 / a.cos().max(0.2)) as f32);
        for _ in 0..30 {
            map.update(&wall, laser, 0.1, &[]);
        }
        let v = view(&wall, &map);
        assert_eq!(v.at(ahead(&v, 3.5, 0.1)), Visibility::BehindStructure);
        assert_eq!(v.at(ahead(&v, 2.0, 0.0)), Visibility::InStructure);
        assert!(Visibility::BehindStructure.shows_nobody() && !Visibility::Hidden.shows_nobody());
        // The same returns with the map off: something hides the place, it may be a person.
        let off = StaticMap::new(StaticMapConfig {
            enabled: false,
            ..Default::default()
        });
        let v = view(&wall, &off);
        assert_eq!(v.at(ahead(&v, 3.5, 0.1)), Visibility::Hidden);
    }
}
