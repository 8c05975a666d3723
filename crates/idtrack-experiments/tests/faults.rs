//! Faults injected between the simulator and the runtime pipeline in closed loop (Exp 5, the
//! robot following its target): a laser that stops, a camera that freezes, a clock that jumps
//! back, odometry that jumps. Each run must end with the pipeline alive (it tracks and names
//! people again), the fault counted, and the robot stopped while it cannot see.

use idtrack_core::{ControlInput, Controller, Odometry, Pose2D, SensorMessage, StopReason, Twist};
use idtrack_experiments::diagnose::Rig;
use idtrack_experiments::pipeline::pipeline;
use idtrack_experiments::runner::{follow_mode, scenario, RunSettings};
use idtrack_experiments::Method;
use idtrack_sim::{FaceSet, Simulator};
use std::sync::Arc;

#[derive(Clone, Copy, PartialEq)]
enum Fault {
    /// No scans in [from, to) seconds.
    LaserDropout(f64, f64),
    /// No colour or depth images in [from, to).
    CameraFrozen(f64, f64),
    /// From `at` on, every stamp is `by` seconds earlier.
    ClockBack(f64, f64),
    /// From `at` on, odometry is shifted by `dx` metres (a base driver that restarted).
    OdometryJump(f64, f64),
}

/// The robot's pipeline behind a faulty link.
struct Faulty {
    rig: Rig,
    fault: Fault,
    /// (time, the command's stop reason) of every command the pipeline gave.
    commands: Vec<(f64, Option<StopReason>)>,
}

impl Controller for Faulty {
    fn on_message(&mut self, input: &ControlInput<'_>) -> Option<Twist> {
        let t = input.stamp.secs_f64();
        let m = input.message;
        let changed: Option<SensorMessage> = match (self.fault, m) {
            (Fault::LaserDropout(a, b), SensorMessage::Scan(_)) if t >= a && t < b => return None,
            (Fault::CameraFrozen(a, b), SensorMessage::Rgb(_) | SensorMessage::Depth(_))
                if t >= a && t < b =>
            {
                return None
            }
            (Fault::ClockBack(at, by), _) if t >= at => {
                let mut c = m.clone();
                let back = |s: &mut idtrack_core::Stamp| *s = *s + (-by);
                match &mut c {
                    SensorMessage::Scan(s) => back(&mut s.stamp),
                    SensorMessage::Rgb(i) => back(&mut i.stamp),
                    SensorMessage::Depth(d) => back(&mut d.stamp),
                    SensorMessage::CameraInfo { stamp, .. } => back(stamp),
                    SensorMessage::Odometry(o) => back(&mut o.stamp),
                    SensorMessage::Transforms { stamp, .. } => back(stamp),
                }
                Some(c)
            }
            (Fault::OdometryJump(at, dx), SensorMessage::Odometry(o)) if t >= at => {
                Some(SensorMessage::Odometry(Odometry {
                    odom: Pose2D::new(o.odom.x + dx, o.odom.y, o.odom.theta),
                    ..*o
                }))
            }
            _ => None,
        };
        let msg = changed.as_ref().unwrap_or(m);
        let before = self.rig.last_command;
        let twist = self.rig.on_message(&ControlInput {
            stamp: msg.stamp(),
            message: msg,
            ground_truth: input.ground_truth,
        });
        if self.rig.last_command != before {
            if let Some(c) = self.rig.last_command {
                self.commands.push((t, c.stop));
            }
        }
        twist
    }
}

struct Outcome {
    run: Faulty,
    /// (time, people the pipeline reported, how many of them named) every 0.5 s.
    people: Vec<(f64, usize, usize)>,
    /// (time, the robot's true pose) every step.
    robot: Vec<(f64, Pose2D)>,
}

fn run(fault: Fault, seconds: f64) -> Outcome {
    let settings = RunSettings {
        duration_s: Some(seconds),
        camera_rate_hz: Some(10.0),
        methods: vec![Method::Improved],
    };
    let sc = scenario("exp5", &settings).unwrap();
    let mode = follow_mode(&sc).unwrap().unwrap();
    let mut sim = Simulator::with_faces(&sc, 1, Arc::new(FaceSet::embedded().unwrap())).unwrap();
    let p = pipeline(Method::Improved, &sim, Some(&mode)).unwrap();
    let target = sc.target.clone().unwrap();
    let rig = Rig::new(&sc, &sim, p, true, target, 1).unwrap();
    let mut f = Faulty {
        rig,
        fault,
        commands: vec![],
    };
    let mut seen = vec![];
    let mut robot = vec![];
    let mut next = 0.0;
    while !sim.is_done() {
        let msgs = sim.step(&mut f);
        let t = sim.time();
        if let Some(gt) = msgs.iter().find_map(|m| match m {
            idtrack_core::RunMessage::GroundTruth(g) => Some(g),
            _ => None,
        }) {
            robot.push((t, gt.robot));
            if t >= next {
                next += 0.5;
                let people = f.rig.robot.people(gt.stamp);
                let named = people.iter().filter(|p| p.name.is_some()).count();
                seen.push((t, people.len(), named));
            }
        }
    }
    Outcome {
        run: f,
        people: seen,
        robot,
    }
}

fn moved(o: &Outcome, from: f64, to: f64) -> f64 {
    let at = |t: f64| {
        o.robot
            .iter()
            .find(|(s, _)| *s >= t)
            .map(|(_, p)| *p)
            .unwrap()
    };
    let (a, b) = (at(from), at(to));
    (b.x - a.x).hypot(b.y - a.y)
}

fn tracks_and_names_after(o: &Outcome, t: f64) -> (usize, usize) {
    o.people
        .iter()
        .filter(|(s, _, _)| *s >= t)
        .fold((0, 0), |acc, (_, p, n)| (acc.0.max(*p), acc.1.max(*n)))
}

#[test]
fn a_laser_that_stops_stops_the_robot_and_tracking_resumes() {
    let o = run(Fault::LaserDropout(15.0, 19.0), 30.0);
    // Every command from 0.5 s into the dropout to its end is a stale-sensor stop, and there are
    // many (one per odometry message).
    let during: Vec<_> = o
        .run
        .commands
        .iter()
        .filter(|(t, _)| *t > 15.6 && *t < 19.0)
        .collect();
    assert!(during.len() > 50, "{} commands", during.len());
    assert!(during
        .iter()
        .all(|(_, s)| *s == Some(StopReason::SensorStale)));
    // The robot stands (a stop decelerates it within a few tenths of a second).
    assert!(
        moved(&o, 16.5, 19.0) < 0.05,
        "moved {} m",
        moved(&o, 16.5, 19.0)
    );
    // After: the pipeline tracks and names people again, and follows again.
    let (p, n) = tracks_and_names_after(&o, 22.0);
    assert!(p >= 1 && n >= 1, "{p} people, {n} named after the dropout");
    assert!(o
        .run
        .commands
        .iter()
        .any(|(t, s)| *t > 20.0 && *s != Some(StopReason::SensorStale)));
    let stats = &o.run.rig.robot.follower().unwrap().stats;
    assert!(stats.stopped_sensor_stale > 50, "{stats:?}");
}

#[test]
fn a_frozen_camera_keeps_the_laser_path_alive() {
    let o = run(Fault::CameraFrozen(10.0, 25.0), 30.0);
    // The laser path never waits on images: a command at every scan, never a stale stop.
    let during = o
        .run
        .commands
        .iter()
        .filter(|(t, _)| *t > 10.0 && *t < 25.0)
        .count();
    assert!(
        during > 150,
        "{during} commands while the camera was frozen"
    );
    assert!(o
        .run
        .commands
        .iter()
        .all(|(_, s)| *s != Some(StopReason::SensorStale)));
    let (p, n) = tracks_and_names_after(&o, 26.0);
    assert!(
        p >= 1 && n >= 1,
        "{p} people, {n} named after the camera came back"
    );
}

#[test]
fn a_clock_jump_back_resets_and_recovers() {
    let o = run(Fault::ClockBack(12.0, 10.0), 35.0);
    let tracker = o.run.rig.robot.tracker().unwrap();
    assert!(tracker.stats().resets >= 1, "{:?}", tracker.stats());
    let (p, n) = tracks_and_names_after(&o, 28.0);
    assert!(p >= 1 && n >= 1, "{p} people, {n} named after the jump");
}

#[test]
fn an_odometry_jump_is_counted_and_taken_out() {
    let o = run(Fault::OdometryJump(12.0, 5.0), 30.0);
    let f = o.run.rig.robot.frames().stats();
    assert_eq!(f.odom_jumps, 1, "{f:?}");
    // Tracks do not fly off: the target stays tracked and named through the jump.
    let (p, n) = tracks_and_names_after(&o, 13.0);
    assert!(p >= 1 && n >= 1, "{p} people, {n} named after the jump");
    let named_through = o
        .people
        .iter()
        .filter(|(t, _, n)| *t > 12.0 && *t < 20.0 && *n >= 1)
        .count();
    assert!(
        named_through >= 14,
        "named in {named_through} of 16 samples"
    );
}
