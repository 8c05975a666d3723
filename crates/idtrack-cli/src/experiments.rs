//! `idtrack experiments`.
use clap::Args;

#[derive(Args)]
pub struct ExperimentsArgs {
    #[arg(long)]
    pub out: Option<std::path::PathBuf>,
}

pub fn run(_a: ExperimentsArgs) -> anyhow::Result<()> {
    anyhow::bail!("`idtrack experiments` is not built yet")
}
