//! Following controllers: what the robot does with the identified people.
//!
//! [`FollowController`] is pure: identified people (base frame) and the closest obstacle in, a
//! [`FollowCommand`] out, time from the stamps. It covers the paper's three closed-loop
//! experiments ([`FollowMode`]): turning on the spot to face a named person (Exp 3), following
//! whoever is closest (Exp 4), and following a named person (Exp 5). The paper used "a simple
//! proportional controller"; this is one, on bearing and on distance error, plus the followed
//! person's own speed away from the robot fed forward (`velocity_feedforward`: without it the robot
//! trails a walking person by `v / kp_linear` beyond the follow distance), with the limits a real
//! base needs: speed and acceleration limits, turning before driving when the target is far off to
//! the side, a stop (decelerating within the limits) when the target is lost or its identity is
//! uncertain, and an immediate safety stop of forward motion when anything is closer than
//! `safety_distance_m`.
//!
//! **Search.** A named target can only be (re)identified when its face is in the camera's view:
//! a robot that merely stands still when it does not know its target may never see the face again
//! (the target walked past, or behind it). So while the target is lost or uncertain the robot does
//! not translate, but it turns in place to bring faces into view ([`SearchPhase`]): first to the
//! target held with a low confidence, or the target's last track if it is still there under a
//! doubtful name (each for `search_hold_last_track_s`), then to the other *candidates* (people
//! without a confident, unique name), the one nearest to where the target was last seen first,
//! each held in view for `search_dwell_s`; with no candidate left it turns to the last known
//! heading and then sweeps slowly. Where the target was last seen is kept in the odometry frame
//! ([`FollowController::set_odometry`]), or from the commands themselves when there is none.

use crate::snnts::{non_negative, positive};
use idtrack_core::{
    wrap_angle, FollowCommand, IdentifiedPerson, InputError, Pose2D, Stamp, StopReason, Twist,
};
use nalgebra::{Point2, Vector2};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;

/// Which person the robot attends to.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(
    rename_all = "snake_case",
    tag = "mode",
    content = "name",
    deny_unknown_fields
)]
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

/// Controller parameters. The paper says only that the robot is a Pioneer P3DX (Sec. IV) driven
/// by "a simple proportional controller" (Sec. V); every value here is ours. The limits are a
/// P3DX's comfortable indoor values (it can do 1.2 m/s and 300 deg/s). Deserialises from a
/// partial table (missing fields take their defaults); an unknown field is an error.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FollowConfig {
    /// Whom to attend to. Default [`FollowMode::FollowClosest`] (needs no name).
    pub mode: FollowMode,
    /// Distance kept to the target (body centre to base origin), metres. Default 1: ours, a
    /// comfortable personal distance.
    pub follow_distance_m: f64,
    /// Forward speed per metre of distance error, 1/s. Default 0.8: ours, full speed at 1 m of
    /// error.
    pub kp_linear: f64,
    /// Gain on the followed person's own speed away from the robot (feed-forward), 0..=1.
    /// Why: a proportional controller alone only moves when it lags, so behind a person walking
    /// at `v` it settles at `follow_distance_m + v / kp_linear` (1.7 m behind a 0.55 m/s walker
    /// with the defaults) and falls out of reach at every stop-and-go. With the person's speed
    /// added it keeps about `follow_distance_m`. 0: the pure proportional controller. Default 1.
    pub velocity_feedforward: f64,
    /// Time constant of the smoothing of that speed (differentiated positions), seconds.
    /// Default 0.5: ours, against the tracker's position noise.
    pub velocity_smoothing_s: f64,
    /// Yaw rate per radian of bearing, 1/s. Default 1.8: ours, the largest yaw rate at one
    /// radian off.
    pub kp_angular: f64,
    /// Largest forward speed, m/s. Default 0.8: ours, a P3DX's comfortable indoor speed.
    pub max_linear_mps: f64,
    /// Largest reverse speed (backing off a person who comes too close), m/s. Default 0.2: ours,
    /// slow (the camera does not see behind).
    pub max_reverse_mps: f64,
    /// Largest yaw rate, rad/s. Default 1.8: ours, about 100 deg/s.
    pub max_angular_rps: f64,
    /// Largest forward acceleration, m/s^2. Default 0.8: ours.
    pub max_linear_accel: f64,
    /// Largest yaw acceleration, rad/s^2. Default 4: ours.
    pub max_angular_accel: f64,
    /// No forward motion while the target is more than this far off the heading, radians.
    /// Default 1: ours, turn first when the target is well to the side.
    pub drive_bearing_limit_rad: f64,
    /// Below this name confidence the robot stops (`IdentityUncertain`), 0..=1. Default 0.4:
    /// ours, above the improved fusion's guesses (0.2) and doubts (0.3).
    pub min_name_confidence: f64,
    /// Anything in the way closer than this (from the base origin) stops translation at once,
    /// metres; smaller than `follow_distance_m`. Default 0.45: ours.
    pub safety_distance_m: f64,
    /// Half-width of the path swept by straight motion, metres: a return closer than
    /// `safety_distance_m` stops forward motion only when it is ahead (x >= 0) and within this of
    /// the path (|y| smaller), reverse motion only when it is behind. A return beside the path
    /// cannot come closer than this half-width by straight motion, so a person standing beside
    /// the robot does not freeze it while the target walks away. Must be > 0; infinity: stop for
    /// anything within the distance in any direction (what [`FollowController::command`] with a
    /// single distance does). Default 0.45, the safety distance itself, so the robot's own
    /// straight motion never brings anything closer than the safety distance.
    pub safety_corridor_half_width_m: f64,
    /// Follow-closest keeps its current person unless another is closer by this margin, metres.
    /// Default 0.3: ours, so that it does not flip between two people at similar distances.
    pub closest_switch_margin_m: f64,
    /// Bearing dead band for facing, radians (avoids hunting). Default 0.03: ours, under 2
    /// degrees.
    pub bearing_deadband_rad: f64,
    /// Turn in place to look for a lost or uncertain target (see the module docs). Off: stand.
    /// Default on.
    pub search: bool,
    /// How long a search candidate is held in view (a person must turn to the camera), seconds.
    /// Default 2.5: ours.
    pub search_dwell_s: f64,
    /// How long the target's own last track is held in view when it is still there under a
    /// doubtful name (a duplicate, or below the confidence threshold), seconds. It is the most
    /// likely target: the fusion may have renamed it from a neighbour's face. Default 10: ours.
    pub search_hold_last_track_s: f64,
    /// A candidate looked at is not looked at again for this long, seconds (>= 0). Default 12:
    /// ours.
    pub search_revisit_s: f64,
    /// A candidate is "in view" within this bearing (well inside the camera's 69 deg), radians.
    /// Default 15 degrees: ours.
    pub search_view_rad: f64,
    /// Yaw rate of the sweep when there is no candidate to look at, rad/s. Default 0.5: ours.
    pub search_sweep_rps: f64,
    /// Largest yaw rate while searching (the face must stay sharp), rad/s. Default 1.2: ours.
    pub search_max_rps: f64,
    /// How long the last known position of the target guides the search, seconds. Default 30:
    /// ours.
    pub search_memory_s: f64,
    /// Candidates farther than this are looked at last (faces too small to recognise), metres.
    /// Default 4: ours.
    pub search_max_range_m: f64,
}

impl Default for FollowConfig {
    fn default() -> Self {
        FollowConfig {
            mode: FollowMode::FollowClosest,
            follow_distance_m: 1.0,
            kp_linear: 0.8,
            velocity_feedforward: 1.0,
            velocity_smoothing_s: 0.5,
            kp_angular: 1.8,
            max_linear_mps: 0.8,
            max_reverse_mps: 0.2,
            max_angular_rps: 1.8,
            max_linear_accel: 0.8,
            max_angular_accel: 4.0,
            drive_bearing_limit_rad: 1.0,
            min_name_confidence: 0.4,
            safety_distance_m: 0.45,
            safety_corridor_half_width_m: 0.45,
            closest_switch_margin_m: 0.3,
            bearing_deadband_rad: 0.03,
            search: true,
            search_dwell_s: 2.5,
            search_hold_last_track_s: 10.0,
            search_revisit_s: 12.0,
            search_view_rad: 15f64.to_radians(),
            search_sweep_rps: 0.5,
            search_max_rps: 1.2,
            search_memory_s: 30.0,
            search_max_range_m: 4.0,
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

    /// Every field in its range; the error names the first field that is not.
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
            ("search_dwell_s", self.search_dwell_s),
            ("search_hold_last_track_s", self.search_hold_last_track_s),
            ("search_view_rad", self.search_view_rad),
            ("search_sweep_rps", self.search_sweep_rps),
            ("search_max_rps", self.search_max_rps),
            ("search_memory_s", self.search_memory_s),
            ("search_max_range_m", self.search_max_range_m),
            ("velocity_smoothing_s", self.velocity_smoothing_s),
        ] {
            positive(src, f, v)?;
        }
        if !(0.0..=1.0).contains(&self.velocity_feedforward) {
            return Err(InputError::bad_field(
                src,
                "velocity_feedforward",
                "must be in [0, 1]",
            ));
        }
        if !(self.max_reverse_mps.is_finite() && self.max_reverse_mps >= 0.0) {
            return Err(InputError::bad_field(
                src,
                "max_reverse_mps",
                "must be >= 0",
            ));
        }
        if self.safety_corridor_half_width_m.is_nan() || self.safety_corridor_half_width_m <= 0.0 {
            return Err(InputError::bad_field(
                src,
                "safety_corridor_half_width_m",
                "must be > 0 (infinity: any direction)",
            ));
        }
        if self.safety_distance_m >= self.follow_distance_m {
            return Err(InputError::bad_field(
                src,
                "safety_distance_m",
                "must be smaller than follow_distance_m",
            ));
        }
        for (f, v) in [
            ("search_revisit_s", self.search_revisit_s),
            ("closest_switch_margin_m", self.closest_switch_margin_m),
            ("bearing_deadband_rad", self.bearing_deadband_rad),
        ] {
            non_negative(src, f, v)?;
        }
        if !(0.0..=1.0).contains(&self.min_name_confidence) {
            return Err(InputError::bad_field(
                src,
                "min_name_confidence",
                format!("must be in [0, 1], got {}", self.min_name_confidence),
            ));
        }
        if let Some("") = self.mode.target() {
            return Err(InputError::bad_field(src, "mode", "target name is empty"));
        }
        Ok(())
    }
}

/// What the robot does while it has no confident target.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SearchPhase {
    /// Not searching: following, or nothing to search for.
    Idle,
    /// Turning to (or holding in view) a person whose face would settle who the target is.
    LookAt { track_id: u64 },
    /// Turning to where the target was last seen.
    LastSeen,
    /// Turning slowly in place.
    Sweep,
}

#[derive(Debug, Clone, Copy)]
struct Look {
    track_id: u64,
    /// When the candidate first came within `search_view_rad`.
    in_view_since: Option<Stamp>,
}

/// The followed person's velocity in the odometry frame, smoothed from successive positions of
/// the same track.
#[derive(Debug, Clone, Copy)]
struct PersonMotion {
    stamp: Stamp,
    track_id: Option<u64>,
    at: Point2<f64>,
    velocity: Vector2<f64>,
}

impl PersonMotion {
    /// Positions closer in time than this are not differentiated (the same scan seen twice).
    const MIN_DT_S: f64 = 0.05;
    /// A longer gap, another track or a faster jump starts again from rest.
    const MAX_DT_S: f64 = 0.5;
    const MAX_SPEED_MPS: f64 = 3.0;

    fn update(
        prev: Option<PersonMotion>,
        stamp: Stamp,
        track_id: Option<u64>,
        at: Point2<f64>,
        tau_s: f64,
    ) -> PersonMotion {
        let fresh = PersonMotion {
            stamp,
            track_id,
            at,
            velocity: Vector2::zeros(),
        };
        let Some(p) = prev.filter(|p| p.track_id == track_id) else {
            return fresh;
        };
        let dt = stamp.secs_since(p.stamp);
        if dt < Self::MIN_DT_S {
            return p;
        }
        let raw = (at - p.at) / dt;
        if dt > Self::MAX_DT_S || raw.norm() > Self::MAX_SPEED_MPS {
            return fresh;
        }
        let a = 1.0 - (-dt / tau_s).exp();
        PersonMotion {
            velocity: p.velocity + a * (raw - p.velocity),
            ..fresh
        }
    }
}

/// The closest obstacles in the robot's straight path (base frame), for the safety stop.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Obstacles {
    /// Closest point ahead (x > 0) within the corridor, distance from the base origin, metres.
    pub ahead_m: Option<f64>,
    /// Closest point behind (x < 0) within the corridor, metres.
    pub behind_m: Option<f64>,
}

impl Obstacles {
    /// From obstacle points in the base frame and the corridor half-width (infinity: every point
    /// counts both ways). Non-finite points are ignored.
    pub fn from_points(points: impl IntoIterator<Item = (f64, f64)>, half_width: f64) -> Self {
        let mut o = Obstacles::default();
        let min = |a: Option<f64>, b: f64| Some(a.map_or(b, |a| a.min(b)));
        for (x, y) in points {
            if !(x.is_finite() && y.is_finite()) {
                continue;
            }
            let d = x.hypot(y);
            if half_width.is_infinite() {
                o.ahead_m = min(o.ahead_m, d);
                o.behind_m = min(o.behind_m, d);
            } else if y.abs() < half_width {
                if x >= 0.0 {
                    o.ahead_m = min(o.ahead_m, d);
                }
                if x <= 0.0 {
                    o.behind_m = min(o.behind_m, d);
                }
            }
        }
        o
    }
}

/// The following controller.
#[derive(Debug, Clone)]
pub struct FollowController {
    cfg: FollowConfig,
    last: Option<(Stamp, Twist)>,
    /// Follow-closest / named target: the person being followed (track id, last position).
    current: Option<(Option<u64>, f64, f64)>,
    /// The robot's pose in its odometry frame (given, or integrated from the commands).
    pose: Pose2D,
    /// How the followed person moves, for the feed-forward.
    motion: Option<PersonMotion>,
    odometry_given: bool,
    /// Where the named target was last followed: stamp, odometry-frame position, track id.
    last_seen: Option<(Stamp, Point2<f64>, Option<u64>)>,
    look: Option<Look>,
    /// When each track was last looked at by the search.
    looked_at: HashMap<u64, Stamp>,
    /// The last-seen heading has been faced since the target was lost.
    faced_last_seen: bool,
    /// Direction of the sweep (+1 left), fixed when it starts so it does not dither.
    sweep_side: Option<f64>,
    phase: SearchPhase,
}

impl FollowController {
    pub fn new(cfg: FollowConfig) -> Result<Self, InputError> {
        cfg.validate()?;
        Ok(FollowController {
            cfg,
            last: None,
            current: None,
            pose: Pose2D::default(),
            motion: None,
            odometry_given: false,
            last_seen: None,
            look: None,
            looked_at: HashMap::new(),
            faced_last_seen: false,
            sweep_side: None,
            phase: SearchPhase::Idle,
        })
    }

    pub fn config(&self) -> &FollowConfig {
        &self.cfg
    }

    /// What the search is doing (after the last command).
    pub fn search_phase(&self) -> SearchPhase {
        self.phase
    }

    /// The person the last command attended to: track id and base-frame position at that
    /// command (`None` before one was chosen; kept while it is lost, as the last one).
    pub fn target(&self) -> Option<(Option<u64>, f64, f64)> {
        self.current
    }

    /// The robot's odometry pose at the next command (so that the last known position of a lost
    /// target stays put while the robot turns). Without it the controller integrates its own
    /// commands. Non-finite poses are ignored.
    pub fn set_odometry(&mut self, pose: Pose2D) {
        if pose.x.is_finite() && pose.y.is_finite() && pose.theta.is_finite() {
            self.pose = pose;
            self.odometry_given = true;
        }
    }

    /// Dead reckoning from the last command when no odometry comes in.
    fn advance_pose(&mut self, stamp: Stamp) {
        if self.odometry_given {
            return;
        }
        if let Some((t0, tw)) = self.last {
            let dt = stamp.secs_since(t0).clamp(0.0, 0.5);
            let th = self.pose.theta + 0.5 * tw.angular * dt;
            self.pose.x += tw.linear * th.cos() * dt;
            self.pose.y += tw.linear * th.sin() * dt;
            self.pose.theta = wrap_angle(self.pose.theta + tw.angular * dt);
        }
    }

    /// People who, seen face on, could turn out to be the target: no name, a name below the
    /// confidence threshold, or a name another person carries too.
    fn is_candidate(&self, p: &IdentifiedPerson, people: &[IdentifiedPerson]) -> bool {
        match p.name.as_deref() {
            None => true,
            Some(n) => {
                p.name_confidence < self.cfg.min_name_confidence
                    || self.cfg.mode.target() == Some(n)
                    || people
                        .iter()
                        .filter(|q| q.name.as_deref() == Some(n))
                        .count()
                        > 1
            }
        }
    }

    /// The yaw rate of the search for this instant (no translation while searching).
    fn search_turn(
        &mut self,
        stamp: Stamp,
        people: &[IdentifiedPerson],
        uncertain: Option<&IdentifiedPerson>,
    ) -> f64 {
        let cfg = &self.cfg;
        let limit = cfg.search_max_rps.min(cfg.max_angular_rps);
        let turn_to = |bearing: f64| {
            if bearing.abs() < cfg.bearing_deadband_rad {
                0.0
            } else {
                (cfg.kp_angular * bearing).clamp(-limit, limit)
            }
        };
        // The target itself with a doubtful name, else the target's last track: looked at first,
        // and held longer than the other candidates.
        let first = uncertain.and_then(|p| p.track_id);
        if let (Some(p), None) = (uncertain, first) {
            // No track id to remember it by: just face it.
            self.phase = SearchPhase::LastSeen;
            return turn_to(p.y.atan2(p.x));
        }
        let last_seen = self
            .last_seen
            .filter(|(t, _, _)| stamp.secs_since(*t) <= cfg.search_memory_s)
            .map(|(_, w, id)| (self.pose.inverse_transform_point(w), id));
        let priority = first.or(last_seen.and_then(|(_, id)| id));
        let finite = |p: &&IdentifiedPerson| p.x.is_finite() && p.y.is_finite();
        let candidates: Vec<&IdentifiedPerson> = people
            .iter()
            .filter(finite)
            .filter(|p| p.track_id.is_some() && self.is_candidate(p, people))
            .collect();
        // Keep looking at the current candidate until it has been in view for the dwell time.
        if let Some(look) = self.look {
            let p = candidates
                .iter()
                .find(|p| p.track_id == Some(look.track_id));
            let hold = if priority == Some(look.track_id) {
                cfg.search_hold_last_track_s
            } else {
                cfg.search_dwell_s
            };
            let done = look
                .in_view_since
                .is_some_and(|t| stamp.secs_since(t) >= hold);
            if p.is_none() || done {
                self.looked_at.insert(look.track_id, stamp);
                self.look = None;
            }
        }
        if self.look.is_none() {
            let revisit = cfg.search_revisit_s;
            let looked = &self.looked_at;
            let score = |p: &IdentifiedPerson| -> f64 {
                let range = p.x.hypot(p.y);
                let far = if range > cfg.search_max_range_m {
                    10.0
                } else {
                    0.0
                };
                let near_last = match last_seen {
                    _ if priority.is_some() && p.track_id == priority => -1.0,
                    Some((w, _)) => (p.x - w.x).hypot(p.y - w.y),
                    // Nothing known: the least turning first.
                    None => p.y.atan2(p.x).abs(),
                };
                far + near_last
            };
            self.look = candidates
                .iter()
                .filter(|p| {
                    p.track_id
                        .and_then(|id| looked.get(&id))
                        .is_none_or(|t| stamp.secs_since(*t) >= revisit)
                })
                .min_by(|a, b| score(a).total_cmp(&score(b)))
                .and_then(|p| p.track_id)
                .map(|track_id| Look {
                    track_id,
                    in_view_since: None,
                });
        }
        if let Some(look) = self.look.as_mut() {
            if let Some(p) = candidates
                .iter()
                .find(|p| p.track_id == Some(look.track_id))
            {
                let bearing = p.y.atan2(p.x);
                if bearing.abs() < cfg.search_view_rad && look.in_view_since.is_none() {
                    look.in_view_since = Some(stamp);
                }
                self.phase = SearchPhase::LookAt {
                    track_id: look.track_id,
                };
                return turn_to(bearing);
            }
        }
        // No one to look at: the last known heading, then a slow sweep towards its side.
        let last_bearing = last_seen.map(|(w, _)| w.y.atan2(w.x));
        if let Some(b) = last_bearing {
            if !self.faced_last_seen {
                // The sweep goes on the way the robot turns to the last heading.
                self.sweep_side
                    .get_or_insert(if b < 0.0 { -1.0 } else { 1.0 });
                if b.abs() < cfg.search_view_rad {
                    self.faced_last_seen = true;
                } else {
                    self.phase = SearchPhase::LastSeen;
                    return turn_to(b);
                }
            }
        }
        self.phase = SearchPhase::Sweep;
        // On to the side the target was last seen (it was walking that way), and keep to it.
        let side = *self.sweep_side.get_or_insert(match last_bearing {
            Some(b) if b < 0.0 => -1.0,
            _ => 1.0,
        });
        side * cfg.search_sweep_rps.min(limit)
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
                    self.current = Some((p.track_id, p.x, p.y));
                    return Err(StopReason::IdentityUncertain);
                }
                self.current = Some((p.track_id, p.x, p.y));
                Ok(p)
            }
        }
    }

    /// The target person as selected, when its name is below the confidence threshold.
    fn uncertain_target(&self, people: &[IdentifiedPerson]) -> Option<IdentifiedPerson> {
        let (id, x, y) = self.current?;
        let name = self.cfg.mode.target()?;
        people
            .iter()
            .filter(|p| p.name.as_deref() == Some(name))
            .find(|p| match (id, p.track_id) {
                (Some(a), Some(b)) => a == b,
                _ => p.x == x && p.y == y,
            })
            .cloned()
    }

    /// The command for this instant with only the distance to the closest obstacle known (any
    /// direction): translation stops whenever it is within `safety_distance_m`. See
    /// [`FollowController::command_with`].
    pub fn command(
        &mut self,
        stamp: Stamp,
        people: &[IdentifiedPerson],
        obstacles_closest_m: Option<f64>,
    ) -> FollowCommand {
        let o = Obstacles {
            ahead_m: obstacles_closest_m,
            behind_m: obstacles_closest_m,
        };
        self.command_with(stamp, people, &o)
    }

    /// The command for this instant. While the target is lost or uncertain `stop` says why and
    /// the twist has no translation, but it may turn in place (the search). `obstacles`: the
    /// closest returns in the path ahead and behind ([`Obstacles::from_points`]).
    pub fn command_with(
        &mut self,
        stamp: Stamp,
        people: &[IdentifiedPerson],
        obstacles: &Obstacles,
    ) -> FollowCommand {
        let yaw_only = matches!(self.cfg.mode, FollowMode::FaceTarget(_));
        self.advance_pose(stamp);
        let (desired, mut stop) = match self.select(people) {
            Ok(p) => {
                // Where the person is in the odometry frame.
                let w = self.pose.transform_point(Point2::new(p.x, p.y));
                if self.cfg.mode.target().is_some() {
                    self.last_seen = Some((stamp, w, p.track_id));
                    self.look = None;
                    self.looked_at.clear();
                    self.faced_last_seen = false;
                    self.sweep_side = None;
                }
                self.phase = SearchPhase::Idle;
                let bearing = p.y.atan2(p.x);
                let range = p.x.hypot(p.y);
                let angular = if bearing.abs() < self.cfg.bearing_deadband_rad {
                    0.0
                } else {
                    self.cfg.kp_angular * bearing
                };
                self.motion = Some(PersonMotion::update(
                    self.motion,
                    stamp,
                    p.track_id,
                    w,
                    self.cfg.velocity_smoothing_s,
                ));
                // The person's own speed away from the robot (never towards: backing off is the
                // proportional term's job).
                let away = (w - Point2::new(self.pose.x, self.pose.y))
                    .try_normalize(1e-6)
                    .zip(self.motion)
                    .map_or(0.0, |(dir, m)| m.velocity.dot(&dir).max(0.0));
                let linear = if yaw_only || bearing.abs() > self.cfg.drive_bearing_limit_rad {
                    0.0
                } else {
                    // Slow down while turning: full speed only when facing the target.
                    (self.cfg.velocity_feedforward * away
                        + self.cfg.kp_linear * (range - self.cfg.follow_distance_m))
                        * bearing.cos()
                };
                (Twist::new(linear, angular), None)
            }
            Err(reason) => {
                let turn = if self.cfg.search && self.cfg.mode.target().is_some() {
                    let uncertain = (reason == StopReason::IdentityUncertain)
                        .then(|| self.uncertain_target(people))
                        .flatten();
                    self.search_turn(stamp, people, uncertain.as_ref())
                } else {
                    self.phase = SearchPhase::Idle;
                    0.0
                };
                (Twist::new(0.0, turn), Some(reason))
            }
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
        // Safety: translation towards an obstacle in the path stops at once; turning in place is
        // allowed (the base is round).
        let blocked =
            |d: Option<f64>| d.is_some_and(|d| d.is_finite() && d < self.cfg.safety_distance_m);
        let blocked = if out.linear > 0.0 {
            blocked(obstacles.ahead_m)
        } else if out.linear < 0.0 {
            blocked(obstacles.behind_m)
        } else {
            // Standing: report the stop when the path the robot wanted to take is blocked.
            blocked(obstacles.ahead_m) && desired.linear > 0.0
                || blocked(obstacles.behind_m) && desired.linear < 0.0
        };
        if blocked {
            out.linear = 0.0;
            stop = Some(StopReason::SafetyStop);
        }
        self.last = Some((stamp, out));
        FollowCommand {
            stamp,
            twist: out,
            stop,
        }
    }
}
