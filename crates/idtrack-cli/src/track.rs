//! `idtrack legs ...` and `idtrack track-bag`.
use clap::{Args, Subcommand};

#[derive(Subcommand)]
pub enum LegsCommand {
    /// Train the leg classifier from ROS1 bags.
    Train,
}

#[derive(Args)]
pub struct TrackBagArgs {
    pub bag: std::path::PathBuf,
}

pub fn legs(_c: LegsCommand) -> anyhow::Result<()> {
    anyhow::bail!("`idtrack legs` is not built yet")
}
pub fn track_bag(_a: TrackBagArgs) -> anyhow::Result<()> {
    anyhow::bail!("`idtrack track-bag` is not built yet")
}
