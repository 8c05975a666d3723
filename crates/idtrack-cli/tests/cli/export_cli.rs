//! `idtrack export`: a simulated run as a ROS1 bag and a rosbag2 MCAP file, read back by idtrack
//! and by a peer nobody here wrote (PyPI `rosbags`, scripts/rosbags_peer.py): the same topics and
//! counts, the run's scans bit-exact, its odometry, the ROS MD5 sums; and `track-bag` finds the
//! same tracks in the run and in its exports.

use crate::common::{failed, idtrack, succeeded};
use idtrack_core::{LaserScan, Odometry, RunMessage, SensorMessage};
use idtrack_io::{IoError, StreamKind, StreamSpec};
use std::path::{Path, PathBuf};
use std::process::Command;

/// The Python with `rosbags` (`IDTRACK_ROSBAGS_PYTHON`, which scripts/test.sh sets), or None
/// after a message, so the test skips; with `CI=true` a missing peer fails instead.
fn rosbags_python() -> Option<PathBuf> {
    crate::common::peer_python("IDTRACK_ROSBAGS_PYTHON", "rosbags.highlevel", "rosbags")
}

/// `idtrack sim --scenario exp1 --duration SECONDS --quiet --out OUT` with `sensors` flags.
fn sim(out: &Path, seconds: &str, sensors: &str) {
    succeeded(
        idtrack()
            .args([
                "sim",
                "--scenario",
                "exp1",
                "--duration",
                seconds,
                sensors,
                "--quiet",
            ])
            .arg("--out")
            .arg(out)
            .output()
            .unwrap(),
        "idtrack sim",
    );
}

/// Scans and odometry of a recording, as `track-bag` and `identify` read them.
fn read(path: &Path) -> (Vec<LaserScan>, Vec<Odometry>, usize) {
    let specs = [
        StreamSpec::required(StreamKind::Scan, "/scan"),
        StreamSpec::optional(StreamKind::Odometry, "/odom"),
        StreamSpec::optional(StreamKind::Tf, "/tf"),
        StreamSpec::optional(StreamKind::TfStatic, "/tf_static"),
    ];
    let (mut scans, mut odom, mut tf) = (vec![], vec![], 0);
    let s = idtrack_io::for_each_message(path, &specs, |m| -> Result<(), IoError> {
        match m {
            RunMessage::Sensor(SensorMessage::Scan(s)) => scans.push(s),
            RunMessage::Sensor(SensorMessage::Odometry(o)) => odom.push(o),
            RunMessage::Sensor(SensorMessage::Transforms { .. }) => tf += 1,
            _ => {}
        }
        Ok(())
    })
    .unwrap();
    assert_eq!(s.skipped, 0, "{}: {s:?}", path.display());
    (scans, odom, tf)
}

fn hex_f32(v: &[f32]) -> String {
    v.iter()
        .flat_map(|x| x.to_le_bytes())
        .map(|b| format!("{b:02x}"))
        .collect()
}

#[test]
fn exported_run_reads_the_same_in_idtrack_and_in_rosbags() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run.mcap");
    let (bag, mcap) = (dir.path().join("run.bag"), dir.path().join("run2.mcap"));
    sim(&run, "3", "--no-images");
    let out = crate::common::export(&run, &bag, &mcap);
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    let (scans, odom, _) = read(&run);
    assert!(
        scans.len() >= 30 && odom.len() >= 100,
        "{} {}",
        scans.len(),
        odom.len()
    );
    // What was written, per topic.
    let printed = |topic: &str| -> u64 {
        let line = stdout
            .lines()
            .find(|l| l.split_whitespace().next() == Some(topic))
            .unwrap_or_else(|| panic!("no line for {topic}:\n{stdout}"));
        line.split_whitespace().last().unwrap().parse().unwrap()
    };
    assert_eq!(printed("/scan"), scans.len() as u64, "{stdout}");
    assert_eq!(printed("/odom"), odom.len() as u64);
    assert_eq!(printed("/tf"), odom.len() as u64);
    assert_eq!(printed("/tf_static"), 1);
    assert!(printed("/ground_truth") > 0);
    assert!(!stdout.contains("/camera"), "{stdout}");

    for file in [&bag, &mcap] {
        let (s2, o2, tf) = read(file);
        assert_eq!(s2.len(), scans.len());
        for (a, b) in s2.iter().zip(&scans) {
            assert_eq!((a.stamp, &a.frame_id), (b.stamp, &b.frame_id));
            assert_eq!(hex_f32(&a.ranges), hex_f32(&b.ranges));
            assert_eq!(
                (a.angle_min, a.angle_increment),
                (b.angle_min, b.angle_increment)
            );
        }
        assert_eq!(o2.len(), odom.len());
        for (a, b) in o2.iter().zip(&odom) {
            assert_eq!((a.stamp, a.odom.x, a.odom.y), (b.stamp, b.odom.x, b.odom.y));
            assert!((a.odom.theta - b.odom.theta).abs() < 1e-12);
            assert_eq!(a.twist, b.twist);
        }
        assert_eq!(tf, odom.len() + 1);
    }

    // `track-bag` finds the same tracks in the run and in both exports.
    let tracks = |input: &Path| {
        let csv = dir.path().join(format!(
            "{}.csv",
            input.file_name().unwrap().to_string_lossy()
        ));
        succeeded(
            idtrack()
                .arg("track-bag")
                .arg(input)
                .args(["--scan-topic", "/scan", "--out"])
                .arg(&csv)
                .output()
                .unwrap(),
            "idtrack track-bag",
        );
        std::fs::read_to_string(&csv).unwrap()
    };
    let from_run = tracks(&run);
    assert!(from_run.lines().count() > 10, "{from_run}");
    assert_eq!(tracks(&bag), from_run);
    assert_eq!(tracks(&mcap), from_run);

    let Some(python) = rosbags_python() else {
        return;
    };
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scripts/rosbags_peer.py");
    for file in [&bag, &mcap] {
        let out = succeeded(
            Command::new(&python)
                .arg(&script)
                .arg(file)
                .output()
                .unwrap(),
            "rosbags_peer.py",
        );
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        let topics = &v["topics"];
        for (topic, ty) in [
            ("/scan", "sensor_msgs/msg/LaserScan"),
            ("/odom", "nav_msgs/msg/Odometry"),
            ("/tf", "tf2_msgs/msg/TFMessage"),
            ("/tf_static", "tf2_msgs/msg/TFMessage"),
            ("/ground_truth", "std_msgs/msg/String"),
        ] {
            assert_eq!(topics[topic]["type"], ty, "{}: {topic}", file.display());
            assert_eq!(
                topics[topic]["count"].as_u64(),
                Some(printed(topic)),
                "{}: {topic}",
                file.display()
            );
            if file == &bag {
                let t = &topics[topic];
                assert_eq!(t["md5sum"], t["md5_from_definition"], "{topic}");
                if !t["md5_noetic"].is_null() {
                    assert_eq!(t["md5sum"], t["md5_noetic"], "{topic}");
                }
            }
        }
        let first = &v["first"];
        let scan = &first["/scan"];
        let ns = scans[0].stamp.nanos();
        assert_eq!(
            scan["stamp"]["sec"].as_i64(),
            Some(ns.div_euclid(1_000_000_000))
        );
        assert_eq!(
            scan["stamp"]["nanosec"].as_i64(),
            Some(ns.rem_euclid(1_000_000_000))
        );
        assert_eq!(scan["log_time"].as_i64(), Some(ns));
        assert_eq!(scan["frame_id"], scans[0].frame_name());
        assert_eq!(scan["ranges_f32le"], hex_f32(&scans[0].ranges));
        assert_eq!(scan["angle_min"].as_f64(), Some(scans[0].angle_min as f64));
        let o = &first["/odom"];
        assert_eq!(
            (o["frame_id"].as_str(), o["child_frame_id"].as_str()),
            (Some("odom"), Some("base_link"))
        );
        assert_eq!(o["position"][0].as_f64(), Some(odom[0].odom.x));
        assert_eq!(o["position"][1].as_f64(), Some(odom[0].odom.y));
        assert_eq!(o["linear_x"].as_f64(), Some(odom[0].twist.linear));
        let children: Vec<&str> = first["/tf_static"]["transforms"]
            .as_array()
            .unwrap()
            .iter()
            .map(|t| t["child"].as_str().unwrap())
            .collect();
        assert_eq!(children, ["laser", "camera_color_optical_frame"]);
        let gt = first["/ground_truth"]["data"].as_str().unwrap();
        let gt: idtrack_core::GroundTruthFrame = serde_json::from_str(gt).unwrap();
        assert_eq!(
            gt.stamp.nanos(),
            first["/ground_truth"]["log_time"].as_i64().unwrap()
        );
    }
}

#[test]
fn export_refuses_to_overwrite_its_input_and_needs_an_output() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run.mcap");
    sim(&run, "1", "--no-camera");
    let before = std::fs::read(&run).unwrap();
    let e = failed(
        idtrack()
            .arg("export")
            .arg(&run)
            .arg("--bag")
            .arg(&run)
            .output()
            .unwrap(),
    );
    assert!(e.contains("--bag") && e.contains("input"), "{e}");
    let e = failed(idtrack().arg("export").arg(&run).output().unwrap());
    assert!(e.contains("--bag") && e.contains("--ros2-mcap"), "{e}");
    // A file that is not a run is named once.
    let bag = dir.path().join("x.bag");
    let e = failed(
        idtrack()
            .arg("export")
            .arg(&bag)
            .arg("--bag")
            .arg(&bag)
            .output()
            .unwrap(),
    );
    assert!(e.contains("input"), "{e}");
    let not_run = dir.path().join("not_a_run.mcap");
    std::fs::write(&not_run, b"hello").unwrap();
    let e = failed(
        idtrack()
            .arg("export")
            .arg(&not_run)
            .arg("--bag")
            .arg(&bag)
            .output()
            .unwrap(),
    );
    assert_eq!(e.matches("not_a_run.mcap").count(), 1, "{e}");
    assert!(!bag.exists());
    assert_eq!(std::fs::read(&run).unwrap(), before);
}
