//! `idtrack node` following, against a Cyclone DDS peer (scripts/ros2_follow_peer.py): with
//! `follow.mode: closest` the node answers every scan with one `/cmd_vel` twist and one
//! `/idtrack/follow_state`; when the scans stop it stops the robot on its own within
//! `follow.max_scan_age_s` and keeps sending zeros; a name on `/idtrack/follow_target` shows on
//! the state, an empty one stops the robot and following.

use crate::common::{idtrack, succeeded};
use crate::node_cli::{cyclonedds_python, write_scans};
use serde_json::Value;
use std::path::Path;
use std::process::{Command, Stdio};

const FIRST: usize = 120;
const MORE: usize = 20;
const MAX_SCAN_AGE_S: f64 = 0.5;

fn mark(events: &[Value], what: &str) -> f64 {
    events
        .iter()
        .find(|e| e[1] == "mark" && e[2] == what)
        .and_then(|e| e[0].as_f64())
        .unwrap_or_else(|| panic!("no mark {what}"))
}

fn between<'a>(events: &'a [Value], kind: &str, from: f64, to: f64) -> Vec<&'a Value> {
    events
        .iter()
        .filter(|e| e[1] == kind)
        .filter(|e| (from..to).contains(&e[0].as_f64().unwrap()))
        .collect()
}

#[test]
fn node_follows_a_cyclone_dds_peer_stops_when_the_scans_stop_and_takes_a_target() {
    let Some(python) = cyclonedds_python() else {
        return;
    };
    let bag = idtrack_testdata::data_file("leg_tracker/demo_stationary_simple_environment.bag");
    let dir = std::env::temp_dir().join(format!("idtrack-node-follow-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let scans = dir.join("scans.jsonl");
    // From the middle of the demo, where people walk in front of the laser.
    let stamps = write_scans(&bag, &scans);
    let lines: Vec<String> = std::fs::read_to_string(&scans)
        .unwrap()
        .lines()
        .skip(stamps.len() / 3)
        .map(String::from)
        .collect();
    std::fs::write(&scans, lines.join("\n")).unwrap();
    let params = dir.join("params.yaml");
    std::fs::write(
        &params,
        format!(
            "idtrack:\n  ros__parameters:\n    follow:\n      mode: closest\n      \
             max_scan_age_s: {MAX_SCAN_AGE_S}\n"
        ),
    )
    .unwrap();
    let domain = 10 + (std::process::id() + 77) % 200;
    let node = idtrack()
        .arg("node")
        .arg("--params")
        .arg(&params)
        .args(["--max-scans", &(FIRST + 2 * MORE).to_string()])
        .args(["--timeout-s", "120"])
        .env("ROS_DOMAIN_ID", domain.to_string())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let log = dir.join("log.json");
    let peer = Command::new(&python)
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scripts/ros2_follow_peer.py"))
        .args(["--domain", &domain.to_string(), "--scans"])
        .arg(&scans)
        .args(["--target", "alice", "--out"])
        .arg(&log)
        .args(["--first", &FIRST.to_string(), "--more", &MORE.to_string()])
        .output()
        .unwrap();
    let node = node.wait_with_output().unwrap();
    let node_err = String::from_utf8_lossy(&node.stderr).into_owned();
    let peer = succeeded(peer, "the Cyclone DDS follow peer");
    eprintln!("{}{node_err}", String::from_utf8_lossy(&peer.stdout));
    assert!(node.status.success(), "node: {node_err}");
    assert!(node_err.contains("following Closest"), "{node_err}");

    let v: Value = serde_json::from_str(&std::fs::read_to_string(&log).unwrap()).unwrap();
    let ev = v["events"].as_array().unwrap();
    let (first, last1, set, start3, cleared, start4, end) = (
        mark(ev, "first_scan"),
        mark(ev, "last_scan_1"),
        mark(ev, "target_set"),
        mark(ev, "scans_3_start"),
        mark(ev, "target_cleared"),
        mark(ev, "scans_4_start"),
        mark(ev, "end"),
    );
    let state = |e: &&Value| e[2].clone();
    let scan_state = |s: &Value| s["stop_reason"] != "sensor_stale";

    // Phase 1: one state per scan, each with its twist; the closest person was followed.
    let s1: Vec<Value> = between(ev, "state", first, set).iter().map(state).collect();
    let per_scan: Vec<&Value> = s1.iter().filter(|s| scan_state(s)).collect();
    assert_eq!(per_scan.len(), FIRST, "one follow_state per scan");
    assert!(per_scan.iter().all(|s| s["mode"] == "closest"));
    let following: Vec<&&Value> = per_scan
        .iter()
        .filter(|s| s["state"] == "following")
        .collect();
    assert!(
        following.len() > FIRST / 2,
        "followed someone in {} of {FIRST} scans",
        following.len()
    );
    for s in &following {
        assert!(s["stop_reason"].is_null() && s["track_id"].is_u64(), "{s}");
        let r = s["range_m"].as_f64().unwrap();
        assert!(r > 0.0 && r < 30.0 && s["bearing_rad"].is_f64(), "{s}");
    }
    let t1 = between(ev, "twist", first, set);
    let stale_states: Vec<&Value> = between(ev, "state", last1, set)
        .into_iter()
        .filter(|e| e[2]["stop_reason"] == "sensor_stale")
        .collect();
    assert_eq!(stale_states.len(), 1, "one stale spell: {stale_states:?}");
    let t_stale = stale_states[0][0].as_f64().unwrap();
    let delay = t_stale - last1;
    // The wall-clock watch runs every 50 ms of the node's poll; DDS on loopback adds little.
    assert!(
        delay > MAX_SCAN_AGE_S - 0.1 && delay < MAX_SCAN_AGE_S + 0.4,
        "the node stopped the robot {delay:.3} s after the last scan"
    );
    let zeros: Vec<&&Value> = t1
        .iter()
        .filter(|e| e[0].as_f64().unwrap() >= t_stale - 0.05)
        .collect();
    assert!(
        zeros.iter().all(|e| e[2] == 0.0 && e[3] == 0.0),
        "only zero twists while stale: {zeros:?}"
    );
    // 2 s of silence: a zero at once, then one every 0.5 s.
    assert!(zeros.len() >= 3, "{} zero twists while stale", zeros.len());
    // One twist per scan; and before the first scan came, the node may still have been
    // repeating the zero of its start (following on, no scan yet).
    let per_scan_twists = t1.len() - zeros.len();
    assert!(
        (FIRST..=FIRST + 1).contains(&per_scan_twists),
        "{per_scan_twists} twists for {FIRST} scans"
    );
    assert!(
        t1.iter()
            .take(FIRST)
            .any(|e| e[2].as_f64().unwrap() != 0.0 || e[3].as_f64().unwrap() != 0.0),
        "the robot was told to move"
    );

    // Phase 3: the target named on the topic, on every state.
    let s3: Vec<Value> = between(ev, "state", set, cleared)
        .iter()
        .map(state)
        .collect();
    assert_eq!(s3.len(), MORE, "{s3:?}");
    for s in &s3 {
        assert_eq!(
            (&s["mode"], &s["target"]),
            (&"target".into(), &"alice".into())
        );
        // Laser only nobody is named: the target is not found.
        assert_eq!(s["stop_reason"], "target_lost", "{s}");
    }
    // One per scan, and at most one zero of the stale spell before the first of them came.
    let t3 = between(ev, "twist", start3, cleared).len();
    assert!(
        (MORE..=MORE + 1).contains(&t3),
        "{t3} twists for {MORE} scans"
    );

    // The empty target: a stop, then no more twists.
    let stop = between(ev, "twist", cleared, start4);
    assert_eq!(stop.len(), 1, "{stop:?}");
    assert_eq!((&stop[0][2], &stop[0][3]), (&0.0.into(), &0.0.into()));
    let off = between(ev, "state", cleared, start4);
    assert_eq!(off.len(), 1);
    assert_eq!(
        (&off[0][2]["mode"], &off[0][2]["stop_reason"]),
        (&"off".into(), &"off".into())
    );
    assert!(between(ev, "twist", start4, end + 10.0).is_empty());
    let s4 = between(ev, "state", start4, end + 10.0);
    assert_eq!(s4.len(), MORE, "one state per scan while off");
    assert!(s4.iter().all(|e| e[2]["state"] == "stopped"));

    // /diagnostics: the node's final totals.
    let diag = ev
        .iter()
        .rfind(|e| e[1] == "diag")
        .map(|e| &e[2])
        .expect("a /diagnostics report");
    let value = |k: &str| diag[k].as_str().unwrap().parse::<u64>().unwrap();
    let twists = ev.iter().filter(|e| e[1] == "twist").count() as u64;
    // Every twist arrived but the stale zeros the node sent at its start, before the peer's
    // reader matched (volatile: a late reader gets none of them).
    let lost = value("cmd_vel published") - twists;
    assert!(lost <= 10, "{lost} twists lost: {diag}");
    // The silence; and the start, when the node was up before the peer's first scan.
    assert!((1..=2).contains(&value("stale stops")), "{diag}");
    assert_eq!(value("follow targets"), 2, "{diag}");
    eprintln!(
        "node follow: {} of {FIRST} scans following, stop {:.3} s after the last scan, {} zeros \
         while stale",
        following.len(),
        delay,
        zeros.len()
    );
    let _ = std::fs::remove_dir_all(&dir);
}
