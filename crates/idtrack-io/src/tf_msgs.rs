//! `tf2_msgs/TFMessage` (ROS1) and `tf2_msgs/msg/TFMessage` (CDR) decoded into
//! [`FrameTransform`]s: a sequence of `geometry_msgs/TransformStamped`, each a header (parent
//! frame and stamp), `child_frame_id`, translation `xyz` and rotation quaternion `xyzw`. The
//! writer is [`crate::encode::tf`].
//!
//! A message is refused whole, naming the transform and field, when a number is not finite or
//! the rotation is not a unit quaternion within tf2's tolerance (`|q|^2` within 0.01 of 1; it is
//! then normalised); frame names are left to [`idtrack_core::TfBuffer`], which counts what it
//! refuses.

use crate::cdr::Cdr;
use crate::error::DecodeError;
use crate::ros1::{Cursor, Ros1Header};
use idtrack_core::{FrameTransform, Stamp};
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};

/// Fewest bytes one `TransformStamped` takes in either encoding (stamp 8, two empty strings, the
/// seven float64s), to refuse an absurd count before allocating.
const MIN_TRANSFORM_BYTES: usize = 8 + 4 + 4 + 56;

/// The reads a TFMessage needs, in either encoding.
trait TfReader {
    fn count(&mut self, field: &str) -> Result<u32, DecodeError>;
    fn remaining(&self) -> usize;
    fn header(&mut self) -> Result<Ros1Header, DecodeError>;
    fn string(&mut self, field: &str) -> Result<String, DecodeError>;
    fn f64(&mut self, field: &str) -> Result<f64, DecodeError>;
}

impl TfReader for Cursor<'_> {
    fn count(&mut self, field: &str) -> Result<u32, DecodeError> {
        self.u32(field)
    }
    fn remaining(&self) -> usize {
        Cursor::remaining(self)
    }
    fn header(&mut self) -> Result<Ros1Header, DecodeError> {
        Cursor::header(self)
    }
    fn string(&mut self, field: &str) -> Result<String, DecodeError> {
        Cursor::string(self, field)
    }
    fn f64(&mut self, field: &str) -> Result<f64, DecodeError> {
        Cursor::f64(self, field)
    }
}

impl TfReader for Cdr<'_> {
    fn count(&mut self, field: &str) -> Result<u32, DecodeError> {
        self.u32(field)
    }
    fn remaining(&self) -> usize {
        self.buf.len() - self.pos.min(self.buf.len())
    }
    fn header(&mut self) -> Result<Ros1Header, DecodeError> {
        Cdr::header(self)
    }
    fn string(&mut self, field: &str) -> Result<String, DecodeError> {
        Cdr::string(self, field)
    }
    fn f64(&mut self, field: &str) -> Result<f64, DecodeError> {
        Cdr::f64(self, field)
    }
}

fn transforms(c: &mut impl TfReader) -> Result<Vec<FrameTransform>, DecodeError> {
    let n = c.count("transforms")? as usize;
    let left = c.remaining();
    if n.saturating_mul(MIN_TRANSFORM_BYTES) > left {
        return Err(DecodeError::new(
            "transforms",
            format!(
                "{n} transforms need at least {} bytes, only {left} left",
                n.saturating_mul(MIN_TRANSFORM_BYTES)
            ),
        ));
    }
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        let f = |name: &str| format!("transforms[{i}].{name}");
        let h = c
            .header()
            .map_err(|e| DecodeError::new(f(&e.field), e.message))?;
        let child = c.string(&f("child_frame_id"))?;
        let mut v = [0.0; 7];
        for (k, x) in v.iter_mut().enumerate() {
            let name = ["x", "y", "z", "x", "y", "z", "w"][k];
            let part = if k < 3 { "translation" } else { "rotation" };
            *x = c.f64(&f(&format!("transform.{part}.{name}")))?;
            if !x.is_finite() {
                return Err(DecodeError::new(
                    f(&format!("transform.{part}.{name}")),
                    format!("{x} is not finite"),
                ));
            }
        }
        let q = Quaternion::new(v[6], v[3], v[4], v[5]);
        if (q.norm_squared() - 1.0).abs() > 0.01 {
            return Err(DecodeError::new(
                f("transform.rotation"),
                format!("not a unit quaternion (squared norm {})", q.norm_squared()),
            ));
        }
        out.push(FrameTransform {
            stamp: h.stamp,
            parent: h.frame_id,
            child,
            transform: Isometry3::from_parts(
                Translation3::new(v[0], v[1], v[2]),
                UnitQuaternion::from_quaternion(q),
            ),
        });
    }
    Ok(out)
}

/// Decodes a ROS1 `tf2_msgs/TFMessage`.
pub fn decode_tf_ros1(data: &[u8]) -> Result<Vec<FrameTransform>, DecodeError> {
    transforms(&mut Cursor::new(data))
}

/// Decodes a CDR `tf2_msgs/msg/TFMessage`.
pub fn decode_tf_cdr(data: &[u8]) -> Result<Vec<FrameTransform>, DecodeError> {
    transforms(&mut Cdr::new(data)?)
}

/// A zero transform stamp (static publishers often leave one) takes `record_time`; the
/// message's stamp is its newest transform's (`record_time` when it has none).
pub(crate) fn stamp_transforms(ts: &mut [FrameTransform], record_time: Stamp) -> Stamp {
    for t in ts.iter_mut() {
        if t.stamp == Stamp::ZERO {
            t.stamp = record_time;
        }
    }
    ts.iter().map(|t| t.stamp).max().unwrap_or(record_time)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::encode::Transform;

    fn sample() -> Vec<(String, String, Isometry3<f64>)> {
        vec![
            (
                "odom".into(),
                "base_link".into(),
                Isometry3::from_parts(
                    Translation3::new(1.25, -3.5, 0.0),
                    UnitQuaternion::from_euler_angles(0.0, 0.0, 2.0),
                ),
            ),
            (
                "base_link".into(),
                "laser".into(),
                Isometry3::from_parts(
                    Translation3::new(0.1, 0.0, 0.3),
                    UnitQuaternion::from_euler_angles(0.1, -0.2, 0.3),
                ),
            ),
        ]
    }

    fn encoded(cdr: bool) -> Vec<u8> {
        let s = sample();
        let tfs: Vec<Transform> = s
            .iter()
            .map(|(p, c, iso)| Transform {
                parent: p,
                child: c,
                iso: *iso,
            })
            .collect();
        if cdr {
            crate::cdr_write::encode_tf(&tfs, (12, 500))
        } else {
            crate::ros1::encode_tf(&tfs, (12, 500))
        }
    }

    #[test]
    fn both_encodings_round_trip() {
        for cdr in [false, true] {
            let b = encoded(cdr);
            let back = if cdr {
                decode_tf_cdr(&b)
            } else {
                decode_tf_ros1(&b)
            }
            .unwrap();
            assert_eq!(back.len(), 2);
            for (t, (p, c, iso)) in back.iter().zip(sample()) {
                assert_eq!(
                    (t.parent.as_str(), t.child.as_str()),
                    (p.as_str(), c.as_str())
                );
                assert_eq!(t.stamp, Stamp::from_ros(12, 500));
                assert!((t.transform.translation.vector - iso.translation.vector).norm() < 1e-12);
                assert!(t.transform.rotation.angle_to(&iso.rotation) < 1e-12);
            }
        }
    }

    #[test]
    fn every_prefix_is_an_error_naming_a_field() {
        for cdr in [false, true] {
            let b = encoded(cdr);
            for n in 0..b.len() {
                let r = if cdr {
                    decode_tf_cdr(&b[..n])
                } else {
                    decode_tf_ros1(&b[..n])
                };
                let e = r.expect_err("a prefix must not decode");
                assert!(!e.field.is_empty(), "prefix {n}");
            }
        }
    }
}
