//! ROS 2 messages in CDR (XCDR1), as rosbag2 records them into MCAP: the 4-byte encapsulation
//! header `00 01 00 00` (plain CDR, little endian), then each primitive aligned to its size
//! counted from the end of that header, strings with their NUL counted in the length prefix.
//! The field order is [`crate::encode`]'s, shared with the ROS1 writer; the readers are
//! [`crate::cdr`] and [`crate::cdr_msgs`].

use crate::encode::{self, MsgWriter, Transform};
use idtrack_core::{CameraInfo, DepthImage, LaserScan, Pose2D, RgbImage, Twist};

/// Builds one CDR message.
pub(crate) struct CdrWriter {
    pub(crate) buf: Vec<u8>,
    big_endian: bool,
}

impl CdrWriter {
    /// A little-endian message, as every ROS 2 middleware on x86 and ARM writes.
    pub(crate) fn new(capacity: usize) -> Self {
        Self::with_order(capacity, false)
    }
    /// Big endian too, for the readers' tests.
    pub(crate) fn with_order(capacity: usize, big_endian: bool) -> Self {
        let mut buf = Vec::with_capacity(capacity + 4);
        buf.extend_from_slice(&[0, if big_endian { 0 } else { 1 }, 0, 0]);
        CdrWriter { buf, big_endian }
    }
    fn align(&mut self, n: usize) {
        while !(self.buf.len() - 4).is_multiple_of(n) {
            self.buf.push(0);
        }
    }
    fn put<const N: usize>(&mut self, le: [u8; N], be: [u8; N]) {
        self.align(N);
        self.buf
            .extend_from_slice(if self.big_endian { &be } else { &le });
    }
}

impl MsgWriter for CdrWriter {
    fn u8(&mut self, v: u8) {
        self.buf.push(v);
    }
    fn u32(&mut self, v: u32) {
        self.put(v.to_le_bytes(), v.to_be_bytes());
    }
    fn f32(&mut self, v: f32) {
        self.put(v.to_le_bytes(), v.to_be_bytes());
    }
    fn f64(&mut self, v: f64) {
        self.put(v.to_le_bytes(), v.to_be_bytes());
    }
    fn seq_len(&mut self, n: usize) {
        // Callers keep messages under 4 GiB (the exporter refuses larger ones).
        self.u32(n as u32);
    }
    fn string(&mut self, s: &str) {
        self.u32(s.len() as u32 + 1);
        self.buf.extend_from_slice(s.as_bytes());
        self.buf.push(0);
    }
    fn raw(&mut self, b: &[u8]) {
        self.buf.extend_from_slice(b);
    }
    /// `std_msgs/Header` of ROS 2: `int32 sec`, `uint32 nanosec`, `string frame_id` (no `seq`).
    fn header(&mut self, _seq: u32, time: (u32, u32), frame_id: &str) {
        self.u32(time.0);
        self.u32(time.1);
        self.string(frame_id);
    }
}

/// ROS 2 time `(sec, nanosec)` of a stamp, or `None` outside `int32` seconds (before 1970 is
/// refused too, as in ROS1, so one check serves both exports).
pub fn ros2_time(stamp: idtrack_core::Stamp) -> Option<(u32, u32)> {
    crate::ros1::ros_time(stamp).filter(|(s, _)| *s <= i32::MAX as u32)
}

/// `sensor_msgs/msg/LaserScan`.
pub fn encode_laser_scan(s: &LaserScan, time: (u32, u32)) -> Vec<u8> {
    let mut w = CdrWriter::new(64 + 4 * (s.ranges.len() + s.intensities.len()));
    encode::laser_scan(&mut w, s, 0, time);
    w.buf
}

/// `sensor_msgs/msg/Image`, `rgb8`.
pub fn encode_rgb(img: &RgbImage, time: (u32, u32), frame_id: &str) -> Vec<u8> {
    let mut w = CdrWriter::new(64 + img.data.len());
    encode::rgb(&mut w, img, 0, time, frame_id);
    w.buf
}

/// `sensor_msgs/msg/Image`, `16UC1` (mm) or `32FC1` (m).
pub fn encode_depth(img: &DepthImage, time: (u32, u32), frame_id: &str) -> Vec<u8> {
    let mut w = CdrWriter::new(64 + 4 * (img.width * img.height) as usize);
    encode::depth(&mut w, img, 0, time, frame_id);
    w.buf
}

/// `sensor_msgs/msg/CameraInfo`.
pub fn encode_camera_info(info: &CameraInfo, time: (u32, u32), frame_id: &str) -> Vec<u8> {
    let mut w = CdrWriter::new(400);
    encode::camera_info(&mut w, info, 0, time, frame_id);
    w.buf
}

/// `nav_msgs/msg/Odometry` (frame `odom`, child `base_link`).
pub fn encode_odometry(pose: &Pose2D, twist: &Twist, time: (u32, u32)) -> Vec<u8> {
    let mut w = CdrWriter::new(720);
    encode::odometry(&mut w, pose, twist, 0, time);
    w.buf
}

/// `tf2_msgs/msg/TFMessage`.
pub(crate) fn encode_tf(transforms: &[Transform<'_>], time: (u32, u32)) -> Vec<u8> {
    let mut w = CdrWriter::new(16 + 100 * transforms.len());
    encode::tf(&mut w, transforms, time);
    w.buf
}

/// `std_msgs/msg/String`.
pub fn encode_string(s: &str) -> Vec<u8> {
    let mut w = CdrWriter::new(8 + s.len());
    encode::string(&mut w, s);
    w.buf
}
