//! `idtrack bench face`: median time per stage (detection, alignment, embedding) for a 640x480
//! frame with one face and with three faces, on one core (tract runs single-threaded), for each
//! detector (MTCNN, RetinaFace).
//!
//! Two clocks per stage: wall time, and the thread's CPU time (`CLOCK_THREAD_CPUTIME_ID`), which
//! leaves out the time the thread waits for a core on a loaded machine. The load average is
//! printed with the table.
//!
//! With `--out DIR` it also writes the two frames as PNG and `workload.json`: every network call
//! of one frame (model file, input shape) with tract's median time per model, so that
//! `scripts/bench_face_ort.py` can run the same calls with onnxruntime and print the ratio.
//!
//! [`profile_net`] (`idtrack diagnose profile-net`): the time of each node of one network, to see
//! which ops dominate.

use crate::backend::{InferenceBackend, NetOutput, Network, TractBackend};
use crate::imgproc::load_rgb;
use crate::{DetectorConfig, DetectorKind, EmbedderKind, FaceModels, FacePipeline, ModelStore};
use anyhow::{Context, Result};
use idtrack_core::{RgbImage, Stamp};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// Every network call: model file, input shape, wall time, thread CPU time.
type Log = Arc<Mutex<Vec<(String, Vec<usize>, Duration, Duration)>>>;

/// This thread's CPU time.
pub fn thread_cpu() -> Duration {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes into the timespec we own.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    Duration::new(ts.tv_sec as u64, ts.tv_nsec as u32)
}

fn load_average() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_else(|_| "?".into())
}

/// Wraps a network to log each call's shape and time.
struct Recording {
    inner: Box<dyn Network>,
    name: String,
    log: Log,
}

impl Network for Recording {
    fn run(&mut self, input: &[f32], shape: &[usize], outputs: &mut Vec<NetOutput>) -> Result<()> {
        let (t, c) = (Instant::now(), thread_cpu());
        self.inner.run(input, shape, outputs)?;
        let (wall, cpu) = (t.elapsed(), thread_cpu() - c);
        self.log
            .lock()
            .unwrap()
            .push((self.name.clone(), shape.to_vec(), wall, cpu));
        Ok(())
    }
}

struct RecordingBackend(Log);

impl InferenceBackend for RecordingBackend {
    fn load(&self, path: &Path) -> Result<Box<dyn Network>> {
        Ok(Box::new(Recording {
            inner: TractBackend.load(path)?,
            name: path.file_name().unwrap().to_string_lossy().to_string(),
            log: self.0.clone(),
        }))
    }
}

/// Crops the centre of `img` to the aspect `w:h` and resizes to `w x h`.
fn fit(img: &RgbImage, w: u32, h: u32) -> image::RgbImage {
    let src = image::RgbImage::from_raw(img.width, img.height, img.data.clone()).unwrap();
    let (sw, sh) = (img.width as f64, img.height as f64);
    let a = w as f64 / h as f64;
    let (cw, ch) = if sw / sh > a {
        (sh * a, sh)
    } else {
        (sw, sw / a)
    };
    let x0 = ((sw - cw) / 2.0) as u32;
    let y0 = ((sh - ch) / 2.0) as u32;
    let c = image::imageops::crop_imm(&src, x0, y0, cw as u32, ch as u32).to_image();
    image::imageops::resize(&c, w, h, image::imageops::FilterType::Triangle)
}

fn to_core(i: image::RgbImage) -> RgbImage {
    RgbImage {
        stamp: Stamp::ZERO,
        width: i.width(),
        height: i.height(),
        data: i.into_raw(),
    }
}

/// The two benchmark frames, composed from the repository's photos (`data/faces`).
fn frames(faces: &Path) -> Result<Vec<(&'static str, RgbImage)>> {
    let one = load_rgb(&faces.join("extra/obama-480p.jpg"), Stamp::ZERO)?;
    let pair = load_rgb(
        &faces.join("knn_examples/test/obama_and_biden.jpg"),
        Stamp::ZERO,
    )?;
    let alex = load_rgb(
        &faces.join("knn_examples/test/alex_lacamoire1.jpg"),
        Stamp::ZERO,
    )?;
    let mut three = image::RgbImage::new(640, 480);
    image::imageops::replace(&mut three, &fit(&pair, 427, 480), 0, 0);
    image::imageops::replace(&mut three, &fit(&alex, 213, 480), 427, 0);
    Ok(vec![
        ("one_face", to_core(fit(&one, 640, 480))),
        ("three_faces", to_core(three)),
    ])
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        return f64::NAN;
    }
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        (v[n / 2 - 1] + v[n / 2]) / 2.0
    }
}

/// One stage's samples: wall and CPU milliseconds.
#[derive(Default)]
struct Samples {
    wall: Vec<f64>,
    cpu: Vec<f64>,
}

impl Samples {
    fn push(&mut self, wall: Duration, cpu: Duration) {
        self.wall.push(wall.as_secs_f64() * 1e3);
        self.cpu.push(cpu.as_secs_f64() * 1e3);
    }
    fn cell(&self) -> String {
        format!(
            "{:>7.1} / {:<6.1}",
            median(self.wall.clone()),
            median(self.cpu.clone())
        )
    }
}

/// What to measure.
#[derive(Debug, Clone)]
pub struct BenchOptions {
    /// Timed runs per frame, after two warm-up runs.
    pub iters: usize,
    /// Also write the two frames (PNG) and `workload.json` here.
    pub out: Option<PathBuf>,
    pub embedder: EmbedderKind,
    pub detectors: Vec<DetectorKind>,
    /// The detectors' smallest face, pixels (default: each detector's default).
    pub min_face: Option<f64>,
    /// The repository's face photos (`data/faces`).
    pub photos: PathBuf,
    /// Where the models are installed (default: the model store's folder).
    pub models_dir: Option<PathBuf>,
}

/// Runs the benchmark and writes one table per detector to `out`.
pub fn bench(o: &BenchOptions, out: &mut dyn Write) -> Result<()> {
    let (iters, kind, min_face) = (o.iters, o.embedder, o.min_face);
    let faces = &o.photos;
    let store = ModelStore::new(o.models_dir.as_deref());
    let frames = frames(faces).with_context(|| {
        format!(
            "the benchmark frames are composed from the photos in {} (the repository's data/faces)",
            faces.display()
        )
    })?;
    if let Some(d) = &o.out {
        std::fs::create_dir_all(d)?;
        for (name, img) in &frames {
            image::RgbImage::from_raw(img.width, img.height, img.data.clone())
                .unwrap()
                .save(d.join(format!("{name}.png")))?;
        }
    }
    let mut workload = BTreeMap::new();
    for &det in &o.detectors {
        let models = FaceModels::from_store_for(&store, kind, det)?;
        let mut cfg = DetectorConfig {
            kind: det,
            ..Default::default()
        };
        if let Some(m) = min_face {
            cfg.mtcnn.min_face_size = m;
            cfg.retinaface.min_face_size = m;
        }
        let min_face_used = match det {
            DetectorKind::Mtcnn => cfg.mtcnn.min_face_size,
            DetectorKind::RetinaFace => cfg.retinaface.min_face_size,
        };
        let log: Log = Arc::default();
        let t_load = Instant::now();
        let mut pipe = FacePipeline::load_with(&models, &cfg, &RecordingBackend(log.clone()))?;
        let load_ms = t_load.elapsed().as_secs_f64() * 1e3;
        writeln!(out,
            "\n{} (min face {min_face_used} px) + {}, tract single-threaded; median of {iters} runs after warm-up; wall / thread-CPU ms (model load {load_ms:.0} ms)",
            det.name(),
            kind.name()
        )?;
        writeln!(
            out,
            "{:<12} {:>5} {:>16} {:>16} {:>16} {:>16}",
            "frame", "faces", "detect", "align", "embed", "total"
        )?;
        for (name, img) in &frames {
            // Warm-up: builds the plans for this frame's shapes.
            let n_faces = pipe.analyse(img)?.len();
            pipe.analyse(img)?;
            let (mut d, mut a, mut e, mut t) = (
                Samples::default(),
                Samples::default(),
                Samples::default(),
                Samples::default(),
            );
            let mut per_model: BTreeMap<String, Vec<f64>> = BTreeMap::new();
            let mut per_model_cpu: BTreeMap<String, Vec<f64>> = BTreeMap::new();
            let mut calls = Vec::new();
            let (mut fimg, mut inputs) = (Vec::new(), Vec::new());
            for i in 0..iters {
                log.lock().unwrap().clear();
                // The pipeline's stages one by one (as `FacePipeline::analyse_timed`), each on
                // both clocks.
                let (w0, c0) = (Instant::now(), thread_cpu());
                let found = pipe.detector.detect(img)?;
                let (w1, c1) = (Instant::now(), thread_cpu());
                crate::imgproc::to_f32(img, &mut fimg);
                inputs.clear();
                for f in &found {
                    pipe.embedder.align(
                        &fimg,
                        img.width as usize,
                        img.height as usize,
                        f,
                        &mut inputs,
                    );
                }
                let (w2, c2) = (Instant::now(), thread_cpu());
                if !found.is_empty() {
                    pipe.embedder.embed_aligned(&inputs, found.len())?;
                }
                let (w3, c3) = (Instant::now(), thread_cpu());
                d.push(w1 - w0, c1 - c0);
                a.push(w2 - w1, c2 - c1);
                e.push(w3 - w2, c3 - c2);
                t.push(w3 - w0, c3 - c0);
                let ms = |x: Duration| x.as_secs_f64() * 1e3;
                let mut sums: BTreeMap<String, (f64, f64)> = BTreeMap::new();
                for (m, shape, dt, dc) in log.lock().unwrap().iter() {
                    let e = sums.entry(m.clone()).or_default();
                    e.0 += ms(*dt);
                    e.1 += ms(*dc);
                    if i == 0 {
                        calls.push(serde_json::json!({"model": m, "shape": shape}));
                    }
                }
                for (m, (w, c)) in sums {
                    per_model.entry(m.clone()).or_default().push(w);
                    per_model_cpu.entry(m).or_default().push(c);
                }
            }
            writeln!(
                out,
                "{:<12} {:>5} {:>16} {:>16} {:>16} {:>16}",
                name,
                n_faces,
                d.cell(),
                a.cell(),
                e.cell(),
                t.cell()
            )?;
            let pm: BTreeMap<String, f64> =
                per_model.into_iter().map(|(k, v)| (k, median(v))).collect();
            let pmc: BTreeMap<String, f64> = per_model_cpu
                .into_iter()
                .map(|(k, v)| (k, median(v)))
                .collect();
            for (m, v) in &pm {
                writeln!(
                    out,
                    "{:<12}   network {m}: {v:.2} / {:.2} ms per frame",
                    "", pmc[m]
                )?;
            }
            workload.insert(
                format!("{}/{name}", det.name()),
                serde_json::json!({"faces": n_faces, "calls": calls, "tract_ms_per_model": pm,
                    "tract_cpu_ms_per_model": pmc,
                    "tract_total_ms": median(t.wall.clone()), "tract_total_cpu_ms": median(t.cpu.clone())}),
            );
        }
        writeln!(out, "load average (1/5/15 min): {}", load_average())?;
    }
    if let Some(dir) = &o.out {
        let w = serde_json::json!({"models_dir": store.dir, "frames": workload});
        std::fs::write(dir.join("workload.json"), serde_json::to_string_pretty(&w)?)?;
        eprintln!("wrote {}", dir.join("workload.json").display());
    }
    Ok(())
}

/// Per-node time of the network in `path` on a fixed pseudo-random input of `shape` in [-1, 1]:
/// the total, the time per op kind, and the `top` slowest nodes, means of `iters` runs after
/// three warm-up runs.
pub fn profile_net(
    path: &Path,
    shape: &[usize],
    iters: usize,
    top: usize,
    out: &mut dyn Write,
) -> Result<()> {
    let n: usize = shape.iter().product();
    let input: Vec<f32> = (0..n)
        .map(|i| ((i.wrapping_mul(2654435761) % 2001) as f32 / 1000.0) - 1.0)
        .collect();
    let mut net = crate::backend::TractNet::load(path)?;
    net.profile(&input, shape, 3)?; // warm-up
    let nodes = net.profile(&input, shape, iters)?;
    let ms = |d: Duration| d.as_secs_f64() * 1e3 / iters as f64;
    let total: f64 = nodes.iter().map(|t| ms(t.time)).sum();
    writeln!(
        out,
        "{}: {} nodes, {total:.2} ms per run (mean of {iters})",
        path.display(),
        nodes.len()
    )?;
    let mut by_op: BTreeMap<String, (f64, usize)> = BTreeMap::new();
    for t in &nodes {
        let kind = t.op.split_whitespace().next().unwrap_or("").to_string();
        let e = by_op.entry(kind).or_default();
        e.0 += ms(t.time);
        e.1 += 1;
    }
    let mut by_op: Vec<_> = by_op.into_iter().collect();
    by_op.sort_by(|a, b| b.1 .0.total_cmp(&a.1 .0));
    writeln!(out, "\nby op kind:")?;
    for (k, (t, c)) in &by_op {
        writeln!(out, "{t:>8.3} ms {:>5.1} % {c:>4}x {k}", 100.0 * t / total)?;
    }
    let mut sorted: Vec<_> = nodes.iter().collect();
    sorted.sort_by_key(|t| std::cmp::Reverse(t.time));
    writeln!(out, "\ntop {top} nodes:")?;
    for t in sorted.iter().take(top) {
        let op: String = t.op.chars().take(110).collect();
        writeln!(out, "{:>8.3} ms  {:<40} {op}", ms(t.time), t.name)?;
    }
    Ok(())
}
