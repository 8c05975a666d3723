//! `idtrack config`: print the pipeline's default configuration, or check a configuration file.
use anyhow::Context;
use clap::Subcommand;
use idtrack_pipeline::PipelineConfig;
use std::path::PathBuf;

#[derive(Subcommand)]
pub enum ConfigCommand {
    /// Print the default pipeline configuration as TOML, every field with its default: a
    /// starting point for `identify --config FILE` (a file needs only the fields it changes).
    Default,
    /// Read and validate a configuration file; print it with the defaults filled in.
    Check {
        /// The TOML file.
        file: PathBuf,
    },
}

pub fn run(c: ConfigCommand) -> anyhow::Result<()> {
    let cfg = match c {
        ConfigCommand::Default => PipelineConfig::default(),
        ConfigCommand::Check { file } => PipelineConfig::load(&file)?,
    };
    let text = cfg.to_toml().context("writing the configuration as TOML")?;
    print!("{text}");
    Ok(())
}
