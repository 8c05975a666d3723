//! Clothing colour of tracked people, from the RGB-D camera: the appearance cue the paper's
//! conclusion suggests for re-identifying someone whose face is not visible (a robot following
//! from behind sees the target's back).
//!
//! For each track at the image's stamp, two boxes are projected into the image: the **torso**
//! (shirt) and the **legs** (trousers), bands of the person's height (from the track's head
//! height, or [`AppearanceConfig::default_height_m`]) `2 * half_width_m` wide around the track.
//! Only pixels whose depth is close to the track's are kept (first within `depth_window_m` of the
//! expected front surface, then within `depth_keep_m` of their median), so an occluder in front
//! and the wall or another person behind are left out. The kept pixels' mean colour gives each
//! region's **rg-chromaticity** `(R, G) / (R + G + B)` and brightness `R + G + B`.
//!
//! The lighting (brighter and darker parts of a room, a surface turned away from the light)
//! scales a pixel's three channels alike: chromaticity does not change with it, nor does the ratio
//! of the torso's brightness to the legs' (both are lit alike). So the descriptor is the two
//! chromaticities and that ratio; the absolute brightness is kept only to weigh how far a dark
//! region's chromaticity can be trusted (a channel of a pixel is an integer: at a brightness of 30
//! one grey level moves the chromaticity by 0.03). See [`AppearanceDescriptor::distance`].
//!
//! Pure functions of the images, the camera geometry and the tracks: no ground truth.

use crate::geometry::CameraGeometry;
use crate::snnts::{non_negative, positive};
use idtrack_core::{DepthImage, InputError, RgbImage, Track};
use serde::{Deserialize, Serialize};

/// How regions are cut out of the images. The paper only suggests clothing colour (Sec. VII);
/// every default is ours, from body proportions (the simulator's bodies, which follow adult
/// averages: hip at half the height, shoulders at 0.82 of it) and the depth camera's noise.
/// Deserialises from a partial table (missing fields take their defaults); an unknown field is
/// an error.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AppearanceConfig {
    /// Torso band as fractions of the person's height, bottom and top. Default 0.56-0.76: inside
    /// the shirt (hip 0.5, shoulder 0.82), clear of the belt and the neck.
    pub torso_band: [f64; 2],
    /// Legs band as fractions of the height. Default 0.18-0.42: the thighs and knees (shoes and
    /// floor below).
    pub legs_band: [f64; 2],
    /// Half width of both boxes around the track, metres. Default 0.12: inside a torso's half
    /// width (0.2 m across the shoulders, 0.12 m from the side), so little of the background is
    /// inside.
    pub half_width_m: f64,
    /// Height of a person whose track carries no head height (laser-only tracks), metres.
    /// Default 1.75: an adult's.
    pub default_height_m: f64,
    /// Pixels are first kept within this of the expected depth of the track's front surface,
    /// metres. Default 0.3: tracker error (~0.15 m) plus the body's depth; an occluder farther in
    /// front, or the wall behind, is out.
    pub depth_window_m: f64,
    /// Then within this of the kept pixels' median depth, metres. Default 0.15: a body is about
    /// 0.25 m deep.
    pub depth_keep_m: f64,
    /// Distance from the track's centre to its front surface, metres. Default 0.1: half a
    /// torso's depth.
    pub surface_offset_m: f64,
    /// Fewest kept pixels for a region to count (after `stride`; >= 1). Default 30: ours, enough
    /// for a mean colour.
    pub min_pixels: usize,
    /// The legs count only with at least this share of the torso's kept pixels (legs cut off by
    /// the image's bottom edge, close to the robot, or mostly hidden, give the colour of a few
    /// pixels at their rim). Default 0.5: measured on the simulator, where it removed the
    /// outlying distances between images of one person (`docs/decisions.md`).
    pub legs_min_fraction: f64,
    /// Tracks farther than this from the camera get no descriptor, metres (few pixels, and the
    /// depth camera's noise grows with the square of the range). Default 6: ours.
    pub max_range_m: f64,
    /// Every `stride`-th pixel in both directions is read (speed; 2 reads a quarter; >= 1).
    /// Default 2: ours.
    pub stride: u32,
}

impl Default for AppearanceConfig {
    fn default() -> Self {
        AppearanceConfig {
            torso_band: [0.56, 0.76],
            legs_band: [0.18, 0.42],
            half_width_m: 0.12,
            default_height_m: 1.75,
            depth_window_m: 0.3,
            depth_keep_m: 0.15,
            surface_offset_m: 0.1,
            min_pixels: 30,
            legs_min_fraction: 0.5,
            max_range_m: 6.0,
            stride: 2,
        }
    }
}

impl AppearanceConfig {
    /// Every field in its range; the error names the first field that is not.
    pub fn validate(&self) -> Result<(), InputError> {
        let src = "appearance config";
        for (f, b) in [
            ("torso_band", self.torso_band),
            ("legs_band", self.legs_band),
        ] {
            if !(b[0].is_finite() && b[1].is_finite() && 0.0 <= b[0] && b[0] < b[1] && b[1] <= 1.0)
            {
                return Err(InputError::bad_field(
                    src,
                    f,
                    format!("must be [low, high] with 0 <= low < high <= 1, got {b:?}"),
                ));
            }
        }
        for (f, v) in [
            ("half_width_m", self.half_width_m),
            ("default_height_m", self.default_height_m),
            ("depth_window_m", self.depth_window_m),
            ("depth_keep_m", self.depth_keep_m),
            ("max_range_m", self.max_range_m),
        ] {
            positive(src, f, v)?;
        }
        non_negative(src, "surface_offset_m", self.surface_offset_m)?;
        if !(0.0..=10.0).contains(&self.legs_min_fraction) {
            return Err(InputError::bad_field(
                src,
                "legs_min_fraction",
                format!("must be in [0, 10], got {}", self.legs_min_fraction),
            ));
        }
        if self.min_pixels == 0 {
            return Err(InputError::bad_field(src, "min_pixels", "must be >= 1"));
        }
        if self.stride == 0 {
            return Err(InputError::bad_field(src, "stride", "must be >= 1"));
        }
        Ok(())
    }
}

/// The colour of one region of a person.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RegionColour {
    /// rg-chromaticity `(R, G) / (R + G + B)` of the mean colour: independent of the brightness.
    pub chroma: [f64; 2],
    /// `R + G + B` of the mean colour, 0..765.
    pub brightness: f64,
    /// Pixels it was computed from.
    pub pixels: usize,
}

/// The appearance of one person in one image: shirt and trousers.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AppearanceDescriptor {
    pub torso: RegionColour,
    /// `None` when the legs are out of the image (close to the robot) or hidden.
    pub legs: Option<RegionColour>,
}

/// Spread of a region's chromaticity between images of one person in good light (shading across
/// the body, sensor noise, a few background pixels): the unit of [`AppearanceDescriptor::distance`]
/// for chromaticity (see docs/experiments.md, "Appearance cue", for the measured distances).
pub const CHROMA_SPREAD: f64 = 0.012;
/// Chromaticity uncertainty from a dark region: one grey level of noise on a mean brightness `b`
/// moves the chromaticity by about `1 / b` (per channel noise ~3 levels, averaged over pixels).
pub const CHROMA_DARK: f64 = 1.5;
/// Spread of `ln(torso brightness / legs brightness)` for one person (shading differs between the
/// torso's and the legs' shapes as a person turns).
pub const RATIO_SPREAD: f64 = 0.15;

impl AppearanceDescriptor {
    /// How different two appearances are, in units of their expected spread for one person: the
    /// root mean square over the terms both descriptors have of
    /// * torso chromaticity difference / `sqrt(CHROMA_SPREAD^2 + (CHROMA_DARK / b1)^2 + (CHROMA_DARK / b2)^2)`,
    /// * the same for the legs,
    /// * `ln` torso/legs brightness ratio difference / `RATIO_SPREAD`.
    ///
    /// About 1 for two images of one person; several for people dressed differently. Symmetric,
    /// 0 for identical descriptors, never NaN for descriptors this module made.
    pub fn distance(&self, other: &AppearanceDescriptor) -> f64 {
        let region = |a: &RegionColour, b: &RegionColour| {
            let dc = (a.chroma[0] - b.chroma[0]).hypot(a.chroma[1] - b.chroma[1]);
            let da = CHROMA_DARK / a.brightness.max(1.0);
            let db = CHROMA_DARK / b.brightness.max(1.0);
            let s = (CHROMA_SPREAD * CHROMA_SPREAD + da * da + db * db).sqrt();
            dc / s
        };
        let mut sum = region(&self.torso, &other.torso).powi(2);
        let mut n = 1.0;
        if let (Some(la), Some(lb)) = (&self.legs, &other.legs) {
            sum += region(la, lb).powi(2);
            let r = (self.log_ratio().unwrap_or(0.0) - other.log_ratio().unwrap_or(0.0)).abs();
            sum += (r / RATIO_SPREAD).powi(2);
            n += 2.0;
        }
        (sum / n).sqrt()
    }

    /// `ln(torso brightness / legs brightness)`, independent of the light on the person.
    pub fn log_ratio(&self) -> Option<f64> {
        let l = self.legs?;
        Some((self.torso.brightness.max(1.0) / l.brightness.max(1.0)).ln())
    }
}

/// A running mean of descriptors (of one track, or of one name): the mean chromaticities,
/// brightnesses and count. A name's appearance is learnt as such a mean.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct AppearanceMean {
    torso: [f64; 3],
    legs: [f64; 3],
    /// Descriptors added.
    pub samples: usize,
    /// Of those, with legs.
    pub leg_samples: usize,
    /// Largest weight of the latest sample is `1 / max_weight_samples` (0 = plain mean).
    max_weight_samples: usize,
}

impl AppearanceMean {
    /// A mean that, past `max_weight_samples`, weighs new samples as an exponential average over
    /// that many (a long-held name follows slow changes: a jacket taken off). 0: a plain mean.
    pub fn new(max_weight_samples: usize) -> Self {
        AppearanceMean {
            max_weight_samples,
            ..Default::default()
        }
    }

    pub fn add(&mut self, d: &AppearanceDescriptor) {
        let cap = |n: usize, m: usize| if m > 0 { n.min(m) } else { n };
        self.samples += 1;
        let w = 1.0 / cap(self.samples, self.max_weight_samples) as f64;
        let t = [d.torso.chroma[0], d.torso.chroma[1], d.torso.brightness];
        for (m, x) in self.torso.iter_mut().zip(t) {
            *m += w * (x - *m);
        }
        if let Some(l) = d.legs {
            self.leg_samples += 1;
            let w = 1.0 / cap(self.leg_samples, self.max_weight_samples) as f64;
            let t = [l.chroma[0], l.chroma[1], l.brightness];
            for (m, x) in self.legs.iter_mut().zip(t) {
                *m += w * (x - *m);
            }
        }
    }

    /// The mean as a descriptor (`None` before any sample). Legs only when at least a third of
    /// the samples had them (a mean of a few leg views is not the person's).
    pub fn descriptor(&self) -> Option<AppearanceDescriptor> {
        if self.samples == 0 {
            return None;
        }
        let region = |m: &[f64; 3], n: usize| RegionColour {
            chroma: [m[0], m[1]],
            brightness: m[2],
            pixels: n,
        };
        Some(AppearanceDescriptor {
            torso: region(&self.torso, self.samples),
            legs: (self.leg_samples > 0 && 3 * self.leg_samples >= self.samples)
                .then(|| region(&self.legs, self.leg_samples)),
        })
    }
}

/// Why a track got no descriptor from an image (counted by the caller).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NoDescriptor {
    /// Behind the camera, the torso's centre outside the image, or beyond `max_range_m`.
    NotInView,
    /// Too few torso pixels at the track's depth (occluded, or the track is not on a person).
    TooFewPixels,
    /// The track's position is not finite.
    BadTrack,
}

/// One track's appearance in an image, or why it has none.
pub type TrackAppearance = (u64, Result<AppearanceDescriptor, NoDescriptor>);

/// The appearance of each track in one colour image and the depth image of the same stamp.
/// `tracks` are the tracks' states at the images' stamp. Errors (nothing extracted): images of
/// different sizes or stamps, or of a size other than the camera's.
pub fn extract(
    rgb: &RgbImage,
    depth: &DepthImage,
    camera: &CameraGeometry,
    tracks: &[Track],
    cfg: &AppearanceConfig,
) -> Result<Vec<TrackAppearance>, InputError> {
    let src = "appearance (rgb + depth)";
    rgb.validate("rgb image")?;
    depth.validate("depth image")?;
    if (rgb.width, rgb.height) != (depth.width, depth.height) {
        return Err(InputError::bad_field(
            src,
            "width/height",
            format!(
                "rgb {}x{} and depth {}x{} differ",
                rgb.width, rgb.height, depth.width, depth.height
            ),
        ));
    }
    if (rgb.width, rgb.height) != (camera.info.width, camera.info.height) {
        return Err(InputError::bad_field(
            src,
            "width/height",
            format!(
                "images {}x{} but camera info {}x{}",
                rgb.width, rgb.height, camera.info.width, camera.info.height
            ),
        ));
    }
    if rgb.stamp != depth.stamp {
        return Err(InputError::bad_field(
            src,
            "stamp",
            format!(
                "rgb at {:.3} s, depth at {:.3} s: not one frame",
                rgb.stamp.secs_f64(),
                depth.stamp.secs_f64()
            ),
        ));
    }
    Ok(tracks
        .iter()
        .map(|t| (t.id, track_appearance(rgb, depth, camera, t, cfg)))
        .collect())
}

/// One track's descriptor (see [`extract`]).
fn track_appearance(
    rgb: &RgbImage,
    depth: &DepthImage,
    camera: &CameraGeometry,
    t: &Track,
    cfg: &AppearanceConfig,
) -> Result<AppearanceDescriptor, NoDescriptor> {
    if !(t.x.is_finite() && t.y.is_finite()) {
        return Err(NoDescriptor::BadTrack);
    }
    let range = camera.range(t.x, t.y);
    if range > cfg.max_range_m {
        return Err(NoDescriptor::NotInView);
    }
    // The head's centre is ~0.115 m below the top of the head (the depth detector's z).
    let height = if t.z.is_finite() && t.z > 0.8 {
        t.z + 0.115
    } else {
        cfg.default_height_m
    };
    let mid = 0.5 * (cfg.torso_band[0] + cfg.torso_band[1]) * height;
    if camera.project(t.x, t.y, mid).is_none() {
        return Err(NoDescriptor::NotInView);
    }
    let torso = region(rgb, depth, camera, t, height, cfg.torso_band, cfg)
        .ok_or(NoDescriptor::TooFewPixels)?;
    let legs = region(rgb, depth, camera, t, height, cfg.legs_band, cfg)
        .filter(|l| l.pixels as f64 >= cfg.legs_min_fraction * torso.pixels as f64);
    Ok(AppearanceDescriptor { torso, legs })
}

/// The mean colour of the pixels of one band of a track's body at its depth.
fn region(
    rgb: &RgbImage,
    depth: &DepthImage,
    camera: &CameraGeometry,
    t: &Track,
    height: f64,
    band: [f64; 2],
    cfg: &AppearanceConfig,
) -> Option<RegionColour> {
    let (w, h) = (rgb.width as f64, rgb.height as f64);
    // The box: the band's top and bottom at the track's centre, widened by the lateral extent
    // (perpendicular to the line of sight, in the base frame).
    let (zb, zt) = (band[0] * height, band[1] * height);
    let (dx, dy) = {
        // The line of sight from the camera, in the base frame.
        let (sx, sy) = (t.x - camera.mount.x, t.y - camera.mount.y);
        let n = sx.hypot(sy).max(1e-6);
        (-sy / n * cfg.half_width_m, sx / n * cfg.half_width_m)
    };
    let corners = [
        (t.x + dx, t.y + dy, zb),
        (t.x + dx, t.y + dy, zt),
        (t.x - dx, t.y - dy, zb),
        (t.x - dx, t.y - dy, zt),
    ];
    let mut u0 = f64::INFINITY;
    let mut u1 = f64::NEG_INFINITY;
    let mut v0 = f64::INFINITY;
    let mut v1 = f64::NEG_INFINITY;
    let mut any = false;
    for (x, y, z) in corners {
        // Unclipped projection: a box partly outside the image is cut to it below.
        let p = camera
            .mount
            .optical_to_base()
            .inverse_transform_point(&nalgebra::Point3::new(x, y, z));
        let Some((u, v)) = camera.info.project(&p) else {
            continue;
        };
        any = true;
        u0 = u0.min(u);
        u1 = u1.max(u);
        v0 = v0.min(v);
        v1 = v1.max(v);
    }
    if !any {
        return None;
    }
    let u0 = u0.max(0.0).ceil();
    let v0 = v0.max(0.0).ceil();
    let u1 = u1.min(w - 1.0).floor();
    let v1 = v1.min(h - 1.0).floor();
    if !(u0 <= u1 && v0 <= v1) {
        return None;
    }
    let (u0, u1, v0, v1) = (u0 as u32, u1 as u32, v0 as u32, v1 as u32);
    // Expected optical depth of the front surface.
    let centre = camera
        .mount
        .optical_to_base()
        .inverse_transform_point(&nalgebra::Point3::new(t.x, t.y, 0.5 * (zb + zt)));
    let expected = centre.z - cfg.surface_offset_m;
    let (lo, hi) = (expected - cfg.depth_window_m, expected + cfg.depth_window_m);
    let mut px: Vec<(f32, u32, u32)> = Vec::new();
    let step = cfg.stride as usize;
    for v in (v0..=v1).step_by(step) {
        for u in (u0..=u1).step_by(step) {
            if let Some(d) = depth.metres(u, v) {
                let d = d as f64;
                if (lo..=hi).contains(&d) {
                    px.push((d as f32, u, v));
                }
            }
        }
    }
    if px.len() < cfg.min_pixels {
        return None;
    }
    let mut ds: Vec<f32> = px.iter().map(|p| p.0).collect();
    let mid = ds.len() / 2;
    let median = *ds.select_nth_unstable_by(mid, f32::total_cmp).1 as f64;
    let mut sum = [0f64; 3];
    let mut n = 0usize;
    for &(d, u, v) in &px {
        if (d as f64 - median).abs() <= cfg.depth_keep_m {
            let c = rgb.get(u, v);
            for k in 0..3 {
                sum[k] += c[k] as f64;
            }
            n += 1;
        }
    }
    if n < cfg.min_pixels {
        return None;
    }
    let mean = sum.map(|s| s / n as f64);
    let b = mean[0] + mean[1] + mean[2];
    let chroma = if b > 0.0 {
        [mean[0] / b, mean[1] / b]
    } else {
        [1.0 / 3.0, 1.0 / 3.0]
    };
    Some(RegionColour {
        chroma,
        brightness: b,
        pixels: n,
    })
}
