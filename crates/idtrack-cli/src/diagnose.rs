//! `idtrack diagnose`: tools that show why a closed-loop run went as it did (not part of the
//! experiments' figures).
use anyhow::Context;
use clap::{Args, Subcommand};
use idtrack_experiments::diagnose::trace::{trace, TraceOptions};
use idtrack_experiments::Method;

#[derive(Subcommand)]
pub enum DiagnoseCommand {
    /// One closed-loop run second by second: the target's true place and face, what the method
    /// believes, and the follower's command.
    Trace(TraceArgs),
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

pub fn run(c: DiagnoseCommand) -> anyhow::Result<()> {
    match c {
        DiagnoseCommand::Soak(a) => soak(a),
        DiagnoseCommand::Trace(a) => {
            let method = Method::from_key(&a.method).with_context(|| {
                format!(
                    "--method: expected one of {}, got {:?}",
                    Method::ALL.map(|m| m.key()).join(", "),
                    a.method
                )
            })?;
            let window = match a.window.as_slice() {
                [] => None,
                [from, to] if from <= to => Some((*from, *to)),
                w => anyhow::bail!("--window: expected FROM,TO with FROM <= TO, got {w:?}"),
            };
            let o = TraceOptions {
                exp: a.exp,
                method,
                seed: a.run.seed,
                duration_s: a.run.duration,
                camera_rate_hz: a.run.camera_rate,
                target: a.target,
                window,
            };
            trace(&o, &mut std::io::stdout().lock())
        }
    }
}
