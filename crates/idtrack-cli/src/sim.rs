//! `idtrack sim` and `idtrack bench`.
use clap::Args;

#[derive(Args)]
pub struct SimArgs {
    /// Scenario name (exp1..exp5) or path to a scenario TOML file.
    #[arg(long)]
    pub scenario: String,
}

#[derive(Args)]
pub struct BenchArgs {
    /// What to benchmark.
    pub what: String,
}

pub fn run(_a: SimArgs) -> anyhow::Result<()> {
    anyhow::bail!("`idtrack sim` is not built yet")
}
pub fn bench(_a: BenchArgs) -> anyhow::Result<()> {
    anyhow::bail!("`idtrack bench` is not built yet")
}
