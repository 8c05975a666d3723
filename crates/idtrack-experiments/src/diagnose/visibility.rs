//! `idtrack diagnose visibility`: who leaves the robot's view, and for how long. A scenario run
//! with the ground-truth controller; per person, the share of frames the laser hits their legs,
//! the hidden stretches (no leg hit) longer than 2 s, the share of frames their face is in the
//! image, and the longest stretch standing still (to spot people jammed in a doorway rather than
//! waiting as planned).

use idtrack_core::RunMessage;
use idtrack_sim::{GroundTruthController, Scenario, Simulator};
use std::io::Write;

/// Hidden stretches shorter than this are occlusions by passers-by, not leaving the view.
const LONG_HIDDEN_S: f64 = 2.0;

#[derive(Default)]
struct PersonStats {
    frames: usize,
    laser: usize,
    face: usize,
    hidden_since: Option<f64>,
    long_hidden: Vec<(f64, f64)>,
    still_since: Option<f64>,
    longest_still: f64,
    /// Where and from when the longest still stretch was.
    still_at: (f64, f64, f64),
    last: Option<(f64, f64)>,
}

/// Runs `scenario` (a built-in name or a file; cut to `duration_s`) for each of `seeds` and
/// writes one line per person and seed.
pub fn visibility(
    scenario: &str,
    seeds: &[u64],
    duration_s: Option<f64>,
    out: &mut dyn Write,
) -> anyhow::Result<()> {
    let name = scenario;
    let mut sc = Scenario::load(name)?;
    if let Some(d) = duration_s {
        sc.duration_s = d.min(sc.duration_s);
    }
    writeln!(out,
        "{name}: person, seed, laser-visible %, face-visible %, hidden > {LONG_HIDDEN_S} s (start-end), longest still (s, from when, where)"
    )?;
    for &seed in seeds {
        let mut sim = Simulator::new(&sc, seed)?;
        let mut ctrl = GroundTruthController::for_scenario(&sc);
        let mut st: Vec<PersonStats> = sc.people.iter().map(|_| Default::default()).collect();
        let mut t_end = 0.0;
        while !sim.is_done() {
            for m in sim.step(&mut ctrl) {
                let RunMessage::GroundTruth(g) = m else {
                    continue;
                };
                let t = g.stamp.secs_f64();
                t_end = t;
                for (s, p) in st.iter_mut().zip(&g.people) {
                    s.frames += 1;
                    s.laser += p.visible_to_laser as usize;
                    s.face += p.face_visible as usize;
                    match (p.visible_to_laser, s.hidden_since) {
                        (false, None) => s.hidden_since = Some(t),
                        (true, Some(t0)) => {
                            if t - t0 > LONG_HIDDEN_S {
                                s.long_hidden.push((t0, t));
                            }
                            s.hidden_since = None;
                        }
                        _ => {}
                    }
                    let moved = s.last.is_none_or(|(x, y)| (p.x - x).hypot(p.y - y) > 0.02);
                    if moved {
                        s.last = Some((p.x, p.y));
                        s.still_since = None;
                    } else {
                        let t0 = *s.still_since.get_or_insert(t);
                        if t - t0 > s.longest_still {
                            s.longest_still = t - t0;
                            s.still_at = (t0, p.x, p.y);
                        }
                    }
                }
            }
        }
        for (s, p) in st.iter_mut().zip(&sc.people) {
            if let Some(t0) = s.hidden_since.take() {
                if t_end - t0 > LONG_HIDDEN_S {
                    s.long_hidden.push((t0, t_end));
                }
            }
            let pct = |n: usize| 100.0 * n as f64 / s.frames.max(1) as f64;
            let hidden: Vec<String> = s
                .long_hidden
                .iter()
                .map(|(a, b)| format!("{a:.0}-{b:.0}"))
                .collect();
            writeln!(
                out,
                "  {:<15} {seed}  {:5.1}  {:5.1}  [{}]  {:.1} (from {:.0} s at {:.1}, {:.1})",
                p.name,
                pct(s.laser),
                pct(s.face),
                hidden.join(" "),
                s.longest_still,
                s.still_at.0,
                s.still_at.1,
                s.still_at.2
            )?;
        }
    }
    Ok(())
}
