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

pub fn run(c: DiagnoseCommand) -> anyhow::Result<()> {
    match c {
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
