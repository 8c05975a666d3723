//! Running the experiments: the simulator, a face source, one pipeline per method, scoring.
//!
//! * Exp 1-2 (the robot stands still): ONE simulation per seed; every method is fed the same
//!   messages and the same recognised faces, so differences are the methods' alone.
//! * Exp 3-5 (the robot moves): one closed-loop simulation per method and seed; the method's
//!   identified people drive the robot through its [`FollowController`]. The same seed gives the
//!   same people and the same sensor noise streams; the runs differ because the robot does.
//!
//! Ground truth is read in exactly three places, none of them a method: scoring; the statistical
//! face model (which stands in for rendering plus networks, so it must know where faces are); and
//! the one-time hand labelling of the first-frame baseline (the paper's operator).

use crate::face_model::{FaceModel, FaceModelParams};
use crate::report::{FollowOutcome, SeedResult};
use crate::scoring::RunScorer;
use crate::Method;
use idtrack_core::{
    ControlInput, Controller, FaceObservation, GroundTruthFrame, RgbImage, RunMessage,
    SensorMessage, SensorMount, StopReason, Twist,
};
use idtrack_fusion::{CameraGeometry, FollowMode};
use idtrack_pipeline::{Pipeline, SearchStats, TrackHint};
use idtrack_sim::{ControllerKind, FaceSet, Scenario, Simulator};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Where the experiments' recognised faces come from. The runner hands every source the
/// simulator's ground truth at the image's stamp, because the statistical model (and the
/// calibration's tally) stand in for rendering plus networks and must know where faces are; a
/// runtime [`idtrack_pipeline::FaceSource`] (the real networks) sees only the image.
pub trait SimFaceSource {
    /// The faces in the image taken at `img.stamp`; `gt` is the ground truth at that stamp.
    fn faces(
        &mut self,
        img: &RgbImage,
        gt: &GroundTruthFrame,
        camera: &CameraGeometry,
    ) -> Vec<FaceObservation>;
    /// The faces given the confirmed tracks of the runtime's tracker at the image's stamp
    /// (`None`: no method runs a tracker); by default as [`Self::faces`].
    fn faces_near(
        &mut self,
        img: &RgbImage,
        gt: &GroundTruthFrame,
        camera: &CameraGeometry,
        tracks: Option<&[TrackHint]>,
    ) -> Vec<FaceObservation> {
        let _ = tracks;
        self.faces(img, gt, camera)
    }
    /// Whether the image at `stamp` goes through the source (its rate limit); by default all.
    fn due(&mut self, stamp: idtrack_core::Stamp) -> bool {
        let _ = stamp;
        true
    }
    /// What a guided search did so far (zero for sources without one).
    fn search_stats(&self) -> SearchStats {
        SearchStats::default()
    }
    fn describe(&self) -> String;
}

/// `--faces model`.
pub struct ModelFaces {
    model: FaceModel,
    gallery: Vec<String>,
}

impl ModelFaces {
    pub fn new(params: FaceModelParams, gallery: Vec<String>, seed: u64) -> Self {
        ModelFaces {
            model: FaceModel::new(params, seed),
            gallery,
        }
    }
}

impl SimFaceSource for ModelFaces {
    fn faces(
        &mut self,
        img: &RgbImage,
        gt: &GroundTruthFrame,
        camera: &CameraGeometry,
    ) -> Vec<FaceObservation> {
        self.model.observe(img.stamp, gt, camera, &self.gallery)
    }
    fn describe(&self) -> String {
        format!("statistical model ({})", self.model.params().source)
    }
}

/// The enrolled identities: the people of the built-in enrolment photos (what `idtrack face
/// enroll --folder data/faces/knn_examples/train` enrols). The scenario's people are among them
/// ([`FaceSet::check_covers`] holds them to having photos).
pub fn gallery_names() -> Vec<String> {
    idtrack_sim::faces::enrolled_names()
}

/// Settings of an experiment run.
#[derive(Debug, Clone)]
pub struct RunSettings {
    /// Override of each scenario's duration, seconds.
    pub duration_s: Option<f64>,
    /// Override of the camera rate, Hz.
    pub camera_rate_hz: Option<f64>,
    pub methods: Vec<Method>,
}

impl Default for RunSettings {
    fn default() -> Self {
        RunSettings {
            duration_s: None,
            camera_rate_hz: None,
            methods: Method::ALL.to_vec(),
        }
    }
}

/// The scenario of an experiment with the run's overrides.
pub fn scenario(exp: &str, s: &RunSettings) -> anyhow::Result<Scenario> {
    let mut sc = Scenario::builtin(exp)?;
    if let Some(d) = s.duration_s {
        sc.duration_s = d.min(sc.duration_s);
    }
    if let Some(r) = s.camera_rate_hz {
        sc.camera.rate_hz = r;
    }
    Ok(sc)
}

/// The follow mode an experiment asks for.
pub fn follow_mode(sc: &Scenario) -> anyhow::Result<Option<FollowMode>> {
    let target = || {
        sc.target.clone().ok_or_else(|| {
            anyhow::anyhow!(
                "scenario {}: field `target` is needed for its controller",
                sc.name
            )
        })
    };
    Ok(match sc.controller {
        ControllerKind::Stationary => None,
        ControllerKind::FaceTarget => Some(FollowMode::FaceTarget(target()?)),
        ControllerKind::FollowClosest => Some(FollowMode::FollowClosest),
        ControllerKind::FollowTarget => Some(FollowMode::FollowTarget(target()?)),
        ControllerKind::Patrol => anyhow::bail!(
            "scenario {}: a patrol is driven by the simulator's patrol controller, not by a \
             following task: run it with `idtrack sim` or `idtrack track-sim`",
            sc.name
        ),
    })
}

/// The controller the simulator calls: one runtime pipeline per method, faces from the face
/// source, and (closed loop) the one pipeline that follows drives.
pub struct Rig<'a> {
    pub faces: &'a mut dyn SimFaceSource,
    /// Every method's pipeline, in the order they see each message. At most one has its
    /// follower on; its commands drive the robot.
    pub pipelines: Vec<Pipeline>,
    pub camera_mount: SensorMount,
    pub camera: Option<CameraGeometry>,
    pub face_time: Duration,
    pub face_frames: u64,
    /// The faces of the last image (for pictures).
    pub last_faces: Vec<FaceObservation>,
}

impl<'a> Rig<'a> {
    pub fn new(
        faces: &'a mut dyn SimFaceSource,
        pipelines: Vec<Pipeline>,
        camera_mount: SensorMount,
    ) -> Self {
        Rig {
            faces,
            pipelines,
            camera_mount,
            camera: None,
            face_time: Duration::ZERO,
            face_frames: 0,
            last_faces: Vec::new(),
        }
    }
}

impl Controller for Rig<'_> {
    fn on_message(&mut self, input: &ControlInput<'_>) -> Option<Twist> {
        let msg = input.message;
        if let SensorMessage::CameraInfo { info, .. } = msg {
            self.camera = Some(CameraGeometry::new(*info, self.camera_mount));
        }
        let mut cmd = None;
        for p in &mut self.pipelines {
            if let Some(c) = p.on_message(msg) {
                cmd = Some(c.twist);
            }
        }
        if let (SensorMessage::Rgb(img), Some(cam)) = (msg, self.camera) {
            if !self.faces.due(img.stamp) {
                return cmd;
            }
            let t = Instant::now();
            let hints = merged_hints(&self.pipelines);
            let faces = self
                .faces
                .faces_near(img, input.ground_truth, &cam, hints.as_deref());
            self.face_time += t.elapsed();
            self.face_frames += 1;
            for p in &mut self.pipelines {
                p.on_faces(img.stamp, &faces);
            }
            self.last_faces = faces;
        }
        cmd
    }
}

/// The confirmed tracks the face source searches by, from the methods' pipelines (`None` when
/// none runs a tracker). Every pipeline runs the same tracker on the same messages, so the
/// tracks are the first tracker's; a track counts as named only when every method has named it,
/// and in doubt when any method doubts it (the search then serves the most uncertain method).
pub fn merged_hints(pipelines: &[Pipeline]) -> Option<Vec<TrackHint>> {
    let mut with_tracker = pipelines.iter().filter(|p| p.tracker().is_some());
    let mut hints = with_tracker.next()?.track_hints();
    for other in with_tracker {
        let theirs = other.track_hints();
        for h in &mut hints {
            match theirs.iter().find(|t| t.id == h.id) {
                Some(t) => {
                    h.named &= t.named;
                    h.in_doubt |= t.in_doubt;
                }
                None => h.named = false,
            }
        }
    }
    Some(hints)
}

/// Tracks how the robot is doing at the end of a closed-loop run: the experiments'
/// `following_at_end` criterion (also used by the diagnostics, so they score it the same way).
pub struct EndWatch {
    mode: FollowMode,
    window_s: f64,
    /// (time, ok, distance)
    samples: Vec<(f64, bool, f64)>,
}

impl EndWatch {
    /// A watch over the last 5 s of the run.
    pub fn new(mode: FollowMode) -> Self {
        EndWatch {
            mode,
            window_s: 5.0,
            samples: vec![],
        }
    }

    /// One ground-truth frame: is the robot where its mode wants it (target within 1.5 m and
    /// 45 deg when following, within 20 deg when facing, anyone within 2 m for follow-closest)?
    pub fn update(&mut self, gt: &GroundTruthFrame) {
        let people = gt.people_in_base();
        let t = gt.stamp.secs_f64();
        let (ok, d) = match &self.mode {
            FollowMode::FaceTarget(n) => match people.iter().find(|p| p.1 == n) {
                Some(p) => (p.3.atan2(p.2).abs() < 20f64.to_radians(), p.2.hypot(p.3)),
                None => (false, f64::NAN),
            },
            FollowMode::FollowTarget(n) => match people.iter().find(|p| p.1 == n) {
                Some(p) => {
                    let d = p.2.hypot(p.3);
                    (d < 1.5 && p.3.atan2(p.2).abs() < 45f64.to_radians(), d)
                }
                None => (false, f64::NAN),
            },
            FollowMode::FollowClosest => {
                let d = people
                    .iter()
                    .map(|p| p.2.hypot(p.3))
                    .fold(f64::INFINITY, f64::min);
                (d < 2.0, d)
            }
        };
        self.samples.push((t, ok, d));
    }

    /// Whether the robot was where its mode wants it in at least 80 % of the frames of the last
    /// `window_s` seconds.
    pub fn following_at_end(&self) -> bool {
        let end = self.samples.last().map(|s| s.0).unwrap_or(0.0);
        let tail: Vec<_> = self
            .samples
            .iter()
            .filter(|s| s.0 >= end - self.window_s)
            .collect();
        let ok = tail.iter().filter(|s| s.1).count() as f64 / tail.len().max(1) as f64;
        ok >= 0.8
    }

    fn outcome(&self, robot: &Pipeline) -> FollowOutcome {
        let stats = robot.follower().map(|f| f.stats).unwrap_or_default();
        FollowOutcome {
            final_target_distance_m: self.samples.last().map(|s| s.2).unwrap_or(f64::NAN),
            following_at_end: self.following_at_end(),
            min_clearance_m: stats.closest_return_seen_m,
            stopped_target_lost: stats.share(StopReason::TargetLost),
            stopped_identity_uncertain: stats.share(StopReason::IdentityUncertain),
            stopped_safety: stats.share(StopReason::SafetyStop),
        }
    }
}

/// One seed of one experiment: every method's result.
pub fn run_seed(
    exp: &str,
    seed: u64,
    settings: &RunSettings,
    faces: &mut dyn FnMut(u64) -> anyhow::Result<Box<dyn SimFaceSource>>,
    face_set: &Arc<FaceSet>,
    progress: &mut dyn FnMut(&str),
) -> anyhow::Result<Vec<(Method, SeedResult)>> {
    let sc = scenario(exp, settings)?;
    let mode = follow_mode(&sc)?;
    let mut out = Vec::new();
    match mode {
        None => {
            let t0 = Instant::now();
            let mut sim = Simulator::with_faces(&sc, seed, face_set.clone())?;
            let mut source = faces(seed)?;
            let passive = settings
                .methods
                .iter()
                .map(|m| crate::pipeline::pipeline(*m, &sim, None))
                .collect::<anyhow::Result<Vec<_>>>()?;
            let mut rig = Rig::new(source.as_mut(), passive, sim.camera_mount());
            let mut scorers = settings
                .methods
                .iter()
                .map(|_| RunScorer::new(sc.target.clone()))
                .collect::<anyhow::Result<Vec<_>>>()?;
            drive(&mut sim, &mut rig, &mut scorers, None)?;
            let wall = t0.elapsed().as_secs_f64();
            progress(&format!(
                "{exp} seed {seed}: {:.0} s simulated, all methods on the same data, {:.1} s",
                sim.time(),
                wall
            ));
            let face_cost = face_diagnostics(&rig);
            for ((m, p), s) in settings.methods.iter().zip(&rig.pipelines).zip(&scorers) {
                let mut d = p.diagnostics();
                d.extend(face_cost.clone());
                out.push((*m, SeedResult::new(seed, &s.metrics(), None, wall, d)));
            }
        }
        Some(mode) => {
            for &m in &settings.methods {
                let t0 = Instant::now();
                let mut sim = Simulator::with_faces(&sc, seed, face_set.clone())?;
                let mut source = faces(seed)?;
                let driver = crate::pipeline::pipeline(m, &sim, Some(&mode))?;
                let mut rig = Rig::new(source.as_mut(), vec![driver], sim.camera_mount());
                let mut scorers = vec![RunScorer::new(sc.target.clone())?];
                let mut watch = EndWatch::new(mode.clone());
                drive(&mut sim, &mut rig, &mut scorers, Some(&mut watch))?;
                let wall = t0.elapsed().as_secs_f64();
                let robot = &rig.pipelines[0];
                let follow = watch.outcome(robot);
                let mut diagnostics = robot.diagnostics();
                diagnostics.extend(face_diagnostics(&rig));
                progress(&format!(
                    "{exp} seed {seed} {}: {:.0} s simulated in closed loop, {:.1} s; end: {:.2} m from target, following={}",
                    m.key(),
                    sim.time(),
                    wall,
                    follow.final_target_distance_m,
                    follow.following_at_end
                ));
                out.push((
                    m,
                    SeedResult::new(
                        seed,
                        &scorers[0].metrics(),
                        Some(&follow),
                        wall,
                        diagnostics,
                    ),
                ));
            }
        }
    }
    Ok(out)
}

/// The face source's cost and what its search did, as diagnostics counters; none for sources
/// without a search (the statistical model's results stay bit for bit the same from run to run).
fn face_diagnostics(rig: &Rig<'_>) -> std::collections::BTreeMap<String, f64> {
    let s = rig.faces.search_stats();
    if s == SearchStats::default() {
        return Default::default();
    }
    let frames = rig.face_frames.max(1) as f64;
    [
        ("face_frames", rig.face_frames as f64),
        (
            "face_ms_per_frame",
            rig.face_time.as_secs_f64() * 1e3 / frames,
        ),
        ("face_full_frames", s.full_frames as f64),
        ("face_regions", s.regions as f64),
        ("face_embeddings", s.embeddings as f64),
        ("embeddings_skipped", s.embeddings_skipped as f64),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v))
    .collect()
}

/// Step the simulator to the end, scoring every method at every scan.
fn drive(
    sim: &mut Simulator,
    rig: &mut Rig<'_>,
    scorers: &mut [RunScorer],
    mut watch: Option<&mut EndWatch>,
) -> anyhow::Result<()> {
    while !sim.is_done() {
        let msgs = sim.step(rig);
        let scan = msgs.iter().find_map(|m| match m {
            RunMessage::Sensor(SensorMessage::Scan(s)) => Some(s.stamp),
            _ => None,
        });
        let Some(gt) = msgs.iter().find_map(|m| match m {
            RunMessage::GroundTruth(g) => Some(g),
            _ => None,
        }) else {
            continue;
        };
        let Some(stamp) = scan else { continue };
        // The operator's one-time labelling of the first-frame baseline.
        for p in &mut rig.pipelines {
            let f = p.fusion_mut();
            if f.wants_labels() {
                f.label(&operator_labels(gt));
            }
        }
        for (p, s) in rig.pipelines.iter().zip(scorers.iter_mut()) {
            s.update(gt, &p.people(stamp))?;
        }
        if let Some(w) = watch.as_deref_mut() {
            w.update(gt);
        }
    }
    Ok(())
}

/// The operator's one-time labelling of the first-frame baseline, read from ground truth (the
/// simulator's "Vicon" stands in for the operator): every person's name at its base-frame
/// position.
pub fn operator_labels(gt: &GroundTruthFrame) -> Vec<(String, f64, f64)> {
    gt.people_in_base()
        .into_iter()
        .map(|(_, n, x, y)| (n.to_string(), x, y))
        .collect()
}

/// Everything `idtrack experiments` runs.
pub struct Plan {
    pub exps: Vec<String>,
    pub seeds: Vec<u64>,
    pub settings: RunSettings,
}

impl Plan {
    /// One experiment, seed 1, cut to `duration_s`, camera at `camera_rate_hz` (tests, examples).
    pub fn short(
        exp: &str,
        duration_s: f64,
        camera_rate_hz: Option<f64>,
        methods: Vec<Method>,
    ) -> Self {
        Plan {
            exps: vec![exp.to_string()],
            seeds: vec![1],
            settings: RunSettings {
                duration_s: Some(duration_s),
                camera_rate_hz,
                methods,
            },
        }
    }

    /// Simulated seconds of every simulation of the plan (closed-loop experiments run once per
    /// method), for progress and time estimates.
    pub fn simulated_seconds(&self) -> anyhow::Result<f64> {
        let mut total = 0.0;
        for exp in &self.exps {
            let sc = scenario(exp, &self.settings)?;
            total += sc.duration_s * self.seeds.len() as f64 * self.runs_per_seed(&sc)? as f64;
        }
        Ok(total)
    }

    /// The simulations of the plan (one progress line each).
    pub fn simulations(&self) -> anyhow::Result<u64> {
        let mut n = 0;
        for exp in &self.exps {
            let sc = scenario(exp, &self.settings)?;
            n += (self.seeds.len() * self.runs_per_seed(&sc)?) as u64;
        }
        Ok(n)
    }

    fn runs_per_seed(&self, sc: &Scenario) -> anyhow::Result<usize> {
        Ok(if follow_mode(sc)?.is_some() {
            self.settings.methods.len()
        } else {
            1
        })
    }
}

/// `make_faces` for `--faces model`: a [`ModelFaces`] per simulation, seeded by its seed.
pub fn model_faces(
    params: FaceModelParams,
) -> impl Fn(&Scenario, u64) -> anyhow::Result<Box<dyn SimFaceSource>> + Sync {
    move |_sc, seed| {
        Ok(
            Box::new(ModelFaces::new(params.clone(), gallery_names(), seed))
                as Box<dyn SimFaceSource>,
        )
    }
}

/// Builds the face source of one simulation from its scenario and seed.
pub type MakeFaces<'a> = dyn FnMut(&Scenario, u64) -> anyhow::Result<Box<dyn SimFaceSource>> + 'a;

/// Share of simulated time done and an estimate of the time left, for progress lines.
struct Progress {
    total: f64,
    done: f64,
    t0: Instant,
}

impl Progress {
    fn new(plan: &Plan) -> anyhow::Result<Self> {
        Ok(Progress {
            total: plan.simulated_seconds()?.max(1e-9),
            done: 0.0,
            t0: Instant::now(),
        })
    }

    /// One simulation of `simulated_s` seconds has finished.
    fn line(&mut self, simulated_s: f64, text: &str) -> String {
        self.done += simulated_s;
        let wall = self.t0.elapsed().as_secs_f64();
        let left = wall * (self.total - self.done).max(0.0) / self.done.max(1e-9);
        format!(
            "[{:>3.0}% of {:.0} simulated s, {wall:.0} s elapsed, ~{left:.0} s left] {text}",
            100.0 * self.done / self.total,
            self.total
        )
    }
}

fn add_runs(results: &mut crate::report::Results, exp: &str, rs: Vec<(Method, SeedResult)>) {
    for (m, r) in rs {
        results
            .runs
            .entry(exp.to_string())
            .or_default()
            .entry(m.key().to_string())
            .or_default()
            .push(r);
    }
}

/// Run the plan. `make_faces(exp scenario, seed)` builds the face source of each simulation.
/// Each progress line (one per simulation) starts with the share of simulated time done and an
/// estimate of the wall-clock time left.
pub fn run_plan(
    plan: &Plan,
    make_faces: &mut MakeFaces<'_>,
    progress: &mut dyn FnMut(&str),
) -> anyhow::Result<crate::report::Results> {
    let face_set = Arc::new(FaceSet::embedded()?);
    let mut results = crate::report::Results::default();
    let mut prog = Progress::new(plan)?;
    for exp in &plan.exps {
        let sc = scenario(exp, &plan.settings)?;
        for &seed in &plan.seeds {
            let mut mk = |s: u64| make_faces(&sc, s);
            let mut line = |text: &str| progress(&prog.line(sc.duration_s, text));
            let rs = run_seed(exp, seed, &plan.settings, &mut mk, &face_set, &mut line)?;
            add_runs(&mut results, exp, rs);
        }
    }
    Ok(results)
}

/// Builds face sources from any thread.
pub type MakeFacesSync<'a> =
    dyn Fn(&Scenario, u64) -> anyhow::Result<Box<dyn SimFaceSource>> + Sync + 'a;

/// [`run_plan`] with its simulations spread over `jobs` threads: one unit per (experiment, seed)
/// of an open-loop experiment (every method sees the same simulation), one per (experiment,
/// seed, method) of a closed-loop one (each method drives its own robot). The results are the
/// same as [`run_plan`]'s (each simulation is deterministic for its seed) and in the same order.
pub fn run_plan_parallel(
    plan: &Plan,
    jobs: usize,
    make_faces: &MakeFacesSync<'_>,
    progress: &(dyn Fn(&str) + Sync),
) -> anyhow::Result<crate::report::Results> {
    use std::sync::atomic::{AtomicUsize, Ordering};
    use std::sync::Mutex;
    let face_set = Arc::new(FaceSet::embedded()?);
    let prog = Mutex::new(Progress::new(plan)?);
    let mut units: Vec<(&String, u64, RunSettings)> = Vec::new();
    for e in &plan.exps {
        let closed = follow_mode(&scenario(e, &plan.settings)?)?.is_some();
        for &s in &plan.seeds {
            if closed {
                for &m in &plan.settings.methods {
                    let one = RunSettings {
                        methods: vec![m],
                        ..plan.settings.clone()
                    };
                    units.push((e, s, one));
                }
            } else {
                units.push((e, s, plan.settings.clone()));
            }
        }
    }
    type Out = anyhow::Result<Vec<(Method, SeedResult)>>;
    let outputs: Mutex<Vec<Option<Out>>> = Mutex::new((0..units.len()).map(|_| None).collect());
    let next = AtomicUsize::new(0);
    std::thread::scope(|scope| {
        for _ in 0..jobs.clamp(1, units.len().max(1)) {
            scope.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::SeqCst);
                let Some((exp, seed, settings)) = units.get(i) else {
                    break;
                };
                let out = scenario(exp, settings).and_then(|sc| {
                    let mut mk = |s: u64| make_faces(&sc, s);
                    let mut line = |text: &str| {
                        let l = prog.lock().map(|mut p| p.line(sc.duration_s, text));
                        progress(&l.unwrap_or_else(|_| text.to_string()))
                    };
                    run_seed(exp, *seed, settings, &mut mk, &face_set, &mut line)
                });
                if let Ok(mut o) = outputs.lock() {
                    o[i] = Some(out);
                }
            });
        }
    });
    let outputs = outputs
        .into_inner()
        .map_err(|_| anyhow::anyhow!("a worker thread panicked"))?;
    let mut results = crate::report::Results::default();
    for ((exp, _, _), out) in units.iter().zip(outputs) {
        let rs = out.ok_or_else(|| anyhow::anyhow!("{exp}: a worker thread panicked"))??;
        add_runs(&mut results, exp, rs);
    }
    Ok(results)
}
