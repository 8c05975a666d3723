//! Odometry at a scan's stamp. The tracker needs the base pose at the instant of each scan (its
//! `odom` argument); odometry arrives at its own rate (50 Hz on the simulator, 10-100 Hz on real
//! bases) with other stamps, so the pose is interpolated between the two odometry messages around
//! the stamp, or extrapolated a short way from the last two. Using the last message as is puts a
//! turning robot's static clutter a few centimetres off at every scan (0.4 rad/s x 20 ms x 4.5 m
//! = 4 cm on the simulator), which shows up as apparent motion.

use idtrack_core::{Pose2D, Stamp};
use std::collections::VecDeque;

/// A short history of odometry poses, queried at any stamp.
#[derive(Debug, Clone)]
pub struct OdomBuffer {
    poses: VecDeque<(Stamp, Pose2D)>,
    /// Seconds kept behind the newest pose.
    pub history: f64,
    /// How far past the newest pose (or before the oldest) a query may extrapolate, seconds.
    pub max_extrapolation: f64,
}

impl Default for OdomBuffer {
    /// 2 s of history, extrapolation up to 0.1 s.
    fn default() -> Self {
        OdomBuffer::new(2.0, 0.1)
    }
}

fn wrap(a: f64) -> f64 {
    let t = std::f64::consts::TAU;
    (a + std::f64::consts::PI).rem_euclid(t) - std::f64::consts::PI
}

fn lerp(a: (Stamp, Pose2D), b: (Stamp, Pose2D), t: Stamp) -> Pose2D {
    let span = b.0.secs_since(a.0);
    if span <= 0.0 {
        return b.1;
    }
    let f = t.secs_since(a.0) / span;
    Pose2D::new(
        a.1.x + f * (b.1.x - a.1.x),
        a.1.y + f * (b.1.y - a.1.y),
        wrap(a.1.theta + f * wrap(b.1.theta - a.1.theta)),
    )
}

impl OdomBuffer {
    pub fn new(history: f64, max_extrapolation: f64) -> Self {
        OdomBuffer {
            poses: VecDeque::new(),
            history,
            max_extrapolation,
        }
    }

    /// Adds a pose. A stamp older than the newest one clears the buffer first (a bag that loops).
    /// Non-finite poses are ignored (returns false).
    pub fn push(&mut self, stamp: Stamp, pose: Pose2D) -> bool {
        if !(pose.x.is_finite() && pose.y.is_finite() && pose.theta.is_finite()) {
            return false;
        }
        if self.poses.back().is_some_and(|(s, _)| stamp < *s) {
            self.poses.clear();
        }
        if self.poses.back().is_some_and(|(s, _)| *s == stamp) {
            self.poses.pop_back();
        }
        self.poses.push_back((stamp, pose));
        while self
            .poses
            .front()
            .is_some_and(|(s, _)| stamp.secs_since(*s) > self.history)
            && self.poses.len() > 2
        {
            self.poses.pop_front();
        }
        true
    }

    pub fn is_empty(&self) -> bool {
        self.poses.is_empty()
    }

    pub fn clear(&mut self) {
        self.poses.clear();
    }

    /// The pose at `stamp`: interpolated between the poses around it, or extrapolated (constant
    /// velocity of the nearest two) up to `max_extrapolation` beyond the ends; further out the
    /// end pose extrapolated by `max_extrapolation` only. `None` when the buffer is empty.
    pub fn at(&self, stamp: Stamp) -> Option<Pose2D> {
        let n = self.poses.len();
        let (first, last) = (*self.poses.front()?, *self.poses.back()?);
        if n == 1 {
            return Some(first.1);
        }
        let clamp = |s: Stamp, edge: Stamp| {
            let d = s.secs_since(edge);
            if d.abs() > self.max_extrapolation {
                edge + self.max_extrapolation.copysign(d)
            } else {
                s
            }
        };
        if stamp >= last.0 {
            return Some(lerp(self.poses[n - 2], last, clamp(stamp, last.0)));
        }
        if stamp <= first.0 {
            return Some(lerp(first, self.poses[1], clamp(stamp, first.0)));
        }
        let i = self.poses.partition_point(|(s, _)| *s <= stamp);
        Some(lerp(self.poses[i - 1], self.poses[i], stamp))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolates_extrapolates_and_wraps() {
        let mut b = OdomBuffer::default();
        assert!(b.at(Stamp::from_secs_f64(1.0)).is_none());
        // Turning at 1 rad/s through +-pi while driving along x at 1 m/s.
        for k in 0..10 {
            let t = 1.0 + 0.02 * k as f64;
            b.push(
                Stamp::from_secs_f64(t),
                Pose2D::new(t, 0.0, wrap(3.0 + (t - 1.0) * 10.0)),
            );
        }
        let p = b.at(Stamp::from_secs_f64(1.05)).unwrap();
        assert!((p.x - 1.05).abs() < 1e-9, "{p:?}");
        assert!(wrap(p.theta - wrap(3.5)).abs() < 1e-9, "{p:?}");
        // 13 ms past the last pose (a scan between odometry messages).
        let p = b.at(Stamp::from_secs_f64(1.193)).unwrap();
        assert!((p.x - 1.193).abs() < 1e-9, "{p:?}");
        assert!(wrap(p.theta - wrap(3.0 + 1.93)).abs() < 1e-9, "{p:?}");
        // Far past: extrapolation stops at 0.1 s.
        let p = b.at(Stamp::from_secs_f64(5.0)).unwrap();
        assert!((p.x - 1.28).abs() < 1e-9, "{p:?}");
        // Bad poses are refused, a jump back clears.
        assert!(!b.push(Stamp::from_secs_f64(2.0), Pose2D::new(f64::NAN, 0.0, 0.0)));
        b.push(Stamp::from_secs_f64(0.5), Pose2D::new(7.0, 0.0, 0.0));
        assert_eq!(b.at(Stamp::from_secs_f64(1.0)).unwrap().x, 7.0);
    }
}
