//! A recording's sensor messages as ROS 2 CDR, in one file a test peer publishes from (the
//! `idtrack node` camera test and `idtrack bench node`; read by `scripts/ros2_camera_peer.py`,
//! which has no MCAP reader).
//!
//! Records: `u8` kind (0 scan, 1 odometry, 2 camera info, 3 depth, 4 colour), `i64` stamp in
//! nanoseconds, `u32` length, then the CDR message with its 4-byte encapsulation header, all
//! little endian. The messages are the recording's order, but a stamp's scan after the camera
//! messages of that stamp, as a robot's drivers would deliver them. Transforms are left out.

use crate::cdr_write;
use crate::error::IoError;
use crate::reader::for_each_message;
use idtrack_core::{RunMessage, SensorMessage};
use std::io::Write;
use std::path::Path;

/// The images' frame: the RealSense wrapper's colour optical frame.
pub const CAMERA_FRAME: &str = "camera_color_optical_frame";

/// Counts of what [`write`] wrote, by kind (scan, odometry, camera info, depth, colour).
pub type Written = [usize; 5];

/// Writes the messages of the recording `run` to `out`.
pub fn write(run: &Path, out: &Path) -> Result<Written, IoError> {
    let mut msgs: Vec<(i64, u8, Vec<u8>)> = Vec::new();
    for_each_message(run, &[], |m| -> Result<(), IoError> {
        let RunMessage::Sensor(m) = m else {
            return Ok(());
        };
        // Stamps outside ROS 2's time (before 1970, after 2038) are not sent.
        let Some(t) = cdr_write::ros2_time(m.stamp()) else {
            return Ok(());
        };
        let (kind, cdr) = match &m {
            SensorMessage::Scan(s) => (0, cdr_write::encode_laser_scan(s, t)),
            SensorMessage::Odometry(o) => (1, cdr_write::encode_odometry(&o.odom, &o.twist, t)),
            SensorMessage::CameraInfo { info, .. } => {
                (2, cdr_write::encode_camera_info(info, t, CAMERA_FRAME))
            }
            SensorMessage::Depth(d) => (3, cdr_write::encode_depth(d, t, CAMERA_FRAME)),
            SensorMessage::Rgb(i) => (4, cdr_write::encode_rgb(i, t, CAMERA_FRAME)),
            SensorMessage::Transforms { .. } => return Ok(()),
        };
        msgs.push((m.stamp().nanos(), kind, cdr));
        Ok(())
    })?;
    // Stable: the recording's order within each key.
    msgs.sort_by_key(|(ns, kind, _)| (*ns, *kind == 0));
    let io = |error: std::io::Error| IoError::Os {
        path: out.into(),
        error,
    };
    let mut f = std::io::BufWriter::new(std::fs::File::create(out).map_err(io)?);
    let mut n = [0; 5];
    for (ns, kind, cdr) in &msgs {
        f.write_all(&[*kind]).map_err(io)?;
        f.write_all(&ns.to_le_bytes()).map_err(io)?;
        f.write_all(&(cdr.len() as u32).to_le_bytes()).map_err(io)?;
        f.write_all(cdr).map_err(io)?;
        n[*kind as usize] += 1;
    }
    f.flush().map_err(io)?;
    Ok(n)
}
