//! `tf2_msgs/msg/TFMessage`, and its conversion to the transform tree's transforms.

use super::geometry::TransformStamped;
use idtrack_core::{FrameTransform, Stamp};
use serde::{Deserialize, Serialize};

/// `tf2_msgs/msg/TFMessage`: `geometry_msgs/TransformStamped[] transforms`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct TfMessage {
    pub transforms: Vec<TransformStamped>,
}

/// The usable transforms of one message, and the ones skipped.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Transforms {
    pub transforms: Vec<FrameTransform>,
    /// The newest stamp of `transforms` (the pipeline's message stamp).
    pub stamp: Stamp,
    pub skipped: u64,
    /// Why the first skipped one was.
    pub first_problem: Option<String>,
}

impl TfMessage {
    /// Each transform on its own: one that tf2 would refuse (an empty or equal frame name, a
    /// non-finite number, a quaternion off unit length, a bad stamp) is skipped and counted, the
    /// others kept.
    pub fn to_transforms(&self, topic: &str) -> Transforms {
        let mut out = Transforms::default();
        for (i, t) in self.transforms.iter().enumerate() {
            match convert(t) {
                Ok(ft) => {
                    out.stamp = if out.transforms.is_empty() {
                        ft.stamp
                    } else {
                        out.stamp.max(ft.stamp)
                    };
                    out.transforms.push(ft);
                }
                Err(e) => {
                    out.skipped += 1;
                    out.first_problem
                        .get_or_insert_with(|| format!("{topic}: transforms[{i}]: {e}"));
                }
            }
        }
        out
    }
}

fn convert(t: &TransformStamped) -> Result<FrameTransform, String> {
    let stamp = t
        .header
        .stamp
        .to_stamp()
        .map_err(|e| format!("header.stamp: {e}"))?;
    let (parent, child) = (&t.header.frame_id, &t.child_frame_id);
    if parent.is_empty() || child.is_empty() {
        return Err(format!(
            "empty frame name (header.frame_id {parent:?}, child_frame_id {child:?})"
        ));
    }
    if parent == child {
        return Err(format!("frame {parent:?} is its own parent"));
    }
    let transform = t
        .transform
        .to_iso()
        .map_err(|e| format!("transform: {e}"))?;
    Ok(FrameTransform {
        stamp,
        parent: parent.clone(),
        child: child.clone(),
        transform,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msg::{Header, Quaternion, Time, Transform, Vector3};

    fn tf(sec: i32, parent: &str, child: &str, x: f64) -> TransformStamped {
        TransformStamped {
            header: Header {
                stamp: Time { sec, nanosec: 0 },
                frame_id: parent.into(),
            },
            child_frame_id: child.into(),
            transform: Transform {
                translation: Vector3 { x, y: 0.0, z: 0.2 },
                rotation: Quaternion::from_yaw(0.5),
            },
        }
    }

    #[test]
    fn bad_transforms_are_skipped_and_counted_and_the_rest_kept() {
        let mut zero_q = tf(4, "odom", "base_link", 0.0);
        zero_q.transform.rotation = Quaternion {
            w: 0.0,
            ..Default::default()
        };
        let mut bad_stamp = tf(4, "odom", "base_link", 0.0);
        bad_stamp.header.stamp.nanosec = u32::MAX;
        let m = TfMessage {
            transforms: vec![
                tf(2, "base_link", "laser", 0.3),
                tf(5, "", "laser", 0.3),
                tf(5, "odom", "", 0.3),
                tf(5, "odom", "odom", 0.3),
                tf(5, "odom", "base_link", f64::NAN),
                zero_q,
                bad_stamp,
                tf(3, "odom", "base_link", 1.0),
            ],
        };
        let t = m.to_transforms("/tf");
        assert_eq!(t.transforms.len(), 2);
        assert_eq!(t.skipped, 6);
        assert_eq!(t.stamp.nanos(), 3_000_000_000);
        assert!(
            t.first_problem
                .as_deref()
                .unwrap()
                .starts_with("/tf: transforms[1]: empty frame"),
            "{:?}",
            t.first_problem
        );
        let l = &t.transforms[0];
        assert_eq!(
            (l.parent.as_str(), l.child.as_str()),
            ("base_link", "laser")
        );
        assert!((l.transform.rotation.euler_angles().2 - 0.5).abs() < 1e-12);
        assert!((l.transform.translation.x - 0.3).abs() < 1e-12);
        assert_eq!(
            TfMessage::default().to_transforms("/tf"),
            Transforms::default()
        );
    }
}
