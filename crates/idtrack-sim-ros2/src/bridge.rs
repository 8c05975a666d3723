//! The bridge's DDS loop: step the simulator at wall-clock pace, publish its messages, take
//! `/cmd_vel`, record the run.

use crate::cmd_vel::CmdVelController;
use crate::raw::{Clock, RawCdr};
use anyhow::{Context as _, Result};
use idtrack_core::{Frame, RunMessage, SensorMessage, Stamp};
use idtrack_io::cdr_write;
use idtrack_io::run::RunWriter;
use idtrack_ros2::live::{
    default_qos, drain, publisher_with, sensor_qos, subscribe, tf_static_qos,
};
use idtrack_ros2::msg::{
    Header, Quaternion, TfMessage, Time, Transform, TransformStamped, Twist, Vector3,
};
use idtrack_sim::Simulator;
use ros2_client::{Context, ContextOptions, MessageTypeName, NodeName, NodeOptions, Publisher};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// The topics, as the robot's drivers name them (the RealSense wrapper's doubled namespace).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Topics {
    pub scan: String,
    pub odom: String,
    pub tf: String,
    pub tf_static: String,
    pub clock: String,
    pub cmd_vel: String,
    pub rgb: String,
    pub depth: String,
    pub camera_info: String,
}

impl Default for Topics {
    fn default() -> Self {
        Topics {
            scan: "/scan".into(),
            odom: "/odom".into(),
            tf: "/tf".into(),
            tf_static: "/tf_static".into(),
            clock: "/clock".into(),
            cmd_vel: "/cmd_vel".into(),
            rgb: "/camera/camera/color/image_raw".into(),
            depth: "/camera/camera/aligned_depth_to_color/image_raw".into(),
            camera_info: "/camera/camera/color/camera_info".into(),
        }
    }
}

/// One run of the bridge.
#[derive(Debug, Clone)]
pub struct BridgeOptions {
    pub domain_id: u16,
    /// Simulated seconds per wall second (1: real time).
    pub speed: f64,
    /// Write the run (sensor messages, commands, ground truth) here, as `idtrack sim --out`
    /// does: an idtrack recording the eval commands score.
    pub record: Option<PathBuf>,
    pub topics: Topics,
    /// Wait this long (wall) before the first step, for peers to discover the bridge.
    pub warmup: Duration,
}

/// What the run did.
#[derive(Debug, Clone, Default)]
pub struct BridgeSummary {
    pub simulated_s: f64,
    pub wall_s: f64,
    pub scans: u64,
    pub images: u64,
    pub odometry: u64,
    pub cmd_vel_received: u64,
    pub cmd_vel_refused: u64,
    pub cmd_vel_timeouts: u64,
    /// The furthest the simulation fell behind its wall-clock schedule, seconds.
    pub max_lag_s: f64,
    pub publish_errors: u64,
    /// Messages written to the recording.
    pub recorded: u64,
    pub stopped_by: &'static str,
}

fn ros_type(pkg: &str, ty: &str) -> MessageTypeName {
    MessageTypeName::new(pkg, ty)
}

/// A transform from an isometry (`parent` <- `child`).
fn transform(
    stamp: Time,
    parent: &str,
    child: &str,
    iso: &nalgebra::Isometry3<f64>,
) -> TransformStamped {
    let t = iso.translation.vector;
    let q = iso.rotation.coords;
    TransformStamped {
        header: Header {
            stamp,
            frame_id: parent.into(),
        },
        child_frame_id: child.into(),
        transform: Transform {
            translation: Vector3 {
                x: t.x,
                y: t.y,
                z: t.z,
            },
            rotation: Quaternion {
                x: q.x,
                y: q.y,
                z: q.z,
                w: q.w,
            },
        },
    }
}

/// The publishers.
struct Out {
    scan: Publisher<RawCdr>,
    odom: Publisher<RawCdr>,
    tf: Publisher<TfMessage>,
    clock: Publisher<Clock>,
    rgb: Publisher<RawCdr>,
    depth: Publisher<RawCdr>,
    camera_info: Publisher<RawCdr>,
    errors: u64,
}

impl Out {
    fn put<M: serde::Serialize>(errors: &mut u64, p: &Publisher<M>, m: M) {
        if p.publish(m).is_err() {
            *errors += 1;
        }
    }
}

/// Runs `sim` to its end (or until `stop`), driven by `/cmd_vel`.
pub fn run(mut sim: Simulator, opts: &BridgeOptions, stop: &AtomicBool) -> Result<BridgeSummary> {
    anyhow::ensure!(
        opts.speed.is_finite() && opts.speed > 0.0,
        "--speed: expected a number above 0, got {}",
        opts.speed
    );
    let t = &opts.topics;
    let ctx = Context::with_options(ContextOptions::new().domain_id(opts.domain_id))
        .with_context(|| format!("starting DDS on domain {}", opts.domain_id))?;
    let mut node = ctx
        .new_node(
            NodeName::new("/", "idtrack_sim").context("node name")?,
            NodeOptions::new().enable_rosout(false),
        )
        .context("creating the node")?;
    let sensor = || sensor_qos(5);
    let mut out = Out {
        scan: publisher_with(
            &mut node,
            &t.scan,
            ros_type("sensor_msgs", "LaserScan"),
            sensor(),
        )?,
        odom: publisher_with(
            &mut node,
            &t.odom,
            ros_type("nav_msgs", "Odometry"),
            default_qos(),
        )?,
        tf: publisher_with(
            &mut node,
            &t.tf,
            ros_type("tf2_msgs", "TFMessage"),
            default_qos(),
        )?,
        clock: publisher_with(
            &mut node,
            &t.clock,
            ros_type("rosgraph_msgs", "Clock"),
            default_qos(),
        )?,
        rgb: publisher_with(
            &mut node,
            &t.rgb,
            ros_type("sensor_msgs", "Image"),
            sensor(),
        )?,
        depth: publisher_with(
            &mut node,
            &t.depth,
            ros_type("sensor_msgs", "Image"),
            sensor(),
        )?,
        camera_info: publisher_with(
            &mut node,
            &t.camera_info,
            ros_type("sensor_msgs", "CameraInfo"),
            sensor(),
        )?,
        errors: 0,
    };
    let tf_static: Publisher<TfMessage> = publisher_with(
        &mut node,
        &t.tf_static,
        ros_type("tf2_msgs", "TFMessage"),
        tf_static_qos(),
    )?;
    let cmd_sub = subscribe::<Twist>(
        &mut node,
        &t.cmd_vel,
        ros_type("geometry_msgs", "Twist"),
        sensor_qos(10),
    )?;
    // The mounts, latched (transient local) for peers that join later.
    let base = Frame::Base.ros_name();
    let cam_frame = Frame::CameraOptical.ros_name();
    let mounts = TfMessage {
        transforms: vec![
            transform(
                Time::default(),
                base,
                Frame::Laser.ros_name(),
                &sim.laser_mount().body_to_base(),
            ),
            transform(
                Time::default(),
                base,
                cam_frame,
                &sim.camera_mount().optical_to_base(),
            ),
        ],
    };
    if tf_static.publish(mounts).is_err() {
        out.errors += 1;
    }
    let mut writer = match &opts.record {
        Some(dir) => {
            std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
            let p = dir.join("run.mcap");
            Some(RunWriter::create(&p).with_context(|| format!("creating {}", p.display()))?)
        }
        None => None,
    };
    let camera_info = sim.camera_info();
    let mut ctrl = CmdVelController::default();
    // Commands that came, as of simulated time `t`.
    let take_commands = |ctrl: &mut CmdVelController, t: f64| {
        drain(&cmd_sub, |m| {
            match m {
                Ok(tw) => ctrl.on_cmd_vel(t, tw.linear.x, tw.angular.z),
                Err(_) => ctrl.refused += 1,
            }
            true
        })
    };
    let mut s = BridgeSummary::default();
    std::thread::sleep(opts.warmup);
    let start = Instant::now();
    let mut first = true;
    s.stopped_by = "end of scenario";
    while !sim.is_done() {
        if stop.load(Ordering::Relaxed) {
            s.stopped_by = "signal";
            break;
        }
        take_commands(&mut ctrl, sim.time());
        let msgs = sim.step(&mut ctrl);
        if msgs.is_empty() {
            break;
        }
        let stamp = Stamp::from_secs_f64(sim.time());
        // Wall-clock pacing: wait for this step's time, taking commands meanwhile.
        let due = start + Duration::from_secs_f64(sim.time() / opts.speed);
        loop {
            let now = Instant::now();
            if now >= due {
                s.max_lag_s = s.max_lag_s.max((now - due).as_secs_f64());
                break;
            }
            std::thread::sleep((due - now).min(Duration::from_millis(5)));
            take_commands(&mut ctrl, sim.time());
        }
        let Some(time) = cdr_write::ros2_time(stamp) else {
            anyhow::bail!("simulated time {} s is outside ROS time", sim.time());
        };
        let ros_time = Time::from_stamp(stamp);
        Out::put(&mut out.errors, &out.clock, Clock { clock: ros_time });
        if let (Some(w), true) = (writer.as_mut(), first) {
            w.write_mounts(stamp, &sim.laser_mount(), &sim.camera_mount())
                .context("writing the run")?;
        }
        first = false;
        for m in &msgs {
            if let Some(w) = writer.as_mut() {
                w.write(m).context("writing the run")?;
                s.recorded += 1;
            }
            let RunMessage::Sensor(m) = m else { continue };
            let e = &mut out.errors;
            match m {
                SensorMessage::Scan(scan) => {
                    s.scans += 1;
                    let b = RawCdr::from_encoded(cdr_write::encode_laser_scan(scan, time));
                    Out::put(e, &out.scan, b);
                }
                SensorMessage::Odometry(o) => {
                    s.odometry += 1;
                    let b =
                        RawCdr::from_encoded(cdr_write::encode_odometry(&o.odom, &o.twist, time));
                    Out::put(e, &out.odom, b);
                    let tf = transform(ros_time, "odom", base, &o.odom.iso3());
                    Out::put(
                        e,
                        &out.tf,
                        TfMessage {
                            transforms: vec![tf],
                        },
                    );
                }
                SensorMessage::Rgb(img) => {
                    s.images += 1;
                    let b = RawCdr::from_encoded(cdr_write::encode_rgb(img, time, cam_frame));
                    Out::put(e, &out.rgb, b);
                    // With every colour image, as camera drivers do (the node may start late).
                    let info = cdr_write::encode_camera_info(&camera_info, time, cam_frame);
                    Out::put(e, &out.camera_info, RawCdr::from_encoded(info));
                }
                SensorMessage::Depth(d) => {
                    let b = RawCdr::from_encoded(cdr_write::encode_depth(d, time, cam_frame));
                    Out::put(e, &out.depth, b);
                }
                SensorMessage::CameraInfo { .. } | SensorMessage::Transforms { .. } => {}
            }
        }
    }
    // The robot stops with the simulation; a moment for reliable readers to get the last.
    std::thread::sleep(Duration::from_millis(200));
    s.wall_s = start.elapsed().as_secs_f64();
    s.simulated_s = sim.time();
    s.cmd_vel_received = ctrl.received;
    s.cmd_vel_refused = ctrl.refused;
    s.cmd_vel_timeouts = ctrl.timeouts;
    s.publish_errors = out.errors;
    if let Some(w) = writer {
        w.finish().context("finishing the recording")?;
    }
    Ok(s)
}
