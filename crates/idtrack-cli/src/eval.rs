//! `idtrack eval`.
use clap::Args;

#[derive(Args)]
pub struct EvalArgs {
    #[arg(long)]
    pub gt: std::path::PathBuf,
    #[arg(long)]
    pub hyp: std::path::PathBuf,
}

pub fn run(_a: EvalArgs) -> anyhow::Result<()> {
    anyhow::bail!("`idtrack eval` is not built yet")
}
