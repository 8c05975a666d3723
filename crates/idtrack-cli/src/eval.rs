//! `idtrack eval`: score tracker output against ground truth with CLEAR-MOT, IDF1 (the same
//! numbers as py-motmetrics) and, when both files name people, the paper's identity metrics.
use anyhow::Context;
use clap::{Args, ValueEnum};
use idtrack_eval::files::{evaluate_files, EvalOptions, Format};
use std::path::PathBuf;

#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum FormatArg {
    /// MOTChallenge text: `frame,id,bb_left,bb_top,bb_width,bb_height,conf,...` (no header).
    Motchallenge,
    /// CSV with header `frame,id,x,y` (optional `z`, `name`), metres.
    Positions,
}

#[derive(Debug, Args)]
pub struct EvalArgs {
    /// Ground-truth file.
    #[arg(long)]
    pub gt: PathBuf,
    /// Tracker output (hypotheses).
    #[arg(long)]
    pub hyp: PathBuf,
    /// File format of both files (default: detected; a header line means `positions`).
    #[arg(long, value_enum)]
    pub format: Option<FormatArg>,
    /// Boxes match when 1 - IoU <= this (py-motmetrics `max_iou`; default 0.5, i.e. IoU >= 0.5).
    #[arg(long, conflicts_with = "max_dist", value_parser = crate::args::finite)]
    pub iou: Option<f64>,
    /// Positions match when closer than this many metres (default 0.75).
    #[arg(long, value_parser = crate::args::positive)]
    pub max_dist: Option<f64>,
    /// MOTChallenge: drop rows with a lower `conf` (py-motmetrics' `min_confidence`, default -1).
    #[arg(long, default_value_t = -1.0, allow_negative_numbers = true, value_parser = crate::args::finite)]
    pub min_conf: f64,
    /// Also score this named person alone (positions files with a `name` column).
    #[arg(long)]
    pub target: Option<String>,
    /// Also write one JSON object with py-motmetrics' metric names to this file (`-`: print it
    /// instead of the table).
    #[arg(long, value_name = "PATH")]
    pub json: Option<std::path::PathBuf>,
}

pub fn run(a: EvalArgs) -> anyhow::Result<()> {
    if let Some(j) = &a.json {
        crate::output::refuse_inputs(&[("--json", j.as_path())], &[&a.gt, &a.hyp])?;
    }
    let opts = EvalOptions {
        format: a.format.map(|f| match f {
            FormatArg::Motchallenge => Format::MotChallenge,
            FormatArg::Positions => Format::Positions,
        }),
        iou: a.iou,
        max_dist: a.max_dist,
        min_confidence: a.min_conf,
        target: a.target,
    };
    let report = evaluate_files(&a.gt, &a.hyp, &opts).context("idtrack eval")?;
    let stdout_json = a.json.as_deref().is_some_and(crate::output::is_stdout);
    if !stdout_json {
        print!("{}", report.table());
    }
    if let Some(j) = &a.json {
        crate::output::write_text(j, &(serde_json::to_string(&report.to_json())? + "\n"))?;
    }
    Ok(())
}
