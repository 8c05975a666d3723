//! `idtrack identify`: the whole identity pipeline (anonymous tracker, real face networks, SNNTS or
//! the improved fusion) over a recording, the way it runs on a robot: who is where at every scan.
//!
//! Why a separate command from `track-bag`: that one is the anonymous tracker alone (no images,
//! no names); this one needs colour images and a face gallery, and it runs exactly the
//! experiments' [`Pipeline`], so a recording of `idtrack sim` replayed here gives the
//! experiments' open-loop result with `--faces real`. When the recording holds ground truth (an
//! idtrack run), the output is scored with the experiments' metrics.

use anyhow::{bail, Context, Result};
use clap::Args;
use idtrack_core::{IdentifiedPerson, SensorMessage, SensorMount, Stamp};
use idtrack_experiments::pipeline::Pipeline;
use idtrack_experiments::scoring::RunScorer;
use idtrack_experiments::Method;
use idtrack_fusion::Perception;
use idtrack_io::{Bag, BagItem, BagMessage, FileKind, RunReader};
use std::io::Write;
use std::path::PathBuf;

#[derive(Args)]
pub struct IdentifyArgs {
    /// A recording: an MCAP file (an `idtrack sim --out` run, or any MCAP with the RealSense-driver
    /// topics `/scan`, `/camera/color/image_raw`, `/camera/aligned_depth_to_color/image_raw`,
    /// `/camera/color/camera_info` in ROS1 encoding) or a ROS1 bag (topics below).
    pub input: PathBuf,
    /// Output CSV, one row per person per scan: `stamp_ns,name,track_id,x,y,z,name_confidence`
    /// (robot base frame, metres; `name` empty while unnamed).
    #[arg(long)]
    pub out: PathBuf,
    /// Identity fusion: `snnts` (the paper's) or `improved` (ours; see docs/experiments.md).
    #[arg(long, default_value = "improved")]
    pub fusion: String,
    /// Face gallery from `idtrack face enroll` (default: enrol the shared face set's
    /// `knn_examples/train/` now, the people the simulator pastes).
    #[arg(long)]
    pub gallery: Option<PathBuf>,
    /// Directory of the face models (default: `idtrack models install`'s).
    #[arg(long)]
    pub models_dir: Option<PathBuf>,
    /// Run the face networks on at most this many images per second (they cost 0.06-0.2 s of
    /// CPU an image here); default: every image.
    #[arg(long)]
    pub face_rate: Option<f64>,
    /// Scan topic (ROS1 bags).
    #[arg(long, default_value = "/scan")]
    pub scan_topic: String,
    /// Colour image topic, `rgb8` or `bgr8` (ROS1 bags).
    #[arg(long, default_value = "/camera/color/image_raw")]
    pub rgb_topic: String,
    /// Depth image topic, 16UC1 mm or 32FC1 m, aligned to the colour camera (ROS1 bags;
    /// optional: without it the tracker runs on the laser alone).
    #[arg(long, default_value = "/camera/aligned_depth_to_color/image_raw")]
    pub depth_topic: String,
    /// Camera info topic of the colour camera (ROS1 bags).
    #[arg(long, default_value = "/camera/color/camera_info")]
    pub camera_info_topic: String,
    /// Odometry topic, `nav_msgs/Odometry` (ROS1 bags; optional: without it the tracker assumes
    /// the robot stands still). Non-finite poses are skipped and counted.
    #[arg(long, default_value = "/odom")]
    pub odom_topic: String,
    /// Laser mount in the base frame: x,y,z,yaw,pitch (metres, radians). Default: the
    /// simulator's robot.
    #[arg(long, value_delimiter = ',')]
    pub laser_mount: Option<Vec<f64>>,
    /// Camera mount in the base frame: x,y,z,yaw,pitch (metres, radians; pitch > 0 looks down).
    /// Default: the simulator's robot.
    #[arg(long, value_delimiter = ',')]
    pub camera_mount: Option<Vec<f64>>,
    /// The person to score as the target (target-correct frames), when there is ground truth.
    #[arg(long)]
    pub target: Option<String>,
    /// Also write the counts and, with ground truth, the metrics as JSON.
    #[arg(long)]
    pub json: Option<PathBuf>,
}

/// A `--laser-mount`/`--camera-mount` value, or the simulator's robot's mount.
fn mount(v: &Option<Vec<f64>>, default: SensorMount, what: &str) -> Result<SensorMount> {
    v.as_deref()
        .map(|v| crate::track::mount_from(v, what))
        .transpose()
        .map(|m| m.unwrap_or(default))
}

/// Counts of what the run saw and what it could not use (printed and in `--json`).
#[derive(Default, serde::Serialize)]
struct Counts {
    scans: u64,
    images: u64,
    images_recognised: u64,
    recognition_failures: u64,
    /// Odometry messages with a non-finite pose or twist (skipped).
    bad_odometry: u64,
    faces: u64,
    named_faces: u64,
    rows: u64,
    scored_frames: u64,
    ground_truth_frames: u64,
    face_seconds: f64,
}

type Stream<'b> = std::iter::Peekable<Box<dyn Iterator<Item = Result<SensorMessage>> + 'b>>;

/// One topic of a bag as messages, errors naming the file and topic.
fn stream<'b, T: 'b, I>(
    opened: std::result::Result<I, idtrack_io::IoError>,
    src: &str,
    topic: &str,
    to_msg: impl Fn(BagMessage<T>) -> SensorMessage + 'b,
) -> Result<Stream<'b>>
where
    I: Iterator<Item = BagItem<T>> + 'b,
{
    let ctx = format!("{src}: {topic}");
    let it = opened.with_context(|| ctx.clone())?;
    let b: Box<dyn Iterator<Item = Result<SensorMessage>> + 'b> =
        Box::new(it.map(move |m| m.map(&to_msg).with_context(|| ctx.clone())));
    Ok(b.peekable())
}

/// Calls `f` with every message of `input` in stamp order. MCAP files are in log-time order
/// already; the topics of a ROS1 bag are merged by stamp.
fn for_each_message(
    a: &IdentifyArgs,
    kind: FileKind,
    mut f: impl FnMut(SensorMessage) -> Result<()>,
) -> Result<()> {
    let src = a.input.display().to_string();
    match kind {
        FileKind::Mcap => {
            for m in RunReader::open(&a.input).with_context(|| format!("opening {src}"))? {
                f(m.with_context(|| format!("reading {src}"))?)?;
            }
        }
        FileKind::RosBag => {
            let bag = Bag::open(&a.input).with_context(|| format!("opening {src}"))?;
            let topics: Vec<String> = bag.topics().iter().map(|t| t.topic.clone()).collect();
            let has = |t: &str| topics.iter().any(|x| x == t);
            for t in [&a.scan_topic, &a.rgb_topic, &a.camera_info_topic] {
                if !has(t) {
                    bail!("{src}: no topic {t} (topics: {})", topics.join(", "));
                }
            }
            let fix = |s: Stamp, record: Stamp| if s == Stamp::ZERO { record } else { s };
            let mut streams = vec![
                stream(bag.scans(&a.scan_topic), &src, &a.scan_topic, |m| {
                    SensorMessage::Scan(m.value)
                })?,
                stream(
                    bag.rgb_images(&a.rgb_topic),
                    &src,
                    &a.rgb_topic,
                    move |mut m| {
                        m.value.stamp = fix(m.value.stamp, m.record_time);
                        SensorMessage::Rgb(m.value)
                    },
                )?,
                stream(
                    bag.camera_infos(&a.camera_info_topic),
                    &src,
                    &a.camera_info_topic,
                    move |m| SensorMessage::CameraInfo {
                        stamp: fix(m.header.stamp, m.record_time),
                        info: m.value,
                    },
                )?,
            ];
            if has(&a.odom_topic) {
                streams.push(stream(
                    bag.odometry(&a.odom_topic),
                    &src,
                    &a.odom_topic,
                    move |m| {
                        let (odom, twist) = m.value;
                        // A bag has no true pose: the odometry stands in (perception reads only
                        // the odometry).
                        SensorMessage::Robot(idtrack_core::RobotState {
                            stamp: fix(m.header.stamp, m.record_time),
                            pose: odom,
                            odom,
                            twist,
                        })
                    },
                )?);
            } else {
                eprintln!(
                    "{src}: no odometry topic {}: tracks assume the robot stands still",
                    a.odom_topic
                );
            }
            if has(&a.depth_topic) {
                streams.push(stream(
                    bag.depth_images(&a.depth_topic),
                    &src,
                    &a.depth_topic,
                    move |mut m| {
                        m.value.stamp = fix(m.value.stamp, m.record_time);
                        SensorMessage::Depth(m.value)
                    },
                )?);
            } else {
                eprintln!(
                    "{src}: no depth topic {}: the tracker runs on the laser alone",
                    a.depth_topic
                );
            }
            loop {
                // The earliest stamp next (an error first); camera info before images of its stamp.
                let mut best: Option<(usize, Stamp)> = None;
                for (i, s) in streams.iter_mut().enumerate() {
                    let stamp = match s.peek() {
                        None => continue,
                        Some(Err(_)) => Stamp::from_nanos(i64::MIN),
                        Some(Ok(m)) => m.stamp(),
                    };
                    if best.is_none_or(|(_, b)| stamp < b) {
                        best = Some((i, stamp));
                    }
                }
                let Some((i, _)) = best else { break };
                if let Some(m) = streams[i].next() {
                    f(m?)?;
                }
            }
        }
    }
    Ok(())
}

pub fn identify(a: IdentifyArgs) -> Result<()> {
    let method = match a.fusion.as_str() {
        "snnts" => Method::Snnts,
        "improved" => Method::Improved,
        other => bail!("--fusion: expected snnts or improved, got {other:?}"),
    };
    if let Some(r) = a.face_rate {
        if !(r.is_finite() && r > 0.0) {
            bail!("--face-rate: expected a positive number of images per second, got {r}");
        }
    }
    let laser_mount = mount(
        &a.laser_mount,
        idtrack_sim::scenario::LaserConfig::default()
            .mount
            .to_mount(),
        "--laser-mount",
    )?;
    let camera_mount = mount(
        &a.camera_mount,
        idtrack_sim::scenario::CameraConfig::default()
            .mount
            .to_mount(),
        "--camera-mount",
    )?;
    // Not a recording at all: say so before the face models load (seconds).
    let kind = idtrack_io::file_kind(&a.input)
        .with_context(|| format!("opening {}", a.input.display()))?;
    let mut pipeline = Pipeline::new(method, laser_mount, camera_mount)?;
    let mut rec =
        idtrack_experiments::real_faces::recogniser(a.gallery.as_deref(), a.models_dir.as_deref())?;
    let mut scorer = RunScorer::new(a.target.clone())?;
    let mut out = std::io::BufWriter::new(
        std::fs::File::create(&a.out).with_context(|| format!("creating {}", a.out.display()))?,
    );
    writeln!(out, "stamp_ns,name,track_id,x,y,z,name_confidence")?;
    let write_rows = |out: &mut dyn Write, people: &[IdentifiedPerson]| -> Result<u64> {
        for p in people {
            let name = p.name.as_deref().unwrap_or("");
            if name.contains([',', '"', '\n']) {
                bail!("name {name:?} cannot be written to CSV");
            }
            let tid = p.track_id.map(|t| t.to_string()).unwrap_or_default();
            writeln!(
                out,
                "{},{name},{tid},{:.4},{:.4},{:.4},{:.3}",
                p.stamp.nanos(),
                p.x,
                p.y,
                p.z,
                p.name_confidence
            )?;
        }
        Ok(people.len() as u64)
    };
    let mut n = Counts::default();
    let mut last_face: Option<Stamp> = None;
    // The people of the last scan are read once every message of its stamp is in (as the
    // experiments do at the end of a simulator step), and scored with its ground truth.
    let mut pending: Option<Stamp> = None;
    let t0 = std::time::Instant::now();
    let mut warned = false;
    for_each_message(&a, kind, |msg| {
        let stamp = msg.stamp();
        if let Some(s) = pending.filter(|s| stamp > *s) {
            n.rows += write_rows(&mut out, &pipeline.people(s))?;
            pending = None;
        }
        match &msg {
            SensorMessage::GroundTruth(gt) => {
                n.ground_truth_frames += 1;
                if pending == Some(gt.stamp) {
                    let people = pipeline.people(gt.stamp);
                    n.rows += write_rows(&mut out, &people)?;
                    scorer.update(gt, &people)?;
                    n.scored_frames += 1;
                    pending = None;
                }
            }
            SensorMessage::Rgb(img) => {
                pipeline.on_message(&msg);
                n.images += 1;
                let due = match (a.face_rate, last_face) {
                    (Some(r), Some(t)) => img.stamp.secs_since(t) >= 1.0 / r - 1e-6,
                    _ => true,
                };
                if let (true, Some(cam)) = (due, pipeline.camera().copied()) {
                    last_face = Some(img.stamp);
                    let t = std::time::Instant::now();
                    match rec.recognise(img, &cam.info) {
                        Ok(faces) => {
                            n.images_recognised += 1;
                            n.faces += faces.len() as u64;
                            n.named_faces += faces
                                .iter()
                                .filter(|f| f.name != idtrack_core::UNKNOWN)
                                .count() as u64;
                            pipeline.on_faces(img.stamp, &faces);
                        }
                        Err(e) => {
                            n.recognition_failures += 1;
                            if !warned {
                                warned = true;
                                eprintln!(
                                    "warning: {}: image at {:.3} s skipped (counted): {e:#}",
                                    a.input.display(),
                                    img.stamp.secs_f64()
                                );
                            }
                        }
                    }
                    n.face_seconds += t.elapsed().as_secs_f64();
                }
            }
            SensorMessage::Scan(s) => {
                pipeline.on_message(&msg);
                n.scans += 1;
                pending = Some(s.stamp);
            }
            SensorMessage::Robot(r) if !r.values().iter().all(|v| v.is_finite()) => {
                n.bad_odometry += 1;
            }
            _ => pipeline.on_message(&msg),
        }
        Ok(())
    })?;
    if let Some(s) = pending {
        n.rows += write_rows(&mut out, &pipeline.people(s))?;
    }
    out.flush()?;
    let e = &pipeline.errors;
    eprintln!(
        "{}: {} scans ({} unusable), {} images ({} through the face networks, {} failed, {:.3} s \
         each), {} faces ({} named), {} depth frames unusable, {} odometry messages unusable, \
         {} faces before camera info; {:.1} s",
        a.input.display(),
        n.scans,
        e.bad_scans,
        n.images,
        n.images_recognised,
        n.recognition_failures,
        n.face_seconds / n.images_recognised.max(1) as f64,
        n.faces,
        n.named_faces,
        e.bad_depth,
        n.bad_odometry,
        e.faces_before_camera_info,
        t0.elapsed().as_secs_f64()
    );
    if n.scans == 0 {
        bail!(
            "{}: no laser scans (the tracker needs them)",
            a.input.display()
        );
    }
    let metrics = (n.scored_frames > 0).then(|| scorer.metrics());
    if let Some(m) = &metrics {
        let id = &m.identity;
        println!(
            "{} ({} frames with ground truth): MOTA {:.1} %, strict MOTA {:.1} %, IDF1 {:.1} %, \
             {} ID switches, frames all correct {:.1} %, incorrect {:.1} %, missed {:.1} %{}",
            method.key(),
            m.frames,
            100.0 * m.mot.mota,
            100.0 * m.mota_strict,
            100.0 * m.mot.idf1,
            m.mot.num_switches,
            100.0 * id.frames_all_correct,
            100.0 * id.frames_incorrect,
            100.0 * id.frames_missed,
            match a.target {
                Some(_) => format!(", target correct {:.1} %", 100.0 * id.target_frames_correct),
                None => String::new(),
            }
        );
    } else if n.ground_truth_frames == 0 {
        println!("no ground truth in the recording: not scored");
    }
    if let Some(j) = &a.json {
        let v = serde_json::json!({
            "input": a.input.display().to_string(),
            "fusion": method.key(),
            "counts": n,
            "pipeline_errors": pipeline.errors,
            "diagnostics": pipeline.diagnostics(),
            "metrics": metrics,
        });
        std::fs::write(j, serde_json::to_string_pretty(&v)? + "\n")
            .with_context(|| format!("writing {}", j.display()))?;
    }
    println!("wrote {}", a.out.display());
    Ok(())
}
