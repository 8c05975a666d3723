//! `idtrack diagnose unnamed`: why a method leaves people unnamed in a closed-loop run. Every scan,
//! each person the paper's scoring calls missed or unidentified (no estimate anywhere carries
//! their name, and no foreign name covers them) is put down to one cause:
//! * `no track`: no output track within the gate (`tentative only`: the tracker has one, not yet
//!   confirmed);
//! * `neighbour's name`: the only tracks within the gate carry the names of people standing there;
//! * an unnamed track within the gate, and then (improved fusion: from its evidence for the person)
//!   - `worn down`: the track held enough evidence for the name earlier, decay or other faces'
//!     exclusion took it below `min_evidence`;
//!   - `below min_evidence`: some evidence, never enough;
//!   - `face recognised, not assigned`: a face of the person was recognised after the track was
//!     born, none went to this track;
//!   - `face in view, not recognised`: the person's face was in the camera's view (ground truth)
//!     after the track was born, the recogniser never named it;
//!   - `face never in view`: since the track was born.
//!
//! For the improved fusion each cause is split by what elimination knew of the name: `never
//! recognised`, `known, below the session minimum` (less than `elimination_min_session_evidence`),
//! `stale` (no track held it for more than `elimination_max_unheld_s`), or `recent` (it could have
//! been guessed). Also printed: how long the track had been unnamed, and how many other unnamed
//! tracks and free names there were.

use super::{method_pipeline, start_run, truth_and_scan, Runs};
use crate::Method;
use idtrack_fusion::ImprovedConfig;
use idtrack_sim::FaceSet;
use std::collections::{BTreeMap, HashMap};
use std::io::Write;
use std::sync::Arc;

const GATE: f64 = 0.75;

fn bucket(s: f64) -> &'static str {
    match s {
        s if s < 1.0 => "a <1 s",
        s if s < 3.0 => "b 1-3 s",
        s if s < 10.0 => "c 3-10 s",
        s if s < 30.0 => "d 10-30 s",
        _ => "e >=30 s",
    }
}

#[derive(Default)]
struct Tally {
    person_scans: u64,
    missed: u64,
    causes: BTreeMap<String, u64>,
    unnamed_for: BTreeMap<&'static str, u64>,
    context: BTreeMap<String, u64>,
}

impl Tally {
    fn add(&mut self, o: &Tally) {
        self.person_scans += o.person_scans;
        self.missed += o.missed;
        for (k, v) in &o.causes {
            *self.causes.entry(k.clone()).or_default() += v;
        }
        for (k, v) in &o.unnamed_for {
            *self.unnamed_for.entry(k).or_default() += v;
        }
        for (k, v) in &o.context {
            *self.context.entry(k.clone()).or_default() += v;
        }
    }

    fn print(&self, label: &str, out: &mut dyn Write) -> std::io::Result<()> {
        let pct = |n: u64| 100.0 * n as f64 / self.person_scans.max(1) as f64;
        writeln!(
            out,
            "{label}: missed/unidentified {:.1} % of {} person-scans",
            pct(self.missed),
            self.person_scans
        )?;
        for (c, n) in &self.causes {
            writeln!(
                out,
                "    {c:58} {:5.1} % of person-scans ({:4.1} % of the missed)",
                pct(*n),
                100.0 * *n as f64 / self.missed.max(1) as f64
            )?;
        }
        writeln!(
            out,
            "  unnamed track's time unnamed: {:?}",
            self.unnamed_for
        )?;
        writeln!(
            out,
            "  context (unnamed tracks / free names at the miss): {:?}",
            self.context
        )
    }
}

/// Runs every seed of `runs` with `method` (the improved fusion configured as `improved`) and
/// writes, per seed and for all seeds, the share of person-scans missed for each cause, how long
/// the unnamed tracks had been unnamed and the context; per seed also when each person's face was
/// first in view, first recognised and first named.
pub fn unnamed(
    runs: &Runs,
    method: Method,
    improved: &ImprovedConfig,
    out: &mut dyn Write,
) -> anyhow::Result<()> {
    let (exp, dur) = (&runs.exp, runs.duration_s);
    let face_set = Arc::new(FaceSet::embedded()?);
    let mut all = Tally::default();
    for &seed in &runs.seeds {
        let fallback = |_: &str| idtrack_fusion::FollowMode::FollowClosest;
        let (_, mut sim, mut rig) =
            start_run(exp, seed, dur, method, &face_set, fallback, |sim, mode| {
                method_pipeline(method, improved, sim, mode)
            })?;
        let mut t = Tally::default();
        // Per track: first scan it was output; last scan it carried a name.
        let mut born: HashMap<u64, f64> = HashMap::new();
        let mut last_named: HashMap<u64, f64> = HashMap::new();
        // Per (track, name): most evidence ever held.
        let mut max_ev: HashMap<(u64, String), f64> = HashMap::new();
        // Per person: last scan with the face in the camera's view (ground truth).
        let mut face_in_view: HashMap<String, f64> = HashMap::new();
        // Per person: first scan with the face in view; first recognised; first named (output).
        let mut firsts: BTreeMap<String, [f64; 3]> = BTreeMap::new();
        while !sim.is_done() {
            let msgs = sim.step(&mut rig);
            let Some((gt, Some(stamp))) = truth_and_scan(&msgs) else {
                continue;
            };
            let now = stamp.secs_f64();
            for p in &gt.people {
                let f = firsts.entry(p.name.clone()).or_insert([f64::NAN; 3]);
                if f[0].is_nan() && p.face_visible {
                    f[0] = now;
                }
                if f[1].is_nan() && rig.last_face.contains_key(&p.name) {
                    f[1] = now;
                }
            }
            for p in &gt.people {
                if p.face_visible {
                    face_in_view.insert(p.name.clone(), now);
                }
            }
            let gtb = gt.people_in_base();
            let people = rig.robot.people(stamp);
            let imp = rig.robot.improved();
            let all_tracks = rig
                .robot
                .tracker()
                .map(|tr| tr.all_tracks())
                .unwrap_or_default();
            for p in &people {
                let Some(id) = p.track_id else { continue };
                born.entry(id).or_insert(now);
                if p.name.is_some() {
                    last_named.insert(id, now);
                }
                if let Some(f) = imp {
                    for g in &gtb {
                        let v = f.evidence_of(id, g.1);
                        let e = max_ev.entry((id, g.1.to_string())).or_default();
                        *e = e.max(v);
                    }
                }
            }
            for p in &people {
                if let Some(f) = p.name.as_deref().and_then(|n| firsts.get_mut(n)) {
                    if f[2].is_nan() {
                        f[2] = now;
                    }
                }
            }
            let unnamed_tracks = people.iter().filter(|p| p.name.is_none()).count();
            let shown: Vec<&str> = people.iter().filter_map(|p| p.name.as_deref()).collect();
            let free_names = gtb
                .iter()
                .filter(|g| !shown.contains(&g.1))
                .filter(|g| {
                    imp.and_then(|f| f.session_name(g.1)).is_some_and(|(e, _)| {
                        e >= imp.unwrap().config().elimination_min_session_evidence
                    })
                })
                .count();
            for g in &gtb {
                t.person_scans += 1;
                let (name, gx, gy) = (g.1, g.2, g.3);
                if shown.contains(&name) {
                    continue;
                }
                let within: Vec<&idtrack_core::IdentifiedPerson> = people
                    .iter()
                    .filter(|p| (p.x - gx).hypot(p.y - gy) <= GATE)
                    .collect();
                let foreign = within.iter().any(|p| match p.name.as_deref() {
                    Some(n) => !gtb
                        .iter()
                        .any(|h| h.1 == n && (h.2 - p.x).hypot(h.3 - p.y) <= GATE),
                    None => false,
                });
                if foreign {
                    continue; // incorrect, not missed
                }
                t.missed += 1;
                let unnamed = within.iter().filter(|p| p.name.is_none()).min_by(|a, b| {
                    let d = |p: &&&idtrack_core::IdentifiedPerson| (p.x - gx).hypot(p.y - gy);
                    d(a).total_cmp(&d(b))
                });
                let cause = match unnamed {
                    None if !within.is_empty() => "neighbour's name".to_string(),
                    None => {
                        if all_tracks
                            .iter()
                            .any(|k| (k.x - gx).hypot(k.y - gy) <= GATE)
                        {
                            "no track (tentative only)".to_string()
                        } else {
                            "no track".to_string()
                        }
                    }
                    Some(p) => {
                        let id = p.track_id.unwrap_or(u64::MAX);
                        let b = born.get(&id).copied().unwrap_or(now);
                        let since = last_named.get(&id).copied().unwrap_or(b);
                        *t.unnamed_for.entry(bucket(now - since)).or_default() += 1;
                        *t.context
                            .entry(format!("{unnamed_tracks} unnamed, {free_names} free"))
                            .or_default() += 1;
                        let face_seen = rig.last_face.get(name).is_some_and(|s| *s >= b);
                        let in_view = face_in_view.get(name).is_some_and(|s| *s >= b);
                        let why = match imp {
                            Some(f) => {
                                let min = f.config().min_evidence;
                                let ev = f.evidence_of(id, name);
                                let mx =
                                    max_ev.get(&(id, name.to_string())).copied().unwrap_or(0.0);
                                if ev >= min {
                                    "evidence enough, not named"
                                } else if mx >= min {
                                    "worn down"
                                } else if ev > 0.0 {
                                    "below min_evidence"
                                } else if face_seen {
                                    "face recognised, not assigned"
                                } else if in_view {
                                    "face in view, not recognised"
                                } else {
                                    "face never in view"
                                }
                            }
                            None if face_seen => "face recognised, not assigned",
                            None if in_view => "face in view, not recognised",
                            None => "face never in view",
                        };
                        let elim = match imp {
                            Some(f) => {
                                let c = f.config();
                                match f.session_name(name) {
                                    Some((e, _)) if e < c.elimination_min_session_evidence => {
                                        "known, below the session minimum"
                                    }
                                    None => "never recognised",
                                    Some((_, h))
                                        if stamp.secs_since(h) > c.elimination_max_unheld_s =>
                                    {
                                        "stale"
                                    }
                                    Some(_) => "recent",
                                }
                            }
                            None => "-",
                        };
                        format!("unnamed track: {why} [{elim}] {name}")
                    }
                };
                *t.causes.entry(cause).or_default() += 1;
            }
        }
        t.print(&format!("seed {seed}"), out)?;
        for (n, f) in &firsts {
            writeln!(out,
                "  {n:16} face first in view {:6.1} s, first recognised {:6.1} s, first named {:6.1} s",
                f[0], f[1], f[2]
            )?;
        }
        all.add(&t);
    }
    all.print("all", out)?;
    Ok(())
}
