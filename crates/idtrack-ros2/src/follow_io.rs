//! Following over DDS: `/cmd_vel` and `/idtrack/follow_state` out, `/idtrack/follow_target`
//! in, around [`FollowOut`].

use crate::follow_out::{twist_message, FollowOut, FollowOutput};
use crate::handler::Handler;
use crate::live::{default_qos, drain, publisher, subscribe};
use crate::msg::{StringMsg, Twist};
use crate::params::NodeSettings;
use anyhow::Result;
use idtrack_pipeline::PipelineConfig;
use ros2_client::{MessageTypeName, Node, Publisher, Subscription};
use std::time::Instant;

/// `std_msgs/msg/String`'s ROS 2 type.
pub fn string_type() -> MessageTypeName {
    MessageTypeName::new("std_msgs", "String")
}

/// `geometry_msgs/msg/Twist`'s ROS 2 type.
pub fn twist_type() -> MessageTypeName {
    MessageTypeName::new("geometry_msgs", "Twist")
}

/// The follow topics and their state.
pub struct FollowIo {
    pub out: FollowOut,
    cmd_vel: Publisher<Twist>,
    state: Publisher<StringMsg>,
    pub target: Subscription<StringMsg>,
    buf: Vec<FollowOutput>,
}

impl FollowIo {
    pub fn new(
        node: &mut Node,
        s: &NodeSettings,
        cfg: &PipelineConfig,
        now: Instant,
    ) -> Result<Self> {
        let f = &s.follow;
        Ok(FollowIo {
            out: FollowOut::new(cfg, now),
            cmd_vel: publisher(node, &f.cmd_vel_topic, twist_type())?,
            state: publisher(node, &f.state_topic, string_type())?,
            target: subscribe(node, &f.target_topic, string_type(), default_qos())?,
            buf: Vec::new(),
        })
    }

    /// A last zero twist as the node stops, when it was following: the base must not drive on.
    pub fn halt(&mut self, h: &mut Handler) {
        if self.out.enabled() {
            match self
                .cmd_vel
                .publish(twist_message(idtrack_core::Twist::ZERO))
            {
                Ok(()) => h.counts.cmd_vel_published += 1,
                Err(_) => h.counts.publish_errors += 1,
            }
        }
    }

    /// Target changes, the handler's follower steps and the wall-clock watch, published.
    pub fn step(&mut self, h: &mut Handler, now: Instant) {
        let (out, buf) = (&mut self.out, &mut self.buf);
        drain(&self.target, |m| {
            h.counts.follow_targets += 1;
            match m {
                Ok(t) => {
                    if let Err(e) = out.set_target(&t.data, h.pipeline_mut(), buf) {
                        h.counts.bad_follow_targets += 1;
                        h.note(format!("follow target `{}` refused: {e}", t.data));
                    }
                }
                Err(e) => {
                    h.counts.bad_follow_targets += 1;
                    h.note(format!("follow target: undecodable message: {e}"));
                }
            }
            true
        });
        for step in h.follow_steps.drain(..) {
            out.on_step(&step, now, buf);
        }
        out.tick(now, &mut h.counts, buf);
        for o in buf.drain(..) {
            let ok = match o {
                FollowOutput::CmdVel(t) => {
                    let ok = self.cmd_vel.publish(t).is_ok();
                    h.counts.cmd_vel_published += ok as u64;
                    ok
                }
                FollowOutput::State(st) => {
                    let data = serde_json::to_string(&st).unwrap_or_default();
                    self.state.publish(StringMsg { data }).is_ok()
                }
            };
            if !ok {
                h.counts.publish_errors += 1;
            }
        }
    }
}
