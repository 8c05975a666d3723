//! What the closed-loop diagnostics (`trace_follow`, `misnames`) share: one method's perception
//! driving the follower, faces from the measured face model, and the scan/ground-truth pairs of a
//! simulator step. Not an example itself (Cargo builds only `examples/*.rs` and `*/main.rs`).
#![allow(dead_code)]

use idtrack_core::{
    ControlInput, Controller, FollowCommand, GroundTruthFrame, RunMessage, SensorMessage, Stamp,
    Twist,
};
use idtrack_experiments::face_model::FaceModelParams;
use idtrack_experiments::runner::{gallery_names, ModelFaces, SimFaceSource};
use idtrack_fusion::{CameraGeometry, FollowMode};
use idtrack_pipeline::Pipeline;
use idtrack_sim::{Scenario, Simulator};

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
