//! What the closed-loop example diagnostics (`misnames`, `unnamed`, ...) share beside
//! `idtrack_experiments::diagnose`: argument helpers and the start of a run. Not an example itself
//! (Cargo builds only `examples/*.rs` and `*/main.rs`).
#![allow(dead_code)]

pub use idtrack_experiments::diagnose::{truth_and_scan, Rig};
use idtrack_fusion::FollowMode;
use idtrack_pipeline::Pipeline;
use idtrack_sim::{Scenario, Simulator};

/// The first two arguments of a diagnostic: the experiment (default exp5) and the method.
pub fn exp_and_method(
    a: &[String],
    default: idtrack_experiments::Method,
) -> (String, idtrack_experiments::Method) {
    let exp = a.get(1).cloned().unwrap_or("exp5".into());
    let method = a
        .get(2)
        .and_then(|s| idtrack_experiments::Method::from_key(s))
        .unwrap_or(default);
    (exp, method)
}

/// A comma-separated seed list (default the experiments' six seeds).
pub fn seed_list(arg: Option<&String>) -> Vec<u64> {
    arg.map_or("1,2,3,4,5,6", |s| s.as_str())
        .split(',')
        .filter_map(|s| s.parse().ok())
        .collect()
}

/// One seed of a diagnostic run: the simulator of `exp` (cut to `duration_s`) and the rig
/// driving it with the pipeline `make(sim, mode)` builds for it. Stationary experiments run the
/// follower in `fallback` mode and drop its commands.
pub fn start_run(
    exp: &str,
    seed: u64,
    duration_s: Option<f64>,
    method: idtrack_experiments::Method,
    face_set: &std::sync::Arc<idtrack_sim::FaceSet>,
    fallback: impl FnOnce(&str) -> FollowMode,
    make: impl FnOnce(&Simulator, &FollowMode) -> anyhow::Result<Pipeline>,
) -> anyhow::Result<(Scenario, Simulator, Rig)> {
    use idtrack_experiments::runner::{follow_mode, scenario, RunSettings};
    let settings = RunSettings {
        duration_s,
        camera_rate_hz: None,
        methods: vec![method],
    };
    let sc = scenario(exp, &settings)?;
    let mode = follow_mode(&sc)?;
    let sim = Simulator::with_faces(&sc, seed, face_set.clone())?;
    let target = sc.target.clone().unwrap_or_default();
    let drive = mode.is_some();
    let pipeline = make(&sim, &mode.unwrap_or_else(|| fallback(&target)))?;
    let rig = Rig::new(&sc, &sim, pipeline, drive, target, seed)?;
    Ok((sc, sim, rig))
}

/// The improved fusion's configuration with the changes named in `IMPROVED_OFF` switched off
/// (comma-separated: `pending` = `pending_face_s`, `apart` = `elimination_apart`, `revoke` =
/// `elimination_apart_revoke`), for an A/B
/// within one build.
pub fn improved_config_from_env() -> idtrack_fusion::ImprovedConfig {
    let off = std::env::var("IMPROVED_OFF").unwrap_or_default();
    let mut cfg = idtrack_fusion::ImprovedConfig::default();
    for k in off.split(',').map(str::trim).filter(|k| !k.is_empty()) {
        match k {
            "pending" => cfg.pending_face_s = 0.0,
            "apart" => cfg.elimination_apart = false,
            "revoke" => cfg.elimination_apart_revoke = false,
            _ => eprintln!("IMPROVED_OFF: unknown change `{k}` (pending, apart, revoke)"),
        }
    }
    cfg
}
