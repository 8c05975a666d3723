//! `idtrack track-sim`: laser-only, depth-only and fused tracking on simulated scenarios, scored
//! with CLEAR-MOT.
use super::{load_model, read_config};
use anyhow::{Context, Result};
use clap::Args;
use idtrack_core::{Stamp, Track};
use idtrack_track::PersonTracker;
use std::io::Write;
use std::path::PathBuf;

#[derive(Args)]
pub struct TrackSimArgs {
    /// Scenarios (built-in names or TOML files).
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "exp1,exp2,exp3,exp4,exp5"
    )]
    pub scenarios: Vec<String>,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Stop each run after this many simulated seconds (default: the scenario's duration).
    #[arg(long, value_parser = crate::args::positive)]
    pub seconds: Option<f64>,
    /// CLEAR-MOT matching distance, metres.
    #[arg(long, default_value_t = 0.75, value_parser = crate::args::positive)]
    pub max_dist: f64,
    /// Also write the table as Markdown here.
    #[arg(long)]
    pub markdown: Option<PathBuf>,
    /// Diagnostics: write every reported track of every scored frame as CSV (scenario, sensors,
    /// stamp, id, world position, distance to the nearest visible / any person and to the nearest
    /// low static object) to find where false tracks come from.
    #[arg(long)]
    pub dump: Option<PathBuf>,
    /// Pipeline configuration file (TOML, as `identify --config`): its `[tracker]` section.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Leg model file (default: the built-in model).
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Give the tracker the last odometry message as is instead of interpolating to the stamp.
    #[arg(long)]
    pub odom_latest: bool,
    /// Laser scan rate, Hz (scenario default 12), to check the tracker at other scanners' rates.
    #[arg(long, value_parser = crate::args::positive)]
    pub laser_rate: Option<f64>,
}

/// One tracker variant being scored: its tracker and CLEAR-MOT accumulator.
struct Scored {
    name: &'static str,
    tracker: PersonTracker,
    acc: idtrack_eval::MotAccumulator,
    pending: Option<(Stamp, Vec<Track>)>,
}

impl Scored {
    fn score(
        &mut self,
        gt: &idtrack_core::GroundTruthFrame,
        laser: bool,
        depth: bool,
        dump: &mut Option<Dump>,
    ) -> Result<()> {
        let Some((_, tracks)) = self.pending.take_if(|(s, _)| *s == gt.stamp) else {
            return Ok(());
        };
        if let Some(d) = dump.as_mut() {
            d.write(self.name, gt, &tracks, laser, depth)?;
        }
        let vis: Vec<(u64, nalgebra::Point2<f64>)> = gt
            .people
            .iter()
            .filter(|p| (laser && p.visible_to_laser) || (depth && p.visible_to_camera))
            .map(|p| {
                let q = gt
                    .robot
                    .inverse_transform_point(nalgebra::Point2::new(p.x, p.y));
                (p.id as u64, q)
            })
            .collect();
        let hyps: Vec<(u64, nalgebra::Point2<f64>)> = tracks
            .iter()
            .map(|t| (t.id, nalgebra::Point2::new(t.x, t.y)))
            .collect();
        self.acc.update_points(&vis, &hyps)?;
        Ok(())
    }
}

/// `track-sim --dump`: every reported track with what is near it in the world.
struct Dump {
    w: std::io::BufWriter<std::fs::File>,
    scenario: String,
    /// Low static obstacles (what a 2D laser at leg height sees): footprint distance functions.
    statics: Vec<idtrack_sim::geom::Shape>,
}

impl Dump {
    fn write(
        &mut self,
        name: &str,
        gt: &idtrack_core::GroundTruthFrame,
        tracks: &[Track],
        laser: bool,
        depth: bool,
    ) -> Result<()> {
        for t in tracks {
            let w = gt.robot.transform_point(nalgebra::Point2::new(t.x, t.y));
            let near = |vis: bool| {
                gt.people
                    .iter()
                    .filter(|p| {
                        !vis || (laser && p.visible_to_laser) || (depth && p.visible_to_camera)
                    })
                    .map(|p| (p.x - w.x).hypot(p.y - w.y))
                    .fold(f64::INFINITY, f64::min)
            };
            let d_static = self
                .statics
                .iter()
                .map(|s| s.distance([w.x, w.y]).0)
                .fold(f64::INFINITY, f64::min);
            writeln!(
                self.w,
                "{},{name},{:.3},{},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3},{},{},{}",
                self.scenario,
                gt.stamp.secs_f64(),
                t.id,
                w.x,
                w.y,
                gt.robot.theta,
                near(true),
                near(false),
                d_static,
                t.x.hypot(t.y),
                t.age,
                t.hits,
                t.is_occluded as u8
            )?;
        }
        Ok(())
    }
}

/// Laser-only, depth-only and fused tracking on simulated scenarios, scored with CLEAR-MOT against
/// the people each sensor can see.
pub fn track_sim(a: TrackSimArgs) -> Result<()> {
    use idtrack_core::{RunMessage, SensorMessage};
    let cfg = read_config(&a.config)?;
    let model = load_model(&a.model)?;
    let mut rows = Vec::new();
    let mut dump_file = match &a.dump {
        Some(p) => {
            let mut w = std::io::BufWriter::new(
                std::fs::File::create(p).with_context(|| format!("creating {}", p.display()))?,
            );
            writeln!(w, "scenario,sensors,t,id,wx,wy,robot_theta,d_visible,d_person,d_static,range,age,hits,occluded")?;
            Some(w)
        }
        None => None,
    };
    for name in &a.scenarios {
        let mut sc = idtrack_sim::Scenario::load(name)?;
        if let Some(r) = a.laser_rate {
            sc.laser.rate_hz = r;
            sc.check()?;
        }
        let mut sim = idtrack_sim::Simulator::new(&sc, a.seed)?;
        let mut ctrl = idtrack_sim::GroundTruthController::for_scenario(&sc);
        let laser_mount = sim.laser_mount();
        let camera_mount = sim.camera_mount();
        let mut info = sim.camera_info();
        let mot = idtrack_eval::MotConfig {
            max_dist: a.max_dist,
            ..Default::default()
        };
        let mk = |name| -> Result<Scored> {
            Ok(Scored {
                name,
                tracker: PersonTracker::with_classifier(cfg, model.clone())?,
                acc: idtrack_eval::MotAccumulator::new(mot)?,
                pending: None,
            })
        };
        let (mut laser, mut depth, mut fused) = (mk("laser")?, mk("depth")?, mk("fused")?);
        let mut dump = dump_file.take().map(|w| Dump {
            w,
            scenario: name.clone(),
            statics: sim
                .static_prims()
                .iter()
                .filter(|p| p.z0 < laser_mount.z && p.z1 > laser_mount.z)
                .map(|p| p.shape)
                .collect(),
        });
        // Odometry (50 Hz) is interpolated to each sensor frame's stamp (see OdomBuffer);
        // `--odom-latest` uses the last message as is, for comparison.
        let mut odom_buf = idtrack_track::OdomBuffer::default();
        let mut last_odom = None;
        let odom_at =
            |s: Stamp, buf: &idtrack_track::OdomBuffer, last: Option<idtrack_core::Pose2D>| {
                if a.odom_latest {
                    last
                } else {
                    buf.at(s)
                }
            };
        let t0 = std::time::Instant::now();
        let limit = a.seconds.unwrap_or(f64::INFINITY);
        while !sim.is_done() && sim.time() < limit {
            for m in sim.step(&mut ctrl) {
                let m = match m {
                    RunMessage::Sensor(m) => m,
                    RunMessage::GroundTruth(gt) => {
                        laser.score(&gt, true, false, &mut dump)?;
                        depth.score(&gt, false, true, &mut dump)?;
                        fused.score(&gt, true, true, &mut dump)?;
                        continue;
                    }
                    RunMessage::Command { .. } => continue,
                };
                match &m {
                    SensorMessage::Odometry(r) => {
                        odom_buf.push(r.stamp, r.odom);
                        last_odom = Some(r.odom);
                    }
                    SensorMessage::CameraInfo { info: i, .. } => info = *i,
                    SensorMessage::Scan(s) => {
                        let odom = odom_at(s.stamp, &odom_buf, last_odom);
                        let t = laser.tracker.process_scan(s, &laser_mount, odom)?;
                        laser.pending = Some((s.stamp, t));
                        let t = fused.tracker.process_scan(s, &laser_mount, odom)?;
                        fused.pending = Some((s.stamp, t));
                    }
                    SensorMessage::Depth(d) => {
                        let odom = odom_at(d.stamp, &odom_buf, last_odom);
                        let t = depth.tracker.process_depth(d, &info, &camera_mount, odom)?;
                        depth.pending = Some((d.stamp, t));
                        fused.tracker.add_depth(d, &info, &camera_mount, odom)?;
                    }
                    SensorMessage::Rgb(_) | SensorMessage::Transforms { .. } => {}
                }
            }
        }
        dump_file = dump.map(|d| d.w);
        eprintln!(
            "{name}: {:.0} s simulated in {:.1} s",
            sim.time(),
            t0.elapsed().as_secs_f64()
        );
        for s in [&laser, &depth, &fused] {
            let st = s.tracker.stats();
            eprintln!(
                "  {}: {} legs, {} laser people, {} depth people, {} tracks created, {} confirmed",
                s.name,
                st.legs,
                st.laser_people,
                st.depth_people,
                st.tracks_created,
                st.tracks_confirmed
            );
            let m = s.acc.metrics();
            rows.push(format!(
                "| {name} | {} | {:.3} | {:.3} | {:.3} | {:.3} | {} | {} | {} | {} |",
                s.name,
                m.mota,
                m.motp,
                m.precision,
                m.recall,
                m.num_switches,
                m.num_false_positives,
                m.num_misses,
                m.num_frames
            ));
        }
    }
    let head = "| scenario | sensors | MOTA | MOTP (m) | precision | recall | ID switches | false positives | misses | frames |\n|---|---|---|---|---|---|---|---|---|---|";
    let table = format!("{head}\n{}\n", rows.join("\n"));
    print!("{table}");
    if let Some(p) = &a.markdown {
        std::fs::write(p, &table).with_context(|| format!("writing {}", p.display()))?;
    }
    Ok(())
}
