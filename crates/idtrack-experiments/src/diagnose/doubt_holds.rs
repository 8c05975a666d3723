//! `idtrack diagnose doubt-holds`: what the follower does while the target's name is in doubt, in
//! closed loop with the improved fusion. Every scan is put down to the follower's state (driving,
//! stopped because the identity is uncertain, stopped because the target is lost) and to where the
//! target's name is (on a track within 0.75 m of the true target, on a track elsewhere, on no
//! track). A stop on a name that sits elsewhere is the robot looking at the wrong person (the
//! search's hold on the target's doubtful track, `search_hold_last_track_s`); the longest such
//! stretch is printed.

use super::{start_run, truth_and_scan, Runs};
use crate::pipeline::improved_pipeline;
use crate::Method;
use idtrack_fusion::ImprovedConfig;
use idtrack_sim::FaceSet;
use std::collections::BTreeMap;
use std::io::Write;
use std::sync::Arc;

/// Within this distance of the true target (metres) its name is on the target.
const GATE: f64 = 0.75;

/// Runs every seed with the improved fusion configured as `cfg` and writes, per seed and for all
/// seeds, the share of scans in each (follower state, place of the name) pair.
pub fn doubt_holds(runs: &Runs, cfg: &ImprovedConfig, out: &mut dyn Write) -> anyhow::Result<()> {
    let face_set = Arc::new(FaceSet::embedded()?);
    let mut all: BTreeMap<String, u64> = BTreeMap::new();
    let mut total = 0u64;
    for &seed in &runs.seeds {
        let fallback = |t: &str| idtrack_fusion::FollowMode::FollowTarget(t.to_string());
        let (sc, mut sim, mut rig) = start_run(
            &runs.exp,
            seed,
            runs.duration_s,
            Method::Improved,
            &face_set,
            fallback,
            |sim, mode| improved_pipeline(cfg.clone(), sim, Some(mode)),
        )?;
        let target = sc.target.clone().unwrap_or_default();
        let mut tally: BTreeMap<String, u64> = BTreeMap::new();
        let mut scans = 0u64;
        // The longest stretch of scans stopped with the target's name elsewhere: (start, length s).
        let (mut run_start, mut longest) = (None::<f64>, (0.0, 0.0));
        while !sim.is_done() {
            let msgs = sim.step(&mut rig);
            let Some((gt, Some(stamp))) = truth_and_scan(&msgs) else {
                continue;
            };
            let now = stamp.secs_f64();
            scans += 1;
            let gtb = gt.people_in_base();
            let truth = gtb.iter().find(|g| g.1 == target);
            let people = rig.robot.people(stamp);
            let est = people
                .iter()
                .find(|p| p.name.as_deref() == Some(target.as_str()));
            let place = match (est, truth) {
                (None, _) => "name on no track",
                (Some(p), Some(g)) if (p.x - g.2).hypot(p.y - g.3) <= GATE => "name on the target",
                (Some(_), _) => "name elsewhere",
            };
            let state = match rig.last_command.as_ref().and_then(|c| c.stop) {
                None => "driving".to_string(),
                Some(r) => format!("stopped: {r:?}"),
            };
            let wrong_stop = state != "driving" && place == "name elsewhere";
            match (wrong_stop, run_start) {
                (true, None) => run_start = Some(now),
                (false, Some(s0)) => {
                    if now - s0 > longest.1 {
                        longest = (s0, now - s0);
                    }
                    run_start = None;
                }
                _ => {}
            }
            *tally.entry(format!("{state:34} {place}")).or_default() += 1;
        }
        if let Some(s0) = run_start {
            let end = sim.time();
            if end - s0 > longest.1 {
                longest = (s0, end - s0);
            }
        }
        writeln!(
            out,
            "seed {seed}: {scans} scans; longest stop with the name elsewhere {:.1} s from {:.1} s",
            longest.1, longest.0
        )?;
        for (k, n) in &tally {
            writeln!(out, "    {k:60} {:5.1} %", 100.0 * *n as f64 / scans as f64)?;
            *all.entry(k.clone()).or_default() += n;
        }
        total += scans;
    }
    writeln!(out, "all seeds ({total} scans):")?;
    for (k, n) in &all {
        writeln!(out, "    {k:60} {:5.1} %", 100.0 * *n as f64 / total as f64)?;
    }
    Ok(())
}
