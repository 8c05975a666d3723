//! Ground-truth controllers: drive the robot in Exp 3-5 before perception exists, and serve as
//! oracles in tests. Perception-based controllers implement the same `idtrack_core::Controller`.

use crate::scenario::{ControllerKind, PatrolPoint, Scenario};
use idtrack_core::{heading, ControlInput, Controller, GroundTruthFrame, SensorMessage, Twist};

/// Gains and limits of [`GroundTruthController`].
#[derive(Debug, Clone, PartialEq)]
pub struct GtControllerConfig {
    /// Yaw-rate gain on the bearing error, 1/s.
    pub k_angular: f64,
    /// Speed gain on the distance error, 1/s.
    pub k_linear: f64,
    /// Distance kept to the followed person, metres. 1.3 m keeps a 1.85 m tall person's face
    /// inside the image of a camera at 1.2 m (vertical field of view 55 deg).
    pub follow_distance: f64,
    pub max_linear: f64,
    pub max_angular: f64,
    /// Stop forward motion when any person is closer than this in front, metres.
    pub safety_distance: f64,
    /// Patrol: cruising speed (m/s) and yaw-rate limit (rad/s) of a service robot in an office.
    pub patrol_speed: f64,
    pub patrol_max_angular: f64,
    /// Patrol: turn in place while the next waypoint is more than this off the heading, radians.
    pub patrol_turn_in_place: f64,
    /// Patrol: a waypoint is reached within this distance, metres.
    pub patrol_reach: f64,
    /// Patrol: after this long stopped for someone in the way, seconds, back off slowly (at
    /// `patrol_back_off` m/s for `patrol_back_off_s`), as a navigation stack's recovery would: in
    /// a doorway neither would pass otherwise.
    pub patrol_blocked_s: f64,
    pub patrol_back_off: f64,
    pub patrol_back_off_s: f64,
}

impl Default for GtControllerConfig {
    fn default() -> Self {
        GtControllerConfig {
            k_angular: 2.0,
            k_linear: 0.8,
            follow_distance: 1.3,
            max_linear: 0.8,
            max_angular: 2.0,
            safety_distance: 0.5,
            patrol_speed: 0.5,
            patrol_max_angular: 0.8,
            patrol_turn_in_place: 0.35,
            patrol_reach: 0.3,
            patrol_blocked_s: 2.0,
            patrol_back_off: 0.15,
            patrol_back_off_s: 2.5,
        }
    }
}

/// Faces or follows people, or patrols a round of waypoints, using the simulator's ground truth
/// (`ControlInput::ground_truth`): the true robot pose stands in for a navigation stack's
/// localisation, so odometry errors show in the odometry the robot reports, not in where it goes.
/// Updates on odometry messages only, like a 50 Hz base controller.
#[derive(Debug, Clone)]
pub struct GroundTruthController {
    pub kind: ControllerKind,
    pub target: Option<String>,
    pub cfg: GtControllerConfig,
    /// The patrol round (`[robot] waypoints`).
    pub waypoints: Vec<PatrolPoint>,
    /// Index of the waypoint the patrol drives to, and how many it has reached.
    next: usize,
    reached: u64,
    /// Since when someone stands in the patrol's way, and until when the patrol backs off,
    /// seconds.
    blocked_since: Option<f64>,
    backing_until: f64,
}

impl GroundTruthController {
    pub fn new(kind: ControllerKind, target: Option<String>) -> Self {
        GroundTruthController {
            kind,
            target,
            cfg: GtControllerConfig::default(),
            waypoints: vec![],
            next: 0,
            reached: 0,
            blocked_since: None,
            backing_until: f64::NEG_INFINITY,
        }
    }
    /// The controller the scenario asks for (`controller = ...`, `target = ...`,
    /// `[robot] waypoints`).
    pub fn for_scenario(sc: &Scenario) -> Self {
        GroundTruthController {
            waypoints: sc.robot.waypoints.clone(),
            ..Self::new(sc.controller, sc.target.clone())
        }
    }
    /// Patrol: the index of the waypoint being driven to, and the number reached so far.
    pub fn patrol_progress(&self) -> (usize, u64) {
        (self.next, self.reached)
    }

    /// Whether anyone is close in front (base frame positions): forward motion stops.
    fn person_ahead(&self, people: &[(u32, &str, f64, f64)]) -> bool {
        people.iter().any(|p| {
            p.2 > 0.0 && p.2.hypot(p.3) < self.cfg.safety_distance + 0.25 && p.3.abs() < 0.5
        })
    }

    /// Drive to the next waypoint of the round: turn in place towards it when it is off to the
    /// side (as a navigation stack does at a corridor corner), else drive while steering.
    fn patrol(&mut self, gt: &GroundTruthFrame) -> Twist {
        if self.waypoints.is_empty() {
            return Twist::ZERO;
        }
        let r = gt.robot;
        let goal = |i: usize| {
            let w = self.waypoints[i];
            r.inverse_transform_point(nalgebra::Point2::new(w.x, w.y))
        };
        let mut g = goal(self.next);
        if g.x.hypot(g.y) < self.cfg.patrol_reach {
            self.next = (self.next + 1) % self.waypoints.len();
            self.reached += 1;
            g = goal(self.next);
        }
        let bearing = heading(g.x, g.y);
        let wmax = self.cfg.patrol_max_angular;
        let w = (self.cfg.k_angular * bearing).clamp(-wmax, wmax);
        let t = gt.stamp.secs_f64();
        let back_off = Twist::new(-self.cfg.patrol_back_off, 0.0);
        if t < self.backing_until {
            return back_off;
        }
        if self.person_ahead(&gt.people_in_base()) {
            let since = *self.blocked_since.get_or_insert(t);
            if t - since > self.cfg.patrol_blocked_s {
                self.blocked_since = None;
                self.backing_until = t + self.cfg.patrol_back_off_s;
                return back_off;
            }
            return Twist::new(0.0, w);
        }
        self.blocked_since = None;
        if bearing.abs() > self.cfg.patrol_turn_in_place {
            return Twist::new(0.0, w);
        }
        let v =
            (self.cfg.k_linear * g.x.hypot(g.y)).clamp(0.0, self.cfg.patrol_speed) * bearing.cos();
        Twist::new(v, w)
    }
}

impl Controller for GroundTruthController {
    fn on_message(&mut self, input: &ControlInput<'_>) -> Option<Twist> {
        if !matches!(input.message, SensorMessage::Odometry(_)) {
            return None;
        }
        if self.kind == ControllerKind::Patrol {
            return Some(self.patrol(input.ground_truth));
        }
        let people = input.ground_truth.people_in_base();
        let pick = match self.kind {
            ControllerKind::Stationary | ControllerKind::Patrol => return None,
            ControllerKind::FaceTarget | ControllerKind::FollowTarget => {
                let t = self.target.as_deref()?;
                people.iter().find(|p| p.1 == t).copied()
            }
            ControllerKind::FollowClosest => people
                .iter()
                .min_by(|a, b| (a.2.hypot(a.3)).total_cmp(&b.2.hypot(b.3)))
                .copied(),
        };
        let Some((_, _, x, y)) = pick else {
            return Some(Twist::ZERO);
        };
        let bearing = heading(x, y);
        let w = (self.cfg.k_angular * bearing).clamp(-self.cfg.max_angular, self.cfg.max_angular);
        if self.kind == ControllerKind::FaceTarget {
            return Some(Twist::new(0.0, w));
        }
        let dist = x.hypot(y);
        let mut v = (self.cfg.k_linear * (dist - self.cfg.follow_distance))
            .clamp(0.0, self.cfg.max_linear)
            * bearing.cos().max(0.0);
        // Safety: anyone close in front stops forward motion.
        if self.person_ahead(&people) {
            v = 0.0;
        }
        Some(Twist::new(v, w))
    }
}
