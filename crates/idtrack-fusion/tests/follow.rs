//! The following controllers: on synthetic inputs, and in closed loop with a small kinematic
//! world (the simulator crate is tested with them in idtrack-experiments).
use idtrack_core::{IdentifiedPerson, Stamp, StopReason, Twist};
use idtrack_fusion::{FollowConfig, FollowController, FollowMode, Obstacles, SearchPhase};

fn person(name: Option<&str>, id: u64, x: f64, y: f64, conf: f64) -> IdentifiedPerson {
    IdentifiedPerson {
        stamp: Stamp::ZERO,
        name: name.map(str::to_string),
        track_id: Some(id),
        x,
        y,
        z: 1.6,
        name_confidence: conf,
    }
}

fn ctl(mode: FollowMode) -> FollowController {
    FollowController::new(FollowConfig::with_mode(mode)).unwrap()
}

fn s(t: f64) -> Stamp {
    Stamp::from_secs_f64(t)
}

#[test]
fn drives_towards_a_far_target_within_the_limits() {
    let mut c = ctl(FollowMode::FollowTarget("alice".into()));
    let cfg = c.config().clone();
    let people = [
        person(Some("alice"), 1, 4.0, 0.5, 0.9),
        person(Some("bob"), 2, 1.5, -0.5, 0.9),
    ];
    let mut last = Twist::ZERO;
    for k in 0..40 {
        let cmd = c.command(s(k as f64 * 0.1), &people, Some(1.4));
        assert!(cmd.stop.is_none());
        assert!(cmd.twist.linear - last.linear <= cfg.max_linear_accel * 0.1 + 1e-9);
        assert!(cmd.twist.linear <= cfg.max_linear_mps + 1e-12);
        assert!(cmd.twist.angular > 0.0, "target is to the left");
        last = cmd.twist;
    }
    assert!((last.linear - cfg.max_linear_mps).abs() < 1e-9);
}

#[test]
fn holds_the_follow_distance() {
    let mut c = ctl(FollowMode::FollowTarget("alice".into()));
    let mut t = Twist::ZERO;
    for k in 0..30 {
        t = c
            .command(
                s(k as f64 * 0.1),
                &[person(Some("alice"), 1, 1.0, 0.0, 0.9)],
                None,
            )
            .twist;
    }
    assert!(t.linear.abs() < 1e-9 && t.angular.abs() < 1e-9);
    // Too close: backs off slowly.
    for k in 30..60 {
        t = c
            .command(
                s(k as f64 * 0.1),
                &[person(Some("alice"), 1, 0.7, 0.0, 0.9)],
                None,
            )
            .twist;
    }
    assert!(t.linear < 0.0 && t.linear >= -c.config().max_reverse_mps - 1e-12);
}

#[test]
fn turns_before_driving_to_a_target_behind() {
    let mut c = ctl(FollowMode::FollowTarget("alice".into()));
    let mut t = Twist::ZERO;
    for k in 0..20 {
        t = c
            .command(
                s(k as f64 * 0.1),
                &[person(Some("alice"), 1, -2.0, -0.5, 0.9)],
                None,
            )
            .twist;
    }
    assert_eq!(t.linear, 0.0);
    assert!(t.angular < 0.0 && t.angular >= -c.config().max_angular_rps);
}

#[test]
fn stops_when_the_target_is_lost_or_uncertain() {
    let mut c = FollowController::new(FollowConfig {
        search: false,
        ..FollowConfig::with_mode(FollowMode::FollowTarget("alice".into()))
    })
    .unwrap();
    let alice = [person(Some("alice"), 1, 3.0, 0.0, 0.9)];
    for k in 0..30 {
        c.command(s(k as f64 * 0.1), &alice, None);
    }
    let cmd = c.command(s(3.0), &[person(Some("bob"), 2, 2.0, 0.0, 0.9)], None);
    assert_eq!(cmd.stop, Some(StopReason::TargetLost));
    // Decelerates within the limit, then stands.
    assert!(cmd.twist.linear > 0.0);
    let mut t = cmd.twist;
    for k in 31..50 {
        t = c.command(s(k as f64 * 0.1), &[], None).twist;
    }
    assert_eq!(t, Twist::ZERO);
    let cmd = c.command(s(5.0), &[person(Some("alice"), 1, 3.0, 0.0, 0.2)], None);
    assert_eq!(cmd.stop, Some(StopReason::IdentityUncertain));
}

/// Run the controller for `secs` at 10 Hz on a robot turning in place; people are given in the
/// world frame and seen in the base frame. Returns the final yaw.
fn turn_in_place(
    c: &mut FollowController,
    t0: f64,
    secs: f64,
    yaw: &mut f64,
    world: &dyn Fn(f64) -> Vec<IdentifiedPerson>,
    mut each: impl FnMut(&idtrack_core::FollowCommand, SearchPhase, f64),
) {
    let dt = 0.1;
    for k in 0..(secs / dt) as usize {
        let t = t0 + k as f64 * dt;
        let people: Vec<IdentifiedPerson> = world(t)
            .into_iter()
            .map(|mut p| {
                let (x, y) = (p.x, p.y);
                p.x = x * yaw.cos() + y * yaw.sin();
                p.y = -x * yaw.sin() + y * yaw.cos();
                p
            })
            .collect();
        c.set_odometry(idtrack_core::Pose2D::new(0.0, 0.0, *yaw));
        let cmd = c.command(s(t), &people, None);
        *yaw = idtrack_core::wrap_angle(*yaw + cmd.twist.angular * dt);
        each(&cmd, c.search_phase(), *yaw);
    }
}

fn bearing_of(x: f64, y: f64, yaw: f64) -> f64 {
    idtrack_core::wrap_angle(y.atan2(x) - yaw)
}

#[test]
fn lost_target_is_searched_for_without_driving() {
    // Alice is followed ahead, then her track is lost and an unnamed person stands behind the
    // robot (her new track): the robot turns to look at it and never translates.
    let mut c = ctl(FollowMode::FollowTarget("alice".into()));
    let mut yaw = 0.0;
    turn_in_place(
        &mut c,
        0.0,
        2.0,
        &mut yaw,
        &|_| vec![person(Some("alice"), 1, 2.0, 0.0, 0.9)],
        |_, _, _| {},
    );
    let behind = |_: f64| {
        vec![
            person(None, 7, -1.5, -0.8, 0.0),
            person(Some("bob"), 2, 0.0, 2.0, 0.9),
        ]
    };
    let mut last_lin = f64::INFINITY;
    turn_in_place(&mut c, 2.0, 4.0, &mut yaw, &behind, |cmd, _, _| {
        assert_eq!(cmd.stop, Some(StopReason::TargetLost));
        // It brakes within the limits and never speeds up again.
        assert!(cmd.twist.linear >= 0.0 && cmd.twist.linear <= last_lin);
        last_lin = cmd.twist.linear;
    });
    assert_eq!(last_lin, 0.0);
    let b = bearing_of(-1.5, -0.8, yaw);
    assert!(b.abs() < 0.2, "looks at the unnamed person: bearing {b}");
    assert_eq!(c.search_phase(), SearchPhase::LookAt { track_id: 7 });
}

#[test]
fn search_visits_candidates_nearest_to_the_last_seen_first_then_the_others() {
    let mut c = ctl(FollowMode::FaceTarget("alice".into()));
    let dwell = c.config().search_dwell_s;
    let mut yaw = 0.0;
    // Alice seen to the left, then lost.
    turn_in_place(
        &mut c,
        0.0,
        3.0,
        &mut yaw,
        &|_| vec![person(Some("alice"), 1, 1.0, 2.0, 0.9)],
        |_, _, _| {},
    );
    // Two unnamed people, one near where Alice was (6) and one to the right (5); a name carried
    // twice (8, 9: one of them is wrong, so both are candidates); and Carol, named once and
    // confidently, who is never looked at.
    let world = |_: f64| {
        vec![
            person(None, 5, 0.0, -2.0, 0.0),
            person(None, 6, 0.5, 2.5, 0.0),
            person(Some("bob"), 8, -2.0, 0.1, 0.9),
            person(Some("bob"), 9, 3.0, 3.0, 0.9),
            person(Some("carol"), 10, -1.0, -2.0, 0.9),
        ]
    };
    let mut order: Vec<u64> = Vec::new();
    let mut in_view_s = std::collections::HashMap::<u64, f64>::new();
    turn_in_place(
        &mut c,
        3.0,
        4.0 * (dwell + 3.0),
        &mut yaw,
        &world,
        |cmd, phase, yaw| {
            assert_eq!(cmd.twist.linear, 0.0);
            assert_eq!(cmd.stop, Some(StopReason::TargetLost));
            if let SearchPhase::LookAt { track_id } = phase {
                if order.last() != Some(&track_id) {
                    order.push(track_id);
                }
                let p = world(0.0)
                    .into_iter()
                    .find(|p| p.track_id == Some(track_id))
                    .unwrap();
                if bearing_of(p.x, p.y, yaw).abs() < 0.3 {
                    *in_view_s.entry(track_id).or_default() += 0.1;
                }
            }
        },
    );
    assert_eq!(order.first(), Some(&6), "{order:?}");
    let mut seen = order.clone();
    seen.sort();
    seen.dedup();
    assert_eq!(seen, vec![5, 6, 8, 9], "{order:?}");
    // Each was held in view for the dwell time, so a face turned to the robot can be seen.
    for id in [5, 6, 8, 9] {
        assert!(in_view_s[&id] >= dwell - 0.15, "{id}: {in_view_s:?}");
    }
}

#[test]
fn safety_stop_halts_translation_at_once() {
    let mut c = ctl(FollowMode::FollowTarget("alice".into()));
    let alice = [person(Some("alice"), 1, 3.0, 0.3, 0.9)];
    for k in 0..30 {
        c.command(s(k as f64 * 0.1), &alice, Some(2.0));
    }
    let cmd = c.command(s(3.0), &alice, Some(0.3));
    assert_eq!(cmd.stop, Some(StopReason::SafetyStop));
    assert_eq!(cmd.twist.linear, 0.0);
    assert!(cmd.twist.angular > 0.0, "may still turn to the target");
}

/// The safety stop looks at the path: a person standing beside the robot does not stop it from
/// following (Exp 5, seed 2), one ahead in the path does, one behind does not stop forward motion.
#[test]
fn safety_stop_only_for_returns_in_the_path() {
    let cfg = FollowConfig::default();
    let w = cfg.safety_corridor_half_width_m;
    let alice = [person(Some("alice"), 1, 3.0, 0.0, 0.9)];
    let drive = |points: &[(f64, f64)]| {
        let mut c = ctl(FollowMode::FollowTarget("alice".into()));
        let o = Obstacles::from_points(points.iter().copied(), w);
        let mut cmd = c.command_with(s(0.0), &alice, &o);
        for k in 1..20 {
            cmd = c.command_with(s(k as f64 * 0.1), &alice, &o);
        }
        cmd
    };
    // Beside: 0.5 m away at 70 deg (|y| = 0.47 m, outside the 0.45 m corridor), as biden was.
    let beside = drive(&[(
        0.5 * 70f64.to_radians().cos(),
        0.5 * 70f64.to_radians().sin(),
    )]);
    assert!(beside.stop.is_none(), "{beside:?}");
    assert!(beside.twist.linear > 0.3);
    let behind = drive(&[(-0.3, 0.1)]);
    assert!(
        behind.stop.is_none() && behind.twist.linear > 0.3,
        "{behind:?}"
    );
    let ahead = drive(&[(0.35, 0.2)]);
    assert_eq!(ahead.stop, Some(StopReason::SafetyStop));
    assert_eq!(ahead.twist.linear, 0.0);
    // The same returns with the stop in every direction (a single distance): all stop.
    let mut c = ctl(FollowMode::FollowTarget("alice".into()));
    let o = Obstacles::from_points([(-0.3, 0.1)], f64::INFINITY);
    let cmd = c.command_with(s(0.0), &alice, &o);
    assert_eq!(cmd.stop, Some(StopReason::SafetyStop));
}

#[test]
fn obstacles_split_by_the_corridor() {
    let o = Obstacles::from_points(
        [
            (1.0, 0.1),
            (0.6, 0.0),
            (0.0, 0.3),
            (-0.5, 0.2),
            (0.1, 2.0),
            (f64::NAN, 0.0),
        ],
        0.45,
    );
    assert!((o.ahead_m.unwrap() - 0.3).abs() < 1e-12, "{o:?}");
    assert!((o.behind_m.unwrap() - 0.3).abs() < 1e-12, "{o:?}");
    let o = Obstacles::from_points([(1.0, 0.1), (0.1, 2.0)], 0.45);
    assert!((o.ahead_m.unwrap() - 1.0f64.hypot(0.1)).abs() < 1e-12);
    assert_eq!(o.behind_m, None);
    let o = Obstacles::from_points([(0.1, 2.0)], f64::INFINITY);
    assert_eq!(o.ahead_m, o.behind_m);
    assert!(o.ahead_m.is_some());
}

#[test]
fn face_target_only_turns() {
    let mut c = ctl(FollowMode::FaceTarget("bob".into()));
    let people = [
        person(Some("alice"), 1, 1.0, 1.0, 0.9),
        person(Some("bob"), 2, 3.0, -2.0, 0.9),
    ];
    let mut t = Twist::ZERO;
    for k in 0..20 {
        t = c.command(s(k as f64 * 0.1), &people, None).twist;
        assert_eq!(t.linear, 0.0);
    }
    assert!(t.angular < 0.0);
}

#[test]
fn follow_closest_with_hysteresis() {
    let mut c = ctl(FollowMode::FollowClosest);
    let a = person(None, 1, 2.0, 0.0, 0.0);
    let b = person(Some("bob"), 2, 2.2, 1.0, 0.9);
    c.command(s(0.0), &[a.clone(), b.clone()], None);
    assert_eq!(c.select(&[a.clone(), b.clone()]).unwrap().track_id, Some(1));
    // Bob comes a little closer than A: not enough to switch.
    let b2 = person(Some("bob"), 2, 1.8, 0.5, 0.9);
    assert_eq!(c.select(&[a.clone(), b2]).unwrap().track_id, Some(1));
    // Bob comes much closer.
    let b3 = person(Some("bob"), 2, 1.2, 0.2, 0.9);
    assert_eq!(c.select(&[a.clone(), b3]).unwrap().track_id, Some(2));
    assert_eq!(c.select(&[]).unwrap_err(), StopReason::TargetLost);
}

#[test]
fn duplicate_target_names_pick_the_most_confident() {
    let mut c = ctl(FollowMode::FollowTarget("alice".into()));
    let p = [
        person(Some("alice"), 1, 2.0, 1.0, 0.5),
        person(Some("alice"), 2, 2.0, -1.0, 0.8),
    ];
    assert_eq!(c.select(&p).unwrap().track_id, Some(2));
}

#[test]
fn bad_config_named() {
    let e = FollowController::new(FollowConfig {
        safety_distance_m: 2.0,
        ..FollowConfig::default()
    })
    .unwrap_err()
    .to_string();
    assert!(e.contains("safety_distance_m"), "{e}");
}

/// A unicycle robot following a person who walks a loop and stops; perception is exact. The robot
/// must end within 1.5 m of the target and never come closer than the safety distance.
#[test]
fn closed_loop_follow_target_ends_near_and_never_too_close() {
    let mut c = ctl(FollowMode::FollowTarget("alice".into()));
    let safety = c.config().safety_distance_m;
    let (mut rx, mut ry, mut rth) = (0.0f64, 0.0f64, 0.0f64);
    let mut twist = Twist::ZERO;
    let dt = 0.05;
    let mut min_d = f64::INFINITY;
    let target = |t: f64| -> (f64, f64) {
        // Walks away at 0.6 m/s, turns left, then stands still from t = 20 s.
        let t = t.min(20.0);
        if t < 8.0 {
            (2.0 + 0.6 * t, 0.0)
        } else {
            let a = (t - 8.0) * 0.15;
            (6.8 + 3.0 * a.sin(), 3.0 - 3.0 * a.cos())
        }
    };
    let bystander = |t: f64| -> (f64, f64) { (4.0 + 0.3 * (t * 0.3).sin(), -2.0) };
    for k in 0..(30.0 / dt) as usize {
        let t = k as f64 * dt;
        // Perceive at 10 Hz.
        if k % 2 == 0 {
            let to_base = |(wx, wy): (f64, f64)| {
                let (dx, dy) = (wx - rx, wy - ry);
                (
                    dx * rth.cos() + dy * rth.sin(),
                    -dx * rth.sin() + dy * rth.cos(),
                )
            };
            let (ax, ay) = to_base(target(t));
            let (bx, by) = to_base(bystander(t));
            let closest = (ax.hypot(ay) - 0.15).min(bx.hypot(by) - 0.15);
            let people = [
                person(Some("alice"), 1, ax, ay, 0.9),
                person(Some("bob"), 2, bx, by, 0.9),
            ];
            twist = c.command(s(t), &people, Some(closest)).twist;
            min_d = min_d.min(closest);
        }
        rth += twist.angular * dt;
        rx += twist.linear * rth.cos() * dt;
        ry += twist.linear * rth.sin() * dt;
    }
    let (tx, ty) = target(30.0);
    let d = (tx - rx).hypot(ty - ry);
    assert!(d < 1.5, "ended {d} m from the target");
    assert!(min_d > safety, "came within {min_d} m");
}

#[test]
fn an_uncertain_target_is_looked_at_first_then_the_others() {
    let mut c = ctl(FollowMode::FollowTarget("alice".into()));
    let hold = c.config().search_hold_last_track_s;
    let mut yaw = 0.0;
    // A guess of Alice (low confidence) to the right, an unnamed person to the left.
    let world = |_: f64| {
        vec![
            person(Some("alice"), 3, 0.5, -2.0, 0.2),
            person(None, 4, 0.5, 2.0, 0.0),
        ]
    };
    let mut looks = Vec::new();
    turn_in_place(
        &mut c,
        0.0,
        hold + 6.0,
        &mut yaw,
        &world,
        |cmd, phase, _| {
            assert_eq!(cmd.stop, Some(StopReason::IdentityUncertain));
            assert_eq!(cmd.twist.linear, 0.0);
            if let SearchPhase::LookAt { track_id } = phase {
                if looks.last() != Some(&track_id) {
                    looks.push(track_id);
                }
            }
        },
    );
    assert_eq!(looks, vec![3, 4]);
}

#[test]
fn with_no_one_to_look_at_it_turns_to_the_last_seen_heading_then_sweeps() {
    let mut c = ctl(FollowMode::FollowTarget("alice".into()));
    let mut yaw = 0.0;
    // Alice last seen 100 degrees to the left (the robot had no time to turn to her).
    turn_in_place(
        &mut c,
        0.0,
        0.1,
        &mut yaw,
        &|_| vec![person(Some("alice"), 1, -0.35, 2.0, 0.9)],
        |_, _, _| {},
    );
    let sweep = c.config().search_sweep_rps;
    let mut phases = Vec::new();
    let mut yaw_at_sweep = None;
    turn_in_place(
        &mut c,
        0.1,
        8.0,
        &mut yaw,
        &|_| vec![],
        |cmd, phase, yaw| {
            assert_eq!(cmd.twist.linear, 0.0);
            if phases.last() != Some(&phase) {
                phases.push(phase);
                if phase == SearchPhase::Sweep {
                    yaw_at_sweep = Some(yaw);
                }
            }
            if phase == SearchPhase::Sweep {
                // Slowly, and always to the same side (no dithering about the last heading).
                assert!(cmd.twist.angular > 0.0 && cmd.twist.angular <= sweep + 1e-9);
            }
        },
    );
    assert_eq!(phases, vec![SearchPhase::LastSeen, SearchPhase::Sweep]);
    // It faced her last heading first (odometry keeps it fixed while turning).
    let y = yaw_at_sweep.unwrap().to_degrees();
    assert!((y - 100.0).abs() < 15.0, "{y}");
}

/// Mean distance to a person starting 2 m ahead and walking straight away at `speed` (perceived at
/// 10 Hz, exactly), over the last 10 of 20 s; the robot is driven by the controller's commands.
fn distance_behind_a_walker(cfg: FollowConfig, speed: f64) -> f64 {
    let mut c = FollowController::new(cfg).unwrap();
    let (mut rx, mut twist) = (0.0f64, Twist::ZERO);
    let dt = 0.05;
    let mut sum = (0.0, 0usize);
    for k in 0..(20.0 / dt) as usize {
        let t = k as f64 * dt;
        let d = 2.0 + speed * t - rx;
        if k % 2 == 0 {
            twist = c
                .command(s(t), &[person(Some("alice"), 1, d, 0.0, 0.9)], None)
                .twist;
        }
        if t >= 10.0 {
            sum = (sum.0 + d, sum.1 + 1);
        }
        rx += twist.linear * dt;
    }
    sum.0 / sum.1 as f64
}

#[test]
fn keeps_about_the_follow_distance_behind_a_walking_target() {
    let cfg = FollowConfig::with_mode(FollowMode::FollowTarget("alice".into()));
    let with = distance_behind_a_walker(cfg.clone(), 0.55);
    let proportional_only = distance_behind_a_walker(
        FollowConfig {
            velocity_feedforward: 0.0,
            ..cfg.clone()
        },
        0.55,
    );
    // Proportional alone settles at 1 + 0.55 / 0.8 = 1.69 m; with the walker's speed fed forward
    // it stays near the 1 m asked for.
    assert!(
        (proportional_only - 1.69).abs() < 0.1,
        "proportional only: {proportional_only:.2} m"
    );
    assert!(
        (with - cfg.follow_distance_m).abs() < 0.15,
        "with feed-forward: {with:.2} m"
    );
    // A person standing 2 m away: the feed-forward adds nothing, the robot stops at the distance.
    let standing = distance_behind_a_walker(cfg, 0.0);
    assert!((standing - 1.0).abs() < 0.05, "{standing:.2}");
}
