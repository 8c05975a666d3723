//! `idtrack node`'s person outputs against a Cyclone DDS peer (scripts/ros2_peer_outputs.py):
//! the leg_tracker demo's first scans go out on `rt/scan`, and for every `People` answer the
//! REP 155 `/humans/persons/tracked`, the `person_<id>` frames on `/tf` and the RViz markers
//! must name the same tracks at the same positions, with the same stamp and frame; a late
//! reader of a person's latched `anonymous` topic must still get it.

use crate::common::succeeded;
use crate::node_cli::{cyclonedds_python, first_scans, node_with_peer};
use serde_json::Value;
use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;
use std::process::Command;

/// Scans sent: enough for tracks to be born and die (markers deleted).
const SCANS: usize = 400;

fn stamp(v: &Value) -> (i64, i64) {
    (v[0].as_i64().unwrap(), v[1].as_i64().unwrap())
}

fn xyz(v: &Value) -> [f64; 3] {
    std::array::from_fn(|i| v[i].as_f64().unwrap())
}

#[test]
fn node_person_outputs_agree_with_its_people_for_a_cyclone_dds_peer() {
    let Some(python) = cyclonedds_python() else {
        return;
    };
    let bag = idtrack_testdata::data_file("leg_tracker/demo_stationary_simple_environment.bag");
    let dir = std::env::temp_dir().join(format!("idtrack-node-outputs-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (scans, _) = first_scans(&bag, &dir, SCANS);
    let domain = 10 + (std::process::id() + 101) % 200;
    let out = dir.join("outputs.jsonl");
    let (peer, node_out) = node_with_peer(
        domain,
        SCANS as u64,
        Command::new(&python)
            .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scripts/ros2_peer_outputs.py"))
            .args(["--domain", &domain.to_string(), "--scans"])
            .arg(&scans)
            .arg("--out")
            .arg(&out),
    );
    let node_err = String::from_utf8_lossy(&node_out.stderr).into_owned();
    let peer = succeeded(peer, "the Cyclone DDS peer");
    eprintln!("{}{node_err}", String::from_utf8_lossy(&peer.stdout));
    assert!(node_out.status.success(), "node: {node_err}");
    assert!(
        node_err.contains("0 publish errors, 0 persons refused"),
        "{node_err}"
    );

    let lines: Vec<Value> = std::fs::read_to_string(&out)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let (summary, log) = lines.split_last().unwrap();
    let summary = &summary["summary"];
    assert_eq!(summary["missing"], 0, "{summary}");

    // Every output by stamp; each stamp must have exactly one of each.
    let mut people: BTreeMap<(i64, i64), &Value> = BTreeMap::new();
    let mut tracked: BTreeMap<(i64, i64), Vec<&Value>> = BTreeMap::new();
    let mut tf: BTreeMap<(i64, i64), Vec<&Value>> = BTreeMap::new();
    let mut markers: BTreeMap<(i64, i64), Vec<&Value>> = BTreeMap::new();
    for m in log {
        if let Some(p) = m.get("people") {
            assert!(people.insert(stamp(&p["stamp"]), p).is_none(), "{p}");
        } else if let Some(t) = m.get("tracked") {
            tracked.entry(stamp(&t["stamp"])).or_default().push(t);
        } else if let Some(t) = m.get("tf") {
            let s = stamp(&t[0]["stamp"]);
            tf.entry(s).or_default().push(t);
        } else if let Some(k) = m.get("markers") {
            // An empty array (nothing to add or delete) has no stamp to file it under.
            if let Some(k0) = k.as_array().unwrap().first() {
                markers.entry(stamp(&k0["stamp"])).or_default().push(k);
            }
        }
    }
    assert_eq!(people.len(), SCANS);
    let mut shown: BTreeSet<i64> = BTreeSet::new();
    let (mut persons, mut deleted) = (0usize, 0usize);
    for (s, p) in &people {
        let frame = p["frame_id"].as_str().unwrap();
        let tracks: Vec<(i64, [f64; 3])> = p["people"]
            .as_array()
            .unwrap()
            .iter()
            .map(|q| {
                assert_eq!(q["name"], "", "laser only: anonymous");
                let id = q["tags"]["track_id"].as_str().unwrap().parse().unwrap();
                (id, xyz(&q["position"]))
            })
            .collect();
        persons += tracks.len();
        let ids: Vec<String> = tracks.iter().map(|(t, _)| format!("track_{t}")).collect();

        let t = tracked
            .get(s)
            .unwrap_or_else(|| panic!("no /humans/persons/tracked at {s:?}"));
        assert_eq!(t.len(), 1, "{s:?}");
        assert_eq!(t[0]["frame_id"], frame);
        let got: Vec<&str> = t[0]["ids"]
            .as_array()
            .unwrap()
            .iter()
            .map(|i| i.as_str().unwrap())
            .collect();
        assert_eq!(got, ids, "tracked ids at {s:?}");

        // The person frames: one TF message a scan with people, none without.
        match tf.get(s) {
            None => assert!(tracks.is_empty(), "no person frames at {s:?}"),
            Some(v) => {
                assert_eq!(v.len(), 1, "{s:?}");
                let frames: Vec<(String, [f64; 3])> = v[0]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|f| {
                        assert_eq!(f["parent"], frame);
                        (f["child"].as_str().unwrap().to_string(), xyz(&f["xyz"]))
                    })
                    .collect();
                let want: Vec<(String, [f64; 3])> = tracks
                    .iter()
                    .map(|(t, x)| (format!("person_track_{t}"), *x))
                    .collect();
                assert_eq!(frames, want, "person frames at {s:?}");
            }
        }

        // The markers: a cylinder and a label per track at its position, DELETEs for the gone.
        let now: BTreeSet<i64> = tracks.iter().map(|t| t.0).collect();
        let gone: Vec<i64> = shown.difference(&now).copied().collect();
        match markers.get(s) {
            None => assert!(now.is_empty() && gone.is_empty(), "no markers at {s:?}"),
            Some(v) => {
                assert_eq!(v.len(), 1, "{s:?}");
                let ms = v[0].as_array().unwrap();
                for (id, x) in &tracks {
                    let body = ms
                        .iter()
                        .find(|k| k["ns"] == "idtrack_people" && k["id"] == *id)
                        .unwrap_or_else(|| panic!("no cylinder for track {id} at {s:?}"));
                    assert_eq!(
                        (body["type"].as_i64(), body["action"].as_i64()),
                        (Some(3), Some(0))
                    );
                    assert_eq!(body["frame_id"], frame);
                    let b = xyz(&body["xyz"]);
                    assert_eq!((b[0], b[1]), (x[0], x[1]), "cylinder of {id} at {s:?}");
                    assert!(ms.iter().any(|k| k["ns"] == "idtrack_labels"
                        && k["id"] == *id
                        && k["text"] == format!("track {id}")));
                }
                for id in &gone {
                    for ns in ["idtrack_people", "idtrack_labels"] {
                        assert!(
                            ms.iter()
                                .any(|k| k["ns"] == ns && k["id"] == *id && k["action"] == 2),
                            "no DELETE of {ns} {id} at {s:?}"
                        );
                    }
                }
                deleted += gone.len();
            }
        }
        shown = now;
    }
    assert!(
        persons > 100 && deleted > 0,
        "{persons} persons, {deleted} deleted"
    );
    // The first id's latched `anonymous` reached a reader made after it was sent.
    assert!(
        summary["person_id"].as_str().unwrap().starts_with("track_"),
        "{summary}"
    );
    assert_eq!(summary["anonymous"], serde_json::json!([true]), "{summary}");
    let conf = summary["location_confidence"].as_array().unwrap();
    assert!(!conf.is_empty(), "{summary}");
    assert!(conf
        .iter()
        .all(|c| (0.0..=1.0).contains(&c.as_f64().unwrap()) && c.as_f64().unwrap() > 0.0));
    eprintln!(
        "node outputs: {SCANS} scans, {persons} persons on /humans/persons/tracked, /tf and \
         /idtrack/markers equal to /people, {deleted} tracks' markers deleted"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
