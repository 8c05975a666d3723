//! `idtrack node`: the live ROS 2 node (crate `idtrack-ros2`): laser, odometry and the camera
//! in, `People` out.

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
    /// TOML, see `idtrack config default`), `fixed_frame`, `base_frame`; the camera's
    /// `image_topic`, `depth_topic`, `camera_info_topic`, `faces.enabled`, `faces.gallery`,
    /// `faces.models_dir`, `max_image_pixels`, `camera_from_tf`.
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
         ({people_frame}) + {}, base frame {}, config {}, fusion {}",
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
    let c = &settings.camera;
    let faces = face_source(&settings)?;
    eprintln!(
        "idtrack node: camera {} + {} + {}, faces {}",
        c.image_topic,
        c.depth_topic,
        c.camera_info_topic,
        if faces.is_some() {
            "on (loading on the face worker)"
        } else {
            "off (the depth only)"
        }
    );
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    ctrlc::set_handler(move || flag.store(true, Ordering::Relaxed))
        .context("installing the Ctrl-C handler")?;
    let summary = idtrack_ros2::live::run_with_faces(
        &RunOptions {
            settings,
            pipeline,
            domain_id,
            max_scans: a.max_scans,
            timeout,
        },
        &stop,
        faces,
    )?;
    eprintln!(
        "idtrack node: stopped ({}): {}",
        summary.stopped_by, summary.counts
    );
    eprintln!("idtrack node: camera: {}", summary.camera);
    eprintln!(
        "idtrack node: latency: scan to People {}; image to faces fused {}; face networks {}; \
         depth {}",
        summary.scan_latency, summary.image_latency, summary.face_time, summary.depth_time
    );
    if let Some(cpu) = summary.cpu_s {
        let cores = idtrack_ros2::cpu::cores();
        let share = cpu / summary.wall_s.max(1e-9);
        eprintln!(
            "idtrack node: CPU: {cpu:.1} s in {:.1} s: {:.0} % of one core, {:.0} % of the \
             machine's {cores} cores",
            summary.wall_s,
            100.0 * share,
            100.0 * share / cores as f64
        );
    }
    if let Some(p) = summary.first_problem {
        eprintln!("idtrack node: first skipped input: {p}");
    }
    Ok(())
}

/// The face networks for the colour images, or `None` with `faces.enabled: false`. The models
/// and the gallery file are checked now, so a missing install is an error at start; the
/// networks load (and the built-in gallery is enrolled, as `idtrack identify` does) on the
/// node's face worker.
#[cfg(feature = "face")]
fn face_source(s: &NodeSettings) -> Result<Option<idtrack_ros2::face_worker::FaceSourceFactory>> {
    let c = &s.camera;
    if !c.faces_enabled {
        return Ok(None);
    }
    let store = idtrack_face::models::ModelStore::new(c.models_dir.as_deref());
    idtrack_face::FaceModels::from_store(&store, idtrack_face::EmbedderKind::default()).context(
        "the face networks for the colour images (install them, or give the node the parameter \
         faces.enabled: false to run on the laser and depth only)",
    )?;
    if let Some(g) = &c.gallery {
        if !g.is_file() {
            anyhow::bail!("parameter faces.gallery: {}: no such file", g.display());
        }
    }
    let (gallery, models) = (c.gallery.clone(), c.models_dir.clone());
    Ok(Some(Box::new(move || {
        let rec =
            idtrack_experiments::real_faces::recogniser(gallery.as_deref(), models.as_deref())?;
        Ok(Box::new(rec) as idtrack_ros2::face_worker::SendFaceSource)
    })))
}

#[cfg(not(feature = "face"))]
fn face_source(s: &NodeSettings) -> Result<Option<idtrack_ros2::face_worker::FaceSourceFactory>> {
    if s.camera.faces_enabled {
        eprintln!(
            "warning: idtrack was built without the `face` feature: no face networks \
             (faces.enabled: false silences this)"
        );
    }
    Ok(None)
}
