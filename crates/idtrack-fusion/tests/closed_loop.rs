//! The controllers in closed loop with a fusion (SNNTS and the improved one) in a small kinematic
//! world: a unicycle robot, people on scripted paths, a tracker that reports every person (and
//! loses a track now and then, the new one unnamed), and a camera that reports a face only when
//! the person is in its field of view and facing the robot. No simulator (that is tested in
//! idtrack-experiments); what is tested here is that the follower finds its target again.
mod common;
use common::camera;
use idtrack_core::{
    BoundingBox, FaceObservation, IdentifiedPerson, Pose2D, Stamp, StopReason, Twist,
};
use idtrack_fusion::history::track;
use idtrack_fusion::{
    CameraGeometry, FollowConfig, FollowController, FollowMode, IdentityFusion, ImprovedConfig,
    ImprovedFusion, Snnts, SnntsConfig,
};

/// A person of the scripted world.
struct Walker {
    name: &'static str,
    /// World position at time t.
    path: Box<dyn Fn(f64) -> (f64, f64)>,
    /// Whether the face turns to the robot at time t (when it is in view).
    faces_robot: Box<dyn Fn(f64) -> bool>,
    /// Times at which the tracker loses this person and starts a new track.
    track_breaks: Vec<f64>,
}

struct Outcome {
    final_distance: f64,
    min_distance: f64,
    target_correct: f64,
    stops: Vec<Option<StopReason>>,
}

fn s(t: f64) -> Stamp {
    Stamp::from_secs_f64(t)
}

/// The face a recogniser would report for a head at base-frame `(x, y)`, if it is in view.
fn face_in_view(
    cam: &CameraGeometry,
    name: &str,
    t: f64,
    x: f64,
    y: f64,
) -> Option<FaceObservation> {
    let (u, v) = cam.project(x, y, 1.6)?;
    let h = cam.info.fy * 0.2 / cam.range(x, y);
    Some(FaceObservation {
        stamp: s(t),
        name: name.into(),
        score: 0.8,
        u,
        v,
        bbox: BoundingBox {
            x: u - h / 2.0,
            y: v - h / 2.0,
            w: h,
            h,
        },
    })
}

fn run(
    fusion: &mut dyn IdentityFusion,
    cfg: FollowConfig,
    people: &[Walker],
    secs: f64,
) -> Outcome {
    let cam = camera();
    let target = cfg.mode.target().map(str::to_string);
    let mut ctl = FollowController::new(cfg).unwrap();
    let mut robot = Pose2D::default();
    let mut twist = Twist::ZERO;
    let dt = 0.02;
    let mut min_distance = f64::INFINITY;
    let (mut correct, mut frames) = (0usize, 0usize);
    let mut stops = Vec::new();
    for k in 0..(secs / dt) as usize {
        let t = k as f64 * dt;
        let base = |(wx, wy): (f64, f64)| {
            let p = robot.inverse_transform_point(nalgebra::Point2::new(wx, wy));
            (p.x, p.y)
        };
        // Tracker at 10 Hz: every person, track id = person index * 100 + breaks so far.
        if k % 5 == 0 {
            let tracks: Vec<_> = people
                .iter()
                .enumerate()
                .map(|(i, w)| {
                    let (x, y) = base((w.path)(t));
                    let breaks = w.track_breaks.iter().filter(|b| **b <= t).count() as u64;
                    track(i as u64 * 100 + breaks + 1, s(t), x, y, 0.0, 0.0)
                })
                .collect();
            fusion.on_tracks(s(t), &tracks);
            let named: Vec<IdentifiedPerson> = fusion.people();
            // Scoring: is the target's name on the target?
            if let Some(n) = &target {
                frames += 1;
                let w = people.iter().find(|w| w.name == n).unwrap();
                let (x, y) = base((w.path)(t));
                if named
                    .iter()
                    .any(|p| p.name.as_deref() == Some(n) && (p.x - x).hypot(p.y - y) < 0.5)
                {
                    correct += 1;
                }
            }
            let closest = people
                .iter()
                .map(|w| {
                    let (x, y) = base((w.path)(t));
                    x.hypot(y) - 0.15
                })
                .fold(f64::INFINITY, f64::min);
            min_distance = min_distance.min(closest);
            ctl.set_odometry(robot);
            let cmd = ctl.command(s(t), &named, Some(closest));
            stops.push(cmd.stop);
            twist = cmd.twist;
        }
        // Camera at 10 Hz, between scans.
        if k % 5 == 2 {
            let faces: Vec<FaceObservation> = people
                .iter()
                .filter(|w| (w.faces_robot)(t))
                .filter_map(|w| {
                    let (x, y) = base((w.path)(t));
                    face_in_view(&cam, w.name, t, x, y)
                })
                .collect();
            fusion.on_faces(s(t), &faces, &cam);
        }
        robot.theta += twist.angular * dt;
        robot.x += twist.linear * robot.theta.cos() * dt;
        robot.y += twist.linear * robot.theta.sin() * dt;
    }
    let w = people
        .iter()
        .find(|w| Some(w.name) == target.as_deref())
        .unwrap_or(&people[0]);
    let (wx, wy) = (w.path)(secs);
    Outcome {
        final_distance: (wx - robot.x).hypot(wy - robot.y),
        min_distance,
        target_correct: correct as f64 / frames.max(1) as f64,
        stops,
    }
}

/// Alice walks past the robot and stops behind it; her track breaks as she passes, so the new
/// track is unnamed. She faces the robot while standing, but the robot's camera looks the other
/// way: only a robot that turns to look can name and follow her again. Bob stands aside.
fn walk_behind() -> Vec<Walker> {
    vec![
        Walker {
            name: "alice",
            path: Box::new(|t: f64| {
                // 3 m ahead, facing the robot for 3 s; then past it on its left, to 2 m behind.
                if t < 3.0 {
                    (3.0, 0.0)
                } else if t < 9.0 {
                    let a = (t - 3.0) / 6.0;
                    (3.0 - 5.0 * a, 1.2 * (a * std::f64::consts::PI).sin())
                } else {
                    (-2.0, 0.0)
                }
            }),
            faces_robot: Box::new(|t: f64| !(3.0..9.0).contains(&t)),
            track_breaks: vec![6.0],
        },
        Walker {
            name: "bob",
            path: Box::new(|_| (1.0, -2.5)),
            faces_robot: Box::new(|_| true),
            track_breaks: vec![],
        },
    ]
}

fn check(o: &Outcome, safety: f64) {
    assert!(
        o.final_distance < 1.5,
        "ended {} m from the target",
        o.final_distance
    );
    assert!(o.min_distance > safety, "came within {} m", o.min_distance);
}

#[test]
fn follow_target_finds_its_target_behind_it_with_snnts() {
    let safety = FollowConfig::default().safety_distance_m;
    let mut f = Snnts::new(SnntsConfig::default()).unwrap();
    let cfg = FollowConfig::with_mode(FollowMode::FollowTarget("alice".into()));
    let o = run(&mut f, cfg, &walk_behind(), 30.0);
    check(&o, safety);
    assert!(
        o.stops.contains(&Some(StopReason::TargetLost)),
        "the target was lost once"
    );
    assert!(o.target_correct > 0.6, "{}", o.target_correct);
    // Without the search the robot stands with its back to her for good.
    let mut f = Snnts::new(SnntsConfig::default()).unwrap();
    let mut cfg = FollowConfig::with_mode(FollowMode::FollowTarget("alice".into()));
    cfg.search = false;
    let o2 = run(&mut f, cfg, &walk_behind(), 30.0);
    assert!(o2.final_distance > 2.0, "{}", o2.final_distance);
}

#[test]
fn follow_target_finds_its_target_behind_it_with_the_improved_fusion() {
    let safety = FollowConfig::default().safety_distance_m;
    let mut f = ImprovedFusion::new(ImprovedConfig::default()).unwrap();
    let cfg = FollowConfig::with_mode(FollowMode::FollowTarget("alice".into()));
    let o = run(&mut f, cfg, &walk_behind(), 30.0);
    check(&o, safety);
    assert!(o.target_correct > 0.6, "{}", o.target_correct);
}

#[test]
fn face_target_turns_to_its_target_behind_it() {
    let mut f = Snnts::new(SnntsConfig::default()).unwrap();
    let cfg = FollowConfig::with_mode(FollowMode::FaceTarget("alice".into()));
    let o = run(&mut f, cfg, &walk_behind(), 25.0);
    // Yaw only: the robot stays where it is, 2 m from Alice, and ends facing her.
    assert!(
        (o.final_distance - 2.0).abs() < 0.05,
        "{}",
        o.final_distance
    );
    assert_eq!(
        o.stops.last(),
        Some(&None),
        "following (facing) her at the end"
    );
}

#[test]
fn follow_closest_ends_near_someone_and_never_too_close() {
    let safety = FollowConfig::default().safety_distance_m;
    let mut f = Snnts::new(SnntsConfig::default()).unwrap();
    let people = vec![Walker {
        name: "carol",
        path: Box::new(|t: f64| (2.0 + 0.4 * t.min(15.0), 0.5 * (t * 0.3).sin())),
        faces_robot: Box::new(|_| false),
        track_breaks: vec![],
    }];
    let o = run(
        &mut f,
        FollowConfig::with_mode(FollowMode::FollowClosest),
        &people,
        25.0,
    );
    check(&o, safety);
}
