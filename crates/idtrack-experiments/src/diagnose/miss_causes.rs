//! `idtrack diagnose miss-causes`: why the laser misses people. Every scan of a simulated
//! scenario (ground-truth controller), every person, classified by the first stage that lost them,
//! binned by range. Prints, per role (the followed target / everyone else) and 1 m range bin:
//! - `hidden`: no beam hits a leg (`GroundTruthPerson::visible_to_laser` false), split by what the
//!   beams at the legs' bearings hit first: the target, another person, or the room/furniture;
//! - visible but no laser person within 0.5 m, by the first stage that lost them:
//!   `few` (every segment with a leg return has fewer than `min_points`), `merged` (leg returns
//!   only in segments that are mostly something else, or wider than `max_segment_width`),
//!   `clf` (a clean leg segment, leg probability below `min_confidence`), `pair` (a leg above the
//!   threshold, but pairing made no person of it: a single leg below `single_leg_min_confidence`),
//!   `other` (a person was made but more than 0.5 m off);
//! - `det`: a laser person within 0.5 m; `trk`: a confirmed laser-only track within 0.5 m;
//! - `1leg`: visible with returns on one leg only (the other hidden behind it or by something).
//!
//! Then the leg probability of the clean leg segments by range (how far the simulated legs are from
//! what the forest learned), and the same for the target.

use anyhow::Context;
use idtrack_core::{LegDetection, RunMessage, SensorMessage};
use idtrack_track::{
    compute_features, pair_legs, segment_scan, LegClassifier, PersonTracker, SegmentConfig,
    TrackerConfig,
};
use nalgebra::Point2;
use std::io::Write;
use std::sync::Arc;

/// Leg radius of the simulator's people (`idtrack_sim::world::LEG_RADIUS`) plus range noise.
const LEG_HIT_RADIUS: f64 = 0.06 + 0.05;
const BINS: usize = 7;

#[derive(Default, Clone, Copy)]
struct Row {
    n: u32,
    hid_target: u32,
    hid_person: u32,
    hid_static: u32,
    few: u32,
    merged_person: u32,
    merged_static: u32,
    clf: u32,
    pair: u32,
    other: u32,
    det: u32,
    trk: u32,
    one_leg: u32,
    vis_trk: u32,
}

/// What to run.
#[derive(Debug, Clone)]
pub struct MissCausesOptions {
    /// A built-in scenario name or a scenario file.
    pub scenario: String,
    pub seed: u64,
    /// Count scans from this time on, seconds (the tracker runs from the start).
    pub from_s: f64,
    /// Stop at this time, seconds.
    pub to_s: f64,
    /// A leg classifier file (default: the committed forest).
    pub model: Option<std::path::PathBuf>,
    /// A tracker configuration file, JSON (default: the default configuration).
    pub config: Option<std::path::PathBuf>,
}

/// Runs the scenario with the ground-truth controller and writes the two tables per role.
pub fn miss_causes(o: &MissCausesOptions, out: &mut dyn Write) -> anyhow::Result<()> {
    let (name, seed, t0, t1) = (&o.scenario, o.seed, o.from_s, o.to_s);
    let model: Arc<dyn LegClassifier> = match &o.model {
        Some(p) => idtrack_track::load_classifier(p)?,
        None => Arc::new(idtrack_track::RandomForest::default_model()),
    };
    let cfg: TrackerConfig = match &o.config {
        Some(p) => {
            let text =
                std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?;
            serde_json::from_str(&text).with_context(|| format!("parsing {}", p.display()))?
        }
        None => TrackerConfig::default(),
    };
    let mut sc = idtrack_sim::Scenario::load(name)?;
    sc.camera.images = false;
    let target = sc.target.clone();
    let mut sim = idtrack_sim::Simulator::new(&sc, seed)?;
    let mut ctl = idtrack_sim::GroundTruthController::for_scenario(&sc);
    let mount = sim.laser_mount();
    let mut tracker = PersonTracker::with_classifier(cfg, model.clone())?;
    let lc = cfg.legs;
    let all_segs = SegmentConfig {
        min_points: 1,
        max_points: 0,
        ..lc.segment
    };
    // [role][bin]
    let mut rows = [[Row::default(); BINS]; 2];
    // Leg probability of clean segments: [role][bin][decile of p].
    let mut phist = [[[0u32; 10]; BINS]; 2];
    // Points per clean leg segment: [role][bin] sum and count.
    let mut npts = [[(0u64, 0u64); BINS]; 2];
    while !sim.is_done() && sim.time() < t1 {
        let msgs = sim.step(&mut ctl);
        let Some(scan) = msgs.iter().find_map(|m| match m {
            RunMessage::Sensor(SensorMessage::Scan(s)) => Some(s.clone()),
            _ => None,
        }) else {
            continue;
        };
        let Some(gt) = msgs.iter().find_map(|m| match m {
            RunMessage::GroundTruth(g) if g.stamp == scan.stamp => Some(g.clone()),
            _ => None,
        }) else {
            continue;
        };
        let odom = sim.robot().odom;
        let tracks = tracker.process_scan(&scan, &mount, Some(odom))?;
        if sim.time() < t0 {
            continue;
        }
        let (_, lpose) = sim.last_scan().expect("a scan was just taken");
        // Leg centres of everyone, laser frame.
        let legs: Vec<[Point2<f64>; 2]> = sim
            .people()
            .iter()
            .map(|p| {
                let l = p.legs();
                [0, 1].map(|k| lpose.inverse_transform_point(Point2::new(l[k][0], l[k][1])))
            })
            .collect();
        let centres: Vec<Point2<f64>> = gt
            .people
            .iter()
            .map(|p| lpose.inverse_transform_point(Point2::new(p.x, p.y)))
            .collect();
        let seg = segment_scan(&scan, &all_segs, "scan")?;
        // Owner of each return of each segment: Some((person, leg)) when within a leg's radius.
        let owner = |q: &Point2<f64>| -> Option<(usize, usize)> {
            for (i, l) in legs.iter().enumerate() {
                for (k, c) in l.iter().enumerate() {
                    if (q - c).norm() < LEG_HIT_RADIUS {
                        return Some((i, k));
                    }
                }
            }
            None
        };
        let owners: Vec<Vec<Option<(usize, usize)>>> = seg
            .segments
            .iter()
            .map(|s| s.points.iter().map(owner).collect())
            .collect();
        // The detector's output, as the tracker sees it.
        let mut dets = Vec::new();
        let mut widths = Vec::new();
        let mut seg_p = vec![None; seg.segments.len()];
        for (si, s) in seg.segments.iter().enumerate() {
            let n = s.len();
            if n < lc.segment.min_points
                || (s.points[0] - s.points[n - 1]).norm() > lc.max_segment_width
                || s.centroid().coords.norm() > lc.max_range
            {
                continue;
            }
            let f = compute_features(s, &scan);
            let p = model.probability(&f);
            seg_p[si] = Some(p);
            if p >= lc.min_confidence {
                let c = s.centroid();
                dets.push(LegDetection {
                    x: c.x,
                    y: c.y,
                    confidence: p,
                });
                widths.push(f.0[3]);
            }
        }
        let people = pair_legs(&dets, &widths, scan.stamp, &cfg.pairing);
        let tracks_l: Vec<Point2<f64>> = tracks
            .iter()
            .map(|t| idtrack_track::legs::base_to_laser(&mount, t.x, t.y))
            .collect();
        for (i, p) in gt.people.iter().enumerate() {
            let role = usize::from(Some(&p.name) != target.as_ref());
            let r = centres[i].coords.norm();
            let bin = (r as usize).min(BINS - 1);
            let row = &mut rows[role][bin];
            row.n += 1;
            let near = |q: &Point2<f64>| (q - centres[i]).norm() <= 0.5;
            let tracked = tracks_l.iter().any(near);
            row.trk += tracked as u32;
            if !p.visible_to_laser {
                // What the beams towards the legs hit first.
                let mut by = 2;
                for c in &legs[i] {
                    let ang = c.y.atan2(c.x);
                    let k = ((ang - scan.angle_min as f64) / scan.angle_increment as f64).round()
                        as i64;
                    let k = k.rem_euclid(scan.ranges.len() as i64) as usize;
                    let rr = scan.ranges[k] as f64;
                    if !rr.is_finite() {
                        continue;
                    }
                    let q = Point2::new(rr * ang.cos(), rr * ang.sin());
                    match owner(&q) {
                        Some((j, _)) if Some(&gt.people[j].name) == target.as_ref() => by = 0,
                        Some(_) => by = by.min(1),
                        None => {}
                    }
                }
                match by {
                    0 => row.hid_target += 1,
                    1 => row.hid_person += 1,
                    _ => row.hid_static += 1,
                }
                continue;
            }
            row.vis_trk += tracked as u32;
            let mut leg_hits = [0u32; 2];
            for o in owners.iter().flatten().flatten() {
                if o.0 == i {
                    leg_hits[o.1] += 1;
                }
            }
            row.one_leg += (leg_hits[0] == 0 || leg_hits[1] == 0) as u32;
            if people
                .iter()
                .any(|q| near(&Point2::new(q.detection.x, q.detection.y)))
            {
                row.det += 1;
                continue;
            }
            // Segments holding this person's leg returns.
            let mut any_enough = false;
            let mut clean = false;
            let mut merged_with_person = false;
            let mut best_p: f64 = 0.0;
            for (si, s) in seg.segments.iter().enumerate() {
                let own = &owners[si];
                let mine = own.iter().filter(|o| o.is_some_and(|o| o.0 == i)).count();
                if mine == 0 {
                    continue;
                }
                if s.len() < lc.segment.min_points {
                    continue;
                }
                any_enough = true;
                let others = own.iter().filter(|o| o.is_some_and(|o| o.0 != i)).count();
                let pure = 2 * mine > s.len();
                if !pure || seg_p[si].is_none() {
                    merged_with_person |= others > 0;
                    continue;
                }
                clean = true;
                best_p = best_p.max(seg_p[si].unwrap_or(0.0));
            }
            if !any_enough {
                row.few += 1;
            } else if !clean {
                if merged_with_person {
                    row.merged_person += 1
                } else {
                    row.merged_static += 1
                }
            } else if best_p < lc.min_confidence {
                row.clf += 1;
            } else if best_p < cfg.pairing.single_leg_min_confidence {
                row.pair += 1;
            } else {
                row.other += 1;
            }
        }
        // Leg probability of every clean one-person leg segment.
        for (si, s) in seg.segments.iter().enumerate() {
            let Some(p) = seg_p[si] else { continue };
            let own = &owners[si];
            let Some(Some((i, _))) = own.first() else {
                continue;
            };
            let mine = own.iter().filter(|o| o.is_some_and(|o| o.0 == *i)).count();
            if 2 * mine <= s.len() {
                continue;
            }
            let role = usize::from(Some(&gt.people[*i].name) != target.as_ref());
            let bin = (s.centroid().coords.norm() as usize).min(BINS - 1);
            phist[role][bin][((p * 10.0) as usize).min(9)] += 1;
            npts[role][bin].0 += s.len() as u64;
            npts[role][bin].1 += 1;
        }
    }
    for (role, label) in ["target", "others"].iter().enumerate() {
        writeln!(
            out,
            "\n## {name} seed {seed}, {t0}-{t1} s, {label}: person-scans by range (laser frame)"
        )?;
        writeln!(out, "| range m | scans | hidden: by target | by person | by room | visible | few pts | merged w/ person | merged w/ room | clf p<thr | pairing | other | laser person | one leg only | confirmed track (all) | track (visible) |")?;
        writeln!(
            out,
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
        )?;
        let mut tot = Row::default();
        for (b, r) in rows[role].iter().enumerate() {
            if r.n == 0 {
                continue;
            }
            add(&mut tot, r);
            print_row(out, &format!("{b}-{}", b + 1), r)?;
        }
        print_row(out, "all", &tot)?;
    }
    for (role, label) in ["target", "others"].iter().enumerate() {
        writeln!(out, "\n{label}: leg probability of clean leg segments (% per decile 0-0.1 .. 0.9-1), mean points per segment")?;
        for b in 0..BINS {
            let h = &phist[role][b];
            let n: u32 = h.iter().sum();
            if n == 0 {
                continue;
            }
            let pct: Vec<String> = h
                .iter()
                .map(|c| format!("{:3.0}", 100.0 * *c as f64 / n as f64))
                .collect();
            let below = h[..(lc.min_confidence * 10.0) as usize].iter().sum::<u32>();
            writeln!(
                out,
                "{b}-{} m: n {n:5} | {} | below {:.2}: {:4.1} % | {:.1} pts",
                b + 1,
                pct.join(" "),
                lc.min_confidence,
                100.0 * below as f64 / n as f64,
                npts[role][b].0 as f64 / npts[role][b].1.max(1) as f64
            )?;
        }
    }
    Ok(())
}

fn add(t: &mut Row, r: &Row) {
    t.n += r.n;
    t.hid_target += r.hid_target;
    t.hid_person += r.hid_person;
    t.hid_static += r.hid_static;
    t.few += r.few;
    t.merged_person += r.merged_person;
    t.merged_static += r.merged_static;
    t.clf += r.clf;
    t.pair += r.pair;
    t.other += r.other;
    t.det += r.det;
    t.trk += r.trk;
    t.one_leg += r.one_leg;
    t.vis_trk += r.vis_trk;
}

fn print_row(out: &mut dyn Write, label: &str, r: &Row) -> std::io::Result<()> {
    let vis = r.n - r.hid_target - r.hid_person - r.hid_static;
    let pc = |v: u32, of: u32| format!("{v} ({:.0}%)", 100.0 * v as f64 / of.max(1) as f64);
    writeln!(
        out,
        "| {label} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
        r.n,
        pc(r.hid_target, r.n),
        pc(r.hid_person, r.n),
        pc(r.hid_static, r.n),
        pc(vis, r.n),
        pc(r.few, vis),
        pc(r.merged_person, vis),
        pc(r.merged_static, vis),
        pc(r.clf, vis),
        pc(r.pair, vis),
        pc(r.other, vis),
        pc(r.det, vis),
        pc(r.one_leg, vis),
        pc(r.trk, r.n),
        pc(r.vis_trk, vis),
    )
}
