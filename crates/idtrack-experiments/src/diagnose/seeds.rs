//! `idtrack diagnose seeds`: per-seed figures of the experiments (what `results.json` averages).
//! For each experiment, method and seed the MOTA, strict MOTA, target-correct frames, the
//! anonymous tracker's MOTA and id switches, and the closed-loop outcome, then the mean over the
//! seeds: for checking that a change helps on every seed, not on one. Measured face model.

use crate::face_model::FaceModelParams;
use crate::runner::{model_faces, run_plan_parallel, Plan, RunSettings};
use crate::Method;
use std::io::Write;

/// What to run.
#[derive(Debug, Clone)]
pub struct SeedsOptions {
    pub exps: Vec<String>,
    pub methods: Vec<Method>,
    pub seeds: Vec<u64>,
    /// Cut each scenario to this many seconds.
    pub duration_s: Option<f64>,
    /// Simulations at once (results do not depend on it).
    pub jobs: usize,
}

/// Runs the plan and writes the table to `out`: one line per experiment, method and seed, and a
/// `mean` line per experiment and method.
pub fn seeds(o: &SeedsOptions, out: &mut dyn Write) -> anyhow::Result<()> {
    let plan = Plan {
        exps: o.exps.clone(),
        seeds: o.seeds.clone(),
        settings: RunSettings {
            duration_s: o.duration_s,
            camera_rate_hz: None,
            methods: o.methods.clone(),
        },
    };
    let t = std::time::Instant::now();
    let faces = model_faces(FaceModelParams::default_params());
    let r = run_plan_parallel(&plan, o.jobs, &faces, &|_| {})?;
    writeln!(
        out,
        "{:5} {:24} {:>4} | {:>6} {:>6} {:>6} | {:>6} {:>4} | {:>5} {:>6} | {:>5} {:>5} {:>5} {:>5}",
        "exp", "method", "seed", "MOTA", "strict", "target", "trMOTA", "trSw", "follow", "dist",
        "miss", "fp", "trFP", "clear"
    )?;
    for (exp, methods) in &r.runs {
        for (m, seeds) in methods {
            let mut sum = [0.0f64; 6];
            for s in seeds {
                let f = s.flat();
                let g = |k: &str| f.get(k).copied().unwrap_or(f64::NAN);
                let v = [
                    100.0 * g("mota"),
                    100.0 * g("mota_strict"),
                    100.0 * g("target_frames_correct"),
                    100.0 * g("tracker_mota"),
                    g("following_at_end"),
                    g("final_target_distance_m"),
                ];
                for (a, b) in sum.iter_mut().zip(v) {
                    *a += b;
                }
                writeln!(
                    out,
                    "{exp:5} {m:24} {:>4} | {:6.1} {:6.1} {:6.1} | {:6.1} {:4.0} | {:>5} {:6.2} | {:5.0} {:5.0} {:5.0} {:5.2}",
                    s.seed,
                    v[0],
                    v[1],
                    v[2],
                    v[3],
                    g("tracker_num_switches"),
                    v[4],
                    v[5],
                    g("num_misses"),
                    g("num_false_positives"),
                    g("tracker_num_false_positives"),
                    g("min_clearance_m"),
                )?;
            }
            let n = seeds.len().max(1) as f64;
            writeln!(
                out,
                "{exp:5} {m:24} mean | {:6.1} {:6.1} {:6.1} | {:6.1}      | {:5.2} {:6.2}",
                sum[0] / n,
                sum[1] / n,
                sum[2] / n,
                sum[3] / n,
                sum[4] / n,
                sum[5] / n
            )?;
        }
    }
    eprintln!("{:.0} s wall", t.elapsed().as_secs_f64());
    Ok(())
}
