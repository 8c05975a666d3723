//! What each change of the improved fusion moves: the improved fusion with one change switched off
//! at a time (and SNNTS), all fed the SAME messages and faces. Exp 1-2: the robot stands; Exp 3-5:
//! the default improved fusion drives the robot and every variant watches the same data.
//! `cargo run --release -p idtrack-experiments --example ablation -- [seconds] [exp,exp,..] [seed,seed,..] [model|placeholder]`
//! (`placeholder`: the shaped, unmeasured face model with wrong names, a harder recogniser).
//! Env: `ABLATION_SET=appearance` (SNNTS, improved, improved + appearance only),
//! `ABLATION_DRIVER=appearance` (the appearance variant drives Exp 3-5). `ablation -- distances
//! EXPS SEEDS`: the appearance descriptor's distance distributions (see `distances`).
//! (owned by the fusion engineer; a diagnostic, not part of the experiments).
use idtrack_core::{RunMessage, SensorMessage};
use idtrack_experiments::face_model::FaceModelParams;
use idtrack_experiments::pipeline::{improved_pipeline, pipeline};
use idtrack_experiments::runner::{
    follow_mode, gallery_names, scenario, EndWatch, ModelFaces, Rig, RunSettings,
};
use idtrack_experiments::scoring::RunScorer;
use idtrack_experiments::Method;
use idtrack_fusion::{CameraGeometry, FollowMode, ImprovedConfig};
use idtrack_pipeline::Pipeline;
use idtrack_sim::{FaceSet, Simulator};
use std::sync::Arc;

fn variants() -> Vec<(&'static str, Option<ImprovedConfig>)> {
    let d = ImprovedConfig::default;
    vec![
        ("snnts (paper)", None),
        ("improved (all changes)", Some(d())),
        (
            "- assignment: per-track argmin (1)",
            Some(ImprovedConfig {
                assignment: false,
                ..d()
            }),
        ),
        (
            "- unique names (6)",
            Some(ImprovedConfig {
                unique_names: false,
                ..d()
            }),
        ),
        (
            "- fixed 15 deg gate (2)",
            Some(ImprovedConfig {
                min_gate_deg: 15.0,
                max_gate_deg: 15.0,
                ..d()
            }),
        ),
        (
            "- face-size range cue (3)",
            Some(ImprovedConfig {
                use_face_size: false,
                ..d()
            }),
        ),
        (
            "- occlusion check (4)",
            Some(ImprovedConfig {
                occlusion_check: false,
                ..d()
            }),
        ),
        (
            "- exclusion (5)",
            Some(ImprovedConfig {
                exclusion: 0.0,
                ..d()
            }),
        ),
        (
            "- evidence: last face wins (5)",
            Some(ImprovedConfig {
                max_evidence: 1.0,
                exclusion: 1.0,
                ..d()
            }),
        ),
        (
            "- re-identification (7)",
            Some(ImprovedConfig {
                handover_max_gap_s: 1e-3,
                ..d()
            }),
        ),
        (
            "- elimination (8)",
            Some(ImprovedConfig {
                elimination: false,
                ..d()
            }),
        ),
    ]
}

/// `ablation distances EXPS SEEDS`: the appearance descriptor's distances between images of one
/// person (at least 5 s apart) and of two people, per image and for means of 10 consecutive
/// images (what the fusion compares). People are placed at their true positions (the tracker is
/// left out, so the numbers are the descriptor's own) and skipped while within 0.8 m of another.
/// The default improved fusion drives the closed-loop experiments.
fn distances(exps: &[String], seeds: &[u64]) -> anyhow::Result<()> {
    use idtrack_fusion::appearance::extract;
    use idtrack_fusion::{AppearanceConfig, AppearanceDescriptor, AppearanceMean};
    let face_set = Arc::new(FaceSet::embedded()?);
    let cfg = AppearanceConfig::default();
    // (run, name, time, descriptor)
    let mut all: Vec<(usize, String, f64, AppearanceDescriptor)> = Vec::new();
    let mut run = 0;
    for exp in exps {
        for &seed in seeds {
            run += 1;
            let sc = scenario(exp, &RunSettings::default())?;
            let mut sim = Simulator::with_faces(&sc, seed, face_set.clone())?;
            let cm = sim.camera_mount();
            let cam = CameraGeometry::new(sim.camera_info(), cm);
            let driver = match follow_mode(&sc)? {
                Some(m) => vec![pipeline(Method::Improved, &sim, Some(&m))?],
                None => vec![],
            };
            let mut faces =
                ModelFaces::new(FaceModelParams::default_params(), gallery_names(), seed);
            let mut rig = Rig::new(&mut faces, driver, cm);
            while !sim.is_done() {
                let msgs = sim.step(&mut rig);
                let find = |f: &dyn Fn(&RunMessage) -> bool| msgs.iter().find(|m| f(m));
                let (
                    Some(RunMessage::Sensor(SensorMessage::Rgb(rgb))),
                    Some(RunMessage::Sensor(SensorMessage::Depth(depth))),
                    Some(RunMessage::GroundTruth(gt)),
                ) = (
                    find(&|m| matches!(m, RunMessage::Sensor(SensorMessage::Rgb(_)))),
                    find(&|m| matches!(m, RunMessage::Sensor(SensorMessage::Depth(_)))),
                    find(&|m| matches!(m, RunMessage::GroundTruth(_))),
                )
                else {
                    continue;
                };
                let people = gt.people_in_base();
                let alone = |p: &(u32, &str, f64, f64)| {
                    people
                        .iter()
                        .all(|q| q.0 == p.0 || (q.2 - p.2).hypot(q.3 - p.3) > 0.8)
                };
                let tracks: Vec<_> = people
                    .iter()
                    .filter(|p| alone(p))
                    .map(|p| {
                        idtrack_fusion::history::track(p.0 as u64, rgb.stamp, p.2, p.3, 0.0, 0.0)
                    })
                    .collect();
                for (id, d) in extract(rgb, depth, &cam, &tracks, &cfg)? {
                    if let (Ok(d), Some(p)) = (d, people.iter().find(|p| p.0 as u64 == id)) {
                        all.push((run, p.1.to_string(), rgb.stamp.secs_f64(), d));
                    }
                }
            }
            eprintln!("{exp} seed {seed}: {} descriptors so far", all.len());
        }
    }
    // Means of 10 consecutive images of one person (within 1 s).
    let mut means: Vec<(usize, String, f64, AppearanceDescriptor)> = Vec::new();
    let mut cur: Option<(usize, String, f64, AppearanceMean)> = None;
    let mut sorted: Vec<&(usize, String, f64, AppearanceDescriptor)> = all.iter().collect();
    sorted.sort_by(|a, b| (a.0, &a.1).cmp(&(b.0, &b.1)).then(a.2.total_cmp(&b.2)));
    for (r, n, t, d) in sorted {
        let fresh = !matches!(&cur, Some((cr, cn, ct, _)) if cr == r && cn == n && t - ct < 1.0);
        if fresh {
            cur = Some((*r, n.clone(), *t, AppearanceMean::new(0)));
        }
        let c = cur.as_mut().expect("set");
        c.3.add(d);
        if c.3.samples == 10 {
            means.push((c.0, c.1.clone(), c.2, c.3.descriptor().expect("samples")));
            cur = None;
        }
    }
    for (label, set, step) in [
        ("per image", &all, 7usize),
        ("means of 10 images", &means, 1),
    ] {
        let (mut same, mut diff) = (Vec::new(), Vec::new());
        let mut pairs: std::collections::BTreeMap<(String, String), Vec<f64>> = Default::default();
        let pick: Vec<_> = set.iter().step_by(step).collect();
        for (i, a) in pick.iter().enumerate() {
            for b in &pick[i + 1..] {
                if a.0 != b.0 || (a.2 - b.2).abs() < 5.0 {
                    continue;
                }
                let d = a.3.distance(&b.3);
                let key = if a.1 <= b.1 {
                    (a.1.clone(), b.1.clone())
                } else {
                    (b.1.clone(), a.1.clone())
                };
                pairs.entry(key).or_default().push(d);
                if a.1 == b.1 {
                    same.push(d)
                } else {
                    diff.push(d)
                }
            }
        }
        same.sort_by(f64::total_cmp);
        diff.sort_by(f64::total_cmp);
        let q = |v: &[f64], p: f64| {
            v.get(((v.len() as f64 - 1.0) * p) as usize)
                .copied()
                .unwrap_or(f64::NAN)
        };
        println!(
            "{label}: same person ({} pairs) median {:.2}, 90 % {:.2}, 95 % {:.2}, 99 % {:.2}, max {:.2}; different people ({} pairs) 1 % {:.2}, 5 % {:.2}, 10 % {:.2}, median {:.2}",
            same.len(), q(&same, 0.5), q(&same, 0.9), q(&same, 0.95), q(&same, 0.99), q(&same, 1.0),
            diff.len(), q(&diff, 0.01), q(&diff, 0.05), q(&diff, 0.1), q(&diff, 0.5)
        );
        for ((x, y), v) in &mut pairs {
            v.sort_by(f64::total_cmp);
            let q = |p: f64| v[((v.len() as f64 - 1.0) * p) as usize];
            println!(
                "  {x} / {y}: {} pairs, 1 % {:.2}, 5 % {:.2}, median {:.2}, 95 % {:.2}, 99 % {:.2}",
                v.len(),
                q(0.01),
                q(0.05),
                q(0.5),
                q(0.95),
                q(0.99)
            );
        }
        for thr in [2.0, 3.0, 4.0, 6.0] {
            let s = same.iter().filter(|d| **d <= thr).count() as f64 / same.len().max(1) as f64;
            let o = diff.iter().filter(|d| **d <= thr).count() as f64 / diff.len().max(1) as f64;
            println!(
                "  <= {thr}: same {:.1} %, different {:.2} %",
                100.0 * s,
                100.0 * o
            );
        }
    }
    Ok(())
}

fn main() -> anyhow::Result<()> {
    let a: Vec<String> = std::env::args().collect();
    if a.get(1).map(String::as_str) == Some("distances") {
        let exps: Vec<String> = a
            .get(2)
            .map_or("exp2".into(), |s| s.clone())
            .split(',')
            .map(str::to_string)
            .collect();
        let seeds: Vec<u64> = a
            .get(3)
            .map_or("1".into(), |s| s.clone())
            .split(',')
            .filter_map(|s| s.parse().ok())
            .collect();
        return distances(&exps, &seeds);
    }
    let dur: Option<f64> = a.get(1).and_then(|s| s.parse().ok()).filter(|v| *v > 0.0);
    let exps: Vec<String> = a
        .get(2)
        .map(|s| s.split(',').map(str::to_string).collect())
        .unwrap_or_else(|| (1..=5).map(|i| format!("exp{i}")).collect());
    let seeds: Vec<u64> = a
        .get(3)
        .map_or("1", |s| s.as_str())
        .split(',')
        .filter_map(|s| s.parse().ok())
        .collect();
    let params = if a.get(4).map(String::as_str) == Some("placeholder") {
        FaceModelParams::placeholder()
    } else {
        FaceModelParams::default_params()
    };
    // `ABLATION_SET=appearance`: only SNNTS, the default improved fusion and the same with the
    // appearance cue (change 12). `ABLATION_DRIVER=appearance`: the appearance variant drives
    // the closed-loop experiments instead of the default improved fusion.
    let vs = if std::env::var("ABLATION_SET").as_deref() == Ok("appearance") {
        let mut v = variants();
        v.truncate(2);
        v.push((
            "+ appearance, doubt left to faces",
            Some(ImprovedConfig {
                appearance_settles_doubt: false,
                ..appearance_on()
            }),
        ));
        v.push(("+ appearance (12)", Some(appearance_on())));
        v
    } else {
        variants()
    };
    let driver_cfg = if std::env::var("ABLATION_DRIVER").as_deref() == Ok("appearance") {
        appearance_on()
    } else {
        ImprovedConfig::default()
    };
    eprintln!(
        "face model: {}; driver: appearance {}",
        params.source, driver_cfg.appearance
    );
    let face_set = Arc::new(FaceSet::embedded()?);
    // rows: variant -> per exp -> per seed (mota, strict, incorrect, target correct)
    let mut table: Vec<Vec<Vec<[f64; 4]>>> = vec![vec![Vec::new(); exps.len()]; vs.len()];
    // per exp: following at the end, per seed (closed loop only)
    let mut following: Vec<Vec<bool>> = vec![Vec::new(); exps.len()];
    for (ei, exp) in exps.iter().enumerate() {
        for &seed in &seeds {
            let settings = RunSettings {
                duration_s: dur,
                camera_rate_hz: None,
                methods: vec![Method::Improved],
            };
            let sc = scenario(exp, &settings)?;
            let mode: Option<FollowMode> = follow_mode(&sc)?;
            let mut sim = Simulator::with_faces(&sc, seed, face_set.clone())?;
            // The variants watch; after them, in closed loop, the driver.
            let mut pipelines = Vec::new();
            for (_, cfg) in &vs {
                pipelines.push(match cfg {
                    None => pipeline(Method::Snnts, &sim, None)?,
                    Some(c) => improved_pipeline(c.clone(), &sim, None)?,
                });
            }
            if let Some(m) = &mode {
                pipelines.push(improved_pipeline(driver_cfg.clone(), &sim, Some(m))?);
            }
            let mut faces = ModelFaces::new(params.clone(), gallery_names(), seed);
            let mut rig = Rig::new(&mut faces, pipelines, sim.camera_mount());
            let mut scorers = vs
                .iter()
                .map(|_| RunScorer::new(sc.target.clone()))
                .collect::<anyhow::Result<Vec<_>>>()?;
            // The experiments' criterion, fed every ground-truth frame.
            let mut watch = mode.clone().map(EndWatch::new);
            let t0 = std::time::Instant::now();
            while !sim.is_done() {
                let msgs = sim.step(&mut rig);
                let scan = msgs.iter().find_map(|m| match m {
                    RunMessage::Sensor(SensorMessage::Scan(s)) => Some(s.stamp),
                    _ => None,
                });
                let gt = msgs.iter().find_map(|m| match m {
                    RunMessage::GroundTruth(g) => Some(g),
                    _ => None,
                });
                if let (Some(w), Some(gt)) = (watch.as_mut(), gt) {
                    w.update(gt);
                }
                if let (Some(stamp), Some(gt)) = (scan, gt) {
                    for (p, s) in rig.pipelines.iter().zip(scorers.iter_mut()) {
                        s.update(gt, &p.people(stamp))?;
                    }
                }
            }
            if let Some(w) = &watch {
                following[ei].push(w.following_at_end());
            }
            eprintln!(
                "{exp} seed {seed}: {:.0} s simulated in {:.1} s",
                sim.time(),
                t0.elapsed().as_secs_f64()
            );
            for (row, s) in table.iter_mut().zip(&scorers) {
                let m = s.metrics();
                row[ei].push([
                    100.0 * m.mot.mota,
                    100.0 * m.mota_strict,
                    100.0 * m.identity.frames_incorrect,
                    100.0 * m.identity.target_frames_correct,
                ]);
            }
            let looks = |p: &Pipeline| -> Vec<String> {
                p.diagnostics()
                    .into_iter()
                    .filter(|(k, _)| k.starts_with("appearance") || k == "unpaired_images")
                    .map(|(k, v)| format!("{k} {v}"))
                    .collect()
            };
            for p in &rig.pipelines {
                if p.improved().is_some_and(|f| f.config().appearance) {
                    eprintln!("  appearance: {}", looks(p).join(", "));
                }
            }
        }
    }
    let mean = |v: &[f64]| {
        let f: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
        if f.is_empty() {
            f64::NAN
        } else {
            f.iter().sum::<f64>() / f.len() as f64
        }
    };
    println!(
        "seeds {seeds:?}; MOTA / strict MOTA / incorrect frames / target-correct frames, %, means over seeds"
    );
    print!("| variant |");
    for e in &exps {
        print!(" {e} |");
    }
    println!();
    print!("|---|");
    for _ in &exps {
        print!("---|");
    }
    println!();
    for ((name, _), row) in vs.iter().zip(&table) {
        print!("| {name} |");
        for per_seed in row {
            let col = |k: usize| mean(&per_seed.iter().map(|r| r[k]).collect::<Vec<_>>());
            print!(
                " {:.1} / {:.1} / {:.1} / {:.1} |",
                col(0),
                col(1),
                col(2),
                col(3)
            );
        }
        println!();
    }
    print!("| following at the end (driver) |");
    for f in &following {
        if f.is_empty() {
            print!(" - |");
        } else {
            print!(" {} of {} |", f.iter().filter(|x| **x).count(), f.len());
        }
    }
    println!();
    // Per seed, for the record.
    for ((name, _), row) in vs.iter().zip(&table) {
        for (e, per_seed) in exps.iter().zip(row) {
            let v: Vec<String> = per_seed
                .iter()
                .map(|r| format!("{:.1}/{:.1}/{:.1}/{:.1}", r[0], r[1], r[2], r[3]))
                .collect();
            eprintln!("per seed {e} {name}: {}", v.join(" "));
        }
    }
    Ok(())
}

/// The default improved fusion with the appearance cue on.
fn appearance_on() -> ImprovedConfig {
    ImprovedConfig {
        appearance: true,
        ..ImprovedConfig::default()
    }
}
