//! The node's settings: a ROS 2 parameter file (`idtrack: ros__parameters: ...`) and topic
//! remappings (`/scan:=/front/scan`), over the defaults.
//!
//! Parameters, with nested maps read as dotted names as ROS 2 does:
//! * topics: `scan_topic` (default `/scan`), `odom_topic` (`/odom`), `tf_topic` (`/tf`),
//!   `tf_static_topic` (`/tf_static`), `people_topic` (`/people`), `diagnostics_topic`
//!   (`/diagnostics`);
//! * `config`: a pipeline TOML file (`idtrack config default`), relative to the parameter file's
//!   folder; default: the built-in config;
//! * `fixed_frame`, `base_frame`: the pipeline's `[frames]` names (default: the config's, `""`
//!   and `base_link`): with a fixed frame the base pose comes from `/tf`, else from `/odom`;
//! * `max_scan_beams` (default 100000, over ten times a 2D lidar's): a scan with more beams is
//!   skipped and counted before it is copied, so a bad sender cannot make the tracker allocate;
//! * `use_sim_time`: accepted (launch files add it) and without effect: the node's only clock is
//!   the stamps of its scans.
//!
//! A parameter the node does not know, or of the wrong type, is an error naming the file and the
//! key: a misspelt topic would otherwise leave the node silently deaf.

use crate::follow_params::{FollowParams, FOLLOW_PARAMS};
use std::path::{Path, PathBuf};

/// The node's name, and the section of a parameter file it reads.
pub const NODE_NAME: &str = "idtrack";

/// Sections a parameter file may give the node's parameters under (ROS 2 also matches the
/// fully qualified name and the `/**` wildcard).
const SECTIONS: [&str; 3] = ["idtrack", "/idtrack", "/**"];

#[derive(Debug, thiserror::Error)]
pub enum ParamsError {
    #[error("{file}: {message}")]
    File { file: String, message: String },
    #[error("{file}: parameter `{key}`: {message}")]
    Key {
        file: String,
        key: String,
        message: String,
    },
    #[error("remapping `{rule}`: {message}")]
    Remap { rule: String, message: String },
}

/// What the node subscribes, publishes and runs.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NodeSettings {
    pub scan_topic: String,
    pub odom_topic: String,
    pub tf_topic: String,
    pub tf_static_topic: String,
    pub people_topic: String,
    pub diagnostics_topic: String,
    /// The pipeline's TOML file (`None`: the built-in defaults).
    pub config: Option<PathBuf>,
    /// `[frames] fixed_frame` and `base_frame` over the config's (`None`: the config's).
    pub fixed_frame: Option<String>,
    pub base_frame: Option<String>,
    /// The REP 155 topics and the RViz markers (`hri.*`, `markers_*`).
    pub outputs: crate::output_settings::OutputSettings,
    /// Following: `follow.*` and its topics ([`crate::follow_params`]).
    pub follow: FollowParams,
    /// The camera topics and the faces ([`crate::camera_params`]).
    pub camera: crate::camera_params::CameraSettings,
    /// Scans with more beams are skipped and counted (`max_scan_beams`).
    pub max_scan_beams: u64,
}

impl Default for NodeSettings {
    fn default() -> Self {
        NodeSettings {
            scan_topic: "/scan".into(),
            odom_topic: "/odom".into(),
            tf_topic: "/tf".into(),
            tf_static_topic: "/tf_static".into(),
            people_topic: "/people".into(),
            diagnostics_topic: "/diagnostics".into(),
            config: None,
            fixed_frame: None,
            base_frame: None,
            outputs: Default::default(),
            follow: FollowParams::default(),
            camera: Default::default(),
            max_scan_beams: DEFAULT_MAX_SCAN_BEAMS,
        }
    }
}

/// `max_scan_beams`' default: 2D lidars give at most a few thousand beams a scan.
pub const DEFAULT_MAX_SCAN_BEAMS: u64 = 100_000;

/// The topic parameters, by name.
const TOPICS: [&str; 6] = [
    "scan_topic",
    "odom_topic",
    "tf_topic",
    "tf_static_topic",
    "people_topic",
    "diagnostics_topic",
];

impl NodeSettings {
    /// The topic parameter `name` (one of [`TOPICS`]).
    fn topic_mut(&mut self, name: &str) -> Option<&mut String> {
        Some(match name {
            "scan_topic" => &mut self.scan_topic,
            "odom_topic" => &mut self.odom_topic,
            "tf_topic" => &mut self.tf_topic,
            "tf_static_topic" => &mut self.tf_static_topic,
            "people_topic" => &mut self.people_topic,
            "diagnostics_topic" => &mut self.diagnostics_topic,
            _ => return None,
        })
    }

    /// Every topic, as `(parameter, name)`, in [`TOPICS`] order.
    pub fn topics(&self) -> [(&'static str, &str); 6] {
        [
            (TOPICS[0], &self.scan_topic),
            (TOPICS[1], &self.odom_topic),
            (TOPICS[2], &self.tf_topic),
            (TOPICS[3], &self.tf_static_topic),
            (TOPICS[4], &self.people_topic),
            (TOPICS[5], &self.diagnostics_topic),
        ]
    }

    /// The pipeline config with the node's frame parameters over its `[frames]`.
    pub fn apply_frames(&self, cfg: &mut idtrack_pipeline::PipelineConfig) {
        if let Some(f) = &self.fixed_frame {
            cfg.frames.fixed_frame = f.clone();
        }
        if let Some(b) = &self.base_frame {
            cfg.frames.base_frame = b.clone();
        }
    }

    /// The defaults with the parameters of `file` (`None`: none).
    pub fn load(file: Option<&Path>) -> Result<NodeSettings, ParamsError> {
        let mut s = NodeSettings::default();
        if let Some(f) = file {
            let text = std::fs::read_to_string(f).map_err(|e| ParamsError::File {
                file: f.display().to_string(),
                message: e.to_string(),
            })?;
            s.apply_yaml(&text, f)?;
        }
        Ok(s)
    }

    /// The parameters of one parameter file's text (`file` names it in errors and anchors a
    /// relative `config`).
    pub fn apply_yaml(&mut self, text: &str, file: &Path) -> Result<(), ParamsError> {
        let name = file.display().to_string();
        let file_err = |message: String| ParamsError::File {
            file: name.clone(),
            message,
        };
        let doc: serde_yaml::Value = serde_yaml::from_str(text)
            .map_err(|e| file_err(format!("not a ROS 2 parameter file: {e}")))?;
        let Some(top) = doc.as_mapping() else {
            return Err(file_err(
                "not a ROS 2 parameter file: not a map of node names".into(),
            ));
        };
        let mut found = false;
        for (node, body) in top {
            let Some(node) = node.as_str().filter(|n| SECTIONS.contains(n)) else {
                continue; // another node's parameters
            };
            found = true;
            let Some(body) = body.as_mapping() else {
                return Err(file_err(format!("`{node}`: expected `ros__parameters:`")));
            };
            for (k, v) in body {
                match k.as_str() {
                    Some("ros__parameters") => {
                        let mut flat = Vec::new();
                        flatten("", v, &mut flat).map_err(|key| ParamsError::Key {
                            file: name.clone(),
                            key,
                            message: "not a value or a map".into(),
                        })?;
                        for (key, value) in flat {
                            self.set(&key, value, file)?;
                        }
                    }
                    other => {
                        return Err(file_err(format!(
                            "`{node}`: unknown key `{}` (expected `ros__parameters`)",
                            other.unwrap_or("?")
                        )))
                    }
                }
            }
        }
        if !found {
            return Err(file_err(format!(
                "no parameters for node `{NODE_NAME}` (expected a top-level `{NODE_NAME}:` with \
                 `ros__parameters:`)"
            )));
        }
        Ok(())
    }

    fn set(&mut self, key: &str, v: &serde_yaml::Value, file: &Path) -> Result<(), ParamsError> {
        let err = |message: &str| ParamsError::Key {
            file: file.display().to_string(),
            key: key.into(),
            message: message.into(),
        };
        let string = || v.as_str().ok_or_else(|| err("expected a string"));
        if let Some(r) = self.follow.set(key, v) {
            return r.map_err(|m| err(&m));
        }
        if self.camera.set(key, v, file)? {
            return Ok(());
        }
        if TOPICS.contains(&key) {
            let t = topic(string()?).map_err(|m| err(&m))?;
            if let Some(field) = self.topic_mut(key) {
                *field = t;
            }
            return Ok(());
        }
        match key {
            "fixed_frame" => self.fixed_frame = Some(frame(string()?, true).map_err(|m| err(&m))?),
            "base_frame" => self.base_frame = Some(frame(string()?, false).map_err(|m| err(&m))?),
            "config" => self.config = Some(beside(file, string()?)),
            "max_scan_beams" => {
                self.max_scan_beams = v
                    .as_u64()
                    .filter(|n| *n > 0)
                    .ok_or_else(|| err("expected a positive whole number"))?
            }
            "use_sim_time" => {
                v.as_bool().ok_or_else(|| err("expected true or false"))?;
            }
            _ => match self.outputs.set(key, v, topic) {
                Some(r) => r.map_err(|m| err(&m))?,
                None => {
                    return Err(err(&format!(
                        "unknown parameter (known: {}, config, fixed_frame, base_frame, \
                         max_scan_beams, use_sim_time, {}, {}, {})",
                        TOPICS.join(", "),
                        crate::output_settings::KEYS.join(", "),
                        FOLLOW_PARAMS.join(", "),
                        crate::camera_params::CAMERA_PARAMETERS
                    )))
                }
            },
        }
        Ok(())
    }

    /// Applies `from:=to` remappings; `from` must be one of the node's topics (its default or
    /// its configured name), so a misspelt rule is refused rather than ignored.
    pub fn remap(&mut self, rules: &[String]) -> Result<(), ParamsError> {
        for rule in rules {
            let err = |message: String| ParamsError::Remap {
                rule: rule.clone(),
                message,
            };
            let (from, to) = rule
                .split_once(":=")
                .ok_or_else(|| err("expected FROM:=TO".into()))?;
            let to = topic(to).map_err(err)?;
            let from = topic(from).map_err(err)?;
            let hit = topic_param(&self.topics(), &NodeSettings::default().topics(), &from);
            if hit.is_none()
                && (self.outputs.remap(&from, &to)
                    || self.follow.remap(&from, &to)
                    || self.camera.remap(&from, &to))
            {
                continue;
            }
            match hit.and_then(|param| self.topic_mut(param)) {
                Some(field) => *field = to,
                None => {
                    let names: Vec<&str> = self.topics().iter().map(|(_, n)| *n).collect();
                    return Err(err(format!(
                        "the node has no topic `{from}` (its topics: {})",
                        names.join(", ")
                    )));
                }
            }
        }
        Ok(())
    }
}

/// A path given in the parameter file `file`: a relative one is taken from the file's folder.
pub(crate) fn beside(file: &Path, p: &str) -> PathBuf {
    let p = Path::new(p);
    if p.is_relative() {
        file.parent().unwrap_or(Path::new("")).join(p)
    } else {
        p.into()
    }
}

/// The parameter of the topic now named `from`, or by default named `from` (`now` and
/// `defaults` list the same parameters in the same order).
pub(crate) fn topic_param(
    now: &[(&'static str, &str)],
    defaults: &[(&'static str, &str)],
    from: &str,
) -> Option<&'static str> {
    now.iter()
        .zip(defaults)
        .find(|((_, n), (_, d))| *n == from || *d == from)
        .map(|((param, _), _)| *param)
}

/// A topic name as the node uses it: absolute (a relative name is taken from the root
/// namespace, the node's own), checked by ros2-client's name rules.
pub(crate) fn topic(name: &str) -> Result<String, String> {
    let abs = if name.starts_with('/') {
        name.to_string()
    } else {
        format!("/{name}")
    };
    ros2_client::Name::parse(&abs).map_err(|e| format!("`{name}` is not a topic name: {e:?}"))?;
    Ok(abs)
}

/// A frame name for the transform tree: not starting with `/` (tf2 refuses those); empty only
/// where `may_be_empty` (no fixed frame: odometry messages give the pose).
fn frame(name: &str, may_be_empty: bool) -> Result<String, String> {
    if name.is_empty() && !may_be_empty {
        return Err("expected a frame name, got an empty string".into());
    }
    if name.starts_with('/') || name.chars().any(char::is_whitespace) {
        return Err(format!(
            "`{name}` is not a tf2 frame name (no leading `/`, no spaces)"
        ));
    }
    Ok(name.into())
}

/// `(dotted key, value)` of every leaf under `v`; a key whose value is neither a scalar, a list
/// nor a map is the error.
fn flatten<'a>(
    prefix: &str,
    v: &'a serde_yaml::Value,
    out: &mut Vec<(String, &'a serde_yaml::Value)>,
) -> Result<(), String> {
    match v {
        serde_yaml::Value::Mapping(m) => {
            for (k, v) in m {
                let k = match k {
                    serde_yaml::Value::String(s) => s.clone(),
                    other => serde_yaml::to_string(other)
                        .map(|s| s.trim().to_string())
                        .map_err(|_| prefix.to_string())?,
                };
                let key = if prefix.is_empty() {
                    k
                } else {
                    format!("{prefix}.{k}")
                };
                flatten(&key, v, out)?;
            }
            Ok(())
        }
        serde_yaml::Value::Tagged(_) => Err(prefix.to_string()),
        _ => {
            out.push((prefix.to_string(), v));
            Ok(())
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    pub(crate) fn load(text: &str) -> Result<NodeSettings, ParamsError> {
        let mut s = NodeSettings::default();
        s.apply_yaml(text, Path::new("/robot/params.yaml"))?;
        Ok(s)
    }

    #[test]
    fn a_parameter_file_sets_topics_and_config() {
        let s = load(
            "other_node:\n  ros__parameters:\n    anything: 1\n\
             idtrack:\n  ros__parameters:\n    use_sim_time: false\n    scan_topic: front/scan\n    \
             config: robot.toml\n",
        )
        .unwrap();
        assert_eq!(s.scan_topic, "/front/scan");
        assert_eq!(s.people_topic, "/people");
        assert_eq!(s.config.as_deref(), Some(Path::new("/robot/robot.toml")));
        // The wildcard section, and an absolute config path.
        let s = load("/**:\n  ros__parameters:\n    config: /etc/idtrack.toml\n").unwrap();
        assert_eq!(s.config.as_deref(), Some(Path::new("/etc/idtrack.toml")));
    }

    #[test]
    fn every_topic_and_the_frames_are_parameters() {
        let s = load(
            "idtrack:\n  ros__parameters:\n    odom_topic: /wheel/odom\n    tf_topic: tf2\n    \
             tf_static_topic: /robot/tf_static\n    diagnostics_topic: /diag\n    \
             fixed_frame: odom\n    base_frame: base_footprint\n",
        )
        .unwrap();
        assert_eq!(
            s.topics(),
            [
                ("scan_topic", "/scan"),
                ("odom_topic", "/wheel/odom"),
                ("tf_topic", "/tf2"),
                ("tf_static_topic", "/robot/tf_static"),
                ("people_topic", "/people"),
                ("diagnostics_topic", "/diag"),
            ]
        );
        let mut cfg = idtrack_pipeline::PipelineConfig::default();
        NodeSettings::default().apply_frames(&mut cfg);
        assert_eq!(cfg.frames, idtrack_pipeline::FramesConfig::default());
        s.apply_frames(&mut cfg);
        assert_eq!(
            (
                cfg.frames.fixed_frame.as_str(),
                cfg.frames.base_frame.as_str()
            ),
            ("odom", "base_footprint")
        );
        // No fixed frame is allowed (odometry messages then); no base frame is not.
        let s = load("idtrack:\n  ros__parameters:\n    fixed_frame: ''\n").unwrap();
        assert_eq!(s.fixed_frame.as_deref(), Some(""));
        for bad in ["base_frame: ''", "fixed_frame: /odom", "base_frame: 3"] {
            let e = load(&format!("idtrack:\n  ros__parameters:\n    {bad}\n"))
                .unwrap_err()
                .to_string();
            let key = bad.split(':').next().unwrap();
            assert!(e.contains(&format!("`{key}`")), "{e}");
        }
    }

    #[test]
    fn unknown_or_mistyped_parameters_name_the_file_and_the_key() {
        let e = load("idtrack:\n  ros__parameters:\n    scan_topc: /scan\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("/robot/params.yaml") && e.contains("`scan_topc`"),
            "{e}"
        );
        let e = load("idtrack:\n  ros__parameters:\n    topics:\n      scan: /x\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("`topics.scan`") && e.contains("unknown"), "{e}");
        let e = load("idtrack:\n  ros__parameters:\n    scan_topic: 3\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("`scan_topic`") && e.contains("string"), "{e}");
        let e = load("idtrack:\n  ros__parameters:\n    people_topic: 'bad topic'\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("`people_topic`") && e.contains("not a topic name"),
            "{e}"
        );
        let e = load("idtrak:\n  ros__parameters: {}\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("/robot/params.yaml") && e.contains("no parameters for node"),
            "{e}"
        );
        let e = load("idtrack:\n  parameters: {}\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("`parameters`"), "{e}");
        let e = load("idtrack: [").unwrap_err().to_string();
        assert!(e.contains("not a ROS 2 parameter file"), "{e}");
        let e = NodeSettings::load(Some(Path::new("/nonexistent/p.yaml")))
            .unwrap_err()
            .to_string();
        assert!(e.contains("/nonexistent/p.yaml"), "{e}");
    }

    #[test]
    fn remappings_rename_the_node_topics_and_refuse_others() {
        let mut s = NodeSettings::default();
        s.remap(&["/scan:=/front/scan".into(), "people:=/social/people".into()])
            .unwrap();
        assert_eq!(s.scan_topic, "/front/scan");
        assert_eq!(s.people_topic, "/social/people");
        s.remap(&[
            "/odom:=/wheel/odom".into(),
            "/tf_static:=/r/tf_static".into(),
        ])
        .unwrap();
        s.remap(&["/wheel/odom:=/odom2".into(), "tf:=/r/tf".into()])
            .unwrap();
        s.remap(&["/diagnostics:=/r/diagnostics".into()]).unwrap();
        assert_eq!(
            (
                s.odom_topic.as_str(),
                s.tf_topic.as_str(),
                s.tf_static_topic.as_str(),
                s.diagnostics_topic.as_str()
            ),
            ("/odom2", "/r/tf", "/r/tf_static", "/r/diagnostics")
        );
        let e = s.remap(&["/cmd_vell:=/x".into()]).unwrap_err().to_string();
        assert!(
            e.contains("/cmd_vell:=/x") && e.contains("no topic `/cmd_vell`"),
            "{e}"
        );
        let e = s.remap(&["/scan=/x".into()]).unwrap_err().to_string();
        assert!(e.contains("FROM:=TO"), "{e}");
    }

    #[test]
    fn the_documented_parameter_file_loads_with_its_defaults() {
        let f = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/ros2/idtrack.yaml");
        let s = NodeSettings::load(Some(&f)).unwrap();
        let d = NodeSettings::default();
        assert_eq!(s.max_scan_beams, DEFAULT_MAX_SCAN_BEAMS);
        assert_eq!(s.camera.max_image_pixels, d.camera.max_image_pixels);
        assert_eq!(s.topics(), d.topics());
        assert_eq!(format!("{:?}", s.follow.mode), "Some(Off)", "following off");
        assert_eq!(s.follow.cmd_vel_topic, d.follow.cmd_vel_topic);
    }
}
