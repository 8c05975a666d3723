//! The parsers fuzzed, each with its seeds. Every target parses untrusted bytes the way a command
//! would, so a panic here is a panic a user could hit with a bad file or message.

use crate::{seeds, Scratch, Target};
use idtrack_io::{StreamKind, StreamSpec};
use std::path::Path;

/// Reads every stream of a recording the way `identify` and `track-bag` do.
fn read_recording(path: &Path) {
    let specs = [
        StreamSpec::optional(StreamKind::CameraInfo, "/camera/color/camera_info"),
        StreamSpec::optional(
            StreamKind::Depth,
            "/camera/aligned_depth_to_color/image_raw",
        ),
        StreamSpec::optional(StreamKind::Rgb, "/camera/color/image_raw"),
        StreamSpec::optional(StreamKind::Scan, "/scan"),
        StreamSpec::optional(StreamKind::Odometry, "/odom"),
        StreamSpec::optional(StreamKind::Tf, "/tf"),
        StreamSpec::optional(StreamKind::TfStatic, "/tf_static"),
    ];
    let _ = idtrack_io::list_topics_any(path);
    let _ = idtrack_io::for_each_message(path, &specs, |_m| Ok::<(), idtrack_io::IoError>(()));
    if let Ok(s) = idtrack_io::scans_any(path, "/scan") {
        for _ in s.take(1000) {}
    }
}

/// Every ROS1 decoder on the same bytes, images converted as the readers convert them.
fn ros1_messages(b: &[u8]) {
    use idtrack_io::ros1;
    let _ = ros1::decode_laser_scan(b);
    if let Ok(img) = ros1::decode_image(b) {
        let _ = img.to_rgb();
        let _ = img.to_depth();
    }
    let _ = ros1::decode_camera_info(b);
    let _ = ros1::decode_twist(b);
    let _ = ros1::decode_odometry(b);
    let _ = ros1::decode_pose_array(b);
}

/// Every CDR decoder on the same bytes.
fn cdr_messages(b: &[u8]) {
    let _ = idtrack_io::cdr::decode_laser_scan(b);
    if let Ok(img) = idtrack_io::cdr_msgs::decode_image(b) {
        let _ = img.to_rgb();
        let _ = img.to_depth();
    }
    let _ = idtrack_io::cdr_msgs::decode_camera_info(b);
    let _ = idtrack_io::cdr_msgs::decode_odometry(b);
}

/// The live node's decoding: RustDDS's CDR adapter into the node's message types, then the
/// checks the node applies before a scan reaches the tracker.
fn node_messages(b: &[u8]) {
    use idtrack_ros2::msg::{LaserScan, People};
    use ros2_client::dds::rustdds::no_key::DeserializerAdapter;
    use ros2_client::dds::rustdds::{CDRDeserializerAdapter, RepresentationIdentifier};
    if b.len() < 4 {
        return;
    }
    let Some(id) = RepresentationIdentifier::from_bytes(&b[..2]).ok() else {
        return;
    };
    if let Ok(s) = <CDRDeserializerAdapter<LaserScan> as DeserializerAdapter<LaserScan>>::from_bytes(
        &b[4..],
        id,
    ) {
        let _ = s.to_scan("/scan");
    }
    let _ =
        <CDRDeserializerAdapter<People> as DeserializerAdapter<People>>::from_bytes(&b[4..], id);
}

fn golden(name: &str) -> Vec<u8> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../idtrack-ros2/tests/golden")
        .join(name);
    std::fs::read(&p).unwrap_or_else(|e| panic!("seed {}: {e}", p.display()))
}

/// All targets, with their seeds (made in `scratch`).
pub fn all(scratch: &Scratch) -> anyhow::Result<Vec<Target>> {
    let run = seeds::idtrack_run(&scratch.dir)?;
    let (bag, ros2_mcap) = seeds::exported(&scratch.dir, &run)?;
    let payloads = seeds::mcap_payloads(&run);
    let ros1_payloads: Vec<Vec<u8>> = payloads
        .iter()
        .filter(|(t, _)| !matches!(t.as_str(), "/ground_truth" | "/robot_state"))
        .map(|(_, d)| d.clone())
        .collect();
    let cdr_seeds = vec![
        golden("laser_scan.cdr"),
        golden("people.cdr"),
        golden("people_empty.cdr"),
    ];
    let scenario = include_str!("../../idtrack-sim/scenarios/exp5.toml")
        .as_bytes()
        .to_vec();
    let pipeline = idtrack_pipeline_default();
    // Decoded once: building it per input would be most of the target's time.
    let faces = std::sync::Arc::new(idtrack_sim::FaceSet::embedded()?);
    Ok(vec![
        Target {
            name: "idtrack_run",
            about: "an idtrack run (MCAP, ROS1 and JSON channels) through every reader",
            seeds: vec![run.clone()],
            run: Box::new(|b, s| read_recording(&s.file("run.mcap", b))),
        },
        Target {
            name: "ros1_bag",
            about: "a ROS1 bag (chunks, connections, index) through every reader",
            seeds: vec![bag],
            run: Box::new(|b, s| read_recording(&s.file("rec.bag", b))),
        },
        Target {
            name: "ros2_mcap",
            about: "a rosbag2-style MCAP with CDR messages and /tf through every reader",
            seeds: vec![ros2_mcap],
            run: Box::new(|b, s| read_recording(&s.file("rec.mcap", b))),
        },
        Target {
            name: "ros1_messages",
            about: "ROS1 LaserScan, Image (rgb8/bgr8/16UC1/32FC1), CameraInfo, Twist, Odometry, PoseArray",
            seeds: ros1_payloads,
            run: Box::new(|b, _| ros1_messages(b)),
        },
        Target {
            name: "cdr_messages",
            about: "ROS 2 CDR LaserScan, Image, CameraInfo, Odometry (rosbag2 MCAP payloads)",
            seeds: cdr_seeds.clone(),
            run: Box::new(|b, _| cdr_messages(b)),
        },
        Target {
            name: "node_messages",
            about: "the live node's DDS payloads: LaserScan and People through RustDDS's CDR adapter",
            seeds: cdr_seeds,
            run: Box::new(|b, _| node_messages(b)),
        },
        Target {
            name: "gallery",
            about: "the face gallery file",
            seeds: vec![seeds::gallery()?],
            run: Box::new(|b, _| {
                let _ = idtrack_face::gallery::Gallery::from_bytes(b, "fuzz.gallery");
            }),
        },
        Target {
            name: "eval_files",
            about: "ground truth and tracker output: positions CSV and MOTChallenge",
            seeds: seeds::eval_files(),
            run: Box::new(|b, s| {
                let p = s.file("gt.txt", b);
                let _ = idtrack_eval::files::detect_format(&p);
                let _ = idtrack_eval::files::read_positions(&p);
                let _ = idtrack_eval::files::read_motchallenge(&p, -1.0);
            }),
        },
        Target {
            name: "scenario_toml",
            about: "a scenario file: parsed and validated as `sim --scenario FILE` does",
            seeds: vec![scenario.clone()],
            run: Box::new(|b, _| {
                let _ = idtrack_sim::Scenario::from_toml_str(&String::from_utf8_lossy(b), "f.toml");
            }),
        },
        Target {
            name: "scenario_sim",
            about: "a scenario file that parses, then the simulator built and stepped once (no images)",
            seeds: vec![scenario],
            run: Box::new(move |b, _| {
                let text = String::from_utf8_lossy(b);
                if let Ok(mut sc) = idtrack_sim::Scenario::from_toml_str(&text, "fuzz.toml") {
                    sc.camera.enabled = false;
                    sc.duration_s = sc.duration_s.min(0.05);
                    if let Ok(mut sim) = idtrack_sim::Simulator::with_faces(&sc, 1, faces.clone()) {
                        let mut c = idtrack_core::Stationary;
                        let _ = sim.step(&mut c);
                    }
                }
            }),
        },
        Target {
            name: "pipeline_toml",
            about: "the pipeline configuration file (`identify --config`, `track-bag --config`)",
            seeds: vec![pipeline],
            run: Box::new(|b, _| {
                let text = String::from_utf8_lossy(b);
                if let Ok(c) = idtrack_pipeline::PipelineConfig::from_toml_str(&text, "fuzz.toml") {
                    let _ = idtrack_pipeline::Pipeline::new(&c);
                }
            }),
        },
        Target {
            name: "node_params",
            about: "the node's ROS 2 parameter file (YAML)",
            seeds: vec![seeds::node_params()],
            run: Box::new(|b, _| {
                let text = String::from_utf8_lossy(b);
                let mut s = idtrack_ros2::NodeSettings::default();
                let _ = s.apply_yaml(&text, Path::new("fuzz.yaml"));
            }),
        },
        Target {
            name: "image",
            about: "enrolment photos (PNG, JPEG) with the decode limits",
            seeds: seeds::images()?,
            run: Box::new(|b, s| {
                let _ = idtrack_face::imgproc::load_rgb(&s.file("photo", b), idtrack_core::Stamp::ZERO);
            }),
        },
    ])
}

fn idtrack_pipeline_default() -> Vec<u8> {
    idtrack_pipeline::PipelineConfig::default()
        .to_toml()
        .unwrap_or_default()
        .into_bytes()
}
