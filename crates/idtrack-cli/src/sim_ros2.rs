//! `idtrack sim --ros2`: the simulator as a ROS 2 peer (crate `idtrack-sim-ros2`).

use crate::sim::SimArgs;
use anyhow::{Context, Result};
use idtrack_sim::Simulator;
use idtrack_sim_ros2::{BridgeOptions, Topics};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

pub fn run(a: &SimArgs, sim: Simulator) -> Result<()> {
    anyhow::ensure!(
        a.out.is_none() && a.snapshot.is_none(),
        "--ros2 records with --record DIR; --out and --snapshot are for offline runs"
    );
    let domain_id = idtrack_ros2::domain_id_from_env()?;
    let sc = sim.scenario();
    let topics = Topics::default();
    let camera = if sc.camera.enabled && sc.camera.images {
        format!(
            " + {} + {} + {}",
            topics.rgb, topics.depth, topics.camera_info
        )
    } else {
        String::new()
    };
    eprintln!(
        "idtrack sim --ros2: {} seed {}, {:.0} s at {}x, domain {domain_id}: {} + {} + {} + {} + \
         {}{camera} out, {} in",
        sc.name,
        a.seed,
        sc.duration_s,
        a.speed,
        topics.scan,
        topics.odom,
        topics.tf,
        topics.tf_static,
        topics.clock,
        topics.cmd_vel
    );
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    ctrlc::set_handler(move || flag.store(true, Ordering::Relaxed))
        .context("installing the Ctrl-C handler")?;
    let s = idtrack_sim_ros2::run(
        sim,
        &BridgeOptions {
            domain_id,
            speed: a.speed,
            record: a.record.clone(),
            topics,
            warmup: Duration::from_secs_f64(a.warmup_s),
        },
        &stop,
    )?;
    println!(
        "idtrack sim --ros2: stopped ({}): {:.1} s simulated in {:.1} s, {} scans, {} images, {} \
         odometry, {} cmd_vel ({} refused, {} timeouts), max lag {:.3} s, {} publish errors",
        s.stopped_by,
        s.simulated_s,
        s.wall_s,
        s.scans,
        s.images,
        s.odometry,
        s.cmd_vel_received,
        s.cmd_vel_refused,
        s.cmd_vel_timeouts,
        s.max_lag_s,
        s.publish_errors
    );
    if let Some(dir) = &a.record {
        println!(
            "wrote {} ({} messages)",
            dir.join("run.mcap").display(),
            s.recorded
        );
    }
    Ok(())
}
