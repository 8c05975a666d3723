//! The field order of the messages idtrack writes, once for both wire formats: ROS1 (bags and
//! idtrack runs, [`crate::ros1::Writer`]) and CDR (rosbag2 MCAP, [`crate::cdr_write::CdrWriter`]).
//! A [`MsgWriter`] knows how its format lays out each primitive (alignment, string terminators)
//! and a `std_msgs/Header` (ROS1 has `seq`, ROS 2 does not); the functions here say which fields
//! come in which order. The ROS1 and ROS 2 definitions of these types have the same fields in the
//! same order apart from the header (ROS 2 renames `CameraInfo`'s `D K R P` to lower case, which
//! does not change the bytes).

use idtrack_core::{CameraInfo, DepthData, DepthImage, Frame, LaserScan, Pose2D, RgbImage, Twist};

/// Writes the primitives of one serialised message.
pub(crate) trait MsgWriter {
    fn u8(&mut self, v: u8);
    fn u32(&mut self, v: u32);
    fn f32(&mut self, v: f32);
    fn f64(&mut self, v: f64);
    /// The length prefix of a sequence; the caller writes the elements.
    fn seq_len(&mut self, n: usize);
    fn string(&mut self, s: &str);
    /// `uint8[]`.
    fn bytes(&mut self, b: &[u8]) {
        self.seq_len(b.len());
        self.raw(b);
    }
    /// Bytes as they are (elements of a sequence whose prefix is written).
    fn raw(&mut self, b: &[u8]);
    fn f32_seq(&mut self, v: &[f32]) {
        self.seq_len(v.len());
        for x in v {
            self.f32(*x);
        }
    }
    fn f64_seq(&mut self, v: &[f64]) {
        self.seq_len(v.len());
        for x in v {
            self.f64(*x);
        }
    }
    /// `std_msgs/Header`; `time` is `(sec, nsec)` already checked to fit the format.
    fn header(&mut self, seq: u32, time: (u32, u32), frame_id: &str);
}

/// One transform of a `tf2_msgs/TFMessage`: the pose of `child` in `parent`.
pub(crate) struct Transform<'a> {
    pub parent: &'a str,
    pub child: &'a str,
    pub iso: nalgebra::Isometry3<f64>,
}

/// `sensor_msgs/LaserScan`. `angle_max` is derived from the beam count, as the core type does.
pub(crate) fn laser_scan(w: &mut impl MsgWriter, s: &LaserScan, seq: u32, time: (u32, u32)) {
    w.header(seq, time, s.frame_name());
    for v in [
        s.angle_min,
        s.angle_max() as f32,
        s.angle_increment,
        s.time_increment,
        s.scan_time,
        s.range_min,
        s.range_max,
    ] {
        w.f32(v);
    }
    w.f32_seq(&s.ranges);
    w.f32_seq(&s.intensities);
}

/// `sensor_msgs/Image`, `rgb8`.
pub(crate) fn rgb(w: &mut impl MsgWriter, img: &RgbImage, seq: u32, time: (u32, u32), frame: &str) {
    w.header(seq, time, frame);
    w.u32(img.height);
    w.u32(img.width);
    w.string("rgb8");
    w.u8(0);
    w.u32(img.width * 3);
    w.bytes(&img.data);
}

/// `sensor_msgs/Image`: `16UC1` (millimetres) or `32FC1` (metres), whichever the data holds, so
/// the round trip is exact. Little-endian pixels (`is_bigendian` 0).
pub(crate) fn depth(
    w: &mut impl MsgWriter,
    img: &DepthImage,
    seq: u32,
    time: (u32, u32),
    frame: &str,
) {
    let (enc, bpp, n) = match &img.data {
        DepthData::U16Mm(v) => ("16UC1", 2, v.len()),
        DepthData::F32(v) => ("32FC1", 4, v.len()),
    };
    w.header(seq, time, frame);
    w.u32(img.height);
    w.u32(img.width);
    w.string(enc);
    w.u8(0);
    w.u32(img.width * bpp as u32);
    w.seq_len(n * bpp);
    match &img.data {
        DepthData::U16Mm(v) => v.iter().for_each(|x| w.raw(&x.to_le_bytes())),
        DepthData::F32(v) => v.iter().for_each(|x| w.raw(&x.to_le_bytes())),
    }
}

/// `sensor_msgs/CameraInfo` of pinhole intrinsics (`plumb_bob`, zero distortion, identity
/// rectification, `P = [K | 0]`).
pub(crate) fn camera_info(
    w: &mut impl MsgWriter,
    info: &CameraInfo,
    seq: u32,
    time: (u32, u32),
    frame: &str,
) {
    w.header(seq, time, frame);
    w.u32(info.height);
    w.u32(info.width);
    w.string("plumb_bob");
    w.f64_seq(&[0.0; 5]);
    let k = [info.fx, 0.0, info.cx, 0.0, info.fy, info.cy, 0.0, 0.0, 1.0];
    let r = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0];
    let p = [
        info.fx, 0.0, info.cx, 0.0, 0.0, info.fy, info.cy, 0.0, 0.0, 0.0, 1.0, 0.0,
    ];
    for v in k.iter().chain(&r).chain(&p) {
        w.f64(*v);
    }
    w.u32(0); // binning_x
    w.u32(0); // binning_y
    for _ in 0..4 {
        w.u32(0); // roi x_offset, y_offset, height, width
    }
    w.u8(0); // roi.do_rectify
}

/// `nav_msgs/Odometry` of a planar pose and twist (frame `odom`, child `base_link`, zero
/// covariances).
pub(crate) fn odometry(
    w: &mut impl MsgWriter,
    pose: &Pose2D,
    twist: &Twist,
    seq: u32,
    time: (u32, u32),
) {
    w.header(seq, time, "odom");
    w.string(Frame::Base.ros_name());
    let (s, c) = (pose.theta / 2.0).sin_cos();
    for v in [pose.x, pose.y, 0.0, 0.0, 0.0, s, c] {
        w.f64(v);
    }
    for _ in 0..36 {
        w.f64(0.0);
    }
    for v in [twist.linear, 0.0, 0.0, 0.0, 0.0, twist.angular] {
        w.f64(v);
    }
    for _ in 0..36 {
        w.f64(0.0);
    }
}

/// `tf2_msgs/TFMessage`, every transform stamped `time`.
pub(crate) fn tf(w: &mut impl MsgWriter, transforms: &[Transform<'_>], time: (u32, u32)) {
    w.seq_len(transforms.len());
    for t in transforms {
        w.header(0, time, t.parent);
        w.string(t.child);
        let p = t.iso.translation.vector;
        let q = t.iso.rotation.coords; // x, y, z, w
        for v in [p.x, p.y, p.z, q.x, q.y, q.z, q.w] {
            w.f64(v);
        }
    }
}

/// `geometry_msgs/Twist` (linear.x, angular.z; the rest zero).
pub(crate) fn twist(w: &mut impl MsgWriter, t: &Twist) {
    for v in [t.linear, 0.0, 0.0, 0.0, 0.0, t.angular] {
        w.f64(v);
    }
}

/// `std_msgs/String`.
pub(crate) fn string(w: &mut impl MsgWriter, s: &str) {
    w.string(s);
}
