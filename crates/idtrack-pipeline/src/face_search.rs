//! Track-guided face search: where in an image the tracker says faces can be.
//!
//! A face detector's cost grows with the pixels it scans; an MTCNN pyramid over a 640x480 image
//! costs most of a frame's budget. The tracker already knows where the people are (base frame,
//! laser rate), so each confirmed track's head is projected into the image and only those
//! regions are scanned; a slow full-frame sweep finds the people the tracker does not have yet.
//! Cost then grows with the number of people, not with pixels.

use idtrack_core::{InputError, Stamp, Track};
use idtrack_fusion::CameraGeometry;
use nalgebra::Point3;
use serde::{Deserialize, Serialize};

/// Where the face detector looks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SearchKind {
    /// The whole of every image (the paper's recogniser).
    #[default]
    Full,
    /// The projected heads of the tracker's confirmed tracks, plus a full-frame sweep every
    /// `faces.tracks.sweep_period_s`.
    Tracks,
}

/// The head regions of `faces.search = "tracks"`.
///
/// Head heights: a face box spans from the chin to the top of the head, about 0.23 m (the
/// simulator's `HEAD_HEIGHT` is 0.235 m; adult head height in Pheasant's *Bodyspace* tables is
/// 0.21-0.25 m). Adult stature runs from about 1.50 m (5th percentile women) to 1.95 m (99th
/// percentile men) in the same tables; the simulator accepts people of 1.0-2.3 m and its
/// scenarios use 1.60-1.85 m. So the default range 1.25-2.0 m (chin of a 1.50 m person to the
/// top of a 2.0 m person) holds every standing adult's face; a seated or shorter person needs a
/// lower `head_min_z_m` (the full-frame sweep still finds them, at its slower rate).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct TrackSearchSettings {
    /// Lowest point of a face above the floor, metres.
    pub head_min_z_m: f64,
    /// Highest point of a face above the floor, metres.
    pub head_max_z_m: f64,
    /// Half the head's width, metres (adult head breadth is about 0.16 m).
    pub head_half_width_m: f64,
    /// Added on every side of the head for the track's position error and the robot's and the
    /// person's motion between the scan and the image, metres.
    pub margin_m: f64,
    /// A region is grown to at least this many pixels a side (the detector needs context
    /// around a small face).
    pub min_region_px: u32,
    /// A full-frame sweep at least this often, seconds of data time (people the tracker does
    /// not have yet).
    pub sweep_period_s: f64,
    /// A region is shrunk before detection until the smallest face its tracks can show (a face
    /// 1.5 x `head_half_width_m` wide at the track's range plus `margin_m`) is this many times
    /// the detector's smallest face. The detector's cost falls with the square of the scale; 1.6
    /// leaves a face at the far margin well above the detector's limit. A large value turns
    /// shrinking off.
    pub face_over_min: f64,
}

impl Default for TrackSearchSettings {
    fn default() -> Self {
        TrackSearchSettings {
            head_min_z_m: 1.25,
            head_max_z_m: 2.0,
            head_half_width_m: 0.1,
            margin_m: 0.25,
            min_region_px: 64,
            sweep_period_s: 1.0,
            face_over_min: 1.6,
        }
    }
}

impl TrackSearchSettings {
    pub fn validate(&self, section: &str) -> Result<(), InputError> {
        let bad = |field: &str, msg: String| Err(InputError::bad_field(section, field, msg));
        let (lo, hi) = (self.head_min_z_m, self.head_max_z_m);
        if !(lo.is_finite() && hi.is_finite() && lo >= 0.0 && hi > lo) {
            return bad(
                "head_min_z_m",
                format!("needs 0 <= head_min_z_m < head_max_z_m, got {lo} and {hi}"),
            );
        }
        for (field, v) in [
            ("head_half_width_m", self.head_half_width_m),
            ("margin_m", self.margin_m),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return bad(field, format!("must be >= 0 metres, got {v}"));
            }
        }
        let p = self.sweep_period_s;
        if !(p.is_finite() && p > 0.0) {
            return bad("sweep_period_s", format!("must be > 0 seconds, got {p}"));
        }
        let f = self.face_over_min;
        if !(f.is_finite() && f >= 1.0) {
            return bad("face_over_min", format!("must be >= 1, got {f}"));
        }
        Ok(())
    }
}

/// What the face source is told about one confirmed track at an image's stamp.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackHint {
    pub id: u64,
    /// Base frame, metres, at `stamp`.
    pub x: f64,
    pub y: f64,
    pub vx: f64,
    pub vy: f64,
    pub stamp: Stamp,
    /// The fusion has a name for the track.
    pub named: bool,
    /// The fusion doubts the name (its confidence is below the follower's threshold).
    pub in_doubt: bool,
    /// The tracker predicted the track this update (occluded, or no detection).
    pub coasting: bool,
}

impl TrackHint {
    /// A tracker track with what the fusion says of it (`name_confidence` is `None` when the
    /// fusion has no name for it).
    pub fn new(t: &Track, name_confidence: Option<f64>, doubt_below: f64) -> Self {
        TrackHint {
            id: t.id,
            x: t.x,
            y: t.y,
            vx: t.vx,
            vy: t.vy,
            stamp: t.stamp,
            named: name_confidence.is_some(),
            in_doubt: name_confidence.is_some_and(|c| c < doubt_below),
            coasting: t.is_occluded || t.misses > 0,
        }
    }

    /// The position at `stamp`, moved with the track's velocity, forward or back (by at most
    /// 0.25 s: a track older or newer than that is not extrapolated further).
    pub fn at(&self, stamp: Stamp) -> (f64, f64) {
        let dt = stamp.secs_since(self.stamp).clamp(-0.25, 0.25);
        (self.x + self.vx * dt, self.y + self.vy * dt)
    }
}

/// A pixel rectangle, `[x0, x1) x [y0, y1)`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PixelRect {
    pub x0: u32,
    pub y0: u32,
    pub x1: u32,
    pub y1: u32,
}

impl PixelRect {
    pub fn width(&self) -> u32 {
        self.x1 - self.x0
    }
    pub fn height(&self) -> u32 {
        self.y1 - self.y0
    }
    pub fn area(&self) -> u64 {
        self.width() as u64 * self.height() as u64
    }
    pub fn overlaps(&self, o: &PixelRect) -> bool {
        self.x0 < o.x1 && o.x0 < self.x1 && self.y0 < o.y1 && o.y0 < self.y1
    }
    pub fn union(&self, o: &PixelRect) -> PixelRect {
        PixelRect {
            x0: self.x0.min(o.x0),
            y0: self.y0.min(o.y0),
            x1: self.x1.max(o.x1),
            y1: self.y1.max(o.y1),
        }
    }
    pub fn contains(&self, u: f64, v: f64) -> bool {
        u >= self.x0 as f64 && u < self.x1 as f64 && v >= self.y0 as f64 && v < self.y1 as f64
    }
}

/// One track's head in the image: the padded, clipped region and the column of its centre.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProjectedHead {
    pub id: u64,
    pub rect: PixelRect,
    /// Pixel column of the head's centre line (may lie outside `rect` only when clipped).
    pub u: f64,
    /// Width of the smallest face the track can show, pixels (at its range plus the margin).
    pub face_px: f64,
}

/// The head region of one track at `stamp`; `None` when it is behind the camera or wholly
/// outside the image.
pub fn project_head(
    hint: &TrackHint,
    stamp: Stamp,
    camera: &CameraGeometry,
    s: &TrackSearchSettings,
) -> Option<ProjectedHead> {
    let (x, y) = hint.at(stamp);
    // Sideways in the base frame, across the camera's line of sight to the track.
    let (dx, dy) = (x - camera.mount.x, y - camera.mount.y);
    let d = dx.hypot(dy);
    if d < 1e-6 {
        return None;
    }
    let (along_x, along_y) = (dx / d, dy / d);
    let (side_x, side_y) = (-along_y, along_x);
    let half = s.head_half_width_m + s.margin_m;
    let optical_from_base = camera.mount.optical_to_base().inverse();
    let (mut u0, mut v0, mut u1, mut v1) = (
        f64::INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
    );
    for side in [-half, half] {
        for along in [-s.margin_m, s.margin_m] {
            for z in [s.head_min_z_m - s.margin_m, s.head_max_z_m + s.margin_m] {
                let p = Point3::new(
                    x + side * side_x + along * along_x,
                    y + side * side_y + along * along_y,
                    z,
                );
                let o = optical_from_base.transform_point(&p);
                // A corner within 0.1 m of the camera plane projects without bound.
                if o.z < 0.1 {
                    return None;
                }
                let (u, v) = camera.info.project(&o)?;
                u0 = u0.min(u);
                u1 = u1.max(u);
                v0 = v0.min(v);
                v1 = v1.max(v);
            }
        }
    }
    let u = camera
        .info
        .project(&optical_from_base.transform_point(&Point3::new(
            x,
            y,
            0.5 * (s.head_min_z_m + s.head_max_z_m),
        )))?
        .0;
    let rect = grown_and_clipped(u0, v0, u1, v1, s.min_region_px, camera)?;
    let face_px = camera.info.fx * 1.5 * s.head_half_width_m / (d + s.margin_m);
    Some(ProjectedHead {
        id: hint.id,
        rect,
        u,
        face_px,
    })
}

/// `[u0, u1] x [v0, v1]` grown about its centre to `min_px` a side, then clipped to the image.
fn grown_and_clipped(
    u0: f64,
    v0: f64,
    u1: f64,
    v1: f64,
    min_px: u32,
    camera: &CameraGeometry,
) -> Option<PixelRect> {
    let (w, h) = (camera.info.width as f64, camera.info.height as f64);
    let grow = |a: f64, b: f64| {
        let short = (min_px as f64 - (b - a)).max(0.0) / 2.0;
        (a - short, b + short)
    };
    let (u0, u1) = grow(u0, u1);
    let (v0, v1) = grow(v0, v1);
    let (x0, x1) = (u0.floor().clamp(0.0, w), u1.ceil().clamp(0.0, w));
    let (y0, y1) = (v0.floor().clamp(0.0, h), v1.ceil().clamp(0.0, h));
    (x1 - x0 >= 1.0 && y1 - y0 >= 1.0).then_some(PixelRect {
        x0: x0 as u32,
        y0: y0 as u32,
        x1: x1 as u32,
        y1: y1 as u32,
    })
}

/// Rectangles with every overlapping pair replaced by their union (repeated until none overlap),
/// so no pixel is scanned twice and a face on a seam is seen whole.
pub fn merge_overlapping(mut rects: Vec<PixelRect>) -> Vec<PixelRect> {
    loop {
        let mut merged = false;
        'outer: for i in 0..rects.len() {
            for j in i + 1..rects.len() {
                if rects[i].overlaps(&rects[j]) {
                    let u = rects[i].union(&rects[j]);
                    rects.swap_remove(j);
                    rects[i] = u;
                    merged = true;
                    break 'outer;
                }
            }
        }
        if !merged {
            return rects;
        }
    }
}

/// Tracks whose heading from the camera is within `deg` of another's: people crossing in front
/// of each other, where a face can be matched to the wrong track.
pub fn crossing_ids(
    hints: &[TrackHint],
    stamp: Stamp,
    camera: &CameraGeometry,
    deg: f64,
) -> Vec<u64> {
    let headings: Vec<(u64, f64)> = hints
        .iter()
        .map(|h| {
            let (x, y) = h.at(stamp);
            (h.id, camera.point_heading(x, y, camera.mount.z))
        })
        .collect();
    let lim = deg.to_radians();
    headings
        .iter()
        .filter(|(id, a)| {
            headings.iter().any(|(other, b)| {
                let diff = (a - b + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
                    - std::f64::consts::PI;
                other != id && diff.abs() < lim
            })
        })
        .map(|(id, _)| *id)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use idtrack_core::{CameraInfo, SensorMount};

    fn camera() -> CameraGeometry {
        CameraGeometry::new(
            CameraInfo::d435_640x480(),
            SensorMount {
                x: 0.1,
                y: 0.0,
                z: 1.2,
                yaw: 0.0,
                pitch: 0.0,
            },
        )
    }

    fn hint(id: u64, x: f64, y: f64) -> TrackHint {
        TrackHint {
            id,
            x,
            y,
            vx: 0.0,
            vy: 0.0,
            stamp: Stamp::ZERO,
            named: false,
            in_doubt: false,
            coasting: false,
        }
    }

    #[test]
    fn a_head_ahead_projects_to_a_region_around_its_column_above_the_centre() {
        let cam = camera();
        let s = TrackSearchSettings::default();
        let h = project_head(&hint(1, 3.1, 0.0), Stamp::ZERO, &cam, &s).unwrap();
        // Straight ahead: the principal column, inside the region; the face (1.25-2.0 m) is
        // above the camera (1.2 m), so the region sits in the upper half but for the margin
        // (0.25 m below 1.25 m is 0.2 m below the camera: ~28 px at 2.75 m).
        assert!((h.u - cam.info.cx).abs() < 1e-6, "{h:?}");
        assert!(h.rect.contains(h.u, cam.info.cy - 1.0));
        assert!(h.rect.y1 as f64 <= cam.info.cy + 35.0, "{h:?}");
        assert!(h.rect.y0 as f64 >= cam.info.cy - 250.0, "{h:?}");
        // (0.1 + 0.25) * 2 = 0.7 m wide, at the near margin 2.75 m from the camera.
        let want = 0.7 / 2.75 * cam.info.fx;
        assert!(
            (h.rect.width() as f64 - want).abs() < 0.25 * want,
            "{h:?} vs {want}"
        );
        // Behind the camera: nothing.
        assert!(project_head(&hint(2, -2.0, 0.0), Stamp::ZERO, &cam, &s).is_none());
    }

    #[test]
    fn a_track_is_moved_to_the_image_stamp_both_ways_by_at_most_a_quarter_second() {
        let h = TrackHint {
            vx: 1.0,
            vy: -2.0,
            stamp: Stamp::from_secs_f64(10.0),
            ..hint(1, 3.0, 0.0)
        };
        let at = |t: f64| h.at(Stamp::from_secs_f64(t));
        let near = |a: (f64, f64), b: (f64, f64)| (a.0 - b.0).hypot(a.1 - b.1) < 1e-9;
        assert!(near(at(10.1), (3.1, -0.2)));
        // An image older than the scan: the track is moved back.
        assert!(near(at(9.9), (2.9, 0.2)));
        assert!(near(at(12.0), (3.25, -0.5)));
        assert!(near(at(8.0), (2.75, 0.5)));
    }

    #[test]
    fn overlapping_regions_merge_and_crossing_tracks_are_found() {
        let r = |x0, x1| PixelRect {
            x0,
            y0: 0,
            x1,
            y1: 10,
        };
        let m = merge_overlapping(vec![r(0, 10), r(50, 60), r(5, 20), r(19, 30)]);
        assert_eq!(m.len(), 2);
        assert!(m.contains(&r(0, 30)) && m.contains(&r(50, 60)), "{m:?}");
        let cam = camera();
        let hs = [hint(1, 3.0, 0.0), hint(2, 4.0, 0.1), hint(3, 2.0, 2.0)];
        let mut ids = crossing_ids(&hs, Stamp::ZERO, &cam, 5.0);
        ids.sort();
        assert_eq!(ids, [1, 2]);
    }
}
