//! `idtrack track-sim`: laser-only, depth-only and fused tracking on simulated scenarios, scored
//! with CLEAR-MOT in the world frame from the simulator's ground truth, with the false tracks per
//! frame and the share of them on static structure (walls, furniture) for moving robots. Only
//! the scorer knows the run is simulated: the tracker sees sensor messages and odometry.
use super::{load_model, read_config};
use anyhow::{Context, Result};
use clap::Args;
use idtrack_core::{Stamp, Track};
use idtrack_sim::StaticStructure;
use idtrack_track::PersonTracker;
use std::io::Write;
use std::path::PathBuf;

#[derive(Args)]
pub struct TrackSimArgs {
    /// Scenarios (built-in names or TOML files).
    #[arg(
        long,
        alias = "scenario",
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
    /// A false positive lies on static structure when its world position is within this of a
    /// wall or a piece of furniture (any height), metres.
    #[arg(long, default_value_t = 0.3, value_parser = crate::args::non_negative)]
    pub static_dist: f64,
    /// Also write the figures as JSON here (`-` for standard output, instead of the table).
    #[arg(long, value_name = "PATH")]
    pub json: Option<PathBuf>,
    #[command(flatten)]
    pub sensors: crate::sim::SensorOverrides,
}

/// One tracker variant being scored: its tracker, CLEAR-MOT accumulator and false positives.
struct Scored {
    name: &'static str,
    tracker: PersonTracker,
    acc: idtrack_eval::MotAccumulator,
    pending: Option<(Stamp, Vec<Track>)>,
    /// False positives, and those within `static_dist` of static structure.
    false_positives: u64,
    on_static: u64,
}

impl Scored {
    /// Score the pending tracks at this ground-truth frame, in the world frame: the tracks (base
    /// frame at the stamp) are placed with the true robot pose.
    fn score(
        &mut self,
        gt: &idtrack_core::GroundTruthFrame,
        (laser, depth): (bool, bool),
        statics: &(StaticStructure, f64),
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
            .map(|p| (p.id as u64, nalgebra::Point2::new(p.x, p.y)))
            .collect();
        let hyps: Vec<(u64, nalgebra::Point2<f64>)> = tracks
            .iter()
            .map(|t| {
                let w = gt.robot.transform_point(nalgebra::Point2::new(t.x, t.y));
                (t.id, w)
            })
            .collect();
        let events = self.acc.update_points(&vis, &hyps)?;
        for e in &events.events {
            if e.kind != idtrack_eval::MotEventKind::FalsePositive {
                continue;
            }
            self.false_positives += 1;
            if let Some((_, w)) = hyps.iter().find(|(id, _)| Some(*id) == e.hid) {
                let (structure, within) = statics;
                self.on_static += (structure.distance(w.x, w.y) <= *within) as u64;
            }
        }
        Ok(())
    }

    /// The figures of a finished run.
    fn row(&self, scenario: &str, static_dist: f64) -> Row {
        let m = self.acc.metrics();
        Row {
            scenario: scenario.to_string(),
            sensors: self.name,
            frames: m.num_frames,
            mota: m.mota,
            motp: m.motp,
            precision: m.precision,
            recall: m.recall,
            id_switches: m.num_switches,
            false_positives: m.num_false_positives,
            misses: m.num_misses,
            false_tracks_per_frame: m.num_false_positives as f64 / m.num_frames.max(1) as f64,
            static_false_positives: self.on_static,
            static_fp_share: if self.false_positives == 0 {
                f64::NAN
            } else {
                self.on_static as f64 / self.false_positives as f64
            },
            static_dist_m: static_dist,
        }
    }
}

/// One line of the table and of `--json`. Frames are scans for laser and fused, camera frames
/// for depth; a false positive is a reported track matched to no person the sensors can see.
#[derive(serde::Serialize)]
struct Row {
    scenario: String,
    sensors: &'static str,
    frames: u64,
    mota: f64,
    motp: f64,
    precision: f64,
    recall: f64,
    id_switches: u64,
    false_positives: u64,
    misses: u64,
    false_tracks_per_frame: f64,
    /// False positives within `static_dist_m` of static structure, and their share of all.
    static_false_positives: u64,
    static_fp_share: f64,
    static_dist_m: f64,
}

impl Row {
    fn markdown(&self) -> String {
        format!(
            "| {} | {} | {:.3} | {:.3} | {:.3} | {:.3} | {} | {} | {} | {} | {:.3} | {:.2} |",
            self.scenario,
            self.sensors,
            self.mota,
            self.motp,
            self.precision,
            self.recall,
            self.id_switches,
            self.false_positives,
            self.misses,
            self.frames,
            self.false_tracks_per_frame,
            self.static_fp_share
        )
    }
}

/// `track-sim --dump`: every reported track with what is near it in the world.
struct Dump {
    w: std::io::BufWriter<std::fs::File>,
    scenario: String,
    /// Static structure, and the laser's height: the dump gives the distance to what a 2D laser
    /// at leg height sees.
    statics: StaticStructure,
    laser_z: f64,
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
            let d_static = self.statics.distance_at_height(w.x, w.y, self.laser_z);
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
    let faces = a.sensors.faces()?;
    for name in &a.scenarios {
        let mut sc = idtrack_sim::Scenario::load(name)?;
        a.sensors.apply(&mut sc)?;
        let mut sim = idtrack_sim::Simulator::with_faces(&sc, a.seed, faces.clone())?;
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
                false_positives: 0,
                on_static: 0,
            })
        };
        let (mut laser, mut depth, mut fused) = (mk("laser")?, mk("depth")?, mk("fused")?);
        let mut dump = dump_file.take().map(|w| Dump {
            w,
            scenario: name.clone(),
            statics: sim.static_structure(),
            laser_z: laser_mount.z,
        });
        let statics = (sim.static_structure(), a.static_dist);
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
                        laser.score(&gt, (true, false), &statics, &mut dump)?;
                        depth.score(&gt, (false, true), &statics, &mut dump)?;
                        fused.score(&gt, (true, true), &statics, &mut dump)?;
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
                "  {}: {} legs, {} laser people, {} depth people, {} tracks created, {} confirmed, \
                 {} coasting track-scans withheld",
                s.name,
                st.legs,
                st.laser_people,
                st.depth_people,
                st.tracks_created,
                st.tracks_confirmed,
                st.withheld_unseen
            );
            let row = s.row(name, a.static_dist);
            // A variant whose sensor is off (`--no-camera`) has nothing to score.
            if row.frames > 0 {
                rows.push(row);
            }
        }
    }
    let head = format!(
        "| scenario | sensors | MOTA | MOTP (m) | precision | recall | ID switches | false positives | misses | frames | false tracks / frame | FP share on static (<= {} m) |\n|---|---|---|---|---|---|---|---|---|---|---|---|",
        a.static_dist
    );
    let lines: Vec<String> = rows.iter().map(Row::markdown).collect();
    let table = format!("{head}\n{}\n", lines.join("\n"));
    if !a.json.as_deref().is_some_and(crate::output::is_stdout) {
        print!("{table}");
    }
    if let Some(p) = &a.markdown {
        std::fs::write(p, &table).with_context(|| format!("writing {}", p.display()))?;
    }
    if let Some(j) = &a.json {
        let doc = serde_json::json!({
            "seed": a.seed,
            "max_dist_m": a.max_dist,
            "static_dist_m": a.static_dist,
            "rows": rows,
        });
        crate::output::write_text(j, &(serde_json::to_string_pretty(&doc)? + "\n"))?;
    }
    Ok(())
}
