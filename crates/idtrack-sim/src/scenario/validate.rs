//! Checking a scenario's values: every number finite and in a sane range, names, the target.
//!
//! The bounds are wide (any room a robot could work in, any plausible sensor) but finite, so a
//! typo such as `rate_hz = 1e9` or `depth = nan` is an error naming the file and the field, not a
//! panic deep in the geometry or a run that fills the disk.

use super::load::table_path_at;
use super::{ControllerKind, Scenario, ScenarioError};

/// Longest run, seconds (one week); also bounds every delay and wait.
pub const MAX_DURATION_S: f64 = 7.0 * 86_400.0;
/// Largest room side and furniture size, metres; positions lie within this of the origin.
const MAX_SIZE_M: f64 = 100.0;
/// Highest room, wall or object, metres.
const MAX_HEIGHT_M: f64 = 10.0;
/// Largest angle given in degrees for a pose or a mount's yaw.
const MAX_YAW_DEG: f64 = 360.0;

/// Where a value sits in the document: `table` (empty for the top level), the index of an array
/// of tables, `key`, and `sub`, a suffix inside the key's value (`[1]`, `[3].wait`).
#[derive(Clone, Copy)]
struct At<'a> {
    table: &'a str,
    idx: Option<usize>,
    key: &'a str,
}

impl<'a> At<'a> {
    fn top(key: &'a str) -> At<'a> {
        At {
            table: "",
            idx: None,
            key,
        }
    }
    fn of(table: &'a str, key: &'a str) -> At<'a> {
        At {
            table,
            idx: None,
            key,
        }
    }
    fn item(table: &'a str, idx: usize, key: &'a str) -> At<'a> {
        At {
            table,
            idx: Some(idx),
            key,
        }
    }
    fn path(&self) -> String {
        match self.idx {
            Some(i) => format!("{}[{i}].{}", self.table, self.key),
            None if self.table.is_empty() => self.key.to_string(),
            None => format!("{}.{}", self.table, self.key),
        }
    }
}

/// The lower end of a range: included or not.
#[derive(Clone, Copy)]
enum Lo {
    Incl(f64),
    Excl(f64),
}

/// Builds errors for one document: the text (empty for a scenario built in code) locates lines.
struct Checker<'a> {
    text: &'a str,
    file: &'a str,
}

impl Checker<'_> {
    fn err(&self, at: At, sub: &str, message: String) -> ScenarioError {
        let (line, column) = find_key_line(self.text, at.table, at.idx, at.key);
        ScenarioError {
            file: self.file.into(),
            line,
            column,
            field: format!("{}{sub}", at.path()),
            message,
        }
    }

    /// `v` is finite and in the range from `lo` to `hi` (included), in `unit`.
    fn range(
        &self,
        at: At,
        sub: &str,
        v: f64,
        lo: Lo,
        hi: f64,
        unit: &str,
    ) -> Result<(), ScenarioError> {
        let (ok_lo, open, lo) = match lo {
            Lo::Incl(l) => (v >= l, '[', l),
            Lo::Excl(l) => (v > l, '(', l),
        };
        if v.is_finite() && ok_lo && v <= hi {
            return Ok(());
        }
        let unit = if unit.is_empty() {
            String::new()
        } else {
            format!(" {unit}")
        };
        Err(self.err(
            at,
            sub,
            format!("must be finite and in {open}{lo}, {hi}]{unit}, got {v}"),
        ))
    }

    /// A size: finite, > 0 and at most `hi`.
    fn size(&self, at: At, v: f64, hi: f64) -> Result<(), ScenarioError> {
        self.range(at, "", v, Lo::Excl(0.0), hi, "m")
    }

    /// A sensor's distance band in table `table`: `max_key` a size, `min_key` in `[0, max]` and
    /// strictly below it (laser ranges, camera depths).
    fn distance_band(
        &self,
        table: &str,
        (min_key, min): (&str, f64),
        (max_key, max): (&str, f64),
    ) -> Result<(), ScenarioError> {
        self.size(At::of(table, max_key), max, MAX_SIZE_M)?;
        self.range(At::of(table, min_key), "", min, Lo::Incl(0.0), max, "m")?;
        if min >= max {
            return Err(self.err(
                At::of(table, min_key),
                "",
                format!("must be >= 0 and below {max_key}"),
            ));
        }
        Ok(())
    }

    /// A position `[x, y]` (or `x`, `y` given as `at_x`, `at_y`) within [`MAX_SIZE_M`] of the origin.
    fn coord(&self, at: At, sub: &str, v: f64) -> Result<(), ScenarioError> {
        self.range(at, sub, v, Lo::Incl(-MAX_SIZE_M), MAX_SIZE_M, "m")
    }

    fn yaw(&self, at: At, v: f64) -> Result<(), ScenarioError> {
        self.range(at, "", v, Lo::Incl(-MAX_YAW_DEG), MAX_YAW_DEG, "degrees")
    }

    /// A probability or fraction in [0, 1].
    fn fraction(&self, at: At, v: f64) -> Result<(), ScenarioError> {
        self.range(at, "", v, Lo::Incl(0.0), 1.0, "")
    }

    /// A rate in Hz within `lo..=hi`.
    fn rate(&self, at: At, v: f64, lo: f64, hi: f64) -> Result<(), ScenarioError> {
        self.range(at, "", v, Lo::Incl(lo), hi, "Hz")
    }

    /// A stream's first stamp, seconds.
    fn phase(&self, at: At, v: f64) -> Result<(), ScenarioError> {
        self.range(at, "", v, Lo::Incl(0.0), 1.0, "s")
    }

    /// A mount's offsets on the base, its yaw, and its height below the ceiling.
    fn mount(
        &self,
        table: &str,
        m: &super::MountConfig,
        room_height: f64,
    ) -> Result<(), ScenarioError> {
        for (k, v) in [("x", m.x), ("y", m.y)] {
            self.range(At::of(table, k), "", v, Lo::Incl(-2.0), 2.0, "m")?;
        }
        self.range(At::of(table, "z"), "", m.z, Lo::Excl(0.0), room_height, "m")?;
        self.yaw(At::of(table, "yaw_deg"), m.yaw_deg)?;
        self.range(
            At::of(table, "pitch_deg"),
            "",
            m.pitch_deg,
            Lo::Incl(-45.0),
            45.0,
            "degrees",
        )
    }
}

impl Scenario {
    /// Check the values (ranges, names, target) of a scenario built or edited in code.
    pub fn check(&self) -> Result<(), ScenarioError> {
        self.validate("", &format!("scenario `{}`", self.name))
    }

    /// Check every value, in document order; the first bad one is the error.
    pub(super) fn validate(&self, text: &str, file: &str) -> Result<(), ScenarioError> {
        let c = Checker { text, file };
        c.range(
            At::top("duration_s"),
            "",
            self.duration_s,
            Lo::Excl(0.0),
            MAX_DURATION_S,
            "s",
        )?;
        c.range(
            At::top("waypoint_jitter_m"),
            "",
            self.waypoint_jitter_m,
            Lo::Incl(0.0),
            2.0,
            "m",
        )?;
        self.check_room(&c)?;
        self.check_robot(&c)?;
        self.check_sensors(&c)?;
        self.check_clutter(&c)?;
        self.check_people(&c)?;
        match (&self.target, self.controller) {
            (Some(t), _) if !self.people.iter().any(|p| &p.name == t) => {
                return Err(c.err(At::top("target"), "", format!("no person named `{t}`")));
            }
            (None, ControllerKind::FaceTarget | ControllerKind::FollowTarget) => {
                return Err(c.err(
                    At::top("controller"),
                    "",
                    "this controller needs a `target`".into(),
                ));
            }
            _ => {}
        }
        Ok(())
    }

    /// Whether `(x, y)` lies inside the room with `margin` to spare.
    fn inside(&self, x: f64, y: f64, margin: f64) -> bool {
        let (hw, hd) = (self.room.width / 2.0, self.room.depth / 2.0);
        x.abs() < hw - margin && y.abs() < hd - margin
    }

    fn check_room(&self, c: &Checker) -> Result<(), ScenarioError> {
        c.size(At::of("room", "width"), self.room.width, MAX_SIZE_M)?;
        c.size(At::of("room", "depth"), self.room.depth, MAX_SIZE_M)?;
        c.size(At::of("room", "height"), self.room.height, MAX_HEIGHT_M)?;
        let l = &self.lighting;
        c.range(
            At::of("lighting", "ambient"),
            "",
            l.ambient,
            Lo::Incl(0.0),
            2.0,
            "",
        )?;
        for (k, &g) in l.gradient.iter().enumerate() {
            c.range(
                At::of("lighting", "gradient"),
                &format!("[{k}]"),
                g,
                Lo::Incl(-1.0),
                1.0,
                "per m",
            )?;
        }
        let at = At::of("lighting", "spots");
        for (j, s) in l.spots.iter().enumerate() {
            c.coord(at, &format!("[{j}].x"), s.x)?;
            c.coord(at, &format!("[{j}].y"), s.y)?;
            c.range(at, &format!("[{j}].r"), s.r, Lo::Excl(0.0), MAX_SIZE_M, "m")?;
            c.range(
                at,
                &format!("[{j}].factor"),
                s.factor,
                Lo::Incl(0.0),
                10.0,
                "",
            )?;
        }
        Ok(())
    }

    fn check_robot(&self, c: &Checker) -> Result<(), ScenarioError> {
        let r = &self.robot;
        c.coord(At::of("robot", "x"), "", r.x)?;
        c.coord(At::of("robot", "y"), "", r.y)?;
        c.yaw(At::of("robot", "yaw_deg"), r.yaw_deg)?;
        c.range(
            At::of("robot", "radius"),
            "",
            r.radius,
            Lo::Excl(0.0),
            1.0,
            "m",
        )?;
        c.range(
            At::of("robot", "max_linear"),
            "",
            r.max_linear,
            Lo::Excl(0.0),
            5.0,
            "m/s",
        )?;
        c.range(
            At::of("robot", "max_angular_deg"),
            "",
            r.max_angular_deg,
            Lo::Excl(0.0),
            1000.0,
            "deg/s",
        )?;
        c.range(
            At::of("robot", "max_linear_acc"),
            "",
            r.max_linear_acc,
            Lo::Excl(0.0),
            20.0,
            "m/s^2",
        )?;
        c.range(
            At::of("robot", "max_angular_acc_deg"),
            "",
            r.max_angular_acc_deg,
            Lo::Excl(0.0),
            5000.0,
            "deg/s^2",
        )?;
        if !self.inside(r.x, r.y, r.radius) {
            return Err(c.err(
                At::of("robot", "x"),
                "",
                "robot start is outside the room".into(),
            ));
        }
        let at = At::of("robot", "waypoints");
        for (j, w) in r.waypoints.iter().enumerate() {
            c.coord(at, &format!("[{j}].x"), w.x)?;
            c.coord(at, &format!("[{j}].y"), w.y)?;
            if !self.inside(w.x, w.y, r.radius) {
                return Err(c.err(
                    at,
                    &format!("[{j}]"),
                    format!("waypoint ({}, {}) is outside the room", w.x, w.y),
                ));
            }
        }
        if self.controller == ControllerKind::Patrol && r.waypoints.is_empty() {
            return Err(c.err(
                At::top("controller"),
                "",
                "the patrol controller needs `[robot] waypoints = [{ x = .., y = .. }, ..]`".into(),
            ));
        }
        Ok(())
    }

    fn check_sensors(&self, c: &Checker) -> Result<(), ScenarioError> {
        let l = &self.laser;
        // The span of real 2D lasers: 5-40 Hz, 90-360 deg, 0.1-1 deg between beams.
        c.rate(At::of("laser", "rate_hz"), l.rate_hz, 5.0, 40.0)?;
        c.phase(At::of("laser", "phase_s"), l.phase_s)?;
        c.range(
            At::of("laser", "fov_deg"),
            "",
            l.fov_deg,
            Lo::Incl(90.0),
            360.0,
            "degrees",
        )?;
        let resolution = l.fov_deg / l.beams as f64;
        if !(0.1..=1.0).contains(&resolution) {
            return Err(c.err(
                At::of("laser", "beams"),
                "",
                format!(
                    "{} beams over fov_deg {} is {resolution:.4} deg apart: the resolution \
                     (fov_deg / beams) must be in [0.1, 1] deg, so {} to {} beams",
                    l.beams,
                    l.fov_deg,
                    (l.fov_deg).ceil() as usize,
                    (l.fov_deg / 0.1).floor() as usize
                ),
            ));
        }
        c.distance_band(
            "laser",
            ("range_min", l.range_min),
            ("range_max", l.range_max),
        )?;
        c.range(
            At::of("laser", "noise_std"),
            "",
            l.noise_std,
            Lo::Incl(0.0),
            1.0,
            "m",
        )?;
        c.range(
            At::of("laser", "noise_rel"),
            "",
            l.noise_rel,
            Lo::Incl(0.0),
            0.5,
            "",
        )?;
        c.fraction(At::of("laser", "dropout"), l.dropout)?;
        c.mount("laser.mount", &l.mount, self.room.height)?;
        if l.mount.pitch_deg != 0.0 {
            return Err(c.err(
                At::of("laser.mount", "pitch_deg"),
                "",
                "a tilted 2D laser is not simulated: must be 0".into(),
            ));
        }

        let k = &self.camera;
        c.rate(At::of("camera", "rate_hz"), k.rate_hz, 0.1, 120.0)?;
        c.phase(At::of("camera", "phase_s"), k.phase_s)?;
        for (key, v) in [("width", k.width), ("height", k.height)] {
            if !(16..=4096).contains(&v) {
                return Err(c.err(
                    At::of("camera", key),
                    "",
                    format!("image size must be 16..=4096 pixels, got {v}"),
                ));
            }
        }
        if !(k.hfov_deg > 10.0 && k.hfov_deg < 170.0) {
            return Err(c.err(
                At::of("camera", "hfov_deg"),
                "",
                format!("must be in (10, 170) degrees, got {}", k.hfov_deg),
            ));
        }
        c.mount("camera.mount", &k.mount, self.room.height)?;
        c.distance_band(
            "camera",
            ("depth_min", k.depth_min),
            ("depth_max", k.depth_max),
        )?;
        c.range(
            At::of("camera", "depth_noise_a"),
            "",
            k.depth_noise_a,
            Lo::Incl(0.0),
            1.0,
            "m",
        )?;
        c.range(
            At::of("camera", "depth_noise_k"),
            "",
            k.depth_noise_k,
            Lo::Incl(0.0),
            1.0,
            "1/m",
        )?;
        c.range(
            At::of("camera", "baseline_m"),
            "",
            k.baseline_m,
            Lo::Incl(0.0),
            1.0,
            "m",
        )?;
        c.range(
            At::of("camera", "rgb_noise"),
            "",
            k.rgb_noise,
            Lo::Incl(0.0),
            255.0,
            "levels",
        )?;
        c.range(
            At::of("camera", "face_max_yaw_deg"),
            "",
            k.face_max_yaw_deg,
            Lo::Incl(0.0),
            180.0,
            "degrees",
        )?;
        c.fraction(At::of("camera", "face_min_visible"), k.face_min_visible)?;
        c.range(
            At::of("camera", "face_min_px"),
            "",
            k.face_min_px,
            Lo::Incl(0.0),
            4096.0,
            "pixels",
        )?;

        let o = &self.odom;
        c.rate(At::of("odom", "rate_hz"), o.rate_hz, 0.1, 1000.0)?;
        c.phase(At::of("odom", "phase_s"), o.phase_s)?;
        c.range(
            At::of("odom", "linear_scale_std"),
            "",
            o.linear_scale_std,
            Lo::Incl(0.0),
            0.5,
            "",
        )?;
        c.range(
            At::of("odom", "angular_noise"),
            "",
            o.angular_noise,
            Lo::Incl(0.0),
            1.0,
            "rad/s per sqrt(s)",
        )?;
        for (key, v, hi, unit) in [
            ("yaw_scale_std", o.yaw_scale_std, 0.5, ""),
            ("slip_rate_hz", o.slip_rate_hz, 10.0, "per s"),
            ("slip_duration_s", o.slip_duration_s, 10.0, "s"),
            ("slip_linear_std", o.slip_linear_std, 1.0, ""),
            ("slip_angular_std", o.slip_angular_std, 1.0, ""),
        ] {
            c.range(At::of("odom", key), "", v, Lo::Incl(0.0), hi, unit)?;
        }
        Ok(())
    }

    fn check_clutter(&self, c: &Checker) -> Result<(), ScenarioError> {
        for (i, w) in self.walls.iter().enumerate() {
            for (key, p) in [("from", w.from), ("to", w.to)] {
                for (k, &v) in p.iter().enumerate() {
                    c.coord(At::item("wall", i, key), &format!("[{k}]"), v)?;
                }
            }
            if w.from == w.to {
                return Err(c.err(
                    At::item("wall", i, "to"),
                    "",
                    "a wall needs two different ends".into(),
                ));
            }
            c.size(At::item("wall", i, "height"), w.height, MAX_HEIGHT_M)?;
        }
        for (i, t) in self.tables.iter().enumerate() {
            c.coord(At::item("table", i, "x"), "", t.x)?;
            c.coord(At::item("table", i, "y"), "", t.y)?;
            c.yaw(At::item("table", i, "yaw_deg"), t.yaw_deg)?;
            c.size(At::item("table", i, "width"), t.width, MAX_SIZE_M)?;
            c.size(At::item("table", i, "depth"), t.depth, MAX_SIZE_M)?;
            c.size(At::item("table", i, "height"), t.height, MAX_HEIGHT_M)?;
            c.size(At::item("table", i, "leg_radius"), t.leg_radius, 1.0)?;
        }
        for (i, t) in self.chairs.iter().enumerate() {
            c.coord(At::item("chair", i, "x"), "", t.x)?;
            c.coord(At::item("chair", i, "y"), "", t.y)?;
            c.yaw(At::item("chair", i, "yaw_deg"), t.yaw_deg)?;
            c.size(At::item("chair", i, "leg_radius"), t.leg_radius, 1.0)?;
        }
        for (table, list) in [("pillar", &self.pillars), ("bin", &self.bins)] {
            for (i, t) in list.iter().enumerate() {
                c.coord(At::item(table, i, "x"), "", t.x)?;
                c.coord(At::item(table, i, "y"), "", t.y)?;
                c.size(At::item(table, i, "radius"), t.radius, MAX_SIZE_M)?;
                c.size(At::item(table, i, "height"), t.height, MAX_HEIGHT_M)?;
            }
        }
        for (i, t) in self.cabinets.iter().enumerate() {
            c.coord(At::item("cabinet", i, "x"), "", t.x)?;
            c.coord(At::item("cabinet", i, "y"), "", t.y)?;
            c.yaw(At::item("cabinet", i, "yaw_deg"), t.yaw_deg)?;
            c.size(At::item("cabinet", i, "width"), t.width, MAX_SIZE_M)?;
            c.size(At::item("cabinet", i, "depth"), t.depth, MAX_SIZE_M)?;
            c.size(At::item("cabinet", i, "height"), t.height, MAX_HEIGHT_M)?;
        }
        Ok(())
    }

    fn check_people(&self, c: &Checker) -> Result<(), ScenarioError> {
        let seconds =
            |at: At, sub: &str, v: f64| c.range(at, sub, v, Lo::Incl(0.0), MAX_DURATION_S, "s");
        for (i, p) in self.people.iter().enumerate() {
            let at = |key| At::item("person", i, key);
            if p.name.is_empty() {
                return Err(c.err(at("name"), "", "a person needs a name".into()));
            }
            if self.people[..i].iter().any(|q| q.name == p.name) {
                return Err(c.err(at("name"), "", format!("`{}` appears twice", p.name)));
            }
            for (k, &v) in p.start.iter().enumerate() {
                c.coord(at("start"), &format!("[{k}]"), v)?;
            }
            if !self.inside(p.start[0], p.start[1], 0.15) {
                return Err(c.err(at("start"), "", "start is outside the room".into()));
            }
            c.yaw(at("yaw_deg"), p.yaw_deg)?;
            seconds(at("start_delay"), "", p.start_delay)?;
            if !(p.height > 1.0 && p.height < 2.3) {
                return Err(c.err(
                    at("height"),
                    "",
                    format!("must be in (1.0, 2.3) m, got {}", p.height),
                ));
            }
            c.range(at("speed"), "", p.speed, Lo::Excl(0.0), 3.0, "m/s")?;
            for (j, w) in p.waypoints.iter().enumerate() {
                c.coord(at("waypoints"), &format!("[{j}].x"), w.x)?;
                c.coord(at("waypoints"), &format!("[{j}].y"), w.y)?;
                if !self.inside(w.x, w.y, 0.15) {
                    return Err(c.err(
                        at("waypoints"),
                        &format!("[{j}]"),
                        format!("waypoint ({}, {}) is outside the room", w.x, w.y),
                    ));
                }
                seconds(at("waypoints"), &format!("[{j}].wait"), w.wait)?;
                c.range(
                    at("waypoints"),
                    &format!("[{j}].yaw_deg"),
                    w.yaw_deg,
                    Lo::Incl(-MAX_YAW_DEG),
                    MAX_YAW_DEG,
                    "degrees",
                )?;
            }
            c.range(
                at("look_around_deg"),
                "",
                p.look_around_deg,
                Lo::Incl(0.0),
                180.0,
                "degrees",
            )?;
            for (j, &[a, b]) in p.turn_away.iter().enumerate() {
                seconds(at("turn_away"), &format!("[{j}][0]"), a)?;
                seconds(at("turn_away"), &format!("[{j}][1]"), b)?;
                if a > b {
                    return Err(c.err(
                        at("turn_away"),
                        &format!("[{j}]"),
                        format!("must be [start, end] with start <= end, got [{a}, {b}]"),
                    ));
                }
            }
            if let Some([beyond, within]) = p.wait_for_robot {
                if !(within > 0.0 && beyond > within && beyond <= MAX_SIZE_M) {
                    return Err(c.err(
                        at("wait_for_robot"),
                        "",
                        format!(
                            "must be [beyond_m, within_m] with {MAX_SIZE_M} >= beyond_m > within_m > 0, got [{beyond}, {within}]"
                        ),
                    ));
                }
            }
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
