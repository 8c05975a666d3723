//! `idtrack track-sim` on the moving-robot office scenario: the score fields of `--json`, the
//! laser overrides, and a bad override named.

use crate::common::{failed, idtrack, succeeded};

/// `track-sim --json -` on 12 s of `office_patrol` without the camera, with `extra` flags.
fn office_rows(extra: &[&str]) -> Vec<serde_json::Value> {
    let out = idtrack()
        .args([
            "track-sim",
            "--scenario",
            "office_patrol",
            "--seconds",
            "12",
            "--no-camera",
            "--json",
            "-",
        ])
        .args(extra)
        .output()
        .unwrap();
    let out = succeeded(out, "track-sim");
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON on stdout");
    assert_eq!(doc["static_dist_m"], 0.3);
    doc["rows"].as_array().unwrap().clone()
}

/// Scans with a stamp before 12 s at `rate` Hz and the scenario's 13 ms phase.
fn scans_before_12_s(rate: f64) -> u64 {
    (0..)
        .take_while(|k| 0.013 + *k as f64 / rate < 12.0)
        .count() as u64
}

fn check_row(r: &serde_json::Value, frames: u64) {
    assert_eq!(r["scenario"], "office_patrol");
    assert_eq!(r["frames"].as_u64(), Some(frames), "{r}");
    let fp = r["false_positives"].as_u64().unwrap();
    let per_frame = r["false_tracks_per_frame"].as_f64().unwrap();
    assert!((per_frame - fp as f64 / frames as f64).abs() < 1e-12, "{r}");
    let on_static = r["static_false_positives"].as_u64().unwrap();
    assert!(on_static <= fp, "{r}");
    match r["static_fp_share"].as_f64() {
        Some(share) => {
            assert!((0.0..=1.0).contains(&share), "{r}");
            assert!((share - on_static as f64 / fp as f64).abs() < 1e-12, "{r}");
        }
        None => assert_eq!(fp, 0, "no share only without false positives: {r}"),
    }
    let mota = r["mota"].as_f64().unwrap();
    assert!(mota <= 1.0 && r["recall"].as_f64().unwrap() > 0.0, "{r}");
}

#[test]
fn office_patrol_reports_false_tracks_and_their_share_on_static_structure() {
    // 7.5 Hz (the scenario's laser): laser and fused rows, no depth row without a camera.
    let rows = office_rows(&[]);
    let sensors: Vec<&str> = rows
        .iter()
        .map(|r| r["sensors"].as_str().unwrap())
        .collect();
    assert_eq!(sensors, ["laser", "fused"]);
    assert_eq!(scans_before_12_s(7.5), 90);
    for r in &rows {
        check_row(r, 90);
    }
    // The laser overrides: 25 Hz, 180 deg at the same 1/3 deg.
    let rows = office_rows(&[
        "--laser-rate",
        "25",
        "--laser-fov",
        "180",
        "--laser-beams",
        "541",
    ]);
    check_row(&rows[0], scans_before_12_s(25.0));
}

#[test]
fn a_laser_override_out_of_range_names_the_field() {
    let err = failed(
        idtrack()
            .args([
                "track-sim",
                "--scenario",
                "office_patrol",
                "--laser-fov",
                "45",
            ])
            .output()
            .unwrap(),
    );
    assert!(
        err.contains("laser.fov_deg") && err.contains("[90, 360]"),
        "{err}"
    );
}

/// `track-sim --json -` on the whole of `office_patrol`, laser only, with a config file.
fn office_laser_row(config: Option<&std::path::Path>) -> serde_json::Value {
    let mut cmd = idtrack();
    cmd.args([
        "track-sim",
        "--scenario",
        "office_patrol",
        "--no-camera",
        "--json",
        "-",
    ]);
    if let Some(c) = config {
        cmd.arg("--config").arg(c);
    }
    let out = succeeded(cmd.output().unwrap(), "track-sim");
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON on stdout");
    doc["rows"][0].clone()
}

#[test]
fn withholding_coasting_tracks_the_scan_shows_empty_removes_false_tracks_not_people() {
    let dir = tempfile::tempdir().unwrap();
    let off = dir.path().join("visibility_off.toml");
    std::fs::write(&off, "[tracker.visibility]\nenabled = false\n").unwrap();
    let (with, without) = (office_laser_row(None), office_laser_row(Some(&off)));
    assert_eq!(with["sensors"], "laser");
    let n = |r: &serde_json::Value, k: &str| r[k].as_f64().unwrap();
    // Measured: 66 against 183 false positives, recall 0.391 both (docs/tracker.md).
    assert!(
        n(&with, "false_positives") < 0.6 * n(&without, "false_positives"),
        "{with}\n{without}"
    );
    assert!(
        n(&with, "recall") >= n(&without, "recall") - 0.005,
        "{with}\n{without}"
    );
    assert!(n(&with, "mota") > n(&without, "mota"), "{with}\n{without}");
}
