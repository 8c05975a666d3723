//! The binary works from any folder: the simulator's face photos are built in, missing data is an
//! error that names what is missing, never a run that silently pastes no faces.

use crate::common::{failed, idtrack, succeeded};
use std::path::PathBuf;

fn empty_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("idtrack-data-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn sim_without_face_photos_stops_with_an_error_naming_them() {
    let dir = empty_dir("nofaces");
    let rec = dir.join("run.mcap");
    let err = failed(
        idtrack()
            .args(["sim", "--scenario", "exp1", "--duration", "1", "--quiet"])
            .arg("--faces-dir")
            .arg(&dir)
            .arg("--out")
            .arg(&rec)
            .output()
            .unwrap(),
    );
    assert!(err.contains("--faces-dir"), "{err}");
    assert!(
        err.contains(&dir.join("extra").display().to_string())
            || err.contains(&dir.join("knn_examples").display().to_string()),
        "the error names the missing photo: {err}"
    );
    assert!(!rec.exists(), "no recording is started");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The README's main job from a folder with nothing in it: the face-based methods name people
/// (their MOTA counts only correctly named matches as the track id they report).
#[test]
fn experiments_from_an_empty_folder_name_people() {
    let dir = empty_dir("anywhere");
    succeeded(
        idtrack()
            .current_dir(&dir)
            .args(["experiments", "--exp", "exp1", "--duration", "20"])
            .args(["--methods", "facenet_depth,snnts,improved", "--seeds", "1"])
            .args(["--camera-rate", "10", "--out", "out"])
            .output()
            .unwrap(),
        "idtrack experiments from an empty folder",
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("out/results.json")).unwrap())
            .unwrap();
    for m in ["facenet_depth", "snnts", "improved"] {
        let mota = json["exp1"][m]["mota"].as_f64().unwrap();
        let named = json["exp1"][m]["frames_all_correct"].as_f64().unwrap();
        assert!(mota > 0.8, "{m}: MOTA {mota} (no faces named?)");
        assert!(named > 0.8, "{m}: frames with everyone named right {named}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// A missing input is named once, with its cause once (an error chain printed the OS error twice).
#[test]
fn a_missing_input_is_named_with_its_cause_once() {
    let missing = std::env::temp_dir().join("idtrack-no-such-recording.mcap");
    let out = std::env::temp_dir().join(format!("idtrack-missing-{}.csv", std::process::id()));
    for args in [
        vec![
            "track-bag",
            missing.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
        vec!["config", "check", missing.to_str().unwrap()],
    ] {
        let err = failed(idtrack().args(&args).output().unwrap());
        assert!(err.contains("idtrack-no-such-recording.mcap"), "{err}");
        assert_eq!(err.matches("No such file or directory").count(), 1, "{err}");
    }
    assert!(!out.exists());
}
