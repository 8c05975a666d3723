//! Per-seed figures of the experiments (what `results.json` averages): for each experiment, method
//! and seed the MOTA, strict MOTA, target-correct frames, the anonymous tracker's MOTA and id
//! switches, and the closed-loop outcome. For checking that a change helps on every seed, not on
//! one. `cargo run --release -p idtrack-experiments --example seeds -- exp5 snnts,improved 1,2,3 [seconds]`
//! (a diagnostic, not part of the experiments; measured face model, two simulations at a time).
use idtrack_experiments::face_model::FaceModelParams;
use idtrack_experiments::runner::{model_faces, run_plan_parallel, Plan, RunSettings};
use idtrack_experiments::Method;

fn main() -> anyhow::Result<()> {
    let a: Vec<String> = std::env::args().collect();
    let exps: Vec<String> = a
        .get(1)
        .map_or("exp1,exp2,exp3,exp4,exp5", |s| s.as_str())
        .split(',')
        .map(str::to_string)
        .collect();
    let methods: Vec<Method> = a
        .get(2)
        .map(|s| s.split(',').filter_map(Method::from_key).collect())
        .unwrap_or_else(|| Method::ALL.to_vec());
    let seeds: Vec<u64> = a
        .get(3)
        .map_or("1,2,3", |s| s.as_str())
        .split(',')
        .filter_map(|s| s.parse().ok())
        .collect();
    let duration_s = a.get(4).and_then(|s| s.parse().ok());
    let jobs = std::env::var("JOBS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(2);
    let plan = Plan {
        exps,
        seeds,
        settings: RunSettings {
            duration_s,
            camera_rate_hz: None,
            methods,
        },
    };
    let t = std::time::Instant::now();
    let faces = model_faces(FaceModelParams::default_params());
    let r = run_plan_parallel(&plan, jobs, &faces, &|_| {})?;
    println!(
        "{:5} {:24} {:>4} | {:>6} {:>6} {:>6} | {:>6} {:>4} | {:>5} {:>6} | {:>5} {:>5} {:>5} {:>5}",
        "exp", "method", "seed", "MOTA", "strict", "target", "trMOTA", "trSw", "follow", "dist",
        "miss", "fp", "trFP", "clear"
    );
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
                println!(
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
                );
            }
            let n = seeds.len().max(1) as f64;
            println!(
                "{exp:5} {m:24} mean | {:6.1} {:6.1} {:6.1} | {:6.1}      | {:5.2} {:6.2}",
                sum[0] / n,
                sum[1] / n,
                sum[2] / n,
                sum[3] / n,
                sum[4] / n,
                sum[5] / n
            );
        }
    }
    eprintln!("{:.0} s wall", t.elapsed().as_secs_f64());
    Ok(())
}
