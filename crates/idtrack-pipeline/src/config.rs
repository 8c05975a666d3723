//! The one configuration of a pipeline, as a TOML file or built in code.
//!
//! Every field has a default, so a file names only what it changes; a field the pipeline does not
//! know is an error naming the file and the field's path (a misspelt knob must not be silently
//! ignored). Where the defaults come from:
//!
//! * `tracker`: [`TrackerConfig::new`] (the leg detector, Kalman filter and track lifecycle of
//!   the leg_tracker / SPENCER lineage the paper builds on), with global-nearest-neighbour
//!   (Hungarian) association: our choice (the paper says nearest neighbour without saying
//!   greedy or global); one association for every entry point.
//! * `fusion.method`: `improved`; `fusion.snnts.theta_thres_deg` = 15 deg, the paper's
//!   theta_thres (Sec. III-C).
//! * `faces.rate_hz`: none, every colour image goes through the face networks (the paper runs
//!   them on every frame). `faces.search`, `faces.tracks` and `faces.once`: where the detector
//!   looks and which faces are embedded ([`crate::face_search`], [`crate::face_guided`]; the
//!   numbers are documented there and measured in `docs/face.md`).
//! * `follow.mode`: `off`; `follow.controller.follow_distance_m` = 1.0 m, our choice (the
//!   paper states no follow distance); speed limits a Pioneer P3DX's comfortable indoor values
//!   ([`FollowConfig`]).
//! * `mounts`: the robot of the paper's setup as the simulator builds it (laser 0.12 m ahead of
//!   the base at 0.25 m, camera 0.05 m ahead at 1.2 m, both looking forward).

use idtrack_core::{InputError, SensorMount};
use idtrack_fusion::{
    FaceDepthConfig, FirstFrameConfig, FollowConfig, FollowMode, ImprovedConfig, SnntsConfig,
};
use idtrack_track::{AssociationMethod, TrackerConfig};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Why a configuration cannot be used. Every variant names the file (or "built-in config").
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    #[error("{file}: {message}")]
    Read { file: String, message: String },
    #[error("{file}: not a pipeline config: {message}")]
    Parse { file: String, message: String },
    #[error("{file}: unknown field `{field}`")]
    UnknownField { file: String, field: String },
    #[error("{file}: `{field}` counted frames and is now `{new}`, in seconds (`idtrack config default` shows every field)")]
    RenamedField {
        file: String,
        field: String,
        new: String,
    },
    #[error("{file}: {}", field_error(section, error))]
    Invalid {
        file: String,
        section: &'static str,
        error: InputError,
    },
}

/// A bad value as `field \`section.field\`: why`: the section is said once (the stage's own
/// error names its config by another word, which is left out).
fn field_error(section: &str, e: &InputError) -> String {
    match e {
        InputError::BadField { field, message, .. } => {
            format!("field `{section}.{field}`: {message}")
        }
        other => format!("[{section}]: {other}"),
    }
}

/// Which identity fusion runs behind the tracker.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FusionMethod {
    /// Baseline (a), the paper's "FaceNet": recognised faces placed by depth, no tracker.
    FaceDepth,
    /// Baseline (b), the paper's "SPENCER": tracks named once by an operator.
    FirstFrameIds,
    /// The paper's SNNTS.
    Snnts,
    /// The improved fusion.
    #[default]
    Improved,
}

impl FusionMethod {
    pub const ALL: [FusionMethod; 4] = [
        FusionMethod::FaceDepth,
        FusionMethod::FirstFrameIds,
        FusionMethod::Snnts,
        FusionMethod::Improved,
    ];

    /// The name in config files and on the command line.
    pub fn key(self) -> &'static str {
        match self {
            FusionMethod::FaceDepth => "face_depth",
            FusionMethod::FirstFrameIds => "first_frame_ids",
            FusionMethod::Snnts => "snnts",
            FusionMethod::Improved => "improved",
        }
    }

    pub fn parse(s: &str) -> Option<FusionMethod> {
        FusionMethod::ALL.into_iter().find(|m| m.key() == s)
    }
}

/// The fusion and the parameters of each method (only the chosen one's are used).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct FusionSettings {
    pub method: FusionMethod,
    pub snnts: SnntsConfig,
    pub improved: ImprovedConfig,
    pub face_depth: FaceDepthConfig,
    pub first_frame: FirstFrameConfig,
}

/// The face source's schedule.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct FaceSettings {
    /// Run the face networks on at most this many images per second (they cost 0.06-0.2 s of
    /// CPU an image on a laptop core); none: every image.
    pub rate_hz: Option<f64>,
    /// Where the detector looks: `full` (every image whole) or `tracks` (the confirmed tracks'
    /// heads, plus a full sweep every `tracks.sweep_period_s`).
    pub search: crate::face_search::SearchKind,
    /// The head regions of `search = "tracks"`.
    pub tracks: crate::face_search::TrackSearchSettings,
    /// Recognise once per track, then verify (see [`crate::face_guided`]).
    pub once: crate::face_guided::OnceSettings,
}

/// Whom the robot follows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FollowKind {
    /// Perceive only: no command.
    #[default]
    Off,
    /// Follow the closest tracked person, whoever it is (the paper's Exp 4).
    Closest,
    /// Follow the person named `target` (Exp 5).
    Target,
    /// Turn in place to face the person named `target` (Exp 3).
    Face,
}

/// The follower: the mode, the target's name and the controller's gains and limits.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct FollowSettings {
    pub mode: FollowKind,
    pub target: Option<String>,
    /// The controller (its own `mode` is set from `mode` and `target`; do not give it).
    pub controller: FollowConfig,
    /// With no laser scan for longer than this (seconds of data time, measured on every other
    /// message), the follower commands a stop (`StopReason::SensorStale`): a robot that cannot
    /// see ahead must not drive on its last command. 0.5 s is five scans of a 10 Hz laser.
    pub max_scan_age_s: f64,
}

impl Default for FollowSettings {
    fn default() -> Self {
        FollowSettings {
            mode: FollowKind::Off,
            target: None,
            controller: FollowConfig::default(),
            max_scan_age_s: 0.5,
        }
    }
}

impl FollowSettings {
    /// The controller's mode, `None` when following is off.
    pub fn follow_mode(&self) -> Result<Option<FollowMode>, InputError> {
        let target = || {
            self.target
                .clone()
                .filter(|t| !t.is_empty())
                .ok_or_else(|| InputError::bad_field("follow", "target", "needed by this mode"))
        };
        Ok(match self.mode {
            FollowKind::Off => None,
            FollowKind::Closest => Some(FollowMode::FollowClosest),
            FollowKind::Target => Some(FollowMode::FollowTarget(target()?)),
            FollowKind::Face => Some(FollowMode::FaceTarget(target()?)),
        })
    }

    /// The settings that make the controller run in `mode`.
    pub fn with_mode(mode: &FollowMode) -> Self {
        let (kind, target) = match mode {
            FollowMode::FollowClosest => (FollowKind::Closest, None),
            FollowMode::FollowTarget(n) => (FollowKind::Target, Some(n.clone())),
            FollowMode::FaceTarget(n) => (FollowKind::Face, Some(n.clone())),
        };
        FollowSettings {
            mode: kind,
            target,
            ..FollowSettings::default()
        }
    }
}

/// Where the laser and the camera sit on the robot (base frame: x forward, y left, z up).
///
/// A mount given in a file is the whole mount: its missing fields are 0 (a level sensor on the
/// base's axis), not the default robot's values, so `[mounts.laser] x = 0.2` means exactly that.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Mounts {
    /// A recording's or robot's `/tf_static` mount of the laser (`frames.base_frame` <- the
    /// scan's `frame_id`) replaces `laser` when it holds one: the robot knows its sensors better
    /// than a config file.
    pub laser_from_tf: bool,
    #[serde(deserialize_with = "mount_zero_default")]
    pub laser: SensorMount,
    #[serde(deserialize_with = "mount_zero_default")]
    pub camera: SensorMount,
}

/// The field that replaced `path`, when it is a tracker field that counted frames.
fn renamed_field(path: &str) -> Option<String> {
    let old = path.strip_prefix("tracker.lifecycle.")?;
    idtrack_track::RENAMED_FIELDS
        .iter()
        .find(|(o, _)| *o == old)
        .map(|(_, new)| format!("tracker.lifecycle.{new}"))
}

/// A [`SensorMount`] whose missing fields are 0 (metres, radians).
fn mount_zero_default<'de, D: serde::Deserializer<'de>>(d: D) -> Result<SensorMount, D::Error> {
    #[derive(Deserialize)]
    #[serde(default, deny_unknown_fields)]
    struct Given {
        x: f64,
        y: f64,
        z: f64,
        yaw: f64,
        pitch: f64,
    }
    impl Default for Given {
        fn default() -> Self {
            Given {
                x: 0.0,
                y: 0.0,
                z: 0.0,
                yaw: 0.0,
                pitch: 0.0,
            }
        }
    }
    let g = Given::deserialize(d)?;
    Ok(SensorMount {
        x: g.x,
        y: g.y,
        z: g.z,
        yaw: g.yaw,
        pitch: g.pitch,
    })
}

impl Default for Mounts {
    fn default() -> Self {
        Mounts {
            laser_from_tf: true,
            laser: SensorMount {
                x: 0.12,
                y: 0.0,
                z: 0.25,
                yaw: 0.0,
                pitch: 0.0,
            },
            camera: SensorMount {
                x: 0.05,
                y: 0.0,
                z: 1.2,
                yaw: 0.0,
                pitch: 0.0,
            },
        }
    }
}

/// Everything a [`crate::Pipeline`] is built from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct PipelineConfig {
    pub tracker: TrackerConfig,
    pub fusion: FusionSettings,
    pub faces: FaceSettings,
    pub follow: FollowSettings,
    pub mounts: Mounts,
    /// Where the base pose and the laser mount come from (odometry messages, or a `/tf` fixed
    /// frame).
    pub frames: crate::frames::FramesConfig,
}

impl Default for PipelineConfig {
    fn default() -> Self {
        PipelineConfig {
            tracker: default_tracker(),
            fusion: FusionSettings::default(),
            faces: FaceSettings::default(),
            follow: FollowSettings::default(),
            mounts: Mounts::default(),
            frames: crate::frames::FramesConfig::default(),
        }
    }
}

/// The tracker every entry point runs: [`TrackerConfig::new`] with Hungarian association.
pub fn default_tracker() -> TrackerConfig {
    let mut cfg = TrackerConfig::new();
    cfg.association.method = AssociationMethod::Hungarian;
    cfg
}

const BUILT_IN: &str = "built-in config";

impl PipelineConfig {
    /// The defaults with the given fusion.
    pub fn with_fusion(method: FusionMethod) -> Self {
        let mut c = PipelineConfig::default();
        c.fusion.method = method;
        c
    }

    /// A config from TOML text; `file` names it in errors. Validated.
    pub fn from_toml_str(text: &str, file: &str) -> Result<Self, ConfigError> {
        let parse = |message: String| ConfigError::Parse {
            file: file.to_string(),
            message,
        };
        // `follow.controller.mode` would be silently replaced by `follow.mode`: refuse it.
        let value: toml::Table = text
            .parse()
            .map_err(|e: toml::de::Error| parse(e.to_string()))?;
        let controller_mode = value
            .get("follow")
            .and_then(|f| f.get("controller"))
            .and_then(|c| c.get("mode"));
        if controller_mode.is_some() {
            return Err(ConfigError::Invalid {
                file: file.to_string(),
                section: "follow.controller",
                error: InputError::bad_field(
                    "follow.controller",
                    "mode",
                    "set the mode with follow.mode and follow.target",
                ),
            });
        }
        let mut unknown = Vec::new();
        let de = toml::Deserializer::new(text);
        let cfg: PipelineConfig =
            serde_ignored::deserialize(de, |path| unknown.push(path.to_string()))
                .map_err(|e| parse(e.to_string()))?;
        if let Some(field) = unknown.into_iter().next() {
            let file = file.to_string();
            return Err(match renamed_field(&field) {
                Some(new) => ConfigError::RenamedField { file, field, new },
                None => ConfigError::UnknownField { file, field },
            });
        }
        cfg.validate_as(file)?;
        Ok(cfg)
    }

    /// A config file (TOML).
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| ConfigError::Read {
            file: file.clone(),
            message: e.to_string(),
        })?;
        PipelineConfig::from_toml_str(&text, &file)
    }

    /// The config as TOML (every field, defaults included).
    pub fn to_toml(&self) -> Result<String, toml::ser::Error> {
        let mut t = toml::Table::try_from(self)?;
        // The controller's mode is written as `follow.mode` and `follow.target`.
        if let Some(toml::Value::Table(c)) = t
            .get_mut("follow")
            .and_then(|f| f.as_table_mut())
            .and_then(|f| f.get_mut("controller"))
        {
            c.remove("mode");
        }
        toml::to_string(&t)
    }

    /// Check every section (a config built in code).
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.validate_as(BUILT_IN)
    }

    fn validate_as(&self, file: &str) -> Result<(), ConfigError> {
        let bad = |section: &'static str| {
            move |error: InputError| ConfigError::Invalid {
                file: file.to_string(),
                section,
                error,
            }
        };
        self.tracker.validate("tracker").map_err(bad("tracker"))?;
        let f = &self.fusion;
        match f.method {
            FusionMethod::Snnts => f.snnts.validate().map_err(bad("fusion.snnts"))?,
            FusionMethod::Improved => f.improved.validate().map_err(bad("fusion.improved"))?,
            FusionMethod::FaceDepth => {
                idtrack_fusion::FaceDepth::new(f.face_depth.clone())
                    .map(drop)
                    .map_err(bad("fusion.face_depth"))?;
            }
            FusionMethod::FirstFrameIds => {
                idtrack_fusion::FirstFrameIds::new(f.first_frame.clone())
                    .map(drop)
                    .map_err(bad("fusion.first_frame"))?;
            }
        }
        let age = self.follow.max_scan_age_s;
        if !(age.is_finite() && age > 0.0) {
            return Err(bad("follow")(InputError::bad_field(
                "follow",
                "max_scan_age_s",
                format!("must be > 0 seconds, got {age}"),
            )));
        }
        if let Some(r) = self.faces.rate_hz {
            if !(r.is_finite() && r > 0.0) {
                return Err(bad("faces")(InputError::bad_field(
                    "faces",
                    "rate_hz",
                    format!("expected a positive number of images per second, got {r}"),
                )));
            }
        }
        self.faces
            .tracks
            .validate("faces.tracks")
            .map_err(bad("faces.tracks"))?;
        self.faces
            .once
            .validate("faces.once")
            .map_err(bad("faces.once"))?;
        if let Some(mode) = self.follow.follow_mode().map_err(bad("follow"))? {
            FollowConfig {
                mode,
                ..self.follow.controller.clone()
            }
            .validate()
            .map_err(bad("follow.controller"))?;
        }
        for (field, m) in [
            ("laser", &self.mounts.laser),
            ("camera", &self.mounts.camera),
        ] {
            if ![m.x, m.y, m.z, m.yaw, m.pitch]
                .iter()
                .all(|v| v.is_finite())
            {
                return Err(bad("mounts")(InputError::bad_field(
                    "mounts",
                    field,
                    format!("every number must be finite, got {m:?}"),
                )));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_the_papers_and_round_trip_through_toml() {
        let c = PipelineConfig::default();
        assert_eq!(c.fusion.snnts.theta_thres_deg, 15.0);
        assert_eq!(c.follow.controller.follow_distance_m, 1.0);
        assert_eq!(c.tracker.association.method, AssociationMethod::Hungarian);
        assert_eq!(c.follow.mode, FollowKind::Off);
        let text = c.to_toml().unwrap();
        assert_eq!(PipelineConfig::from_toml_str(&text, "x.toml").unwrap(), c);
        assert_eq!(PipelineConfig::from_toml_str("", "x.toml").unwrap(), c);
    }

    #[test]
    fn a_file_changes_only_what_it_names() {
        let c = PipelineConfig::from_toml_str(
            "[fusion]\nmethod = \"snnts\"\nsnnts.theta_thres_deg = 10.0\n\
             [faces]\nrate_hz = 5.0\nsearch = \"tracks\"\nonce.enabled = true\n\
             [follow]\nmode = \"target\"\ntarget = \"alice\"\ncontroller.follow_distance_m = 1.5\n\
             [tracker.association]\nmethod = \"greedy\"\n",
            "robot.toml",
        )
        .unwrap();
        assert_eq!(c.fusion.method, FusionMethod::Snnts);
        assert_eq!(c.fusion.snnts.theta_thres_deg, 10.0);
        assert_eq!(c.fusion.snnts.history_s, SnntsConfig::default().history_s);
        assert_eq!(c.faces.rate_hz, Some(5.0));
        assert_eq!(c.faces.search, crate::face_search::SearchKind::Tracks);
        assert!(c.faces.once.enabled);
        assert_eq!(c.faces.tracks, Default::default());
        assert_eq!(
            c.follow.follow_mode().unwrap(),
            Some(FollowMode::FollowTarget("alice".into()))
        );
        assert_eq!(c.follow.controller.follow_distance_m, 1.5);
        assert_eq!(c.tracker.association.method, AssociationMethod::Greedy);
    }

    #[test]
    fn a_mount_names_only_its_non_zero_fields() {
        let c = PipelineConfig::from_toml_str("[mounts.laser]\nx = 0.2\nz = 0.3\n", "robot.toml")
            .unwrap();
        assert_eq!(
            c.mounts.laser,
            SensorMount {
                x: 0.2,
                y: 0.0,
                z: 0.3,
                yaw: 0.0,
                pitch: 0.0
            }
        );
        assert_eq!(c.mounts.camera, Mounts::default().camera);
        let e = PipelineConfig::from_toml_str("[mounts.camera]\nroll = 0.1\n", "robot.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("robot.toml") && e.contains("roll"), "{e}");
    }

    #[test]
    fn unknown_fields_are_rejected_with_file_and_path() {
        for (text, field) in [
            (
                "[fusion.snnts]\ntheta_thres = 10.0\n",
                "fusion.snnts.theta_thres",
            ),
            ("[folow]\nmode = \"closest\"\n", "folow"),
            (
                "[tracker.association]\ngate = 3.0\n",
                "tracker.association.gate",
            ),
        ] {
            // Stage configs reject unknown fields themselves (the parser then names the line and
            // the fields it expected); other sections are caught with their whole path.
            let e = PipelineConfig::from_toml_str(text, "robot.toml")
                .unwrap_err()
                .to_string();
            let last = field.rsplit('.').next().unwrap();
            assert!(
                e.starts_with("robot.toml: ")
                    && (e.contains(&format!("unknown field `{field}`"))
                        || e.contains(&format!("unknown field `{last}`"))),
                "{field}: {e}"
            );
        }
    }

    #[test]
    fn frame_counts_of_the_tracker_name_the_field_in_seconds() {
        for (old, new) in idtrack_track::RENAMED_FIELDS {
            let text = format!("[tracker.lifecycle]\n{old} = 20\n");
            let e = PipelineConfig::from_toml_str(&text, "robot.toml")
                .unwrap_err()
                .to_string();
            assert!(
                e.starts_with("robot.toml: ")
                    && e.contains(&format!("`tracker.lifecycle.{old}`"))
                    && e.contains(&format!("`tracker.lifecycle.{new}`")),
                "{old}: {e}"
            );
        }
    }

    #[test]
    fn bad_values_name_file_section_and_field() {
        // The field is named once, by its path in the file.
        let cases = [
            (
                "[fusion]\nmethod = \"snnts\"\nsnnts.theta_thres_deg = -1.0\n",
                "fusion.snnts.theta_thres_deg",
            ),
            ("[faces]\nrate_hz = 0.0\n", "faces.rate_hz"),
            (
                "[faces.tracks]\nsweep_period_s = 0.0\n",
                "faces.tracks.sweep_period_s",
            ),
            (
                "[faces.once]\ncrossing_deg = -1.0\n",
                "faces.once.crossing_deg",
            ),
            ("[follow]\nmode = \"target\"\n", "follow.target"),
            (
                "[follow.controller]\nmode = \"follow_closest\"\n",
                "follow.controller.mode",
            ),
            (
                "[mounts.laser]\nx = nan\ny = 0.0\nz = 0.3\nyaw = 0.0\n",
                "mounts.laser",
            ),
            (
                "[tracker]\nkalman.accel_std = -1.0\n",
                "tracker.kalman.accel_std",
            ),
        ];
        for (text, field) in cases {
            let e = PipelineConfig::from_toml_str(text, "robot.toml").unwrap_err();
            let msg = e.to_string();
            assert!(
                msg.starts_with(&format!("robot.toml: field `{field}`: ")),
                "{msg}"
            );
            // One quoted name, no section repeated before it.
            assert_eq!(msg.matches('`').count(), 2, "{msg}");
            assert!(!msg.contains("]: "), "{msg}");
        }
        let e = PipelineConfig::from_toml_str("[fusion]\nmethod = \"best\"\n", "robot.toml");
        assert!(e
            .unwrap_err()
            .to_string()
            .starts_with("robot.toml: not a pipeline config"));
    }
}
