//! Checking a scenario's values: ranges, names, the target.

use super::load::table_path_at;
use super::{ControllerKind, Scenario, ScenarioError};

impl Scenario {
    /// Check the values (ranges, names, target) of a scenario built or edited in code.
    pub fn check(&self) -> Result<(), ScenarioError> {
        self.validate("", &format!("scenario `{}`", self.name))
    }

    pub(super) fn validate(&self, text: &str, file: &str) -> Result<(), ScenarioError> {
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
