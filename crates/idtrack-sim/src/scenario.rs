//! Scenario files: the room, its clutter, the people and their plans, the robot and its sensors.
//!
//! A scenario is TOML (see `scenarios/exp1.toml`). Every table rejects unknown keys, so a typo is an
//! error that names the file, the line and the field instead of a silently ignored setting. Every
//! field has a default so a scenario only states what differs. All fields are public: experiments
//! may change rates, image size or switch sensors off before building a [`crate::Simulator`].

use serde::Deserialize;
use std::path::Path;

/// A scenario file could not be used. The message names the file, the line and the field.
#[derive(Debug, Clone, PartialEq)]
pub struct ScenarioError {
    pub file: String,
    /// 1-based line (0 when unknown).
    pub line: usize,
    /// 1-based column (0 when unknown).
    pub column: usize,
    /// Dotted path of the field, e.g. `person[2].speed`.
    pub field: String,
    pub message: String,
}

impl std::fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.file)?;
        if self.line > 0 {
            write!(f, ":{}:{}", self.line, self.column)?;
        }
        if !self.field.is_empty() {
            write!(f, ": field `{}`", self.field)?;
        }
        write!(f, ": {}", self.message)
    }
}

impl std::error::Error for ScenarioError {}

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

/// The room: a rectangle centred on the world origin, walls all round.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Room {
    pub width: f64,
    pub depth: f64,
    pub height: f64,
    pub wall_colour: [u8; 3],
    pub floor_colour: [u8; 3],
    pub ceiling_colour: [u8; 3],
}
impl Default for Room {
    fn default() -> Self {
        Room {
            width: 8.0,
            depth: 8.0,
            height: 2.7,
            wall_colour: [196, 190, 178],
            floor_colour: [120, 104, 88],
            ceiling_colour: [225, 225, 222],
        }
    }
}

/// Brightness of the scene: `ambient + gradient . (x, y)`, times any dim spots, clamped to
/// [0.2, 1.3]. Faces in dark places are pasted darker and blurred (as a real camera's longer
/// exposure and noise would).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Lighting {
    pub ambient: f64,
    /// Change of brightness per metre along x and y (a window on one side).
    pub gradient: [f64; 2],
    pub spots: Vec<LightSpot>,
}
impl Default for Lighting {
    fn default() -> Self {
        Lighting {
            ambient: 0.9,
            gradient: [0.03, 0.0],
            spots: vec![],
        }
    }
}

/// A region of different brightness (factor < 1 is darker).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LightSpot {
    pub x: f64,
    pub y: f64,
    pub r: f64,
    pub factor: f64,
}

/// A differential-drive base with Pioneer P3DX-like limits.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RobotConfig {
    pub x: f64,
    pub y: f64,
    pub yaw_deg: f64,
    /// Footprint radius, metres (P3DX: about 0.26 m).
    pub radius: f64,
    /// P3DX: 1.2 m/s.
    pub max_linear: f64,
    /// P3DX: 300 deg/s.
    pub max_angular_deg: f64,
    pub max_linear_acc: f64,
    pub max_angular_acc_deg: f64,
    pub colour: [u8; 3],
}
impl Default for RobotConfig {
    fn default() -> Self {
        RobotConfig {
            x: 0.0,
            y: 0.0,
            yaw_deg: 0.0,
            radius: 0.26,
            max_linear: 1.2,
            max_angular_deg: 300.0,
            max_linear_acc: 1.0,
            max_angular_acc_deg: 200.0,
            colour: [200, 40, 30],
        }
    }
}

/// Where a sensor sits on the base (see `idtrack_core::SensorMount`).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MountConfig {
    pub x: f64,
    #[serde(default)]
    pub y: f64,
    pub z: f64,
    #[serde(default)]
    pub yaw_deg: f64,
    /// Downward tilt of the sensor, degrees (positive looks down, as `SensorMount::pitch`). The
    /// camera renders it; the laser must be level (a tilted 2D scan plane is not simulated).
    #[serde(default)]
    pub pitch_deg: f64,
}
impl MountConfig {
    pub fn to_mount(&self) -> idtrack_core::SensorMount {
        idtrack_core::SensorMount {
            x: self.x,
            y: self.y,
            z: self.z,
            yaw: self.yaw_deg.to_radians(),
            pitch: self.pitch_deg.to_radians(),
        }
    }
}

/// A 2D LiDAR like the RPLIDAR A3 (360 deg, 0.225 deg, 10-15 Hz, 0.2-25 m).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LaserConfig {
    pub enabled: bool,
    pub rate_hz: f64,
    /// First scan's stamp, seconds (so scans do not line up with camera frames).
    pub phase_s: f64,
    pub beams: usize,
    pub range_min: f64,
    pub range_max: f64,
    /// Range noise standard deviation: `noise_std + noise_rel * range`, metres.
    pub noise_std: f64,
    pub noise_rel: f64,
    /// Probability that a beam returns nothing (reported as `inf`, or `0` for a fifth of them).
    pub dropout: f64,
    pub mount: MountConfig,
}
impl Default for LaserConfig {
    fn default() -> Self {
        LaserConfig {
            enabled: true,
            rate_hz: 12.0,
            phase_s: 0.013,
            beams: 1600,
            range_min: 0.2,
            range_max: 25.0,
            noise_std: 0.006,
            noise_rel: 0.004,
            dropout: 0.004,
            mount: MountConfig {
                x: 0.12,
                y: 0.0,
                z: 0.25,
                yaw_deg: 0.0,
                pitch_deg: 0.0,
            },
        }
    }
}

/// An RGB-D camera like a RealSense D435 (640x480, 69 deg HFOV, depth aligned to colour).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CameraConfig {
    pub enabled: bool,
    /// Emit `Rgb`/`Depth` messages. When false the camera still runs at its rate for the ground
    /// truth (`visible_to_camera`, `face_visible`) but renders no images: fast runs for face models.
    pub images: bool,
    pub depth: bool,
    pub rate_hz: f64,
    pub phase_s: f64,
    pub width: u32,
    pub height: u32,
    pub hfov_deg: f64,
    pub mount: MountConfig,
    /// Valid depth range, metres (D435: about 0.3-8 m beyond which it reports 0).
    pub depth_min: f64,
    pub depth_max: f64,
    /// Depth noise standard deviation `depth_noise_a + depth_noise_k * Z^2` (RealSense RMS error
    /// grows with the square of distance).
    pub depth_noise_a: f64,
    pub depth_noise_k: f64,
    /// Stereo baseline used to size the invalid band beside near objects (D435: 50 mm).
    pub baseline_m: f64,
    /// RGB pixel noise amplitude (8-bit levels).
    pub rgb_noise: f64,
    /// A face is pasted only when the head faces the camera within this yaw.
    pub face_max_yaw_deg: f64,
    /// ... and at least this fraction of the face box is unoccluded and inside the image ...
    pub face_min_visible: f64,
    /// ... and the face is at least this many pixels wide.
    pub face_min_px: f64,
}
impl Default for CameraConfig {
    fn default() -> Self {
        CameraConfig {
            enabled: true,
            images: true,
            depth: true,
            rate_hz: 30.0,
            phase_s: 0.004,
            width: 640,
            height: 480,
            hfov_deg: 69.4,
            mount: MountConfig {
                x: 0.05,
                y: 0.0,
                z: 1.2,
                yaw_deg: 0.0,
                pitch_deg: 0.0,
            },
            depth_min: 0.3,
            depth_max: 8.0,
            depth_noise_a: 0.001,
            depth_noise_k: 0.0025,
            baseline_m: 0.05,
            rgb_noise: 3.0,
            face_max_yaw_deg: 50.0,
            face_min_visible: 0.7,
            face_min_px: 8.0,
        }
    }
}

/// Odometry: rate of `Robot` messages and optional drift.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OdomConfig {
    pub rate_hz: f64,
    pub phase_s: f64,
    /// Standard deviation of the (per-run) scale error of odometric speed, fraction.
    pub linear_scale_std: f64,
    /// Random-walk yaw-rate bias noise, rad/s per sqrt(s).
    pub angular_noise: f64,
}
impl Default for OdomConfig {
    fn default() -> Self {
        OdomConfig {
            rate_hz: 50.0,
            phase_s: 0.0,
            linear_scale_std: 0.0,
            angular_noise: 0.0,
        }
    }
}

/// An extra wall segment.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WallConfig {
    pub from: [f64; 2],
    pub to: [f64; 2],
    #[serde(default = "default_wall_height")]
    pub height: f64,
    #[serde(default = "default_wall_colour")]
    pub colour: [u8; 3],
}
fn default_wall_height() -> f64 {
    2.7
}
fn default_wall_colour() -> [u8; 3] {
    [180, 180, 190]
}

/// A table: four thin legs (leg-like laser returns) under a slab top.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TableConfig {
    pub x: f64,
    pub y: f64,
    #[serde(default)]
    pub yaw_deg: f64,
    #[serde(default = "d_table_w")]
    pub width: f64,
    #[serde(default = "d_table_d")]
    pub depth: f64,
    #[serde(default = "d_table_h")]
    pub height: f64,
    #[serde(default = "d_table_leg")]
    pub leg_radius: f64,
    #[serde(default = "d_table_col")]
    pub colour: [u8; 3],
}
fn d_table_w() -> f64 {
    1.2
}
fn d_table_d() -> f64 {
    0.7
}
fn d_table_h() -> f64 {
    0.74
}
fn d_table_leg() -> f64 {
    0.03
}
fn d_table_col() -> [u8; 3] {
    [150, 110, 70]
}

/// A chair: four legs, a seat and a back.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ChairConfig {
    pub x: f64,
    pub y: f64,
    /// Direction the seated person would face.
    #[serde(default)]
    pub yaw_deg: f64,
    #[serde(default = "d_chair_leg")]
    pub leg_radius: f64,
    #[serde(default = "d_chair_col")]
    pub colour: [u8; 3],
}
fn d_chair_leg() -> f64 {
    0.02
}
fn d_chair_col() -> [u8; 3] {
    [60, 70, 110]
}

/// A vertical cylinder: a pillar or a bin.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CylinderConfig {
    pub x: f64,
    pub y: f64,
    pub radius: f64,
    #[serde(default = "d_cyl_h")]
    pub height: f64,
    #[serde(default = "d_cyl_col")]
    pub colour: [u8; 3],
}
fn d_cyl_h() -> f64 {
    2.7
}
fn d_cyl_col() -> [u8; 3] {
    [170, 170, 170]
}

/// A box standing on the floor (cabinet, shelf).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoxConfig {
    pub x: f64,
    pub y: f64,
    #[serde(default)]
    pub yaw_deg: f64,
    pub width: f64,
    pub depth: f64,
    pub height: f64,
    #[serde(default = "d_cyl_col")]
    pub colour: [u8; 3],
}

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
            shirt: [40, 90, 170],
            trousers: [50, 50, 60],
            hair: [45, 32, 22],
            skin: [205, 160, 130],
        }
    }
}

const BUILTIN: [(&str, &str); 7] = [
    ("exp1", include_str!("../scenarios/exp1.toml")),
    ("exp2", include_str!("../scenarios/exp2.toml")),
    ("exp3", include_str!("../scenarios/exp3.toml")),
    ("exp4", include_str!("../scenarios/exp4.toml")),
    ("exp5", include_str!("../scenarios/exp5.toml")),
    (
        "exp5_crossing",
        include_str!("../scenarios/exp5_crossing.toml"),
    ),
    (
        "exp5_target_leaves",
        include_str!("../scenarios/exp5_target_leaves.toml"),
    ),
];

impl Scenario {
    /// Names of the scenarios shipped with the crate.
    pub fn builtin_names() -> Vec<&'static str> {
        BUILTIN.iter().map(|(n, _)| *n).collect()
    }

    /// A shipped scenario (`exp1` .. `exp5`), embedded in the binary so it works from any directory.
    pub fn builtin(name: &str) -> Result<Scenario, ScenarioError> {
        match BUILTIN.iter().find(|(n, _)| *n == name) {
            Some((n, text)) => Scenario::from_toml_str(text, &format!("builtin:{n}.toml")),
            None => Err(ScenarioError {
                file: name.into(),
                line: 0,
                column: 0,
                field: "scenario".into(),
                message: format!(
                    "no built-in scenario of that name (have: {})",
                    Scenario::builtin_names().join(", ")
                ),
            }),
        }
    }

    /// A built-in name or a path to a TOML file.
    pub fn load(name_or_path: &str) -> Result<Scenario, ScenarioError> {
        if BUILTIN.iter().any(|(n, _)| *n == name_or_path) {
            Scenario::builtin(name_or_path)
        } else {
            Scenario::from_file(Path::new(name_or_path))
        }
    }

    pub fn from_file(path: &Path) -> Result<Scenario, ScenarioError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| ScenarioError {
            file: file.clone(),
            line: 0,
            column: 0,
            field: String::new(),
            message: format!("cannot read the scenario file: {e}"),
        })?;
        Scenario::from_toml_str(&text, &file)
    }

    /// Parse and check a scenario. `file` is only used in error messages.
    pub fn from_toml_str(text: &str, file: &str) -> Result<Scenario, ScenarioError> {
        let sc: Scenario = toml::from_str(text).map_err(|e| {
            let (line, column, field) = match e.span() {
                Some(span) => locate(text, span.start),
                None => (0, 0, String::new()),
            };
            let message = e.message().trim().to_string();
            // `unknown field `x``/`missing field `x`` name the field themselves; append it to the path.
            let field = match backticked(&message) {
                Some(f)
                    if message.starts_with("unknown field")
                        || message.starts_with("missing field") =>
                {
                    if field.is_empty() || field.ends_with(&f) {
                        join_field(&table_path_at(text, span_start(&e)), &f)
                    } else {
                        field
                    }
                }
                _ => field,
            };
            ScenarioError {
                file: file.into(),
                line,
                column,
                field: if field.is_empty() {
                    "(document)".into()
                } else {
                    field
                },
                message,
            }
        })?;
        sc.validate(text, file)?;
        Ok(sc)
    }

    /// Check the values (ranges, names, target) of a scenario built or edited in code.
    pub fn check(&self) -> Result<(), ScenarioError> {
        self.validate("", &format!("scenario `{}`", self.name))
    }

    fn validate(&self, text: &str, file: &str) -> Result<(), ScenarioError> {
        let err = |table: &str, idx: Option<usize>, key: &str, message: String| {
            let (line, column) = find_key_line(text, table, idx, key);
            let path = match idx {
                Some(i) => format!("{table}[{i}].{key}"),
                None if table.is_empty() => key.to_string(),
                None => format!("{table}.{key}"),
            };
            ScenarioError {
                file: file.into(),
                line,
                column,
                field: path,
                message,
            }
        };
        let pos = |v: f64| v.is_finite() && v > 0.0;
        if !pos(self.duration_s) {
            return Err(err(
                "",
                None,
                "duration_s",
                format!("must be > 0, got {}", self.duration_s),
            ));
        }
        for (k, v) in [
            ("width", self.room.width),
            ("depth", self.room.depth),
            ("height", self.room.height),
        ] {
            if !pos(v) {
                return Err(err("room", None, k, format!("must be > 0, got {v}")));
            }
        }
        let (hw, hd) = (self.room.width / 2.0, self.room.depth / 2.0);
        let inside = |x: f64, y: f64, m: f64| x.abs() < hw - m && y.abs() < hd - m;
        if !inside(self.robot.x, self.robot.y, self.robot.radius) {
            return Err(err(
                "robot",
                None,
                "x",
                "robot start is outside the room".into(),
            ));
        }
        for (k, v) in [
            ("max_linear", self.robot.max_linear),
            ("max_angular_deg", self.robot.max_angular_deg),
            ("max_linear_acc", self.robot.max_linear_acc),
            ("max_angular_acc_deg", self.robot.max_angular_acc_deg),
            ("radius", self.robot.radius),
        ] {
            if !pos(v) {
                return Err(err("robot", None, k, format!("must be > 0, got {v}")));
            }
        }
        for (k, v) in [
            ("rate_hz", self.laser.rate_hz),
            ("range_max", self.laser.range_max),
        ] {
            if !pos(v) {
                return Err(err("laser", None, k, format!("must be > 0, got {v}")));
            }
        }
        if self.laser.beams < 8 || self.laser.beams > 100_000 {
            return Err(err(
                "laser",
                None,
                "beams",
                format!("must be in 8..=100000, got {}", self.laser.beams),
            ));
        }
        if !(self.laser.range_min >= 0.0 && self.laser.range_min < self.laser.range_max) {
            return Err(err(
                "laser",
                None,
                "range_min",
                "must be >= 0 and below range_max".into(),
            ));
        }
        if !(0.0..=1.0).contains(&self.laser.dropout) {
            return Err(err(
                "laser",
                None,
                "dropout",
                "must be a probability in [0, 1]".into(),
            ));
        }
        if !pos(self.camera.rate_hz) {
            return Err(err(
                "camera",
                None,
                "rate_hz",
                format!("must be > 0, got {}", self.camera.rate_hz),
            ));
        }
        if self.camera.width < 16
            || self.camera.height < 16
            || self.camera.width > 4096
            || self.camera.height > 4096
        {
            return Err(err(
                "camera",
                None,
                "width",
                "image size must be 16..=4096 pixels".into(),
            ));
        }
        if !(self.camera.hfov_deg > 10.0 && self.camera.hfov_deg < 170.0) {
            return Err(err(
                "camera",
                None,
                "hfov_deg",
                "must be in (10, 170) degrees".into(),
            ));
        }
        if !(self.camera.mount.z > 0.0 && self.camera.mount.z < self.room.height) {
            return Err(err(
                "camera",
                None,
                "mount",
                "camera height must be inside the room".into(),
            ));
        }
        if !(-45.0..=45.0).contains(&self.camera.mount.pitch_deg) {
            return Err(err(
                "camera.mount",
                None,
                "pitch_deg",
                "must be within -45..=45 degrees".into(),
            ));
        }
        if self.laser.mount.pitch_deg != 0.0 {
            return Err(err(
                "laser.mount",
                None,
                "pitch_deg",
                "a tilted 2D laser is not simulated: must be 0".into(),
            ));
        }
        if !(self.camera.depth_min >= 0.0 && self.camera.depth_min < self.camera.depth_max) {
            return Err(err(
                "camera",
                None,
                "depth_min",
                "must be >= 0 and below depth_max".into(),
            ));
        }
        if !pos(self.odom.rate_hz) {
            return Err(err(
                "odom",
                None,
                "rate_hz",
                format!("must be > 0, got {}", self.odom.rate_hz),
            ));
        }
        for (i, p) in self.people.iter().enumerate() {
            if p.name.is_empty() {
                return Err(err(
                    "person",
                    Some(i),
                    "name",
                    "a person needs a name".into(),
                ));
            }
            if !inside(p.start[0], p.start[1], 0.15) {
                return Err(err(
                    "person",
                    Some(i),
                    "start",
                    "start is outside the room".into(),
                ));
            }
            if !pos(p.speed) || p.speed > 3.0 {
                return Err(err(
                    "person",
                    Some(i),
                    "speed",
                    format!("must be in (0, 3] m/s, got {}", p.speed),
                ));
            }
            if !(p.height > 1.0 && p.height < 2.3) {
                return Err(err(
                    "person",
                    Some(i),
                    "height",
                    format!("must be in (1.0, 2.3) m, got {}", p.height),
                ));
            }
            for w in &p.waypoints {
                if !inside(w.x, w.y, 0.15) {
                    return Err(err(
                        "person",
                        Some(i),
                        "waypoints",
                        format!("waypoint ({}, {}) is outside the room", w.x, w.y),
                    ));
                }
                if !(w.wait >= 0.0 && w.wait.is_finite()) {
                    return Err(err(
                        "person",
                        Some(i),
                        "waypoints",
                        "wait must be >= 0".into(),
                    ));
                }
            }
            if let Some([beyond, within]) = p.wait_for_robot {
                if !(within > 0.0 && beyond > within && beyond.is_finite()) {
                    return Err(err(
                        "person",
                        Some(i),
                        "wait_for_robot",
                        format!(
                            "must be [beyond_m, within_m] with beyond_m > within_m > 0, got [{beyond}, {within}]"
                        ),
                    ));
                }
            }
            if self.people[..i].iter().any(|q| q.name == p.name) {
                return Err(err(
                    "person",
                    Some(i),
                    "name",
                    format!("`{}` appears twice", p.name),
                ));
            }
        }
        match (&self.target, self.controller) {
            (Some(t), _) if !self.people.iter().any(|p| &p.name == t) => {
                return Err(err("", None, "target", format!("no person named `{t}`")));
            }
            (None, ControllerKind::FaceTarget | ControllerKind::FollowTarget) => {
                return Err(err(
                    "",
                    None,
                    "controller",
                    "this controller needs a `target`".into(),
                ));
            }
            _ => {}
        }
        Ok(())
    }

    /// The target's index among the people.
    pub fn target_index(&self) -> Option<usize> {
        let t = self.target.as_ref()?;
        self.people.iter().position(|p| &p.name == t)
    }
}

fn span_start(e: &toml::de::Error) -> usize {
    e.span().map(|s| s.start).unwrap_or(0)
}

fn backticked(msg: &str) -> Option<String> {
    let a = msg.find('`')?;
    let b = msg[a + 1..].find('`')?;
    Some(msg[a + 1..a + 1 + b].to_string())
}

fn join_field(table: &str, key: &str) -> String {
    if table.is_empty() {
        key.to_string()
    } else {
        format!("{table}.{key}")
    }
}

/// Line, column and dotted field path of a byte offset in a TOML document.
fn locate(text: &str, offset: usize) -> (usize, usize, String) {
    let offset = offset.min(text.len());
    let before = &text[..offset];
    let line = before.matches('\n').count() + 1;
    let line_start = before.rfind('\n').map(|i| i + 1).unwrap_or(0);
    let column = before[line_start..].chars().count() + 1;
    let line_text = text[line_start..].lines().next().unwrap_or("");
    let table = table_path_at(text, offset);
    let key = line_text
        .split_once('=')
        .map(|(k, _)| k.trim().trim_matches('"').to_string())
        .filter(|k| !k.is_empty() && !k.starts_with('['));
    let field = match key {
        Some(k) => join_field(&table, &k),
        None => table,
    };
    (line, column, field)
}

/// The table header in force at `offset`, with array-of-tables indices: `person[1]`.
fn table_path_at(text: &str, offset: usize) -> String {
    let mut counts: std::collections::HashMap<String, usize> = Default::default();
    let mut current = String::new();
    let mut pos = 0usize;
    for line in text.split_inclusive('\n') {
        if pos > offset {
            break;
        }
        let t = line.trim();
        if let Some(name) = t.strip_prefix("[[").and_then(|r| r.split("]]").next()) {
            let name = name.trim().to_string();
            let n = counts.entry(name.clone()).or_insert(0);
            current = format!("{name}[{n}]");
            *n += 1;
        } else if let Some(name) = t.strip_prefix('[').and_then(|r| r.split(']').next()) {
            current = name.trim().to_string();
        }
        pos += line.len();
    }
    current
}

/// Line and column of `key =` inside table `table` (the `idx`-th one for arrays of tables).
fn find_key_line(text: &str, table: &str, idx: Option<usize>, key: &str) -> (usize, usize) {
    let want = match idx {
        Some(i) => format!("{table}[{i}]"),
        None => table.to_string(),
    };
    let mut offset = 0usize;
    let mut header_line = 0usize;
    for (n, line) in text.split_inclusive('\n').enumerate() {
        let here = table_path_at(text, offset);
        if here == want {
            if header_line == 0 {
                header_line = n + 1;
            }
            let t = line.trim_start();
            if let Some((k, _)) = t.split_once('=') {
                if k.trim() == key {
                    return (n + 1, line.len() - t.len() + 1);
                }
            }
        }
        offset += line.len();
    }
    (header_line, if header_line > 0 { 1 } else { 0 })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtins_parse() {
        for n in Scenario::builtin_names() {
            let s = Scenario::builtin(n).unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(s.name, n);
            assert!(s.people.len() >= 3, "{n}");
        }
    }

    #[test]
    fn unknown_field_names_file_line_field() {
        let text = "name = \"x\"\n[[person]]\nname = \"obama\"\n\n[[person]]\nname = \"biden\"\nspead = 1.0\n";
        let e = Scenario::from_toml_str(text, "bad.toml").unwrap_err();
        assert_eq!(e.file, "bad.toml");
        assert_eq!(e.line, 7, "{e}");
        assert_eq!(e.field, "person[1].spead", "{e}");
        let s = e.to_string();
        assert!(s.starts_with("bad.toml:7:") && s.contains("spead"), "{s}");
    }

    #[test]
    fn wrong_type_names_field() {
        let text = "name = \"x\"\n[laser]\nrate_hz = \"fast\"\n";
        let e = Scenario::from_toml_str(text, "t.toml").unwrap_err();
        assert_eq!((e.line, e.field.as_str()), (3, "laser.rate_hz"), "{e}");
    }

    #[test]
    fn bad_value_names_field() {
        let text = "name = \"x\"\n[[person]]\nname = \"a\"\n[[person]]\nname = \"b\"\nspeed = -1\n";
        let e = Scenario::from_toml_str(text, "v.toml").unwrap_err();
        assert_eq!((e.line, e.field.as_str()), (6, "person[1].speed"), "{e}");
        let text = "name = \"x\"\ntarget = \"nobody\"\n[[person]]\nname = \"a\"\n";
        let e = Scenario::from_toml_str(text, "v.toml").unwrap_err();
        assert_eq!((e.line, e.field.as_str()), (2, "target"), "{e}");
    }

    #[test]
    fn syntax_error_has_line() {
        let text = "name = \"x\"\n[room]\nwidth = = 3\n";
        let e = Scenario::from_toml_str(text, "s.toml").unwrap_err();
        assert_eq!(e.line, 3, "{e}");
    }

    #[test]
    fn missing_file_named() {
        let e = Scenario::from_file(Path::new("/nonexistent/x.toml")).unwrap_err();
        assert!(e.to_string().contains("/nonexistent/x.toml"));
    }
}
