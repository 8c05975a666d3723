//! `idtrack track-bag`: the anonymous person tracker over a recorded bag or MCAP file, as CSV and
//! optionally a top-down PNG.
use super::{association, draw::draw_png, load_model, mount_from, read_config};
use anyhow::{bail, Context, Result};
use clap::Args;
use idtrack_core::{LaserScan, RunMessage, SensorMessage, Stamp, Track};
use idtrack_io::{StreamKind, StreamSpec};
use idtrack_track::PersonTracker;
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
    /// The odometry of an idtrack run is the base's, so give the mount for a moving robot (the
    /// simulator's is 0.12,0,0.25,0,0). Output is in the laser frame either way.
    #[arg(long, value_delimiter = ',', default_value = "0,0,0,0,0", value_parser = crate::args::finite)]
    pub laser_mount: Vec<f64>,
    /// Ignore the odometry of an idtrack run (tracks then assume a robot that does not move).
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
    /// Output CSV: `stamp_ns,scan_index,track_id,x,y,z,occluded`, x and y in the laser frame.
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
    let laser_mount = mount_from(&a.laser_mount, "--laser-mount")?;
    let camera_mount = mount_from(&a.camera_mount, "--camera-mount")?;

    // The scans, with depth frames and camera info when `--camera` is given, and the odometry of
    // an idtrack run, in stamp order (one reader for bags and MCAP files).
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
    let mut camera_info = None;
    let mut odom = idtrack_track::OdomBuffer::default();
    let mut use_odom = false;

    let mut out = crate::output::OutputFile::create(&a.out)?;
    writeln!(out, "stamp_ns,scan_index,track_id,x,y,z,occluded")?;
    let mut history: Vec<(usize, Track)> = Vec::new();
    let mut scans_for_png: Vec<(usize, LaserScan)> = Vec::new();
    let mut n_scans = 0usize;
    let mut idx = 0usize;
    let mut bad_scans = 0usize;
    let mut depth_errors = 0usize;
    let t_start = std::time::Instant::now();
    // Scans and depth frames wait until the odometry up to 0.1 s after them is in (to
    // interpolate the pose at their stamp); of one stamp, depth frames go first.
    let mut held: Vec<Held> = Vec::new();
    let lookahead = |use_odom: bool| if use_odom { 0.1 } else { 0.0 };
    let mut release = |held: &mut Vec<Held>,
                       until: Option<Stamp>,
                       odom: &idtrack_track::OdomBuffer,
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
                    if let Err(e) = tracker.add_depth(&d, info, &camera_mount, odom.at(d.stamp)) {
                        depth_errors += 1;
                        if depth_errors <= 3 {
                            eprintln!("warning: {src}: depth frame skipped: {e}");
                        }
                    }
                }
                Held::Scan(scan) => {
                    let i = idx;
                    idx += 1;
                    let tracks =
                        match tracker.process_scan(&scan, &laser_mount, odom.at(scan.stamp)) {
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
                        let p = idtrack_track::legs::base_to_laser(&laser_mount, t.x, t.y);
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
            SensorMessage::Odometry(r) if !a.no_odom => {
                if !use_odom {
                    use_odom = true;
                    eprintln!("{src}: an idtrack run: using its odometry (--no-odom to ignore it)");
                }
                odom.push(r.stamp, r.odom);
            }
            SensorMessage::CameraInfo { info, .. } if a.camera.is_some() => {
                camera_info = Some(info)
            }
            SensorMessage::Depth(d) if a.camera.is_some() => held.push(Held::Depth(d)),
            SensorMessage::Scan(s) => held.push(Held::Scan(s)),
            _ => return Ok(()),
        }
        let until = stamp + (-lookahead(use_odom));
        release(&mut held, Some(until), &odom, &camera_info)
    })
    .with_context(|| format!("reading {src}"))?;
    release(&mut held, None, &odom, &camera_info)?;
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
