//! `builtin_interfaces/msg/Time` and `std_msgs/msg/Header`, ROS 2 layout (no `seq`, unlike ROS 1).

use idtrack_core::Stamp;
use serde::{Deserialize, Serialize};

/// `builtin_interfaces/msg/Time`: `int32 sec`, `uint32 nanosec`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Time {
    pub sec: i32,
    pub nanosec: u32,
}

impl Time {
    /// The stamp, or why it is not one (`nanosec` must be below 1e9).
    pub fn to_stamp(self) -> Result<Stamp, String> {
        if self.nanosec >= 1_000_000_000 {
            return Err(format!("nanosec {} is not below 1e9", self.nanosec));
        }
        Ok(Stamp::from_nanos(
            self.sec as i64 * 1_000_000_000 + self.nanosec as i64,
        ))
    }

    /// The time of a stamp (seconds outside `int32` saturate: ROS 2 time ends in 2038).
    pub fn from_stamp(s: Stamp) -> Time {
        let ns = s.nanos();
        let sec = ns.div_euclid(1_000_000_000);
        Time {
            sec: sec.clamp(i32::MIN as i64, i32::MAX as i64) as i32,
            nanosec: ns.rem_euclid(1_000_000_000) as u32,
        }
    }
}

/// `std_msgs/msg/Header`: `builtin_interfaces/Time stamp`, `string frame_id`.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Header {
    pub stamp: Time,
    pub frame_id: String,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stamps_round_trip_and_a_bad_nanosec_is_refused() {
        for ns in [
            0i64,
            1,
            999_999_999,
            1_000_000_000,
            1_700_000_000_123_456_789,
            -1,
        ] {
            let s = Stamp::from_nanos(ns);
            assert_eq!(Time::from_stamp(s).to_stamp(), Ok(s), "{ns}");
        }
        assert_eq!(
            Time::from_stamp(Stamp::from_nanos(-1)),
            Time {
                sec: -1,
                nanosec: 999_999_999
            }
        );
        let bad = Time {
            sec: 3,
            nanosec: 1_000_000_000,
        };
        assert!(bad.to_stamp().unwrap_err().contains("nanosec"));
    }
}
