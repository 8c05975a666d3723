//! `idtrack identify`: the whole identity pipeline (anonymous tracker, real face networks, SNNTS or
//! the improved fusion) over a recording, the way it runs on a robot: who is where at every scan.
//!
//! Why a separate command from `track-bag`: that one is the anonymous tracker alone (no images,
//! no names); this one needs colour images and a face gallery. It runs the runtime's
//! [`Pipeline`], the one the experiments run, so a recording of `idtrack sim` replayed here gives
//! the experiments' open-loop result with `--faces real`. When the recording holds ground truth
//! (an idtrack run), the output is scored with the experiments' metrics.

use anyhow::{bail, Context, Result};
use clap::Args;
use idtrack_core::{IdentifiedPerson, RunMessage, SensorMessage, SensorMount};
use idtrack_experiments::scoring::RunScorer;
use idtrack_io::{StreamKind, StreamSpec};
use idtrack_pipeline::{FusionMethod, Pipeline, PipelineConfig, ScanOutput};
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
    /// Pipeline config (TOML; see `idtrack_pipeline::PipelineConfig`). The flags below override
    /// it.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Identity fusion: `snnts` (the paper's), `improved` (ours; the default) or `face_depth`
    /// (the paper's face + depth baseline).
    #[arg(long)]
    pub fusion: Option<String>,
    /// SNNTS's theta_thres: the largest heading difference at which a face names a track,
    /// degrees (the paper's 15).
    #[arg(long, value_parser = crate::args::finite)]
    pub theta_thres: Option<f64>,
    /// The tracker's association: `hungarian` (default, as the experiments) or `greedy`.
    #[arg(long)]
    pub association: Option<String>,
    /// Face gallery from `idtrack face enroll` (default: enrol the shared face set's
    /// `knn_examples/train/` now, the people the simulator pastes).
    #[arg(long)]
    pub gallery: Option<PathBuf>,
    /// Directory of the face models (default: `idtrack models install`'s).
    #[arg(long)]
    pub models_dir: Option<PathBuf>,
    /// Run the face networks on at most this many images per second (they cost 0.06-0.2 s of
    /// CPU an image here); default: every image (`faces.rate_hz` of the config).
    #[arg(long, value_parser = crate::args::positive)]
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
    /// Track in this frame of the recording's `/tf` tree (`odom`) instead of from `--odom-topic`:
    /// the base pose is looked up through the tree.
    #[arg(long)]
    pub fixed_frame: Option<String>,
    /// The robot's base frame in the `/tf` tree (default: the config's `frames.base_frame`,
    /// `base_link`).
    #[arg(long)]
    pub base_frame: Option<String>,
    /// `tf2_msgs/TFMessage` topics, read when present (mounts, `--fixed-frame`).
    #[arg(long, default_value = "/tf")]
    pub tf_topic: String,
    #[arg(long, default_value = "/tf_static")]
    pub tf_static_topic: String,
    /// Laser mount in the base frame: x,y,z,yaw,pitch (metres, radians). Default: the
    /// recording's `/tf_static` mount when it has one, else the config's `mounts.laser` (the
    /// simulated robot's).
    #[arg(long, value_delimiter = ',', value_parser = crate::args::finite)]
    pub laser_mount: Option<Vec<f64>>,
    /// Camera mount in the base frame: x,y,z,yaw,pitch (metres, radians; pitch > 0 looks down).
    /// Default: the config's `mounts.camera`.
    #[arg(long, value_delimiter = ',', value_parser = crate::args::finite)]
    pub camera_mount: Option<Vec<f64>>,
    /// The person to score as the target (target-correct frames), when there is ground truth.
    #[arg(long)]
    pub target: Option<String>,
    /// Also write the counts and, with ground truth, the metrics as JSON to this file (`-`:
    /// standard output).
    #[arg(long, value_name = "PATH")]
    pub json: Option<PathBuf>,
}

/// A `--laser-mount`/`--camera-mount` value, or the config's mount.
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
    /// Messages that did not decode (a malformed image, a truncated scan), skipped.
    undecodable: u64,
    faces: u64,
    named_faces: u64,
    rows: u64,
    scored_frames: u64,
    ground_truth_frames: u64,
    face_seconds: f64,
}

/// The pipeline config: the file's (or the defaults), then the flags.
fn pipeline_config(a: &IdentifyArgs) -> Result<PipelineConfig> {
    let mut c = match &a.config {
        Some(p) => PipelineConfig::load(p)?,
        None => PipelineConfig::default(),
    };
    if let Some(f) = &a.fusion {
        c.fusion.method = match FusionMethod::parse(f) {
            Some(m @ (FusionMethod::Snnts | FusionMethod::Improved | FusionMethod::FaceDepth)) => m,
            _ => bail!("--fusion: expected snnts, improved or face_depth, got {f:?}"),
        };
    }
    if c.fusion.method == FusionMethod::FirstFrameIds {
        bail!("fusion.method first_frame_ids needs an operator's labels; identify has none");
    }
    if let Some(t) = a.theta_thres {
        if !(t.is_finite() && t > 0.0) {
            bail!("--theta-thres: expected a positive angle in degrees, got {t}");
        }
        c.fusion.snnts.theta_thres_deg = t;
    }
    if let Some(m) = &a.association {
        c.tracker.association.method = match m.as_str() {
            "hungarian" => idtrack_track::AssociationMethod::Hungarian,
            "greedy" => idtrack_track::AssociationMethod::Greedy,
            _ => bail!("--association: expected hungarian or greedy, got {m:?}"),
        };
    }
    if let Some(r) = a.face_rate {
        if !(r.is_finite() && r > 0.0) {
            bail!("--face-rate: expected a positive number of images per second, got {r}");
        }
        c.faces.rate_hz = Some(r);
    }
    c.mounts.laser = mount(&a.laser_mount, c.mounts.laser, "--laser-mount")?;
    if a.laser_mount.is_some() {
        c.mounts.laser_from_tf = false;
    }
    if let Some(f) = &a.fixed_frame {
        c.frames.fixed_frame = f.clone();
    }
    if let Some(f) = &a.base_frame {
        c.frames.base_frame = f.clone();
    }
    c.mounts.camera = mount(&a.camera_mount, c.mounts.camera, "--camera-mount")?;
    c.validate()?;
    Ok(c)
}

/// The streams identify reads from a recording that is not an idtrack run, in the order that
/// breaks ties of one stamp.
fn streams(a: &IdentifyArgs) -> Vec<StreamSpec> {
    vec![
        StreamSpec::required(StreamKind::Scan, &a.scan_topic),
        StreamSpec::required(StreamKind::Rgb, &a.rgb_topic),
        StreamSpec::required(StreamKind::CameraInfo, &a.camera_info_topic),
        StreamSpec::optional(StreamKind::Odometry, &a.odom_topic),
        StreamSpec::optional(StreamKind::Depth, &a.depth_topic),
        StreamSpec::optional(StreamKind::TfStatic, &a.tf_static_topic),
        if a.fixed_frame.is_some() {
            StreamSpec::required(StreamKind::Tf, &a.tf_topic)
        } else {
            StreamSpec::optional(StreamKind::Tf, &a.tf_topic)
        },
    ]
}

pub fn identify(a: IdentifyArgs) -> Result<()> {
    let mut outputs = vec![("--out", a.out.as_path())];
    if let Some(j) = &a.json {
        outputs.push(("--json", j.as_path()));
    }
    crate::output::refuse_inputs(&outputs, &[&a.input])?;
    let cfg = pipeline_config(&a)?;
    let method = cfg.fusion.method;
    // Not a recording at all: say so before the face models load (seconds).
    idtrack_io::file_kind(&a.input).with_context(|| format!("opening {}", a.input.display()))?;
    let rec =
        idtrack_experiments::real_faces::recogniser(a.gallery.as_deref(), a.models_dir.as_deref())?;
    let mut pipeline = Pipeline::new(&cfg)?.with_faces(Box::new(rec));
    let mut scorer = RunScorer::new(a.target.clone())?;
    let mut out = crate::output::OutputFile::create(&a.out)?;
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
    let t0 = std::time::Instant::now();
    // Each scan's people are read once every message of its stamp is in (as the experiments do
    // at the end of a simulator step), and scored with its ground truth.
    // The bar counts scans: an idtrack run's are on its own topic.
    let scans_total = idtrack_io::list_topics_any(&a.input)
        .ok()
        .and_then(|ts| {
            ts.into_iter()
                .find(|t| t.topic == a.scan_topic || t.topic == idtrack_io::topics::SCAN)
        })
        .map_or(0, |t| t.count);
    let bar = crate::progress::bar(scans_total, "scans", a.input.display().to_string(), false);
    let read = idtrack_io::for_each_message(&a.input, &streams(&a), |msg| -> Result<()> {
        let msg = match msg {
            RunMessage::Sensor(m) => m,
            RunMessage::Command { .. } => return Ok(()),
            RunMessage::GroundTruth(gt) => {
                let gt = &gt;
                n.ground_truth_frames += 1;
                if let Some(o) = pipeline.flush_before(gt.stamp) {
                    n.rows += write_rows(&mut out, &o.people)?;
                }
                if pipeline.pending_scan() == Some(gt.stamp) {
                    if let Some(ScanOutput { people, .. }) = pipeline.flush() {
                        n.rows += write_rows(&mut out, &people)?;
                        scorer.update(gt, &people)?;
                        n.scored_frames += 1;
                    }
                }
                return Ok(());
            }
        };
        if matches!(msg, SensorMessage::Scan(_)) {
            n.scans += 1;
            bar.inc(1);
        }
        if let Some(o) = pipeline.push(&msg) {
            n.rows += write_rows(&mut out, &o.people)?;
        }
        Ok(())
    })
    .with_context(|| format!("reading {}", a.input.display()))?;
    if let Some(w) = read.skipped_warning() {
        eprintln!("warning: {w}");
    }
    for s in &read.missing {
        let what = match s.kind {
            StreamKind::Odometry if a.fixed_frame.is_none() => {
                "tracks assume the robot stands still"
            }
            StreamKind::Odometry => "the base pose comes from --fixed-frame",
            StreamKind::Tf | StreamKind::TfStatic => continue,
            _ => "the tracker runs on the laser alone",
        };
        eprintln!("{}: no topic {}: {what}", a.input.display(), s.topic);
    }
    if let Some(o) = pipeline.flush() {
        n.rows += write_rows(&mut out, &o.people)?;
    }
    bar.finish_and_clear();
    // Nothing to say without scans: an error, and no output file (as `track-bag`).
    if n.scans == 0 {
        bail!(
            "{}: no laser scans on {} (the tracker needs them)",
            a.input.display(),
            a.scan_topic
        );
    }
    out.commit()?;
    let f = &pipeline.face_stats;
    n.images = f.images;
    n.images_recognised = f.images_recognised;
    n.recognition_failures = f.recognition_failures;
    n.faces = f.faces;
    n.named_faces = f.named_faces;
    n.face_seconds = f.face_seconds;
    n.bad_odometry = pipeline.errors.bad_odometry;
    n.undecodable = read.skipped;
    if let Some((stamp, e)) = &f.first_failure {
        eprintln!(
            "warning: {}: image at {:.3} s skipped (counted): {e}",
            a.input.display(),
            stamp.secs_f64()
        );
    }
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
    let fs = pipeline.frames().stats();
    if fs.odom_gaps + fs.odom_jumps + fs.tf_failures + fs.bad_transforms > 0 {
        eprintln!(
            "{}: frames: {} odometry gaps, {} jumps taken out, {} base-pose lookups failed{}, {} \
             transforms unusable",
            a.input.display(),
            fs.odom_gaps,
            fs.odom_jumps,
            fs.tf_failures,
            pipeline
                .frames()
                .last_tf_error()
                .map(|e| format!(" (last: {e})"))
                .unwrap_or_default(),
            fs.bad_transforms
        );
    }
    let key = idtrack_experiments::Method::ALL
        .into_iter()
        .find(|m| m.fusion() == method)
        .map(|m| m.key())
        .unwrap_or(method.key());
    let metrics = (n.scored_frames > 0).then(|| scorer.metrics());
    if let Some(m) = &metrics {
        let id = &m.identity;
        println!(
            "{key} ({} frames with ground truth): MOTA {:.1} %, strict MOTA {:.1} %, IDF1 {:.1} %, \
             {} ID switches, frames all correct {:.1} %, incorrect {:.1} %, missed {:.1} %{}",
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
            "fusion": key,
            "counts": n,
            "pipeline_errors": pipeline.errors,
            "diagnostics": pipeline.diagnostics(),
            "metrics": metrics,
        });
        crate::output::write_text(j, &(serde_json::to_string_pretty(&v)? + "\n"))?;
    }
    println!("wrote {}", a.out.display());
    Ok(())
}
