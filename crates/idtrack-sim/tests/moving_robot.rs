//! The moving-robot parts of the simulator checked against its ground truth: the laser's field of
//! view, the patrol controller, wheel slip in odometry and the distance to static structure.

use idtrack_core::{LaserScan, Pose2D, RunMessage, SensorMessage, Stationary};
use idtrack_sim::faces::FaceSet;
use idtrack_sim::scenario::PersonConfig;
use idtrack_sim::{GroundTruthController, Scenario, Simulator};
use std::sync::{Arc, OnceLock};

fn faces() -> Arc<FaceSet> {
    static F: OnceLock<Arc<FaceSet>> = OnceLock::new();
    F.get_or_init(|| Arc::new(FaceSet::embedded().unwrap()))
        .clone()
}

/// The scans of a run of `sc` with a robot that stands still, and who the laser saw at the end.
fn scans(sc: &Scenario) -> (Vec<LaserScan>, Vec<bool>) {
    let mut sim = Simulator::with_faces(sc, 3, faces()).unwrap();
    let mut out = vec![];
    sim.run_to_end(&mut Stationary, |m| {
        if let RunMessage::Sensor(SensorMessage::Scan(s)) = m {
            out.push(s.clone());
        }
    });
    let seen = sim
        .ground_truth()
        .people
        .iter()
        .map(|p| p.visible_to_laser)
        .collect();
    (out, seen)
}

/// Two standing people, one 2 m ahead of the robot and one 2 m behind it; a noiseless laser.
fn ahead_and_behind() -> Scenario {
    let mut sc = Scenario {
        name: "fov".into(),
        duration_s: 0.3,
        waypoint_jitter_m: 0.0,
        ..Default::default()
    };
    sc.camera.enabled = false;
    sc.robot.yaw_deg = 30.0;
    let (s, c) = 30f64.to_radians().sin_cos();
    for (name, d) in [("obama", 2.0), ("biden", -2.0)] {
        sc.people.push(PersonConfig {
            name: name.into(),
            start: [d * c, d * s],
            look_around_deg: 0.0,
            ..Default::default()
        });
    }
    sc.laser.noise_std = 0.0;
    sc.laser.noise_rel = 0.0;
    sc.laser.dropout = 0.0;
    sc
}

#[test]
fn the_field_of_view_sets_beam_count_and_angles_and_hides_what_is_outside() {
    let sc = ahead_and_behind();
    // The default: a full turn from behind in 1600 equal steps, as before the field existed.
    let (full, seen) = scans(&sc);
    assert_eq!(seen, [true, true]);
    let f = full.last().unwrap();
    assert_eq!(f.ranges.len(), 1600);
    assert_eq!(f.angle_min, -std::f32::consts::PI);
    assert_eq!(
        f.angle_increment,
        (2.0 * std::f64::consts::PI / 1600.0) as f32
    );

    // 270 deg in 811 beams: [-135, +135] deg, both ends measured, 1/3 deg apart.
    let mut sc270 = sc.clone();
    sc270.laser.fov_deg = 270.0;
    sc270.laser.beams = 811;
    let (s270, seen) = scans(&sc270);
    assert_eq!(seen, [true, false], "the one behind is outside 270 deg");
    let s = s270.last().unwrap();
    assert_eq!(s.ranges.len(), 811);
    assert!((s.angle_min as f64 - (-135f64).to_radians()).abs() < 1e-6);
    assert!((s.angle_increment as f64 - (270.0 / 810.0f64).to_radians()).abs() < 1e-8);
    let last = s.angle_min as f64 + 810.0 * s.angle_increment as f64;
    assert!((last - 135f64.to_radians()).abs() < 1e-5, "{last}");

    // A 180 deg laser with the 360 one's spacing (801 beams, 0.225 deg) measures the same ranges
    // on the beams they share: the front half of the full scan.
    let mut sc180 = sc.clone();
    sc180.laser.fov_deg = 180.0;
    sc180.laser.beams = 801;
    let (s180, _) = scans(&sc180);
    let h = s180.last().unwrap();
    assert_eq!(h.ranges.len(), 801);
    let mut hits_ahead = 0;
    for (i, &r) in h.ranges.iter().enumerate() {
        let q = f.ranges[400 + i];
        assert!(
            (r.is_infinite() && q.is_infinite()) || (r - q).abs() < 1e-4,
            "beam {i}: {r} vs {q}"
        );
        hits_ahead += (r < 2.2) as usize;
    }
    assert!(hits_ahead >= 10, "the person ahead: {hits_ahead} returns");
    // Nothing but the two people is within 2.2 m: the 270 deg scan has returns on the one ahead.
    assert!(s.ranges.iter().filter(|&&r| r < 2.2).count() >= 10);
}

/// Per odometry message: the pose odometry reports and the true pose at that stamp.
fn odometry_and_truth(sc: &Scenario, seed: u64) -> (Vec<(Pose2D, Pose2D)>, u64, Vec<u64>) {
    let mut sim = Simulator::with_faces(sc, seed, faces()).unwrap();
    let mut ctrl = GroundTruthController::for_scenario(sc);
    let mut out = vec![];
    let mut odom = None;
    let mut scans = vec![];
    sim.run_to_end(&mut ctrl, |m| match m {
        RunMessage::Sensor(SensorMessage::Odometry(o)) => odom = Some(o.odom),
        RunMessage::Sensor(SensorMessage::Scan(s)) => scans.push(hash_ranges(s)),
        RunMessage::GroundTruth(gt) => {
            if let Some(o) = odom.take() {
                out.push((o, gt.robot));
            }
        }
        _ => {}
    });
    (out, sim.stats().slip_events, scans)
}

fn hash_ranges(s: &LaserScan) -> u64 {
    use std::hash::{Hash, Hasher};
    let mut h = std::collections::hash_map::DefaultHasher::new();
    s.ranges.iter().for_each(|r| r.to_bits().hash(&mut h));
    h.finish()
}

#[test]
fn wheel_slip_makes_odometry_diverge_from_truth_and_changes_nothing_else() {
    // Exp 4: the robot follows people round the room, driving and turning.
    let mut sc = Scenario::builtin("exp4").unwrap();
    sc.duration_s = 30.0;
    sc.camera.enabled = false;
    // Off (the default): odometry is the true pose, exactly.
    let (off, events, scans_off) = odometry_and_truth(&sc, 4);
    assert_eq!(events, 0);
    assert!(off.len() >= 1400);
    assert!(
        off.iter().all(|(o, t)| o == t),
        "exact odometry without slip"
    );
    let travelled: f64 = off
        .windows(2)
        .map(|w| (w[1].1.x - w[0].1.x).hypot(w[1].1.y - w[0].1.y))
        .sum();
    assert!(travelled > 3.0, "the robot moved {travelled:.1} m");

    // On: events happen, odometry drifts off the truth, and only odometry changes (the slip has
    // its own random stream, the controller drives on ground truth).
    sc.odom.slip_rate_hz = 1.0;
    sc.odom.slip_duration_s = 0.4;
    sc.odom.slip_linear_std = 0.3;
    sc.odom.slip_angular_std = 0.3;
    sc.odom.yaw_scale_std = 0.05;
    let (on, events, scans_on) = odometry_and_truth(&sc, 4);
    assert!(
        (15..=45).contains(&events),
        "about 30 events in 30 s: {events}"
    );
    assert_eq!(scans_on, scans_off, "slip changes the odometry only");
    assert_eq!(on.len(), off.len());
    assert!(on.iter().zip(&off).all(|((_, a), (_, b))| a == b));
    let (o, t) = on.last().unwrap();
    let err = (o.x - t.x).hypot(o.y - t.y);
    let yaw_err = idtrack_core::wrap_angle(o.theta - t.theta).abs();
    assert!(
        err > 0.05 || yaw_err > 0.02,
        "drift {err:.3} m, {yaw_err:.3} rad"
    );
    // Two seeds slip differently.
    let (other, _, _) = odometry_and_truth(&sc, 5);
    assert_ne!(other.last().unwrap().0, o.clone());
}

/// When the robot came within `reach` of each waypoint of its round, in order (the true pose),
/// and how often the base refused to move into something.
fn patrol_times(sc: &Scenario, reach: f64) -> (Vec<f64>, u64) {
    let mut sim = Simulator::with_faces(sc, 1, faces()).unwrap();
    let mut ctrl = GroundTruthController::for_scenario(sc);
    let wps = sc.robot.waypoints.clone();
    let mut times = vec![];
    sim.run_to_end(&mut ctrl, |m| {
        if let RunMessage::GroundTruth(g) = m {
            let w = wps[times.len() % wps.len()];
            if (g.robot.x - w.x).hypot(g.robot.y - w.y) < reach {
                times.push(g.stamp.secs_f64());
            }
        }
    });
    (times, sim.stats().bumps)
}

#[test]
fn the_patrol_visits_the_office_waypoints_in_order() {
    let mut sc = Scenario::builtin("office_patrol").unwrap();
    sc.camera.enabled = false;
    sc.laser.enabled = false;
    let n = sc.robot.waypoints.len();
    let (times, bumps) = patrol_times(&sc, 0.35);
    // The whole round (corridor, meeting room B, office D), people crossing and standing in the
    // way included, in under 115 s of the 120, without touching anything.
    assert!(
        times.len() >= n,
        "reached {} of {n}: {times:?}",
        times.len()
    );
    assert!(times[n - 1] < 115.0, "{times:?}");
    assert_eq!(bumps, 0);
    // The controller counts the same waypoints.
    let mut sim = Simulator::with_faces(&sc, 1, faces()).unwrap();
    let mut ctrl = GroundTruthController::for_scenario(&sc);
    sim.run_to_end(&mut ctrl, |_| {});
    let (next, reached) = ctrl.patrol_progress();
    assert!(reached as usize >= n, "{reached}");
    assert_eq!(next, reached as usize % n);
}
