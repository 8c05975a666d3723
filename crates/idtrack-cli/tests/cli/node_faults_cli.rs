//! `idtrack node` under faults, against Cyclone DDS peers (scripts/ros2_fault_peer.py) replaying
//! the leg_tracker demo's scans. Each test ends with the node alive (it exits on its own at
//! `--max-scans`, status 0), the fault counted on `/diagnostics` and, following, the robot told
//! to stop when it should:
//!
//! * the laser driver dies and a new one resumes `/scan`: zeros on `/cmd_vel` during the gap,
//!   the new driver's scans all answered, the gap and the stale stop counted;
//! * a scan stamp jumps 30 s back and a scan of 20000 beams (over `max_scan_beams`) comes: the
//!   jump counted (the tracker forgets its tracks and goes on), the oversized scan skipped and
//!   counted, every other scan answered;
//! * TF missing (`fixed_frame: map` and nobody publishing `map`): every scan answered in the
//!   scan's own frame, never in `map`, and counted as not in the fixed frame.

use crate::common::{idtrack, succeeded};
use crate::node_cli::{cyclonedds_python, write_scans};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};

fn setup(name: &str) -> Option<(PathBuf, PathBuf, PathBuf)> {
    let python = cyclonedds_python()?;
    let dir =
        std::env::temp_dir().join(format!("idtrack-node-faults-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let bag = idtrack_testdata::data_file("leg_tracker/demo_stationary_simple_environment.bag");
    let scans = dir.join("scans.jsonl");
    write_scans(&bag, &scans);
    Some((python, dir, scans))
}

fn node(dir: &Path, params: &str, domain: u32, max_scans: usize) -> Child {
    let p = dir.join("params.yaml");
    std::fs::write(&p, format!("idtrack:\n  ros__parameters:\n{params}")).unwrap();
    idtrack()
        .args(["node", "--params"])
        .arg(&p)
        .args(["--max-scans", &max_scans.to_string(), "--timeout-s", "90"])
        .env("ROS_DOMAIN_ID", domain.to_string())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

fn peer(python: &Path, scans: &Path, out: &Path, domain: u32, args: &[&str]) -> Output {
    let o = Command::new(python)
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scripts/ros2_fault_peer.py"))
        .args(["--domain", &domain.to_string(), "--scans"])
        .arg(scans)
        .arg("--out")
        .arg(out)
        .args(args)
        .output()
        .unwrap();
    succeeded(o, "the Cyclone DDS fault peer")
}

fn log(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn finished(node: Child) -> String {
    let out = node.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(out.status.success(), "the node did not exit cleanly: {err}");
    err
}

fn mark(ev: &[Value], what: &str) -> f64 {
    ev.iter()
        .find(|e| e[1] == "mark" && e[2] == what)
        .and_then(|e| e[0].as_f64())
        .unwrap_or_else(|| panic!("no mark {what}"))
}

/// The last `idtrack: tracker` report's values.
fn last_report(ev: &[Value]) -> &Value {
    &ev.iter()
        .rfind(|e| e[1] == "diag")
        .expect("a /diagnostics report")[4]
}

fn value(report: &Value, key: &str) -> u64 {
    report[key]
        .as_str()
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("no {key} in {report}"))
}

fn domain(salt: u32) -> u32 {
    10 + (std::process::id() + salt) % 200
}

#[test]
fn a_laser_driver_that_dies_and_comes_back_is_answered_again_and_the_robot_stops_meanwhile() {
    let Some((python, dir, scans)) = setup("restart") else {
        return;
    };
    let d = domain(91);
    const A: usize = 60;
    const B: usize = 60;
    let node = node(
        &dir,
        "    follow:\n      mode: closest\n      max_scan_age_s: 0.5\n",
        d,
        A + B,
    );
    let (la, lb) = (dir.join("a.json"), dir.join("b.json"));
    let from = "200"; // where people walk in front of the laser
    peer(
        &python,
        &scans,
        &la,
        d,
        &["--from", from, "--count", &A.to_string(), "--die"],
    );
    // The new driver comes up after the old one died, listens 2 s, then resumes the scans.
    let b_from = (200 + A).to_string();
    peer(
        &python,
        &scans,
        &lb,
        d,
        &[
            "--from",
            &b_from,
            "--count",
            &B.to_string(),
            "--listen-s",
            "2",
        ],
    );
    let err = finished(node);
    let (a, b) = (log(&la), log(&lb));
    assert_eq!(
        (a["missing"].as_u64(), b["missing"].as_u64()),
        (Some(0), Some(0)),
        "{err}"
    );
    let ev = b["events"].as_array().unwrap();
    // During the gap the node kept the robot stopped (its one sensor_stale state went out
    // before this peer listened; the zeros repeat).
    let first = mark(ev, "first_scan");
    let gap: Vec<&Value> = ev
        .iter()
        .filter(|e| e[1] == "twist" && e[0].as_f64().unwrap() < first)
        .collect();
    assert!(gap.len() >= 3, "zeros during the gap: {gap:?}");
    assert!(gap.iter().all(|t| t[2] == 0.0 && t[3] == 0.0), "{gap:?}");
    // A report during the silence says so.
    assert!(
        ev.iter().any(|e| e[1] == "diag"
            && e[0].as_f64().unwrap() < first
            && e[2] == 1
            && e[3].as_str().unwrap().contains("no scan for")),
        "no WARN for the silence: {ev:?}"
    );
    let r = last_report(ev);
    assert_eq!(value(r, "scans answered"), (A + B) as u64, "{r}");
    assert_eq!(value(r, "scan gaps"), 1, "{r}");
    assert!(value(r, "stale stops") >= 1, "{r}");
    assert!(r["scans per s"].as_str().unwrap().parse::<f64>().unwrap() >= 0.0);
    eprintln!(
        "node faults: restart: {A} + {B} scans answered, {} zeros in the gap",
        gap.len()
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_stamp_that_jumps_back_and_an_oversized_scan_are_counted_and_survived() {
    let Some((python, dir, scans)) = setup("back") else {
        return;
    };
    let d = domain(93);
    const N: usize = 120;
    let node = node(
        &dir,
        "    max_scan_beams: 5000\n    follow:\n      mode: closest\n",
        d,
        N,
    );
    let l = dir.join("log.json");
    peer(
        &python,
        &scans,
        &l,
        d,
        &[
            "--from",
            "200",
            "--count",
            &N.to_string(),
            "--back-after",
            "60",
            "--oversized-after",
            "90",
        ],
    );
    let err = finished(node);
    let v = log(&l);
    assert_eq!(
        v["missing"], 0,
        "every scan but the oversized one answered: {err}"
    );
    let ev = v["events"].as_array().unwrap();
    let r = last_report(ev);
    assert_eq!(value(r, "scan stamps back"), 1, "{r}");
    assert_eq!(value(r, "scans skipped: oversized"), 1, "{r}");
    assert_eq!(value(r, "scans answered"), N as u64, "{r}");
    assert!(
        err.contains("1 oversized") && err.contains("1 stamps back"),
        "{err}"
    );
    // Both were WARN in the report that saw them.
    for what in ["scan stamps back 1", "scans skipped 1"] {
        assert!(
            ev.iter()
                .any(|e| e[1] == "diag" && e[2] == 1 && e[3].as_str().unwrap().contains(what)),
            "no WARN with {what}"
        );
    }
    // The tracks were forgotten at the jump: the robot does not drive on at an old track.
    let back = mark(ev, "back");
    let after = ev
        .iter()
        .find(|e| e[1] == "state" && e[0].as_f64().unwrap() > back)
        .expect("a follow state after the jump");
    assert_ne!(after[2]["state"], "following", "{after}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn with_tf_missing_people_stay_in_the_scan_frame_and_it_is_counted() {
    let Some((python, dir, scans)) = setup("tf") else {
        return;
    };
    let d = domain(95);
    const N: usize = 40;
    let node = node(&dir, "    fixed_frame: map\n", d, N);
    let l = dir.join("log.json");
    peer(
        &python,
        &scans,
        &l,
        d,
        &["--from", "200", "--count", &N.to_string()],
    );
    let err = finished(node);
    let v = log(&l);
    assert_eq!(v["missing"], 0, "{err}");
    let ev = v["events"].as_array().unwrap();
    let frames: Vec<&str> = ev
        .iter()
        .filter(|e| e[1] == "people")
        .map(|e| e[4].as_str().unwrap())
        .collect();
    assert_eq!(frames.len(), N);
    assert!(frames.iter().all(|f| *f == "laser"), "{frames:?}");
    assert!(ev
        .iter()
        .filter(|e| e[1] == "people")
        .any(|e| e[5].as_u64() > Some(0)));
    let r = last_report(ev);
    assert_eq!(value(r, "scans not in the fixed frame"), N as u64, "{r}");
    assert_eq!(r["people frame"], "laser", "{r}");
    assert!(
        ev.iter().any(|e| e[1] == "diag"
            && e[2] == 1
            && e[3]
                .as_str()
                .unwrap()
                .contains("scans not in the fixed frame")),
        "no WARN"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
