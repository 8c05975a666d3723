//! ROS2 `sensor_msgs/msg/LaserScan` in CDR (XCDR1, as rosbag2 writes MCAP): a 4-byte
//! encapsulation header (byte 1: 0 big endian, 1 little endian), then fields aligned to their size
//! relative to the end of that header. ROS2 headers have no `seq`; it is reported as 0.

use crate::error::DecodeError;
use crate::ros1::{laser_scan_body, FloatReader, Ros1Header};
use idtrack_core::{LaserScan, Stamp};

pub(crate) struct Cdr<'a> {
    pub(crate) buf: &'a [u8],
    pub(crate) pos: usize,
    pub(crate) le: bool,
}

impl<'a> Cdr<'a> {
    pub(crate) fn new(data: &'a [u8]) -> Result<Self, DecodeError> {
        if data.len() < 4 {
            return Err(DecodeError::new(
                "encapsulation",
                "message shorter than the CDR header",
            ));
        }
        let le = match data[1] {
            0 => false,
            1 => true,
            k => {
                return Err(DecodeError::new(
                    "encapsulation",
                    format!("unsupported CDR representation {k} (want plain CDR, 0 or 1)"),
                ))
            }
        };
        Ok(Cdr {
            buf: &data[4..],
            pos: 0,
            le,
        })
    }
    pub(crate) fn take(
        &mut self,
        n: usize,
        align: usize,
        field: &str,
    ) -> Result<&'a [u8], DecodeError> {
        let start = self.pos.div_ceil(align) * align;
        if start + n > self.buf.len() {
            return Err(DecodeError::new(
                field,
                format!(
                    "truncated message: needs {n} bytes at offset {}, message body is {} bytes",
                    start + 4,
                    self.buf.len() + 4
                ),
            ));
        }
        self.pos = start + n;
        Ok(&self.buf[start..start + n])
    }
    pub(crate) fn u32(&mut self, field: &str) -> Result<u32, DecodeError> {
        let b: [u8; 4] = self.take(4, 4, field)?.try_into().expect("4 bytes");
        Ok(if self.le {
            u32::from_le_bytes(b)
        } else {
            u32::from_be_bytes(b)
        })
    }
    fn f32(&mut self, field: &str) -> Result<f32, DecodeError> {
        Ok(f32::from_bits(self.u32(field)?))
    }
    pub(crate) fn string(&mut self, field: &str) -> Result<String, DecodeError> {
        let n = self.u32(field)? as usize;
        if n > self.buf.len() - self.pos {
            return Err(DecodeError::new(
                field,
                format!("string length {n} past the end"),
            ));
        }
        let b = self.take(n, 1, field)?;
        // The length counts a terminating NUL.
        let b = b.strip_suffix(&[0]).unwrap_or(b);
        String::from_utf8(b.to_vec()).map_err(|_| DecodeError::new(field, "not valid UTF-8"))
    }
    fn f32_seq(&mut self, field: &str) -> Result<Vec<f32>, DecodeError> {
        let n = self.u32(field)? as usize;
        if n.saturating_mul(4) > self.buf.len() - self.pos {
            return Err(DecodeError::new(
                field,
                format!("sequence length {n} past the end"),
            ));
        }
        (0..n).map(|_| self.f32(field)).collect()
    }
}

impl FloatReader for Cdr<'_> {
    fn read_f32(&mut self, field: &str) -> Result<f32, DecodeError> {
        self.f32(field)
    }
    fn read_f32_seq(&mut self, field: &str) -> Result<Vec<f32>, DecodeError> {
        self.f32_seq(field)
    }
}

/// Decodes a CDR `sensor_msgs/msg/LaserScan`.
pub fn decode_laser_scan(data: &[u8]) -> Result<(Ros1Header, LaserScan), DecodeError> {
    let mut c = Cdr::new(data)?;
    let sec = c.u32("header.stamp.sec")? as i32;
    let nsec = c.u32("header.stamp.nanosec")?;
    let header = Ros1Header {
        seq: 0,
        stamp: Stamp::from_nanos(sec as i64 * 1_000_000_000 + nsec as i64),
        frame_id: c.string("header.frame_id")?,
    };
    let scan = laser_scan_body(&mut c, &header)?;
    Ok((header, scan))
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use idtrack_core::Frame;

    /// Serialises a scan as rosbag2 does (little-endian CDR), or big endian.
    pub(crate) fn encode(s: &LaserScan, frame_id: &str, big_endian: bool) -> Vec<u8> {
        let mut w = crate::cdr_write::CdrWriter::with_order(0, big_endian);
        let s = LaserScan {
            frame_id: frame_id.into(),
            ..s.clone()
        };
        let t = crate::ros1::ros_time(s.stamp).expect("test stamps are ROS times");
        crate::encode::laser_scan(&mut w, &s, 0, t);
        w.buf
    }

    fn scan() -> LaserScan {
        LaserScan {
            stamp: Stamp::from_nanos(1_700_000_000_123_456_789),
            frame: Frame::Laser,
            frame_id: String::new(),
            angle_min: -1.0,
            angle_increment: 0.01,
            time_increment: 0.0,
            scan_time: 0.1,
            range_min: 0.1,
            range_max: 30.0,
            ranges: vec![1.0, f32::NAN, f32::INFINITY, 2.5],
            intensities: vec![10.0, 0.0, 0.0, 7.0],
        }
    }

    #[test]
    fn both_byte_orders_decode() {
        let s = scan();
        for be in [false, true] {
            // "laser_frame" (11 chars + NUL = 12) keeps the floats aligned; "base" forces padding.
            for frame in ["laser_frame", "base"] {
                let (h, back) = decode_laser_scan(&encode(&s, frame, be)).unwrap();
                assert_eq!(h.frame_id, frame);
                assert_eq!(back.stamp, s.stamp);
                let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&back.ranges), bits(&s.ranges));
                assert_eq!(back.intensities, s.intensities);
                assert_eq!(back.range_max, 30.0);
            }
        }
    }

    #[test]
    fn truncated_cdr_is_an_error() {
        let b = encode(&scan(), "laser", false);
        for n in 0..b.len() {
            assert!(decode_laser_scan(&b[..n]).is_err(), "prefix {n}");
        }
        let e = decode_laser_scan(&b[..b.len() - 3]).unwrap_err();
        assert_eq!(e.field, "intensities");
    }
}
