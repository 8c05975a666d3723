//! The node over DDS: subscribe scans, odometry and transforms, answer each scan with `People`,
//! report on `/diagnostics`, until stopped.

use crate::counts::Counts;
use crate::diagnostics::Reporter;
use crate::follow_io::FollowIo;
use crate::handler::{Handler, Input};
use crate::msg::{DiagnosticArray, LaserScan, Odometry, People, TfMessage, Time};
use crate::params::{NodeSettings, NODE_NAME};
use anyhow::{Context as _, Result};
use idtrack_pipeline::PipelineConfig;
use ros2_client::dds::rustdds::mio1::{Events, Interest, Poll, Token};
use ros2_client::qos::{Durability, History, WhenFull};
use ros2_client::{
    Context, ContextOptions, MessageTypeName, Name, Node, NodeName, NodeOptions, Publisher,
    QosProfile, Subscription,
};
use serde::{de::DeserializeOwned, Serialize};
use std::sync::atomic::{AtomicBool, Ordering};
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

/// Runs the node until `stop` is set, `max_scans` scans are answered or `timeout` passes.
pub fn run(opts: &RunOptions, stop: &AtomicBool) -> Result<RunSummary> {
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
    reg.register(&mut follow.target, Token(4), Interest::READABLE)
        .context("poll")?;
    let mut events = Events::with_capacity(8);
    let start = Instant::now();
    let mut reporter = Reporter::new(start, DIAGNOSTICS_PERIOD);
    let report = |h: &mut Handler, r: &mut Reporter| {
        let stamp = h.last_scan_stamp.map_or(Time::default(), Time::from_stamp);
        let msg = r.report(Instant::now(), h.snapshot(), stamp, &h.people_frame);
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
        drain(&scans, |m| {
            match m {
                Ok(scan) => {
                    if let Some(msg) = handler.on_scan(&scan) {
                        let answer = msg.clone();
                        match people.publish(msg) {
                            Ok(()) => handler.counts.people_published += 1,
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
    report(&mut handler, &mut reporter);
    std::thread::sleep(Duration::from_millis(300));
    Ok(RunSummary {
        counts: handler.counts,
        stopped_by,
        first_problem: handler.first_problem,
    })
}
