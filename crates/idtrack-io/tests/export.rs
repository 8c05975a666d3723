//! Export of a run as a ROS1 bag and as rosbag2 MCAP, read back with the crate's own readers;
//! and `tf2_msgs/TFMessage` that does not decode, skipped and counted.

use idtrack_core::{
    CameraInfo, DepthData, DepthImage, Frame, GroundTruthFrame, LaserScan, Odometry, Pose2D,
    RgbImage, RunMessage, SensorMessage, SensorMount, Stamp, Twist,
};
use idtrack_io::{
    export_run, for_each_message, Bag, BagWriter, ExportOptions, IoError, Ros2McapWriter,
    RunWriter, StreamKind, StreamSpec,
};
use std::path::Path;

fn t(ms: i64) -> Stamp {
    Stamp::from_nanos(1_000_000_000 + ms * 1_000_000 + 3)
}

fn scan(ms: i64, k: usize) -> LaserScan {
    LaserScan {
        stamp: t(ms),
        frame: Frame::Laser,
        frame_id: "laser".into(),
        angle_min: -2.35,
        angle_increment: 0.0087,
        time_increment: 1e-5,
        scan_time: 1.0 / 12.0,
        range_min: 0.1,
        range_max: 25.0,
        ranges: (0..540)
            .map(|i| match (i + k) % 97 {
                0 => f32::NAN,
                1 => f32::INFINITY,
                j => j as f32 * 0.0371,
            })
            .collect(),
        intensities: vec![],
    }
}

fn odom(ms: i64) -> Odometry {
    let s = ms as f64 / 1000.0;
    Odometry {
        stamp: t(ms),
        odom: Pose2D::new(0.3 * s, -0.1 * s * s, 0.7 * s - 3.0),
        twist: Twist::new(0.3, 0.7),
    }
}

/// A small run: mounts, 10 scans, odometry at twice the scan rate, ground truth, one camera frame.
fn make_run(path: &Path) -> (Vec<LaserScan>, Vec<Odometry>, Vec<GroundTruthFrame>) {
    let mut w = RunWriter::create(path).unwrap();
    let laser = SensorMount {
        x: 0.2,
        y: 0.0,
        z: 0.3,
        yaw: 0.1,
        pitch: 0.0,
    };
    let camera = SensorMount {
        x: 0.1,
        y: 0.05,
        z: 1.2,
        yaw: 0.0,
        pitch: 0.2,
    };
    w.write_mounts(t(0), &laser, &camera).unwrap();
    let (mut scans, mut odoms, mut gts) = (vec![], vec![], vec![]);
    let info = CameraInfo::d435_640x480();
    w.write(&SensorMessage::CameraInfo { stamp: t(0), info }.into())
        .unwrap();
    for i in 0..20i64 {
        let o = odom(i * 40);
        w.write(&SensorMessage::Odometry(o).into()).unwrap();
        odoms.push(o);
        let g = GroundTruthFrame {
            stamp: t(i * 40),
            robot: Pose2D::new(i as f64, 0.5, 0.25),
            people: vec![],
        };
        w.write(&RunMessage::GroundTruth(g.clone())).unwrap();
        gts.push(g);
        if i % 2 == 1 {
            let s = scan(i * 40, i as usize);
            w.write(&SensorMessage::Scan(s.clone()).into()).unwrap();
            scans.push(s);
        }
        if i == 4 {
            let rgb = RgbImage {
                stamp: t(i * 40),
                width: 4,
                height: 2,
                data: (0..24).collect(),
            };
            w.write(&SensorMessage::Rgb(rgb).into()).unwrap();
            let d = DepthImage {
                stamp: t(i * 40),
                width: 4,
                height: 2,
                data: DepthData::U16Mm((0..8).map(|v| v * 100).collect()),
            };
            w.write(&SensorMessage::Depth(d).into()).unwrap();
        }
    }
    w.finish().unwrap();
    (scans, odoms, gts)
}

fn specs() -> Vec<StreamSpec> {
    vec![
        StreamSpec::required(StreamKind::TfStatic, "/tf_static"),
        StreamSpec::required(StreamKind::Scan, "/scan"),
        StreamSpec::required(StreamKind::Odometry, "/odom"),
        StreamSpec::required(StreamKind::Tf, "/tf"),
        StreamSpec::optional(StreamKind::Rgb, "/camera/color/image_raw"),
        StreamSpec::optional(
            StreamKind::Depth,
            "/camera/aligned_depth_to_color/image_raw",
        ),
        StreamSpec::optional(StreamKind::CameraInfo, "/camera/color/camera_info"),
    ]
}

fn read(path: &Path) -> (Vec<SensorMessage>, idtrack_io::ReadSummary) {
    let mut out = vec![];
    let summary = for_each_message(path, &specs(), |m| -> Result<(), IoError> {
        if let RunMessage::Sensor(s) = m {
            out.push(s);
        }
        Ok(())
    })
    .unwrap();
    (out, summary)
}

fn bits(v: &[f32]) -> Vec<u32> {
    v.iter().map(|x| x.to_bits()).collect()
}

#[test]
fn a_run_exported_both_ways_reads_back_as_recorded() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run.mcap");
    let (scans, odoms, _) = make_run(&run);
    let opts = ExportOptions {
        bag: Some(dir.path().join("out.bag")),
        ros2_mcap: Some(dir.path().join("out.mcap")),
        images: true,
    };
    let mut last = 0;
    let summary = export_run(&run, &opts, |n| last = n).unwrap();
    assert!(last > 40, "progress reached {last}");
    let count = |topic: &str| {
        summary
            .topics
            .iter()
            .find(|t| t.topic == topic)
            .map(|t| t.messages)
    };
    assert_eq!(count("/scan"), Some(10));
    assert_eq!(count("/odom"), Some(20));
    assert_eq!(count("/tf"), Some(20));
    assert_eq!(count("/tf_static"), Some(1));
    assert_eq!(count("/ground_truth"), Some(20));
    assert_eq!(count("/camera/color/image_raw"), Some(1));
    for out in [opts.bag.as_ref().unwrap(), opts.ros2_mcap.as_ref().unwrap()] {
        let (msgs, s) = read(out);
        assert!(!s.idtrack_run, "{}", out.display());
        assert_eq!((s.skipped, s.missing.len()), (0, 0), "{}", out.display());
        let mut got_scans = vec![];
        let mut got_odom = vec![];
        let mut tf = vec![];
        let mut tf_static = vec![];
        let mut rgb = 0;
        for m in msgs {
            match m {
                SensorMessage::Scan(s) => got_scans.push(s),
                SensorMessage::Odometry(o) => got_odom.push(o),
                SensorMessage::Transforms {
                    transforms,
                    is_static,
                    stamp,
                } => {
                    assert_eq!(stamp, transforms[0].stamp);
                    if is_static {
                        tf_static.extend(transforms)
                    } else {
                        tf.extend(transforms)
                    }
                }
                SensorMessage::Rgb(img) => {
                    assert_eq!(img.data, (0..24).collect::<Vec<u8>>());
                    rgb += 1;
                }
                _ => {}
            }
        }
        assert_eq!(rgb, 1);
        assert_eq!(got_scans.len(), scans.len());
        for (a, b) in got_scans.iter().zip(&scans) {
            assert_eq!(a.stamp, b.stamp);
            assert_eq!(a.frame_id, "laser");
            assert_eq!(bits(&a.ranges), bits(&b.ranges));
            assert_eq!(
                (a.angle_min, a.angle_increment, a.range_max),
                (b.angle_min, b.angle_increment, b.range_max)
            );
            assert_eq!(
                (a.time_increment, a.scan_time),
                (b.time_increment, b.scan_time)
            );
        }
        assert_eq!(got_odom.len(), odoms.len());
        for (a, b) in got_odom.iter().zip(&odoms) {
            assert_eq!((a.stamp, a.odom.x, a.odom.y), (b.stamp, b.odom.x, b.odom.y));
            let dth = (a.odom.theta - b.odom.theta + std::f64::consts::PI)
                .rem_euclid(std::f64::consts::TAU)
                - std::f64::consts::PI;
            assert!(dth.abs() < 1e-12, "{} vs {}", a.odom.theta, b.odom.theta);
            assert_eq!(a.twist, b.twist);
        }
        assert_eq!(tf.len(), odoms.len());
        for (a, o) in tf.iter().zip(&odoms) {
            assert_eq!((a.parent.as_str(), a.child.as_str()), ("odom", "base_link"));
            assert_eq!(a.stamp, o.stamp);
            let want = o.odom.iso3();
            assert!((a.transform.translation.vector - want.translation.vector).norm() < 1e-12);
            assert!(a.transform.rotation.angle_to(&want.rotation) < 1e-12);
        }
        let children: Vec<&str> = tf_static.iter().map(|t| t.child.as_str()).collect();
        assert_eq!(children, ["laser", "camera_color_optical_frame"]);
        let laser = &tf_static[0].transform;
        assert!((laser.translation.vector.x - 0.2).abs() < 1e-12);
        assert!((laser.rotation.euler_angles().2 - 0.1).abs() < 1e-12);
    }
    // The bag's connections hold the definitions and the ROS MD5 sums.
    let bag = Bag::open(opts.bag.as_ref().unwrap()).unwrap();
    let def = bag.definition("/scan").unwrap();
    assert!(def.starts_with("Header header\nfloat32 angle_min"), "{def}");
    let types: Vec<(String, u64)> = bag
        .topics()
        .into_iter()
        .map(|t| (format!("{} {}", t.topic, t.msg_type), t.count))
        .collect();
    assert!(
        types.contains(&("/ground_truth std_msgs/String".into(), 20)),
        "{types:?}"
    );
}

#[test]
fn ground_truth_is_the_runs_json_and_outputs_are_owner_only() {
    use std::os::unix::fs::PermissionsExt;
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run.mcap");
    let (_, _, gts) = make_run(&run);
    let bag = dir.path().join("gt.bag");
    let opts = ExportOptions {
        bag: Some(bag.clone()),
        ..Default::default()
    };
    let s = export_run(&run, &opts, |_| {}).unwrap();
    assert!(!s.topics.iter().any(|t| t.topic.starts_with("/camera")));
    let mode = std::fs::metadata(&bag).unwrap().permissions().mode();
    assert_eq!(mode & 0o777, 0o600);
    let b = Bag::open(&bag).unwrap();
    let mut got = vec![];
    for m in b
        .messages("/ground_truth", "std_msgs/String", |d| {
            let n = u32::from_le_bytes(d[..4].try_into().unwrap()) as usize;
            let h = idtrack_io::ros1::Ros1Header {
                seq: 0,
                stamp: Stamp::ZERO,
                frame_id: String::new(),
            };
            Ok((h, String::from_utf8(d[4..4 + n].to_vec()).unwrap()))
        })
        .unwrap()
    {
        let m = m.unwrap();
        got.push((m.record_time, m.value));
    }
    assert_eq!(got.len(), gts.len());
    for ((time, json), g) in got.iter().zip(&gts) {
        assert_eq!(*time, g.stamp);
        assert_eq!(json, &serde_json::to_string(g).unwrap());
    }
    // No leftover temporary files.
    let names: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(!names.iter().any(|n| n.ends_with(".partial")), "{names:?}");
}

#[test]
fn exporting_a_foreign_file_is_refused_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run.mcap");
    make_run(&run);
    let mcap = dir.path().join("ros2.mcap");
    let opts = ExportOptions {
        ros2_mcap: Some(mcap.clone()),
        ..Default::default()
    };
    export_run(&run, &opts, |_| {}).unwrap();
    let again = ExportOptions {
        bag: Some(dir.path().join("x.bag")),
        ..Default::default()
    };
    let e = export_run(&mcap, &again, |_| {}).unwrap_err().to_string();
    assert!(
        e.contains("ros2.mcap") && e.contains("not an idtrack run"),
        "{e}"
    );
    assert!(!dir.path().join("x.bag").exists());
}

/// A TFMessage with `n` transforms declared and `body` after the count.
fn tf_message(n: u32, body: &[u8], cdr: bool) -> Vec<u8> {
    let mut b = if cdr { vec![0, 1, 0, 0] } else { vec![] };
    b.extend_from_slice(&n.to_le_bytes());
    b.extend_from_slice(body);
    b
}

/// Crafted TF messages after a good one, in a bag and in a rosbag2 MCAP file: the bad one is
/// skipped and counted, naming the topic, message and field; each names its field when decoded.
#[test]
fn crafted_tf_messages_are_skipped_and_counted() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run.mcap");
    make_run(&run);
    let good_export = ExportOptions {
        bag: Some(dir.path().join("good.bag")),
        ros2_mcap: Some(dir.path().join("good.mcap")),
        images: false,
    };
    export_run(&run, &good_export, |_| {}).unwrap();
    // A good ROS1 message from the export, and the same transform in CDR, laid out by hand.
    let bag = Bag::open(dir.path().join("good.bag")).unwrap();
    let good_ros1 = bag
        .messages("/tf", "tf2_msgs/TFMessage", |d| {
            let h = idtrack_io::ros1::Ros1Header {
                seq: 0,
                stamp: Stamp::ZERO,
                frame_id: String::new(),
            };
            Ok((h, d.to_vec()))
        })
        .unwrap()
        .next()
        .unwrap()
        .unwrap()
        .value;
    let good_cdr = idtrack_io::tf_msgs::decode_tf_ros1(&good_ros1).unwrap();
    let mut cdr_good = vec![0u8, 1, 0, 0];
    cdr_good.extend_from_slice(&1u32.to_le_bytes());
    let t = &good_cdr[0];
    let ns = t.stamp.nanos();
    cdr_good.extend_from_slice(&((ns / 1_000_000_000) as u32).to_le_bytes());
    cdr_good.extend_from_slice(&((ns % 1_000_000_000) as u32).to_le_bytes());
    for s in [t.parent.as_str(), t.child.as_str()] {
        while (cdr_good.len() - 4) % 4 != 0 {
            cdr_good.push(0);
        }
        cdr_good.extend_from_slice(&(s.len() as u32 + 1).to_le_bytes());
        cdr_good.extend_from_slice(s.as_bytes());
        cdr_good.push(0);
    }
    let v = t.transform.translation.vector;
    let q = t.transform.rotation.coords;
    for x in [v.x, v.y, v.z, q.x, q.y, q.z, q.w] {
        while (cdr_good.len() - 4) % 8 != 0 {
            cdr_good.push(0);
        }
        cdr_good.extend_from_slice(&x.to_le_bytes());
    }
    assert_eq!(
        idtrack_io::tf_msgs::decode_tf_cdr(&cdr_good).unwrap(),
        good_cdr
    );
    for cdr in [false, true] {
        let good = if cdr {
            cdr_good.clone()
        } else {
            good_ros1.clone()
        };
        let nan = {
            let mut b = good.clone();
            let at = b.len() - 8;
            b[at..].copy_from_slice(&f64::NAN.to_le_bytes());
            b
        };
        let zero_q = {
            let mut b = good.clone();
            let at = b.len() - 32;
            b[at..].fill(0);
            b
        };
        let bad: [(Vec<u8>, &str); 5] = [
            (tf_message(u32::MAX, &[0; 16], cdr), "transforms"),
            (
                tf_message(1_000_000, &good[if cdr { 8 } else { 4 }..], cdr),
                "transforms",
            ),
            (
                good[..good.len() - 5].to_vec(),
                "transforms[0].transform.rotation.w",
            ),
            (nan, "transforms[0].transform.rotation.w"),
            (zero_q, "transforms[0].transform.rotation"),
        ];
        let path = dir
            .path()
            .join(if cdr { "crafted.mcap" } else { "crafted.bag" });
        let mut stamps = vec![];
        let mut msgs = vec![(good.clone(), 1u32)];
        for (i, (b, _)) in bad.iter().enumerate() {
            msgs.push((b.clone(), 2 + i as u32));
        }
        msgs.push((good.clone(), 10));
        if cdr {
            let mut w = Ros2McapWriter::create(&path).unwrap();
            let ch = w.add_channel("/tf", "tf2_msgs/TFMessage").unwrap();
            for (b, s) in &msgs {
                w.write(ch, *s as u64 * 1_000_000_000, b).unwrap();
                stamps.push(*s);
            }
            w.finish().unwrap();
        } else {
            let mut w = BagWriter::create(&path).unwrap();
            let c = w
                .add_connection("/tf", "tf2_msgs/TFMessage", false)
                .unwrap();
            for (b, s) in &msgs {
                w.write(c, (*s, 0), b).unwrap();
                stamps.push(*s);
            }
            w.finish().unwrap();
        }
        let mut n = 0;
        let mut errors = vec![];
        let spec = [StreamSpec::required(StreamKind::Tf, "/tf")];
        let s = for_each_message(&path, &spec, |m| -> Result<(), IoError> {
            if let RunMessage::Sensor(SensorMessage::Transforms { transforms, .. }) = m {
                assert_eq!(transforms.len(), 1);
                n += 1;
            }
            Ok(())
        })
        .unwrap();
        if let Some(e) = &s.first_skipped {
            errors.push(e.clone());
        }
        let first = &errors[0];
        assert!(
            first.contains("/tf") && first.contains("message 1") && first.contains(bad[0].1),
            "{first}"
        );
        // Each bad message is skipped and counted, and the stream goes on: both good messages,
        // before and after the bad ones, come through (no silent loss of the rest of a topic).
        assert_eq!((s.skipped, n), (5, 2), "{s:?}");
        // Each crafted message alone names its field.
        for (b, field) in &bad {
            let e = if cdr {
                idtrack_io::tf_msgs::decode_tf_cdr(b)
            } else {
                idtrack_io::tf_msgs::decode_tf_ros1(b)
            }
            .unwrap_err();
            assert_eq!(e.field, *field, "{e}");
        }
    }
}
