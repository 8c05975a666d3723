//! Valid inputs to start from, made by idtrack's own writers (small: a few messages each, so an
//! execution takes microseconds, not the milliseconds of a real recording).

use idtrack_core::{
    CameraInfo, DepthData, DepthImage, Frame, GroundTruthFrame, GroundTruthPerson, LaserScan,
    Odometry, Pose2D, RgbImage, RunMessage, SensorMessage, SensorMount, Stamp, Twist,
};
use std::path::Path;

fn scan(t: f64, beams: usize) -> LaserScan {
    LaserScan {
        stamp: Stamp::from_secs_f64(t),
        frame: Frame::Laser,
        frame_id: "laser".into(),
        angle_min: -std::f32::consts::PI,
        angle_increment: std::f32::consts::TAU / beams as f32,
        time_increment: 0.0,
        scan_time: 0.1,
        range_min: 0.1,
        range_max: 20.0,
        ranges: (0..beams)
            .map(|i| match i % 17 {
                0 => f32::INFINITY,
                5 => f32::NAN,
                _ => 2.0 + (i as f32 * 0.37).sin(),
            })
            .collect(),
        intensities: vec![],
    }
}

/// The messages of a short run: scans, a small colour and depth image, camera info, odometry,
/// ground truth and a command.
pub fn run_messages() -> Vec<RunMessage> {
    let mut v = Vec::new();
    let info = CameraInfo::from_hfov(8, 6, 69f64.to_radians());
    v.push(RunMessage::Sensor(SensorMessage::CameraInfo {
        stamp: Stamp::from_secs_f64(1.0),
        info,
    }));
    for k in 0..3 {
        let t = 1.0 + 0.1 * k as f64;
        let stamp = Stamp::from_secs_f64(t);
        v.push(RunMessage::Sensor(SensorMessage::Odometry(Odometry {
            stamp,
            odom: Pose2D::new(0.1 * k as f64, 0.0, 0.05 * k as f64),
            twist: Twist::new(0.5, 0.1),
        })));
        v.push(RunMessage::Sensor(SensorMessage::Scan(scan(t, 90))));
        let mut rgb = RgbImage::new(stamp, 8, 6);
        for (i, b) in rgb.data.iter_mut().enumerate() {
            *b = (i * 7) as u8;
        }
        v.push(RunMessage::Sensor(SensorMessage::Rgb(rgb)));
        v.push(RunMessage::Sensor(SensorMessage::Depth(DepthImage {
            stamp,
            width: 8,
            height: 6,
            data: DepthData::U16Mm((0..48).map(|i| 1000 + 10 * i).collect()),
        })));
        v.push(RunMessage::GroundTruth(GroundTruthFrame {
            stamp,
            robot: Pose2D::new(0.1 * k as f64, 0.0, 0.0),
            people: vec![GroundTruthPerson {
                id: 1,
                name: "alice".into(),
                x: 2.0,
                y: 0.5,
                z: 1.6,
                body_yaw: 3.0,
                head_yaw: 3.1,
                visible_to_laser: true,
                visible_to_camera: true,
                face_visible: k == 1,
            }],
        }));
        v.push(RunMessage::Command {
            stamp,
            twist: Twist::new(0.2, 0.0),
        });
    }
    v
}

/// An idtrack run (MCAP, ROS1-encoded channels plus JSON) of [`run_messages`].
pub fn idtrack_run(dir: &Path) -> anyhow::Result<Vec<u8>> {
    let p = dir.join("seed-run.mcap");
    let mut w = idtrack_io::RunWriter::create(&p)?;
    w.write_mounts(
        Stamp::from_secs_f64(1.0),
        &SensorMount {
            x: 0.12,
            y: 0.0,
            z: 0.25,
            yaw: 0.0,
            pitch: 0.0,
        },
        &SensorMount::default(),
    )?;
    for m in run_messages() {
        w.write(&m)?;
    }
    w.finish()?;
    Ok(std::fs::read(&p)?)
}

/// The raw message payloads of an MCAP file, by topic (to seed the message decoders).
pub fn mcap_payloads(mcap: &[u8]) -> Vec<(String, Vec<u8>)> {
    let mut out = Vec::new();
    if let Ok(stream) = mcap::MessageStream::new(mcap) {
        for m in stream.flatten() {
            out.push((m.channel.topic.clone(), m.data.into_owned()));
        }
    }
    out
}

/// A gallery of two people with 4-d embeddings (the file format does not care about the size).
pub fn gallery() -> anyhow::Result<Vec<u8>> {
    use idtrack_face::embed::EmbedderKind;
    let mut g = idtrack_face::gallery::Gallery::new(EmbedderKind::MobileFaceNet, 4);
    g.add_at(
        "alice",
        vec![vec![1.0, 0.0, 0.0, 0.0], vec![0.9, 0.1, 0.0, 0.0]],
        1_700_000_000,
    )?;
    g.add_at("bob", vec![vec![0.0, 1.0, 0.0, 0.0]], 1_700_000_100)?;
    g.set_expiry("bob", Some(1_900_000_000))?;
    g.to_bytes()
}

/// A tiny PNG and JPEG.
pub fn images() -> anyhow::Result<Vec<Vec<u8>>> {
    let img = image::RgbImage::from_fn(12, 9, |x, y| {
        image::Rgb([(x * 20) as u8, (y * 25) as u8, 90])
    });
    let mut out = Vec::new();
    for fmt in [image::ImageFormat::Png, image::ImageFormat::Jpeg] {
        let mut b = std::io::Cursor::new(Vec::new());
        img.write_to(&mut b, fmt)?;
        out.push(b.into_inner());
    }
    Ok(out)
}

/// Ground truth and tracker output in the two formats `idtrack eval` reads.
pub fn eval_files() -> Vec<Vec<u8>> {
    vec![
        b"frame,id,x,y,z,name\n1,1,0.5,1.0,1.7,alice\n1,2,2.0,-1.0,,bob\n2,1,0.6,1.0,,alice\n3,,,,,\n"
            .to_vec(),
        b"1,1,100,200,50,120,0.9,-1,-1,-1\n1,2,300,210,40,110,0.4,-1,-1,-1\n2,1,102,201,50,120,1,-1,-1,-1\n"
            .to_vec(),
        b"# comment\nframe id x y\n1 1 0.5 1.0\n".to_vec(),
    ]
}

/// A ROS 2 parameter file for `idtrack node`.
pub fn node_params() -> Vec<u8> {
    b"idtrack:\n  ros__parameters:\n    scan_topic: /scan\n    people_topic: /people\n".to_vec()
}

/// The run of [`idtrack_run`] exported as a ROS1 bag and as a rosbag2 MCAP (CDR), images
/// included, as `idtrack export` writes them.
pub fn exported(dir: &Path, run: &[u8]) -> anyhow::Result<(Vec<u8>, Vec<u8>)> {
    let input = dir.join("seed-export-in.mcap");
    std::fs::write(&input, run)?;
    let (bag, mcap) = (dir.join("seed.bag"), dir.join("seed-ros2.mcap"));
    let opts = idtrack_io::export::ExportOptions {
        bag: Some(bag.clone()),
        ros2_mcap: Some(mcap.clone()),
        images: true,
    };
    idtrack_io::export::export_run(&input, &opts, |_| {})?;
    Ok((std::fs::read(&bag)?, std::fs::read(&mcap)?))
}
