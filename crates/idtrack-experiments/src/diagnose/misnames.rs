//! `idtrack diagnose misnames`: why a method has incorrect frames in a closed-loop run. Every
//! scan, each person scored `Incorrect` (the paper's "incorrectly tracked") is put down to what
//! made it so, and the position error is split the same way. The causes: the person's name sits
//! on a track near another person (`name on <who>`), or on a track with no person within the gate
//! (`name on ghost`, with how long that track has gone without a detection and how long it has
//! been a ghost), or another name sits on the person (`foreign name`). Names with less than the
//! improved fusion's `min_evidence` on their track are guesses by elimination; their episodes are
//! summed by what could have told them apart.

use super::{method_pipeline, start_run, truth_and_scan, Runs};
use crate::Method;
use idtrack_fusion::ImprovedConfig;
use idtrack_sim::FaceSet;
use std::collections::{BTreeMap, HashMap};
use std::io::Write;
use std::sync::Arc;

const GATE: f64 = 0.75;

#[derive(Default)]
struct Tally {
    scans: u64,
    incorrect_scans: u64,
    /// cause -> person-scans
    causes: BTreeMap<String, u64>,
    /// cause -> summed error (m) of the person whose name is misplaced
    err: BTreeMap<String, f64>,
    err_n: u64,
    err_sum: f64,
    /// ghost time-without-detection buckets
    ghost_misses: BTreeMap<&'static str, u64>,
    ghost_age: BTreeMap<&'static str, u64>,
}

/// One name guessed on one track.
#[derive(Default, Clone)]
struct Episode {
    start: f64,
    /// Since a track last held the name with evidence, s.
    gap: f64,
    /// The track's birth after that, s (negative: born before).
    birth_after_loss: f64,
    /// Distance from where the name was last held to where the track was born, m (world).
    birth_dist: f64,
    age: f64,
    free: usize,
    open: usize,
    scans: u64,
    correct: u64,
    other: u64,
    ghost: u64,
    /// Largest distance from its birth place in the track's first 1.5 s (world), m.
    disp: f64,
}

fn bucket(s: f64) -> &'static str {
    match s {
        s if s < 0.5 => "<0.5 s",
        s if s < 1.0 => "0.5-1 s",
        s if s < 2.0 => "1-2 s",
        s if s < 4.0 => "2-4 s",
        _ => ">=4 s",
    }
}

/// What to run.
#[derive(Debug, Clone)]
pub struct MisnamesOptions {
    pub runs: Runs,
    pub method: Method,
    /// The improved fusion's configuration (used when `method` is the improved fusion).
    pub improved: ImprovedConfig,
    /// Also print every incorrect scan on a ghost and every guess episode.
    pub verbose: bool,
}

/// Runs every seed and writes, per seed and for all, the share of scans with each cause and its
/// error sum, then the guess episodes and the ghosts' time without a detection.
pub fn misnames(o: &MisnamesOptions, out: &mut dyn Write) -> anyhow::Result<()> {
    let (exp, method, verbose, dur) = (&o.runs.exp, o.method, o.verbose, o.runs.duration_s);
    let face_set = Arc::new(FaceSet::embedded()?);
    let mut all = Tally::default();
    let mut all_episodes: Vec<Episode> = Vec::new();
    for &seed in &o.runs.seeds {
        // Stationary experiments: the follower runs (following the closest) but its commands
        // are dropped.
        let fallback = |_: &str| idtrack_fusion::FollowMode::FollowClosest;
        let (_, mut sim, mut rig) =
            start_run(exp, seed, dur, method, &face_set, fallback, |sim, mode| {
                method_pipeline(method, &o.improved, sim, mode)
            })?;
        let mut t = Tally::default();
        // Per track: stamp of its last scan within the gate of a true person.
        let mut last_near: HashMap<u64, f64> = HashMap::new();
        // Per track: stamp of its last scan with a detection.
        let mut last_hit: HashMap<u64, f64> = HashMap::new();
        // Per name: last scan a track held it with evidence (time, world position).
        let mut held: HashMap<String, (f64, f64, f64)> = HashMap::new();
        // Per track: first scan (time, world position).
        let mut born: HashMap<u64, (f64, f64, f64)> = HashMap::new();
        let mut episodes: BTreeMap<(u64, String), Episode> = BTreeMap::new();
        while !sim.is_done() {
            let msgs = sim.step(&mut rig);
            let Some((gt, Some(stamp))) = truth_and_scan(&msgs) else {
                continue;
            };
            let now = stamp.secs_f64();
            let gtb = gt.people_in_base();
            let people = rig.robot.people(stamp);
            let tracks = rig
                .robot
                .tracker()
                .map(|tr| tr.all_tracks())
                .unwrap_or_default();
            let imp = rig.robot.improved();
            let near = |x: f64, y: f64| {
                gtb.iter()
                    .map(|g| ((g.2 - x).hypot(g.3 - y), g.1))
                    .filter(|g| g.0 <= GATE)
                    .min_by(|a, b| a.0.total_cmp(&b.0))
            };
            for k in &tracks {
                if k.misses == 0 {
                    last_hit.insert(k.id, now);
                }
            }
            for p in &people {
                if let (Some(id), Some(_)) = (p.track_id, near(p.x, p.y)) {
                    last_near.insert(id, now);
                }
            }
            let world = |x: f64, y: f64| {
                let q = gt.robot.transform_point(nalgebra::Point2::new(x, y));
                (q.x, q.y)
            };
            if let Some(f) = imp {
                let is_guess = |p: &idtrack_core::IdentifiedPerson| {
                    matches!((p.track_id, p.name.as_deref()), (Some(id), Some(n))
                        if f.evidence_of(id, n) < f.config().min_evidence)
                };
                let open = people
                    .iter()
                    .filter(|p| p.name.is_none() || is_guess(p))
                    .count();
                let held_now: Vec<&str> = people
                    .iter()
                    .filter(|p| p.name.is_some() && !is_guess(p))
                    .filter_map(|p| p.name.as_deref())
                    .collect();
                let free = held
                    .keys()
                    .filter(|n| !held_now.contains(&n.as_str()))
                    .count();
                for p in &people {
                    let Some(id) = p.track_id else { continue };
                    let w = world(p.x, p.y);
                    born.entry(id).or_insert((now, w.0, w.1));
                    let Some(n) = p.name.as_deref() else { continue };
                    if !is_guess(p) {
                        held.insert(n.to_string(), (now, w.0, w.1));
                        continue;
                    }
                    let ep = episodes.entry((id, n.to_string())).or_insert_with(|| {
                        let h = held
                            .get(n)
                            .copied()
                            .unwrap_or((f64::NAN, f64::NAN, f64::NAN));
                        let b = born[&id];
                        Episode {
                            start: now,
                            gap: now - h.0,
                            birth_after_loss: b.0 - h.0,
                            birth_dist: (b.1 - h.1).hypot(b.2 - h.2),
                            age: now - b.0,
                            free,
                            open,
                            ..Default::default()
                        }
                    });
                    ep.scans += 1;
                    let b = born[&id];
                    if now - b.0 <= 1.5 {
                        ep.disp = ep.disp.max((w.0 - b.1).hypot(w.1 - b.2));
                    }
                    match near(p.x, p.y) {
                        Some((_, who)) if who == n => ep.correct += 1,
                        Some(_) => ep.other += 1,
                        None => ep.ghost += 1,
                    }
                }
            }
            t.scans += 1;
            let mut incorrect = false;
            for g in &gtb {
                let (gx, gy) = (g.2, g.3);
                let same: Vec<_> = people
                    .iter()
                    .filter(|p| p.name.as_deref() == Some(g.1))
                    .collect();
                let nearest = same
                    .iter()
                    .map(|p| ((p.x - gx).hypot(p.y - gy), *p))
                    .min_by(|a, b| a.0.total_cmp(&b.0));
                if let Some((d, _)) = nearest {
                    t.err_n += 1;
                    t.err_sum += d;
                }
                let mut causes = Vec::new();
                match nearest {
                    Some((d, _)) if d <= GATE => {}
                    Some((d, e)) => {
                        let guess = match (imp, e.track_id) {
                            (Some(f), Some(id)) => f.evidence_of(id, g.1) < f.config().min_evidence,
                            _ => false,
                        };
                        let kind = if guess { "guess" } else { "evidence" };
                        let c = match near(e.x, e.y) {
                            Some((_, who)) => format!("{}: name on {} ({kind})", g.1, who),
                            None => {
                                let misses = e
                                    .track_id
                                    .and_then(|id| last_hit.get(&id))
                                    .map_or(f64::INFINITY, |s| now - s);
                                let ghost_for = e
                                    .track_id
                                    .and_then(|id| last_near.get(&id))
                                    .map_or(f64::INFINITY, |s| now - s);
                                *t.ghost_misses.entry(bucket(misses)).or_default() += 1;
                                *t.ghost_age.entry(bucket(ghost_for)).or_default() += 1;
                                if verbose {
                                    writeln!(out,
                                        "  seed {seed} {now:6.1} {} on ghost #{:?} at {:.1} m from them, no detection for {misses:.1} s, ghost for {ghost_for:.1} s, conf {:.2} ({kind})",
                                        g.1, e.track_id, d, e.name_confidence
                                    )?;
                                }
                                format!("{}: name on ghost ({kind})", g.1)
                            }
                        };
                        *t.err.entry(c.clone()).or_default() += d;
                        causes.push(c);
                    }
                    None => {}
                }
                if nearest.is_none_or(|(d, _)| d > GATE) {
                    for e in &people {
                        let Some(n) = e.name.as_deref() else { continue };
                        if n == g.1 || (e.x - gx).hypot(e.y - gy) > GATE {
                            continue;
                        }
                        let explained = gtb
                            .iter()
                            .any(|h| h.1 == n && (h.2 - e.x).hypot(h.3 - e.y) <= GATE);
                        if !explained {
                            causes.push(format!("{}: foreign name {n}", g.1));
                            break;
                        }
                    }
                }
                if !causes.is_empty() {
                    incorrect = true;
                    // One cause per person-scan: the misplaced name first.
                    *t.causes.entry(causes[0].clone()).or_default() += 1;
                }
            }
            if incorrect {
                t.incorrect_scans += 1;
            }
        }
        writeln!(
            out,
            "seed {seed}: incorrect scans {:.1} % of {}, mean abs error {:.3} m",
            100.0 * t.incorrect_scans as f64 / t.scans.max(1) as f64,
            t.scans,
            t.err_sum / t.err_n.max(1) as f64
        )?;
        for (c, n) in &t.causes {
            writeln!(
                out,
                "    {c:42} {:5.1} % of scans, error sum {:7.1} m",
                100.0 * *n as f64 / t.scans as f64,
                t.err.get(c).copied().unwrap_or(0.0)
            )?;
        }
        if verbose {
            for ((id, n), e) in &episodes {
                writeln!(out,
                    "  guess {n:14} on #{id:<4} at {:6.1} s: {:4} scans, correct {:4} other {:4} ghost {:4} | name last held {:5.1} s before, track born {:5.1} s after that, {:4.1} m away; track age {:4.1} s; free names {} open tracks {} disp {:.2}",
                    e.start, e.scans, e.correct, e.other, e.ghost, e.gap, e.birth_after_loss, e.birth_dist, e.age, e.free, e.open, e.disp
                )?;
            }
        }
        all_episodes.extend(episodes.into_values());
        all.scans += t.scans;
        all.incorrect_scans += t.incorrect_scans;
        all.err_n += t.err_n;
        all.err_sum += t.err_sum;
        for (c, n) in t.causes {
            *all.causes.entry(c).or_default() += n;
        }
        for (c, n) in t.err {
            *all.err.entry(c).or_default() += n;
        }
        for (c, n) in t.ghost_misses {
            *all.ghost_misses.entry(c).or_default() += n;
        }
        for (c, n) in t.ghost_age {
            *all.ghost_age.entry(c).or_default() += n;
        }
    }
    writeln!(out,
        "all: incorrect scans {:.1} % of {}, mean abs error {:.3} m (error sum {:.0} m over {} person-scans)",
        100.0 * all.incorrect_scans as f64 / all.scans.max(1) as f64,
        all.scans,
        all.err_sum / all.err_n.max(1) as f64,
        all.err_sum,
        all.err_n
    )?;
    for (c, n) in &all.causes {
        writeln!(
            out,
            "    {c:42} {:5.1} % of scans, error sum {:7.1} m",
            100.0 * *n as f64 / all.scans as f64,
            all.err.get(c).copied().unwrap_or(0.0)
        )?;
    }
    // Guess episodes by whether the track could be the person: born within reach of where the
    // name was last held (1 m + 1.5 m/s * time since).
    for (label, f) in [
        (
            "all",
            Box::new(|_: &Episode| true) as Box<dyn Fn(&Episode) -> bool>,
        ),
        ("free names == 1", Box::new(|e: &Episode| e.free == 1)),
        ("free names >= 2", Box::new(|e: &Episode| e.free >= 2)),
        ("open tracks >= 2", Box::new(|e: &Episode| e.open >= 2)),
        (
            "reachable at birth",
            Box::new(|e: &Episode| e.birth_dist <= 1.0 + 1.5 * e.birth_after_loss.max(0.0)),
        ),
        (
            "not reachable at birth",
            Box::new(|e: &Episode| e.birth_dist > 1.0 + 1.5 * e.birth_after_loss.max(0.0)),
        ),
        ("name lost < 10 s", Box::new(|e: &Episode| e.gap < 10.0)),
        ("name lost >= 10 s", Box::new(|e: &Episode| e.gap >= 10.0)),
        (
            "track age at guess < 1 s",
            Box::new(|e: &Episode| e.age < 1.0),
        ),
        (
            "track age at guess >= 1 s",
            Box::new(|e: &Episode| e.age >= 1.0),
        ),
    ] {
        let sel: Vec<&Episode> = all_episodes.iter().filter(|e| f(e)).collect();
        let sum = |g: fn(&Episode) -> u64| sel.iter().map(|e| g(e)).sum::<u64>();
        writeln!(out,
            "  guesses {label:26}: {:4} episodes, {:6} scans: correct {:6} on another person {:6} on a ghost {:6}",
            sel.len(),
            sum(|e| e.scans),
            sum(|e| e.correct),
            sum(|e| e.other),
            sum(|e| e.ghost)
        )?;
    }
    writeln!(
        out,
        "  ghost person-scans by time without a detection: {:?}",
        all.ghost_misses
    )?;
    writeln!(
        out,
        "  ghost person-scans by time since near anyone:   {:?}",
        all.ghost_age
    )?;
    Ok(())
}
