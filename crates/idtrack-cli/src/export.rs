//! `idtrack export`: a recorded run as a robot's recording, a ROS1 bag and/or a rosbag2 MCAP
//! file (CDR), for ROS tools and for `track-bag` and `identify` (see docs/export.md).
use anyhow::bail;
use clap::Args;
use idtrack_io::ExportOptions;
use std::path::PathBuf;

#[derive(Args)]
pub struct ExportArgs {
    /// The run to export (an MCAP file `idtrack sim --out` wrote).
    pub run: PathBuf,
    /// Write a ROS1 bag (format 2.0) here.
    #[arg(long)]
    pub bag: Option<PathBuf>,
    /// Write a rosbag2-style MCAP file (CDR messages, ROS 2 types) here.
    #[arg(long = "ros2-mcap")]
    pub ros2_mcap: Option<PathBuf>,
    /// Also export the camera topics (colour, aligned depth, camera info); they are large.
    #[arg(long)]
    pub images: bool,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

pub fn run(a: ExportArgs) -> anyhow::Result<()> {
    if a.bag.is_none() && a.ros2_mcap.is_none() {
        bail!("nothing to write: give --bag OUT.bag and/or --ros2-mcap OUT.mcap");
    }
    let mut outputs = Vec::new();
    if let Some(p) = &a.bag {
        outputs.push(("--bag", p.as_path()));
    }
    if let Some(p) = &a.ros2_mcap {
        outputs.push(("--ros2-mcap", p.as_path()));
    }
    if let (Some(b), Some(m)) = (&a.bag, &a.ros2_mcap) {
        if std::path::absolute(b).ok() == std::path::absolute(m).ok() {
            bail!("--bag and --ros2-mcap name the same file {}", b.display());
        }
    }
    crate::output::refuse_inputs(&outputs, &[&a.run])?;
    let src = a.run.display().to_string();
    // Errors of the reader and writers name their file.
    let total = idtrack_io::export::run_message_count(&a.run)?;
    let bar = crate::progress::bar(total, "messages", src, a.quiet);
    let opts = ExportOptions {
        bag: a.bag.clone(),
        ros2_mcap: a.ros2_mcap.clone(),
        images: a.images,
    };
    let summary = idtrack_io::export_run(&a.run, &opts, |n| bar.set_position(n))?;
    bar.finish_and_clear();
    if let Some(e) = &summary.first_skipped {
        eprintln!(
            "warning: {} messages of the run could not be decoded and were skipped; the first: {e}",
            summary.skipped
        );
    }
    for (path, bytes) in &summary.bytes {
        println!("wrote {} ({:.1} MB)", path.display(), *bytes as f64 / 1e6);
    }
    for t in &summary.topics {
        println!("  {:<44} {:<24} {}", t.topic, t.msg_type, t.messages);
    }
    Ok(())
}
