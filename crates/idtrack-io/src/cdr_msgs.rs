//! ROS 2 `sensor_msgs/msg/Image`, `sensor_msgs/msg/CameraInfo` and `nav_msgs/msg/Odometry` in
//! CDR (XCDR1, as rosbag2 writes MCAP), beside [`crate::cdr`]'s `LaserScan`.
//!
//! The layouts follow the ROS 2 message definitions (common_interfaces):
//! * `std_msgs/Header`: `builtin_interfaces/Time stamp` (`int32 sec`, `uint32 nanosec`),
//!   `string frame_id`; no `seq` (reported as 0).
//! * `Image`: header, `uint32 height`, `uint32 width`, `string encoding`, `uint8 is_bigendian`,
//!   `uint32 step`, `uint8[] data`.
//! * `CameraInfo`: header, `uint32 height`, `uint32 width`, `string distortion_model`,
//!   `float64[] d`, `float64[9] k`, then `r`, `p`, binning and ROI (not read).
//! * `Odometry`: header, `string child_frame_id`, `PoseWithCovariance pose` (position xyz,
//!   orientation xyzw, `float64[36] covariance`), `TwistWithCovariance twist` (linear xyz,
//!   angular xyz, `float64[36] covariance`).
//!
//! Eight-byte values are aligned to 8 from the end of the encapsulation header.

use crate::cdr::Cdr;
use crate::error::DecodeError;
use crate::ros1::{Ros1Header, Ros1Image};
use idtrack_core::{CameraInfo, Pose2D, Stamp, Twist};

impl<'a> Cdr<'a> {
    fn u8(&mut self, field: &str) -> Result<u8, DecodeError> {
        Ok(self.take(1, 1, field)?[0])
    }
    pub(crate) fn f64(&mut self, field: &str) -> Result<f64, DecodeError> {
        let b: [u8; 8] = self.take(8, 8, field)?.try_into().expect("8 bytes");
        Ok(f64::from_bits(if self.le {
            u64::from_le_bytes(b)
        } else {
            u64::from_be_bytes(b)
        }))
    }
    fn f64_fixed<const N: usize>(&mut self, field: &str) -> Result<[f64; N], DecodeError> {
        let mut out = [0.0; N];
        for v in &mut out {
            *v = self.f64(field)?;
        }
        Ok(out)
    }
    fn f64_seq(&mut self, field: &str) -> Result<Vec<f64>, DecodeError> {
        let n = self.u32(field)? as usize;
        if n.saturating_mul(8) > self.buf.len() - self.pos {
            return Err(DecodeError::new(
                field,
                format!("sequence length {n} past the end"),
            ));
        }
        (0..n).map(|_| self.f64(field)).collect()
    }
    fn byte_seq(&mut self, field: &str) -> Result<&'a [u8], DecodeError> {
        let n = self.u32(field)? as usize;
        if n > self.buf.len() - self.pos {
            return Err(DecodeError::new(
                field,
                format!("sequence length {n} past the end"),
            ));
        }
        self.take(n, 1, field)
    }
    pub(crate) fn header(&mut self) -> Result<Ros1Header, DecodeError> {
        let sec = self.u32("header.stamp.sec")? as i32;
        let nsec = self.u32("header.stamp.nanosec")?;
        if nsec >= 1_000_000_000 {
            return Err(DecodeError::new(
                "header.stamp.nanosec",
                format!("{nsec} is not below 1e9"),
            ));
        }
        Ok(Ros1Header {
            seq: 0,
            stamp: Stamp::from_nanos(sec as i64 * 1_000_000_000 + nsec as i64),
            frame_id: self.string("header.frame_id")?,
        })
    }
}

/// Decodes a CDR `sensor_msgs/msg/Image` without copying the pixels (convert it with
/// [`Ros1Image::to_rgb`] or [`Ros1Image::to_depth`]: the fields are the ROS1 message's).
pub fn decode_image(data: &[u8]) -> Result<Ros1Image<'_>, DecodeError> {
    let mut c = Cdr::new(data)?;
    let header = c.header()?;
    let height = c.u32("height")?;
    let width = c.u32("width")?;
    let encoding = c.string("encoding")?;
    let is_bigendian = c.u8("is_bigendian")? != 0;
    let step = c.u32("step")?;
    let data = c.byte_seq("data")?;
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

/// Decodes a CDR `sensor_msgs/msg/CameraInfo` into pinhole intrinsics (from `k`).
pub fn decode_camera_info(data: &[u8]) -> Result<(Ros1Header, CameraInfo), DecodeError> {
    let mut c = Cdr::new(data)?;
    let header = c.header()?;
    let height = c.u32("height")?;
    let width = c.u32("width")?;
    c.string("distortion_model")?;
    c.f64_seq("d")?;
    let k: [f64; 9] = c.f64_fixed("k")?;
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

/// Decodes a CDR `nav_msgs/msg/Odometry` into its header, the planar pose (yaw of the
/// orientation) and the forward and yaw rates, non-finite values included.
pub fn decode_odometry(data: &[u8]) -> Result<(Ros1Header, Pose2D, Twist), DecodeError> {
    let mut c = Cdr::new(data)?;
    let header = c.header()?;
    c.string("child_frame_id")?;
    let [x, y, _z] = c.f64_fixed::<3>("pose.pose.position")?;
    let [qx, qy, qz, qw] = c.f64_fixed::<4>("pose.pose.orientation")?;
    c.f64_fixed::<36>("pose.covariance")?;
    let [lx, _, _] = c.f64_fixed::<3>("twist.twist.linear")?;
    let [_, _, az] = c.f64_fixed::<3>("twist.twist.angular")?;
    c.f64_fixed::<36>("twist.covariance")?;
    let theta = (2.0 * (qw * qz + qx * qy)).atan2(1.0 - 2.0 * (qy * qy + qz * qz));
    Ok((header, Pose2D::new(x, y, theta), Twist::new(lx, az)))
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    use crate::cdr_write::CdrWriter;
    use crate::encode::MsgWriter;

    /// A little- or big-endian CDR writer for tests, with the header taking a stamp.
    pub(crate) struct W(CdrWriter);

    impl W {
        pub(crate) fn new(be: bool) -> Self {
            W(CdrWriter::with_order(0, be))
        }
        pub(crate) fn header(&mut self, stamp: Stamp, frame: &str) {
            let t = crate::ros1::ros_time(stamp).expect("test stamps are ROS times");
            self.0.header(0, t, frame);
        }
    }

    impl std::ops::Deref for W {
        type Target = CdrWriter;
        fn deref(&self) -> &CdrWriter {
            &self.0
        }
    }
    impl std::ops::DerefMut for W {
        fn deref_mut(&mut self) -> &mut CdrWriter {
            &mut self.0
        }
    }

    pub(crate) fn image(
        stamp: Stamp,
        encoding: &str,
        w: u32,
        h: u32,
        px: &[u8],
        be: bool,
    ) -> Vec<u8> {
        let mut c = W::new(be);
        c.header(stamp, "camera_color_optical_frame");
        c.u32(h);
        c.u32(w);
        c.string(encoding);
        c.u8(0);
        c.u32(px.len() as u32 / h);
        c.u32(px.len() as u32);
        c.raw(px);
        c.0.buf
    }

    pub(crate) fn camera_info(stamp: Stamp, be: bool) -> Vec<u8> {
        let mut c = W::new(be);
        c.header(stamp, "cam");
        c.u32(480);
        c.u32(640);
        c.string("plumb_bob");
        c.u32(5);
        for _ in 0..5 {
            c.f64(0.01);
        }
        for v in [600.0, 0.0, 320.5, 0.0, 610.0, 240.5, 0.0, 0.0, 1.0] {
            c.f64(v);
        }
        for _ in 0..21 {
            c.f64(0.0);
        }
        for _ in 0..6 {
            c.u32(0);
        }
        c.u8(0);
        c.0.buf
    }

    pub(crate) fn odometry(
        stamp: Stamp,
        x: f64,
        y: f64,
        yaw: f64,
        v: f64,
        w: f64,
        be: bool,
    ) -> Vec<u8> {
        let mut c = W::new(be);
        c.header(stamp, "odom");
        c.string("base_link");
        let (s, co) = (yaw / 2.0).sin_cos();
        for q in [x, y, 0.0, 0.0, 0.0, s, co] {
            c.f64(q);
        }
        for _ in 0..36 {
            c.f64(0.0);
        }
        for q in [v, 0.0, 0.0, 0.0, 0.0, w] {
            c.f64(q);
        }
        for _ in 0..36 {
            c.f64(0.0);
        }
        c.0.buf
    }

    #[test]
    fn images_decode_in_both_byte_orders() {
        let t = Stamp::from_nanos(1_700_000_000_500_000_000);
        for be in [false, true] {
            let bgr = image(t, "bgr8", 2, 1, &[1, 2, 3, 4, 5, 6], be);
            let img = decode_image(&bgr).unwrap().to_rgb().unwrap();
            assert_eq!((img.stamp, img.width, img.height), (t, 2, 1));
            assert_eq!(img.data, [3, 2, 1, 6, 5, 4]);
            let mm = 1500u16.to_le_bytes();
            let raw = image(t, "16UC1", 1, 1, &mm, be);
            let depth = decode_image(&raw).unwrap();
            let d = depth.to_depth().unwrap();
            assert_eq!((d.width, d.height, d.stamp), (1, 1, t));
        }
    }

    #[test]
    fn camera_info_and_odometry_decode() {
        let t = Stamp::from_nanos(12_000_000_001);
        for be in [false, true] {
            let (h, info) = decode_camera_info(&camera_info(t, be)).unwrap();
            assert_eq!((h.stamp, h.seq, h.frame_id.as_str()), (t, 0, "cam"));
            assert_eq!((info.width, info.height), (640, 480));
            assert_eq!(
                (info.fx, info.fy, info.cx, info.cy),
                (600.0, 610.0, 320.5, 240.5)
            );
            let (h, p, tw) = decode_odometry(&odometry(t, 1.5, -2.0, 0.7, 0.3, -0.2, be)).unwrap();
            assert_eq!(h.stamp, t);
            assert!((p.x - 1.5).abs() < 1e-12 && (p.y + 2.0).abs() < 1e-12);
            assert!((p.theta - 0.7).abs() < 1e-12);
            assert_eq!((tw.linear, tw.angular), (0.3, -0.2));
        }
    }

    #[test]
    fn truncated_messages_are_errors_naming_a_field() {
        let t = Stamp::from_nanos(1);
        let msgs = [
            camera_info(t, false),
            odometry(t, 0.0, 0.0, 0.0, 0.0, 0.0, false),
            image(t, "rgb8", 1, 1, &[1, 2, 3], false),
        ];
        for (k, m) in msgs.iter().enumerate() {
            // Camera info is read up to `k`: encapsulation 4, header 16, sizes 8, model 14,
            // pad 2, `d` length 4, pad 4, `d` 40, `k` 72.
            let end = if k == 0 { 164 } else { m.len() };
            if k == 0 {
                assert!(decode_camera_info(&m[..end]).is_ok());
            }
            for n in 0..end {
                let r = match k {
                    0 => decode_camera_info(&m[..n]).map(drop),
                    1 => decode_odometry(&m[..n]).map(drop),
                    _ => decode_image(&m[..n]).map(drop),
                };
                let e = r.expect_err("a prefix must not decode");
                assert!(!e.field.is_empty());
            }
        }
    }
}
