//! Closed-loop diagnostics (`idtrack diagnose ...`): one method's runtime pipeline driving the
//! simulated robot, with faces from the measured face model, and per-step views of what it
//! believes beside the simulator's ground truth. Tools for finding out why a run went as it did;
//! nothing here is part of the experiments' figures.

pub mod soak;
pub mod trace;

use crate::face_model::FaceModelParams;
use crate::runner::{gallery_names, ModelFaces, SimFaceSource};
use idtrack_core::{
    ControlInput, Controller, FollowCommand, GroundTruthFrame, RunMessage, SensorMessage, Stamp,
    Twist,
};
use idtrack_fusion::CameraGeometry;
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
