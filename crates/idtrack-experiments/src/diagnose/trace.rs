//! `idtrack diagnose trace`: one closed-loop run, second by second: where the target really is
//! (base frame), whether its face is visible, what the method believes, and what the follower
//! commands; optionally every scan of a time window with the tracker's detections and tracks, to
//! see how the anonymous tracker swaps ids.

use super::{truth_and_scan, Rig};
use crate::pipeline::pipeline;
use crate::runner::{follow_mode, scenario, RunSettings};
use crate::Method;
use idtrack_core::GroundTruthFrame;
use idtrack_pipeline::Pipeline;
use idtrack_sim::{FaceSet, Simulator};
use std::io::Write;
use std::sync::Arc;

/// What to trace.
#[derive(Debug, Clone)]
pub struct TraceOptions {
    /// A built-in scenario name or a scenario file.
    pub exp: String,
    pub method: Method,
    pub seed: u64,
    /// Cut the scenario to this many seconds.
    pub duration_s: Option<f64>,
    pub camera_rate_hz: Option<f64>,
    /// The person to watch (default: the scenario's target).
    pub target: Option<String>,
    /// Also print every scan between these times (seconds).
    pub window: Option<(f64, f64)>,
}

/// Runs the scenario and writes the trace to `out`: a header, one line per second, the window's
/// scans, and a closing line with the face counts and the pipeline's diagnostics.
pub fn trace(o: &TraceOptions, out: &mut dyn Write) -> anyhow::Result<()> {
    let settings = RunSettings {
        duration_s: o.duration_s,
        camera_rate_hz: o.camera_rate_hz,
        methods: vec![o.method],
    };
    let sc = scenario(&o.exp, &settings)?;
    let mode = follow_mode(&sc)?;
    let target = o.target.clone().or(sc.target.clone()).unwrap_or_default();
    let fallback = idtrack_fusion::FollowMode::FollowTarget(target.clone());
    let mut sim = Simulator::with_faces(&sc, o.seed, Arc::new(FaceSet::embedded()?))?;
    let drive = mode.is_some();
    let p = pipeline(o.method, &sim, Some(&mode.unwrap_or(fallback)))?;
    let mut rig = Rig::new(&sc, &sim, p, drive, target.clone(), o.seed)?;
    let mut next = 0.0;
    writeln!(
        out,
        "   t | target gt r/brg  face | est(target) r/brg conf tid | others | cmd v w stop"
    )?;
    while !sim.is_done() {
        let msgs = sim.step(&mut rig);
        let Some((gt, scan)) = truth_and_scan(&msgs) else {
            continue;
        };
        let t = gt.stamp.secs_f64();
        if let (Some((a, b)), true) = (o.window, scan.is_some()) {
            if t >= a && t <= b {
                print_scan(out, t, gt, &rig.robot)?;
            }
        }
        if t < next {
            continue;
        }
        next = t + 1.0;
        let gtp = gt.people.iter().find(|p| p.name == target);
        let gtb = gt.people_in_base();
        let tb = gtb.iter().find(|p| p.1 == target);
        let people = rig.robot.people(gt.stamp);
        let est = people
            .iter()
            .find(|p| p.name.as_deref() == Some(target.as_str()));
        let others: Vec<String> = people
            .iter()
            .filter(|p| p.name.as_deref() != Some(target.as_str()))
            .map(|p| {
                let truth = nearest_truth(&gtb, p.x, p.y, 0.75);
                format!(
                    "{}[{truth}]@{:.1}/{:.0}",
                    p.name.as_deref().unwrap_or("-"),
                    p.x.hypot(p.y),
                    p.y.atan2(p.x).to_degrees()
                )
            })
            .collect();
        let cmd = rig.last_command.as_ref();
        writeln!(
            out,
            "{t:5.1} | {:4.1} {:5.0} {:5} | {} | {} | {:5.2} {:5.2} {:?}",
            tb.map_or(f64::NAN, |p| p.2.hypot(p.3)),
            tb.map_or(f64::NAN, |p| p.3.atan2(p.2).to_degrees()),
            gtp.is_some_and(|p| p.face_visible),
            est.map_or("-".to_string(), |p| format!(
                "{:4.1} {:5.0} {:.2} {:?}",
                p.x.hypot(p.y),
                p.y.atan2(p.x).to_degrees(),
                p.name_confidence,
                p.track_id
            )),
            others.join(" "),
            cmd.map_or(0.0, |c| c.twist.linear),
            cmd.map_or(0.0, |c| c.twist.angular),
            cmd.and_then(|c| c.stop),
        )?;
    }
    writeln!(
        out,
        "known faces {} of the target {}; diagnostics {:?}",
        rig.known_faces_seen,
        rig.target_faces_seen,
        rig.robot.diagnostics()
    )?;
    Ok(())
}

/// One scan of the window: truth, detections, tracks (base frame, x/y in metres).
fn print_scan(
    out: &mut dyn Write,
    t: f64,
    gt: &GroundTruthFrame,
    p: &Pipeline,
) -> std::io::Result<()> {
    let Some(tr) = p.tracker() else {
        return Ok(());
    };
    let gtb = gt.people_in_base();
    let truth: Vec<String> = gtb
        .iter()
        .map(|g| format!("{}({:.2},{:.2})", short(g.1), g.2, g.3))
        .collect();
    let dets: Vec<String> = tr
        .last_detections()
        .iter()
        .map(|d| {
            format!(
                "({:.2},{:.2} L{}{} c{:.2})",
                d.detection.x,
                d.detection.y,
                d.legs,
                if d.detection.modality.depth {
                    format!("D{:.2}", d.detection.z)
                } else {
                    String::new()
                },
                d.detection.confidence
            )
        })
        .collect();
    let tracks: Vec<String> = tr
        .all_tracks()
        .iter()
        .map(|k| {
            let who = nearest_truth(&gtb, k.x, k.y, 0.5);
            format!(
                "#{}{}[{who}]({:.2},{:.2} v{:.2},{:.2} m{})",
                k.id,
                if k.confirmed { "" } else { "t" },
                k.x,
                k.y,
                k.vx,
                k.vy,
                k.misses
            )
        })
        .collect();
    writeln!(
        out,
        "  {t:6.2} truth {} | dets {} | tracks {}",
        truth.join(" "),
        dets.join(" "),
        tracks.join(" ")
    )
}

/// The first three characters of a name.
fn short(name: &str) -> String {
    name.chars().take(3).collect()
}

/// The short name of the true person nearest to (x, y) within `gate` metres, else "?".
fn nearest_truth(gtb: &[(u32, &str, f64, f64)], x: f64, y: f64, gate: f64) -> String {
    gtb.iter()
        .map(|g| ((g.2 - x).hypot(g.3 - y), g.1))
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .filter(|g| g.0 < gate)
        .map_or("?".to_string(), |g| short(g.1))
}
