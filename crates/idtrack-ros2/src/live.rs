//! The node over DDS: subscribe scans, odometry and transforms, answer each scan with `People`,
//! report on `/diagnostics`, until stopped.

use crate::camera::CameraCounts;
use crate::counts::Counts;
use crate::diagnostics::Reporter;
use crate::face_worker::{FaceSourceFactory, FaceWorker, Outcome};
use crate::follow_io::FollowIo;
use crate::handler::{Handler, Input};
use crate::latency::Quantiles;
use crate::msg::{
    CameraInfo, DiagnosticArray, Image, LaserScan, Odometry, People, TfMessage, Time,
};
use crate::params::{NodeSettings, NODE_NAME};
use anyhow::{Context as _, Result};
use idtrack_pipeline::PipelineConfig;
use ros2_client::dds::rustdds::mio1::{Events, Interest, Poll, Token, Waker};
use ros2_client::qos::{Durability, History, WhenFull};
use ros2_client::{
    Context, ContextOptions, MessageTypeName, Name, Node, NodeName, NodeOptions, Publisher,
    QosProfile, Subscription,
};
use serde::{de::DeserializeOwned, Serialize};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// One run of the node.
#[derive(Debug, Clone)]
pub struct RunOptions {
    pub settings: NodeSettings,
    /// The pipeline config, the node's frame parameters already applied
    /// ([`NodeSettings::apply_frames`]).
    pub pipeline: PipelineConfig,
    pub domain_id: u16,
    /// Stop after answering this many scans.
    pub max_scans: Option<u64>,
    /// Stop after this long.
    pub timeout: Option<Duration>,
}

/// Why the node stopped, with its counts.
#[derive(Debug, Clone)]
pub struct RunSummary {
    pub counts: Counts,
    pub stopped_by: &'static str,
    pub first_problem: Option<String>,
    pub camera: CameraCounts,
    /// Each scan taken from DDS to its `People` published.
    pub scan_latency: Quantiles,
    /// Each colour image taken from DDS to its faces in the fusion.
    pub image_latency: Quantiles,
    /// The face networks' time per image, and the depth path's on the main thread.
    pub face_time: Quantiles,
    pub depth_time: Quantiles,
    /// The process's CPU seconds (all threads) and the wall seconds of the run.
    pub cpu_s: Option<f64>,
    pub wall_s: f64,
}

/// `sensor_msgs/msg/LaserScan`'s ROS 2 type (DDS `sensor_msgs::msg::dds_::LaserScan_`).
pub fn laser_scan_type() -> MessageTypeName {
    MessageTypeName::new("sensor_msgs", "LaserScan")
}

/// `people_msgs/msg/People`'s ROS 2 type (DDS `people_msgs::msg::dds_::People_`).
pub fn people_type() -> MessageTypeName {
    MessageTypeName::new("people_msgs", "People")
}

/// How often `/diagnostics` is published, wall clock (as `diagnostic_updater`'s default).
pub const DIAGNOSTICS_PERIOD: Duration = Duration::from_secs(1);

/// The sensor-data QoS of `rclcpp::SensorDataQoS` (best effort, volatile), with a deeper queue
/// than its 5 so a burst between two polls is not lost. A best-effort reader also matches
/// reliable writers (most odometry publishers).
pub fn sensor_qos(depth: usize) -> QosProfile {
    QosProfile::subscription_default().history(History::KeepLast { depth })
}

/// ROS 2's default QoS (reliable, volatile, keep last 10), which Nav2's and HuNavSim's
/// subscribers and `diagnostic_aggregator` use.
pub fn default_qos() -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::DEFAULT)
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 10 })
}

/// tf2's static listener QoS: reliable, transient local, keep last 100, so mounts latched
/// before the node started are delivered to it.
pub fn tf_static_qos() -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::DEFAULT)
        .durability(Durability::TransientLocal)
        .history(History::KeepLast { depth: 100 })
}

/// `ROS_DOMAIN_ID` (0 when unset or empty), as ROS 2 reads it: 0 to 232.
pub fn domain_id_from_env() -> Result<u16> {
    match std::env::var("ROS_DOMAIN_ID") {
        Err(_) => Ok(0),
        Ok(v) if v.trim().is_empty() => Ok(0),
        Ok(v) => match v.trim().parse::<u16>() {
            Ok(d) if d <= 232 => Ok(d),
            _ => anyhow::bail!("ROS_DOMAIN_ID: expected 0 to 232, got `{v}`"),
        },
    }
}

fn topic_name(t: &str) -> Result<Name> {
    Name::parse(t).map_err(|e| anyhow::anyhow!("topic `{t}`: {e:?}"))
}

pub fn subscribe<M: DeserializeOwned + 'static>(
    node: &mut Node,
    topic: &str,
    ty: MessageTypeName,
    qos: QosProfile,
) -> Result<Subscription<M>> {
    let t = node
        .create_topic(&topic_name(topic)?, ty, &qos)
        .with_context(|| format!("topic {topic}"))?;
    node.create_subscription::<M>(&t, None)
        .with_context(|| format!("subscribing {topic}"))
}

pub fn publisher<M: Serialize>(
    node: &mut Node,
    topic: &str,
    ty: MessageTypeName,
) -> Result<Publisher<M>> {
    publisher_with(node, topic, ty, default_qos())
}

/// A publisher of `topic` with `qos`.
pub fn publisher_with<M: Serialize>(
    node: &mut Node,
    topic: &str,
    ty: MessageTypeName,
    qos: QosProfile,
) -> Result<Publisher<M>> {
    let t = node
        .create_topic(&topic_name(topic)?, ty, &qos)
        .with_context(|| format!("topic {topic}"))?;
    node.create_publisher::<M>(&t, None)
        .with_context(|| format!("publishing {topic}"))
}

/// Takes what `sub` holds, each through `f` (a decode error as `Err`), until it is empty or
/// `f` says stop. Bounded: a reader error that did not consume its sample cannot spin forever.
pub fn drain<M: DeserializeOwned + 'static>(
    sub: &Subscription<M>,
    f: impl FnMut(Result<M, String>) -> bool,
) {
    drain_from_others(sub, None, f)
}

/// [`drain`], passing over the samples of the writer `skip` (the node's own, on a topic it
/// both publishes and subscribes: the person frames on `/tf`).
fn drain_from_others<M: DeserializeOwned + 'static>(
    sub: &Subscription<M>,
    skip: Option<ros2_client::Gid>,
    mut f: impl FnMut(Result<M, String>) -> bool,
) {
    for _ in 0..10_000 {
        let go_on = match sub.take() {
            Ok(None) => return,
            Ok(Some((_, info))) if Some(info.publisher_gid()) == skip => true,
            Ok(Some((m, _info))) => f(Ok(m)),
            Err(e) => f(Err(format!("{e:?}"))),
        };
        if !go_on {
            return;
        }
    }
}

/// Runs the node until `stop` is set, `max_scans` scans are answered or `timeout` passes,
/// without faces (laser and depth).
pub fn run(opts: &RunOptions, stop: &AtomicBool) -> Result<RunSummary> {
    run_with_faces(opts, stop, None)
}

/// [`run`], with the face networks on the colour images when `faces` is given: made on the
/// worker thread as the node starts, so the laser is answered meanwhile.
pub fn run_with_faces(
    opts: &RunOptions,
    stop: &AtomicBool,
    faces: Option<FaceSourceFactory>,
) -> Result<RunSummary> {
    let s = &opts.settings;
    let mut handler = Handler::new(&opts.pipeline, s)?;
    let ctx = Context::with_options(ContextOptions::new().domain_id(opts.domain_id))
        .with_context(|| format!("starting DDS on domain {}", opts.domain_id))?;
    let mut node = ctx
        .new_node(
            NodeName::new("/", NODE_NAME).context("node name")?,
            NodeOptions::new().enable_rosout(false),
        )
        .context("creating the node")?;
    let mut scans: Subscription<LaserScan> =
        subscribe(&mut node, &s.scan_topic, laser_scan_type(), sensor_qos(16))?;
    let mut odom: Subscription<Odometry> = subscribe(
        &mut node,
        &s.odom_topic,
        MessageTypeName::new("nav_msgs", "Odometry"),
        sensor_qos(32),
    )?;
    let tf_type = || MessageTypeName::new("tf2_msgs", "TFMessage");
    let mut tf: Subscription<TfMessage> =
        subscribe(&mut node, &s.tf_topic, tf_type(), sensor_qos(100))?;
    let mut tf_static: Subscription<TfMessage> =
        subscribe(&mut node, &s.tf_static_topic, tf_type(), tf_static_qos())?;
    let cam = &s.camera;
    let image_type = || MessageTypeName::new("sensor_msgs", "Image");
    // Shallow queues: only the newest images matter, and each holds a frame.
    let mut colour: Subscription<Image> =
        subscribe(&mut node, &cam.image_topic, image_type(), sensor_qos(2))?;
    let mut depth: Subscription<Image> =
        subscribe(&mut node, &cam.depth_topic, image_type(), sensor_qos(2))?;
    let mut camera_info: Subscription<CameraInfo> = subscribe(
        &mut node,
        &cam.camera_info_topic,
        MessageTypeName::new("sensor_msgs", "CameraInfo"),
        sensor_qos(4),
    )?;
    let people: Publisher<People> = publisher(&mut node, &s.people_topic, people_type())?;
    let diagnostics: Publisher<DiagnosticArray> = publisher(
        &mut node,
        &s.diagnostics_topic,
        MessageTypeName::new("diagnostic_msgs", "DiagnosticArray"),
    )?;
    let mut person_topics = crate::person_topics::start(&ctx, &mut node, s)?;
    let own_tf = person_topics.tf_gid();

    let mut follow = FollowIo::new(&mut node, s, &opts.pipeline, Instant::now())?;
    let mut poll = Poll::new().context("poll")?;
    let reg = poll.registry();
    reg.register(&mut scans, Token(0), Interest::READABLE)
        .context("poll")?;
    reg.register(&mut odom, Token(1), Interest::READABLE)
        .context("poll")?;
    reg.register(&mut tf, Token(2), Interest::READABLE)
        .context("poll")?;
    reg.register(&mut tf_static, Token(3), Interest::READABLE)
        .context("poll")?;
    reg.register(&mut follow.target, Token(8), Interest::READABLE)
        .context("poll")?;
    for (i, sub) in [&mut colour, &mut depth].into_iter().enumerate() {
        reg.register(sub, Token(4 + i), Interest::READABLE)
            .context("poll")?;
    }
    reg.register(&mut camera_info, Token(6), Interest::READABLE)
        .context("poll")?;
    let waker = Arc::new(Waker::new(reg, Token(7)).context("poll")?);
    // The networks load on the worker from the start: loaded at the first image, the first
    // seconds a person faces the camera would pass unnamed.
    let mut worker: Option<FaceWorker> = None;
    if let Some(make) = faces {
        let w = waker.clone();
        let wake = move || {
            let _ = w.wake();
        };
        worker = Some(
            FaceWorker::start(make, cam.image_topic.clone(), cam.max_image_pixels, wake)
                .context("starting the face worker")?,
        );
        handler.camera.faces_state = "loading";
    }
    let mut events = Events::with_capacity(16);
    let start = Instant::now();
    let cpu0 = crate::cpu::process_cpu_s();
    let mut reporter = Reporter::new(start, DIAGNOSTICS_PERIOD);
    let report = |h: &mut Handler, r: &mut Reporter| {
        let stamp = h.last_scan_stamp.map_or(Time::default(), Time::from_stamp);
        let now = Instant::now();
        let mut msg = r.report(now, h.snapshot(), stamp, &h.people_frame);
        let q = h.scan_latency.quantiles();
        msg.status.push(h.camera.status(now, q));
        if diagnostics.publish(msg).is_err() {
            h.counts.publish_errors += 1;
        }
    };
    let done = |h: &Handler| {
        opts.max_scans
            .is_some_and(|n| h.counts.people_published >= n)
    };
    let stopped_by = loop {
        if stop.load(Ordering::Relaxed) {
            break "signal";
        }
        if done(&handler) {
            break "max-scans";
        }
        if opts.timeout.is_some_and(|t| start.elapsed() >= t) {
            break "timeout";
        }
        if reporter.due(Instant::now()) {
            report(&mut handler, &mut reporter);
        }
        // Short waits, so a signal, the timeout and the report are seen promptly; the
        // subscriptions are edge-triggered, so each wake-up takes everything that is there.
        if let Err(e) = poll.poll(&mut events, Some(Duration::from_millis(50))) {
            if e.kind() != std::io::ErrorKind::Interrupted {
                return Err(e).context("poll");
            }
        }
        // Frames first, so a scan uses the odometry and mounts that came with it.
        for (sub, input) in [(&tf_static, Input::TfStatic), (&tf, Input::Tf)] {
            drain_from_others(sub, own_tf, |m| {
                match m {
                    Ok(m) => handler.on_tf(&m, input),
                    Err(e) => handler.undecodable(input, &e),
                }
                true
            });
        }
        drain(&odom, |m| {
            match m {
                Ok(m) => handler.on_odometry(&m),
                Err(e) => handler.undecodable(Input::Odometry, &e),
            }
            true
        });
        drain(&camera_info, |m| {
            match m {
                Ok(m) => handler.on_camera_info(&m),
                Err(e) => handler.undecodable_camera_info(&e),
            }
            true
        });
        drain(&depth, |m| {
            match m {
                Ok(m) => handler.on_depth(&m),
                Err(e) => handler.undecodable_image(true, &e),
            }
            true
        });
        drain(&colour, |m| {
            let img = match m {
                Ok(m) => m,
                Err(e) => {
                    handler.undecodable_image(false, &e);
                    return true;
                }
            };
            let Some(w) = &worker else {
                // No faces: the images are counted, nothing else.
                handler.camera.counts.images_received += 1;
                handler.camera.last_image = Some(Instant::now());
                return true;
            };
            if let Some(job) = handler.on_colour(img, Instant::now()) {
                if w.offer(job) {
                    handler.camera.counts.stale_images_dropped += 1;
                }
            }
            true
        });
        if let Some(w) = &worker {
            for done in w.results() {
                if let Outcome::Unavailable(e) = &done.outcome {
                    anyhow::bail!("faces: {e} (or set the parameter faces.enabled: false)");
                }
                handler.on_face_result(done);
            }
        }
        drain(&scans, |m| {
            handler.scan_arrived(Instant::now());
            match m {
                Ok(scan) => {
                    let taken = Instant::now();
                    if let Some(msg) = handler.on_scan(&scan) {
                        let answer = msg.clone();
                        match people.publish(msg) {
                            Ok(()) => {
                                handler.counts.people_published += 1;
                                handler.scan_latency.record(taken.elapsed());
                            }
                            Err(_) => handler.counts.publish_errors += 1,
                        }
                        if let Err(e) = person_topics.on_people(&answer, &mut handler.counts) {
                            handler.counts.publish_errors += 1;
                            handler.first_problem.get_or_insert(format!("{e:#}"));
                        }
                    }
                }
                Err(e) => handler.undecodable(Input::Scan, &e),
            }
            !done(&handler)
        });
        follow.step(&mut handler, Instant::now());
    };
    follow.halt(&mut handler);
    // A last report with the final totals, and a moment for DDS to deliver it (and the last
    // People) to reliable subscribers before the participant goes.
    if let Some(w) = worker.take() {
        let (pending, rest) = w.finish();
        handler.camera.counts.stale_images_dropped += pending as u64;
        for done in rest {
            handler.on_face_result(done);
        }
    }
    report(&mut handler, &mut reporter);
    std::thread::sleep(Duration::from_millis(300));
    let c = &handler.camera;
    let cpu_s = crate::cpu::process_cpu_s().zip(cpu0).map(|(b, a)| b - a);
    Ok(RunSummary {
        cpu_s,
        wall_s: start.elapsed().as_secs_f64(),
        counts: handler.counts,
        stopped_by,
        first_problem: handler.first_problem.clone(),
        camera: c.counts,
        scan_latency: handler.scan_latency.quantiles(),
        image_latency: c.image_latency.quantiles(),
        face_time: c.face_time.quantiles(),
        depth_time: c.depth_time.quantiles(),
    })
}
