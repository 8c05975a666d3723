//! The face networks' cost per camera frame over one experiment's camera stream, per search mode
//! (the stream table of `idtrack bench face`).
//!
//! Every mode sees the same stream: the simulator is driven by its ground-truth controller (which
//! never looks at faces), so the images, and the tracks of the SNNTS pipeline that listens to
//! them, are the same from mode to mode. Each mode runs the real networks on the images it is
//! given and the pipeline takes their faces; only the face calls are timed.

use crate::real_faces::recogniser;
use crate::Method;
use idtrack_core::{ControlInput, Controller, SensorMessage, Twist};
use idtrack_face::bench::thread_cpu;
use idtrack_face::FaceRecogniser;
use idtrack_fusion::CameraGeometry;
use idtrack_pipeline::{FaceSettings, GuidedSearch, Pipeline, SearchStats};
use idtrack_sim::{FaceSet, GroundTruthController, Simulator};
use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

/// One search mode of the table.
#[derive(Debug, Clone)]
pub struct StreamMode {
    pub label: String,
    pub faces: FaceSettings,
    /// Run the networks on every `every`-th camera frame only (a sample of the stream, for a
    /// stateless mode that is too slow to run on all of it); 1: every frame.
    pub every: u64,
}

/// What one mode cost.
#[derive(Debug, Clone)]
pub struct StreamRow {
    pub label: String,
    /// Camera frames of the stream, and those given to the networks.
    pub frames: u64,
    pub frames_run: u64,
    /// Wall time per frame, ms.
    pub ms_median: f64,
    pub ms_mean: f64,
    pub ms_p95: f64,
    /// The thread's CPU time per frame, ms (leaves out waiting for a core on a loaded machine).
    pub cpu_median: f64,
    pub cpu_mean: f64,
    pub faces_per_frame: f64,
    pub named_per_frame: f64,
    pub embeddings_per_frame: f64,
    pub skipped_per_frame: f64,
    pub search: SearchStats,
}

/// The stream: experiment `exp`, `seed`, cut to `seconds` when given, camera at `camera_hz` when
/// given.
#[derive(Debug, Clone)]
pub struct StreamSpec {
    pub exp: String,
    pub seed: u64,
    pub seconds: Option<f64>,
    pub camera_hz: Option<f64>,
}

struct Listener<'a> {
    drive: GroundTruthController,
    pipeline: Pipeline,
    search: &'a mut GuidedSearch<FaceRecogniser>,
    camera: Option<CameraGeometry>,
    camera_mount: idtrack_core::SensorMount,
    every: u64,
    frames: u64,
    ms: Vec<f64>,
    cpu_ms: Vec<f64>,
    faces: u64,
    named: u64,
    failures: u64,
}

impl Controller for Listener<'_> {
    fn on_message(&mut self, input: &ControlInput<'_>) -> Option<Twist> {
        let msg = input.message;
        if let SensorMessage::CameraInfo { info, .. } = msg {
            self.camera = Some(CameraGeometry::new(*info, self.camera_mount));
        }
        self.pipeline.on_message(msg);
        if let (SensorMessage::Rgb(img), Some(cam)) = (msg, self.camera) {
            self.frames += 1;
            if (self.frames - 1).is_multiple_of(self.every) {
                let hints = self.pipeline.track_hints();
                let (t, c) = (Instant::now(), thread_cpu());
                let found = self.search.faces_near(img, &cam, Some(&hints));
                self.ms.push(t.elapsed().as_secs_f64() * 1e3);
                self.cpu_ms.push((thread_cpu() - c).as_secs_f64() * 1e3);
                match found {
                    Ok(f) => {
                        self.faces += f.len() as u64;
                        self.named +=
                            f.iter().filter(|f| f.name != idtrack_core::UNKNOWN).count() as u64;
                        self.pipeline.on_faces(img.stamp, &f);
                    }
                    Err(_) => self.failures += 1,
                }
            }
        }
        self.drive.on_message(input)
    }
}

/// Run every mode over the stream, with one recogniser (`models_dir`, the built-in gallery)
/// loaded once. `progress` gets a line per mode.
pub fn bench(
    spec: &StreamSpec,
    modes: &[StreamMode],
    models_dir: Option<&Path>,
    progress: &mut dyn FnMut(&str),
) -> anyhow::Result<Vec<StreamRow>> {
    let settings = crate::runner::RunSettings {
        duration_s: spec.seconds,
        camera_rate_hz: spec.camera_hz,
        methods: vec![Method::Snnts],
    };
    let sc = crate::runner::scenario(&spec.exp, &settings)?;
    let face_set = Arc::new(FaceSet::embedded()?);
    let mut nets = Some(recogniser(None, models_dir)?);
    let mut rows = Vec::new();
    for m in modes {
        anyhow::ensure!(m.every >= 1, "mode {}: every must be >= 1", m.label);
        let mut sim = Simulator::with_faces(&sc, spec.seed, face_set.clone())?;
        let mut search = idtrack_pipeline::faces::guided(
            nets.take().expect("the recogniser is given back"),
            &m.faces,
        );
        let t0 = Instant::now();
        let mut l = Listener {
            drive: GroundTruthController::for_scenario(&sc),
            pipeline: crate::pipeline::pipeline(Method::Snnts, &sim, None)?,
            search: &mut search,
            camera: None,
            camera_mount: sim.camera_mount(),
            every: m.every,
            frames: 0,
            ms: Vec::new(),
            cpu_ms: Vec::new(),
            faces: 0,
            named: 0,
            failures: 0,
        };
        sim.run_to_end(&mut l, |_| {});
        anyhow::ensure!(
            l.failures == 0,
            "mode {}: the networks failed on {} frames",
            m.label,
            l.failures
        );
        let run = l.ms.len().max(1) as f64;
        let q = |v: &[f64], p: f64| {
            let mut s = v.to_vec();
            s.sort_by(f64::total_cmp);
            s.get(((s.len() as f64 - 1.0) * p).round() as usize)
                .copied()
                .unwrap_or(f64::NAN)
        };
        let row = StreamRow {
            label: m.label.clone(),
            frames: l.frames,
            frames_run: l.ms.len() as u64,
            ms_median: q(&l.ms, 0.5),
            ms_mean: l.ms.iter().sum::<f64>() / run,
            ms_p95: q(&l.ms, 0.95),
            cpu_median: q(&l.cpu_ms, 0.5),
            cpu_mean: l.cpu_ms.iter().sum::<f64>() / run,
            faces_per_frame: l.faces as f64 / run,
            named_per_frame: l.named as f64 / run,
            embeddings_per_frame: search.stats.embeddings as f64 / run,
            skipped_per_frame: search.stats.embeddings_skipped as f64 / run,
            search: search.stats,
        };
        progress(&format!(
            "{}: {} of {} frames in {:.0} s",
            m.label,
            row.frames_run,
            row.frames,
            t0.elapsed().as_secs_f64()
        ));
        rows.push(row);
        nets = Some(search.nets);
    }
    Ok(rows)
}

/// The table of [`bench`]'s rows, Markdown, with each row's mean CPU time against the first
/// row's.
pub fn table(rows: &[StreamRow]) -> String {
    let mut s = String::from(
        "| search | frames run | CPU ms per frame, median | CPU mean | wall ms, median | wall mean | wall p95 | CPU mean vs first row | faces per frame | named per frame | embeddings per frame | skipped per frame | full-frame scans |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    let base = rows.first().map(|r| r.cpu_mean).unwrap_or(f64::NAN);
    for r in rows {
        s += &format!(
            "| {} | {} of {} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1}x less | {:.2} | {:.2} | {:.2} | {:.2} | {} |\n",
            r.label,
            r.frames_run,
            r.frames,
            r.cpu_median,
            r.cpu_mean,
            r.ms_median,
            r.ms_mean,
            r.ms_p95,
            base / r.cpu_mean,
            r.faces_per_frame,
            r.named_per_frame,
            r.embeddings_per_frame,
            r.skipped_per_frame,
            r.search.full_frames
        );
    }
    s
}
