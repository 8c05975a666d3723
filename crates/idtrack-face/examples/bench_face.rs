//! Face pipeline benchmark: median time per stage (detection, alignment, embedding) for a 640x480
//! frame with one face and with three faces, on one core (tract runs single-threaded).
//!
//! `cargo run --release -p idtrack-face --example bench_face -- [--iters N] [--out DIR] [--embedder E]`
//!
//! With `--out DIR` it also writes the two frames as PNG and `workload.json`: every network call
//! of one frame (model file, input shape) with tract's median time per model, so that
//! `scripts/bench_face_ort.py` can run the same calls with onnxruntime and print the ratio.

use anyhow::{Context, Result};
use idtrack_core::{RgbImage, Stamp};
use idtrack_face::backend::{InferenceBackend, NetOutput, Network, TractBackend};
use idtrack_face::imgproc::load_rgb;
use idtrack_face::{EmbedderKind, FaceModels, FacePipeline, ModelStore, MtcnnConfig};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

type Log = Arc<Mutex<Vec<(String, Vec<usize>, Duration)>>>;

/// Wraps a network to log each call's shape and time.
struct Recording {
    inner: Box<dyn Network>,
    name: String,
    log: Log,
}

impl Network for Recording {
    fn run(&mut self, input: &[f32], shape: &[usize], outputs: &mut Vec<NetOutput>) -> Result<()> {
        let t = Instant::now();
        self.inner.run(input, shape, outputs)?;
        self.log
            .lock()
            .unwrap()
            .push((self.name.clone(), shape.to_vec(), t.elapsed()));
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

/// The two benchmark frames, composed from the shared photos.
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

fn main() -> Result<()> {
    let mut iters = 30usize;
    let mut out: Option<PathBuf> = None;
    let mut kind = EmbedderKind::MobileFaceNet;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--iters" => iters = args.next().context("--iters N")?.parse()?,
            "--out" => out = Some(args.next().context("--out DIR")?.into()),
            "--embedder" => kind = EmbedderKind::parse(&args.next().context("--embedder E")?)?,
            _ => anyhow::bail!("unknown argument {a}"),
        }
    }
    let faces = idtrack_core::testdata::shared_dir().join("data/faces");
    let models = FaceModels::from_store(&ModelStore::new(None), kind)?;
    let log: Log = Arc::default();
    let t_load = Instant::now();
    let mut pipe = FacePipeline::load(
        &models,
        MtcnnConfig::default(),
        &RecordingBackend(log.clone()),
    )?;
    let load_ms = t_load.elapsed().as_secs_f64() * 1e3;
    let frames = frames(&faces)?;
    if let Some(d) = &out {
        std::fs::create_dir_all(d)?;
    }
    println!(
        "face pipeline, MTCNN + {}, tract single-threaded; median of {iters} runs after warm-up (model load {load_ms:.0} ms)",
        kind.name()
    );
    println!(
        "{:<12} {:>5} {:>10} {:>10} {:>10} {:>10}",
        "frame", "faces", "detect ms", "align ms", "embed ms", "total ms"
    );
    let mut workload = BTreeMap::new();
    for (name, img) in &frames {
        // Warm-up: builds the plans for this frame's shapes.
        let n_faces = pipe.analyse(img)?.len();
        pipe.analyse(img)?;
        let (mut d, mut a, mut e, mut t) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let mut per_model: BTreeMap<String, Vec<f64>> = BTreeMap::new();
        let mut calls = Vec::new();
        for i in 0..iters {
            log.lock().unwrap().clear();
            let (_, st) = pipe.analyse_timed(img)?;
            let ms = |x: Duration| x.as_secs_f64() * 1e3;
            d.push(ms(st.detect));
            a.push(ms(st.align));
            e.push(ms(st.embed));
            t.push(ms(st.detect + st.align + st.embed));
            let mut sums: BTreeMap<String, f64> = BTreeMap::new();
            for (m, shape, dt) in log.lock().unwrap().iter() {
                *sums.entry(m.clone()).or_default() += ms(*dt);
                if i == 0 {
                    calls.push(serde_json::json!({"model": m, "shape": shape}));
                }
            }
            for (m, s) in sums {
                per_model.entry(m).or_default().push(s);
            }
        }
        println!(
            "{:<12} {:>5} {:>10.2} {:>10.2} {:>10.2} {:>10.2}",
            name,
            n_faces,
            median(d),
            median(a),
            median(e),
            median(t.clone())
        );
        let pm: BTreeMap<String, f64> =
            per_model.into_iter().map(|(k, v)| (k, median(v))).collect();
        for (m, v) in &pm {
            println!("{:<12}   network {m}: {v:.2} ms/frame", "");
        }
        workload.insert(
            name.to_string(),
            serde_json::json!({"faces": n_faces, "calls": calls, "tract_ms_per_model": pm, "tract_total_ms": median(t)}),
        );
        if let Some(dir) = &out {
            image::RgbImage::from_raw(img.width, img.height, img.data.clone())
                .unwrap()
                .save(dir.join(format!("{name}.png")))?;
        }
    }
    if let Some(dir) = &out {
        let w = serde_json::json!({"models_dir": ModelStore::new(None).dir, "frames": workload});
        std::fs::write(dir.join("workload.json"), serde_json::to_string_pretty(&w)?)?;
        eprintln!("wrote {}", dir.join("workload.json").display());
    }
    Ok(())
}
