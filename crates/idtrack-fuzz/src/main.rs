//! `idtrack-fuzz`: fuzz every parser for a number of executions (or a time) each and print a
//! table of executions and crashes per target; crashing inputs are written to `--out`.
//! `scripts/fuzz.sh` runs the long version.

use anyhow::{bail, Context};
use clap::Parser;
use idtrack_fuzz::{fuzz, targets, Budget, Scratch};
use std::time::Duration;

#[derive(Parser)]
#[command(about = "Mutation fuzzing of idtrack's parsers (stable Rust, no coverage)")]
struct Args {
    /// Executions per target.
    #[arg(long, default_value_t = 100_000)]
    execs: u64,
    /// Stop each target after this many seconds even if `--execs` is not reached.
    #[arg(long)]
    seconds: Option<f64>,
    /// Only these targets (comma-separated; default all).
    #[arg(long, value_delimiter = ',')]
    targets: Vec<String>,
    /// Random seed of the mutations (runs repeat for a seed).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Where crashing inputs are written (`<target>-<n>.bin` with the panic in `.txt`).
    #[arg(long, default_value = "fuzz-crashes")]
    out: std::path::PathBuf,
}

fn main() -> anyhow::Result<()> {
    let a = Args::parse();
    let scratch = Scratch::new("cli").context("scratch directory")?;
    let all = targets::all(&scratch)?;
    for t in &a.targets {
        if !all.iter().any(|x| x.name == t) {
            let names: Vec<_> = all.iter().map(|x| x.name).collect();
            bail!(
                "--targets: unknown target {t:?} (targets: {})",
                names.join(", ")
            );
        }
    }
    let budget = Budget {
        executions: a.execs,
        time: a.seconds.map(Duration::from_secs_f64),
        seed: a.seed,
    };
    println!("| target | executions | crashes | exec/s | slowest input (ms) | covers |");
    println!("|---|---|---|---|---|---|");
    let mut crashed = 0;
    for t in all
        .iter()
        .filter(|t| a.targets.is_empty() || a.targets.iter().any(|n| n == t.name))
    {
        let r = fuzz(t, &scratch, budget);
        println!(
            "| {} | {} | {} | {:.0} | {:.1} | {} |",
            r.target,
            r.executions,
            r.crashes.len(),
            r.executions as f64 / r.elapsed_s.max(1e-9),
            r.slowest_s * 1e3,
            t.about
        );
        for (i, c) in r.crashes.iter().enumerate() {
            std::fs::create_dir_all(&a.out)?;
            let base = a.out.join(format!("{}-{i}", r.target));
            std::fs::write(base.with_extension("bin"), &c.input)?;
            std::fs::write(base.with_extension("txt"), &c.message)?;
            eprintln!("crash in {}: {} ({})", r.target, c.message, base.display());
        }
        crashed += r.crashes.len();
        if r.slowest_s > 1.0 {
            std::fs::create_dir_all(&a.out)?;
            let p = a.out.join(format!("{}-slowest.bin", r.target));
            std::fs::write(&p, &r.slowest)?;
            eprintln!(
                "slowest input of {}: {:.1} s ({})",
                r.target,
                r.slowest_s,
                p.display()
            );
        }
    }
    if crashed > 0 {
        bail!("{crashed} crashing inputs, written to {}", a.out.display());
    }
    Ok(())
}
