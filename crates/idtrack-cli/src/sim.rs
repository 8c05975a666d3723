//! `idtrack sim` (run a scenario, record it, take snapshots) and `idtrack bench sim`.
use anyhow::Context;
use clap::Args;
use idtrack_core::{RunMessage, SensorMessage};
use idtrack_sim::{FaceSet, GroundTruthController, Scenario, Simulator};
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

/// Options shared by `sim`, `bench` and `track-sim`: which sensors to render and how fast.
#[derive(Args, Clone, Debug, Default)]
pub struct SensorOverrides {
    /// Override the scenario length, seconds.
    #[arg(long, value_parser = crate::args::positive)]
    pub duration: Option<f64>,
    /// Camera frame rate, Hz (scenario default 30).
    #[arg(long, value_parser = crate::args::positive)]
    pub camera_rate: Option<f64>,
    /// Laser scan rate, Hz (scenario default 12; 5-40).
    #[arg(long, value_parser = crate::args::positive)]
    pub laser_rate: Option<f64>,
    /// Laser field of view, degrees, centred ahead (scenario default 360; 90-360). The beam count
    /// stays unless `--laser-beams` is given, so the resolution changes with it.
    #[arg(long, value_parser = crate::args::positive)]
    pub laser_fov: Option<f64>,
    /// Laser beams per scan (the resolution, fov / beams, must be 0.1-1 deg).
    #[arg(long)]
    pub laser_beams: Option<usize>,
    /// Camera tilt, degrees, positive looks down (scenario default 0; `camera.mount.pitch_deg`).
    #[arg(long, allow_hyphen_values = true, value_parser = crate::args::finite)]
    pub camera_pitch: Option<f64>,
    /// Image size as WIDTHxHEIGHT (default 640x480).
    #[arg(long)]
    pub image_size: Option<String>,
    /// No camera at all (no images and no camera ground truth).
    #[arg(long)]
    pub no_camera: bool,
    /// Camera ground truth (face visibility) without rendering images: fast runs for face models.
    #[arg(long)]
    pub no_images: bool,
    /// RGB only, no depth image.
    #[arg(long)]
    pub no_depth: bool,
    /// No laser.
    #[arg(long)]
    pub no_laser: bool,
    /// A folder laid out as the repository's `data/faces/` whose photos the camera pastes on the
    /// people's heads (default: the photos built into idtrack).
    #[arg(long)]
    pub faces_dir: Option<PathBuf>,
}

impl SensorOverrides {
    pub(crate) fn apply(&self, sc: &mut Scenario) -> anyhow::Result<()> {
        if let Some(d) = self.duration {
            sc.duration_s = d;
        }
        if let Some(r) = self.camera_rate {
            sc.camera.rate_hz = r;
        }
        if let Some(r) = self.laser_rate {
            sc.laser.rate_hz = r;
        }
        if let Some(f) = self.laser_fov {
            sc.laser.fov_deg = f;
        }
        if let Some(n) = self.laser_beams {
            sc.laser.beams = n;
        }
        if let Some(p) = self.camera_pitch {
            sc.camera.mount.pitch_deg = p;
        }
        if let Some(s) = &self.image_size {
            let (w, h) = s
                .split_once('x')
                .and_then(|(w, h)| Some((w.parse().ok()?, h.parse().ok()?)))
                .with_context(|| format!("--image-size: expected WIDTHxHEIGHT, got `{s}`"))?;
            sc.camera.width = w;
            sc.camera.height = h;
        }
        if self.no_camera {
            sc.camera.enabled = false;
        }
        if self.no_images {
            sc.camera.images = false;
        }
        if self.no_depth {
            sc.camera.depth = false;
        }
        if self.no_laser {
            sc.laser.enabled = false;
        }
        sc.check()?;
        Ok(())
    }

    pub(crate) fn faces(&self) -> anyhow::Result<Arc<FaceSet>> {
        let set = match &self.faces_dir {
            Some(dir) => {
                FaceSet::from_dir(dir).with_context(|| format!("--faces-dir {}", dir.display()))?
            }
            None => FaceSet::embedded()?,
        };
        Ok(Arc::new(set))
    }
}

#[derive(Args)]
pub struct SimArgs {
    /// Scenario name (exp1..exp5) or path to a scenario TOML file.
    #[arg(long)]
    pub scenario: String,
    /// Random seed (same seed, same run).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Record every message (sensors, odometry, ground truth, commands) to this MCAP file.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Write PNG snapshots (top-down map, RGB, colourised depth) into this directory.
    #[arg(long)]
    pub snapshot: Option<PathBuf>,
    /// Number of snapshots, evenly spread over the run.
    #[arg(long, default_value_t = 4)]
    pub snapshots: usize,
    /// Snapshot at these times (seconds, comma separated) instead of evenly spread ones.
    #[arg(long, value_delimiter = ',', value_parser = crate::args::non_negative)]
    pub snapshot_at: Vec<f64>,
    #[command(flatten)]
    pub sensors: SensorOverrides,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// Run as a ROS 2 peer (crate idtrack-sim-ros2): publish the sensor topics, /odom, /tf,
    /// /tf_static and /clock at wall-clock pace and drive the robot from /cmd_vel.
    #[arg(long)]
    pub ros2: bool,
    /// With --ros2: simulated seconds per wall second.
    #[arg(long, default_value_t = 1.0, value_parser = crate::args::positive, requires = "ros2")]
    pub speed: f64,
    /// With --ros2: record the run (sensor messages, commands, ground truth) as DIR/run.mcap.
    #[arg(long, value_name = "DIR", requires = "ros2")]
    pub record: Option<PathBuf>,
    /// With --ros2: wall seconds to wait before the first step, for peers to discover it.
    #[arg(long, default_value_t = 2.0, value_parser = crate::args::non_negative, requires = "ros2")]
    pub warmup_s: f64,
}

#[derive(Args)]
pub struct BenchArgs {
    /// Scenarios (comma separated; default all built-in ones).
    #[arg(long, value_delimiter = ',')]
    pub scenario: Vec<String>,
    /// Simulated seconds per scenario (default: the whole scenario).
    #[arg(long, value_parser = crate::args::positive)]
    pub seconds: Option<f64>,
    /// Repetitions per scenario; the table shows medians.
    #[arg(long, default_value_t = 3)]
    pub repeats: usize,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    #[command(flatten)]
    pub sensors: SensorOverrides,
}

pub fn run(a: SimArgs) -> anyhow::Result<()> {
    let mut sc = Scenario::load(&a.scenario)?;
    a.sensors.apply(&mut sc)?;
    let faces = a.sensors.faces()?;
    let mut sim = Simulator::with_faces(&sc, a.seed, faces)?;
    if a.ros2 {
        return crate::sim_ros2::run(&a, sim);
    }
    let mut ctrl = GroundTruthController::for_scenario(&sc);
    let mut writer = match &a.out {
        Some(p) => Some(
            idtrack_io::run::RunWriter::create(p)
                .with_context(|| format!("creating {}", p.display()))?,
        ),
        None => None,
    };
    let mut snap_times: Vec<f64> = if !a.snapshot_at.is_empty() {
        a.snapshot_at.clone()
    } else if a.snapshot.is_some() {
        let n = a.snapshots.max(1);
        (0..n)
            .map(|i| sc.duration_s * (i as f64 + 0.5) / n as f64)
            .collect()
    } else {
        vec![]
    };
    snap_times.sort_by(f64::total_cmp);
    let mut snap_i = 0usize;
    let bar = crate::progress::bar(
        (sc.duration_s * 10.0) as u64,
        "(0.1 s)",
        format!("{} seed {}", sc.name, a.seed),
        a.quiet,
    );
    let started = Instant::now();
    let mut counts = [0u64; 8];
    let mut last_rgb = None;
    let mut last_depth = None;
    let mut snapshots_written = vec![];
    let mut mounts_written = false;
    while !sim.is_done() {
        let msgs = sim.step(&mut ctrl);
        // The sensor mounts as `/tf_static`, once, at the first stamp (`idtrack export` passes
        // them on).
        if let (Some(w), Some(first)) = (writer.as_mut(), msgs.first()) {
            if !mounts_written {
                w.write_mounts(first.stamp(), &sim.laser_mount(), &sim.camera_mount())
                    .context("writing the run")?;
                mounts_written = true;
            }
        }
        for m in &msgs {
            counts[kind_index(m)] += 1;
            if let Some(w) = writer.as_mut() {
                w.write(m).context("writing the run")?;
            }
        }
        for m in msgs {
            match m {
                RunMessage::Sensor(SensorMessage::Rgb(i)) => last_rgb = Some(i),
                RunMessage::Sensor(SensorMessage::Depth(d)) => last_depth = Some(d),
                _ => {}
            }
        }
        bar.set_position((sim.time() * 10.0) as u64);
        if let Some(dir) = &a.snapshot {
            // Snapshot on the first camera frame at or after each requested time.
            let fresh = last_rgb
                .as_ref()
                .map(|i: &idtrack_core::RgbImage| (i.stamp.secs_f64() - sim.time()).abs() < 1e-6)
                .unwrap_or(!sc.camera.enabled || !sc.camera.images);
            if snap_i < snap_times.len() && sim.time() >= snap_times[snap_i] && fresh {
                let files = idtrack_sim::snapshot::write_snapshot(
                    dir,
                    snap_i,
                    &sim,
                    last_rgb.as_ref(),
                    last_depth.as_ref(),
                )
                .with_context(|| format!("writing snapshot into {}", dir.display()))?;
                snapshots_written.extend(files);
                snap_i += 1;
            }
        }
    }
    bar.finish_and_clear();
    let wall = started.elapsed().as_secs_f64();
    println!(
        "{}: {:.1} s simulated in {:.1} s ({:.1}x real time), seed {}",
        sc.name,
        sc.duration_s,
        wall,
        sc.duration_s / wall.max(1e-9),
        a.seed
    );
    println!(
        "messages: {} scans, {} rgb, {} depth, {} odometry, {} ground truth, {} commands",
        counts[0], counts[1], counts[2], counts[4], counts[5], counts[6]
    );
    let st = sim.stats();
    if st.bumps > 0 {
        println!("robot bumper stops: {}", st.bumps);
    }
    if let Some(w) = writer {
        let s = w.finish().context("finishing the run file")?;
        println!(
            "wrote {} ({} messages, {:.1} MB)",
            a.out.as_ref().unwrap().display(),
            s.messages,
            s.bytes as f64 / 1e6
        );
    }
    for f in snapshots_written {
        println!("wrote {}", f.display());
    }
    Ok(())
}

fn kind_index(m: &RunMessage) -> usize {
    match m {
        RunMessage::Sensor(SensorMessage::Scan(_)) => 0,
        RunMessage::Sensor(SensorMessage::Rgb(_)) => 1,
        RunMessage::Sensor(SensorMessage::Depth(_)) => 2,
        RunMessage::Sensor(SensorMessage::CameraInfo { .. }) => 3,
        RunMessage::Sensor(SensorMessage::Odometry(_)) => 4,
        RunMessage::GroundTruth(_) => 5,
        RunMessage::Command { .. } => 6,
        RunMessage::Sensor(SensorMessage::Transforms { .. }) => 7,
    }
}

/// CPU time of this thread so far, seconds (Linux `/proc/thread-self/schedstat`), to separate the
/// simulator's cost from other processes competing for the machine.
fn thread_cpu_s() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: f64 = s.split_whitespace().next()?.parse().ok()?;
    Some(ns * 1e-9)
}

fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

pub fn bench(a: BenchArgs) -> anyhow::Result<()> {
    let names: Vec<String> = if a.scenario.is_empty() {
        Scenario::builtin_names()
            .into_iter()
            .map(String::from)
            .collect()
    } else {
        a.scenario.clone()
    };
    let faces = a.sensors.faces()?;
    println!(
        "idtrack bench sim: one core, all sensors rendered unless switched off; medians of {} runs",
        a.repeats.max(1)
    );
    println!(
        "{:<10} {:>7} {:>8} {:>8} {:>8} {:>9} {:>7} {:>7} {:>9} {:>10} {:>9}",
        "scenario",
        "sim s",
        "wall s",
        "x real",
        "cpu s",
        "x real",
        "scans",
        "frames",
        "laser ms",
        "camera ms",
        "world ms"
    );
    println!(
        "{:<10} {:>7} {:>8} {:>8} {:>8} {:>9}",
        "", "", "", "(wall)", "", "(cpu)"
    );
    for name in names {
        let mut sc = Scenario::load(&name)?;
        a.sensors.apply(&mut sc)?;
        if let Some(s) = a.seconds {
            sc.duration_s = s.min(sc.duration_s);
        }
        let (mut walls, mut cpus, mut lasers, mut cams, mut worlds) =
            (vec![], vec![], vec![], vec![], vec![]);
        let (mut scans, mut frames) = (0u64, 0u64);
        for _ in 0..a.repeats.max(1) {
            let mut sim = Simulator::with_faces(&sc, a.seed, faces.clone())?;
            let mut ctrl = GroundTruthController::for_scenario(&sc);
            let t = Instant::now();
            let c0 = thread_cpu_s();
            let (mut n_scans, mut n_frames) = (0u64, 0u64);
            sim.run_to_end(&mut ctrl, |m| {
                match m {
                    RunMessage::Sensor(SensorMessage::Scan(_)) => n_scans += 1,
                    RunMessage::Sensor(SensorMessage::Rgb(_)) => n_frames += 1,
                    _ => {}
                }
                std::hint::black_box(m);
            });
            walls.push(t.elapsed().as_secs_f64());
            if let (Some(a), Some(b)) = (c0, thread_cpu_s()) {
                cpus.push(b - a);
            }
            frames = n_frames;
            let st = sim.stats();
            let mut l: Vec<f64> = st.laser_ms.iter().map(|&x| x as f64).collect();
            let mut c: Vec<f64> = st.camera_ms.iter().map(|&x| x as f64).collect();
            let mut w: Vec<f64> = st.world_ms.iter().map(|&x| x as f64).collect();
            lasers.push(median(&mut l));
            cams.push(median(&mut c));
            worlds.push(median(&mut w));
            scans = n_scans;
        }
        let wall = median(&mut walls);
        let cpu = median(&mut cpus);
        println!(
            "{:<10} {:>7.1} {:>8.2} {:>7.1}x {:>8.2} {:>8.1}x {:>7} {:>7} {:>9.3} {:>10.3} {:>9.4}",
            sc.name,
            sc.duration_s,
            wall,
            sc.duration_s / wall,
            cpu,
            sc.duration_s / cpu,
            scans,
            frames,
            median(&mut lasers),
            median(&mut cams),
            median(&mut worlds)
        );
    }
    println!(
        "cpu s: this thread's CPU time (the machine may be shared); laser/camera ms: median wall time per \
         frame (camera = RGB + depth + faces); world ms: median per step (people, robot, controller)."
    );
    Ok(())
}
