//! ROS1 bag reading on the real leg_tracker bags in `data/leg_tracker/`.

use idtrack_io::{bag::LASER_SCAN, list_topics, read_laser_scans, read_pose_arrays, Bag, IoError};
use idtrack_testdata::data_file;
use std::path::Path;

fn bag(name: &str) -> std::path::PathBuf {
    data_file(&format!("leg_tracker/{name}"))
}

fn count(topics: &[idtrack_io::TopicInfo], topic: &str) -> u64 {
    topics.iter().find(|t| t.topic == topic).unwrap().count
}

/// The leg_tracker training bags: 270 deg Hokuyo-like scans at 0.352 deg, 768 beams.
fn assert_270_scans(scans: &[idtrack_core::LaserScan], src: &str) {
    assert!(!scans.is_empty());
    for s in scans {
        s.validate(src).unwrap();
        assert_eq!(s.ranges.len(), 768);
        assert!((s.angle_increment.to_degrees() - 0.352).abs() < 0.001);
        let fov = (s.angle_max() - s.angle_min as f64).to_degrees();
        assert!((fov - 269.6).abs() < 0.5, "fov {fov}");
        assert_eq!(s.range_max, 11.0);
        assert!(
            s.stamp.nanos() > 1_390_000_000_000_000_000,
            "stamp {}",
            s.stamp
        );
    }
    for w in scans.windows(2) {
        let dt = w[1].stamp.secs_since(w[0].stamp);
        // Extracted bags are cut from longer recordings, so gaps of seconds are normal.
        assert!(
            dt > 0.0 && dt < 60.0,
            "stamps out of order or far apart: {dt}"
        );
    }
}

#[test]
fn positive_bag_scans_and_leg_positions() {
    let p = bag("positive_1_extracted.bag");
    let topics = list_topics(&p).unwrap();
    let t = topics.iter().find(|t| t.topic == "/training_scan").unwrap();
    assert_eq!(t.msg_type, LASER_SCAN);
    assert_eq!(t.count, 197);
    assert_eq!(count(&topics, "/leg_cluster_positions"), 197);

    let scans = read_laser_scans(&p, "/training_scan").unwrap();
    assert_eq!(scans.len(), 197);
    assert_270_scans(&scans, "positive_1:/training_scan");

    let legs = read_pose_arrays(&p, "/leg_cluster_positions").unwrap();
    assert_eq!(legs.len(), 197);
    // The PoseArray headers are unstamped (record time is used) and each was recorded just before
    // its scan, so the i-th positions belong to the i-th scan: every labelled leg position lies
    // within 15 cm of some beam endpoint of that scan. This checks decoding of both types end to end.
    let b = Bag::open(&p).unwrap();
    let scan_rec: Vec<_> = b
        .scans("/training_scan")
        .unwrap()
        .map(|m| m.unwrap().record_time)
        .collect();
    let mut checked = 0;
    for (i, (stamp, positions)) in legs.iter().enumerate() {
        let lag = scan_rec[i].secs_since(*stamp);
        assert!(
            (0.0..0.01).contains(&lag),
            "pose array {i} recorded {lag} s before its scan"
        );
        let (pts, _) = scans[i].points();
        for &(x, y, _) in positions {
            let d = pts
                .iter()
                .map(|(_, q)| ((q.x - x).powi(2) + (q.y - y).powi(2)).sqrt())
                .fold(f64::INFINITY, f64::min);
            assert!(
                d < 0.15,
                "leg at ({x:.2}, {y:.2}) is {d:.2} m from scan {i}"
            );
            checked += 1;
        }
    }
    assert!(checked >= 197, "only {checked} leg positions");
}

#[test]
fn negative_bag_has_three_lasers() {
    let p = bag("negative_2.bag");
    let b = Bag::open(&p).unwrap();
    let topics = b.topics();
    for (topic, frame, n) in [
        ("/left_scan", "left_laser", 435),
        ("/rear_scan", "rear_laser", 435),
        ("/right_scan", "right_laser", 434),
    ] {
        assert_eq!(count(&topics, topic), n);
        let msgs: Vec<_> = b.scans(topic).unwrap().collect::<Result<_, _>>().unwrap();
        assert_eq!(msgs.len() as u64, n);
        assert!(msgs.iter().all(|m| m.header.frame_id == frame));
        // seq increases by one per message and index counts messages on the topic.
        for (i, w) in msgs.windows(2).enumerate() {
            assert_eq!(w[1].header.seq, w[0].header.seq + 1);
            assert_eq!(w[0].index, i as u64);
        }
        // The recorder received each scan shortly after its stamp.
        for m in &msgs {
            let lag = m.record_time.secs_since(m.value.stamp);
            assert!((-0.5..2.0).contains(&lag), "record lag {lag}");
        }
        let scans: Vec<_> = msgs.into_iter().map(|m| m.value).collect();
        assert_270_scans(&scans, topic);
    }
}

#[test]
fn demo_bag_scan_topic() {
    let p = bag("demo_stationary_simple_environment.bag");
    let scans = read_laser_scans(&p, "/scan").unwrap();
    // This one is a 180 deg scanner: 512 beams at 0.352 deg, 10 Hz, 126 s.
    assert_eq!(scans.len(), 1265);
    let s = &scans[0];
    assert_eq!(s.ranges.len(), 512);
    assert!((s.angle_min + std::f32::consts::FRAC_PI_2).abs() < 1e-4);
    assert!((s.scan_time - 0.1).abs() < 1e-6);
    let span = scans.last().unwrap().stamp.secs_since(s.stamp);
    assert!((span - 126.0).abs() < 0.5, "{span}");
    let (pts, dropped) = s.points();
    assert!(
        pts.len() > 100,
        "{} usable of 512, dropped {dropped:?}",
        pts.len()
    );
}

#[test]
fn bag_definition_matches_ours() {
    // Our LaserScan schema text must describe the same fields as what ROS recorded.
    let p = bag("positive_1_extracted.bag");
    let b = Bag::open(&p).unwrap();
    let fields = |def: &str| -> Vec<String> {
        def.lines()
            .map(|l| l.split('#').next().unwrap().trim())
            .filter(|l| !l.is_empty() && !l.starts_with("==="))
            .map(|l| l.split_whitespace().collect::<Vec<_>>().join(" "))
            .collect()
    };
    let recorded = fields(b.definition("/training_scan").unwrap());
    let ours = fields(&idtrack_io::ros1::laser_scan_definition());
    assert_eq!(recorded, ours);
}

#[test]
fn wrong_topic_and_type_are_named() {
    let p = bag("positive_1_extracted.bag");
    let e = read_laser_scans(&p, "/scan").unwrap_err().to_string();
    assert!(
        e.contains("positive_1_extracted.bag")
            && e.contains("/scan")
            && e.contains("/training_scan"),
        "{e}"
    );
    let e = read_laser_scans(&p, "/leg_cluster_positions").unwrap_err();
    assert!(matches!(e, IoError::WrongType { .. }), "{e}");
    assert!(e.to_string().contains("geometry_msgs/PoseArray"), "{e}");
    let e = read_laser_scans("/nonexistent/x.bag", "/scan")
        .unwrap_err()
        .to_string();
    assert!(e.contains("/nonexistent/x.bag"), "{e}");
}

fn read_all(p: &Path) -> Result<usize, IoError> {
    let b = Bag::open(p)?;
    let mut n = 0;
    for m in b.scans("/training_scan")? {
        m?;
        n += 1;
    }
    Ok(n)
}

#[test]
fn truncated_and_corrupt_bags_give_errors_not_panics() {
    let p = bag("positive_2_extracted.bag");
    let bytes = std::fs::read(&p).unwrap();
    let full = read_all(&p).unwrap();
    assert!(full > 0);
    let dir = tempfile::tempdir().unwrap();
    let q = dir.path().join("cut.bag");
    // Truncations anywhere: header, chunk section, index.
    for frac in [0.0, 0.001, 0.01, 0.2, 0.5, 0.9, 0.999] {
        let n = (bytes.len() as f64 * frac) as usize;
        std::fs::write(&q, &bytes[..n]).unwrap();
        let e = read_all(&q).expect_err("truncated bag must fail");
        assert!(e.to_string().contains("cut.bag"), "{e}");
        if frac >= 0.2 {
            assert!(e.to_string().contains("truncated"), "{e}");
        }
    }
    // Overwritten bytes at many places: an error or a (possibly different) result, never a panic.
    let r = dir.path().join("corrupt.bag");
    let mut errors = 0;
    for k in 1..60 {
        let mut b = bytes.clone();
        let at = bytes.len() * k / 60;
        for x in &mut b[at..(at + 16).min(bytes.len())] {
            *x ^= 0xA5;
        }
        std::fs::write(&r, &b).unwrap();
        match read_all(&r) {
            Ok(_) => {}
            Err(e) => {
                errors += 1;
                assert!(e.to_string().contains("corrupt.bag"), "{e}");
            }
        }
    }
    assert!(errors > 0, "no corruption was detected at all");
}
