//! `idtrack node`: the live ROS 2 node (crate `idtrack-ros2`), laser only for now.

use anyhow::{Context, Result};
use clap::Args;
use idtrack_pipeline::{FollowKind, PipelineConfig};
use idtrack_ros2::{NodeSettings, RunOptions};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

#[derive(Args)]
pub struct NodeArgs {
    /// A ROS 2 parameter file (`idtrack: ros__parameters: ...`): `scan_topic`, `odom_topic`,
    /// `tf_topic`, `tf_static_topic`, `people_topic`, `diagnostics_topic`, `config` (a pipeline
    /// TOML, see `idtrack config default`), `fixed_frame`, `base_frame`, `follow.mode` (`off`,
    /// `closest`, `target`, `face`), `follow.target`, `follow.max_scan_age_s`, `cmd_vel_topic`,
    /// `follow_target_topic`, `follow_state_topic`.
    #[arg(long)]
    pub params: Option<PathBuf>,
    /// Rename a topic, ROS style: `/scan:=/front/scan` (repeatable; after the parameter file).
    #[arg(short = 'r', long = "remap", value_name = "FROM:=TO")]
    pub remap: Vec<String>,
    /// Stop after answering this many scans.
    #[arg(long)]
    pub max_scans: Option<u64>,
    /// Stop after this many seconds.
    #[arg(long, value_parser = crate::args::positive)]
    pub timeout_s: Option<f64>,
}

pub fn run(a: NodeArgs) -> Result<()> {
    let mut settings = NodeSettings::load(a.params.as_deref())?;
    settings.remap(&a.remap)?;
    let mut pipeline = match &settings.config {
        Some(p) => PipelineConfig::load(p)?,
        None => PipelineConfig::default(),
    };
    settings.apply_frames(&mut pipeline);
    settings.follow.apply(&mut pipeline);
    let timeout = a.timeout_s.map(Duration::from_secs_f64);
    let domain_id = idtrack_ros2::domain_id_from_env()?;
    let fl = &settings.follow;
    let following = match pipeline.follow.mode {
        FollowKind::Off => format!("following off (a name on {} turns it on)", fl.target_topic),
        m => format!(
            "following {m:?} {} -> {}, stop after {} s without a scan",
            pipeline.follow.target.as_deref().unwrap_or("(closest)"),
            fl.cmd_vel_topic,
            pipeline.follow.max_scan_age_s
        ),
    };
    let f = &pipeline.frames;
    let people_frame = if f.fixed_frame.is_empty() {
        format!(
            "the odometry frame of {}, else the scan's",
            settings.odom_topic
        )
    } else {
        format!(
            "{} from {}, else the scan's",
            f.fixed_frame, settings.tf_topic
        )
    };
    eprintln!(
        "idtrack node: domain {domain_id}, ROS 2 {} discovery, {} + {} + {} + {} -> {} \
         ({people_frame}) + {}, base frame {}, config {}, fusion {} (laser only: people stay \
         anonymous)",
        idtrack_ros2::ros_distro(),
        settings.scan_topic,
        settings.odom_topic,
        settings.tf_topic,
        settings.tf_static_topic,
        settings.people_topic,
        settings.diagnostics_topic,
        f.base_frame,
        settings
            .config
            .as_ref()
            .map_or("built-in".into(), |p| p.display().to_string()),
        pipeline.fusion.method.key(),
    );
    eprintln!("idtrack node: {following}; state on {}", fl.state_topic);
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    ctrlc::set_handler(move || flag.store(true, Ordering::Relaxed))
        .context("installing the Ctrl-C handler")?;
    let summary = idtrack_ros2::run(
        &RunOptions {
            settings,
            pipeline,
            domain_id,
            max_scans: a.max_scans,
            timeout,
        },
        &stop,
    )?;
    eprintln!(
        "idtrack node: stopped ({}): {}",
        summary.stopped_by, summary.counts
    );
    if let Some(p) = summary.first_problem {
        eprintln!("idtrack node: first skipped input: {p}");
    }
    Ok(())
}
