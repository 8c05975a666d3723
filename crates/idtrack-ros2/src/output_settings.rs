//! The parameters of the person outputs ([`crate::person_topics`]): the REP 155 identity topics
//! and the RViz markers. Read by [`crate::params`], which hands over the keys below.
//!
//! * `hri.enabled` (default `true`): publish `/humans/persons/tracked`, the per-person topics
//!   and the `person_<id>` TF frames;
//! * `hri.namespace` (`/humans/persons`): where they go;
//! * `hri.max_persons` (64): at most this many person ids, each with its five publishers;
//! * `hri.forget_after_s` (10.0): a person unseen this long (scan stamps) is dropped with its
//!   publishers;
//! * `markers_topic` (`/idtrack/markers`); `markers_enabled` (`true`).

use std::time::Duration;

/// The person outputs' settings.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct OutputSettings {
    pub hri_enabled: bool,
    /// Absolute, no trailing `/`; `<namespace>/tracked` and `<namespace>/<id>/...`.
    pub hri_namespace: String,
    pub hri_max_persons: usize,
    pub hri_forget_after: Duration,
    pub markers_enabled: bool,
    pub markers_topic: String,
}

impl Default for OutputSettings {
    fn default() -> Self {
        OutputSettings {
            hri_enabled: true,
            hri_namespace: "/humans/persons".into(),
            hri_max_persons: 64,
            hri_forget_after: Duration::from_secs(10),
            markers_enabled: true,
            markers_topic: "/idtrack/markers".into(),
        }
    }
}

/// The keys [`OutputSettings::set`] takes.
pub const KEYS: [&str; 6] = [
    "hri.enabled",
    "hri.namespace",
    "hri.max_persons",
    "hri.forget_after_s",
    "markers_enabled",
    "markers_topic",
];

impl OutputSettings {
    /// `/humans/persons/tracked`.
    pub fn tracked_topic(&self) -> String {
        format!("{}/tracked", self.hri_namespace)
    }

    /// Sets `key` (one of [`KEYS`]) from `v`; `None` when the key is not one of these, so the
    /// caller reports it; `Some(Err)` names what was expected. `topic` checks a topic name.
    pub fn set(
        &mut self,
        key: &str,
        v: &serde_yaml::Value,
        topic: impl Fn(&str) -> Result<String, String>,
    ) -> Option<Result<(), String>> {
        let boolean = || {
            v.as_bool()
                .ok_or_else(|| "expected true or false".to_string())
        };
        let string = || v.as_str().ok_or_else(|| "expected a string".to_string());
        let r = match key {
            "hri.enabled" => boolean().map(|b| self.hri_enabled = b),
            "markers_enabled" => boolean().map(|b| self.markers_enabled = b),
            "hri.namespace" => string()
                .and_then(|s| topic(s.trim_end_matches('/')))
                .map(|t| self.hri_namespace = t),
            "markers_topic" => string().and_then(&topic).map(|t| self.markers_topic = t),
            "hri.max_persons" => match v.as_u64() {
                Some(n) if (1..=10_000).contains(&n) => {
                    self.hri_max_persons = n as usize;
                    Ok(())
                }
                _ => Err("expected a whole number from 1 to 10000".into()),
            },
            "hri.forget_after_s" => match v.as_f64() {
                Some(s) if s.is_finite() && s > 0.0 && s <= 86_400.0 => {
                    self.hri_forget_after = Duration::from_secs_f64(s);
                    Ok(())
                }
                _ => Err("expected seconds, above 0 and at most 86400".into()),
            },
            _ => return None,
        };
        Some(r)
    }

    /// Applies one remapping to the markers or the tracked topic; `false` when `from` is
    /// neither (the current or the default name).
    pub fn remap(&mut self, from: &str, to: &str) -> bool {
        let d = OutputSettings::default();
        if from == self.markers_topic || from == d.markers_topic {
            self.markers_topic = to.into();
            return true;
        }
        if from == self.tracked_topic() || from == d.tracked_topic() {
            // The per-person topics move with it: `<namespace>/tracked` names the namespace.
            match to.strip_suffix("/tracked") {
                Some(ns) if !ns.is_empty() => {
                    self.hri_namespace = ns.into();
                    return true;
                }
                _ => return false,
            }
        }
        false
    }

    /// The topics, as `(parameter, name)`.
    pub fn topics(&self) -> [(&'static str, String); 2] {
        [
            ("markers_topic", self.markers_topic.clone()),
            ("hri.namespace", self.tracked_topic()),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn topic(t: &str) -> Result<String, String> {
        if t.starts_with('/') && !t.contains(' ') {
            Ok(t.into())
        } else {
            Err(format!("`{t}` is not a topic name"))
        }
    }

    fn set(s: &mut OutputSettings, key: &str, yaml: &str) -> Option<Result<(), String>> {
        let v: serde_yaml::Value = serde_yaml::from_str(yaml).unwrap();
        s.set(key, &v, topic)
    }

    #[test]
    fn keys_set_and_bad_values_say_what_was_expected() {
        let mut s = OutputSettings::default();
        for (k, v) in [
            ("hri.enabled", "false"),
            ("hri.namespace", "/robot/humans/persons/"),
            ("hri.max_persons", "8"),
            ("hri.forget_after_s", "2.5"),
            ("markers_enabled", "false"),
            ("markers_topic", "/viz/people"),
        ] {
            assert_eq!(set(&mut s, k, v), Some(Ok(())), "{k}");
        }
        assert!(!s.hri_enabled && !s.markers_enabled);
        assert_eq!(s.tracked_topic(), "/robot/humans/persons/tracked");
        assert_eq!(
            (s.hri_max_persons, s.hri_forget_after),
            (8, Duration::from_millis(2500))
        );
        assert_eq!(s.markers_topic, "/viz/people");
        assert_eq!(set(&mut s, "hri.other", "1"), None);
        for (k, v, want) in [
            ("hri.enabled", "1", "true or false"),
            ("hri.max_persons", "0", "whole number"),
            ("hri.max_persons", "2.5", "whole number"),
            ("hri.forget_after_s", "-1", "seconds"),
            ("markers_topic", "a b", "topic"),
        ] {
            let e = set(&mut s, k, v).unwrap().unwrap_err();
            assert!(e.contains(want), "{k}: {e}");
        }
    }

    #[test]
    fn the_markers_and_the_tracked_topic_remap() {
        let mut s = OutputSettings::default();
        assert!(s.remap("/idtrack/markers", "/viz/markers"));
        assert!(s.remap("/humans/persons/tracked", "/r1/humans/persons/tracked"));
        assert_eq!(s.hri_namespace, "/r1/humans/persons");
        assert!(!s.remap("/humans/persons/tracked", "/elsewhere"));
        assert!(!s.remap("/scan", "/front/scan"));
        assert_eq!(s.topics()[0], ("markers_topic", "/viz/markers".to_string()));
    }
}
