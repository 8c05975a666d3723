//! `idtrack track-bag` and `idtrack legs eval` on the real leg_tracker bags.
use std::process::Command;

fn idtrack() -> Command {
    Command::new(env!("CARGO_BIN_EXE_idtrack"))
}

#[test]
fn track_bag_on_the_leg_tracker_demo() {
    let Some(bag) = idtrack_core::testdata::shared_file(
        "data/leg_tracker/demo_stationary_simple_environment.bag",
    ) else {
        return;
    };
    let dir = std::env::temp_dir().join(format!("idtrack-track-bag-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let csv = dir.join("tracks.csv");
    let png = dir.join("tracks.png");
    let out = idtrack()
        .args([
            "track-bag",
            bag.to_str().unwrap(),
            "--scan-topic",
            "/scan",
            "--out",
        ])
        .arg(&csv)
        .arg("--png")
        .arg(&png)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some("stamp_ns,scan_index,track_id,x,y,z,occluded")
    );
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse::<f64>().unwrap()).collect())
        .collect();
    assert!(rows.len() > 500, "only {} track rows", rows.len());
    let scans: std::collections::BTreeSet<i64> = rows.iter().map(|r| r[1] as i64).collect();
    // People walk in front of the robot for most of the bag (1265 scans).
    assert!(scans.len() > 600, "tracks in only {} scans", scans.len());
    let ids: std::collections::BTreeSet<i64> = rows.iter().map(|r| r[2] as i64).collect();
    assert!(ids.len() >= 2 && ids.len() <= 40, "{} track ids", ids.len());
    for r in &rows {
        // A 180 degree scanner looking along +x, range 5.6 m: tracks are in front, within range
        // (plus what an occluded track may coast).
        assert!(r[3] > -1.0 && r[3] < 8.0 && r[4].abs() < 8.0, "{r:?}");
        assert!(r[6] == 0.0 || r[6] == 1.0);
    }
    // At most a handful of people at once.
    let mut per_scan = std::collections::BTreeMap::<i64, usize>::new();
    for r in &rows {
        *per_scan.entry(r[1] as i64).or_default() += 1;
    }
    assert!(per_scan.values().all(|&n| n <= 8));
    let png_bytes = std::fs::read(&png).unwrap();
    assert_eq!(&png_bytes[1..4], b"PNG");
    // A missing topic names the topics there are.
    let out = idtrack()
        .args([
            "track-bag",
            bag.to_str().unwrap(),
            "--scan-topic",
            "/nope",
            "--out",
        ])
        .arg(dir.join("x.csv"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("/nope") && err.contains("/scan"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn committed_leg_model_on_held_out_real_data() {
    let Some(dir) = idtrack_core::testdata::shared_file("data/leg_tracker/negative_2.bag") else {
        return;
    };
    let dir = dir.parent().unwrap().to_path_buf();
    let out = idtrack()
        .args(["legs", "eval", "--data"])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let s = String::from_utf8_lossy(&out.stdout);
    let line = s
        .lines()
        .find(|l| l.starts_with("held-out"))
        .expect("scores printed");
    let num = |key: &str| -> f64 {
        let i = line.find(key).unwrap() + key.len();
        line[i..]
            .split_whitespace()
            .next()
            .unwrap()
            .trim_end_matches(';')
            .parse()
            .unwrap()
    };
    let recall = num("recall ");
    assert!(recall >= 0.8, "{line}");
    // The last F1 on the line is the balanced one.
    let bf1: f64 = line.rsplit("F1 ").next().unwrap().trim().parse().unwrap();
    assert!(bf1 >= 0.85, "{line}");
}
