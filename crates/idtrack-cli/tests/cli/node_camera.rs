//! `idtrack node` with a camera, against a Cyclone DDS peer (scripts/ros2_camera_peer.py) that
//! replays a short simulated Exp 5 recording (laser, odometry, camera info, aligned depth and
//! colour images with the repository's face photos on the heads) on the RealSense ROS 2
//! wrapper's topics, at the recording's rate.
//!
//! * The names on `/people` are `idtrack identify`'s on the same recording: for every scan and
//!   track where both give a name, the same name. The node's faces come asynchronously (the
//!   worker takes the newest image only, and its names reach the fusion a few scans after the
//!   image), so scans where only one of the two has named a track yet are not compared; at
//!   least half of identify's named rows must be compared, so an unnamed node cannot pass.
//!   The peer first waits for the node's face networks to load (`--wait-faces`).
//! * Malformed, oversized and wrongly encoded images are skipped and counted by kind.
//! * A camera that freezes while the laser goes on: every scan is still answered, and
//!   `/diagnostics` shows the freeze.
#![cfg(feature = "face")]

use crate::common::{face_models_or_skip, idtrack, succeeded};
use crate::identify_cli::record;
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn setup() -> Option<PathBuf> {
    use idtrack_face::models::{MOBILEFACENET, ONET, PNET, RNET};
    face_models_or_skip(&[PNET, RNET, ONET, MOBILEFACENET])?;
    crate::common::peer_python("IDTRACK_CYCLONEDDS_PYTHON", "cyclonedds", "Cyclone DDS")
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("idtrack-node-camera-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The run's sensor messages as the peer's stream; the number of scans.
fn write_stream(run: &Path, out: &Path) -> usize {
    idtrack_io::peer_stream::write(run, out).unwrap()[0]
}

/// The node, with `params`, and the peer with `peer_args`; the peer's log (People and
/// reports) and summary, and the node's stderr.
fn run_node(
    python: &Path,
    dir: &Path,
    stream: &Path,
    params: &str,
    scans: usize,
    peer_args: &[&str],
) -> (Vec<Value>, Value, String) {
    let domain = 10 + (std::process::id() + dir.as_os_str().len() as u32) % 200;
    let p = dir.join("params.yaml");
    std::fs::write(&p, format!("idtrack:\n  ros__parameters:\n{params}")).unwrap();
    let node = idtrack()
        .args(["node", "--params"])
        .arg(&p)
        .args(["--max-scans", &scans.to_string(), "--timeout-s", "120"])
        .env("ROS_DOMAIN_ID", domain.to_string())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let out = dir.join("people.jsonl");
    let peer = Command::new(python)
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scripts/ros2_camera_peer.py"))
        .args(["--domain", &domain.to_string(), "--realtime", "--stream"])
        .arg(stream)
        .args(peer_args)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    let mut node = node;
    let t0 = Instant::now();
    while node.try_wait().unwrap().is_none() && t0.elapsed() < Duration::from_secs(20) {
        std::thread::sleep(Duration::from_millis(50));
    }
    if node.try_wait().unwrap().is_none() {
        node.kill().unwrap();
    }
    let node_out = node.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&node_out.stderr).into_owned();
    let peer = succeeded(peer, "the Cyclone DDS camera peer");
    eprintln!("{}{err}", String::from_utf8_lossy(&peer.stdout));
    assert!(node_out.status.success(), "node: {err}");
    let mut lines: Vec<Value> = std::fs::read_to_string(&out)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let summary = lines.pop().unwrap()["summary"].clone();
    (lines, summary, err)
}

/// The status named `name` of a report line.
fn status<'a>(report: &'a Value, name: &str) -> &'a Value {
    report["diagnostics"]
        .as_array()
        .unwrap()
        .iter()
        .find(|s| s["name"] == name)
        .unwrap_or_else(|| panic!("no status {name} in {report}"))
}

fn value(status: &Value, key: &str) -> u64 {
    status["values"][key]
        .as_str()
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("no {key} in {status}"))
}

fn reports(log: &[Value]) -> Vec<&Value> {
    log.iter()
        .filter(|m| m.get("diagnostics").is_some())
        .collect()
}

#[test]
fn node_names_people_like_identify_and_skips_bad_images() {
    let Some(python) = setup() else {
        return;
    };
    let dir = tmp("names");
    let run = record(&dir, "exp5", "6");
    let stream = dir.join("stream.bin");
    let scans = write_stream(&run, &stream);
    assert!((70..=74).contains(&scans), "{scans} scans");

    // identify on the same recording: (stamp, track) -> name.
    let csv = dir.join("identify.csv");
    succeeded(
        idtrack()
            .arg("identify")
            .arg(&run)
            .arg("--out")
            .arg(&csv)
            .output()
            .unwrap(),
        "idtrack identify",
    );
    let mut want: BTreeMap<(i64, u64), String> = BTreeMap::new();
    for l in std::fs::read_to_string(&csv).unwrap().lines().skip(1) {
        let f: Vec<&str> = l.split(',').collect();
        if !f[1].is_empty() && !f[2].is_empty() {
            want.insert((f[0].parse().unwrap(), f[2].parse().unwrap()), f[1].into());
        }
    }
    assert!(want.len() > 50, "identify named {} rows", want.len());

    let (log, summary, err) = run_node(
        &python,
        &dir,
        &stream,
        "    max_image_pixels: 307200\n",
        scans,
        &["--bad-images", "--wait-faces"],
    );
    assert_eq!(summary["missing"], 0, "{summary}");
    let mut compared = 0;
    let mut differ = Vec::new();
    let mut answers = 0;
    for m in log.iter().filter(|m| m.get("people").is_some()) {
        answers += 1;
        let ns = m["sec"].as_i64().unwrap() * 1_000_000_000 + m["nanosec"].as_i64().unwrap();
        for p in m["people"].as_array().unwrap() {
            let name = p["name"].as_str().unwrap();
            let Some(track) = p["tags"]["track_id"].as_str().and_then(|t| t.parse().ok()) else {
                continue;
            };
            if let (false, Some(w)) = (name.is_empty(), want.get(&(ns, track))) {
                compared += 1;
                if w != name {
                    differ.push(format!("{ns} track {track}: node {name}, identify {w}"));
                }
            }
        }
    }
    assert_eq!(answers, scans, "one People per scan");
    assert!(
        differ.is_empty(),
        "{} of {compared} differ: {differ:?}",
        differ.len()
    );
    assert!(
        compared * 2 >= want.len(),
        "only {compared} of identify's {} named rows named by the node too\n{err}",
        want.len()
    );

    // The bad images, each counted by kind; the good ones reached the networks.
    let last = status(reports(&log).last().unwrap(), "idtrack: camera");
    assert_eq!(value(last, "images skipped: wrong encoding"), 1, "{last}");
    assert_eq!(value(last, "images skipped: encoding yuv422"), 1, "{last}");
    assert_eq!(value(last, "images skipped: oversized"), 1, "{last}");
    assert_eq!(value(last, "images skipped: bad"), 1, "{last}");
    let received = value(last, "images received");
    assert_eq!(
        received,
        summary["sent"]["4"].as_u64().unwrap() + 3 + summary["warmup_images"].as_u64().unwrap(),
        "{last}"
    );
    assert_eq!(last["values"]["face networks"], "ready", "{last}");
    assert!(value(last, "images recognised") > 0, "{last}");
    assert_eq!(
        value(last, "images recognised")
            + value(last, "stale images dropped")
            + value(last, "images before camera info")
            + 3,
        received,
        "every image recognised, dropped stale, before camera info or skipped: {last}"
    );
    assert!(value(last, "depth images received") > 0, "{last}");
    assert_eq!(value(last, "depth images skipped"), 0, "{last}");
    assert!(err.contains("latency: scan to People p50"), "{err}");
}

#[test]
fn a_frozen_camera_is_reported_and_the_laser_is_still_answered() {
    let Some(python) = setup() else {
        return;
    };
    let dir = tmp("freeze");
    let run = record(&dir, "exp5", "5");
    let stream = dir.join("stream.bin");
    let scans = write_stream(&run, &stream);
    // No face networks here: the freeze is about the topics.
    let (log, summary, _) = run_node(
        &python,
        &dir,
        &stream,
        "    faces:\n      enabled: false\n",
        scans,
        &["--freeze-after-s", "1.5"],
    );
    assert_eq!(summary["missing"], 0, "every scan answered: {summary}");
    assert!(summary["frozen_images"].as_u64().unwrap() > 10, "{summary}");
    let answers = log.iter().filter(|m| m.get("people").is_some()).count();
    assert_eq!(answers, scans);
    let frozen: Vec<&Value> = reports(&log)
        .into_iter()
        .map(|r| status(r, "idtrack: camera"))
        .filter(|s| s["level"] == 1 && s["message"].as_str().unwrap().contains("no colour image"))
        .collect();
    assert!(!frozen.is_empty(), "no report shows the freeze: {log:?}");
    let sent = summary["sent"]["4"].as_u64().unwrap();
    assert_eq!(value(frozen[0], "images received"), sent, "{}", frozen[0]);
}
