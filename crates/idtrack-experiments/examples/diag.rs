//! Diagnostics of one run: MOT counts per method. `cargo run --release -p idtrack-experiments
//! --example diag -- exp2 20 [camera_hz] [methods,comma,separated]`.
use idtrack_experiments::face_model::FaceModelParams;
use idtrack_experiments::runner::{model_faces, run_plan, Plan};
use idtrack_experiments::Method;

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let exp = args.get(1).cloned().unwrap_or("exp2".into());
    let dur: f64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(20.0);
    let cam: Option<f64> = args
        .get(3)
        .and_then(|s| s.parse().ok())
        .filter(|v: &f64| *v > 0.0);
    let methods: Vec<Method> = args
        .get(4)
        .map(|s| s.split(',').filter_map(Method::from_key).collect())
        .unwrap_or_else(|| Method::ALL.to_vec());
    let plan = Plan::short(&exp, dur, cam, methods);
    let t = std::time::Instant::now();
    let mut faces = model_faces(FaceModelParams::default_params());
    let r = run_plan(&plan, &mut faces, &mut |s| eprintln!("{s}"))?;
    eprintln!("total {:.1} s", t.elapsed().as_secs_f64());
    for (m, seeds) in &r.runs[&exp] {
        println!("{m}: {:?}", seeds[0].diagnostics);
        for (n, st) in &seeds[0].metrics.identity.per_person {
            println!(
                "   {n:16} present {} correct {} incorrect {} unidentified {} missed {} err {:.2}",
                st.frames_present,
                st.correct,
                st.incorrect,
                st.unidentified,
                st.missed,
                st.mean_abs_error_m
            );
        }
        let s = &seeds[0].metrics;
        println!(
            "{m:26} mota {:6.1} objs {:5} match {:5} fp {:5} miss {:5} sw {:4} motp {:.3} | err {:.2} cov {:.2} allok {:.2} inc {:.2} miss {:.2} tgt {:.2} | tracker mota {:.1} fp {} sw {} preds {}",
            100.0 * s.mot.mota,
            s.mot.num_objects,
            s.mot.num_matches,
            s.mot.num_false_positives,
            s.mot.num_misses,
            s.mot.num_switches,
            s.mot.motp,
            s.identity.mean_abs_error_m,
            s.identity.error_coverage,
            s.identity.frames_all_correct,
            s.identity.frames_incorrect,
            s.identity.frames_missed,
            s.identity.target_frames_correct,
            s.tracker_mot.as_ref().map_or(f64::NAN, |t| 100.0 * t.mota),
            s.tracker_mot.as_ref().map_or(0, |t| t.num_false_positives),
            s.tracker_mot.as_ref().map_or(0, |t| t.num_switches),
            s.tracker_mot.as_ref().map_or(0, |t| t.num_predictions),
        );
    }
    Ok(())
}
