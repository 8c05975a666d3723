//! Diagnostics (`idtrack diagnose ...`), one per file. Most are closed loop: one method's runtime
//! pipeline driving the simulated robot ([`Rig`], [`start_run`]), with faces from the measured face
//! model, and per-step views of what it believes beside the simulator's ground truth.
//! [`miss_causes`] and [`visibility`] drive the robot with the simulator's ground-truth controller
//! and look at the sensors alone. Tools for finding out why a run went as it did; nothing here is
//! part of the experiments' figures.

pub mod ablation;
pub mod digest;
pub mod distances;
pub mod doubt_holds;
#[cfg(feature = "real-faces")]
pub mod face_fidelity;
pub mod misnames;
pub mod miss_causes;
pub mod seeds;
pub mod soak;
pub mod trace;
pub mod unnamed;
pub mod visibility;

use crate::face_model::FaceModelParams;
use crate::runner::{gallery_names, ModelFaces, SimFaceSource};
use idtrack_core::{
    ControlInput, Controller, FollowCommand, GroundTruthFrame, RunMessage, SensorMessage, Stamp,
    Twist,
};
use idtrack_fusion::{CameraGeometry, FollowMode, ImprovedConfig};
use idtrack_pipeline::Pipeline;
use idtrack_sim::{FaceSet, Scenario, Simulator};
use std::sync::Arc;

/// The runs of a multi-seed diagnostic: one experiment, its seeds, optionally cut short.
#[derive(Debug, Clone)]
pub struct Runs {
    /// A built-in scenario name.
    pub exp: String,
    pub seeds: Vec<u64>,
    /// Cut the scenario to this many seconds.
    pub duration_s: Option<f64>,
}

/// The robot of one run: the runtime pipeline (following), faces from the model.
pub struct Rig {
    pub robot: Pipeline,
    /// The follower's last command.
    pub last_command: Option<FollowCommand>,
    pub faces: ModelFaces,
    pub camera: Option<CameraGeometry>,
    pub mount: idtrack_core::SensorMount,
    pub known_faces_seen: usize,
    pub target_faces_seen: usize,
    /// Per name: the stamp of the last image in which a face was recognised as it, seconds.
    pub last_face: std::collections::HashMap<String, f64>,
    pub target: String,
    /// Stationary experiments: perceive only, never move.
    pub drive: bool,
}

impl Rig {
    /// `pipeline` follows in the scenario's mode, or for a stationary experiment (`drive`
    /// false) in a fallback mode whose commands are dropped.
    pub fn new(
        _sc: &Scenario,
        sim: &Simulator,
        pipeline: Pipeline,
        drive: bool,
        target: String,
        seed: u64,
    ) -> anyhow::Result<Self> {
        Ok(Rig {
            robot: pipeline,
            last_command: None,
            faces: ModelFaces::new(FaceModelParams::default_params(), gallery_names(), seed),
            camera: None,
            mount: sim.camera_mount(),
            known_faces_seen: 0,
            target_faces_seen: 0,
            last_face: Default::default(),
            target,
            drive,
        })
    }
}

impl Controller for Rig {
    fn on_message(&mut self, input: &ControlInput<'_>) -> Option<Twist> {
        let msg = input.message;
        if let SensorMessage::CameraInfo { info, .. } = msg {
            self.camera = Some(CameraGeometry::new(*info, self.mount));
        }
        let cmd = self.robot.on_message(msg);
        if cmd.is_some() {
            self.last_command = cmd;
        }
        if let (SensorMessage::Rgb(img), Some(cam)) = (msg, self.camera) {
            let f = self.faces.faces(img, input.ground_truth, &cam);
            for x in &f {
                if x.is_known() {
                    self.known_faces_seen += 1;
                    self.last_face.insert(x.name.clone(), img.stamp.secs_f64());
                    if x.name == self.target {
                        self.target_faces_seen += 1;
                    }
                }
            }
            self.robot.on_faces(img.stamp, &f);
        }
        cmd.map(|c| c.twist).filter(|_| self.drive)
    }
}

/// The ground truth of a simulator step, and the stamp of its scan if it had one.
pub fn truth_and_scan(msgs: &[RunMessage]) -> Option<(&GroundTruthFrame, Option<Stamp>)> {
    let gt = msgs.iter().find_map(|m| match m {
        RunMessage::GroundTruth(g) => Some(g),
        _ => None,
    })?;
    let scan = msgs.iter().find_map(|m| match m {
        RunMessage::Sensor(SensorMessage::Scan(s)) => Some(s.stamp),
        _ => None,
    });
    Some((gt, scan))
}

/// One seed of a diagnostic run: the simulator of `exp` (cut to `duration_s`) and the rig
/// driving it with the pipeline `make(sim, mode)` builds for it. Stationary experiments run the
/// follower in `fallback` mode and drop its commands.
pub fn start_run(
    exp: &str,
    seed: u64,
    duration_s: Option<f64>,
    method: crate::Method,
    face_set: &Arc<FaceSet>,
    fallback: impl FnOnce(&str) -> FollowMode,
    make: impl FnOnce(&Simulator, &FollowMode) -> anyhow::Result<Pipeline>,
) -> anyhow::Result<(Scenario, Simulator, Rig)> {
    use crate::runner::{follow_mode, scenario, RunSettings};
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

/// The changes of the improved fusion a diagnostic can switch off, for an A/B within one build.
pub const IMPROVED_CHANGES: [&str; 3] = ["pending", "apart", "revoke"];

/// The improved fusion's default configuration with the changes named in `off` switched off:
/// `pending` = `pending_face_s`, `apart` = `elimination_apart`, `revoke` =
/// `elimination_apart_revoke`.
pub fn improved_config_without(off: &[String]) -> anyhow::Result<ImprovedConfig> {
    let mut cfg = ImprovedConfig::default();
    for k in off.iter().map(|k| k.trim()).filter(|k| !k.is_empty()) {
        match k {
            "pending" => cfg.pending_face_s = 0.0,
            "apart" => cfg.elimination_apart = false,
            "revoke" => cfg.elimination_apart_revoke = false,
            _ => anyhow::bail!(
                "--improved-off: unknown change `{k}` (expected {})",
                IMPROVED_CHANGES.join(", ")
            ),
        }
    }
    Ok(cfg)
}

/// The pipeline of `method` for a diagnostic: the improved fusion with `improved`, any other
/// method as the experiments build it.
pub fn method_pipeline(
    method: crate::Method,
    improved: &ImprovedConfig,
    sim: &Simulator,
    mode: &FollowMode,
) -> anyhow::Result<Pipeline> {
    match method {
        crate::Method::Improved => {
            crate::pipeline::improved_pipeline(improved.clone(), sim, Some(mode))
        }
        _ => crate::pipeline::pipeline(method, sim, Some(mode)),
    }
}
