//! Ground-truth controllers: drive the robot in Exp 3-5 before perception exists, and serve as
//! oracles in tests. Perception-based controllers implement the same `idtrack_core::Controller`.

use crate::scenario::{ControllerKind, Scenario};
use idtrack_core::{heading, ControlInput, Controller, SensorMessage, Twist};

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
        }
    }
}

/// Faces or follows people using the simulator's ground truth (`ControlInput::ground_truth`).
/// Updates on odometry messages only, like a 50 Hz base controller.
#[derive(Debug, Clone)]
pub struct GroundTruthController {
    pub kind: ControllerKind,
    pub target: Option<String>,
    pub cfg: GtControllerConfig,
}

impl GroundTruthController {
    pub fn new(kind: ControllerKind, target: Option<String>) -> Self {
        GroundTruthController {
            kind,
            target,
            cfg: GtControllerConfig::default(),
        }
    }
    /// The controller the scenario asks for (`controller = ...`, `target = ...`).
    pub fn for_scenario(sc: &Scenario) -> Self {
        Self::new(sc.controller, sc.target.clone())
    }
}

impl Controller for GroundTruthController {
    fn on_message(&mut self, input: &ControlInput<'_>) -> Option<Twist> {
        if !matches!(input.message, SensorMessage::Odometry(_)) {
            return None;
        }
        let people = input.ground_truth.people_in_base();
        let pick = match self.kind {
            ControllerKind::Stationary => return None,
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
        if people.iter().any(|p| {
            p.2 > 0.0 && p.2.hypot(p.3) < self.cfg.safety_distance + 0.25 && p.3.abs() < 0.5
        }) {
            v = 0.0;
        }
        Some(Twist::new(v, w))
    }
}
