//! What each change of the improved fusion moves: the improved fusion with one change switched off
//! at a time (and SNNTS), all fed the SAME messages and faces. Exp 1-2: the robot stands; Exp 3-5:
//! the default improved fusion drives the robot and every variant watches the same data.
//! `cargo run --release -p idtrack-experiments --example ablation -- [seconds] [exp,exp,..] [seed] [placeholder]`
//! (`placeholder`: the shaped, unmeasured face model with wrong names, a harder recogniser).
//! (owned by the fusion engineer; a diagnostic, not part of the experiments).
use idtrack_core::{ControlInput, Controller, SensorMessage, Twist};
use idtrack_experiments::face_model::FaceModelParams;
use idtrack_experiments::pipeline::Pipeline;
use idtrack_experiments::runner::{
    follow_mode, gallery_names, scenario, FaceSource, ModelFaces, RunSettings,
};
use idtrack_experiments::scoring::RunScorer;
use idtrack_experiments::Method;
use idtrack_fusion::{
    CameraGeometry, FollowConfig, FollowController, FollowMode, FollowingRobot, ImprovedConfig,
    Perception,
};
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

struct Rig {
    driver: Option<FollowingRobot<Pipeline>>,
    passive: Vec<Pipeline>,
    faces: ModelFaces,
    camera: Option<CameraGeometry>,
    mount: idtrack_core::SensorMount,
}

impl Controller for Rig {
    fn on_message(&mut self, input: &ControlInput<'_>) -> Option<Twist> {
        let msg = input.message;
        if matches!(msg, SensorMessage::GroundTruth(_)) {
            return None;
        }
        if let SensorMessage::CameraInfo { info, .. } = msg {
            self.camera = Some(CameraGeometry::new(*info, self.mount));
        }
        for p in &mut self.passive {
            p.on_message(msg);
        }
        let cmd = self.driver.as_mut().and_then(|d| d.step(msg));
        if let (SensorMessage::Rgb(img), Some(cam)) = (msg, self.camera) {
            let f = self.faces.faces(img, input.ground_truth, &cam);
            for p in &mut self.passive {
                p.on_faces(img.stamp, &f);
            }
            if let Some(d) = self.driver.as_mut() {
                d.perception.on_faces(img.stamp, &f);
            }
        }
        cmd
    }
}

fn main() -> anyhow::Result<()> {
    let a: Vec<String> = std::env::args().collect();
    let dur: Option<f64> = a.get(1).and_then(|s| s.parse().ok()).filter(|v| *v > 0.0);
    let exps: Vec<String> = a
        .get(2)
        .map(|s| s.split(',').map(str::to_string).collect())
        .unwrap_or_else(|| (1..=5).map(|i| format!("exp{i}")).collect());
    let seed: u64 = a.get(3).and_then(|s| s.parse().ok()).unwrap_or(1);
    let params = if a.get(4).map(String::as_str) == Some("placeholder") {
        FaceModelParams::placeholder()
    } else {
        FaceModelParams::default_params()
    };
    eprintln!("face model: {}", params.source);
    let face_set = Arc::new(FaceSet::load(&idtrack_core::testdata::shared_dir()));
    let vs = variants();
    // rows: variant -> per exp (mota, strict, target correct)
    let mut table: Vec<Vec<(f64, f64, f64)>> = vec![Vec::new(); vs.len()];
    for exp in &exps {
        let settings = RunSettings {
            duration_s: dur,
            camera_rate_hz: None,
            methods: vec![Method::Improved],
        };
        let sc = scenario(exp, &settings)?;
        let mode: Option<FollowMode> = follow_mode(&sc)?;
        let mut sim = Simulator::with_faces(&sc, seed, face_set.clone())?;
        let (lm, cm) = (sim.laser_mount(), sim.camera_mount());
        let mut passive = Vec::new();
        for (_, cfg) in &vs {
            passive.push(match cfg {
                None => Pipeline::new(Method::Snnts, lm, cm)?,
                Some(c) => Pipeline::improved_with(c.clone(), lm, cm)?,
            });
        }
        let driver = match &mode {
            Some(m) => Some(FollowingRobot::new(
                Pipeline::new(Method::Improved, lm, cm)?,
                FollowController::new(FollowConfig::with_mode(m.clone()))?,
                lm,
            )),
            None => None,
        };
        let mut rig = Rig {
            driver,
            passive,
            faces: ModelFaces::new(params.clone(), gallery_names(&sc), seed),
            camera: None,
            mount: cm,
        };
        let mut scorers = vs
            .iter()
            .map(|_| RunScorer::new(sc.target.clone()))
            .collect::<anyhow::Result<Vec<_>>>()?;
        let t0 = std::time::Instant::now();
        while !sim.is_done() {
            let msgs = sim.step(&mut rig);
            let scan = msgs.iter().find_map(|m| match m {
                SensorMessage::Scan(s) => Some(s.stamp),
                _ => None,
            });
            let gt = msgs.iter().find_map(|m| match m {
                SensorMessage::GroundTruth(g) => Some(g),
                _ => None,
            });
            if let (Some(stamp), Some(gt)) = (scan, gt) {
                for (p, s) in rig.passive.iter().zip(scorers.iter_mut()) {
                    s.update(gt, &p.people(stamp))?;
                }
            }
        }
        eprintln!(
            "{exp}: {:.0} s simulated in {:.1} s",
            sim.time(),
            t0.elapsed().as_secs_f64()
        );
        for (row, s) in table.iter_mut().zip(&scorers) {
            let m = s.metrics();
            row.push((
                100.0 * m.mot.mota,
                100.0 * m.mota_strict,
                100.0 * m.identity.target_frames_correct,
            ));
        }
    }
    let mean = |v: &[f64]| {
        let f: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
        f.iter().sum::<f64>() / f.len().max(1) as f64
    };
    print!("| variant |");
    for e in &exps {
        print!(" {e} MOTA / strict |");
    }
    println!(" mean MOTA | mean strict | target correct (exp3, exp5) |");
    print!("|---|");
    for _ in &exps {
        print!("---|");
    }
    println!("---|---|---|");
    for ((name, _), row) in vs.iter().zip(&table) {
        print!("| {name} |");
        for (m, st, _) in row {
            print!(" {m:.1} / {st:.1} |");
        }
        let motas: Vec<f64> = row.iter().map(|r| r.0).collect();
        let stricts: Vec<f64> = row.iter().map(|r| r.1).collect();
        let tgt: Vec<f64> = row.iter().map(|r| r.2).collect();
        println!(
            " {:.1} | {:.1} | {:.1} |",
            mean(&motas),
            mean(&stricts),
            mean(&tgt)
        );
    }
    Ok(())
}
