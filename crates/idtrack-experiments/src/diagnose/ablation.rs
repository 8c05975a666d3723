//! `idtrack diagnose ablation`: what each change of the improved fusion moves. The improved
//! fusion with one change switched off at a time (and SNNTS), all fed the SAME messages and faces.
//! Exp 1-2: the robot stands; Exp 3-5: the default improved fusion (or, `--driver appearance`,
//! the one with the appearance cue) drives the robot and every variant watches the same data.
//! `--face-model placeholder` feeds the shaped, unmeasured face model with wrong names, a harder
//! recogniser; `--set appearance` compares SNNTS, the improved fusion and the same with the
//! appearance cue (change 12) only.

use crate::face_model::FaceModelParams;
use crate::pipeline::{improved_pipeline, pipeline};
use crate::runner::{follow_mode, gallery_names, scenario, EndWatch, ModelFaces, Rig, RunSettings};
use crate::scoring::RunScorer;
use crate::Method;
use idtrack_core::{RunMessage, SensorMessage};
use idtrack_fusion::{FollowMode, ImprovedConfig};
use idtrack_pipeline::Pipeline;
use idtrack_sim::{FaceSet, Simulator};
use std::io::Write;
use std::sync::Arc;

/// The variants compared.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VariantSet {
    /// SNNTS, the improved fusion, and the improved fusion with each change off in turn.
    Changes,
    /// SNNTS, the improved fusion, and the improved fusion with the appearance cue.
    Appearance,
}

/// What to run.
#[derive(Debug, Clone)]
pub struct AblationOptions {
    pub exps: Vec<String>,
    pub seeds: Vec<u64>,
    /// Cut each scenario to this many seconds.
    pub duration_s: Option<f64>,
    /// The placeholder face model instead of the measured one.
    pub placeholder_faces: bool,
    pub set: VariantSet,
    /// The improved fusion with the appearance cue drives the closed-loop experiments.
    pub appearance_driver: bool,
}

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

/// Runs every experiment and seed and writes the Markdown table (means over the seeds of MOTA /
/// strict MOTA / incorrect frames / target-correct frames per variant and experiment) and whether
/// the driver was following at the end; per-seed figures and timings go to stderr.
pub fn ablation(o: &AblationOptions, out: &mut dyn Write) -> anyhow::Result<()> {
    let (dur, exps, seeds) = (o.duration_s, &o.exps, &o.seeds);
    let params = if o.placeholder_faces {
        FaceModelParams::placeholder()
    } else {
        FaceModelParams::default_params()
    };
    let vs = if o.set == VariantSet::Appearance {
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
    let driver_cfg = if o.appearance_driver {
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
        for &seed in seeds {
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
    writeln!(out,
        "seeds {seeds:?}; MOTA / strict MOTA / incorrect frames / target-correct frames, %, means over seeds"
    )?;
    write!(out, "| variant |")?;
    for e in exps {
        write!(out, " {e} |")?;
    }
    writeln!(out)?;
    write!(out, "|---|")?;
    for _ in exps {
        write!(out, "---|")?;
    }
    writeln!(out)?;
    for ((name, _), row) in vs.iter().zip(&table) {
        write!(out, "| {name} |")?;
        for per_seed in row {
            let col = |k: usize| mean(&per_seed.iter().map(|r| r[k]).collect::<Vec<_>>());
            write!(
                out,
                " {:.1} / {:.1} / {:.1} / {:.1} |",
                col(0),
                col(1),
                col(2),
                col(3)
            )?;
        }
        writeln!(out)?;
    }
    write!(out, "| following at the end (driver) |")?;
    for f in &following {
        if f.is_empty() {
            write!(out, " - |")?;
        } else {
            write!(
                out,
                " {} of {} |",
                f.iter().filter(|x| **x).count(),
                f.len()
            )?;
        }
    }
    writeln!(out)?;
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
