//! Time stamps. Each stream carries its own stamps; consumers never assume streams line up.

use serde::{Deserialize, Serialize};

/// A time stamp in nanoseconds since an arbitrary epoch (simulation start, or the Unix epoch for
/// recorded data). Signed so that differences are plain subtraction.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default, Serialize, Deserialize,
)]
pub struct Stamp(pub i64);

impl Stamp {
    pub const ZERO: Stamp = Stamp(0);

    pub fn from_secs_f64(s: f64) -> Self {
        Stamp((s * 1e9).round() as i64)
    }
    pub fn from_nanos(ns: i64) -> Self {
        Stamp(ns)
    }
    pub fn nanos(self) -> i64 {
        self.0
    }
    pub fn secs_f64(self) -> f64 {
        self.0 as f64 * 1e-9
    }
    /// `self - earlier` in seconds (negative when `earlier` is later).
    pub fn secs_since(self, earlier: Stamp) -> f64 {
        (self.0 - earlier.0) as f64 * 1e-9
    }
    /// ROS `(sec, nsec)` pair; stamps before the epoch are clamped to zero.
    pub fn to_ros(self) -> (u32, u32) {
        let ns = self.0.max(0);
        ((ns / 1_000_000_000) as u32, (ns % 1_000_000_000) as u32)
    }
    pub fn from_ros(sec: u32, nsec: u32) -> Self {
        Stamp(sec as i64 * 1_000_000_000 + nsec as i64)
    }
}

impl std::ops::Add<f64> for Stamp {
    type Output = Stamp;
    /// Adds seconds.
    fn add(self, secs: f64) -> Stamp {
        Stamp(self.0 + (secs * 1e9).round() as i64)
    }
}

impl std::fmt::Display for Stamp {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{:.3}s", self.secs_f64())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn ros_round_trip() {
        let s = Stamp::from_secs_f64(12.345_678_9);
        let (a, b) = s.to_ros();
        assert_eq!(Stamp::from_ros(a, b), s);
        assert!((s.secs_since(Stamp::ZERO) - 12.345_678_9).abs() < 1e-9);
    }
}
