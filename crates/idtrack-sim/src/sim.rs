//! The simulator: advances people and robot, fires each sensor at its own stamps, emits ground
//! truth at every stamp, and closes the loop through a [`Controller`].

use crate::camera::{CameraFrame, CameraRenderer, FaceEpisode};
use crate::faces::FaceSet;
use crate::geom::Prim;
use crate::laser::LaserSim;
use crate::robot::Slip;
use crate::scenario::{Scenario, ScenarioError};
use crate::world::{gauss, static_prims, Person, Robot, BODY_RADIUS};
use idtrack_core::{
    BoundingBox, CameraInfo, ControlInput, Controller, GroundTruthFrame, GroundTruthPerson,
    Odometry, Pose2D, RunMessage, SensorMessage, SensorMount, Stamp,
};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::sync::Arc;
use std::time::Instant;

/// Why a simulator could not be built.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    #[error(transparent)]
    Faces(#[from] crate::faces::FacePhotoError),
}

/// Wall-clock cost of each part, per frame, milliseconds (for `idtrack bench sim`).
#[derive(Debug, Clone, Default)]
pub struct SimStats {
    pub laser_ms: Vec<f32>,
    pub camera_ms: Vec<f32>,
    /// People, robot and controller per step.
    pub world_ms: Vec<f32>,
    pub steps: u64,
    /// Camera frames in which a face should have been pasted but no photo of the identity was
    /// available (a plain head was drawn instead).
    pub faces_missing: u64,
    /// Times the robot base refused to move into an obstacle.
    pub bumps: u64,
    /// Wheel-slip events of the odometry (`[odom] slip_rate_hz`).
    pub slip_events: u64,
}

/// Internal integration step bound, seconds.
const MAX_DT: f64 = 0.01;

/// A clock firing at `phase + k / rate`.
#[derive(Debug, Clone)]
struct Clock {
    phase: f64,
    rate: f64,
    k: u64,
    on: bool,
}
impl Clock {
    fn next(&self) -> Option<i64> {
        self.on
            .then(|| Stamp::from_secs_f64(self.phase + self.k as f64 / self.rate).nanos())
    }
}

/// The simulator. Deterministic: the same scenario and seed give the same messages.
pub struct Simulator {
    sc: Scenario,
    seed: u64,
    t: f64,
    end_ns: i64,
    started: bool,
    done: bool,
    statics: Vec<Prim>,
    prims: Vec<Prim>,
    people: Vec<Person>,
    robot: Robot,
    laser: LaserSim,
    camera: CameraRenderer,
    faces: Arc<FaceSet>,
    episodes: Vec<FaceEpisode>,
    rng_people: ChaCha8Rng,
    rng_laser: ChaCha8Rng,
    rng_camera: ChaCha8Rng,
    rng_odom: ChaCha8Rng,
    laser_clock: Clock,
    camera_clock: Clock,
    odom_clock: Clock,
    laser_vis: Vec<bool>,
    camera_vis: Vec<bool>,
    face_vis: Vec<bool>,
    face_boxes: Vec<Option<BoundingBox>>,
    last_scan: Option<idtrack_core::LaserScan>,
    last_laser_pose: Pose2D,
    stats: SimStats,
}

impl Simulator {
    /// Build a simulator with the built-in face photos ([`FaceSet::embedded`]).
    pub fn new(scenario: &Scenario, seed: u64) -> Result<Simulator, SimError> {
        let faces = Arc::new(FaceSet::embedded()?);
        Simulator::with_faces(scenario, seed, faces)
    }

    /// Build a simulator with an already loaded face set (load it once for many runs).
    ///
    /// # Errors
    /// A bad scenario, or a camera that renders images while a person of the scenario has no photo
    /// in `faces` (unless `faces` draws plain heads on purpose).
    pub fn with_faces(
        scenario: &Scenario,
        seed: u64,
        faces: Arc<FaceSet>,
    ) -> Result<Simulator, SimError> {
        // Re-check: callers may have edited fields after loading.
        scenario.check()?;
        if scenario.camera.images {
            faces.check_covers(scenario.people.iter().map(|p| p.name.as_str()))?;
        }
        let sc = scenario.clone();
        let base = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15);
        let mut rng_people = ChaCha8Rng::seed_from_u64(base ^ 1);
        let rng_laser = ChaCha8Rng::seed_from_u64(base ^ 2);
        let mut rng_camera = ChaCha8Rng::seed_from_u64(base ^ 3);
        let mut rng_odom = ChaCha8Rng::seed_from_u64(base ^ 4);
        let robot_pose = Pose2D::new(sc.robot.x, sc.robot.y, sc.robot.yaw_deg.to_radians());
        let people: Vec<Person> = sc
            .people
            .iter()
            .enumerate()
            .map(|(i, p)| Person::new(i, p, sc.waypoint_jitter_m, robot_pose, &mut rng_people))
            .collect();
        let odom_scale = sc.odom.linear_scale_std * gauss(&mut rng_odom);
        let mut robot = Robot::new(&sc.robot, odom_scale);
        robot.slip = Slip::new(&sc.odom, base ^ 5);
        let n = people.len();
        let camera = CameraRenderer::new(&sc.camera, &mut rng_camera);
        let statics = static_prims(&sc);
        Ok(Simulator {
            seed,
            t: 0.0,
            end_ns: Stamp::from_secs_f64(sc.duration_s).nanos(),
            started: false,
            done: false,
            prims: Vec::with_capacity(statics.len() + 8 * n),
            statics,
            people,
            robot,
            laser: LaserSim::new(&sc.laser),
            camera,
            faces,
            episodes: vec![FaceEpisode::default(); n],
            rng_people,
            rng_laser,
            rng_camera,
            rng_odom,
            laser_clock: Clock {
                phase: sc.laser.phase_s,
                rate: sc.laser.rate_hz,
                k: 0,
                on: sc.laser.enabled,
            },
            camera_clock: Clock {
                phase: sc.camera.phase_s,
                rate: sc.camera.rate_hz,
                k: 0,
                on: sc.camera.enabled,
            },
            odom_clock: Clock {
                phase: sc.odom.phase_s,
                rate: sc.odom.rate_hz,
                k: 0,
                on: true,
            },
            laser_vis: vec![false; n],
            camera_vis: vec![false; n],
            face_vis: vec![false; n],
            face_boxes: vec![None; n],
            last_scan: None,
            last_laser_pose: robot_pose,
            stats: SimStats::default(),
            sc,
        })
    }

    pub fn scenario(&self) -> &Scenario {
        &self.sc
    }
    pub fn seed(&self) -> u64 {
        self.seed
    }
    /// Simulated time of the last step, seconds.
    pub fn time(&self) -> f64 {
        self.t
    }
    pub fn duration(&self) -> f64 {
        self.sc.duration_s
    }
    pub fn is_done(&self) -> bool {
        self.done
    }
    pub fn camera_info(&self) -> CameraInfo {
        self.camera.info
    }
    pub fn laser_mount(&self) -> SensorMount {
        self.sc.laser.mount.to_mount()
    }
    pub fn camera_mount(&self) -> SensorMount {
        self.sc.camera.mount.to_mount()
    }
    pub fn stats(&self) -> &SimStats {
        &self.stats
    }
    pub fn faces(&self) -> &FaceSet {
        &self.faces
    }
    pub fn people(&self) -> &[Person] {
        &self.people
    }
    pub fn robot(&self) -> &Robot {
        &self.robot
    }
    /// Walls and clutter.
    pub fn static_prims(&self) -> &[Prim] {
        &self.statics
    }
    /// Ground truth of the static structure, for scoring (distance of a world point to it).
    pub fn static_structure(&self) -> crate::statics::StaticStructure {
        crate::statics::StaticStructure::from_prims(&self.statics)
    }
    /// The last scan and the laser's world pose when it was taken (for the top-down snapshot).
    pub fn last_scan(&self) -> Option<(&idtrack_core::LaserScan, Pose2D)> {
        self.last_scan.as_ref().map(|s| (s, self.last_laser_pose))
    }
    /// Face boxes (pixels) of the last camera frame, per person, when the face was pasted.
    pub fn face_boxes(&self) -> &[Option<BoundingBox>] {
        &self.face_boxes
    }

    /// Ground truth now.
    pub fn ground_truth(&self) -> GroundTruthFrame {
        GroundTruthFrame {
            stamp: Stamp::from_secs_f64(self.t),
            robot: self.robot.pose,
            people: self
                .people
                .iter()
                .enumerate()
                .map(|(i, p)| GroundTruthPerson {
                    id: i as u32,
                    name: p.cfg.name.clone(),
                    x: p.x,
                    y: p.y,
                    z: p.head_z(),
                    body_yaw: p.body_yaw,
                    head_yaw: p.head_yaw(),
                    visible_to_laser: self.laser_vis[i],
                    visible_to_camera: self.camera_vis[i],
                    face_visible: self.face_vis[i],
                })
                .collect(),
        }
    }

    fn sensor_pose(&self, m: &crate::scenario::MountConfig) -> Pose2D {
        let r = self.robot.pose;
        let (s, c) = r.theta.sin_cos();
        Pose2D::new(
            r.x + c * m.x - s * m.y,
            r.y + s * m.x + c * m.y,
            idtrack_core::wrap_angle(r.theta + m.yaw_deg.to_radians()),
        )
    }

    fn advance(&mut self, to: f64) {
        while self.t < to - 1e-12 {
            let dt = (to - self.t).min(MAX_DT);
            let t = self.t;
            let positions: Vec<(f64, f64)> = self.people.iter().map(|p| (p.x, p.y)).collect();
            let robot = self.robot.pose;
            let rr = self.robot.cfg.radius;
            for (i, p) in self.people.iter_mut().enumerate() {
                let others: Vec<(f64, f64)> = positions
                    .iter()
                    .enumerate()
                    .filter(|(j, _)| *j != i)
                    .map(|(_, q)| *q)
                    .collect();
                p.update(
                    t,
                    dt,
                    robot,
                    rr,
                    &others,
                    &self.statics,
                    &mut self.rng_people,
                );
            }
            let statics = &self.statics;
            let people = &self.people;
            self.robot.update(
                dt,
                self.sc.odom.angular_noise,
                &mut self.rng_odom,
                |x, y| {
                    statics
                        .iter()
                        .any(|s| s.z0 < 0.5 && s.shape.distance([x, y]).0 < rr)
                        || people.iter().any(|p| {
                            ((p.x - x).powi(2) + (p.y - y).powi(2)).sqrt() < rr + BODY_RADIUS * 0.6
                        })
                },
            );
            self.t += dt;
        }
        self.t = to;
    }

    fn rebuild_prims(&mut self) {
        self.prims.clear();
        self.prims.extend_from_slice(&self.statics);
        for p in &self.people {
            p.parts(&mut self.prims);
        }
    }

    /// Advance to the next stamp of any stream and return the messages at that stamp, in order:
    /// odometry, scan, RGB, depth, each followed by the controller's command when it issued one,
    /// then ground truth. The controller sees every sensor message in this order, with the ground
    /// truth of the stamp beside it (for oracles). Returns an empty vector once the scenario has
    /// ended.
    pub fn step(&mut self, ctrl: &mut dyn Controller) -> Vec<RunMessage> {
        if self.done {
            return vec![];
        }
        let next = [
            self.odom_clock.next(),
            self.laser_clock.next(),
            self.camera_clock.next(),
        ]
        .into_iter()
        .flatten()
        .min()
        .unwrap_or(i64::MAX);
        if next > self.end_ns {
            self.done = true;
            self.stats.bumps = self.robot.bumps;
            self.stats.slip_events = self.robot.slip.events;
            return vec![];
        }
        let t0 = Instant::now();
        self.advance(next as f64 * 1e-9);
        let stamp = Stamp::from_nanos(next);
        let mut world_ms = t0.elapsed().as_secs_f32() * 1e3;
        let mut out = Vec::with_capacity(6);
        if !self.started {
            self.started = true;
            if self.sc.camera.enabled {
                out.push(SensorMessage::CameraInfo {
                    stamp,
                    info: self.camera.info,
                });
            }
        }
        if self.odom_clock.next() == Some(next) {
            self.odom_clock.k += 1;
            out.push(SensorMessage::Odometry(Odometry {
                stamp,
                odom: self.robot.odom,
                twist: self.robot.twist,
            }));
        }
        let laser_due = self.laser_clock.next() == Some(next);
        let camera_due = self.camera_clock.next() == Some(next);
        if laser_due || camera_due {
            self.rebuild_prims();
        }
        if laser_due {
            self.laser_clock.k += 1;
            let t = Instant::now();
            let pose = self.sensor_pose(&self.sc.laser.mount.clone());
            let f = self.laser.render(
                stamp,
                pose,
                self.sc.laser.mount.z,
                &self.prims,
                self.people.len(),
                &mut self.rng_laser,
            );
            self.laser_vis = f.leg_returns.iter().map(|&n| n > 0).collect();
            self.last_scan = Some(f.scan.clone());
            self.last_laser_pose = pose;
            out.push(SensorMessage::Scan(f.scan));
            self.stats.laser_ms.push(t.elapsed().as_secs_f32() * 1e3);
        }
        if camera_due {
            self.camera_clock.k += 1;
            let t = Instant::now();
            let pose = self.sensor_pose(&self.sc.camera.mount.clone());
            let f: CameraFrame = self.camera.render(
                stamp,
                pose,
                self.sc.camera.mount.z,
                self.sc.room.height,
                self.sc.room.floor_colour,
                self.sc.room.ceiling_colour,
                &self.prims,
                &self.people,
                &self.sc.lighting,
                &self.faces,
                &mut self.episodes,
                &mut self.rng_camera,
            );
            self.camera_vis = f.pixels.iter().map(|&n| n > 0).collect();
            self.face_vis = f.face_visible.clone();
            self.face_boxes = f.face_box.clone();
            let missing = f.face_missing.iter().filter(|&&m| m).count() as u64;
            // Only a plain-heads set gets here (`with_faces` checked every identity).
            self.stats.faces_missing += missing;
            if let Some(rgb) = f.rgb {
                out.push(SensorMessage::Rgb(rgb));
            }
            if let Some(d) = f.depth {
                out.push(SensorMessage::Depth(d));
            }
            self.stats.camera_ms.push(t.elapsed().as_secs_f32() * 1e3);
        }
        let gt = self.ground_truth();

        // Close the loop: the controller sees every message in order.
        let t = Instant::now();
        let mut with_cmds = Vec::with_capacity(out.len() + 2);
        for m in out {
            let cmd = ctrl.on_message(&ControlInput {
                stamp,
                message: &m,
                ground_truth: &gt,
            });
            with_cmds.push(RunMessage::Sensor(m));
            if let Some(tw) = cmd {
                self.robot.cmd = tw;
                with_cmds.push(RunMessage::Command { stamp, twist: tw });
            }
        }
        with_cmds.push(RunMessage::GroundTruth(gt));
        world_ms += t.elapsed().as_secs_f32() * 1e3;
        self.stats.world_ms.push(world_ms);
        self.stats.steps += 1;
        with_cmds
    }

    /// Run to the end of the scenario, handing every message to `f` in stamp order.
    pub fn run_to_end(&mut self, ctrl: &mut dyn Controller, mut f: impl FnMut(&RunMessage)) {
        while !self.done {
            for m in self.step(ctrl) {
                f(&m);
            }
        }
    }

    /// The camera renderer (intrinsics; noiseless depth and owner labels of the last frame via
    /// `depth_at` / `label_at`).
    pub fn camera(&self) -> &CameraRenderer {
        &self.camera
    }
}
