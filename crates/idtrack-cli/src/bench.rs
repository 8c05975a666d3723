//! `idtrack bench ...`: benchmarks that print a table. `sim` (the simulator's speed per
//! scenario) lives with `idtrack sim`; `face` (the face pipeline's stages) in
//! `idtrack_face::bench`; `render` (one camera frame and one scan) here.
use clap::{Args, Subcommand};
use std::path::PathBuf;

#[derive(Subcommand)]
pub enum BenchCommand {
    /// The simulator's speed per scenario: wall and CPU time against real time, per sensor.
    Sim(crate::sim::BenchArgs),
    /// The face pipeline: median time per stage (detect, align, embed) on a 640x480 frame with
    /// one and with three faces, per detector, on one core (needs the `face` feature and the
    /// installed models).
    Face(FaceBenchArgs),
    /// The simulator's renderers: minimum wall time of one camera frame (per phase) and one scan
    /// on Exp 2's first state, over 100 runs.
    Render,
    /// The tracker's cost against the beam count: CPU time per scan and per beam of segmentation
    /// and of leg detection, on a room scan of 16k to 1M beams (linear: the ns per beam stay flat).
    Beams(BeamsArgs),
    /// The live node over loopback DDS: a Cyclone DDS peer's laser at 12 Hz and 640 x 480
    /// camera at 30 Hz; scan-to-/people and image-to-name latency, drops, CPU.
    Node(crate::bench_node::NodeBenchArgs),
}

#[derive(Args)]
pub struct BeamsArgs {
    /// Beam counts, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "16000,64000,256000,1000000",
          value_parser = clap::value_parser!(usize))]
    pub beams: Vec<usize>,
}

#[derive(Args)]
pub struct FaceBenchArgs {
    /// Timed runs per frame, after two warm-up runs.
    #[arg(long, default_value_t = 30, value_parser = clap::value_parser!(u64).range(1..))]
    pub iters: u64,
    /// Also write the two frames (PNG) and `workload.json` (every network call, for
    /// `scripts/bench_face_ort.py`) into this folder.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Embedder: mobilefacenet or facenet.
    #[arg(long, default_value = "mobilefacenet")]
    pub embedder: String,
    /// Detector: mtcnn, retinaface or both.
    #[arg(long, default_value = "both")]
    pub detector: String,
    /// The detectors' smallest face, pixels (default: each detector's own).
    #[arg(long, value_parser = crate::args::positive)]
    pub min_face: Option<f64>,
    /// The photos the two frames are composed from (the repository's `data/faces`).
    #[arg(long, default_value = "data/faces")]
    pub photos: PathBuf,
    /// Folder of the installed models (default: the model store's).
    #[arg(long)]
    pub models_dir: Option<PathBuf>,
    /// Which tables: `stages` (one frame, per stage), `stream` (ms per camera frame over an
    /// experiment's camera stream, per search mode) or `both`.
    #[arg(long, default_value = "both", value_parser = ["stages", "stream", "both"])]
    pub table: String,
    /// The stream table's experiment (driven by the simulator's ground-truth controller, so every
    /// mode sees the same images).
    #[arg(long, default_value = "exp5")]
    pub stream_exp: String,
    #[arg(long, default_value_t = 1)]
    pub stream_seed: u64,
    /// Cut the stream to this many seconds (default: the whole experiment).
    #[arg(long, value_parser = crate::args::positive)]
    pub stream_seconds: Option<f64>,
    /// Camera rate of the stream, Hz (default: the experiment's, 30 Hz for Exp 5).
    #[arg(long, value_parser = crate::args::positive)]
    pub stream_camera_hz: Option<f64>,
    /// Run the full search (which keeps no state from frame to frame) on every N-th frame only:
    /// at 150 ms a frame the whole 120 s stream would take 9 minutes.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..))]
    pub full_every: u64,
}

pub fn run(c: BenchCommand) -> anyhow::Result<()> {
    match c {
        BenchCommand::Sim(a) => crate::sim::bench(a),
        BenchCommand::Face(a) => face(a),
        BenchCommand::Render => render(),
        BenchCommand::Node(a) => crate::bench_node::run(a),
        BenchCommand::Beams(a) => {
            println!("| beams | segment (ms) | ns per beam | detect (ms) | ns per beam |");
            println!("|---|---|---|---|---|");
            for c in idtrack_track::bench::beam_costs(&a.beams) {
                let n = c.beams as f64;
                println!(
                    "| {} | {:.2} | {:.0} | {:.2} | {:.0} |",
                    c.beams,
                    c.segment_s * 1e3,
                    c.segment_s * 1e9 / n,
                    c.detect_s * 1e3,
                    c.detect_s * 1e9 / n
                );
            }
            Ok(())
        }
    }
}

#[cfg(feature = "face")]
fn face(a: FaceBenchArgs) -> anyhow::Result<()> {
    use anyhow::Context;
    use idtrack_face::{DetectorKind, EmbedderKind};
    let detectors = if a.detector == "both" {
        vec![DetectorKind::Mtcnn, DetectorKind::RetinaFace]
    } else {
        vec![DetectorKind::parse(&a.detector).context("--detector")?]
    };
    if a.table != "stages" {
        stream(&a)?;
        if a.table == "stream" {
            return Ok(());
        }
    }
    let o = idtrack_face::bench::BenchOptions {
        iters: a.iters as usize,
        out: a.out,
        embedder: EmbedderKind::parse(&a.embedder).context("--embedder")?,
        detectors,
        min_face: a.min_face,
        photos: a.photos,
        models_dir: a.models_dir,
    };
    idtrack_face::bench::bench(&o, &mut std::io::stdout().lock())
}

/// The stream table: full search with every face embedded, tracks search, tracks search with
/// the once-per-track rule (`idtrack_experiments::face_stream`).
#[cfg(feature = "face")]
fn stream(a: &FaceBenchArgs) -> anyhow::Result<()> {
    use idtrack_experiments::face_stream::{bench, table, StreamMode, StreamSpec};
    use idtrack_pipeline::{FaceSettings, SearchKind};
    let mode = |label: &str, search, once: bool, every| {
        let mut faces = FaceSettings {
            search,
            ..Default::default()
        };
        faces.once.enabled = once;
        StreamMode {
            label: label.into(),
            faces,
            every,
        }
    };
    let modes = [
        mode("full, every face", SearchKind::Full, false, a.full_every),
        mode("tracks, every face", SearchKind::Tracks, false, 1),
        mode("tracks, once per track", SearchKind::Tracks, true, 1),
    ];
    let spec = StreamSpec {
        exp: a.stream_exp.clone(),
        seed: a.stream_seed,
        seconds: a.stream_seconds,
        camera_hz: a.stream_camera_hz,
    };
    let load = || std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    println!(
        "face cost per camera frame over {} seed {} (MTCNN + MobileFaceNet, one thread; load average before: {})",
        spec.exp,
        spec.seed,
        load().trim()
    );
    let rows = bench(&spec, &modes, a.models_dir.as_deref(), &mut |l| {
        eprintln!("{l}")
    })?;
    print!("{}", table(&rows));
    println!("load average after: {}", load().trim());
    Ok(())
}

#[cfg(not(feature = "face"))]
fn face(_a: FaceBenchArgs) -> anyhow::Result<()> {
    anyhow::bail!("bench face needs idtrack built with the `face` feature")
}

/// Minimum wall time of one camera frame (and of each of its phases) and of one scan on Exp 2's
/// first state; the minimum filters out other processes on a shared machine.
fn render() -> anyhow::Result<()> {
    use idtrack_sim::{camera::CameraRenderer, faces::FaceSet, laser::LaserSim, world, Scenario};
    use rand::SeedableRng;
    let sc = Scenario::builtin("exp2")?;
    let faces = FaceSet::embedded()?;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let robot = idtrack_core::Pose2D::new(sc.robot.x, sc.robot.y, 0.0);
    let people: Vec<_> = sc
        .people
        .iter()
        .enumerate()
        .map(|(i, p)| world::Person::new(i, p, 0.0, robot, &mut rng))
        .collect();
    let mut prims = world::static_prims(&sc);
    for p in &people {
        p.parts(&mut prims);
    }
    let mut cam = CameraRenderer::new(&sc.camera, &mut rng);
    let mut eps = vec![Default::default(); people.len()];
    let mut best = f64::MAX;
    let mut phases = [f32::MAX; 5];
    for _ in 0..100 {
        let t = std::time::Instant::now();
        let f = cam.render(
            idtrack_core::Stamp::ZERO,
            robot,
            1.2,
            2.7,
            [120, 100, 90],
            [220; 3],
            &prims,
            &people,
            &sc.lighting,
            &faces,
            &mut eps,
            &mut rng,
        );
        std::hint::black_box(f);
        best = best.min(t.elapsed().as_secs_f64());
        for (p, q) in phases.iter_mut().zip(cam.phase_ms) {
            *p = p.min(q);
        }
    }
    println!("phase minima (columns, rasterise, faces, rgb noise, depth) ms: {phases:?}");
    let mut laser = LaserSim::new(&sc.laser);
    let mut lbest = f64::MAX;
    for _ in 0..100 {
        let t = std::time::Instant::now();
        std::hint::black_box(laser.render(
            idtrack_core::Stamp::ZERO,
            robot,
            0.25,
            &prims,
            people.len(),
            &mut rng,
        ));
        lbest = lbest.min(t.elapsed().as_secs_f64());
    }
    println!(
        "camera frame min {:.3} ms, scan min {:.3} ms",
        best * 1e3,
        lbest * 1e3
    );
    Ok(())
}
