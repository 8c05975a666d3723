//! Sensor messages, modelled on `sensor_msgs/LaserScan`, `sensor_msgs/Image` and
//! `sensor_msgs/CameraInfo`.

use crate::error::InputError;
use crate::geometry::Frame;
use crate::time::Stamp;
use nalgebra::{Point2, Point3};
use serde::{Deserialize, Serialize};

/// A planar laser scan, as `sensor_msgs/LaserScan`. Ranges may hold `inf`, `NaN`, `0` or values
/// outside `[range_min, range_max]`: these are "no return" and consumers drop and count them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LaserScan {
    pub stamp: Stamp,
    pub frame: Frame,
    /// The ROS header's `frame_id` as recorded (`base_scan`, `laser`, ...), for transform lookups;
    /// empty when unknown. `frame` is what idtrack makes of it.
    #[serde(default)]
    pub frame_id: String,
    pub angle_min: f32,
    pub angle_increment: f32,
    /// Time between beams, seconds (0 if unknown).
    pub time_increment: f32,
    /// Time between scans, seconds (0 if unknown).
    pub scan_time: f32,
    pub range_min: f32,
    pub range_max: f32,
    pub ranges: Vec<f32>,
    /// Optional intensities; empty when the sensor gives none.
    pub intensities: Vec<f32>,
}

/// Why a laser beam was dropped.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct DroppedBeams {
    pub non_finite: usize,
    pub zero: usize,
    pub below_min: usize,
    pub above_max: usize,
}

impl DroppedBeams {
    pub fn total(&self) -> usize {
        self.non_finite + self.zero + self.below_min + self.above_max
    }
}

impl LaserScan {
    /// The frame name to write in a ROS header: the recorded `frame_id`, else `frame`'s name.
    pub fn frame_name(&self) -> &str {
        if self.frame_id.is_empty() {
            self.frame.ros_name()
        } else {
            &self.frame_id
        }
    }
    pub fn angle(&self, i: usize) -> f64 {
        self.angle_min as f64 + i as f64 * self.angle_increment as f64
    }
    pub fn angle_max(&self) -> f64 {
        self.angle(self.ranges.len().saturating_sub(1))
    }

    /// Checks the header fields so that later stages can trust them. `source` names the file or topic.
    pub fn validate(&self, source: &str) -> Result<(), InputError> {
        if !self.angle_min.is_finite() {
            return Err(InputError::bad_field(source, "angle_min", "not finite"));
        }
        if !self.angle_increment.is_finite() || self.angle_increment == 0.0 {
            return Err(InputError::bad_field(
                source,
                "angle_increment",
                format!("must be finite and non-zero, got {}", self.angle_increment),
            ));
        }
        if !self.range_min.is_finite() || self.range_min < 0.0 {
            return Err(InputError::bad_field(
                source,
                "range_min",
                format!("must be >= 0, got {}", self.range_min),
            ));
        }
        if self.range_max.is_nan() || self.range_max <= self.range_min {
            return Err(InputError::bad_field(
                source,
                "range_max",
                format!(
                    "must exceed range_min ({}), got {}",
                    self.range_min, self.range_max
                ),
            ));
        }
        if !self.intensities.is_empty() && self.intensities.len() != self.ranges.len() {
            return Err(InputError::SizeMismatch {
                source_name: source.into(),
                field: "intensities".into(),
                expected: self.ranges.len(),
                found: self.intensities.len(),
            });
        }
        Ok(())
    }

    /// Whether beam `i` is a usable return, and if not, why.
    pub fn classify(&self, r: f32) -> Result<(), BeamDrop> {
        if !r.is_finite() {
            Err(BeamDrop::NonFinite)
        } else if r == 0.0 {
            Err(BeamDrop::Zero)
        } else if r < self.range_min {
            Err(BeamDrop::BelowMin)
        } else if r > self.range_max {
            Err(BeamDrop::AboveMax)
        } else {
            Ok(())
        }
    }

    /// Usable returns as `(beam index, point in the scan frame)`, with counts of the dropped beams.
    pub fn points(&self) -> (Vec<(usize, Point2<f64>)>, DroppedBeams) {
        let mut out = Vec::with_capacity(self.ranges.len());
        let mut dropped = DroppedBeams::default();
        for (i, &r) in self.ranges.iter().enumerate() {
            match self.classify(r) {
                Ok(()) => {
                    let a = self.angle(i);
                    let r = r as f64;
                    out.push((i, Point2::new(r * a.cos(), r * a.sin())));
                }
                Err(BeamDrop::NonFinite) => dropped.non_finite += 1,
                Err(BeamDrop::Zero) => dropped.zero += 1,
                Err(BeamDrop::BelowMin) => dropped.below_min += 1,
                Err(BeamDrop::AboveMax) => dropped.above_max += 1,
            }
        }
        (out, dropped)
    }
}

/// Reason a beam carries no return.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BeamDrop {
    NonFinite,
    Zero,
    BelowMin,
    AboveMax,
}

/// Pinhole intrinsics, as the useful part of `sensor_msgs/CameraInfo` (no distortion: the simulator
/// and RealSense aligned streams are rectified).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CameraInfo {
    pub width: u32,
    pub height: u32,
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
}

impl CameraInfo {
    /// Intrinsics for a given image size and horizontal field of view, square pixels, centred.
    pub fn from_hfov(width: u32, height: u32, hfov_rad: f64) -> Self {
        let fx = width as f64 / 2.0 / (hfov_rad / 2.0).tan();
        CameraInfo {
            width,
            height,
            fx,
            fy: fx,
            cx: (width as f64 - 1.0) / 2.0,
            cy: (height as f64 - 1.0) / 2.0,
        }
    }
    /// A RealSense D435 colour stream at 640x480 (about 69 deg horizontal field of view).
    pub fn d435_640x480() -> Self {
        Self::from_hfov(640, 480, 69.4f64.to_radians())
    }
    pub fn hfov(&self) -> f64 {
        2.0 * (self.width as f64 / 2.0 / self.fx).atan()
    }
    pub fn validate(&self, source: &str) -> Result<(), InputError> {
        if self.width == 0 || self.height == 0 {
            return Err(InputError::bad_field(
                source,
                "width/height",
                "image size must be non-zero",
            ));
        }
        for (name, v) in [("fx", self.fx), ("fy", self.fy)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(InputError::bad_field(
                    source,
                    name,
                    format!("focal length must be > 0, got {v}"),
                ));
            }
        }
        for (name, v) in [("cx", self.cx), ("cy", self.cy)] {
            if !v.is_finite() {
                return Err(InputError::bad_field(source, name, "not finite"));
            }
        }
        Ok(())
    }
    /// Project a point in the optical frame to pixel coordinates; `None` behind the camera.
    pub fn project(&self, p: &Point3<f64>) -> Option<(f64, f64)> {
        if p.z <= 1e-9 {
            return None;
        }
        Some((self.fx * p.x / p.z + self.cx, self.fy * p.y / p.z + self.cy))
    }
    /// Back-project pixel (u, v) at depth `z` (along the optical axis) into the optical frame.
    pub fn unproject(&self, u: f64, v: f64, z: f64) -> Point3<f64> {
        Point3::new((u - self.cx) * z / self.fx, (v - self.cy) * z / self.fy, z)
    }
    /// Heading of a pixel column in the camera's body frame, counter-clockwise positive (left of
    /// centre is positive), i.e. `atan2(-(u - cx), fx)`. SNNTS compares this to `atan2(y, x)` of
    /// tracks.
    pub fn column_heading(&self, u: f64) -> f64 {
        (-(u - self.cx)).atan2(self.fx)
    }
}

/// Depth pixel storage: RealSense gives `16UC1` millimetres, many pipelines use `32FC1` metres.
/// Both are accepted everywhere; 0 (or NaN) means no measurement.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum DepthData {
    /// Metres, `32FC1`.
    F32(Vec<f32>),
    /// Millimetres, `16UC1`.
    U16Mm(Vec<u16>),
}

/// A depth image aligned to the colour image (same intrinsics).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DepthImage {
    pub stamp: Stamp,
    pub width: u32,
    pub height: u32,
    pub data: DepthData,
}

impl DepthImage {
    pub fn validate(&self, source: &str) -> Result<(), InputError> {
        let n = self.width as usize * self.height as usize;
        let found = match &self.data {
            DepthData::F32(v) => v.len(),
            DepthData::U16Mm(v) => v.len(),
        };
        if found != n {
            return Err(InputError::SizeMismatch {
                source_name: source.into(),
                field: "data".into(),
                expected: n,
                found,
            });
        }
        Ok(())
    }
    /// Depth at (u, v) in metres; `None` when there is no valid measurement or out of bounds.
    #[inline]
    pub fn metres(&self, u: u32, v: u32) -> Option<f32> {
        if u >= self.width || v >= self.height {
            return None;
        }
        let i = (v * self.width + u) as usize;
        let d = match &self.data {
            DepthData::F32(d) => *d.get(i)?,
            DepthData::U16Mm(d) => *d.get(i)? as f32 / 1000.0,
        };
        (d.is_finite() && d > 0.0).then_some(d)
    }
    /// The whole image as metres (0 for no measurement).
    pub fn to_metres(&self) -> Vec<f32> {
        match &self.data {
            DepthData::F32(d) => d
                .iter()
                .map(|&x| if x.is_finite() && x > 0.0 { x } else { 0.0 })
                .collect(),
            DepthData::U16Mm(d) => d.iter().map(|&x| x as f32 / 1000.0).collect(),
        }
    }
}

/// An 8-bit RGB image, row-major, `rgb8` encoding.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RgbImage {
    pub stamp: Stamp,
    pub width: u32,
    pub height: u32,
    /// `width * height * 3` bytes.
    pub data: Vec<u8>,
}

impl RgbImage {
    pub fn new(stamp: Stamp, width: u32, height: u32) -> Self {
        RgbImage {
            stamp,
            width,
            height,
            data: vec![0; width as usize * height as usize * 3],
        }
    }
    pub fn validate(&self, source: &str) -> Result<(), InputError> {
        let n = self.width as usize * self.height as usize * 3;
        if self.data.len() != n {
            return Err(InputError::SizeMismatch {
                source_name: source.into(),
                field: "data".into(),
                expected: n,
                found: self.data.len(),
            });
        }
        Ok(())
    }
    #[inline]
    pub fn get(&self, u: u32, v: u32) -> [u8; 3] {
        let i = (v as usize * self.width as usize + u as usize) * 3;
        [self.data[i], self.data[i + 1], self.data[i + 2]]
    }
    #[inline]
    pub fn put(&mut self, u: u32, v: u32, c: [u8; 3]) {
        let i = (v as usize * self.width as usize + u as usize) * 3;
        self.data[i..i + 3].copy_from_slice(&c);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scan(ranges: Vec<f32>) -> LaserScan {
        LaserScan {
            stamp: Stamp::ZERO,
            frame: Frame::Laser,
            frame_id: String::new(),
            angle_min: -1.0,
            angle_increment: 0.01,
            time_increment: 0.0,
            scan_time: 0.1,
            range_min: 0.2,
            range_max: 25.0,
            ranges,
            intensities: vec![],
        }
    }

    #[test]
    fn bad_returns_are_counted() {
        let s = scan(vec![1.0, f32::NAN, f32::INFINITY, 0.0, 0.1, 30.0, 2.0]);
        let (pts, d) = s.points();
        assert_eq!(pts.len(), 2);
        assert_eq!(
            d,
            DroppedBeams {
                non_finite: 2,
                zero: 1,
                below_min: 1,
                above_max: 1
            }
        );
        assert_eq!(pts[1].0, 6);
    }

    #[test]
    fn bad_header_named() {
        let mut s = scan(vec![]);
        s.angle_increment = 0.0;
        let e = s.validate("run.bag:/scan").unwrap_err().to_string();
        assert!(
            e.contains("run.bag:/scan") && e.contains("angle_increment"),
            "{e}"
        );
    }

    #[test]
    fn camera_projection_round_trip() {
        let c = CameraInfo::d435_640x480();
        assert!((c.hfov().to_degrees() - 69.4).abs() < 1e-6);
        let p = c.unproject(100.0, 50.0, 3.0);
        let (u, v) = c.project(&p).unwrap();
        assert!((u - 100.0).abs() < 1e-9 && (v - 50.0).abs() < 1e-9);
        // Left of centre looks left (positive heading).
        assert!(c.column_heading(0.0) > 0.0);
        assert!((c.column_heading(0.0) - c.hfov() / 2.0).abs() < 0.01);
    }

    #[test]
    fn depth_encodings_agree() {
        let a = DepthImage {
            stamp: Stamp::ZERO,
            width: 2,
            height: 1,
            data: DepthData::U16Mm(vec![1500, 0]),
        };
        let b = DepthImage {
            stamp: Stamp::ZERO,
            width: 2,
            height: 1,
            data: DepthData::F32(vec![1.5, f32::NAN]),
        };
        assert_eq!(a.metres(0, 0), b.metres(0, 0));
        assert_eq!(a.metres(1, 0), None);
        assert_eq!(b.metres(1, 0), None);
        assert!(DepthImage { width: 3, ..a }.validate("x").is_err());
    }
}
