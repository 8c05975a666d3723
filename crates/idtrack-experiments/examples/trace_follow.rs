//! Trace one closed-loop run second by second: where the target really is (base frame), whether
//! its face is visible, what the method believes, and what the follower commands.
//! `cargo run --release -p idtrack-experiments --example trace_follow -- exp5 snnts [seconds] [camera_hz] [seed]`
//! (owned by the fusion engineer; a diagnostic, not part of the experiments).
//! `TRACE_WINDOW=84,90` also prints every scan in that time window: the people (ground truth,
//! base frame), the tracker's fused detections and every track (tentative ones too), to see how
//! the anonymous tracker swaps ids.
mod common;
use common::{exp_and_method, truth_and_scan, Rig};
use idtrack_experiments::pipeline::pipeline;
use idtrack_experiments::runner::{follow_mode, scenario, RunSettings};
use idtrack_experiments::Method;
use idtrack_pipeline::Pipeline;
use idtrack_sim::{FaceSet, Simulator};
use std::sync::Arc;

fn main() -> anyhow::Result<()> {
    let a: Vec<String> = std::env::args().collect();
    let (exp, method) = exp_and_method(&a, Method::Snnts);
    let dur: Option<f64> = a.get(3).and_then(|s| s.parse().ok());
    let cam: Option<f64> = a.get(4).and_then(|s| s.parse().ok()).filter(|v| *v > 0.0);
    let seed: u64 = a.get(5).and_then(|s| s.parse().ok()).unwrap_or(1);
    let settings = RunSettings {
        duration_s: dur,
        camera_rate_hz: cam,
        methods: vec![method],
    };
    let sc = scenario(&exp, &settings)?;
    let mode = follow_mode(&sc)?;
    let target = std::env::var("TRACE_TARGET")
        .ok()
        .or(sc.target.clone())
        .unwrap_or_default();
    let fallback = idtrack_fusion::FollowMode::FollowTarget(target.clone());
    let face_set = Arc::new(FaceSet::embedded()?);
    let mut sim = Simulator::with_faces(&sc, seed, face_set)?;
    let drive = mode.is_some();
    let p = pipeline(method, &sim, Some(&mode.unwrap_or(fallback)))?;
    let mut rig = Rig::new(&sc, &sim, p, drive, target.clone(), seed)?;
    let window: Option<(f64, f64)> = std::env::var("TRACE_WINDOW").ok().and_then(|w| {
        let (a, b) = w.split_once(',')?;
        Some((a.parse().ok()?, b.parse().ok()?))
    });
    let mut next = 0.0;
    println!("   t | target gt r/brg  face | est(target) r/brg conf tid | others | cmd v w stop");
    while !sim.is_done() {
        let msgs = sim.step(&mut rig);
        let Some((gt, scan)) = truth_and_scan(&msgs) else {
            continue;
        };
        let t = gt.stamp.secs_f64();
        let scanned = scan.is_some();
        if let (Some((a, b)), true) = (window, scanned) {
            if t >= a && t <= b {
                print_scan(t, gt, &rig.robot);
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
        println!(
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
        );
    }
    println!(
        "known faces {} of the target {}; diagnostics {:?}",
        rig.known_faces_seen,
        rig.target_faces_seen,
        rig.robot.diagnostics()
    );
    Ok(())
}

/// One scan of `TRACE_WINDOW`: truth, detections, tracks (base frame, x/y in metres).
fn print_scan(t: f64, gt: &idtrack_core::GroundTruthFrame, p: &Pipeline) {
    let Some(tr) = p.tracker() else { return };
    let gtb = gt.people_in_base();
    let truth: Vec<String> = gtb
        .iter()
        .map(|g| format!("{}({:.2},{:.2})", &g.1[..3], g.2, g.3))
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
    println!(
        "  {t:6.2} truth {} | dets {} | tracks {}",
        truth.join(" "),
        dets.join(" "),
        tracks.join(" ")
    );
}

/// The first three letters of the true person nearest to (x, y) within `gate` metres, else "?".
fn nearest_truth<'a>(gtb: &[(u32, &'a str, f64, f64)], x: f64, y: f64, gate: f64) -> &'a str {
    gtb.iter()
        .map(|g| ((g.2 - x).hypot(g.3 - y), g.1))
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .filter(|g| g.0 < gate)
        .map_or("?", |g| &g.1[..3])
}
