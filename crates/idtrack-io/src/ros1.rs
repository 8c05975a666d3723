//! The ROS1 wire format (little endian, `uint32`-length-prefixed strings and arrays) for the few
//! message types idtrack reads and writes. Their `.msg` definitions (re-exported here) are in
//! [`crate::definitions`]; the field order of what is written is [`crate::encode`]'s.
//!
//! Decoding is by hand rather than by a dynamic-message library: the types are few and fixed, a
//! hand decoder is a few lines each, and every failure names the field it was reading.

pub(crate) use crate::encode::Transform;
use crate::encode::{self, MsgWriter};
use crate::error::DecodeError;
use crate::limits::MAX_IMAGE_PIXELS;
use idtrack_core::{CameraInfo, DepthData, DepthImage, Frame, LaserScan, RgbImage, Stamp, Twist};

pub use crate::definitions::{
    camera_info_definition, image_definition, laser_scan_definition, odometry_definition,
    tf_message_definition, twist_definition,
};

/// Positions `(x, y, z)` of the poses of a `geometry_msgs/PoseArray`, metres.
pub type Positions = Vec<(f64, f64, f64)>;

/// A ROS1 `std_msgs/Header`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Ros1Header {
    pub seq: u32,
    pub stamp: Stamp,
    pub frame_id: String,
}

/// Reads ROS1-serialised fields from a message buffer, naming the field on failure.
pub(crate) struct Cursor<'a> {
    buf: &'a [u8],
    pos: usize,
}

impl<'a> Cursor<'a> {
    pub(crate) fn new(buf: &'a [u8]) -> Self {
        Cursor { buf, pos: 0 }
    }
    fn take(&mut self, n: usize, field: &str) -> Result<&'a [u8], DecodeError> {
        let left = self.buf.len() - self.pos;
        if n > left {
            return Err(DecodeError::new(
                field,
                format!(
                    "truncated message: needs {n} bytes at offset {}, only {left} left (message is {} bytes)",
                    self.pos,
                    self.buf.len()
                ),
            ));
        }
        let s = &self.buf[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }
    fn arr<const N: usize>(&mut self, field: &str) -> Result<[u8; N], DecodeError> {
        Ok(self
            .take(N, field)?
            .try_into()
            .expect("take returns N bytes"))
    }
    pub(crate) fn u8(&mut self, field: &str) -> Result<u8, DecodeError> {
        Ok(self.arr::<1>(field)?[0])
    }
    pub(crate) fn u32(&mut self, field: &str) -> Result<u32, DecodeError> {
        Ok(u32::from_le_bytes(self.arr(field)?))
    }
    pub(crate) fn f32(&mut self, field: &str) -> Result<f32, DecodeError> {
        Ok(f32::from_le_bytes(self.arr(field)?))
    }
    pub(crate) fn f64(&mut self, field: &str) -> Result<f64, DecodeError> {
        Ok(f64::from_le_bytes(self.arr(field)?))
    }
    pub(crate) fn time(&mut self, field: &str) -> Result<Stamp, DecodeError> {
        let sec = self.u32(field)?;
        let nsec = self.u32(field)?;
        Ok(Stamp::from_ros(sec, nsec))
    }
    /// Bytes not read yet.
    pub(crate) fn remaining(&self) -> usize {
        self.buf.len() - self.pos
    }
    /// Length prefix of an array of `elem` -byte items, checked against the bytes left so that a
    /// corrupt length never causes a huge allocation.
    fn len_prefix(&mut self, elem: usize, field: &str) -> Result<usize, DecodeError> {
        let n = self.u32(field)? as usize;
        let left = self.buf.len() - self.pos;
        if n.saturating_mul(elem) > left {
            return Err(DecodeError::new(
                field,
                format!(
                    "array length {n} needs {} bytes, only {left} left",
                    n * elem
                ),
            ));
        }
        Ok(n)
    }
    pub(crate) fn bytes(&mut self, field: &str) -> Result<&'a [u8], DecodeError> {
        let n = self.len_prefix(1, field)?;
        self.take(n, field)
    }
    pub(crate) fn string(&mut self, field: &str) -> Result<String, DecodeError> {
        let b = self.bytes(field)?;
        String::from_utf8(b.to_vec())
            .map_err(|_| DecodeError::new(field, "string is not valid UTF-8"))
    }
    pub(crate) fn f32_seq(&mut self, field: &str) -> Result<Vec<f32>, DecodeError> {
        let n = self.len_prefix(4, field)?;
        let b = self.take(n * 4, field)?;
        Ok(b.chunks_exact(4)
            .map(|c| f32::from_le_bytes(c.try_into().expect("4 bytes")))
            .collect())
    }
    pub(crate) fn f64_seq(&mut self, field: &str) -> Result<Vec<f64>, DecodeError> {
        let n = self.len_prefix(8, field)?;
        (0..n).map(|_| self.f64(field)).collect()
    }
    pub(crate) fn f64_fixed<const N: usize>(
        &mut self,
        field: &str,
    ) -> Result<[f64; N], DecodeError> {
        let mut out = [0.0; N];
        for v in &mut out {
            *v = self.f64(field)?;
        }
        Ok(out)
    }
    pub(crate) fn header(&mut self) -> Result<Ros1Header, DecodeError> {
        Ok(Ros1Header {
            seq: self.u32("header.seq")?,
            stamp: self.time("header.stamp")?,
            frame_id: self.string("header.frame_id")?,
        })
    }
}

/// Builds a ROS1-serialised message (little endian, no alignment, `uint32` length prefixes).
#[derive(Default)]
pub(crate) struct Writer {
    pub(crate) buf: Vec<u8>,
}

impl Writer {
    pub(crate) fn with_capacity(n: usize) -> Self {
        Writer {
            buf: Vec::with_capacity(n),
        }
    }
}

impl MsgWriter for Writer {
    fn u8(&mut self, v: u8) {
        self.buf.push(v);
    }
    fn u32(&mut self, v: u32) {
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    fn f32(&mut self, v: f32) {
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    fn f64(&mut self, v: f64) {
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    fn seq_len(&mut self, n: usize) {
        // Callers check sizes fit in u32 (RunWriter rejects larger buffers).
        self.u32(n as u32);
    }
    fn string(&mut self, s: &str) {
        self.bytes(s.as_bytes());
    }
    fn raw(&mut self, b: &[u8]) {
        self.buf.extend_from_slice(b);
    }
    fn f32_seq(&mut self, v: &[f32]) {
        self.seq_len(v.len());
        self.buf.reserve(v.len() * 4);
        for x in v {
            self.f32(*x);
        }
    }
    /// `time`: callers pass a stamp already checked by [`ros_time`].
    fn header(&mut self, seq: u32, time: (u32, u32), frame_id: &str) {
        self.u32(seq);
        self.u32(time.0);
        self.u32(time.1);
        self.string(frame_id);
    }
}

/// ROS `time` of a stamp, or `None` when it does not fit (before 1970 or after 2106): ROS1 time is
/// unsigned 32-bit seconds.
pub fn ros_time(stamp: Stamp) -> Option<(u32, u32)> {
    let ns = stamp.nanos();
    if ns < 0 {
        return None;
    }
    let sec = u32::try_from(ns / 1_000_000_000).ok()?;
    Some((sec, (ns % 1_000_000_000) as u32))
}

/// The core [`Frame`] named by a ROS `frame_id`, or `default` when the name is not one of ours
/// (real bags use names like `base_laser_link`).
pub fn frame_from_ros(frame_id: &str, default: Frame) -> Frame {
    [
        Frame::World,
        Frame::Base,
        Frame::Laser,
        Frame::CameraOptical,
    ]
    .into_iter()
    .find(|f| f.ros_name() == frame_id)
    .unwrap_or(default)
}

/// Serialises a scan as `sensor_msgs/LaserScan`. `angle_max` is derived from the beam count, as the
/// core type does.
pub(crate) fn encode_laser_scan(s: &LaserScan, seq: u32, time: (u32, u32)) -> Vec<u8> {
    let mut w = Writer::with_capacity(64 + 4 * (s.ranges.len() + s.intensities.len()));
    encode::laser_scan(&mut w, s, seq, time);
    w.buf
}

/// The float reads a LaserScan body needs, shared by the ROS1 and CDR cursors.
pub(crate) trait FloatReader {
    fn read_f32(&mut self, field: &str) -> Result<f32, DecodeError>;
    fn read_f32_seq(&mut self, field: &str) -> Result<Vec<f32>, DecodeError>;
}

impl FloatReader for Cursor<'_> {
    fn read_f32(&mut self, field: &str) -> Result<f32, DecodeError> {
        self.f32(field)
    }
    fn read_f32_seq(&mut self, field: &str) -> Result<Vec<f32>, DecodeError> {
        self.f32_seq(field)
    }
}

/// Everything of a `LaserScan` after its header (the same fields in ROS1 and ROS2).
pub(crate) fn laser_scan_body(
    c: &mut impl FloatReader,
    header: &Ros1Header,
) -> Result<LaserScan, DecodeError> {
    let angle_min = c.read_f32("angle_min")?;
    let _angle_max = c.read_f32("angle_max")?;
    Ok(LaserScan {
        stamp: header.stamp,
        frame: frame_from_ros(&header.frame_id, Frame::Laser),
        frame_id: header.frame_id.clone(),
        angle_min,
        angle_increment: c.read_f32("angle_increment")?,
        time_increment: c.read_f32("time_increment")?,
        scan_time: c.read_f32("scan_time")?,
        range_min: c.read_f32("range_min")?,
        range_max: c.read_f32("range_max")?,
        ranges: c.read_f32_seq("ranges")?,
        intensities: c.read_f32_seq("intensities")?,
    })
}

/// Decodes `sensor_msgs/LaserScan`. The frame maps by name (default [`Frame::Laser`]).
pub fn decode_laser_scan(data: &[u8]) -> Result<(Ros1Header, LaserScan), DecodeError> {
    let mut c = Cursor::new(data);
    let header = c.header()?;
    let scan = laser_scan_body(&mut c, &header)?;
    Ok((header, scan))
}

/// Serialises an RGB image as `sensor_msgs/Image`, encoding `rgb8`.
pub(crate) fn encode_rgb(img: &RgbImage, seq: u32, time: (u32, u32), frame_id: &str) -> Vec<u8> {
    let mut w = Writer::with_capacity(64 + img.data.len());
    encode::rgb(&mut w, img, seq, time, frame_id);
    w.buf
}

/// Serialises a depth image as `sensor_msgs/Image`: `16UC1` (millimetres) or `32FC1` (metres),
/// whichever the data holds, so the round trip is exact.
pub(crate) fn encode_depth(
    img: &DepthImage,
    seq: u32,
    time: (u32, u32),
    frame_id: &str,
) -> Vec<u8> {
    let px = (img.width * img.height) as usize;
    let mut w = Writer::with_capacity(64 + 4 * px);
    encode::depth(&mut w, img, seq, time, frame_id);
    w.buf
}

/// A decoded `sensor_msgs/Image` before conversion to a core image type.
#[derive(Debug, Clone, PartialEq)]
pub struct Ros1Image<'a> {
    pub header: Ros1Header,
    pub height: u32,
    pub width: u32,
    pub encoding: String,
    pub is_bigendian: bool,
    pub step: u32,
    pub data: &'a [u8],
}

/// Decodes `sensor_msgs/Image` without copying the pixels.
pub fn decode_image(data: &[u8]) -> Result<Ros1Image<'_>, DecodeError> {
    let mut c = Cursor::new(data);
    let header = c.header()?;
    let height = c.u32("height")?;
    let width = c.u32("width")?;
    let encoding = c.string("encoding")?;
    let is_bigendian = c.u8("is_bigendian")? != 0;
    let step = c.u32("step")?;
    let data = c.bytes("data")?;
    Ok(Ros1Image {
        header,
        height,
        width,
        encoding,
        is_bigendian,
        step,
        data,
    })
}

impl Ros1Image<'_> {
    /// Rows without padding, `bpp` bytes per pixel, after checking (without overflow) the pixel
    /// budget, `step` and the buffer size. The output of a conversion is then at most the size of
    /// the input's pixel bytes.
    fn packed_rows(&self, bpp: usize) -> Result<impl Iterator<Item = &[u8]> + '_, DecodeError> {
        let (w, h) = (self.width as u64, self.height as u64);
        // u32 x u32 fits in u64. Each side is bounded alone too: a 0 x 2^32 image has no pixels
        // but 2^32 rows to walk.
        let pixels = w * h;
        if pixels > MAX_IMAGE_PIXELS || w.max(h) > MAX_IMAGE_PIXELS {
            let tall = w <= MAX_IMAGE_PIXELS && h > MAX_IMAGE_PIXELS;
            return Err(DecodeError::new(
                if tall { "height" } else { "width" },
                format!("image of {w} x {h} pixels is over the limit of {MAX_IMAGE_PIXELS} pixels"),
            ));
        }
        // Both fit: w < 2^32 and bpp <= 4; step < 2^32 and h < 2^32.
        let row = w * bpp as u64;
        let step = self.step as u64;
        if step < row {
            return Err(DecodeError::new(
                "step",
                format!(
                    "{step} is less than width {w} x {bpp} bytes for encoding `{}`",
                    self.encoding
                ),
            ));
        }
        let need = step * h;
        if (self.data.len() as u64) < need {
            return Err(DecodeError::new(
                "data",
                format!(
                    "{} bytes, expected step {step} x height {h} = {need}",
                    self.data.len()
                ),
            ));
        }
        // `need` <= data.len(), so every row below is in bounds.
        let (step, row) = (step as usize, row as usize);
        Ok((0..self.height as usize).map(move |r| &self.data[r * step..r * step + row]))
    }

    /// Number of pixels, once [`Self::packed_rows`] has accepted the size.
    fn pixels(&self) -> usize {
        self.width as usize * self.height as usize
    }

    /// Converts to an [`RgbImage`]; accepts `rgb8` and `bgr8`.
    pub fn to_rgb(&self) -> Result<RgbImage, DecodeError> {
        let swap = match self.encoding.as_str() {
            "rgb8" => false,
            "bgr8" => true,
            other => {
                return Err(DecodeError::new(
                    "encoding",
                    format!("`{other}` is not a colour encoding (want rgb8 or bgr8)"),
                ))
            }
        };
        let rows = self.packed_rows(3)?;
        let mut out = Vec::with_capacity(self.pixels() * 3);
        for row in rows {
            if swap {
                for px in row.chunks_exact(3) {
                    out.extend_from_slice(&[px[2], px[1], px[0]]);
                }
            } else {
                out.extend_from_slice(row);
            }
        }
        Ok(RgbImage {
            stamp: self.header.stamp,
            width: self.width,
            height: self.height,
            data: out,
        })
    }

    /// Converts to a [`DepthImage`]; accepts `16UC1`/`mono16` (millimetres) and `32FC1` (metres),
    /// either byte order.
    pub fn to_depth(&self) -> Result<DepthImage, DecodeError> {
        let be = self.is_bigendian;
        let data = match self.encoding.as_str() {
            "16UC1" | "mono16" => {
                let rows = self.packed_rows(2)?;
                let mut v = Vec::with_capacity(self.pixels());
                for row in rows {
                    v.extend(row.chunks_exact(2).map(|c| {
                        let b = [c[0], c[1]];
                        if be {
                            u16::from_be_bytes(b)
                        } else {
                            u16::from_le_bytes(b)
                        }
                    }));
                }
                DepthData::U16Mm(v)
            }
            "32FC1" => {
                let rows = self.packed_rows(4)?;
                let mut v = Vec::with_capacity(self.pixels());
                for row in rows {
                    v.extend(row.chunks_exact(4).map(|c| {
                        let b = [c[0], c[1], c[2], c[3]];
                        if be {
                            f32::from_be_bytes(b)
                        } else {
                            f32::from_le_bytes(b)
                        }
                    }));
                }
                DepthData::F32(v)
            }
            other => {
                return Err(DecodeError::new(
                    "encoding",
                    format!("`{other}` is not a depth encoding (want 16UC1 or 32FC1)"),
                ))
            }
        };
        Ok(DepthImage {
            stamp: self.header.stamp,
            width: self.width,
            height: self.height,
            data,
        })
    }
}

/// Serialises pinhole intrinsics as `sensor_msgs/CameraInfo` (see [`encode::camera_info`]).
pub(crate) fn encode_camera_info(
    info: &CameraInfo,
    seq: u32,
    time: (u32, u32),
    frame_id: &str,
) -> Vec<u8> {
    let mut w = Writer::with_capacity(400);
    encode::camera_info(&mut w, info, seq, time, frame_id);
    w.buf
}

/// Decodes `sensor_msgs/CameraInfo` into pinhole intrinsics (from `K`; distortion is ignored:
/// idtrack works on rectified, aligned streams).
pub fn decode_camera_info(data: &[u8]) -> Result<(Ros1Header, CameraInfo), DecodeError> {
    let mut c = Cursor::new(data);
    let header = c.header()?;
    let height = c.u32("height")?;
    let width = c.u32("width")?;
    let _model = c.string("distortion_model")?;
    let _d = c.f64_seq("D")?;
    let k: [f64; 9] = c.f64_fixed("K")?;
    Ok((
        header,
        CameraInfo {
            width,
            height,
            fx: k[0],
            fy: k[4],
            cx: k[2],
            cy: k[5],
        },
    ))
}

/// Serialises `geometry_msgs/Twist` (linear.x, angular.z; the rest zero).
pub(crate) fn encode_twist(t: &Twist) -> Vec<u8> {
    let mut w = Writer::with_capacity(48);
    encode::twist(&mut w, t);
    w.buf
}

/// Decodes `geometry_msgs/Twist` into the planar part (linear.x, angular.z).
pub fn decode_twist(data: &[u8]) -> Result<Twist, DecodeError> {
    let mut c = Cursor::new(data);
    let lx = c.f64("linear.x")?;
    c.f64("linear.y")?;
    c.f64("linear.z")?;
    c.f64("angular.x")?;
    c.f64("angular.y")?;
    let az = c.f64("angular.z")?;
    Ok(Twist::new(lx, az))
}

/// Serialises `nav_msgs/Odometry` for a planar pose and twist (frame `odom`, child `base_link`).
pub(crate) fn encode_odometry(
    pose: &idtrack_core::Pose2D,
    twist: &Twist,
    seq: u32,
    time: (u32, u32),
) -> Vec<u8> {
    let mut w = Writer::with_capacity(720);
    encode::odometry(&mut w, pose, twist, seq, time);
    w.buf
}

/// Decodes `nav_msgs/Odometry` into its header, the planar pose (x, y and the yaw of the
/// orientation, whatever its roll and pitch) and the forward and yaw rates. Values are returned
/// as they are, non-finite ones included: the caller decides to skip them.
pub fn decode_odometry(
    data: &[u8],
) -> Result<(Ros1Header, idtrack_core::Pose2D, Twist), DecodeError> {
    let mut c = Cursor::new(data);
    let header = c.header()?;
    c.string("child_frame_id")?;
    let x = c.f64("pose.pose.position.x")?;
    let y = c.f64("pose.pose.position.y")?;
    c.f64("pose.pose.position.z")?;
    let [qx, qy, qz, qw] = c.f64_fixed::<4>("pose.pose.orientation")?;
    c.f64_fixed::<36>("pose.covariance")?;
    let lx = c.f64("twist.twist.linear.x")?;
    c.f64_fixed::<4>("twist.twist.linear.y")?;
    let az = c.f64("twist.twist.angular.z")?;
    c.f64_fixed::<36>("twist.covariance")?;
    let theta = (2.0 * (qw * qz + qx * qy)).atan2(1.0 - 2.0 * (qy * qy + qz * qz));
    Ok((
        header,
        idtrack_core::Pose2D::new(x, y, theta),
        Twist::new(lx, az),
    ))
}

/// Serialises `tf2_msgs/TFMessage`.
pub(crate) fn encode_tf(transforms: &[Transform<'_>], time: (u32, u32)) -> Vec<u8> {
    let mut w = Writer::with_capacity(16 + 100 * transforms.len());
    encode::tf(&mut w, transforms, time);
    w.buf
}

/// Decodes `geometry_msgs/PoseArray` into its header and the pose positions `(x, y, z)`.
pub fn decode_pose_array(data: &[u8]) -> Result<(Ros1Header, Positions), DecodeError> {
    let mut c = Cursor::new(data);
    let header = c.header()?;
    let n = c.len_prefix(56, "poses")?;
    let mut out = Vec::with_capacity(n);
    for _ in 0..n {
        let x = c.f64("poses.position.x")?;
        let y = c.f64("poses.position.y")?;
        let z = c.f64("poses.position.z")?;
        c.f64_fixed::<4>("poses.orientation")?;
        out.push((x, y, z));
    }
    Ok((header, out))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scan() -> LaserScan {
        LaserScan {
            stamp: Stamp::from_nanos(1_234_567_890_123),
            frame: Frame::Laser,
            frame_id: String::new(),
            angle_min: -2.35,
            angle_increment: 0.006,
            time_increment: 1e-5,
            scan_time: 0.08,
            range_min: 0.05,
            range_max: 25.0,
            ranges: vec![1.0, f32::NAN, f32::INFINITY, f32::NEG_INFINITY, 0.0, 3.5],
            intensities: vec![],
        }
    }

    #[test]
    fn odometry_round_trip_keeps_the_planar_pose_and_twist() {
        for theta in [0.0, 1.0, -2.5, 3.1] {
            let pose = idtrack_core::Pose2D::new(1.5, -0.25, theta);
            let twist = Twist::new(0.4, -0.3);
            let bytes = encode_odometry(&pose, &twist, 3, (10, 5));
            let (h, p, t) = decode_odometry(&bytes).unwrap();
            assert_eq!((h.seq, h.frame_id.as_str()), (3, "odom"));
            assert_eq!((p.x, p.y), (pose.x, pose.y));
            assert!((p.theta - theta).abs() < 1e-12, "{theta}: {}", p.theta);
            assert_eq!((t.linear, t.angular), (0.4, -0.3));
            // Cut anywhere, it names a field.
            let e = decode_odometry(&bytes[..bytes.len() - 9]).unwrap_err();
            assert!(e.to_string().contains("twist.covariance"), "{e}");
        }
    }

    #[test]
    fn laser_scan_round_trip_is_bit_exact() {
        let s = scan();
        let t = ros_time(s.stamp).unwrap();
        let bytes = encode_laser_scan(&s, 7, t);
        let (h, back) = decode_laser_scan(&bytes).unwrap();
        assert_eq!(h.seq, 7);
        assert_eq!(h.frame_id, "laser");
        assert_eq!(back.stamp, s.stamp);
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&back.ranges), bits(&s.ranges));
        assert_eq!(back.angle_min, s.angle_min);
        assert_eq!(back.range_max, s.range_max);
    }

    #[test]
    fn truncation_names_the_field() {
        let s = scan();
        let bytes = encode_laser_scan(&s, 0, (1, 2));
        // Cut inside the ranges array.
        let e = decode_laser_scan(&bytes[..bytes.len() - 10]).unwrap_err();
        assert_eq!(e.field, "ranges", "{e}");
        // Every prefix fails cleanly (no panic), except the full message.
        for n in 0..bytes.len() {
            assert!(decode_laser_scan(&bytes[..n]).is_err(), "prefix {n}");
        }
    }

    #[test]
    fn corrupt_array_length_does_not_allocate() {
        let mut bytes = encode_laser_scan(&scan(), 0, (1, 2));
        // The ranges length sits right after the 7 header floats.
        let off = 4 + 8 + 4 + "laser".len() + 7 * 4;
        bytes[off..off + 4].copy_from_slice(&u32::MAX.to_le_bytes());
        let e = decode_laser_scan(&bytes).unwrap_err();
        assert!(e.message.contains("array length"), "{e}");
    }

    #[test]
    fn image_padding_and_bgr() {
        // 2x2 bgr8 with a 2-byte row padding.
        let mut w = Writer::default();
        w.header(0, (0, 0), "cam");
        w.u32(2);
        w.u32(2);
        w.string("bgr8");
        w.u8(0);
        w.u32(8);
        w.bytes(&[1, 2, 3, 4, 5, 6, 0, 0, 7, 8, 9, 10, 11, 12, 0, 0]);
        let img = decode_image(&w.buf).unwrap().to_rgb().unwrap();
        assert_eq!(img.data, vec![3, 2, 1, 6, 5, 4, 9, 8, 7, 12, 11, 10]);
        assert!(decode_image(&w.buf).unwrap().to_depth().is_err());
    }

    /// A `sensor_msgs/Image` header declaring `w` x `h` with `step` and only `data` behind it.
    fn crafted_image(w: u32, h: u32, encoding: &str, step: u32, data: &[u8]) -> Vec<u8> {
        let mut m = Writer::default();
        m.header(0, (0, 0), "cam");
        m.u32(h);
        m.u32(w);
        m.string(encoding);
        m.u8(0);
        m.u32(step);
        m.bytes(data);
        m.buf
    }

    #[test]
    fn crafted_image_sizes_are_errors_not_panics_or_huge_allocations() {
        let px = [1u8; 12];
        // (width, height, encoding, step, field named in the error)
        let cases: [(u32, u32, &str, u32, &str); 8] = [
            (1 << 31, 1 << 31, "rgb8", u32::MAX, "width"),
            (100_000, 100_000, "rgb8", 300_000, "width"),
            (100_000, 100_000, "bgr8", 300_000, "width"),
            (u32::MAX, u32::MAX, "16UC1", u32::MAX, "width"),
            (u32::MAX, u32::MAX, "32FC1", u32::MAX, "width"),
            (0, u32::MAX, "16UC1", 0, "height"),
            // Under the pixel budget, but more than the 12 bytes present.
            (4000, 3000, "rgb8", 12_000, "data"),
            (2, 2, "32FC1", 4, "step"),
        ];
        for (w, h, enc, step, field) in cases {
            let b = crafted_image(w, h, enc, step, &px);
            let img = decode_image(&b).unwrap();
            let e = if enc.ends_with("C1") {
                img.to_depth().unwrap_err()
            } else {
                img.to_rgb().unwrap_err()
            };
            assert_eq!(e.field, field, "{w}x{h} {enc}: {e}");
        }
        // At the budget's edge the size check, not the budget, decides.
        let side = 1u32 << 13;
        let b = crafted_image(side, side, "rgb8", side * 3, &px);
        let e = decode_image(&b).unwrap().to_rgb().unwrap_err();
        assert_eq!(e.field, "data", "{e}");
        // A well-formed image still converts.
        let b = crafted_image(2, 2, "rgb8", 6, &px);
        assert_eq!(
            decode_image(&b).unwrap().to_rgb().unwrap().data,
            px.to_vec()
        );
    }

    #[test]
    fn big_endian_depth() {
        let mut w = Writer::default();
        w.header(0, (0, 0), "cam");
        w.u32(1);
        w.u32(2);
        w.string("16UC1");
        w.u8(1);
        w.u32(4);
        w.bytes(&[0x05, 0xDC, 0x00, 0x00]);
        let d = decode_image(&w.buf).unwrap().to_depth().unwrap();
        assert_eq!(d.data, DepthData::U16Mm(vec![1500, 0]));
    }

    #[test]
    fn camera_info_round_trip() {
        let c = CameraInfo::d435_640x480();
        let b = encode_camera_info(&c, 3, (5, 6), "camera_color_optical_frame");
        let (h, back) = decode_camera_info(&b).unwrap();
        assert_eq!(back, c);
        assert_eq!(h.stamp, Stamp::from_ros(5, 6));
    }

    #[test]
    fn stamps_outside_ros_time_are_refused() {
        assert_eq!(ros_time(Stamp::from_nanos(-1)), None);
        assert_eq!(
            ros_time(Stamp::from_nanos(1_500_000_001)),
            Some((1, 500_000_001))
        );
        assert_eq!(ros_time(Stamp::from_nanos(i64::MAX)), None);
    }
}
