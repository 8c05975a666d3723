//! The node over DDS: subscribe the scans, answer each with `People`, until stopped.

use crate::counts::Counts;
use crate::handler::ScanHandler;
use crate::msg::{LaserScan, People};
use crate::params::{NodeSettings, NODE_NAME};
use anyhow::{Context as _, Result};
use idtrack_pipeline::PipelineConfig;
use ros2_client::dds::rustdds::mio1::{Events, Interest, Poll, Token};
use ros2_client::qos::{Durability, History, WhenFull};
use ros2_client::{
    Context, ContextOptions, MessageTypeName, Name, NodeName, NodeOptions, QosProfile,
};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// One run of the node.
#[derive(Debug, Clone)]
pub struct RunOptions {
    pub settings: NodeSettings,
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

/// The sensor-data QoS of `rclcpp::SensorDataQoS` (best effort, volatile), with a deeper queue
/// than its 5 so a burst between two polls is not lost.
fn scan_qos() -> QosProfile {
    QosProfile::subscription_default().history(History::KeepLast { depth: 16 })
}

/// ROS 2's default QoS (reliable, volatile, keep last 10), which Nav2's and HuNavSim's
/// subscribers use.
fn people_qos() -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::DEFAULT)
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 10 })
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

/// Runs the node until `stop` is set, `max_scans` scans are answered or `timeout` passes.
pub fn run(opts: &RunOptions, stop: &AtomicBool) -> Result<RunSummary> {
    let s = &opts.settings;
    let mut handler = ScanHandler::new(&opts.pipeline, &s.scan_topic)?;
    let ctx = Context::with_options(ContextOptions::new().domain_id(opts.domain_id))
        .with_context(|| format!("starting DDS on domain {}", opts.domain_id))?;
    let mut node = ctx
        .new_node(
            NodeName::new("/", NODE_NAME).context("node name")?,
            NodeOptions::new().enable_rosout(false),
        )
        .context("creating the node")?;
    let name = |t: &str| Name::parse(t).map_err(|e| anyhow::anyhow!("topic `{t}`: {e:?}"));
    let scan_topic = node
        .create_topic(&name(&s.scan_topic)?, laser_scan_type(), &scan_qos())
        .with_context(|| format!("topic {}", s.scan_topic))?;
    let mut scans = node
        .create_subscription::<LaserScan>(&scan_topic, None)
        .with_context(|| format!("subscribing {}", s.scan_topic))?;
    let people_topic = node
        .create_topic(&name(&s.people_topic)?, people_type(), &people_qos())
        .with_context(|| format!("topic {}", s.people_topic))?;
    let people = node
        .create_publisher::<People>(&people_topic, None)
        .with_context(|| format!("publishing {}", s.people_topic))?;

    let mut poll = Poll::new().context("poll")?;
    poll.registry()
        .register(&mut scans, Token(0), Interest::READABLE)
        .context("poll")?;
    let mut events = Events::with_capacity(8);
    let start = Instant::now();
    let stopped_by = loop {
        if stop.load(Ordering::Relaxed) {
            break "signal";
        }
        if opts
            .max_scans
            .is_some_and(|n| handler.counts.people_published >= n)
        {
            break "max-scans";
        }
        if opts.timeout.is_some_and(|t| start.elapsed() >= t) {
            break "timeout";
        }
        // Short waits, so a signal or the timeout is seen promptly; the subscription is
        // edge-triggered, so each wake-up takes everything that is there.
        if let Err(e) = poll.poll(&mut events, Some(Duration::from_millis(50))) {
            if e.kind() != std::io::ErrorKind::Interrupted {
                return Err(e).context("poll");
            }
        }
        // A bounded drain: a reader error that did not consume its sample cannot spin forever.
        for _ in 0..10_000 {
            match scans.take() {
                Ok(None) => break,
                Ok(Some((scan, _info))) => {
                    if let Some(msg) = handler.on_scan(&scan) {
                        match people.publish(msg) {
                            Ok(()) => handler.counts.people_published += 1,
                            Err(_) => handler.counts.publish_errors += 1,
                        }
                    }
                    if opts
                        .max_scans
                        .is_some_and(|n| handler.counts.people_published >= n)
                    {
                        break;
                    }
                }
                Err(e) => handler.undecodable(&format!("{e:?}")),
            }
        }
    };
    Ok(RunSummary {
        counts: handler.counts,
        stopped_by,
        first_problem: handler.first_problem,
    })
}
