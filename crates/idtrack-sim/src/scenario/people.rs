//! The people: identity, appearance and the plan each walks.

use serde::Deserialize;

/// Which way a person turns while waiting at a waypoint.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Facing {
    /// Keep the current body yaw.
    #[default]
    Keep,
    /// Face the robot.
    Robot,
    /// Turn the back to the robot.
    Away,
    /// Face the direction `yaw_deg` of the waypoint.
    Yaw,
}

/// A place a person walks to, then waits.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Waypoint {
    pub x: f64,
    pub y: f64,
    /// Seconds to stand still on arrival.
    #[serde(default)]
    pub wait: f64,
    #[serde(default)]
    pub face: Facing,
    #[serde(default)]
    pub yaw_deg: f64,
}

/// A person: appearance, identity and plan.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PersonConfig {
    /// Identity, the same name as the face gallery uses (`knn_examples/train/<name>`).
    pub name: String,
    pub start: [f64; 2],
    pub yaw_deg: f64,
    /// Face the robot at the start (overrides `yaw_deg`).
    pub start_facing_robot: bool,
    /// Seconds before the person starts on their waypoints.
    pub start_delay: f64,
    /// Body height, metres (head top).
    pub height: f64,
    /// Preferred walking speed, m/s.
    pub speed: f64,
    pub waypoints: Vec<Waypoint>,
    /// Start again from the first waypoint after the last (TOML key `loop`).
    #[serde(rename = "loop")]
    pub looped: bool,
    /// Amplitude of random looking around (head yaw relative to the body), degrees.
    pub look_around_deg: f64,
    /// Time windows `[start, end]` (seconds) in which the person looks away from the robot.
    pub turn_away: Vec<[f64; 2]>,
    /// `[beyond_m, within_m]`: a person who leads the robot stops walking and turns to face it
    /// when the robot is more than `beyond_m` away, and walks on once it is within `within_m`
    /// (a user who is being followed looks back and waits for a robot that has fallen behind).
    /// Only while no wall or screen stands between them: one who cannot see the robot walks on.
    /// Absent: the person ignores the robot.
    pub wait_for_robot: Option<[f64; 2]>,
    /// Someone pushed off the way to their next waypoint (stepping aside for the robot into a
    /// doorway) so that a wall stands between them and it walks back to where they last had it
    /// in sight, instead of pressing against the wall: people know the way round. Off by
    /// default (the paper's room has no doors to be pushed through).
    pub keep_to_path: bool,
    pub shirt: [u8; 3],
    pub trousers: [u8; 3],
    pub hair: [u8; 3],
    pub skin: [u8; 3],
}
impl Default for PersonConfig {
    fn default() -> Self {
        PersonConfig {
            name: String::new(),
            start: [2.0, 0.0],
            yaw_deg: 180.0,
            start_facing_robot: false,
            start_delay: 0.0,
            height: 1.75,
            speed: 0.9,
            waypoints: vec![],
            looped: true,
            look_around_deg: 25.0,
            turn_away: vec![],
            wait_for_robot: None,
            keep_to_path: false,
            shirt: [40, 90, 170],
            trousers: [50, 50, 60],
            hair: [45, 32, 22],
            skin: [205, 160, 130],
        }
    }
}
