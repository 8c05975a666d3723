//! `read_scans_any` on a real ROS1 bag and on our own recordings.

use idtrack_core::{Frame, LaserScan, RunMessage, SensorMessage, Stamp, Twist};
use idtrack_io::{
    file_kind, list_topics_any, read_laser_scans, read_scans_any, FileKind, RunWriter,
};
use idtrack_testdata::data_file;

#[test]
fn bag_and_recording_give_the_same_scans() {
    let bag = data_file("leg_tracker/demo_stationary_simple_environment.bag");
    assert_eq!(file_kind(&bag).unwrap(), FileKind::RosBag);
    let bits = |s: &LaserScan| s.ranges.iter().map(|r| r.to_bits()).collect::<Vec<_>>();
    let from_bag = read_scans_any(&bag, "/scan").unwrap();
    let direct = read_laser_scans(&bag, "/scan").unwrap();
    let streamed: Vec<_> = idtrack_io::scans_any(&bag, "/scan")
        .unwrap()
        .map(|m| m.unwrap())
        .collect();
    assert_eq!(streamed.len(), 1265);
    assert!(streamed
        .iter()
        .enumerate()
        .all(|(i, m)| m.index == i as u64 && m.header.frame_id == "laser"));
    assert_eq!(from_bag.len(), 1265);
    assert!(from_bag
        .iter()
        .zip(&direct)
        .all(|(a, b)| bits(a) == bits(b) && a.stamp == b.stamp));

    // Re-record the bag's scans (with commands in between) and read them back through MCAP.
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("demo.bag"); // the name lies; the magic bytes decide
    let mut w = RunWriter::create(&p).unwrap();
    for s in &from_bag {
        w.write_sensor(&SensorMessage::Scan(s.clone())).unwrap();
        w.write(&RunMessage::Command {
            stamp: s.stamp,
            twist: Twist::ZERO,
        })
        .unwrap();
    }
    w.finish().unwrap();
    assert_eq!(file_kind(&p).unwrap(), FileKind::Mcap);
    let back = read_scans_any(&p, "/scan").unwrap();
    assert_eq!(back.len(), from_bag.len());
    for (a, b) in from_bag.iter().zip(&back) {
        assert_eq!(bits(a), bits(b));
        assert_eq!(
            (a.stamp, a.angle_min, a.angle_increment),
            (b.stamp, b.angle_min, b.angle_increment)
        );
    }
    let topics = list_topics_any(&p).unwrap();
    assert_eq!(
        topics.iter().find(|t| t.topic == "/scan").unwrap().count,
        1265
    );
}

#[test]
fn unknown_files_are_named() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("scans.csv");
    std::fs::write(&p, "stamp,range\n").unwrap();
    let e = read_scans_any(&p, "/scan").unwrap_err().to_string();
    assert!(e.contains("scans.csv") && e.contains("neither"), "{e}");
    // An idtrack recording without scans on the topic.
    let q = dir.path().join("empty.mcap");
    let mut w = RunWriter::create(&q).unwrap();
    w.write(&RunMessage::Command {
        stamp: Stamp::ZERO,
        twist: Twist::ZERO,
    })
    .unwrap();
    w.finish().unwrap();
    assert!(read_scans_any(&q, "/scan").unwrap().is_empty());
    assert!(read_scans_any(&q, "/cmd_vel").is_err());
    let _ = Frame::Laser;
}
