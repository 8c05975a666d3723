//! `idtrack experiments` end to end: a short run writes the report, the charts and a
//! `results.json` with per-seed values for the paper's Exp 5 and the stress test beside it; bad
//! arguments fail with a message naming them.

use crate::common::{failed, idtrack, succeeded};
use std::path::PathBuf;

fn out_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("idtrack-exp-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn short_run_writes_report_charts_and_per_seed_results() {
    let out = out_dir("short");
    succeeded(
        idtrack()
            .args(["experiments", "--quick", "--duration", "10", "--seeds", "2"])
            .args(["--exp", "exp5,exp5_crossing", "--methods", "snnts,improved"])
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap(),
        "idtrack experiments",
    );
    for f in [
        "report.md",
        "results.json",
        "frame_categories.png",
        "clearmot.png",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap()).unwrap();
    for exp in ["exp5", "exp5_crossing"] {
        for m in ["snnts", "improved"] {
            let r = &json[exp][m];
            assert_eq!(r["seeds"], serde_json::json!([1, 2]), "{exp}/{m}");
            // The mean is the mean of the per-seed values it is reported with.
            let v: Vec<f64> = r["per_seed"]["target_frames_correct"]
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect();
            assert_eq!(v.len(), 2);
            let mean = r["target_frames_correct"].as_f64().unwrap();
            assert!((mean - (v[0] + v[1]) / 2.0).abs() < 1e-12, "{exp}/{m}");
            assert!((0.0..=1.0).contains(&mean));
        }
    }
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(report.contains("| exp5_crossing | snnts |"), "{report}");
    assert!(report.contains("not the paper's experiments"), "{report}");

    // `idtrack report` makes the same report and charts again from results.json alone.
    let again = out.join("again");
    succeeded(
        idtrack()
            .arg("report")
            .arg(out.join("results.json"))
            .arg("--out")
            .arg(&again)
            .output()
            .unwrap(),
        "idtrack report",
    );
    for f in ["report.md", "frame_categories.png", "clearmot.png"] {
        assert_eq!(
            std::fs::read(out.join(f)).unwrap(),
            std::fs::read(again.join(f)).unwrap(),
            "{f} differs when made from results.json"
        );
    }
    // A results.json with a seed's value missing is refused, naming the file and the field.
    let mut broken = json.clone();
    broken["exp5"]["snnts"]["per_seed"]["mota"] = serde_json::json!([0.5]);
    let bad = out.join("broken.json");
    std::fs::write(&bad, broken.to_string()).unwrap();
    let err = failed(idtrack().arg("report").arg(&bad).output().unwrap());
    assert!(
        err.contains("broken.json") && err.contains("exp5.snnts.per_seed.mota"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn bad_arguments_are_named() {
    let out = out_dir("bad");
    let err = failed(
        idtrack()
            .args(["experiments", "--quick", "--exp", "exp9", "--out"])
            .arg(&out)
            .output()
            .unwrap(),
    );
    assert!(
        err.contains("exp9") && err.contains("exp5_crossing"),
        "{err}"
    );
    let err = failed(
        idtrack()
            .args([
                "experiments",
                "--quick",
                "--methods",
                "snnts,magic",
                "--out",
            ])
            .arg(&out)
            .output()
            .unwrap(),
    );
    assert!(err.contains("magic"), "{err}");
    let err = failed(
        idtrack()
            .args(["experiments", "--seeds", "0", "--out"])
            .arg(&out)
            .output()
            .unwrap(),
    );
    assert!(err.contains("--seeds"), "{err}");
}

/// `--faces real --jobs 2` (one set of networks per thread) gives the results of one job.
#[cfg(feature = "face")]
#[test]
fn real_faces_on_two_threads_give_the_results_of_one() {
    use crate::common::face_models_or_skip;
    use idtrack_face::models::{MOBILEFACENET, ONET, PNET, RNET};
    if face_models_or_skip(&[PNET, RNET, ONET, MOBILEFACENET]).is_none() {
        return;
    }
    let mut results = vec![];
    for jobs in ["1", "2"] {
        let out = out_dir(&format!("real-jobs-{jobs}"));
        succeeded(
            idtrack()
                .args(["experiments", "--faces", "real", "--jobs", jobs])
                .args([
                    "--exp",
                    "exp1,exp3",
                    "--methods",
                    "snnts,improved",
                    "--seeds",
                    "2",
                ])
                .args(["--duration", "4", "--camera-rate", "3", "--out"])
                .arg(&out)
                .output()
                .unwrap(),
            "idtrack experiments --faces real",
        );
        let mut json: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap())
                .unwrap();
        json.as_object_mut().unwrap().remove("settings");
        for exp in ["exp1", "exp3"] {
            for m in ["snnts", "improved"] {
                let o = json[exp][m].as_object_mut().unwrap();
                o.remove("wall_s");
                // Time per frame differs from run to run; the counts must not.
                let cost = o["face_cost"].as_object_mut().unwrap();
                assert!(cost["face_embeddings"].as_f64().unwrap() > 0.0, "{cost:?}");
                cost.remove("face_ms_per_frame");
            }
        }
        results.push(json);
        let _ = std::fs::remove_dir_all(&out);
    }
    assert_eq!(results[0], results[1]);
}
