//! `idtrack experiments`: the paper's five experiments with every method, tables, charts, JSON.
use anyhow::{bail, Context};
use clap::{Args, Subcommand, ValueEnum};
use idtrack_experiments::face_model::FaceModelParams;
use idtrack_experiments::runner::{model_faces, run_plan, run_plan_parallel, Plan, RunSettings};
use idtrack_experiments::Method;
use std::path::PathBuf;
use std::time::Instant;

#[derive(Args)]
#[command(args_conflicts_with_subcommands = true)]
pub struct ExperimentsArgs {
    #[command(subcommand)]
    pub command: Option<ExperimentsCommand>,
    #[command(flatten)]
    pub run: RunArgs,
}

#[derive(Subcommand)]
pub enum ExperimentsCommand {
    /// Measure the real face networks on simulator images and write the `--faces model` parameters.
    CalibrateFaces(CalibrateArgs),
    /// Draw one frame of a follow run where SNNTS and the improved fusion disagree (top-down PNG).
    HardMoment(HardMomentArgs),
}

#[derive(Args)]
pub struct HardMomentArgs {
    /// The PNG to write.
    #[arg(long, default_value = "docs/img/experiments_hard_moment.png")]
    pub out: PathBuf,
    /// A follow experiment (the improved fusion drives, SNNTS runs beside it on the same data).
    /// Default: the crossing stress test, where people cross between robot and target often.
    #[arg(long, default_value = "exp5_crossing")]
    pub exp: String,
    #[command(flatten)]
    pub run: OneRun,
    /// Parameter file of the face model (default: the measured file shipped with idtrack).
    #[arg(long)]
    pub face_params: Option<PathBuf>,
    /// Seconds of trail drawn behind everyone.
    #[arg(long, default_value_t = 4.0, value_parser = crate::args::non_negative)]
    pub trail: f64,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum FacesArg {
    /// Fast statistical model of the recogniser (parameters measured by `calibrate-faces`).
    Model,
    /// The real networks (MTCNN + embedder) on every rendered image: slow.
    Real,
}

#[derive(Args)]
pub struct RunArgs {
    /// Folder for report.md, results.json and the charts.
    #[arg(long, default_value = "experiments-out")]
    pub out: PathBuf,
    /// A fast run (< 2 min): one seed, 20 s per experiment, camera at 10 Hz.
    #[arg(long)]
    pub quick: bool,
    /// Number of seeds (1..=N). Default 6 (closed-loop runs differ by up to 20 points from one
    /// seed to the next, so fewer seeds say little), or 1 with --quick.
    #[arg(long)]
    pub seeds: Option<u64>,
    /// Simulations run at once, on threads; results are identical to one job's. With `--faces
    /// real` each thread loads its own set of networks (the gallery is enrolled once). Default:
    /// the number of CPUs.
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Face recognition: the statistical model or the real networks.
    #[arg(long, value_enum, default_value = "model")]
    pub faces: FacesArg,
    /// Parameter file of the face model (default: the measured file shipped with idtrack).
    #[arg(long)]
    pub face_params: Option<PathBuf>,
    /// Experiments to run, comma-separated (default exp1,...,exp5 and the two variants
    /// exp5_crossing and exp5_target_leaves).
    #[arg(long, value_delimiter = ',')]
    pub exp: Vec<String>,
    /// Methods to run, comma-separated (facenet_depth, tracker_first_frame_ids, snnts, improved).
    #[arg(long, value_delimiter = ',')]
    pub methods: Vec<String>,
    /// Cut each experiment to this many seconds.
    #[arg(long, value_parser = crate::args::positive)]
    pub duration: Option<f64>,
    /// Camera rate override, Hz.
    #[arg(long, value_parser = crate::args::positive)]
    pub camera_rate: Option<f64>,
    /// Gallery file for `--faces real` (default: enrol the shared face set's train/ folder).
    #[arg(long)]
    pub gallery: Option<PathBuf>,
    /// Face models directory for `--faces real`.
    #[arg(long)]
    pub models_dir: Option<PathBuf>,
    /// With `--faces real`: run the networks on at most this many images per second (as
    /// `identify --face-rate`); default: every image.
    #[arg(long, value_parser = crate::args::positive)]
    pub face_rate: Option<f64>,
    /// With `--faces real`: where the detector looks (`faces.search`): `full` (every image
    /// whole) or `tracks` (the tracks' heads, plus a full sweep every second).
    #[arg(long, value_enum, default_value = "full")]
    pub face_search: FaceSearchArg,
    /// With `--faces real`: recognise each track once, then verify (`faces.once.enabled`);
    /// other faces keep their track's last name (counted as `embeddings_skipped`).
    #[arg(long)]
    pub once_per_track: bool,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum FaceSearchArg {
    /// Every image whole.
    Full,
    /// The projected heads of the tracker's confirmed tracks, plus a slow full-frame sweep.
    Tracks,
}

impl RunArgs {
    /// The face source's settings these flags ask for (the config's defaults otherwise).
    fn face_settings(&self) -> idtrack_pipeline::FaceSettings {
        let mut s = idtrack_pipeline::FaceSettings {
            rate_hz: self.face_rate,
            search: match self.face_search {
                FaceSearchArg::Full => idtrack_pipeline::SearchKind::Full,
                FaceSearchArg::Tracks => idtrack_pipeline::SearchKind::Tracks,
            },
            ..Default::default()
        };
        s.once.enabled = self.once_per_track;
        s
    }
}

#[derive(Args)]
pub struct CalibrateArgs {
    /// Where to write the parameters (JSON).
    #[arg(long)]
    pub out: PathBuf,
    /// Simulated seconds per experiment measured.
    #[arg(long, default_value_t = 60.0, value_parser = crate::args::positive)]
    pub seconds: f64,
    /// Camera rate while measuring, Hz (every image goes through the networks).
    #[arg(long, default_value_t = 3.0, value_parser = crate::args::positive)]
    pub camera_rate: f64,
    /// Experiments to measure on.
    #[arg(long, value_delimiter = ',', default_value = "exp1,exp2,exp3,exp5")]
    pub exp: Vec<String>,
    /// Number of seeds measured.
    #[arg(long, default_value_t = 1)]
    pub seeds: u64,
    /// The first seed (seeds first-seed .. first-seed + seeds - 1): measure on seeds the
    /// real-against-model comparison does not use.
    #[arg(long, default_value_t = 1)]
    pub first_seed: u64,
    /// Drive the following experiments in closed loop with these methods' followers on the real
    /// faces (the views `--faces real` gives), one run per method; default: the simulator's
    /// ground-truth controller.
    #[arg(long, value_delimiter = ',')]
    pub drive: Vec<String>,
    /// Face gallery from `idtrack face enroll` (default: enrol the built-in photos' people now).
    #[arg(long)]
    pub gallery: Option<PathBuf>,
    /// Directory of the face models (default: `idtrack models install`'s).
    #[arg(long)]
    pub models_dir: Option<PathBuf>,
}

#[derive(Args)]
pub struct ReportArgs {
    /// The `results.json` an `idtrack experiments --out DIR` run wrote.
    pub results: PathBuf,
    /// Write `report.md` and the charts (`frame_categories.png`, `clearmot.png`) into this
    /// folder. Without it the Markdown goes to standard output.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Only Table I and Table II (what the README quotes).
    #[arg(long, conflicts_with = "out")]
    pub tables: bool,
}

/// `idtrack report`: the figures of the docs from a results.json, by one command.
pub fn report(a: ReportArgs) -> anyhow::Result<()> {
    let src = a.results.display().to_string();
    let text = std::fs::read_to_string(&a.results).with_context(|| format!("reading {src}"))?;
    let v: serde_json::Value =
        serde_json::from_str(&text).with_context(|| format!("{src}: not JSON"))?;
    let r = idtrack_experiments::report::Results::from_json(&v, &src)?;
    if r.runs.is_empty() {
        bail!("{src}: no experiments in it");
    }
    match &a.out {
        Some(dir) => {
            let charts = r.write_report(dir)?;
            println!(
                "wrote {} ({})",
                dir.join("report.md").display(),
                charts.join(", ")
            );
        }
        None if a.tables => print!("{}\n{}", r.table1(), r.table2()),
        None => print!("{}", r.markdown(&[])),
    }
    Ok(())
}

pub fn run(a: ExperimentsArgs) -> anyhow::Result<()> {
    match a.command {
        Some(ExperimentsCommand::CalibrateFaces(c)) => calibrate(c),
        Some(ExperimentsCommand::HardMoment(h)) => hard_moment(h),
        None => run_experiments(a.run),
    }
}

fn run_experiments(a: RunArgs) -> anyhow::Result<()> {
    let seeds = a.seeds.unwrap_or(if a.quick { 1 } else { 6 });
    if seeds == 0 {
        bail!("--seeds must be at least 1");
    }
    let exps: Vec<String> = if a.exp.is_empty() {
        idtrack_experiments::report::EXPS
            .iter()
            .chain(&idtrack_experiments::report::EXTRA_EXPS)
            .map(|s| s.to_string())
            .collect()
    } else {
        a.exp.clone()
    };
    let methods: Vec<Method> = if a.methods.is_empty() {
        Method::ALL.to_vec()
    } else {
        a.methods
            .iter()
            .map(|m| {
                Method::from_key(m).with_context(|| {
                    format!("--methods: unknown method `{m}` (facenet_depth, tracker_first_frame_ids, snnts, improved)")
                })
            })
            .collect::<anyhow::Result<_>>()?
    };
    let duration = a.duration.or(a.quick.then_some(20.0));
    let camera_rate = a.camera_rate.or(a.quick.then_some(10.0));
    let plan = Plan {
        exps: exps.clone(),
        seeds: (1..=seeds).collect(),
        settings: RunSettings {
            duration_s: duration,
            camera_rate_hz: camera_rate,
            methods,
        },
    };
    let params = match &a.face_params {
        Some(p) => FaceModelParams::load(p)?,
        None => FaceModelParams::default_params(),
    };
    let faces_desc = match a.faces {
        FacesArg::Model => {
            if params.is_placeholder() {
                eprintln!("WARNING: the face model uses PLACEHOLDER parameters (not measured from the networks); run `idtrack experiments calibrate-faces`.");
            }
            format!("model: {}", params.source)
        }
        FacesArg::Real => {
            let f = a.face_settings();
            format!(
                "real networks, {} images, search {:?}, once per track {}",
                f.rate_hz
                    .map_or("all".into(), |r| format!("at most {r} Hz of")),
                f.search,
                f.once.enabled
            )
        }
    };
    let t0 = Instant::now();
    eprintln!(
        "running {} simulated seconds ({} experiments x {seeds} seeds; closed-loop experiments once per method)",
        plan.simulated_seconds()?,
        exps.len()
    );
    let jobs = a
        .jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    // On a terminal a bar of simulations with its ETA, the per-simulation lines above it; piped
    // or under CI the lines alone.
    let bar = crate::progress::bar(
        plan.simulations()?,
        "simulations",
        "experiments".into(),
        false,
    );
    let line = |l: &str| {
        if bar.is_hidden() {
            eprintln!("{l}");
        } else {
            bar.println(l);
            bar.inc(1);
        }
    };
    let mut results = match a.faces {
        FacesArg::Model if jobs > 1 => {
            let make = model_faces(params);
            run_plan_parallel(&plan, jobs, &make, &line)?
        }
        FacesArg::Model => run_plan(&plan, &mut model_faces(params), &mut |l| line(l))?,
        FacesArg::Real if jobs > 1 => {
            // One recogniser per thread (the networks hold state; the gallery is enrolled once).
            let make =
                real_faces_parallel(a.gallery.clone(), a.models_dir.clone(), a.face_settings())?;
            run_plan_parallel(&plan, jobs, make.as_ref(), &line)?
        }
        FacesArg::Real => {
            let mut make = real_faces(a.gallery.clone(), a.models_dir.clone(), a.face_settings())?;
            run_plan(&plan, make.as_mut(), &mut |l| line(l))?
        }
    };
    bar.finish();
    let wall = t0.elapsed().as_secs_f64();
    let s = &mut results.settings;
    s.insert("faces".into(), faces_desc);
    s.insert("seeds".into(), format!("{seeds} (1..={seeds})"));
    s.insert(
        "duration".into(),
        match duration {
            Some(d) => format!("each experiment cut to {d} s"),
            None => {
                "full scenarios (exp1 60 s .. exp5 120 s, see crates/idtrack-sim/scenarios)".into()
            }
        },
    );
    s.insert(
        "camera rate".into(),
        camera_rate.map_or("scenario default (30 Hz)".into(), |r| format!("{r} Hz")),
    );
    s.insert(
        "wall clock".into(),
        format!("{wall:.0} s ({jobs} simulations at a time)"),
    );
    s.insert(
        "command".into(),
        std::env::args().collect::<Vec<_>>().join(" "),
    );
    let charts = results.write(&a.out)?;
    println!("{}", results.table1());
    println!("{}", results.table2());
    println!("{}", results.table_extra());
    for c in results.checks_by_seed() {
        println!(
            "[{}] {} (holds in {} of {} seeds on its own)",
            if c.ok { "ok" } else { "FAIL" },
            c.text,
            c.seeds_ok,
            c.seeds
        );
    }
    println!(
        "\nwrote {} (report.md, results.json, {}) in {wall:.0} s",
        a.out.display(),
        charts.join(", ")
    );
    Ok(())
}

/// One simulated run: its seed, length and camera rate (`hard-moment`, `diagnose trace`).
#[derive(Args)]
pub struct OneRun {
    /// Simulator seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Cut the scenario to this many seconds.
    #[arg(long, value_parser = crate::args::positive)]
    pub duration: Option<f64>,
    /// Camera rate, Hz (default: the scenario's).
    #[arg(long, value_parser = crate::args::positive)]
    pub camera_rate: Option<f64>,
}

fn hard_moment(a: HardMomentArgs) -> anyhow::Result<()> {
    let params = match &a.face_params {
        Some(p) => FaceModelParams::load(p)?,
        None => FaceModelParams::default_params(),
    };
    let settings = RunSettings {
        duration_s: a.run.duration,
        camera_rate_hz: a.run.camera_rate,
        methods: vec![],
    };
    let target = idtrack_experiments::runner::scenario(&a.exp, &settings)?
        .target
        .unwrap_or_default();
    let t0 = Instant::now();
    let (m, trail) =
        idtrack_experiments::hard_moment::find(&a.exp, a.run.seed, &settings, params, a.trail)?;
    idtrack_experiments::hard_moment::draw(&m, &trail, &a.exp, &target, &a.out)?;
    println!(
        "{}: t = {:.1} s ({}); wrote {} in {:.0} s",
        a.exp,
        m.t,
        m.why.join("; "),
        a.out.display(),
        t0.elapsed().as_secs_f64()
    );
    Ok(())
}

#[cfg(not(feature = "face"))]
fn real_faces(
    _gallery: Option<PathBuf>,
    _models: Option<PathBuf>,
    _faces: idtrack_pipeline::FaceSettings,
) -> anyhow::Result<Box<idtrack_experiments::runner::MakeFaces<'static>>> {
    bail!("--faces real needs idtrack built with the `face` feature")
}

#[cfg(not(feature = "face"))]
fn real_faces_parallel(
    _gallery: Option<PathBuf>,
    _models: Option<PathBuf>,
    _faces: idtrack_pipeline::FaceSettings,
) -> anyhow::Result<Box<idtrack_experiments::runner::MakeFacesSync<'static>>> {
    bail!("--faces real needs idtrack built with the `face` feature")
}

#[cfg(feature = "face")]
fn real_faces_parallel(
    gallery: Option<PathBuf>,
    models: Option<PathBuf>,
    faces: idtrack_pipeline::FaceSettings,
) -> anyhow::Result<Box<idtrack_experiments::runner::MakeFacesSync<'static>>> {
    let pool = std::sync::Arc::new(idtrack_experiments::real_faces::RecogniserPool::new(
        gallery.as_deref(),
        models.as_deref(),
        faces,
    )?);
    Ok(Box::new(move |_sc, _seed| {
        Ok(Box::new(pool.source()?) as Box<dyn idtrack_experiments::runner::SimFaceSource>)
    }))
}

#[cfg(not(feature = "face"))]
fn calibrate(_a: CalibrateArgs) -> anyhow::Result<()> {
    bail!("calibrate-faces needs idtrack built with the `face` feature")
}

#[cfg(feature = "face")]
fn real_faces(
    gallery: Option<PathBuf>,
    models: Option<PathBuf>,
    faces: idtrack_pipeline::FaceSettings,
) -> anyhow::Result<Box<idtrack_experiments::runner::MakeFaces<'static>>> {
    let rec = idtrack_experiments::real_faces::recogniser(gallery.as_deref(), models.as_deref())?;
    let rec = std::rc::Rc::new(std::cell::RefCell::new(rec));
    Ok(Box::new(move |_sc, _seed| {
        Ok(Box::new(idtrack_experiments::real_faces::RealFaces::shared(
            rec.clone(),
            &faces,
        ))
            as Box<dyn idtrack_experiments::runner::SimFaceSource>)
    }))
}

#[cfg(feature = "face")]
fn calibrate(a: CalibrateArgs) -> anyhow::Result<()> {
    let rec =
        idtrack_experiments::real_faces::recogniser(a.gallery.as_deref(), a.models_dir.as_deref())?;
    let drive = a
        .drive
        .iter()
        .map(|k| Method::from_key(k).with_context(|| format!("--drive: unknown method `{k}`")))
        .collect::<anyhow::Result<Vec<_>>>()?;
    let t0 = Instant::now();
    let bar = crate::progress::LineBar::new(
        (a.exp.len() as u64) * a.seeds,
        "simulations",
        "calibrate-faces".into(),
    );
    let (mut params, report) = idtrack_experiments::calibrate::calibrate(
        &a.exp,
        (a.first_seed..a.first_seed + a.seeds).collect(),
        a.seconds,
        a.camera_rate,
        &drive,
        rec,
        &mut |line| bar.step(&format!("[{:>5.0} s] {line}", t0.elapsed().as_secs_f64())),
    )?;
    bar.finish();
    // The exact command (with --out) that measured them.
    params.source = format!(
        "measured by `idtrack {}` ({})",
        std::env::args().skip(1).collect::<Vec<_>>().join(" "),
        params.source
    );
    let text = serde_json::to_string_pretty(&params)?;
    std::fs::write(&a.out, text).with_context(|| format!("{}", a.out.display()))?;
    println!("{report}");
    println!("wrote {}", a.out.display());
    Ok(())
}
