//! `idtrack track-bag`: the anonymous person tracker over a recorded bag or MCAP file, as CSV and
//! optionally a top-down PNG.
use super::{association, draw::draw_png, load_model, mount_from, read_config};
use anyhow::{bail, Context, Result};
use clap::Args;
use idtrack_core::{LaserScan, RunMessage, SensorMessage, SensorMount, Stamp, Track};
use idtrack_io::{StreamKind, StreamSpec};
use idtrack_pipeline::{Frames, FramesConfig};
use idtrack_track::PersonTracker;
use nalgebra::Point2;
use std::io::Write;
use std::path::PathBuf;

#[derive(Args)]
pub struct TrackBagArgs {
    /// A ROS1 bag or an MCAP file (told apart by their magic bytes). MCAP: any file whose scan
    /// topic holds `sensor_msgs/LaserScan` (ros1) or `sensor_msgs/msg/LaserScan` (cdr, rosbag2);
    /// an idtrack run (`idtrack sim --out`) also gives odometry and depth frames.
    pub bag: PathBuf,
    /// The `sensor_msgs/LaserScan` topic.
    #[arg(long, default_value = "/scan")]
    pub scan_topic: String,
    /// Optional depth image topic (`sensor_msgs/Image`, 16UC1 mm or 32FC1 m) for the upper-body
    /// detector.
    #[arg(long = "depth-topic", alias = "camera")]
    pub camera: Option<String>,
    /// Camera info topic for `--depth-topic` (default: `<depth topic's parent>/camera_info`).
    #[arg(long = "camera-info-topic", alias = "camera-info")]
    pub camera_info: Option<String>,
    /// Camera mount in the base frame: x,y,z,yaw,pitch (metres, radians; pitch > 0 looks down).
    #[arg(long, value_delimiter = ',', default_value = "0,0,1.2,0,0", value_parser = crate::args::finite)]
    pub camera_mount: Vec<f64>,
    /// Laser mount in the base frame: x,y,z,yaw,pitch (metres, radians), as in every command.
    /// Default: from the recording's `/tf_static` (or `/tf`), `--base-frame` <- the scan's
    /// `frame_id`, when it holds it; else 0,0,0,0,0. The odometry of an idtrack run is the
    /// base's, so give the mount for a moving robot (the simulator's is 0.12,0,0.25,0,0).
    #[arg(long, value_delimiter = ',', value_parser = crate::args::finite)]
    pub laser_mount: Option<Vec<f64>>,
    /// `nav_msgs/Odometry` topic: track in the odometry frame, so a moving robot's walls and
    /// furniture stay put (interpolated to each scan's stamp; gaps and jumps are counted).
    #[arg(long)]
    pub odom_topic: Option<String>,
    /// Track in this frame of the recording's `/tf` tree (`odom`): the base pose is looked up at
    /// each scan's stamp, interpolated, through the tree. Instead of `--odom-topic`.
    #[arg(long, conflicts_with = "odom_topic")]
    pub fixed_frame: Option<String>,
    /// The robot's base frame in the `/tf` tree (REP 105): mounts are looked up from it.
    #[arg(long, default_value = "base_link")]
    pub base_frame: String,
    /// `tf2_msgs/TFMessage` topics, read when present (for the mount and `--fixed-frame`).
    #[arg(long, default_value = "/tf")]
    pub tf_topic: String,
    #[arg(long, default_value = "/tf_static")]
    pub tf_static_topic: String,
    /// Frame of the output's x, y: `laser` (the scan's frame), `base`, or `fixed` (the odometry
    /// frame, or `--fixed-frame`; `base` when the recording has no odometry).
    #[arg(long, default_value = "laser", value_parser = ["laser", "base", "fixed"])]
    pub output_frame: String,
    /// Ignore the recording's odometry (tracks then assume a robot that does not move).
    #[arg(long)]
    pub no_odom: bool,
    /// Leg model file (default: the built-in model).
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Pipeline configuration file (TOML, as `identify --config`; see `idtrack config default`):
    /// its `[tracker]` section is used. Fields it leaves out take the defaults.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// The tracker's association: `hungarian` (global nearest neighbour, the default of every
    /// command) or `greedy`.
    #[arg(long)]
    pub association: Option<String>,
    /// Output CSV: `stamp_ns,scan_index,track_id,x,y,z,occluded`, x and y in `--output-frame`.
    #[arg(long)]
    pub out: PathBuf,
    /// Also draw a top-down picture of the tracks over the scans.
    #[arg(long)]
    pub png: Option<PathBuf>,
    /// The scan the picture shows (default: the first scan with the most confirmed tracks).
    #[arg(long)]
    pub png_scan: Option<usize>,
    /// Seconds of track history drawn as trails behind each track.
    #[arg(long, default_value_t = 8.0, value_parser = crate::args::non_negative)]
    pub png_trail: f64,
}

/// A scan or depth frame of track-bag, held until the odometry just after it has been read.
enum Held {
    Depth(idtrack_core::DepthImage),
    Scan(LaserScan),
}

impl Held {
    fn stamp(&self) -> Stamp {
        match self {
            Held::Depth(d) => d.stamp,
            Held::Scan(s) => s.stamp,
        }
    }
}

pub fn track_bag(a: TrackBagArgs) -> Result<()> {
    let src = a.bag.display().to_string();
    let mut outputs = vec![("--out", a.out.as_path())];
    if let Some(p) = &a.png {
        outputs.push(("--png", p.as_path()));
    }
    crate::output::refuse_inputs(&outputs, &[&a.bag])?;
    idtrack_io::file_kind(&a.bag).with_context(|| format!("opening {src}"))?;
    let topics = idtrack_io::list_topics_any(&a.bag).with_context(|| format!("opening {src}"))?;
    if !topics.iter().any(|t| t.topic == a.scan_topic) {
        let list: Vec<String> = topics
            .iter()
            .map(|t| format!("{} ({}, {})", t.topic, t.msg_type, t.count))
            .collect();
        bail!(
            "{src}: no topic {} (topics: {})",
            a.scan_topic,
            list.join(", ")
        );
    }
    let total = topics
        .iter()
        .find(|t| t.topic == a.scan_topic)
        .map_or(0, |t| t.count);
    let bar = crate::progress::bar(total, "scans", src.clone(), false);
    let mut cfg = read_config(&a.config)?;
    if let Some(m) = &a.association {
        cfg.association.method = association(m)?;
    }
    let forest = load_model(&a.model)?;
    let mut tracker = PersonTracker::with_classifier(cfg, forest)?;
    let given_mount = match &a.laser_mount {
        Some(v) => Some(mount_from(v, "--laser-mount")?),
        None => None,
    };
    let camera_mount = mount_from(&a.camera_mount, "--camera-mount")?;
    let mut frames = Frames::new(FramesConfig {
        fixed_frame: a.fixed_frame.clone().unwrap_or_default(),
        base_frame: a.base_frame.clone(),
        ..FramesConfig::default()
    });

    // The scans, with depth frames and camera info when `--camera` is given, odometry
    // (`--odom-topic`, or an idtrack run's own) and the transform tree when present, in stamp
    // order (one reader for bags and MCAP files).
    let mut specs = Vec::new();
    if let Some(cam) = &a.camera {
        let info_topic = a.camera_info.clone().unwrap_or_else(|| {
            let parent = cam.rsplit_once('/').map(|(p, _)| p).unwrap_or("");
            format!("{parent}/camera_info")
        });
        specs.push(StreamSpec::required(StreamKind::CameraInfo, &info_topic));
        // Before the scans: a depth frame of a scan's stamp is fused with that scan.
        specs.push(StreamSpec::required(StreamKind::Depth, cam));
    }
    specs.push(StreamSpec::required(StreamKind::Scan, &a.scan_topic));
    if let Some(t) = &a.odom_topic {
        specs.push(StreamSpec::required(StreamKind::Odometry, t));
    }
    let tf_static = StreamSpec::optional(StreamKind::TfStatic, &a.tf_static_topic);
    specs.push(tf_static);
    if a.fixed_frame.is_some() {
        specs.push(StreamSpec::required(StreamKind::Tf, &a.tf_topic));
    } else {
        specs.push(StreamSpec::optional(StreamKind::Tf, &a.tf_topic));
    }
    let mut camera_info = None;
    let mut use_odom = false;
    let mut mount_said = false;

    let mut out = crate::output::OutputFile::create(&a.out)?;
    writeln!(out, "stamp_ns,scan_index,track_id,x,y,z,occluded")?;
    let mut history: Vec<(usize, Track)> = Vec::new();
    let mut scans_for_png: Vec<(usize, LaserScan)> = Vec::new();
    let mut n_scans = 0usize;
    let mut idx = 0usize;
    let mut bad_scans = 0usize;
    let mut depth_errors = 0usize;
    let t_start = std::time::Instant::now();
    // Scans and depth frames wait until the odometry (or /tf) up to 0.1 s after them is in (to
    // interpolate the pose at their stamp); of one stamp, depth frames go first.
    let mut held: Vec<Held> = Vec::new();
    let lookahead = |use_odom: bool| if use_odom { 0.1 } else { 0.0 };
    let mut release = |held: &mut Vec<Held>,
                       until: Option<Stamp>,
                       frames: &mut Frames,
                       camera_info: &Option<idtrack_core::CameraInfo>|
     -> Result<()> {
        held.sort_by_key(|h| (h.stamp(), matches!(h, Held::Scan(_))));
        let n = held
            .iter()
            .take_while(|h| until.is_none_or(|u| h.stamp() < u))
            .count();
        for h in held.drain(..n) {
            match h {
                Held::Depth(d) => {
                    let Some(info) = camera_info.as_ref() else {
                        depth_errors += 1;
                        continue;
                    };
                    let pose = frames.base_pose(d.stamp);
                    if let Err(e) = tracker.add_depth(&d, info, &camera_mount, pose) {
                        depth_errors += 1;
                        if depth_errors <= 3 {
                            eprintln!("warning: {src}: depth frame skipped: {e}");
                        }
                    }
                }
                Held::Scan(scan) => {
                    let i = idx;
                    idx += 1;
                    let mount = match given_mount {
                        Some(m) => m,
                        None => match frames.laser_mount(&scan) {
                            Some(m) => {
                                if !mount_said {
                                    mount_said = true;
                                    eprintln!(
                                        "{src}: laser mount from the transform tree: {} <- {}: \
                                         x {:.3} y {:.3} z {:.3} yaw {:.3} pitch {:.3}",
                                        a.base_frame, scan.frame_id, m.x, m.y, m.z, m.yaw, m.pitch
                                    );
                                }
                                m
                            }
                            None => SensorMount::default(),
                        },
                    };
                    let pose = frames.base_pose(scan.stamp);
                    let tracks = match tracker.process_scan(&scan, &mount, pose) {
                        Ok(t) => t,
                        Err(e) => {
                            bad_scans += 1;
                            if bad_scans <= 3 {
                                eprintln!("warning: {src}: scan {i} skipped: {e}");
                            }
                            continue;
                        }
                    };
                    n_scans += 1;
                    bar.inc(1);
                    for t in &tracks {
                        let p = match (a.output_frame.as_str(), pose) {
                            ("laser", _) => idtrack_track::legs::base_to_laser(&mount, t.x, t.y),
                            ("fixed", Some(o)) => o.transform_point(Point2::new(t.x, t.y)),
                            _ => Point2::new(t.x, t.y),
                        };
                        writeln!(
                            out,
                            "{},{},{},{:.4},{:.4},{:.4},{}",
                            scan.stamp.nanos(),
                            i,
                            t.id,
                            p.x,
                            p.y,
                            t.z,
                            t.is_occluded as u8
                        )?;
                        history.push((i, t.clone()));
                    }
                    if a.png.is_some() {
                        scans_for_png.push((i, scan));
                    }
                }
            }
        }
        Ok(())
    };
    let read = idtrack_io::for_each_message(&a.bag, &specs, |m| -> Result<()> {
        let stamp = m.stamp();
        let RunMessage::Sensor(m) = m else {
            return Ok(());
        };
        match m {
            SensorMessage::Odometry(_) if !a.no_odom => {
                if !use_odom && a.odom_topic.is_none() && a.fixed_frame.is_none() {
                    eprintln!("{src}: an idtrack run: using its odometry (--no-odom to ignore it)");
                }
                use_odom = a.fixed_frame.is_none();
                frames.on_message(&m);
            }
            SensorMessage::Transforms { is_static, .. } => {
                use_odom |= !is_static && a.fixed_frame.is_some() && !a.no_odom;
                frames.on_message(&m);
            }
            SensorMessage::CameraInfo { info, .. } if a.camera.is_some() => {
                camera_info = Some(info)
            }
            SensorMessage::Depth(d) if a.camera.is_some() => held.push(Held::Depth(d)),
            SensorMessage::Scan(s) => held.push(Held::Scan(s)),
            _ => return Ok(()),
        }
        let until = stamp + (-lookahead(use_odom));
        release(&mut held, Some(until), &mut frames, &camera_info)
    })
    .with_context(|| format!("reading {src}"))?;
    release(&mut held, None, &mut frames, &camera_info)?;
    if let Some(w) = read.skipped_warning() {
        eprintln!("warning: {w}");
    }
    if read.idtrack_run && a.camera.is_some() && camera_info.is_none() {
        eprintln!("warning: {src}: no camera info: depth frames skipped");
    }
    bar.finish_and_clear();
    if n_scans == 0 {
        bail!(
            "{src}: no laser scans on {} (nothing to track)",
            a.scan_topic
        );
    }
    if a.fixed_frame.is_some()
        && frames.stats().tf_failures > 0
        && frames.stats().tf_failures as usize >= n_scans
    {
        bail!(
            "{src}: --fixed-frame {}: no scan could be placed ({})",
            a.fixed_frame.as_deref().unwrap_or_default(),
            frames
                .last_tf_error()
                .map(|e| e.to_string())
                .unwrap_or_default()
        );
    }
    out.commit()?;
    let st = tracker.stats();
    let ids: std::collections::BTreeSet<u64> = history.iter().map(|(_, t)| t.id).collect();
    let dt = t_start.elapsed().as_secs_f64();
    eprintln!(
        "{n_scans} scans ({bad_scans} skipped) in {dt:.2} s ({:.3} ms/scan): {} track rows, {} \
         confirmed tracks; {} legs, {} laser people, {} depth people in {} frames; {} dropped \
         beams; {} resets",
        dt * 1e3 / n_scans.max(1) as f64,
        history.len(),
        ids.len(),
        st.legs,
        st.laser_people,
        st.depth_people,
        st.depth_frames,
        st.dropped_beams,
        st.resets
    );
    let f = frames.stats();
    if use_odom || f.odometry_messages > 0 {
        eprintln!(
            "frames: {} odometry messages ({} unusable, {} gaps over {} s, {} jumps taken out); \
             {} base-pose lookups failed{}; {} legs dropped on static structure",
            f.odometry_messages,
            f.bad_odometry,
            f.odom_gaps,
            frames.config().max_odom_gap,
            f.odom_jumps,
            f.tf_failures,
            frames
                .last_tf_error()
                .map(|e| format!(" (last: {e})"))
                .unwrap_or_default(),
            st.static_legs
        );
    } else if a.odom_topic.is_none() && a.fixed_frame.is_none() {
        eprintln!(
            "{src}: no odometry: tracks assume a robot that stands still (--odom-topic or \
             --fixed-frame for a moving one)"
        );
    }
    if st.withheld_unseen > 0 {
        eprintln!(
            "{} coasting track-scans withheld: the scan showed nobody there (seen through, on or \
             behind static structure, or out of the laser's view; [tracker.visibility])",
            st.withheld_unseen
        );
    }
    println!("wrote {}", a.out.display());
    if let Some(png) = &a.png {
        let pick = match a.png_scan {
            Some(i) => i,
            None => {
                let mut count = std::collections::BTreeMap::<usize, usize>::new();
                for (i, _) in &history {
                    *count.entry(*i).or_default() += 1;
                }
                let best = count.values().copied().max().unwrap_or(0);
                count
                    .iter()
                    .find(|(_, &c)| c == best)
                    .map(|(i, _)| *i)
                    .unwrap_or(0)
            }
        };
        draw_png(png, &scans_for_png, &history, pick, a.png_trail)?;
        eprintln!("picture of scan {pick}");
        println!("wrote {}", png.display());
    }
    Ok(())
}
