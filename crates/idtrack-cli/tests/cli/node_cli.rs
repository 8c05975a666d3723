//! `idtrack node` against a ROS 2 peer nobody here wrote: Cyclone DDS (PyPI `cyclonedds`)
//! publishes the leg_tracker demo's scans on `rt/scan`, a latched laser mount on `rt/tf_static`
//! and a base pose on `rt/odom`, and records `rt/people` and `rt/diagnostics`
//! (scripts/ros2_peer.py). Every scan must be answered once, in the odometry frame, with the
//! tracks `track-bag` finds in the same scans moved by that mount and pose; bad input must be
//! skipped and counted, on `/diagnostics` too.

use crate::common::{failed, idtrack, succeeded};
use idtrack_core::SensorMessage;
use idtrack_io::{StreamKind, StreamSpec};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

/// The Python with `cyclonedds` (`IDTRACK_CYCLONEDDS_PYTHON`, which scripts/test.sh sets), or
/// None after a message, so the test skips; with `CI=true` a missing peer fails instead.
pub(crate) fn cyclonedds_python() -> Option<PathBuf> {
    crate::common::peer_python("IDTRACK_CYCLONEDDS_PYTHON", "cyclonedds", "Cyclone DDS")
}

fn hex_f32(v: &[f32]) -> String {
    v.iter()
        .flat_map(|x| x.to_le_bytes())
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// The bag's scans as the peer's scans.jsonl; their stamps in nanoseconds.
pub(crate) fn write_scans(bag: &Path, out: &Path) -> Vec<i64> {
    let mut f = std::io::BufWriter::new(std::fs::File::create(out).unwrap());
    let mut stamps = Vec::new();
    let specs = [StreamSpec::required(StreamKind::Scan, "/scan")];
    idtrack_io::for_each_message(bag, &specs, |m| -> Result<(), idtrack_io::IoError> {
        let idtrack_core::RunMessage::Sensor(SensorMessage::Scan(s)) = m else {
            return Ok(());
        };
        let ns = s.stamp.nanos();
        stamps.push(ns);
        let line = serde_json::json!({
            "sec": ns.div_euclid(1_000_000_000),
            "nanosec": ns.rem_euclid(1_000_000_000),
            "frame_id": "laser",
            "angle_min": s.angle_min,
            "angle_max": s.angle_max() as f32,
            "angle_increment": s.angle_increment,
            "time_increment": s.time_increment,
            "scan_time": s.scan_time,
            "range_min": s.range_min,
            "range_max": s.range_max,
            "ranges": hex_f32(&s.ranges),
            "intensities": hex_f32(&s.intensities),
        });
        writeln!(f, "{line}").unwrap();
        Ok(())
    })
    .unwrap();
    f.flush().unwrap();
    stamps
}

/// Runs `idtrack node` on `domain` (its own, so parallel runs and other DDS programs do not
/// cross) until it has answered `max_scans` scans, with `peer` run beside it; the peer's output
/// and the node's, once the node has stopped (killed if it has not 20 s after the peer).
pub(crate) fn node_with_peer(domain: u32, max_scans: u64, peer: &mut Command) -> (Output, Output) {
    let mut node = idtrack()
        .args([
            "node",
            "--max-scans",
            &max_scans.to_string(),
            "--timeout-s",
            "300",
        ])
        .env("ROS_DOMAIN_ID", domain.to_string())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let peer = peer.output().unwrap();
    let t0 = Instant::now();
    while node.try_wait().unwrap().is_none() && t0.elapsed() < Duration::from_secs(20) {
        std::thread::sleep(Duration::from_millis(50));
    }
    if node.try_wait().unwrap().is_none() {
        node.kill().unwrap();
    }
    (peer, node.wait_with_output().unwrap())
}

/// The first `n` scans of `bag` as the peers' scans.jsonl in `dir`; their stamps.
pub(crate) fn first_scans(bag: &Path, dir: &Path, n: usize) -> (PathBuf, Vec<i64>) {
    let all = dir.join("all.jsonl");
    let stamps = write_scans(bag, &all);
    let text = std::fs::read_to_string(&all).unwrap();
    let lines: Vec<&str> = text.lines().take(n).collect();
    assert_eq!(lines.len(), n, "the bag has fewer than {n} scans");
    let scans = dir.join("scans.jsonl");
    std::fs::write(&scans, lines.join("\n") + "\n").unwrap();
    (scans, stamps.into_iter().take(n).collect())
}

/// The laser's mount on `base_link` the peer latches on `/tf_static` (x, y, z, yaw): not the
/// config's, so the answers show that the node took it.
const MOUNT: [f64; 4] = [0.3, -0.05, 0.35, 0.1];
/// The base pose in `odom` the peer sends (x, y, yaw): a quarter turn and whole cells of the
/// tracker's 0.1 m static-structure grid (which lives in the odometry frame), so the grid maps
/// cell to cell and the tracks equal those `track-bag` finds with the robot at the origin.
const ODOM: [f64; 3] = [2.0, -1.0, std::f64::consts::FRAC_PI_2];

/// `track-bag`'s rows by stamp: `(track id, x, y)`, laser frame.
fn reference(bag: &Path, dir: &Path) -> BTreeMap<i64, Vec<(u64, f64, f64)>> {
    // The mount the node gets from /tf_static, so both trackers see the same base frame.
    track_bag_rows(bag, dir, Some(MOUNT))
}

/// `track-bag`'s rows by stamp, `(track id, x, y)` in the laser frame, with the laser at
/// `mount` (x, y, z, yaw) or else the config's.
pub(crate) fn track_bag_rows(
    bag: &Path,
    dir: &Path,
    mount: Option<[f64; 4]>,
) -> BTreeMap<i64, Vec<(u64, f64, f64)>> {
    let csv = dir.join("reference.csv");
    let mut cmd = idtrack();
    cmd.arg("track-bag").arg(bag);
    if let Some([x, y, z, yaw]) = mount {
        cmd.arg("--laser-mount").arg(format!("{x},{y},{z},{yaw},0"));
    }
    let out = cmd.arg("--out").arg(&csv).output().unwrap();
    succeeded(out, "track-bag");
    let mut by_stamp: BTreeMap<i64, Vec<(u64, f64, f64)>> = BTreeMap::new();
    for line in std::fs::read_to_string(&csv).unwrap().lines().skip(1) {
        let v: Vec<&str> = line.split(',').collect();
        by_stamp.entry(v[0].parse().unwrap()).or_default().push((
            v[2].parse().unwrap(),
            v[3].parse().unwrap(),
            v[4].parse().unwrap(),
        ));
    }
    by_stamp
}

/// A laser-frame point in `odom`: through the mount into the base frame, then by the pose.
fn laser_to_odom(x: f64, y: f64) -> (f64, f64) {
    let (s, c) = MOUNT[3].sin_cos();
    let (bx, by) = (MOUNT[0] + c * x - s * y, MOUNT[1] + s * x + c * y);
    let (s, c) = ODOM[2].sin_cos();
    (ODOM[0] + c * bx - s * by, ODOM[1] + s * bx + c * by)
}

/// The values of a `/diagnostics` report, as numbers.
fn report_value(d: &serde_json::Value, key: &str) -> u64 {
    d["values"][key]
        .as_str()
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("report without `{key}`: {d}"))
}

/// Report totals that count something dropped: a period in which one rose must be WARN.
const DROPPED: [&str; 5] = [
    "scans skipped",
    "odometry skipped",
    "transforms skipped",
    "tf lookups failed",
    "publish errors",
];

#[test]
fn node_answers_every_scan_of_a_cyclone_dds_peer_with_the_track_bag_tracks_in_the_odom_frame() {
    let Some(python) = cyclonedds_python() else {
        return;
    };
    let bag = idtrack_testdata::data_file("leg_tracker/demo_stationary_simple_environment.bag");
    let dir = std::env::temp_dir().join(format!("idtrack-node-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let scans = dir.join("scans.jsonl");
    let stamps = write_scans(&bag, &scans);
    assert!(stamps.len() > 1000, "{} scans", stamps.len());
    assert!(
        stamps.windows(2).all(|w| w[0] < w[1]),
        "the bag's scans are in stamp order"
    );
    let want = reference(&bag, &dir);

    let domain = 10 + std::process::id() % 200;
    let n = stamps.len() as u64;
    let people = dir.join("people.jsonl");
    let (peer, node_out) = node_with_peer(
        domain,
        n + 1,
        Command::new(&python)
            .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scripts/ros2_peer.py"))
            .args(["--domain", &domain.to_string(), "--scans"])
            .arg(&scans)
            .arg("--mount")
            .arg(MOUNT.map(|v| v.to_string()).join(","))
            .arg("--odom")
            .arg(ODOM.map(|v| v.to_string()).join(","))
            .arg("--out")
            .arg(&people),
    );
    let node_err = String::from_utf8_lossy(&node_out.stderr).into_owned();
    let peer = succeeded(peer, "the Cyclone DDS peer");
    eprintln!("{}{node_err}", String::from_utf8_lossy(&peer.stdout));
    assert!(node_out.status.success(), "node: {node_err}");

    let lines: Vec<serde_json::Value> = std::fs::read_to_string(&people)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let (summary, log) = lines.split_last().unwrap();
    let summary = &summary["summary"];
    assert_eq!(summary["scans_sent"], n);
    assert_eq!(summary["missing"], 0, "{summary}");
    assert_eq!(summary["all_nan_answered"], true, "{summary}");
    assert_eq!(summary["final_report_seen"], true, "{summary}");
    let (reports, got): (Vec<&serde_json::Value>, Vec<&serde_json::Value>) =
        log.iter().partition(|m| m.get("diagnostics").is_some());
    // One answer per good scan, the all-NaN one included; none for the bad input.
    assert_eq!(got.len() as u64, n + 1, "{summary}");
    let mut answers: BTreeMap<i64, Vec<&serde_json::Value>> = BTreeMap::new();
    for m in got {
        let ns = m["sec"].as_i64().unwrap() * 1_000_000_000 + m["nanosec"].as_i64().unwrap();
        assert_eq!(m["frame_id"], "odom", "odometry came before the first scan");
        answers.entry(ns).or_default().push(m);
    }
    let mut max_diff = 0.0f64;
    let mut compared = 0usize;
    for ns in &stamps {
        let a = answers.get(ns).map_or(&[][..], |v| &v[..]);
        assert_eq!(a.len(), 1, "scan at {ns} ns answered {} times", a.len());
        let mut mine: Vec<(u64, f64, f64)> = a[0]["people"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| {
                assert_eq!(p["name"], "", "laser only: nobody is named");
                let tags = &p["tags"];
                assert_eq!(tags["name_confidence"], "0");
                let r = p["reliability"].as_f64().unwrap();
                assert!(r > 0.0 && r <= 1.0, "{p}");
                (
                    tags["track_id"].as_str().unwrap().parse().unwrap(),
                    p["position"][0].as_f64().unwrap(),
                    p["position"][1].as_f64().unwrap(),
                )
            })
            .collect();
        let mut theirs: Vec<(u64, f64, f64)> = want
            .get(ns)
            .map(|v| {
                v.iter()
                    .map(|&(id, x, y)| {
                        let (ox, oy) = laser_to_odom(x, y);
                        (id, ox, oy)
                    })
                    .collect()
            })
            .unwrap_or_default();
        mine.sort_by_key(|t| t.0);
        theirs.sort_by_key(|t| t.0);
        let ids = |v: &[(u64, f64, f64)]| v.iter().map(|t| t.0).collect::<Vec<_>>();
        assert_eq!(ids(&mine), ids(&theirs), "track ids at {ns} ns");
        for (m, t) in mine.iter().zip(&theirs) {
            max_diff = max_diff.max((m.1 - t.1).abs()).max((m.2 - t.2).abs());
            compared += 1;
        }
    }
    // track-bag writes 4 decimals: an error of up to 5e-5 m on each laser-frame coordinate,
    // turned by the mount's and the pose's yaw, is up to 5e-5 (|cos| + |sin|) on each odom one.
    let (s, c) = (MOUNT[3] + ODOM[2]).sin_cos();
    let tolerance = 5e-5 * (s.abs() + c.abs()) + 1e-6;
    assert!(
        max_diff <= tolerance,
        "max position difference {max_diff} m (tolerance {tolerance} m)"
    );
    assert!(compared > 500, "only {compared} tracks compared");
    eprintln!(
        "node interop: {n} scans, {compared} tracks equal to track-bag (moved into odom) within \
         {max_diff:.2e} m"
    );
    assert!(
        node_err.contains(&format!(
            "{} scans received, {} People published, 5 skipped (1 undecodable, 1 empty, 1 bad \
             stamp, 2 bad fields, 0 tracker errors, 0 oversized)",
            n + 6,
            n + 1
        )),
        "{node_err}"
    );
    // The pose before the first scan, one before each scan, two bad ones. Best effort: the first
    // may be lost to discovery (then the one before the first scan still comes first, as every
    // answer being in `odom` shows); the others were sent long after it.
    let odom_sent = summary["odometry_sent"].as_u64().unwrap();
    assert_eq!(odom_sent, n + 3, "{summary}");

    // /diagnostics: the last report has the final totals; each report is WARN exactly when
    // something was dropped since the one before.
    let reports: Vec<&serde_json::Value> = reports.iter().map(|r| &r["diagnostics"]).collect();
    assert!(reports.len() >= 2, "{} reports", reports.len());
    let last = reports.last().unwrap();
    assert_eq!(last["name"], "idtrack: tracker");
    // Odometry gaps: consecutive scans (so odometry messages) further apart than 0.5 s.
    let gaps = stamps
        .windows(2)
        .filter(|w| w[1] - w[0] > 500_000_000)
        .count() as u64;
    for (key, want) in [
        ("scans received", n + 6),
        ("scans answered", n + 1),
        ("scans skipped", 5),
        ("scans skipped: undecodable", 1),
        ("scans skipped: bad fields", 2),
        ("people published", n + 1),
        ("odometry skipped", 2),
        ("odometry gaps", gaps),
        ("odometry jumps", 0),
        ("transforms", 2),
        ("transforms skipped", 2),
        ("tf lookups failed", 0),
        ("publish errors", 0),
    ] {
        assert_eq!(report_value(last, key), want, "{key}: {last}");
    }
    assert_eq!(last["values"]["people frame"], "odom", "{last}");
    report_value(last, "legs on static structure");
    // The all-NaN scan's: the peer stamps its bad input from the second after the last scan's.
    let last_stamp = (stamps.last().unwrap().div_euclid(1_000_000_000) + 6) * 1_000_000_000;
    assert_eq!(
        last["sec"].as_i64().unwrap() * 1_000_000_000 + last["nanosec"].as_i64().unwrap(),
        last_stamp,
        "stamped with the newest scan"
    );
    let odom_got = report_value(last, "odometry messages");
    assert!(
        (n + 2..=odom_sent).contains(&odom_got),
        "{odom_got} of {odom_sent} odometry messages received"
    );
    assert!(
        node_err.contains(&format!(
            "{odom_got} odometry messages (2 skipped), 2 transforms (2 skipped), 0 publish errors"
        )),
        "{node_err}"
    );
    let mut warned = 0;
    for w in reports.windows(2) {
        let rose = DROPPED
            .iter()
            .any(|k| report_value(w[1], k) > report_value(w[0], k));
        assert_eq!(w[1]["level"], if rose { 1 } else { 0 }, "{}", w[1]);
        warned += rose as usize;
    }
    assert!(
        warned >= 1 && reports[0]["level"] == 0,
        "the bad input made a WARN report: {reports:?}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn node_refuses_unknown_parameters_and_remappings() {
    let dir = std::env::temp_dir().join(format!("idtrack-node-params-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let params = dir.join("params.yaml");
    // The node's error for a parameter file with `body` under `ros__parameters`.
    let with_params = |body: &str| {
        std::fs::write(
            &params,
            format!("idtrack:\n  ros__parameters:\n    {body}\n"),
        )
        .unwrap();
        failed(
            idtrack()
                .arg("node")
                .arg("--params")
                .arg(&params)
                .output()
                .unwrap(),
        )
    };
    let err = with_params("scan_topik: /front/scan");
    assert!(
        err.contains(params.to_str().unwrap()) && err.contains("`scan_topik`"),
        "{err}"
    );
    // A pipeline config that does not exist, named from the parameter file's folder.
    let err = with_params("config: missing.toml");
    assert!(
        err.contains(dir.join("missing.toml").to_str().unwrap()),
        "{err}"
    );
    let err = failed(
        idtrack()
            .args(["node", "-r", "/cmd_vell:=/x"])
            .output()
            .unwrap(),
    );
    assert!(
        err.contains("/cmd_vell:=/x") && err.contains("no topic"),
        "{err}"
    );
    let mut bad_domain = idtrack();
    bad_domain
        .args(["node", "--max-scans", "1"])
        .env("ROS_DOMAIN_ID", "999");
    let err = failed(bad_domain.output().unwrap());
    assert!(err.contains("ROS_DOMAIN_ID"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}
