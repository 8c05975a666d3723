//! The following parameters of the node, over the pipeline config's `[follow]`:
//! * `follow.mode`: `off` (the default: no `/cmd_vel` at all), `closest`, `target` or `face`;
//! * `follow.target`: the name followed in `target` and `face` modes; changed at run time on
//!   [`FollowParams::target_topic`];
//! * `follow.max_scan_age_s`: how old the last scan may get before the robot is stopped (data
//!   time in the pipeline, wall time in the node);
//! * topics `cmd_vel_topic` (`/cmd_vel`), `follow_target_topic` (`/idtrack/follow_target`),
//!   `follow_state_topic` (`/idtrack/follow_state`).

use idtrack_pipeline::{FollowKind, PipelineConfig};

/// The following parameters (`None`: the pipeline config's).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FollowParams {
    pub mode: Option<FollowKind>,
    pub target: Option<String>,
    /// `follow.max_scan_age_s`, as given (a float is not `Eq`: kept as its text).
    pub max_scan_age_s: Option<String>,
    pub cmd_vel_topic: String,
    pub target_topic: String,
    pub state_topic: String,
}

impl Default for FollowParams {
    fn default() -> Self {
        FollowParams {
            mode: None,
            target: None,
            max_scan_age_s: None,
            cmd_vel_topic: "/cmd_vel".into(),
            target_topic: "/idtrack/follow_target".into(),
            state_topic: "/idtrack/follow_state".into(),
        }
    }
}

/// The parameter names this module reads.
pub const FOLLOW_PARAMS: [&str; 6] = [
    "follow.mode",
    "follow.target",
    "follow.max_scan_age_s",
    "cmd_vel_topic",
    "follow_target_topic",
    "follow_state_topic",
];

impl FollowParams {
    /// Sets parameter `key` to `v`; `None` when `key` is not one of [`FOLLOW_PARAMS`], else
    /// the error for a bad value.
    pub fn set(&mut self, key: &str, v: &serde_yaml::Value) -> Option<Result<(), String>> {
        let string = || v.as_str().ok_or_else(|| "expected a string".to_string());
        Some(match key {
            "follow.mode" => string().and_then(|m| {
                let kind = serde_yaml::from_value(serde_yaml::Value::String(m.into()))
                    .map_err(|_| format!("`{m}`: expected off, closest, target or face"))?;
                self.mode = Some(kind);
                Ok(())
            }),
            "follow.target" => string().map(|t| self.target = Some(t.into())),
            "follow.max_scan_age_s" => match v.as_f64() {
                Some(a) if a.is_finite() && a > 0.0 => {
                    self.max_scan_age_s = Some(a.to_string());
                    Ok(())
                }
                _ => Err("expected a number of seconds above 0".into()),
            },
            "cmd_vel_topic" | "follow_target_topic" | "follow_state_topic" => {
                string().and_then(|t| {
                    *self.topic_mut(key).expect("a topic parameter") = crate::params::topic(t)?;
                    Ok(())
                })
            }
            _ => return None,
        })
    }

    fn topic_mut(&mut self, param: &str) -> Option<&mut String> {
        Some(match param {
            "cmd_vel_topic" => &mut self.cmd_vel_topic,
            "follow_target_topic" => &mut self.target_topic,
            "follow_state_topic" => &mut self.state_topic,
            _ => return None,
        })
    }

    /// The topics, as `(parameter, name)`.
    pub fn topics(&self) -> [(&'static str, &str); 3] {
        [
            ("cmd_vel_topic", &self.cmd_vel_topic),
            ("follow_target_topic", &self.target_topic),
            ("follow_state_topic", &self.state_topic),
        ]
    }

    /// Renames the topic now or by default called `from` to `to`; false when there is none.
    pub fn remap(&mut self, from: &str, to: &str) -> bool {
        let hit =
            crate::params::topic_param(&self.topics(), &FollowParams::default().topics(), from);
        match hit.and_then(|p| self.topic_mut(p)) {
            Some(t) => {
                *t = to.into();
                true
            }
            None => false,
        }
    }

    /// The pipeline config with these parameters over its `[follow]`.
    pub fn apply(&self, cfg: &mut PipelineConfig) {
        if let Some(m) = self.mode {
            cfg.follow.mode = m;
        }
        if let Some(t) = &self.target {
            cfg.follow.target = Some(t.clone()).filter(|t| !t.is_empty());
        }
        if let Some(a) = self.max_scan_age_s.as_deref().and_then(|a| a.parse().ok()) {
            cfg.follow.max_scan_age_s = a;
        }
    }
}

#[cfg(test)]
mod tests {
    use crate::params::NodeSettings;
    use idtrack_pipeline::{FollowKind, PipelineConfig};
    use std::path::Path;

    fn load(body: &str) -> Result<NodeSettings, String> {
        let mut s = NodeSettings::default();
        s.apply_yaml(
            &format!("idtrack:\n  ros__parameters:\n{body}"),
            Path::new("/r/p.yaml"),
        )
        .map_err(|e| e.to_string())?;
        Ok(s)
    }

    #[test]
    fn follow_parameters_map_onto_the_pipeline_config_and_are_checked() {
        let mut cfg = PipelineConfig::default();
        NodeSettings::default().follow.apply(&mut cfg);
        assert_eq!(
            cfg.follow,
            PipelineConfig::default().follow,
            "off by default"
        );
        let s = load(
            "    follow:\n      mode: target\n      target: alice\n      max_scan_age_s: 0.3\n    \
             cmd_vel_topic: base/cmd_vel\n",
        )
        .unwrap();
        s.follow.apply(&mut cfg);
        assert_eq!(cfg.follow.mode, FollowKind::Target);
        assert_eq!(cfg.follow.target.as_deref(), Some("alice"));
        assert_eq!(cfg.follow.max_scan_age_s, 0.3);
        assert_eq!(s.follow.cmd_vel_topic, "/base/cmd_vel");
        for (bad, says) in [
            ("    follow.mode: chase\n", "`follow.mode`"),
            (
                "    follow:\n      max_scan_age_s: 0\n",
                "`follow.max_scan_age_s`",
            ),
            ("    follow_state_topic: 'a b'\n", "`follow_state_topic`"),
            ("    follow:\n      speed: 1\n", "`follow.speed`"),
        ] {
            let e = load(bad).unwrap_err();
            assert!(e.contains(says) && e.contains("/r/p.yaml"), "{e}");
        }
    }

    #[test]
    fn the_follow_topics_are_remappable() {
        let mut s = NodeSettings::default();
        s.remap(&[
            "/cmd_vel:=/base/cmd_vel".into(),
            "/idtrack/follow_state:=/fs".into(),
        ])
        .unwrap();
        s.remap(&["/base/cmd_vel:=/b2".into()]).unwrap();
        assert_eq!(s.follow.cmd_vel_topic, "/b2");
        assert_eq!(s.follow.state_topic, "/fs");
        assert_eq!(s.follow.target_topic, "/idtrack/follow_target");
        assert!(s.remap(&["/cmd_vell:=/x".into()]).is_err());
    }
}
