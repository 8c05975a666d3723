//! `idtrack identify` end to end: a recording made by `idtrack sim` (laser, depth, colour images
//! with the repository's face photos pasted on the heads, ground truth) replayed through the tracker,
//! the real face networks and the fusion. Outside CI a missing model or photo skips with a
//! message; with `CI=true` it fails.
#![cfg(feature = "face")]

use idtrack_testdata::data_file;
use serde_json::Value;
use std::path::{Path, PathBuf};

use crate::common::{face_models_or_skip, failed, idtrack, succeeded};

/// The installed models the default recogniser loads, or None (skip, outside CI).
fn setup() -> Option<()> {
    use idtrack_face::models::{MOBILEFACENET, ONET, PNET, RNET};
    face_models_or_skip(&[PNET, RNET, ONET, MOBILEFACENET])
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("idtrack-identify-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// `idtrack sim` of the first `secs` of a scenario, camera at 5 Hz.
pub(crate) fn record(dir: &Path, exp: &str, secs: &str) -> PathBuf {
    let run = dir.join(format!("{exp}.mcap"));
    let out = idtrack()
        .args(["sim", "--scenario", exp, "--seed", "1", "--duration", secs])
        .args(["--camera-rate", "5", "--quiet", "--out"])
        .arg(&run)
        .output()
        .unwrap();
    succeeded(out, "idtrack sim");
    run
}

fn identify(run: &Path, dir: &Path, fusion: &str) -> (Vec<Vec<String>>, Value) {
    let csv = dir.join(format!("{fusion}.csv"));
    let json = dir.join(format!("{fusion}.json"));
    let out = idtrack()
        .arg("identify")
        .arg(run)
        .args(["--fusion", fusion, "--out"])
        .arg(&csv)
        .arg("--json")
        .arg(&json)
        .output()
        .unwrap();
    let out = succeeded(out, "idtrack identify");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("strict MOTA"), "{stdout}");
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some("stamp_ns,name,track_id,x,y,z,name_confidence")
    );
    let rows = lines
        .map(|l| l.split(',').map(str::to_string).collect::<Vec<_>>())
        .collect();
    let v: Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    (rows, v)
}

#[test]
fn a_simulated_recording_is_identified_and_scored() {
    if setup().is_none() {
        return;
    }
    let dir = tmp("run");
    // The first seconds of Exp 1: three people standing, facing the robot.
    let run = record(&dir, "exp1", "6");
    for fusion in ["snnts", "improved"] {
        let (rows, v) = identify(&run, &dir, fusion);
        let c = &v["counts"];
        // 6 s: 12 Hz laser, 5 Hz camera; every image through the networks, none failed.
        let scans = c["scans"].as_u64().unwrap();
        assert!((70..=74).contains(&scans), "{c}");
        let images = c["images"].as_u64().unwrap();
        assert!((29..=31).contains(&images), "{c}");
        assert_eq!(c["images_recognised"], images, "{c}");
        assert_eq!(c["recognition_failures"], 0, "{c}");
        assert_eq!(c["scored_frames"], scans, "{c}");
        // Obama and Biden stand within 3 m facing the robot: the networks name them.
        assert!(c["named_faces"].as_u64().unwrap() >= images, "{c}");
        let names: std::collections::BTreeSet<&str> = rows
            .iter()
            .map(|r| r[1].as_str())
            .filter(|n| !n.is_empty())
            .collect();
        assert!(
            names.contains("obama") && names.contains("biden"),
            "{fusion}: {names:?}"
        );
        for r in &rows {
            assert_eq!(r.len(), 7, "{r:?}");
            let x: f64 = r[3].parse().unwrap();
            let y: f64 = r[4].parse().unwrap();
            // The people stand 2-4 m in front of the robot (base frame).
            assert!(x > 0.5 && x < 5.0 && y.abs() < 3.0, "{r:?}");
        }
        let m = &v["metrics"];
        let strict = m["mota_strict"].as_f64().unwrap();
        let incorrect = m["identity"]["frames_incorrect"].as_f64().unwrap();
        // Two of the three named from the first face on, nobody misnamed.
        assert!(strict > 0.5, "{fusion}: strict MOTA {strict}: {m}");
        assert!(incorrect < 0.02, "{fusion}: {incorrect}");
    }
}

/// A configuration file reaches the same knobs as the flags: `[fusion] method` as `--fusion`,
/// `snnts.theta_thres_deg` as `--theta-thres`, to the byte of the output.
#[test]
fn a_config_file_sets_what_the_flags_set() {
    if setup().is_none() {
        return;
    }
    let dir = tmp("config");
    let run = record(&dir, "exp1", "4");
    let cfg = dir.join("robot.toml");
    std::fs::write(
        &cfg,
        "[fusion]\nmethod = \"snnts\"\nsnnts.theta_thres_deg = 5.0\n",
    )
    .unwrap();
    let csv = |name: &str, args: &[&str]| -> String {
        let out = dir.join(name);
        succeeded(
            idtrack()
                .arg("identify")
                .arg(&run)
                .args(args)
                .arg("--out")
                .arg(&out)
                .output()
                .unwrap(),
            "idtrack identify",
        );
        std::fs::read_to_string(out).unwrap()
    };
    let cfg_arg = cfg.to_str().unwrap();
    let from_file = csv("file.csv", &["--config", cfg_arg]);
    let from_flags = csv("flags.csv", &["--fusion", "snnts", "--theta-thres", "5"]);
    assert!(from_file.lines().count() > 20, "{from_file}");
    assert_eq!(from_file, from_flags);
}

/// A recording replayed through `identify` gives exactly what `idtrack experiments --faces real`
/// gives on the same scenario live: the same pipeline, on bit-identical messages. Exp 2's first
/// seconds (people walking round the robot), where SNNTS misnames people and the two differ.
#[test]
fn a_replayed_recording_scores_as_the_live_experiment() {
    if setup().is_none() {
        return;
    }
    let dir = tmp("parity");
    let run = record(&dir, "exp2", "8");
    let out = idtrack()
        .args([
            "experiments",
            "--faces",
            "real",
            "--exp",
            "exp2",
            "--seeds",
            "1",
        ])
        .args([
            "--methods",
            "snnts,improved",
            "--duration",
            "8",
            "--camera-rate",
            "5",
        ])
        .arg("--out")
        .arg(dir.join("live"))
        .output()
        .unwrap();
    succeeded(out, "idtrack experiments --faces real");
    let live: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("live/results.json")).unwrap())
            .unwrap();
    let mut differ = false;
    for fusion in ["snnts", "improved"] {
        let (_, v) = identify(&run, &dir, fusion);
        let m = &v["metrics"];
        let l = &live["exp2"][fusion];
        let pairs = [
            ("mota", &m["mot"]["mota"]),
            ("motp", &m["mot"]["motp"]),
            ("idf1", &m["mot"]["idf1"]),
            ("num_switches", &m["mot"]["num_switches"]),
            ("mota_strict", &m["mota_strict"]),
            ("frames_incorrect", &m["identity"]["frames_incorrect"]),
            ("frames_missed", &m["identity"]["frames_missed"]),
            ("mean_abs_error_m", &m["identity"]["mean_abs_error_m"]),
        ];
        for (key, ours) in pairs {
            let (a, b) = (ours.as_f64().unwrap(), l[key].as_f64().unwrap());
            assert!(
                (a - b).abs() < 1e-9,
                "{fusion} {key}: identify {a}, live {b}"
            );
        }
        differ |= m["identity"]["frames_incorrect"].as_f64().unwrap() > 0.05;
    }
    // The comparison is not between two empty runs: someone was misnamed in some frames.
    assert!(differ, "no misnamed frames in this window: {live}");
}

/// Stderr of an `idtrack identify INPUT ARGS --out DIR/o.csv` that must fail.
fn identify_fails(input: &Path, args: &[&str], dir: &Path) -> String {
    failed(
        idtrack()
            .arg("identify")
            .arg(input)
            .args(args)
            .arg("--out")
            .arg(dir.join("o.csv"))
            .output()
            .unwrap(),
    )
}

#[test]
fn bad_recordings_and_options_are_clear_errors() {
    let dir = tmp("bad");
    // Options are checked before anything is loaded.
    let some = dir.join("x.mcap");
    std::fs::write(&some, b"not a recording").unwrap();
    let err = identify_fails(&some, &["--fusion", "nearest"], &dir);
    assert!(err.contains("--fusion") && err.contains("nearest"), "{err}");
    let err = identify_fails(&some, &["--laser-mount", "0.1,0"], &dir);
    assert!(err.contains("--laser-mount"), "{err}");
    let err = identify_fails(&some, &["--face-rate", "0"], &dir);
    assert!(err.contains("--face-rate"), "{err}");
    if setup().is_none() {
        return;
    }
    // A real ROS1 bag of scans alone (leg_tracker's demo): no colour images, no identities; the
    // error names the bag, the topic and the topics it has.
    {
        let bag = data_file("leg_tracker/demo_stationary_simple_environment.bag");
        let err = identify_fails(&bag, &[], &dir);
        assert!(
            err.contains("demo_stationary_simple_environment.bag")
                && err.contains("/camera/color/image_raw")
                && err.contains("/scan"),
            "{err}"
        );
    }
    // Not a recording, and a recording cut short: both name the file.
    let err = identify_fails(&some, &[], &dir);
    assert!(err.contains("x.mcap"), "{err}");
    let run = record(&dir, "exp1", "2");
    let bytes = std::fs::read(&run).unwrap();
    let cut = dir.join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let err = identify_fails(&cut, &[], &dir);
    assert!(err.contains("cut.mcap"), "{err}");
    // A failed run leaves no output, not a CSV with a header and no rows.
    assert!(!dir.join("o.csv").exists());
}
