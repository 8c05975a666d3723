//! `sensor_msgs/msg/Image` and `sensor_msgs/msg/CameraInfo`, and their conversion to the
//! pipeline's images and intrinsics.
//!
//! The pixel conversion (row padding, `bgr8`, byte order) is the recording readers'
//! ([`idtrack_io::ros1::Ros1Image`]): a live image and a recorded one become the same pixels.

use super::Header;
use idtrack_core::{CameraInfo as Intrinsics, DepthImage, RgbImage};
use idtrack_io::ros1::{Ros1Header, Ros1Image};
use serde::{Deserialize, Serialize};

/// A CDR `uint8[]` read and written as one block of bytes (serde's default `Vec<u8>` goes
/// byte by byte). The decoder checks the length prefix against the bytes the sample holds
/// before it copies, so a lying prefix is an error, not an allocation.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Bytes(pub Vec<u8>);

impl Serialize for Bytes {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_bytes(&self.0)
    }
}

impl<'de> Deserialize<'de> for Bytes {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = Bytes;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a byte sequence")
            }
            fn visit_bytes<E: serde::de::Error>(self, v: &[u8]) -> Result<Bytes, E> {
                Ok(Bytes(v.to_vec()))
            }
            fn visit_byte_buf<E: serde::de::Error>(self, v: Vec<u8>) -> Result<Bytes, E> {
                Ok(Bytes(v))
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(self, mut a: A) -> Result<Bytes, A::Error> {
                let mut v = Vec::new();
                while let Some(b) = a.next_element()? {
                    v.push(b);
                }
                Ok(Bytes(v))
            }
        }
        d.deserialize_byte_buf(V)
    }
}

/// `sensor_msgs/msg/Image`: header, `uint32 height, width`, `string encoding`,
/// `uint8 is_bigendian`, `uint32 step`, `uint8[] data`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Image {
    pub header: Header,
    pub height: u32,
    pub width: u32,
    pub encoding: String,
    pub is_bigendian: u8,
    pub step: u32,
    pub data: Bytes,
}

/// Why a received image was skipped (each kind is counted on its own).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ImageProblem {
    /// An encoding the node does not take (named, so the count says which).
    #[error("{topic}: encoding `{encoding}` is not one of {wanted}")]
    Encoding {
        topic: String,
        encoding: String,
        wanted: &'static str,
    },
    /// More pixels than the node's limit (`max_image_pixels`).
    #[error("{0}")]
    Oversized(String),
    /// Sizes that do not agree (`step`, `data`), a bad `is_bigendian` or stamp, no pixels.
    #[error("{0}")]
    BadField(String),
}

/// Colour encodings the face networks take.
pub const COLOUR_ENCODINGS: &str = "rgb8, bgr8";
/// Depth encodings: millimetres or metres.
pub const DEPTH_ENCODINGS: &str = "16UC1 (mm), mono16 (mm), 32FC1 (m)";

impl Image {
    /// The checks shared by colour and depth: a stamp, pixels, at most `max_pixels` of them, a
    /// byte order; then the recording readers' view of the message.
    fn checked(&self, topic: &str, max_pixels: u64) -> Result<Ros1Image<'_>, ImageProblem> {
        let bad = |field: &str, m: String| ImageProblem::BadField(format!("{topic}: {field}: {m}"));
        let stamp = self
            .header
            .stamp
            .to_stamp()
            .map_err(|e| bad("header.stamp", e))?;
        let pixels = self.width as u64 * self.height as u64;
        if pixels == 0 {
            return Err(bad(
                "width",
                format!("image of {} x {} pixels has none", self.width, self.height),
            ));
        }
        if pixels > max_pixels {
            return Err(ImageProblem::Oversized(format!(
                "{topic}: image of {} x {} pixels is over the limit of {max_pixels} \
                 (max_image_pixels)",
                self.width, self.height
            )));
        }
        if self.is_bigendian > 1 {
            return Err(bad(
                "is_bigendian",
                format!("expected 0 or 1, got {}", self.is_bigendian),
            ));
        }
        // ROS 2 sizes `data` as exactly `step * height`; more is a sender bug worth seeing.
        let need = self.step as u64 * self.height as u64;
        if self.data.0.len() as u64 > need {
            return Err(bad(
                "data",
                format!(
                    "{} bytes, expected step {} x height {} = {need}",
                    self.data.0.len(),
                    self.step,
                    self.height
                ),
            ));
        }
        Ok(Ros1Image {
            header: Ros1Header {
                seq: 0,
                stamp,
                frame_id: self.header.frame_id.clone(),
            },
            height: self.height,
            width: self.width,
            encoding: self.encoding.clone(),
            is_bigendian: self.is_bigendian != 0,
            step: self.step,
            data: &self.data.0,
        })
    }

    /// [`Image::to_rgb`]'s checks without the conversion (cheap: no pixel is copied).
    pub fn check_colour(&self, topic: &str, max_pixels: u64) -> Result<(), ImageProblem> {
        if !matches!(self.encoding.as_str(), "rgb8" | "bgr8") {
            return Err(self.wrong_encoding(topic, COLOUR_ENCODINGS));
        }
        self.checked(topic, max_pixels)?;
        let row = self.width as u64 * 3;
        let need = self.step as u64 * self.height as u64;
        if (self.step as u64) < row || (self.data.0.len() as u64) < need {
            return Err(ImageProblem::BadField(format!(
                "{topic}: data: {} bytes for {} x {} rgb8 at step {}",
                self.data.0.len(),
                self.width,
                self.height,
                self.step
            )));
        }
        Ok(())
    }

    /// The colour image (`rgb8`, or `bgr8` swapped to RGB), row padding removed.
    pub fn to_rgb(&self, topic: &str, max_pixels: u64) -> Result<RgbImage, ImageProblem> {
        if !matches!(self.encoding.as_str(), "rgb8" | "bgr8") {
            return Err(self.wrong_encoding(topic, COLOUR_ENCODINGS));
        }
        let img = self.checked(topic, max_pixels)?;
        img.to_rgb()
            .map_err(|e| ImageProblem::BadField(format!("{topic}: {e}")))
    }

    /// The depth image (`16UC1`/`mono16` millimetres or `32FC1` metres, either byte order);
    /// NaN and 0 stay as they are: no return, which the tracker skips.
    pub fn to_depth(&self, topic: &str, max_pixels: u64) -> Result<DepthImage, ImageProblem> {
        if !matches!(self.encoding.as_str(), "16UC1" | "mono16" | "32FC1") {
            return Err(self.wrong_encoding(topic, DEPTH_ENCODINGS));
        }
        let img = self.checked(topic, max_pixels)?;
        img.to_depth()
            .map_err(|e| ImageProblem::BadField(format!("{topic}: {e}")))
    }

    fn wrong_encoding(&self, topic: &str, wanted: &'static str) -> ImageProblem {
        ImageProblem::Encoding {
            topic: topic.into(),
            encoding: self.encoding.chars().take(64).collect(),
            wanted,
        }
    }
}

/// `sensor_msgs/msg/RegionOfInterest`: `uint32 x_offset, y_offset, height, width`,
/// `bool do_rectify`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct RegionOfInterest {
    pub x_offset: u32,
    pub y_offset: u32,
    pub height: u32,
    pub width: u32,
    pub do_rectify: bool,
}

/// `sensor_msgs/msg/CameraInfo`: header, `uint32 height, width`, `string distortion_model`,
/// `float64[] d`, `float64[9] k`, `float64[9] r`, `float64[12] p`, `uint32 binning_x,
/// binning_y`, `RegionOfInterest roi`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct CameraInfo {
    pub header: Header,
    pub height: u32,
    pub width: u32,
    pub distortion_model: String,
    pub d: Vec<f64>,
    pub k: [f64; 9],
    pub r: [f64; 9],
    pub p: [f64; 12],
    pub binning_x: u32,
    pub binning_y: u32,
    pub roi: RegionOfInterest,
}

impl CameraInfo {
    /// The pinhole intrinsics from `k` (distortion ignored: the streams are rectified and
    /// aligned), refused when the image has no size or `k` no usable focal length or centre.
    pub fn to_intrinsics(&self, topic: &str) -> Result<Intrinsics, String> {
        self.header
            .stamp
            .to_stamp()
            .map_err(|e| format!("{topic}: header.stamp: {e}"))?;
        if self.width == 0 || self.height == 0 {
            return Err(format!(
                "{topic}: width x height: {} x {} (uncalibrated camera?)",
                self.width, self.height
            ));
        }
        let k = &self.k;
        let (fx, fy, cx, cy) = (k[0], k[4], k[2], k[5]);
        if !(fx.is_finite() && fy.is_finite() && fx > 0.0 && fy > 0.0) {
            return Err(format!(
                "{topic}: k: focal lengths fx {fx}, fy {fy} are not positive numbers"
            ));
        }
        if !(cx.is_finite() && cy.is_finite()) {
            return Err(format!(
                "{topic}: k: principal point ({cx}, {cy}) is not finite"
            ));
        }
        Ok(Intrinsics {
            width: self.width,
            height: self.height,
            fx,
            fy,
            cx,
            cy,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msg::Time;
    use idtrack_core::DepthData;

    fn image(encoding: &str, width: u32, height: u32, step: u32, data: Vec<u8>) -> Image {
        Image {
            header: Header {
                stamp: Time { sec: 1, nanosec: 0 },
                frame_id: "cam".into(),
            },
            height,
            width,
            encoding: encoding.into(),
            is_bigendian: 0,
            step,
            data: Bytes(data),
        }
    }

    #[test]
    fn colour_and_depth_convert_and_each_bad_image_says_why() {
        let rgb = image("rgb8", 2, 1, 6, vec![1, 2, 3, 4, 5, 6])
            .to_rgb("/c", 10)
            .unwrap();
        assert_eq!(rgb.data, [1, 2, 3, 4, 5, 6]);
        let mut f = image(
            "32FC1",
            2,
            1,
            8,
            [1.5f32, f32::NAN]
                .iter()
                .flat_map(|v| v.to_le_bytes())
                .collect(),
        );
        let d = f.to_depth("/d", 10).unwrap();
        assert!(matches!(&d.data, DepthData::F32(v) if v[0] == 1.5 && v[1].is_nan()));
        assert_eq!(d.metres(1, 0), None, "NaN is no return");
        f.is_bigendian = 2;
        assert!(
            matches!(f.to_depth("/d", 10), Err(ImageProblem::BadField(m)) if m.contains("is_bigendian"))
        );

        // The encoding is named; a colour encoding is not depth and the other way round.
        let e = image("yuv422", 2, 1, 4, vec![0; 4])
            .to_rgb("/c", 10)
            .unwrap_err();
        assert!(matches!(&e, ImageProblem::Encoding { encoding, .. } if encoding == "yuv422"));
        assert!(
            e.to_string().contains("`yuv422`") && e.to_string().contains("/c"),
            "{e}"
        );
        assert!(matches!(
            image("rgb8", 2, 1, 6, vec![0; 6]).to_depth("/d", 10),
            Err(ImageProblem::Encoding { .. })
        ));
        // Over the pixel limit: refused before any pixel is touched.
        let big = image("rgb8", 4, 3, 12, vec![0; 36]);
        assert!(
            matches!(big.to_rgb("/c", 11), Err(ImageProblem::Oversized(m)) if m.contains("max_image_pixels"))
        );
        assert!(big.to_rgb("/c", 12).is_ok());
        // Sizes that disagree.
        for (img, field) in [
            (image("rgb8", 2, 1, 6, vec![0; 5]), "data"),
            (image("rgb8", 2, 1, 6, vec![0; 7]), "data"),
            (image("rgb8", 2, 1, 5, vec![0; 5]), "step"),
            (image("rgb8", 0, 1, 0, vec![]), "width"),
        ] {
            match img.to_rgb("/c", 10) {
                Err(ImageProblem::BadField(m)) => assert!(m.contains(field), "{m}"),
                other => panic!("{field}: {other:?}"),
            }
        }
        let mut stamp = image("rgb8", 1, 1, 3, vec![0; 3]);
        stamp.header.stamp.nanosec = 1_000_000_000;
        assert!(
            matches!(stamp.to_rgb("/c", 10), Err(ImageProblem::BadField(m)) if m.contains("header.stamp"))
        );
    }

    #[test]
    fn camera_info_needs_a_size_and_a_focal_length() {
        let mut c = CameraInfo {
            width: 640,
            height: 480,
            k: [600.0, 0.0, 320.0, 0.0, 600.0, 240.0, 0.0, 0.0, 1.0],
            ..Default::default()
        };
        assert_eq!(c.to_intrinsics("/i").unwrap().fx, 600.0);
        c.k[4] = 0.0;
        assert!(c.to_intrinsics("/i").unwrap_err().contains("fy 0"));
        c.k[4] = 600.0;
        c.k[2] = f64::NAN;
        assert!(c
            .to_intrinsics("/i")
            .unwrap_err()
            .contains("principal point"));
        c.k[2] = 320.0;
        c.width = 0;
        assert!(c.to_intrinsics("/i").unwrap_err().contains("uncalibrated"));
    }
}
