//! The value checks, on crafted scenario text: every field named, no number unchecked.

use super::Scenario;

/// A scenario stating every field of every table, each valid.
const FULL: &str = r#"name = "full"
description = "every field"
duration_s = 30.0
target = "a"
controller = "follow_target"
waypoint_jitter_m = 0.2

[room]
width = 8.0
depth = 8.0
height = 2.7
wall_colour = [1, 2, 3]
floor_colour = [1, 2, 3]
ceiling_colour = [1, 2, 3]

[lighting]
ambient = 0.9
gradient = [0.03, 0.02]
spots = [{ x = 1.4, y = -1.6, r = 0.9, factor = 0.6 }]

[robot]
x = -3.0
y = 0.5
yaw_deg = 10.0
radius = 0.26
max_linear = 1.2
max_angular_deg = 300.0
max_linear_acc = 1.0
max_angular_acc_deg = 200.0
colour = [200, 40, 30]
waypoints = [{ x = -2.0, y = 0.5 }, { x = 2.0, y = -1.0 }]

[laser]
enabled = true
rate_hz = 12.0
phase_s = 0.013
beams = 1600
fov_deg = 360.0
range_min = 0.2
range_max = 25.0
noise_std = 0.006
noise_rel = 0.004
dropout = 0.004

[laser.mount]
x = 0.12
y = 0.01
z = 0.25
yaw_deg = 1.0
pitch_deg = 0.0

[camera]
enabled = true
images = true
depth = true
rate_hz = 30.0
phase_s = 0.004
width = 640
height = 480
hfov_deg = 69.4
depth_min = 0.3
depth_max = 8.0
depth_noise_a = 0.001
depth_noise_k = 0.0025
baseline_m = 0.05
rgb_noise = 3.0
face_max_yaw_deg = 50.0
face_min_visible = 0.7
face_min_px = 8.0

[camera.mount]
x = 0.05
y = 0.01
z = 1.2
yaw_deg = 1.0
pitch_deg = 5.0

[odom]
rate_hz = 50.0
phase_s = 0.001
linear_scale_std = 0.01
angular_noise = 0.001
yaw_scale_std = 0.01
slip_rate_hz = 0.1
slip_duration_s = 0.3
slip_linear_std = 0.2
slip_angular_std = 0.2

[[wall]]
from = [-1.0, 3.0]
to = [1.0, 3.0]
height = 2.0
colour = [1, 2, 3]

[[table]]
x = 2.6
y = 2.6
yaw_deg = 5.0
width = 1.2
depth = 0.7
height = 0.74
leg_radius = 0.03
colour = [1, 2, 3]

[[chair]]
x = 2.0
y = 2.0
yaw_deg = 90.0
leg_radius = 0.02
colour = [1, 2, 3]

[[pillar]]
x = -3.0
y = 3.0
radius = 0.2
height = 2.7
colour = [1, 2, 3]

[[bin]]
x = -2.0
y = 3.0
radius = 0.15
height = 0.5
colour = [1, 2, 3]

[[cabinet]]
x = -3.5
y = -3.5
yaw_deg = 3.0
width = 0.5
depth = 0.4
height = 1.8
colour = [1, 2, 3]

[[person]]
name = "a"
start = [1.0, 0.5]
yaw_deg = 180.0
start_facing_robot = false
start_delay = 1.0
height = 1.75
speed = 0.9
waypoints = [{ x = 1.0, y = -1.0, wait = 2.0, face = "yaw", yaw_deg = 90.0 }]
loop = true
look_around_deg = 25.0
turn_away = [[10.0, 12.0]]
wait_for_robot = [2.5, 1.5]
keep_to_path = true
shirt = [1, 2, 3]
trousers = [1, 2, 3]
hair = [1, 2, 3]
skin = [1, 2, 3]
"#;

/// Byte ranges of the numeric literals on a line (outside strings and comments).
fn numbers(line: &str) -> Vec<(usize, usize)> {
    let b = line.as_bytes();
    let (mut out, mut i, mut in_str) = (vec![], 0, false);
    while i < b.len() {
        let ch = b[i];
        if ch == b'"' {
            in_str = !in_str;
        } else if !in_str && ch == b'#' {
            break;
        } else if !in_str
            && (ch.is_ascii_digit() || (ch == b'-' && b.get(i + 1).is_some_and(u8::is_ascii_digit)))
            && (i == 0
                || !(b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_' || b[i - 1] == b'.'))
        {
            let s = i;
            i += 1;
            while i < b.len() && (b[i].is_ascii_alphanumeric() || b[i] == b'.' || b[i] == b'-') {
                i += 1;
            }
            out.push((s, i));
            continue;
        }
        i += 1;
    }
    out
}

/// The key a value at byte `at` of `line` belongs to: the last `key =` before it.
fn key_before(line: &str, at: usize) -> &str {
    let before = &line[..at];
    let eq = before.rfind('=').expect("a key before the value");
    before[..eq]
        .trim_end()
        .rsplit([' ', '{', ','])
        .next()
        .unwrap()
}

#[test]
fn every_builtin_validates() {
    for n in Scenario::builtin_names() {
        let s = Scenario::builtin(n).unwrap_or_else(|e| panic!("{e}"));
        s.check().unwrap_or_else(|e| panic!("{n}: {e}"));
    }
    Scenario::from_toml_str(FULL, "full.toml").unwrap_or_else(|e| panic!("{e}"));
}

#[test]
fn nan_clutter_depth_names_file_line_and_field() {
    let text =
        "name = \"x\"\n[[cabinet]]\nx = 1.0\ny = 1.0\nwidth = 0.5\ndepth = 0.4\nheight = 1.0\n\
                    [[cabinet]]\nx = -1.0\ny = 1.0\nwidth = 0.5\ndepth = nan\nheight = 1.0\n";
    let e = Scenario::from_toml_str(text, "my.toml").unwrap_err();
    assert_eq!((e.line, e.field.as_str()), (12, "cabinet[1].depth"), "{e}");
    let s = e.to_string();
    assert!(
        s.starts_with("my.toml:12:") && s.contains("must be finite") && s.ends_with("got NaN"),
        "{s}"
    );
}

#[test]
fn negative_size_names_the_field() {
    let text = "name = \"x\"\n[[table]]\nx = 1.0\ny = 1.0\nwidth = -0.5\n";
    let e = Scenario::from_toml_str(text, "t.toml").unwrap_err();
    assert_eq!((e.line, e.field.as_str()), (5, "table[0].width"), "{e}");
    assert!(e.message.contains("got -0.5"), "{e}");
}

#[test]
fn unknown_field_in_clutter_and_nested_tables_is_rejected() {
    let text = "name = \"x\"\n[[table]]\nx = 1.0\ny = 1.0\nlegs = 4\n";
    let e = Scenario::from_toml_str(text, "t.toml").unwrap_err();
    assert_eq!((e.line, e.field.as_str()), (5, "table[0].legs"), "{e}");
    assert!(e.message.contains("unknown field"), "{e}");
    let text = "name = \"x\"\n[camera.mount]\nx = 0.1\nz = 1.0\nroll_deg = 3\n";
    let e = Scenario::from_toml_str(text, "t.toml").unwrap_err();
    assert_eq!(e.field, "camera.mount.roll_deg", "{e}");
}

#[test]
fn absurd_laser_rate_is_rejected_from_file_and_from_code() {
    let text = "name = \"x\"\n[laser]\nrate_hz = 1e9\n";
    let e = Scenario::from_toml_str(text, "l.toml").unwrap_err();
    assert_eq!((e.line, e.field.as_str()), (3, "laser.rate_hz"), "{e}");
    assert!(e.message.contains("[5, 40] Hz, got 1000000000"), "{e}");
    // Edited in code (as `sim --laser-rate` does): `check`, which the simulator runs, says so.
    let mut sc = Scenario::builtin("exp2").unwrap();
    sc.laser.rate_hz = 1e9;
    let e = sc.check().unwrap_err();
    assert_eq!(e.field, "laser.rate_hz", "{e}");
    let mut sc = Scenario::builtin("exp2").unwrap();
    sc.tables[0].depth = f64::NAN;
    assert_eq!(sc.check().unwrap_err().field, "table[0].depth");
}

/// Every number of a scenario that states every field, replaced in turn by NaN, a huge and a
/// hugely negative value, is an error on that line naming that field: no value is unchecked.
#[test]
fn every_numeric_value_out_of_range_is_an_error_naming_it() {
    let lines: Vec<&str> = FULL.lines().collect();
    let mut n = 0;
    for (li, line) in lines.iter().enumerate() {
        for (a, b) in numbers(line) {
            let key = key_before(line, a);
            for bad in ["nan", "1e9", "-1e9"] {
                let mut text = lines[..li].join("\n");
                text.push('\n');
                text.push_str(&format!("{}{bad}{}\n", &line[..a], &line[b..]));
                text.push_str(&lines[li + 1..].join("\n"));
                let e = Scenario::from_toml_str(&text, "full.toml")
                    .err()
                    .unwrap_or_else(|| panic!("line {}: `{bad}` for `{key}` accepted", li + 1));
                let segments: Vec<&str> = e
                    .field
                    .split('.')
                    .map(|s| s.split('[').next().unwrap())
                    .collect();
                assert!(segments.contains(&key), "line {}: `{bad}`: {e}", li + 1);
                assert_eq!(e.line, li + 1, "`{bad}` for `{key}`: {e}");
                n += 1;
            }
        }
    }
    assert!(n > 300, "{n} cases");
}

/// The laser spans real 2D lasers: 5-40 Hz, 90-360 deg, 0.1-1 deg between beams; each bound is
/// an error naming the field, and the lasers of the office scenario (and its variants) pass.
#[test]
fn laser_rate_fov_and_resolution_are_bounded() {
    let laser = |body: &str| format!("name = \"x\"\n[laser]\n{body}\n");
    let err = |body: &str| Scenario::from_toml_str(&laser(body), "l.toml").unwrap_err();
    let e = err("rate_hz = 4.0");
    assert_eq!((e.line, e.field.as_str()), (3, "laser.rate_hz"), "{e}");
    let e = err("rate_hz = 41.0");
    assert_eq!(e.field, "laser.rate_hz", "{e}");
    let e = err("fov_deg = 80.0\nbeams = 400");
    assert_eq!((e.line, e.field.as_str()), (3, "laser.fov_deg"), "{e}");
    assert!(e.message.contains("[90, 360] degrees, got 80"), "{e}");
    let e = err("fov_deg = 361.0");
    assert_eq!(e.field, "laser.fov_deg", "{e}");
    // 360 deg in 100 beams is 3.6 deg apart; 270 deg in 5000 beams 0.054 deg.
    let e = err("beams = 100");
    assert_eq!((e.line, e.field.as_str()), (3, "laser.beams"), "{e}");
    assert!(e.message.contains("360 to 3600 beams"), "{e}");
    let e = err("fov_deg = 270.0\nbeams = 5000");
    assert_eq!((e.line, e.field.as_str()), (4, "laser.beams"), "{e}");
    assert!(e.message.contains("270 to 2700 beams"), "{e}");
    for ok in [
        "rate_hz = 7.5\nfov_deg = 270.0\nbeams = 811",
        "rate_hz = 5.0\nfov_deg = 90.0\nbeams = 900",
        "rate_hz = 40.0\nfov_deg = 180.0\nbeams = 180",
    ] {
        Scenario::from_toml_str(&laser(ok), "l.toml").unwrap_or_else(|e| panic!("{ok}: {e}"));
    }
    // Edited in code, as `--laser-fov` does.
    let mut sc = Scenario::builtin("exp2").unwrap();
    sc.laser.fov_deg = 45.0;
    assert_eq!(sc.check().unwrap_err().field, "laser.fov_deg");
}
