//! `idtrack diagnose`: tools that show why a closed-loop run went as it did (not part of the
//! experiments' figures). Each prints a table to stdout; progress and timings go to stderr.
use anyhow::Context;
use clap::{Args, Subcommand, ValueEnum};
use idtrack_experiments::diagnose::{self, Runs};
use idtrack_experiments::Method;

#[derive(Subcommand)]
pub enum DiagnoseCommand {
    /// One closed-loop run second by second: the target's true place and face, what the method
    /// believes, and the follower's command.
    Trace(TraceArgs),
    /// Per-seed figures of the experiments (MOTA, strict MOTA, target-correct frames, the
    /// tracker's MOTA and switches, the closed-loop outcome) and their means.
    Seeds(SeedsArgs),
    /// Why a method has incorrect frames: each incorrect person-scan put down to its cause.
    Misnames(MisnamesArgs),
    /// Why a method leaves people unnamed: each missed person-scan put down to its cause.
    Unnamed(UnnamedArgs),
    /// What the follower does while the target's name is in doubt (improved fusion).
    DoubtHolds(DoubtHoldsArgs),
    /// The improved fusion with one change off at a time, and SNNTS, on the same messages.
    Ablation(AblationArgs),
    /// The appearance descriptor's distances, same person against different people.
    AppearanceDistances(DistancesArgs),
    /// Real networks against the statistical face model on the same images, in closed loop
    /// (needs the `face` feature and the installed models).
    FaceFidelity(FaceFidelityArgs),
    /// Why the laser misses people: each person-scan put down to the first stage that lost them.
    MissCauses(MissCausesArgs),
    /// Who leaves the robot's view and for how long (ground-truth controller).
    Visibility(VisibilityArgs),
    /// One hash per sensor stream of a simulated run, to compare two builds byte for byte.
    SimDigest(SimDigestArgs),
    /// Per-node time of one face network in tract: which ops dominate (needs the `face`
    /// feature).
    ProfileNet(ProfileNetArgs),
    /// Hours of simulated time through the runtime pipeline at full sensor rates: resident memory
    /// and every collection the pipeline holds, sampled, to show they stay flat.
    Soak(SoakArgs),
}

#[derive(Args)]
pub struct SoakArgs {
    /// A built-in scenario or a scenario file (its people walk their loops again and again).
    #[arg(long, default_value = "exp5")]
    pub exp: String,
    /// The method that drives the robot.
    #[arg(long, default_value = "improved")]
    pub method: String,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Simulated seconds (3600: one hour).
    #[arg(long, default_value_t = 3600.0, value_parser = crate::args::positive)]
    pub seconds: f64,
    /// A sample every this many simulated seconds.
    #[arg(long, default_value_t = 30.0, value_parser = crate::args::positive)]
    pub every: f64,
    /// Camera rate, Hz (default: the scenario's, 30 Hz).
    #[arg(long, value_parser = crate::args::positive)]
    pub camera_rate: Option<f64>,
    /// Write the samples as CSV here.
    #[arg(long)]
    pub csv: Option<std::path::PathBuf>,
    /// Draw memory and collection sizes over time as a PNG here.
    #[arg(long)]
    pub png: Option<std::path::PathBuf>,
}

#[derive(Args)]
pub struct TraceArgs {
    /// A built-in scenario (exp1..exp5, exp5_crossing, exp5_target_leaves) or a scenario file.
    #[arg(long, default_value = "exp5")]
    pub exp: String,
    /// The method that drives the robot: snnts, improved, facenet_depth, tracker_first_frame_ids.
    #[arg(long, default_value = "snnts")]
    pub method: String,
    #[command(flatten)]
    pub run: crate::experiments::OneRun,
    /// The person to watch (default: the scenario's target).
    #[arg(long)]
    pub target: Option<String>,
    /// Also print every scan between these times, seconds: `FROM,TO` (truth, the tracker's
    /// detections and every track, tentative ones too).
    #[arg(long, value_delimiter = ',', value_parser = crate::args::non_negative)]
    pub window: Vec<f64>,
}

/// The runs of a multi-seed diagnostic.
#[derive(Args)]
pub struct SeedRuns {
    /// A built-in scenario (exp1..exp5, exp5_crossing, exp5_target_leaves).
    #[arg(long, default_value = "exp5")]
    pub exp: String,
    /// Simulator seeds, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "1,2,3,4,5,6")]
    pub seeds: Vec<u64>,
    /// Cut the scenario to this many seconds.
    #[arg(long, value_parser = crate::args::positive)]
    pub duration: Option<f64>,
}

impl SeedRuns {
    fn runs(self) -> Runs {
        Runs {
            exp: self.exp,
            seeds: self.seeds,
            duration_s: self.duration,
        }
    }
}

/// Changes of the improved fusion to switch off, for an A/B within one build.
#[derive(Args)]
pub struct ImprovedOff {
    /// Comma-separated: `pending` (pending_face_s), `apart` (elimination_apart), `revoke`
    /// (elimination_apart_revoke).
    #[arg(long, value_delimiter = ',',
          value_parser = clap::builder::PossibleValuesParser::new(diagnose::IMPROVED_CHANGES))]
    pub improved_off: Vec<String>,
}

#[derive(Args)]
pub struct SeedsArgs {
    /// Experiments, comma-separated.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "exp1,exp2,exp3,exp4,exp5"
    )]
    pub exp: Vec<String>,
    /// Methods, comma-separated (default all four).
    #[arg(long, value_delimiter = ',')]
    pub methods: Vec<String>,
    /// Simulator seeds, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "1,2,3")]
    pub seeds: Vec<u64>,
    /// Cut each scenario to this many seconds.
    #[arg(long, value_parser = crate::args::positive)]
    pub duration: Option<f64>,
    /// Simulations run at once (the figures do not depend on it).
    #[arg(long, default_value_t = 2, value_parser = clap::value_parser!(u64).range(1..))]
    pub jobs: u64,
}

#[derive(Args)]
pub struct MisnamesArgs {
    #[command(flatten)]
    pub runs: SeedRuns,
    /// The method: snnts, improved, facenet_depth, tracker_first_frame_ids.
    #[arg(long, default_value = "improved")]
    pub method: String,
    #[command(flatten)]
    pub off: ImprovedOff,
    /// The improved fusion's `elimination_max_unheld_s`, seconds (default: its default).
    #[arg(long, value_parser = crate::args::non_negative)]
    pub max_unheld: Option<f64>,
    /// Also print every incorrect scan on a ghost track and every guess episode.
    #[arg(long)]
    pub verbose: bool,
}

#[derive(Args)]
pub struct UnnamedArgs {
    #[command(flatten)]
    pub runs: SeedRuns,
    /// The method: snnts, improved, facenet_depth, tracker_first_frame_ids.
    #[arg(long, default_value = "improved")]
    pub method: String,
    #[command(flatten)]
    pub off: ImprovedOff,
}

#[derive(Args)]
pub struct DoubtHoldsArgs {
    #[command(flatten)]
    pub runs: SeedRuns,
    #[command(flatten)]
    pub off: ImprovedOff,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum FaceModelArg {
    /// The measured face model shipped with idtrack.
    Model,
    /// The shaped, unmeasured model with wrong names: a harder recogniser.
    Placeholder,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum VariantsArg {
    /// SNNTS, the improved fusion, and the improved fusion with each change off in turn.
    Changes,
    /// SNNTS, the improved fusion, and the improved fusion with the appearance cue.
    Appearance,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum DriverArg {
    /// The default improved fusion drives Exp 3-5.
    Improved,
    /// The improved fusion with the appearance cue drives Exp 3-5.
    Appearance,
}

#[derive(Args)]
pub struct AblationArgs {
    /// Experiments, comma-separated.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "exp1,exp2,exp3,exp4,exp5"
    )]
    pub exp: Vec<String>,
    /// Simulator seeds, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "1")]
    pub seeds: Vec<u64>,
    /// Cut each scenario to this many seconds.
    #[arg(long, value_parser = crate::args::positive)]
    pub duration: Option<f64>,
    /// The face model that feeds every variant.
    #[arg(long, value_enum, default_value = "model")]
    pub face_model: FaceModelArg,
    /// Which variants to compare.
    #[arg(long, value_enum, default_value = "changes")]
    pub set: VariantsArg,
    /// Who drives the robot in the closed-loop experiments.
    #[arg(long, value_enum, default_value = "improved")]
    pub driver: DriverArg,
}

#[derive(Args)]
pub struct DistancesArgs {
    /// Experiments, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "exp2")]
    pub exp: Vec<String>,
    /// Simulator seeds, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "1")]
    pub seeds: Vec<u64>,
    /// Cut each scenario to this many seconds (default: in full).
    #[arg(long, value_parser = crate::args::positive)]
    pub duration: Option<f64>,
}

#[derive(Args)]
pub struct FaceFidelityArgs {
    /// A built-in scenario (exp1..exp5, exp5_crossing, exp5_target_leaves).
    #[arg(long, default_value = "exp5_target_leaves")]
    pub exp: String,
    /// The method that drives the robot: snnts, improved, facenet_depth, tracker_first_frame_ids.
    #[arg(long, default_value = "snnts")]
    pub method: String,
    /// Simulator seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Cut the scenario to this many seconds.
    #[arg(long, value_parser = crate::args::positive)]
    pub duration: Option<f64>,
    /// Camera rate, Hz (the real networks take 0.05-0.2 s of CPU per image).
    #[arg(long, default_value_t = 10.0, value_parser = crate::args::positive)]
    pub camera_rate: f64,
    /// Also write every pasted face's row to this CSV file.
    #[arg(long)]
    pub csv: Option<std::path::PathBuf>,
    /// The face model's parameter file (default: the measured file shipped with idtrack).
    #[arg(long)]
    pub face_params: Option<std::path::PathBuf>,
    /// Hand the method the real names at the projected head centres instead of the boxes'.
    #[arg(long)]
    pub head_columns: bool,
}

#[derive(Args)]
pub struct MissCausesArgs {
    /// A built-in scenario or a scenario file.
    #[arg(long, default_value = "exp5")]
    pub scenario: String,
    /// Simulator seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Count scans from this time on, seconds (the tracker runs from the start).
    #[arg(long, default_value_t = 5.0, value_parser = crate::args::non_negative)]
    pub from: f64,
    /// Stop at this time, seconds.
    #[arg(long, default_value_t = 120.0, value_parser = crate::args::positive)]
    pub to: f64,
    /// Leg classifier file (default: the committed forest).
    #[arg(long)]
    pub model: Option<std::path::PathBuf>,
    /// Tracker configuration, JSON (default: the default configuration).
    #[arg(long)]
    pub tracker_config: Option<std::path::PathBuf>,
}

#[derive(Args)]
pub struct VisibilityArgs {
    /// A built-in scenario or a scenario file.
    #[arg(long, default_value = "exp3")]
    pub scenario: String,
    /// Simulator seeds, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "1,2,3")]
    pub seeds: Vec<u64>,
    /// Cut the scenario to this many seconds.
    #[arg(long, value_parser = crate::args::positive)]
    pub duration: Option<f64>,
}

#[derive(Args)]
pub struct SimDigestArgs {
    /// A built-in scenario.
    #[arg(long, default_value = "exp2")]
    pub scenario: String,
    /// Simulated seconds.
    #[arg(long, default_value_t = 5.0, value_parser = crate::args::positive)]
    pub duration: f64,
    /// Also write every 15th colour and depth image, raw, to this file.
    #[arg(long)]
    pub dump: Option<std::path::PathBuf>,
}

#[derive(Args)]
pub struct ProfileNetArgs {
    /// The network file, e.g. ~/.cache/idtrack/models/MobileFaceNet.tflite.
    pub model: std::path::PathBuf,
    /// Input shape, comma-separated, e.g. 1,112,112,3.
    #[arg(long, value_delimiter = ',', required = true)]
    pub shape: Vec<usize>,
    /// Timed runs (after three warm-up runs).
    #[arg(long, default_value_t = 30, value_parser = clap::value_parser!(u64).range(1..))]
    pub iters: u64,
    /// Slowest nodes to list.
    #[arg(long, default_value_t = 30)]
    pub top: usize,
}

/// A method by its `results.json` key; the error lists the keys.
fn method(key: &str) -> anyhow::Result<Method> {
    Method::from_key(key).with_context(|| {
        format!(
            "--method: expected one of {}, got {key:?}",
            Method::ALL.map(|m| m.key()).join(", ")
        )
    })
}

fn soak(a: SoakArgs) -> anyhow::Result<()> {
    use idtrack_experiments::diagnose::soak::{growth, soak, to_csv, SoakOptions};
    let mut outputs = vec![];
    if let Some(p) = &a.csv {
        outputs.push(("--csv", p.as_path()));
    }
    if let Some(p) = &a.png {
        outputs.push(("--png", p.as_path()));
    }
    crate::output::refuse_inputs(&outputs, &[])?;
    let o = SoakOptions {
        exp: a.exp,
        method: method(&a.method)?,
        seed: a.seed,
        seconds: a.seconds,
        every_s: a.every,
        camera_rate_hz: a.camera_rate,
    };
    let bar = crate::progress::bar(a.seconds as u64, "simulated s", "soak".into(), false);
    let samples = soak(&o, &mut |s| bar.set_position(s.t_s as u64))?;
    bar.finish_and_clear();
    println!("| series | after the first tenth | at the end | largest |");
    println!("|---|---|---|---|");
    for (k, early, end, max) in growth(&samples) {
        println!("| {k} | {early:.1} | {end:.1} | {max:.1} |");
    }
    if let Some(p) = &a.csv {
        crate::output::write_text(p, &to_csv(&samples))?;
        println!("wrote {}", p.display());
    }
    if let Some(p) = &a.png {
        idtrack_experiments::charts::soak_chart(&samples, p)?;
        println!("wrote {}", p.display());
    }
    Ok(())
}

/// The improved fusion's configuration for `--improved-off`.
fn improved(off: &ImprovedOff) -> anyhow::Result<idtrack_fusion::ImprovedConfig> {
    diagnose::improved_config_without(&off.improved_off)
}

pub fn run(c: DiagnoseCommand) -> anyhow::Result<()> {
    let out = &mut std::io::stdout().lock();
    match c {
        DiagnoseCommand::Soak(a) => soak(a),
        DiagnoseCommand::Trace(a) => {
            let window = match a.window.as_slice() {
                [] => None,
                [from, to] if from <= to => Some((*from, *to)),
                w => anyhow::bail!("--window: expected FROM,TO with FROM <= TO, got {w:?}"),
            };
            let o = diagnose::trace::TraceOptions {
                exp: a.exp,
                method: method(&a.method)?,
                seed: a.run.seed,
                duration_s: a.run.duration,
                camera_rate_hz: a.run.camera_rate,
                target: a.target,
                window,
            };
            diagnose::trace::trace(&o, out)
        }
        DiagnoseCommand::Seeds(a) => {
            let methods = if a.methods.is_empty() {
                Method::ALL.to_vec()
            } else {
                a.methods
                    .iter()
                    .map(|k| method(k).context("--methods"))
                    .collect::<anyhow::Result<_>>()?
            };
            let o = diagnose::seeds::SeedsOptions {
                exps: a.exp,
                methods,
                seeds: a.seeds,
                duration_s: a.duration,
                jobs: a.jobs as usize,
            };
            diagnose::seeds::seeds(&o, out)
        }
        DiagnoseCommand::Misnames(a) => {
            let mut improved = improved(&a.off)?;
            if let Some(s) = a.max_unheld {
                improved.elimination_max_unheld_s = s;
            }
            let o = diagnose::misnames::MisnamesOptions {
                method: method(&a.method)?,
                runs: a.runs.runs(),
                improved,
                verbose: a.verbose,
            };
            diagnose::misnames::misnames(&o, out)
        }
        DiagnoseCommand::Unnamed(a) => {
            let m = method(&a.method)?;
            diagnose::unnamed::unnamed(&a.runs.runs(), m, &improved(&a.off)?, out)
        }
        DiagnoseCommand::DoubtHolds(a) => {
            diagnose::doubt_holds::doubt_holds(&a.runs.runs(), &improved(&a.off)?, out)
        }
        DiagnoseCommand::Ablation(a) => {
            let o = diagnose::ablation::AblationOptions {
                exps: a.exp,
                seeds: a.seeds,
                duration_s: a.duration,
                placeholder_faces: a.face_model == FaceModelArg::Placeholder,
                set: match a.set {
                    VariantsArg::Changes => diagnose::ablation::VariantSet::Changes,
                    VariantsArg::Appearance => diagnose::ablation::VariantSet::Appearance,
                },
                appearance_driver: a.driver == DriverArg::Appearance,
            };
            diagnose::ablation::ablation(&o, out)
        }
        DiagnoseCommand::AppearanceDistances(a) => {
            diagnose::distances::distances(&a.exp, &a.seeds, a.duration, out)
        }
        DiagnoseCommand::FaceFidelity(a) => face_fidelity(a, out),
        DiagnoseCommand::MissCauses(a) => {
            if a.from > a.to {
                anyhow::bail!("--from {} is after --to {}", a.from, a.to);
            }
            let o = diagnose::miss_causes::MissCausesOptions {
                scenario: a.scenario,
                seed: a.seed,
                from_s: a.from,
                to_s: a.to,
                model: a.model,
                config: a.tracker_config,
            };
            diagnose::miss_causes::miss_causes(&o, out)
        }
        DiagnoseCommand::Visibility(a) => {
            diagnose::visibility::visibility(&a.scenario, &a.seeds, a.duration, out)
        }
        DiagnoseCommand::SimDigest(a) => {
            diagnose::digest::sim_digest(&a.scenario, a.duration, a.dump.as_deref(), out)
        }
        DiagnoseCommand::ProfileNet(a) => profile_net(a, out),
    }
}

#[cfg(feature = "face")]
fn profile_net(a: ProfileNetArgs, out: &mut dyn std::io::Write) -> anyhow::Result<()> {
    idtrack_face::bench::profile_net(&a.model, &a.shape, a.iters as usize, a.top, out)
}

#[cfg(not(feature = "face"))]
fn profile_net(_a: ProfileNetArgs, _out: &mut dyn std::io::Write) -> anyhow::Result<()> {
    anyhow::bail!("diagnose profile-net needs idtrack built with the `face` feature")
}

#[cfg(feature = "face")]
fn face_fidelity(a: FaceFidelityArgs, out: &mut dyn std::io::Write) -> anyhow::Result<()> {
    let o = diagnose::face_fidelity::FaceFidelityOptions {
        exp: a.exp,
        method: method(&a.method)?,
        seed: a.seed,
        duration_s: a.duration,
        camera_rate_hz: a.camera_rate,
        csv: a.csv,
        face_params: a.face_params,
        head_columns: a.head_columns,
    };
    diagnose::face_fidelity::face_fidelity(&o, out)
}

#[cfg(not(feature = "face"))]
fn face_fidelity(_a: FaceFidelityArgs, _out: &mut dyn std::io::Write) -> anyhow::Result<()> {
    anyhow::bail!("diagnose face-fidelity needs idtrack built with the `face` feature")
}
