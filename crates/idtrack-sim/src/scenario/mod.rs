//! Scenario files: the room, its clutter, the people and their plans, the robot and its sensors.
//!
//! A scenario is TOML (see `scenarios/exp1.toml`). Every table rejects unknown keys, so a typo is an
//! error that names the file, the line and the field instead of a silently ignored setting. Every
//! field has a default so a scenario only states what differs. All fields are public: experiments
//! may change rates, image size or switch sensors off before building a [`crate::Simulator`].

mod load;
mod people;
mod rig;
mod room;
mod validate;
#[cfg(test)]
mod validate_tests;

pub use load::ScenarioError;
pub use people::{Facing, PersonConfig, Waypoint};
pub use rig::{CameraConfig, LaserConfig, MountConfig, OdomConfig, PatrolPoint, RobotConfig};
pub use room::{
    BoxConfig, ChairConfig, CylinderConfig, LightSpot, Lighting, Room, TableConfig, WallConfig,
};

use serde::Deserialize;

/// What drives the robot in a scenario.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ControllerKind {
    /// The robot never moves (Exp 1, Exp 2).
    #[default]
    Stationary,
    /// Yaw only, facing the named target (Exp 3).
    FaceTarget,
    /// Follow the closest person (Exp 4).
    FollowClosest,
    /// Follow the named target (Exp 5).
    FollowTarget,
    /// Drive the round of `[robot] waypoints` in a loop, as a navigation stack would: the
    /// moving-robot scenarios (`office_patrol`).
    Patrol,
}

/// A whole scenario.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Scenario {
    pub name: String,
    pub description: String,
    /// Length of the run, seconds.
    pub duration_s: f64,
    /// The person the robot should face or follow (Exp 3, Exp 5).
    pub target: Option<String>,
    /// Which ground-truth controller drives the robot when the scenario is run on its own.
    pub controller: ControllerKind,
    /// Random offset (metres, uniform in a disc) added to every waypoint, drawn from the seed, so
    /// runs with different seeds differ while keeping the scenario's plot.
    pub waypoint_jitter_m: f64,
    pub room: Room,
    pub lighting: Lighting,
    pub robot: RobotConfig,
    pub laser: LaserConfig,
    pub camera: CameraConfig,
    pub odom: OdomConfig,
    #[serde(rename = "wall")]
    pub walls: Vec<WallConfig>,
    #[serde(rename = "table")]
    pub tables: Vec<TableConfig>,
    #[serde(rename = "chair")]
    pub chairs: Vec<ChairConfig>,
    #[serde(rename = "pillar")]
    pub pillars: Vec<CylinderConfig>,
    #[serde(rename = "bin")]
    pub bins: Vec<CylinderConfig>,
    #[serde(rename = "cabinet")]
    pub cabinets: Vec<BoxConfig>,
    #[serde(rename = "person")]
    pub people: Vec<PersonConfig>,
}

impl Default for Scenario {
    fn default() -> Self {
        Scenario {
            name: "unnamed".into(),
            description: String::new(),
            duration_s: 60.0,
            target: None,
            controller: ControllerKind::Stationary,
            waypoint_jitter_m: 0.2,
            room: Room::default(),
            lighting: Lighting::default(),
            robot: RobotConfig::default(),
            laser: LaserConfig::default(),
            camera: CameraConfig::default(),
            odom: OdomConfig::default(),
            walls: vec![],
            tables: vec![],
            chairs: vec![],
            pillars: vec![],
            bins: vec![],
            cabinets: vec![],
            people: vec![],
        }
    }
}

impl Scenario {
    /// The target's index among the people.
    pub fn target_index(&self) -> Option<usize> {
        let t = self.target.as_ref()?;
        self.people.iter().position(|p| &p.name == t)
    }
}
