//! Recording and replay of runs: lossless round trip, determinism, and bad files.

use idtrack_core::{
    CameraInfo, DepthData, DepthImage, Frame, GroundTruthFrame, GroundTruthPerson, LaserScan,
    Odometry, Pose2D, RgbImage, RunMessage, SensorMessage, Stamp, Twist,
};
use idtrack_io::{topics, IoError, RunReader, RunWriter, RunWriterOptions};
use std::path::Path;

fn scan(stamp: Stamp, ranges: Vec<f32>, intensities: Vec<f32>) -> RunMessage {
    RunMessage::Sensor(SensorMessage::Scan(LaserScan {
        stamp,
        frame: Frame::Laser,
        frame_id: "laser".into(),
        angle_min: -std::f32::consts::PI,
        angle_increment: 0.225f32.to_radians(),
        time_increment: 1.0 / (12.0 * 1600.0),
        scan_time: 1.0 / 12.0,
        range_min: 0.2,
        range_max: 25.0,
        ranges,
        intensities,
    }))
}

/// Deterministic pseudo-random bytes (no RNG dependency).
fn bytes(n: usize, seed: u64) -> Vec<u8> {
    let mut x = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    (0..n)
        .map(|_| {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 24) as u8
        })
        .collect()
}

fn person(id: u32, name: &str, x: f64) -> GroundTruthPerson {
    GroundTruthPerson {
        id,
        name: name.into(),
        x,
        y: -1.0 / 3.0,
        z: 1.7,
        body_yaw: std::f64::consts::PI,
        head_yaw: -0.0,
        visible_to_laser: true,
        visible_to_camera: id.is_multiple_of(2),
        face_visible: false,
    }
}

/// A short run with every message kind and awkward values.
fn synthetic_run() -> Vec<RunMessage> {
    let t = |ms: i64| Stamp::from_nanos(1_000_000_000 + ms * 1_000_000 + 7);
    let (w, h) = (64u32, 48u32);
    let info = CameraInfo::d435_640x480();
    let odd_nan = f32::from_bits(0x7fc0_0001);
    let mut v = vec![
        SensorMessage::CameraInfo { stamp: t(0), info }.into(),
        SensorMessage::Odometry(Odometry {
            stamp: t(0),
            odom: Pose2D::new(-0.0, 123456.789, 3.0),
            twist: Twist::new(1.2, -5.0e-7),
        })
        .into(),
        scan(
            t(0),
            vec![
                1.0,
                f32::NAN,
                odd_nan,
                f32::INFINITY,
                f32::NEG_INFINITY,
                0.0,
                -0.0,
                25.5,
                f32::MIN_POSITIVE,
            ],
            vec![],
        ),
        RunMessage::GroundTruth(GroundTruthFrame {
            stamp: t(0),
            robot: Pose2D::new(0.3, 0.0, 0.0),
            people: vec![
                person(0, "Barack Obama", 2.0),
                person(1, "Zoë \"Q\" Ünïcode", 1e-17),
            ],
        }),
        RunMessage::Sensor(SensorMessage::Rgb(RgbImage {
            stamp: t(33),
            width: w,
            height: h,
            data: bytes((w * h * 3) as usize, 1),
        })),
        RunMessage::Sensor(SensorMessage::Depth(DepthImage {
            stamp: t(33),
            width: w,
            height: h,
            data: DepthData::U16Mm(
                bytes((w * h * 2) as usize, 2)
                    .chunks(2)
                    .map(|c| u16::from_le_bytes([c[0], c[1]]))
                    .collect(),
            ),
        })),
        RunMessage::Command {
            stamp: t(50),
            twist: Twist::new(0.25, -0.1),
        },
        scan(
            t(83),
            vec![2.0; 1600],
            (0..1600).map(|i| i as f32).collect(),
        ),
        RunMessage::Sensor(SensorMessage::Depth(DepthImage {
            stamp: t(66),
            width: 3,
            height: 2,
            data: DepthData::F32(vec![1.5, f32::NAN, 0.0, f32::INFINITY, 7.999, odd_nan]),
        })),
        RunMessage::GroundTruth(GroundTruthFrame {
            stamp: t(83),
            robot: Pose2D::default(),
            people: vec![],
        }),
    ];
    // Two messages with the same stamp as others: order among equals must be kept.
    v.push(RunMessage::Command {
        stamp: t(83),
        twist: Twist::ZERO,
    });
    v
}

/// Equality that treats floats by their bits (NaN payloads, -0.0).
fn same(a: &RunMessage, b: &RunMessage) -> bool {
    match (a, b) {
        (RunMessage::Sensor(x), RunMessage::Sensor(y)) => same_sensor(x, y),
        (RunMessage::GroundTruth(x), RunMessage::GroundTruth(y)) => {
            x == y
                && x.people
                    .iter()
                    .zip(&y.people)
                    .all(|(p, q)| p.head_yaw.to_bits() == q.head_yaw.to_bits())
        }
        _ => a == b,
    }
}

fn same_sensor(a: &SensorMessage, b: &SensorMessage) -> bool {
    let bits32 = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    match (a, b) {
        (SensorMessage::Scan(x), SensorMessage::Scan(y)) => {
            bits32(&x.ranges) == bits32(&y.ranges)
                && bits32(&x.intensities) == bits32(&y.intensities)
                && LaserScan {
                    ranges: vec![],
                    intensities: vec![],
                    ..x.clone()
                } == LaserScan {
                    ranges: vec![],
                    intensities: vec![],
                    ..y.clone()
                }
        }
        (SensorMessage::Depth(x), SensorMessage::Depth(y)) => match (&x.data, &y.data) {
            (DepthData::F32(p), DepthData::F32(q)) => {
                bits32(p) == bits32(q)
                    && (x.stamp, x.width, x.height) == (y.stamp, y.width, y.height)
            }
            _ => a == b,
        },
        (SensorMessage::Odometry(x), SensorMessage::Odometry(y)) => {
            let f = |r: &Odometry| r.values().map(f64::to_bits);
            x.stamp == y.stamp && f(x) == f(y)
        }
        _ => a == b,
    }
}

fn write(path: &Path, msgs: &[RunMessage], opts: RunWriterOptions) {
    let mut w = RunWriter::create_with(path, opts).unwrap();
    for m in msgs {
        w.write(m).unwrap();
    }
    let s = w.finish().unwrap();
    assert_eq!(s.bytes, std::fs::metadata(path).unwrap().len());
}

#[test]
fn round_trip_is_lossless_and_in_log_time_order() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("run.mcap");
    let msgs = synthetic_run();
    write(&p, &msgs, RunWriterOptions::default());
    let back = RunReader::read_all(&p).unwrap();
    // Expected: stable sort by stamp (the depth at 66 ms was written after the scan at 83 ms).
    let mut expected = msgs.clone();
    expected.sort_by_key(|m| m.stamp());
    assert_eq!(back.len(), expected.len());
    for (i, (a, b)) in expected.iter().zip(&back).enumerate() {
        assert!(same(a, b), "message {i} differs:\n{a:?}\n{b:?}");
    }
    let r = RunReader::open(&p).unwrap();
    assert!(r.is_idtrack_run());
    let topics = r.topics();
    let find = |t: &str| topics.iter().find(|x| x.topic == t).unwrap();
    assert_eq!(find(topics::SCAN).count, 2);
    assert_eq!(find(topics::SCAN).msg_type, "sensor_msgs/LaserScan");
    assert_eq!(find(topics::DEPTH).count, 2);
    assert_eq!(find(topics::ODOM).count, 1);
    assert_eq!(
        find(topics::GROUND_TRUTH).msg_type,
        "idtrack/GroundTruthFrame"
    );
}

#[test]
fn every_compression_round_trips() {
    let dir = tempfile::tempdir().unwrap();
    let msgs = synthetic_run();
    for c in [
        idtrack_io::ChunkCompression::None,
        idtrack_io::ChunkCompression::Lz4,
        idtrack_io::ChunkCompression::Zstd { level: 9 },
    ] {
        let p = dir.path().join("c.mcap");
        // Tiny chunks: many chunks, messages spanning chunk boundaries.
        write(
            &p,
            &msgs,
            RunWriterOptions {
                compression: c,
                chunk_size: 1000,
                ..Default::default()
            },
        );
        let back = RunReader::read_all(&p).unwrap();
        let mut expected = msgs.clone();
        expected.sort_by_key(|m| m.stamp());
        assert!(expected.iter().zip(&back).all(|(a, b)| same(a, b)), "{c:?}");
        assert_eq!(back.len(), expected.len());
    }
}

#[test]
fn same_messages_give_same_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let msgs = synthetic_run();
    let a = dir.path().join("a.mcap");
    let b = dir.path().join("b.mcap");
    let c = dir.path().join("c.mcap");
    write(&a, &msgs, RunWriterOptions::default());
    write(&b, &msgs, RunWriterOptions::default());
    let fa = std::fs::read(&a).unwrap();
    assert!(
        fa == std::fs::read(&b).unwrap(),
        "same options, different bytes"
    );
    // The zstd thread count (>= 1) does not change the bytes, so files match across machines.
    // Full-size frames so that zstd splits chunks into several jobs.
    let frames: Vec<RunMessage> = (0..8)
        .map(|k| {
            let data = (0..640 * 480 * 3)
                .map(|i| ((i / 7 + k * 13) % 200) as u8)
                .collect();
            SensorMessage::Rgb(RgbImage {
                stamp: Stamp::from_nanos(k as i64),
                width: 640,
                height: 480,
                data,
            })
            .into()
        })
        .collect();
    let files: Vec<Vec<u8>> = [1, 3]
        .into_iter()
        .map(|t| {
            write(
                &c,
                &frames,
                RunWriterOptions {
                    compression_threads: t,
                    ..Default::default()
                },
            );
            std::fs::read(&c).unwrap()
        })
        .collect();
    assert!(files[0] == files[1], "3 zstd threads differ from 1");
}

#[test]
fn truncated_or_corrupt_recordings_are_errors() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("good.mcap");
    write(
        &p,
        &synthetic_run(),
        RunWriterOptions {
            chunk_size: 4000,
            ..Default::default()
        },
    );
    let full = std::fs::read(&p).unwrap();
    let q = dir.path().join("broken_run.mcap");
    let read = |q: &Path| -> Result<usize, IoError> { Ok(RunReader::read_all(q)?.len()) };
    for n in [0, 5, 100, full.len() / 2, full.len() - 30, full.len() - 1] {
        std::fs::write(&q, &full[..n]).unwrap();
        let e = read(&q).expect_err("truncated file must fail").to_string();
        assert!(e.contains("broken_run.mcap"), "{e}");
    }
    std::fs::write(&q, &full[..full.len() / 2]).unwrap();
    let e = read(&q).unwrap_err().to_string();
    assert!(e.contains("truncated"), "{e}");
    // Flipped bytes anywhere: an error or a result, never a panic.
    let mut errors = 0;
    for k in 1..80 {
        let mut b = full.clone();
        let at = full.len() * k / 80;
        for x in &mut b[at..(at + 8).min(full.len())] {
            *x ^= 0x5A;
        }
        std::fs::write(&q, &b).unwrap();
        if let Err(e) = read(&q) {
            errors += 1;
            assert!(e.to_string().contains("broken_run.mcap"), "{e}");
        }
    }
    // CRCs cover the data and summary sections, so every corruption is caught.
    assert_eq!(errors, 79, "only {errors} of 79 corruptions detected");
    // Not an MCAP at all.
    std::fs::write(&q, b"#ROSBAG V2.0\n").unwrap();
    assert!(read(&q).unwrap_err().to_string().contains("not an MCAP"));
}

#[test]
fn unrecordable_messages_are_refused_with_reason() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("r.mcap");
    let mut w = RunWriter::create(&p).unwrap();
    let e = w
        .write(&RunMessage::Command {
            stamp: Stamp::from_nanos(-5),
            twist: Twist::ZERO,
        })
        .unwrap_err();
    assert!(
        e.to_string().contains("r.mcap") && e.to_string().contains("stamp"),
        "{e}"
    );
    let mut gt = GroundTruthFrame {
        stamp: Stamp::ZERO,
        robot: Pose2D::default(),
        people: vec![person(0, "a", 1.0)],
    };
    gt.people[0].z = f64::NAN;
    let e = w
        .write(&RunMessage::GroundTruth(gt))
        .unwrap_err()
        .to_string();
    assert!(e.contains("people[0].z"), "{e}");
    let e = w
        .write_sensor(&SensorMessage::Rgb(RgbImage {
            stamp: Stamp::ZERO,
            width: 4,
            height: 4,
            data: vec![0; 10],
        }))
        .unwrap_err()
        .to_string();
    assert!(e.contains("data") && e.contains("48"), "{e}");
    w.write(&scan(Stamp::ZERO, vec![1.0], vec![])).unwrap();
    w.finish().unwrap();
    // The refused messages left no trace; the good one is there.
    assert_eq!(RunReader::read_all(&p).unwrap().len(), 1);
}

#[test]
fn full_size_frames_round_trip() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("big.mcap");
    let (w, h) = (640, 480);
    let msgs: Vec<RunMessage> = vec![
        SensorMessage::Rgb(RgbImage {
            stamp: Stamp::ZERO,
            width: w,
            height: h,
            data: bytes((w * h * 3) as usize, 9),
        })
        .into(),
        SensorMessage::Depth(DepthImage {
            stamp: Stamp::ZERO,
            width: w,
            height: h,
            data: DepthData::F32((0..w * h).map(|i| i as f32 * 0.001).collect()),
        })
        .into(),
    ];
    write(&p, &msgs, RunWriterOptions::default());
    assert_eq!(RunReader::read_all(&p).unwrap(), msgs);
}

#[test]
fn json_schemas_describe_the_serialised_fields() {
    // Keys of the schema's "properties" must equal the keys serde writes, recursively, so the
    // documented schema cannot drift from the data.
    fn check(schema: &serde_json::Value, value: &serde_json::Value, at: &str) {
        match value {
            serde_json::Value::Object(m) => {
                let props = schema["properties"]
                    .as_object()
                    .unwrap_or_else(|| panic!("{at}: no properties"));
                let mut a: Vec<_> = props.keys().cloned().collect();
                let mut b: Vec<_> = m.keys().cloned().collect();
                a.sort();
                b.sort();
                assert_eq!(a, b, "{at}");
                let req: Vec<_> = schema["required"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|v| v.as_str().unwrap().to_string())
                    .collect();
                assert_eq!(req.len(), b.len(), "{at}: all fields required");
                for (k, v) in m {
                    check(&props[k], v, &format!("{at}.{k}"));
                }
            }
            serde_json::Value::Array(items) => {
                for v in items {
                    check(&schema["items"], v, &format!("{at}[]"));
                }
            }
            serde_json::Value::Number(n) => {
                let t = schema["type"].as_str().unwrap();
                assert!(
                    t == "number" || (t == "integer" && !n.is_f64()),
                    "{at}: {t} vs {n}"
                );
            }
            serde_json::Value::String(_) => assert_eq!(schema["type"], "string", "{at}"),
            serde_json::Value::Bool(_) => assert_eq!(schema["type"], "boolean", "{at}"),
            serde_json::Value::Null => panic!("{at}: null"),
        }
    }
    for m in synthetic_run() {
        match m {
            RunMessage::Sensor(SensorMessage::Odometry(r)) => check(
                &idtrack_io::run::robot_state_schema(),
                &serde_json::to_value(r).unwrap(),
                "robot",
            ),
            RunMessage::GroundTruth(g) => check(
                &idtrack_io::run::ground_truth_schema(),
                &serde_json::to_value(g).unwrap(),
                "gt",
            ),
            _ => {}
        }
    }
}

#[test]
fn write_errors_surface_with_the_file_name() {
    // /dev/full accepts the open and fails every write with "no space left on device".
    let p = Path::new("/dev/full");
    if !p.exists() {
        return;
    }
    let img = RunMessage::Sensor(SensorMessage::Rgb(RgbImage::new(Stamp::ZERO, 320, 240)));
    // The failure may show at create, at a write or at finish, depending on buffering.
    let run = || -> Result<(), IoError> {
        let mut w = RunWriter::create(p)?;
        for _ in 0..200 {
            w.write(&img)?;
        }
        w.finish()?;
        Ok(())
    };
    let e = run().unwrap_err().to_string();
    assert!(
        e.contains("/dev/full") && e.to_lowercase().contains("space"),
        "{e}"
    );
}

#[test]
fn a_recording_replaces_the_old_file_only_when_complete() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("run.mcap");
    let msgs = synthetic_run();
    write(&p, &msgs[..3], RunWriterOptions::default());
    let old = std::fs::read(&p).unwrap();
    let mut w = RunWriter::create(&p).unwrap();
    for m in &msgs {
        w.write(m).unwrap();
    }
    // Mid-recording (where Ctrl-C or a crash would stop it) the old recording is untouched.
    assert_eq!(std::fs::read(&p).unwrap(), old);
    w.finish().unwrap();
    assert_eq!(RunReader::read_all(&p).unwrap().len(), msgs.len());
    // Nothing is left beside it.
    let names: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, ["run.mcap"]);
}
