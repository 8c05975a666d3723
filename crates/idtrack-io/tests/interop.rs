//! Reads our recordings with Foxglove's reference MCAP reader (Python `mcap` +
//! `mcap-ros1-support`), which decodes ROS1 channels from the schema text in the file as Foxglove
//! does, and validates JSON channels against their stored JSON Schema. Needs
//! `pip install mcap mcap-ros1-support jsonschema` (scripts/test.sh does); skipped outside CI when
//! they are missing, a failure in CI.

use idtrack_core::{
    CameraInfo, DepthData, DepthImage, Frame, GroundTruthFrame, GroundTruthPerson, LaserScan,
    Odometry, Pose2D, RgbImage, RunMessage, SensorMessage, SensorMount, Stamp, Twist,
};
use idtrack_io::RunWriter;
use serde_json::json;
use std::process::Command;

fn python_has_mcap() -> bool {
    Command::new("python3")
        .args(["-c", "import mcap, mcap_ros1, jsonschema"])
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false)
}

#[test]
fn reference_reader_decodes_our_recording() {
    if !python_has_mcap() {
        if std::env::var("CI").map(|v| v == "true").unwrap_or(false) {
            panic!("python3 with mcap, mcap-ros1-support and jsonschema is needed (see scripts/test.sh)");
        }
        eprintln!("skipping: python3 mcap/mcap-ros1-support/jsonschema not installed");
        return;
    }
    let t = |ms: i64| Stamp::from_nanos(1_000_000_000 + ms * 1_000_000 + 3);
    let mut msgs: Vec<RunMessage> = vec![SensorMessage::CameraInfo {
        stamp: t(0),
        info: CameraInfo::d435_640x480(),
    }
    .into()];
    let mut expected = serde_json::Map::new();
    let mut scans = vec![];
    let mut images = vec![];
    let mut depths = vec![];
    let mut cmds = vec![];
    let mut odom = vec![];
    let mut gts = vec![];
    for k in 0..4i64 {
        let ranges: Vec<f32> = (0..720)
            .map(|i| {
                if i == k as usize {
                    f32::INFINITY
                } else {
                    1.0 + i as f32 * 0.01
                }
            })
            .collect();
        let s = LaserScan {
            stamp: t(k * 83),
            frame: Frame::Laser,
            frame_id: String::new(),
            angle_min: -3.1,
            angle_increment: 0.5f32.to_radians(),
            time_increment: 0.0,
            scan_time: 1.0 / 12.0,
            range_min: 0.2,
            range_max: 25.0,
            ranges: ranges.clone(),
            intensities: vec![],
        };
        scans.push(json!({"stamp": s.stamp.nanos(), "angle_min": s.angle_min,
            "ranges": ranges.iter().map(|r| if r.is_finite() { json!(r) } else { serde_json::Value::Null }).collect::<Vec<_>>()}));
        msgs.push(SensorMessage::Scan(s).into());
        let rgb = RgbImage::new(t(k * 33), 32, 24);
        images.push(
            json!({"stamp": rgb.stamp.nanos(), "width": 32, "height": 24, "encoding": "rgb8"}),
        );
        msgs.push(SensorMessage::Rgb(rgb).into());
        let data = if k % 2 == 0 {
            DepthData::U16Mm(vec![1234; 32 * 24])
        } else {
            DepthData::F32(vec![1.5; 32 * 24])
        };
        let enc = if k % 2 == 0 { "16UC1" } else { "32FC1" };
        depths
            .push(json!({"stamp": t(k * 33).nanos(), "width": 32, "height": 24, "encoding": enc}));
        msgs.push(
            SensorMessage::Depth(DepthImage {
                stamp: t(k * 33),
                width: 32,
                height: 24,
                data,
            })
            .into(),
        );
        let tw = Twist::new(0.1 * k as f64, -0.2);
        cmds.push(json!({"linear": tw.linear, "angular": tw.angular}));
        msgs.push(RunMessage::Command {
            stamp: t(k * 20),
            twist: tw,
        });
        let o = Pose2D::new(0.5 * k as f64, 0.25, 2.5 - k as f64);
        odom.push(json!({"x": o.x, "theta": o.theta}));
        msgs.push(
            SensorMessage::Odometry(Odometry {
                stamp: t(k * 20),
                odom: o,
                twist: tw,
            })
            .into(),
        );
        gts.push(json!({}));
        msgs.push(RunMessage::GroundTruth(GroundTruthFrame {
            stamp: t(k * 33),
            robot: o,
            people: vec![GroundTruthPerson {
                id: 0,
                name: "Barack Obama".into(),
                x: 1.0,
                y: 2.0,
                z: 1.7,
                body_yaw: 0.1,
                head_yaw: 0.2,
                visible_to_laser: true,
                visible_to_camera: false,
                face_visible: false,
            }],
        }));
    }
    msgs.sort_by_key(|m| m.stamp());
    let info = CameraInfo::d435_640x480();
    expected.insert("/scan".into(), json!({"messages": scans}));
    expected.insert(
        "/camera/color/image_raw".into(),
        json!({"messages": images}),
    );
    expected.insert(
        "/camera/aligned_depth_to_color/image_raw".into(),
        json!({"messages": depths}),
    );
    expected.insert(
        "/camera/color/camera_info".into(),
        json!({"messages": [{"width": 640, "height": 480, "fx": info.fx, "cy": info.cy}]}),
    );
    expected.insert("/cmd_vel".into(), json!({"messages": cmds}));
    expected.insert("/odom".into(), json!({"messages": odom.clone()}));
    expected.insert("/tf".into(), json!({"messages": odom}));
    let laser = SensorMount {
        x: 0.2,
        y: 0.0,
        z: 0.3,
        yaw: 0.0,
        pitch: 0.0,
    };
    let camera = SensorMount {
        x: 0.1,
        y: 0.0,
        z: 1.2,
        yaw: 0.0,
        pitch: 0.1,
    };
    expected.insert(
        "/tf_static".into(),
        json!({"messages": [{"z": [0.3, 1.2], "camera_pitch": 0.1}]}),
    );
    expected.insert(
        "/robot_state".into(),
        json!({"messages": vec![json!({}); 4]}),
    );
    expected.insert("/ground_truth".into(), json!({"messages": gts}));

    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run.mcap");
    let mut w = RunWriter::create(&run).unwrap();
    w.write_mounts(t(0), &laser, &camera).unwrap();
    for m in &msgs {
        w.write(m).unwrap();
    }
    w.finish().unwrap();
    let exp = dir.path().join("expected.json");
    // 1e309 parses as inf in Python's json module.
    std::fs::write(
        &exp,
        serde_json::to_string(&expected)
            .unwrap()
            .replace("null", "1e309"),
    )
    .unwrap();
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/interop/check_run.py");
    let out = Command::new("python3")
        .arg(script)
        .arg(&run)
        .arg(&exp)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // + 4 /odom copies of the odometry, 4 /tf of the ground truth's robot pose, + 1 /tf_static.
    assert_eq!(stdout.trim(), format!("ok {}", msgs.len() + 9), "{stdout}");
}
