//! `idtrack diagnose soak`: one closed-loop run for hours of simulated time at full sensor rates
//! through the runtime pipeline, sampling the process's memory and every collection the pipeline
//! holds (tracks, the static map, the fusion's maps), to show they stay flat.

use super::Rig;
use crate::pipeline::pipeline;
use crate::runner::{follow_mode, scenario, RunSettings};
use crate::Method;
use idtrack_sim::{FaceSet, Simulator};
use std::collections::BTreeMap;
use std::sync::Arc;

/// What to run.
#[derive(Debug, Clone)]
pub struct SoakOptions {
    pub exp: String,
    pub method: Method,
    pub seed: u64,
    /// Simulated seconds.
    pub seconds: f64,
    /// A sample every this many simulated seconds.
    pub every_s: f64,
    pub camera_rate_hz: Option<f64>,
}

/// One sample.
#[derive(Debug, Clone, PartialEq)]
pub struct SoakSample {
    pub t_s: f64,
    /// Resident memory of the process, MiB (Linux `/proc/self/statm`; NaN elsewhere).
    pub rss_mib: f64,
    /// Entries of each collection of the pipeline ([`idtrack_pipeline::Pipeline::held`]).
    pub held: BTreeMap<String, usize>,
}

fn rss_mib() -> f64 {
    let page = 4096.0;
    std::fs::read_to_string("/proc/self/statm")
        .ok()
        .and_then(|s| s.split_whitespace().nth(1)?.parse::<f64>().ok())
        .map_or(f64::NAN, |p| p * page / (1024.0 * 1024.0))
}

/// Runs the scenario (its people walk their loops again and again) for `seconds`, the robot
/// driven by `method`'s follower, faces from the measured face model on the rendered images.
pub fn soak(
    o: &SoakOptions,
    progress: &mut dyn FnMut(&SoakSample),
) -> anyhow::Result<Vec<SoakSample>> {
    let settings = RunSettings {
        duration_s: Some(o.seconds),
        camera_rate_hz: o.camera_rate_hz,
        methods: vec![o.method],
    };
    let mut sc = scenario(&o.exp, &settings)?;
    sc.duration_s = o.seconds;
    let mode = follow_mode(&sc)?;
    let target = sc.target.clone().unwrap_or_default();
    let fallback = idtrack_fusion::FollowMode::FollowTarget(target.clone());
    let mut sim = Simulator::with_faces(&sc, o.seed, Arc::new(FaceSet::embedded()?))?;
    let drive = mode.is_some();
    let p = pipeline(o.method, &sim, Some(&mode.unwrap_or(fallback)))?;
    let mut rig = Rig::new(&sc, &sim, p, drive, target, o.seed)?;
    let mut out = Vec::new();
    let mut next = 0.0;
    while !sim.is_done() {
        sim.step(&mut rig);
        let t = sim.time();
        if t + 1e-9 >= next {
            next += o.every_s;
            let s = SoakSample {
                t_s: t,
                rss_mib: rss_mib(),
                held: rig.robot.held(),
            };
            progress(&s);
            out.push(s);
        }
    }
    Ok(out)
}

/// The samples as CSV: `t_s,rss_mib,<every collection>`.
pub fn to_csv(samples: &[SoakSample]) -> String {
    let keys: Vec<&String> = samples
        .first()
        .map(|s| s.held.keys().collect())
        .unwrap_or_default();
    let mut s = String::from("t_s,rss_mib");
    for k in &keys {
        s.push(',');
        s.push_str(k);
    }
    s.push('\n');
    for x in samples {
        s.push_str(&format!("{:.1},{:.2}", x.t_s, x.rss_mib));
        for k in &keys {
            s.push_str(&format!(",{}", x.held.get(*k).copied().unwrap_or(0)));
        }
        s.push('\n');
    }
    s
}

/// The growth of each series from the end of the first tenth of the run to its end, and the
/// largest value: a flat run has growth near 0 everywhere.
pub fn growth(samples: &[SoakSample]) -> Vec<(String, f64, f64, f64)> {
    let Some(last) = samples.last() else {
        return vec![];
    };
    let early = &samples[(samples.len() / 10).min(samples.len() - 1)];
    let mut v = vec![(
        "rss_mib".to_string(),
        early.rss_mib,
        last.rss_mib,
        samples.iter().map(|s| s.rss_mib).fold(f64::NAN, f64::max),
    )];
    for k in last.held.keys() {
        let at = |s: &SoakSample| s.held.get(k).copied().unwrap_or(0) as f64;
        v.push((
            k.clone(),
            at(early),
            at(last),
            samples.iter().map(at).fold(0.0, f64::max),
        ));
    }
    v
}
