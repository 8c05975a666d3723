//! Messages published from bytes already encoded: idtrack-io's exporter writes LaserScan,
//! Odometry, Image and CameraInfo as CDR for rosbag2 files, and the same bytes are what DDS
//! sends, so the bridge publishes them as they are instead of a second encoder.

use idtrack_ros2::msg::Time;
use serde::ser::{Serialize, SerializeTuple, Serializer};

/// A message's CDR body (after the 4-byte encapsulation header), serialised byte for byte: a
/// tuple has no length prefix in CDR and bytes need no alignment, and as the body starts where
/// the serialiser's stream starts, the alignment inside it stays right.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RawCdr(pub Vec<u8>);

impl RawCdr {
    /// From idtrack-io's encoded message (its encapsulation header dropped: DDS writes its own).
    pub fn from_encoded(mut bytes: Vec<u8>) -> RawCdr {
        debug_assert_eq!(&bytes[..2], &[0, 1], "CDR little endian");
        bytes.drain(..4.min(bytes.len()));
        RawCdr(bytes)
    }
}

impl Serialize for RawCdr {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut t = s.serialize_tuple(self.0.len())?;
        for b in &self.0 {
            t.serialize_element(b)?;
        }
        t.end()
    }
}

/// `rosgraph_msgs/msg/Clock`: `builtin_interfaces/Time clock`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Clock {
    pub clock: Time,
}
