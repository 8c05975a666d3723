//! Following controllers: what the robot does with the identified people.
//!
//! [`FollowController`] is pure: identified people (base frame) and the closest obstacle in, a
//! [`FollowCommand`] out, time from the stamps. It covers the paper's three closed-loop
//! experiments ([`FollowMode`]): turning on the spot to face a named person (Exp 3), following
//! whoever is closest (Exp 4), and following a named person (Exp 5). The paper used "a simple
//! proportional controller"; this is one, on bearing and on distance error, with the limits a real
//! base needs: speed and acceleration limits, turning before driving when the target is far off to
//! the side, a stop (decelerating within the limits) when the target is lost or its identity is
//! uncertain, and an immediate safety stop of forward motion when anything is closer than
//! `safety_distance_m`.

use crate::snnts::positive;
use idtrack_core::{FollowCommand, IdentifiedPerson, InputError, Stamp, StopReason, Twist};
use serde::{Deserialize, Serialize};

/// Which person the robot attends to.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "mode", content = "name")]
pub enum FollowMode {
    /// Exp 3: turn (yaw only) to face the named person.
    FaceTarget(String),
    /// Exp 4: follow the closest tracked person, whoever it is.
    FollowClosest,
    /// Exp 5: follow the named person.
    FollowTarget(String),
}

impl FollowMode {
    pub fn target(&self) -> Option<&str> {
        match self {
            FollowMode::FaceTarget(n) | FollowMode::FollowTarget(n) => Some(n),
            FollowMode::FollowClosest => None,
        }
    }
}

/// Controller parameters. Limits are a Pioneer P3DX's comfortable indoor values (it can do
/// 1.2 m/s and 300 deg/s); the follow distance is the paper's "about 1 m".
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct FollowConfig {
    pub mode: FollowMode,
    /// Distance kept to the target (body centre to base origin), metres.
    pub follow_distance_m: f64,
    /// Forward speed per metre of distance error, 1/s.
    pub kp_linear: f64,
    /// Yaw rate per radian of bearing, 1/s.
    pub kp_angular: f64,
    pub max_linear_mps: f64,
    /// Largest reverse speed (backing off a person who comes too close), m/s.
    pub max_reverse_mps: f64,
    pub max_angular_rps: f64,
    pub max_linear_accel: f64,
    pub max_angular_accel: f64,
    /// No forward motion while the target is more than this far off the heading, radians.
    pub drive_bearing_limit_rad: f64,
    /// Below this name confidence the robot stops (`IdentityUncertain`).
    pub min_name_confidence: f64,
    /// Anything closer than this (from the base origin) stops forward motion at once, metres.
    pub safety_distance_m: f64,
    /// Follow-closest keeps its current person unless another is closer by this margin, metres.
    pub closest_switch_margin_m: f64,
    /// Bearing dead band for facing, radians (avoids hunting).
    pub bearing_deadband_rad: f64,
}

impl Default for FollowConfig {
    fn default() -> Self {
        FollowConfig {
            mode: FollowMode::FollowClosest,
            follow_distance_m: 1.0,
            kp_linear: 0.8,
            kp_angular: 1.8,
            max_linear_mps: 0.8,
            max_reverse_mps: 0.2,
            max_angular_rps: 1.8,
            max_linear_accel: 0.8,
            max_angular_accel: 4.0,
            drive_bearing_limit_rad: 1.0,
            min_name_confidence: 0.4,
            safety_distance_m: 0.45,
            closest_switch_margin_m: 0.3,
            bearing_deadband_rad: 0.03,
        }
    }
}

impl FollowConfig {
    pub fn with_mode(mode: FollowMode) -> Self {
        FollowConfig {
            mode,
            ..FollowConfig::default()
        }
    }

    pub fn validate(&self) -> Result<(), InputError> {
        let src = "follow config";
        for (f, v) in [
            ("follow_distance_m", self.follow_distance_m),
            ("kp_linear", self.kp_linear),
            ("kp_angular", self.kp_angular),
            ("max_linear_mps", self.max_linear_mps),
            ("max_angular_rps", self.max_angular_rps),
            ("max_linear_accel", self.max_linear_accel),
            ("max_angular_accel", self.max_angular_accel),
            ("drive_bearing_limit_rad", self.drive_bearing_limit_rad),
            ("safety_distance_m", self.safety_distance_m),
        ] {
            positive(src, f, v)?;
        }
        if !(self.max_reverse_mps.is_finite() && self.max_reverse_mps >= 0.0) {
            return Err(InputError::bad_field(
                src,
                "max_reverse_mps",
                "must be >= 0",
            ));
        }
        if self.safety_distance_m >= self.follow_distance_m {
            return Err(InputError::bad_field(
                src,
                "safety_distance_m",
                "must be smaller than follow_distance_m",
            ));
        }
        if let Some("") = self.mode.target() {
            return Err(InputError::bad_field(src, "mode", "target name is empty"));
        }
        Ok(())
    }
}

/// The following controller.
#[derive(Debug, Clone)]
pub struct FollowController {
    cfg: FollowConfig,
    last: Option<(Stamp, Twist)>,
    /// Follow-closest: the person being followed (track id, last position).
    current: Option<(Option<u64>, f64, f64)>,
}

impl FollowController {
    pub fn new(cfg: FollowConfig) -> Result<Self, InputError> {
        cfg.validate()?;
        Ok(FollowController {
            cfg,
            last: None,
            current: None,
        })
    }

    pub fn config(&self) -> &FollowConfig {
        &self.cfg
    }

    /// The person chosen as target, or why there is none.
    pub fn select<'a>(
        &mut self,
        people: &'a [IdentifiedPerson],
    ) -> Result<&'a IdentifiedPerson, StopReason> {
        let finite = |p: &&IdentifiedPerson| p.x.is_finite() && p.y.is_finite();
        match &self.cfg.mode {
            FollowMode::FollowClosest => {
                let range = |p: &IdentifiedPerson| p.x.hypot(p.y);
                let closest = people
                    .iter()
                    .filter(finite)
                    .min_by(|a, b| range(a).total_cmp(&range(b)))
                    .ok_or(StopReason::TargetLost)?;
                // Keep the current person unless the new one is clearly closer.
                let current = self.current.and_then(|(id, x, y)| {
                    people
                        .iter()
                        .filter(finite)
                        .find(|p| match (id, p.track_id) {
                            (Some(a), Some(b)) => a == b,
                            _ => (p.x - x).hypot(p.y - y) < 0.5,
                        })
                });
                let chosen = match current {
                    Some(c) if range(c) <= range(closest) + self.cfg.closest_switch_margin_m => c,
                    _ => closest,
                };
                self.current = Some((chosen.track_id, chosen.x, chosen.y));
                Ok(chosen)
            }
            FollowMode::FaceTarget(name) | FollowMode::FollowTarget(name) => {
                let mut named: Vec<&IdentifiedPerson> = people
                    .iter()
                    .filter(finite)
                    .filter(|p| p.name.as_deref() == Some(name.as_str()))
                    .collect();
                if named.is_empty() {
                    return Err(StopReason::TargetLost);
                }
                // Several with the target's name (SNNTS allows it): the most confident, then the
                // one nearest to where the target was.
                let last = self.current;
                named.sort_by(|a, b| {
                    b.name_confidence
                        .total_cmp(&a.name_confidence)
                        .then_with(|| {
                            let d = |p: &IdentifiedPerson| match last {
                                Some((_, x, y)) => (p.x - x).hypot(p.y - y),
                                None => p.x.hypot(p.y),
                            };
                            d(a).total_cmp(&d(b))
                        })
                });
                let p = named[0];
                if p.name_confidence < self.cfg.min_name_confidence {
                    return Err(StopReason::IdentityUncertain);
                }
                self.current = Some((p.track_id, p.x, p.y));
                Ok(p)
            }
        }
    }

    /// The command for this instant.
    pub fn command(
        &mut self,
        stamp: Stamp,
        people: &[IdentifiedPerson],
        obstacles_closest_m: Option<f64>,
    ) -> FollowCommand {
        let yaw_only = matches!(self.cfg.mode, FollowMode::FaceTarget(_));
        let (desired, mut stop) = match self.select(people) {
            Ok(p) => {
                let bearing = p.y.atan2(p.x);
                let range = p.x.hypot(p.y);
                let angular = if bearing.abs() < self.cfg.bearing_deadband_rad {
                    0.0
                } else {
                    self.cfg.kp_angular * bearing
                };
                let linear = if yaw_only || bearing.abs() > self.cfg.drive_bearing_limit_rad {
                    0.0
                } else {
                    // Slow down while turning: full speed only when facing the target.
                    self.cfg.kp_linear * (range - self.cfg.follow_distance_m) * bearing.cos()
                };
                (Twist::new(linear, angular), None)
            }
            Err(reason) => (Twist::ZERO, Some(reason)),
        };
        let desired = Twist::new(
            desired
                .linear
                .clamp(-self.cfg.max_reverse_mps, self.cfg.max_linear_mps),
            desired
                .angular
                .clamp(-self.cfg.max_angular_rps, self.cfg.max_angular_rps),
        );
        // Acceleration limits against the last command.
        let (prev_stamp, prev) = self.last.unwrap_or((stamp + -0.1, Twist::ZERO));
        let dt = stamp.secs_since(prev_stamp).clamp(0.0, 0.5);
        let step = |from: f64, to: f64, rate: f64| from + (to - from).clamp(-rate * dt, rate * dt);
        let mut out = Twist::new(
            step(prev.linear, desired.linear, self.cfg.max_linear_accel),
            step(prev.angular, desired.angular, self.cfg.max_angular_accel),
        );
        // Safety: all translation stops at once when anything is too close (the obstacle may be
        // behind); turning in place is allowed (the base is round).
        if let Some(d) = obstacles_closest_m {
            if d.is_finite() && d < self.cfg.safety_distance_m {
                out.linear = 0.0;
                stop = Some(StopReason::SafetyStop);
            }
        }
        self.last = Some((stamp, out));
        FollowCommand {
            stamp,
            twist: out,
            stop,
        }
    }
}
