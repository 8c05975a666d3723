//! Following on the node (no DDS here, so it is tested on its own): each step of the pipeline's
//! follower becomes a `/cmd_vel` twist and a `/idtrack/follow_state` line, the target changes at
//! run time, and a scan that stops coming stops the robot on the wall clock.
//!
//! The pipeline already stops the robot when the last scan is older than
//! `follow.max_scan_age_s` at some other message's stamp (data time). When nothing arrives at
//! all there is no stamp to measure by, so the node also watches the wall clock: no usable scan
//! for `max_scan_age_s` of wall time (or none since the start) publishes a zero twist at once,
//! then one every [`STALE_REPEAT`] while it lasts, so a base that missed the first still stops.
//!
//! `/idtrack/follow_state` is `std_msgs/String` holding one compact JSON object (our format:
//! there is no standard message for it), one per scan and one at each stop the node makes on its
//! own: `{"stamp":{"sec","nanosec"},"mode","target","state","stop_reason","track_id","range_m",
//! "bearing_rad"}`, `state` one of `following`, `searching`, `stopped`; `stop_reason` a
//! controller's stop (`target_lost`, `identity_uncertain`, `safety_stop`, `sensor_stale`) or
//! `off` (following off, or no target), null while following; the last four null when unknown.

use crate::counts::Counts;
use crate::msg::{Time, Twist, Vector3};
use idtrack_core::{FollowCommand, Stamp, StopReason};
use idtrack_fusion::{FollowConfig, FollowMode, SearchPhase};
use idtrack_pipeline::{FollowKind, Pipeline, PipelineConfig};
use serde::Serialize;
use std::time::{Duration, Instant};

/// How often the zero twist is repeated while the scans are stale (wall clock).
pub const STALE_REPEAT: Duration = Duration::from_millis(500);

/// What the follower did at one message, taken as it happened (several may come in one batch).
#[derive(Debug, Clone, PartialEq)]
pub struct FollowStep {
    pub stamp: Stamp,
    /// The follower's command (none while following is off).
    pub command: Option<FollowCommand>,
    /// Made at a usable scan (else: the pipeline's data-time stale stop at another message).
    pub from_scan: bool,
    /// The person the controller attended to: track id, base-frame position.
    pub target: Option<(Option<u64>, f64, f64)>,
    pub searching: bool,
}

impl FollowStep {
    /// The step the pipeline just made, as of `stamp`.
    pub fn new(
        p: &Pipeline,
        stamp: Stamp,
        command: Option<FollowCommand>,
        from_scan: bool,
    ) -> Self {
        let c = p.follower().map(|f| &f.controller);
        FollowStep {
            stamp,
            command,
            from_scan,
            target: c.and_then(|c| c.target()),
            searching: c.is_some_and(|c| c.search_phase() != SearchPhase::Idle),
        }
    }
}

/// One line of `/idtrack/follow_state`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FollowState {
    pub stamp: Time,
    pub mode: FollowKind,
    pub target: Option<String>,
    pub state: &'static str,
    pub stop_reason: Option<&'static str>,
    pub track_id: Option<u64>,
    pub range_m: Option<f64>,
    pub bearing_rad: Option<f64>,
}

/// What to publish.
#[derive(Debug, Clone, PartialEq)]
pub enum FollowOutput {
    CmdVel(Twist),
    State(FollowState),
}

fn reason(r: StopReason) -> &'static str {
    match r {
        StopReason::TargetLost => "target_lost",
        StopReason::IdentityUncertain => "identity_uncertain",
        StopReason::SafetyStop => "safety_stop",
        StopReason::SensorStale => "sensor_stale",
    }
}

/// The `/cmd_vel` message of a command: `linear.x` and `angular.z`, the rest zero.
pub fn twist_message(t: idtrack_core::Twist) -> Twist {
    Twist {
        linear: Vector3 {
            x: t.linear,
            ..Default::default()
        },
        angular: Vector3 {
            z: t.angular,
            ..Default::default()
        },
    }
}

/// The node's following: mode and target, and the wall-clock watch on the scans.
#[derive(Debug, Clone)]
pub struct FollowOut {
    /// The controller's gains and limits (its mode is set from `mode` and `target`).
    controller: FollowConfig,
    mode: FollowKind,
    /// The mode a name given at run time follows in: `face` when configured so, else `target`.
    named_mode: FollowKind,
    target: Option<String>,
    max_scan_age: Duration,
    /// When the last usable scan came (the start before any).
    last_scan: Instant,
    /// The newest scan stamp, for the state lines of the node's own stops.
    last_stamp: Stamp,
    /// While stale: when the next zero twist is due.
    stale_next: Option<Instant>,
}

impl FollowOut {
    /// Following as `cfg` configures it, the scans watched from `now`.
    pub fn new(cfg: &PipelineConfig, now: Instant) -> Self {
        let f = &cfg.follow;
        FollowOut {
            controller: f.controller.clone(),
            mode: f.mode,
            named_mode: if f.mode == FollowKind::Face {
                FollowKind::Face
            } else {
                FollowKind::Target
            },
            target: f.target.clone(),
            max_scan_age: Duration::from_secs_f64(f.max_scan_age_s),
            last_scan: now,
            last_stamp: Stamp::ZERO,
            stale_next: None,
        }
    }

    /// Whether `/cmd_vel` is published.
    pub fn enabled(&self) -> bool {
        self.mode != FollowKind::Off
    }

    pub fn mode(&self) -> FollowKind {
        self.mode
    }

    fn state(&self, stamp: Stamp, step: Option<&FollowStep>) -> FollowState {
        let cmd = step.and_then(|s| s.command);
        let (state, stop_reason) = match cmd {
            _ if !self.enabled() => ("stopped", Some("off")),
            None => ("stopped", Some("off")),
            Some(c) => match c.stop {
                None => ("following", None),
                Some(r @ (StopReason::TargetLost | StopReason::IdentityUncertain))
                    if step.is_some_and(|s| s.searching) =>
                {
                    ("searching", Some(reason(r)))
                }
                Some(r) => ("stopped", Some(reason(r))),
            },
        };
        let lost = cmd.is_some_and(|c| c.stop == Some(StopReason::TargetLost));
        let target = step
            .and_then(|s| s.target)
            .filter(|_| !lost && cmd.is_some());
        FollowState {
            stamp: Time::from_stamp(stamp),
            mode: self.mode,
            target: self
                .target
                .clone()
                .filter(|_| self.mode != FollowKind::Closest),
            state,
            stop_reason,
            track_id: target.and_then(|t| t.0),
            range_m: target.map(|t| t.1.hypot(t.2)),
            bearing_rad: target.map(|t| t.2.atan2(t.1)),
        }
    }

    /// One step of the pipeline's follower, received at `now`.
    pub fn on_step(&mut self, step: &FollowStep, now: Instant, out: &mut Vec<FollowOutput>) {
        if step.from_scan {
            self.last_scan = now;
            self.last_stamp = self.last_stamp.max(step.stamp);
            self.stale_next = None;
        }
        if let (true, Some(c)) = (self.enabled(), step.command) {
            out.push(FollowOutput::CmdVel(twist_message(c.twist)));
        }
        if step.from_scan || step.command.is_some() {
            out.push(FollowOutput::State(self.state(step.stamp, Some(step))));
        }
    }

    /// A target from the follow-target topic: a name follows that person (in `face` mode when
    /// configured so, else `target`), an empty string stops following and commands a stop.
    pub fn set_target(
        &mut self,
        name: &str,
        pipeline: &mut Pipeline,
        out: &mut Vec<FollowOutput>,
    ) -> Result<(), idtrack_core::InputError> {
        let name = name.trim();
        if name.is_empty() {
            let was_on = self.enabled();
            pipeline.set_follow_mode(None, &self.controller)?;
            self.mode = FollowKind::Off;
            self.target = None;
            if was_on {
                out.push(FollowOutput::CmdVel(twist_message(
                    idtrack_core::Twist::ZERO,
                )));
            }
            out.push(FollowOutput::State(self.state(self.last_stamp, None)));
            return Ok(());
        }
        let mode = match self.named_mode {
            FollowKind::Face => FollowMode::FaceTarget(name.into()),
            _ => FollowMode::FollowTarget(name.into()),
        };
        pipeline.set_follow_mode(Some(mode), &self.controller)?;
        self.mode = self.named_mode;
        self.target = Some(name.into());
        Ok(())
    }

    /// The wall-clock watch, at `now`: zero twists while no usable scan came for
    /// `max_scan_age_s` (counted in `counts.stale_stops`, once per stale spell).
    pub fn tick(&mut self, now: Instant, counts: &mut Counts, out: &mut Vec<FollowOutput>) {
        if !self.enabled() || now.duration_since(self.last_scan) <= self.max_scan_age {
            return;
        }
        match self.stale_next {
            None => {
                counts.stale_stops += 1;
                let cmd = FollowCommand {
                    stamp: self.last_stamp,
                    twist: idtrack_core::Twist::ZERO,
                    stop: Some(StopReason::SensorStale),
                };
                let step = FollowStep {
                    stamp: self.last_stamp,
                    command: Some(cmd),
                    from_scan: false,
                    target: None,
                    searching: false,
                };
                out.push(FollowOutput::CmdVel(twist_message(cmd.twist)));
                out.push(FollowOutput::State(
                    self.state(self.last_stamp, Some(&step)),
                ));
            }
            Some(due) if now >= due => {
                out.push(FollowOutput::CmdVel(twist_message(
                    idtrack_core::Twist::ZERO,
                )));
            }
            Some(_) => return,
        }
        self.stale_next = Some(now + STALE_REPEAT);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use idtrack_core::{Frame, LaserScan, SensorMessage};

    fn cfg(mode: FollowKind) -> PipelineConfig {
        let mut c = PipelineConfig::default();
        c.follow.mode = mode;
        c
    }

    fn scan(t: f64) -> SensorMessage {
        SensorMessage::Scan(LaserScan {
            stamp: Stamp::from_secs_f64(t),
            frame: Frame::Laser,
            frame_id: "laser".into(),
            angle_min: -1.5,
            angle_increment: 0.01,
            time_increment: 0.0,
            scan_time: 0.1,
            range_min: 0.05,
            range_max: 10.0,
            ranges: vec![5.0; 300],
            intensities: vec![],
        })
    }

    /// One scan through the pipeline, as the handler steps it.
    fn step(p: &mut Pipeline, t: f64) -> FollowStep {
        let cmd = p.on_message(&scan(t));
        FollowStep::new(p, Stamp::from_secs_f64(t), cmd, true)
    }

    fn twists(out: &[FollowOutput]) -> Vec<&Twist> {
        out.iter()
            .filter_map(|o| match o {
                FollowOutput::CmdVel(t) => Some(t),
                _ => None,
            })
            .collect()
    }

    fn states(out: &[FollowOutput]) -> Vec<&FollowState> {
        out.iter()
            .filter_map(|o| match o {
                FollowOutput::State(s) => Some(s),
                _ => None,
            })
            .collect()
    }

    #[test]
    fn off_by_default_no_twist_only_a_state_per_scan() {
        let c = PipelineConfig::default();
        let mut p = Pipeline::new(&c).unwrap();
        let t0 = Instant::now();
        let mut f = FollowOut::new(&c, t0);
        let mut out = vec![];
        f.on_step(&step(&mut p, 1.0), t0, &mut out);
        f.tick(
            t0 + Duration::from_secs(5),
            &mut Counts::default(),
            &mut out,
        );
        assert!(twists(&out).is_empty(), "no /cmd_vel while off");
        let s = states(&out);
        assert_eq!(s.len(), 1);
        assert_eq!((s[0].state, s[0].stop_reason), ("stopped", Some("off")));
        let json = serde_json::to_string(s[0]).unwrap();
        assert_eq!(
            json,
            r#"{"stamp":{"sec":1,"nanosec":0},"mode":"off","target":null,"state":"stopped","stop_reason":"off","track_id":null,"range_m":null,"bearing_rad":null}"#
        );
    }

    #[test]
    fn a_scan_that_stops_coming_stops_the_robot_on_the_wall_clock() {
        let c = cfg(FollowKind::Closest);
        let mut p = Pipeline::new(&c).unwrap();
        let t0 = Instant::now();
        let mut f = FollowOut::new(&c, t0);
        let mut counts = Counts::default();
        let mut out = vec![];
        let ms = |n: u64| t0 + Duration::from_millis(n);
        // No scan at all since the start: stopped once max_scan_age_s (0.5 s) has passed.
        f.tick(ms(400), &mut counts, &mut out);
        assert!(out.is_empty());
        f.tick(ms(510), &mut counts, &mut out);
        assert_eq!(twists(&out), vec![&Twist::default()]);
        assert_eq!(states(&out)[0].stop_reason, Some("sensor_stale"));
        assert_eq!(counts.stale_stops, 1);
        out.clear();
        // A scan: its command, the spell over.
        f.on_step(&step(&mut p, 1.0), ms(600), &mut out);
        assert_eq!((twists(&out).len(), states(&out).len()), (1, 1));
        assert_eq!(
            states(&out)[0].stop_reason,
            Some("target_lost"),
            "nobody there"
        );
        out.clear();
        f.tick(ms(1000), &mut counts, &mut out);
        assert!(out.is_empty(), "0.4 s after the scan: fine");
        // Then silence: a zero at once, repeated every STALE_REPEAT, one spell counted.
        f.tick(ms(1110), &mut counts, &mut out);
        f.tick(ms(1300), &mut counts, &mut out);
        f.tick(ms(1620), &mut counts, &mut out);
        f.tick(ms(2130), &mut counts, &mut out);
        assert_eq!(twists(&out).len(), 3);
        assert!(twists(&out).iter().all(|t| **t == Twist::default()));
        assert_eq!(states(&out).len(), 1, "one state line per spell");
        assert_eq!(counts.stale_stops, 2);
    }

    #[test]
    fn a_target_at_run_time_is_followed_and_an_empty_one_stops_following() {
        let c = cfg(FollowKind::Closest);
        let mut p = Pipeline::new(&c).unwrap();
        let t0 = Instant::now();
        let mut f = FollowOut::new(&c, t0);
        let mut out = vec![];
        f.set_target("alice", &mut p, &mut out).unwrap();
        assert!(out.is_empty());
        assert_eq!(f.mode(), FollowKind::Target);
        f.on_step(&step(&mut p, 1.0), t0, &mut out);
        let s = states(&out)[0].clone();
        assert_eq!(
            (s.mode, s.target.as_deref()),
            (FollowKind::Target, Some("alice"))
        );
        out.clear();
        f.set_target(" ", &mut p, &mut out).unwrap();
        assert_eq!(twists(&out), vec![&Twist::default()], "a stop");
        assert_eq!(states(&out)[0].mode, FollowKind::Off);
        assert!(!f.enabled() && p.follower().is_none());
        out.clear();
        f.on_step(&step(&mut p, 1.1), t0, &mut out);
        f.tick(
            t0 + Duration::from_secs(9),
            &mut Counts::default(),
            &mut out,
        );
        assert!(twists(&out).is_empty(), "no /cmd_vel once stopped");
        // Configured to face a target: a name at run time faces that person.
        let c = cfg(FollowKind::Face);
        let mut f = FollowOut::new(&c, t0);
        f.set_target("bob", &mut p, &mut out).unwrap();
        assert_eq!(f.mode(), FollowKind::Face);
        assert!(matches!(
            p.follower().unwrap().controller.config().mode,
            FollowMode::FaceTarget(ref n) if n == "bob"
        ));
    }

    #[test]
    fn a_followed_person_gives_track_range_and_bearing() {
        let step = FollowStep {
            stamp: Stamp::from_secs_f64(2.5),
            command: Some(FollowCommand {
                stamp: Stamp::from_secs_f64(2.5),
                twist: idtrack_core::Twist {
                    linear: 0.4,
                    angular: 0.1,
                },
                stop: None,
            }),
            from_scan: true,
            target: Some((Some(7), 3.0, 4.0)),
            searching: false,
        };
        let c = cfg(FollowKind::Closest);
        let mut f = FollowOut::new(&c, Instant::now());
        let mut out = vec![];
        f.on_step(&step, Instant::now(), &mut out);
        assert_eq!(twists(&out)[0].linear.x, 0.4);
        assert_eq!(twists(&out)[0].angular.z, 0.1);
        let s = states(&out)[0];
        assert_eq!(
            (s.state, s.track_id, s.range_m),
            ("following", Some(7), Some(5.0))
        );
        assert!((s.bearing_rad.unwrap() - 4f64.atan2(3.0)).abs() < 1e-12);
        assert_eq!(s.target, None, "closest: no name");
    }
}
