//! The tracker on scripted scenes: crossings, occlusions, people standing still, static clutter,
//! clocks that jump back, a moving robot.
use idtrack_core::{Modality, PersonDetection, Pose2D, SensorMount, Stamp, Track};
use idtrack_track::synth::{person_legs, render_scan, Circle, ScanGeometry, Wall};
use idtrack_track::{
    AssociationMethod, EuclideanDistance, FusedDetection, PersonTracker, TrackerConfig,
};
use nalgebra::Point2;

const DT: f64 = 0.1;

fn laser_det(stamp: Stamp, x: f64, y: f64) -> FusedDetection {
    FusedDetection {
        detection: PersonDetection {
            stamp,
            x,
            y,
            z: 0.0,
            confidence: 0.9,
            modality: Modality {
                laser: true,
                depth: false,
            },
        },
        legs: 2,
    }
}

fn mount0() -> SensorMount {
    SensorMount {
        x: 0.0,
        y: 0.0,
        z: 0.3,
        yaw: 0.0,
        pitch: 0.0,
    }
}

/// The confirmed track nearest to (x, y), if within 0.5 m.
fn near(tracks: &[Track], x: f64, y: f64) -> Option<&Track> {
    tracks
        .iter()
        .filter(|t| (t.x - x).hypot(t.y - y) < 0.5)
        .min_by(|a, b| {
            (a.x - x)
                .hypot(a.y - y)
                .total_cmp(&(b.x - x).hypot(b.y - y))
        })
}

fn crossing(method: AssociationMethod) {
    // Two people walk towards each other 0.6 m apart laterally and cross at t = 2 s.
    let mut cfg = TrackerConfig::new();
    cfg.association.method = method;
    let mut tr = PersonTracker::new(cfg).unwrap();
    let (mut id_a, mut id_b) = (None, None);
    for k in 0..41 {
        let t = k as f64 * DT;
        let s = Stamp::from_secs_f64(t);
        let a = (1.0 + 1.0 * t, 0.3);
        let b = (5.0 - 1.0 * t, -0.3);
        let out = tr.process_detections(s, &[laser_det(s, a.0, a.1), laser_det(s, b.0, b.1)], None);
        if k >= 5 {
            let ta = near(&out, a.0, a.1).expect("track on A").id;
            let tb = near(&out, b.0, b.1).expect("track on B").id;
            assert_ne!(ta, tb);
            assert_eq!(*id_a.get_or_insert(ta), ta, "A's id changed at t={t}");
            assert_eq!(*id_b.get_or_insert(tb), tb, "B's id changed at t={t}");
        }
    }
    let tracks = tr.tracks();
    assert_eq!(tracks.len(), 2);
    // Velocities were estimated.
    let ta = tracks.iter().find(|t| Some(t.id) == id_a).unwrap();
    assert!((ta.vx - 1.0).abs() < 0.15 && ta.vy.abs() < 0.15, "{ta:?}");
}

#[test]
fn crossing_people_keep_their_ids_greedy() {
    crossing(AssociationMethod::Greedy);
}

#[test]
fn crossing_people_keep_their_ids_hungarian() {
    crossing(AssociationMethod::Hungarian);
}

#[test]
fn one_second_occlusion_keeps_the_id() {
    let mut tr = PersonTracker::new(TrackerConfig::new()).unwrap();
    let mut id = None;
    for k in 0..60 {
        let t = k as f64 * DT;
        let s = Stamp::from_secs_f64(t);
        let p = (2.0, -1.5 + 0.8 * t);
        // Hidden from t = 2.0 to 3.0 s (10 scans without a detection).
        let hidden = (2.0..3.0).contains(&t);
        let dets = if hidden {
            vec![]
        } else {
            vec![laser_det(s, p.0, p.1)]
        };
        let out = tr.process_detections(s, &dets, None);
        if k >= 5 {
            let tk = near(&out, p.0, p.1).unwrap_or_else(|| panic!("no track at t={t}"));
            assert_eq!(*id.get_or_insert(tk.id), tk.id, "id changed at t={t}");
            assert_eq!(tk.is_occluded, hidden, "t={t}");
            if hidden {
                assert!(tk.misses > 0);
            }
        }
    }
    // Gone for good: deleted once max_occluded_s has passed since the last detection.
    let mut s = Stamp::from_secs_f64(6.0);
    let max = TrackerConfig::new().lifecycle.max_occluded_s;
    while s.secs_since(Stamp::from_secs_f64(6.0)) <= max + DT {
        s = s + DT;
        tr.process_detections(s, &[], None);
    }
    assert!(tr.tracks().is_empty());
}

#[test]
fn clock_jump_backwards_resets() {
    let mut tr = PersonTracker::new(TrackerConfig::new()).unwrap();
    for k in 0..10 {
        let s = Stamp::from_secs_f64(100.0 + k as f64 * DT);
        tr.process_detections(s, &[laser_det(s, 2.0, 0.0)], None);
    }
    let old = tr.tracks()[0].id;
    let s = Stamp::from_secs_f64(1.0);
    let out = tr.process_detections(s, &[laser_det(s, 2.0, 0.0)], None);
    assert!(out.is_empty(), "old tracks survived the reset");
    assert_eq!(tr.stats().resets, 1);
    for k in 1..6 {
        let s = Stamp::from_secs_f64(1.0 + k as f64 * DT);
        tr.process_detections(s, &[laser_det(s, 2.0, 0.0)], None);
    }
    assert_eq!(tr.tracks().len(), 1);
    assert!(tr.tracks()[0].id > old, "ids are never reused");
}

#[test]
fn tracks_follow_people_while_the_robot_turns_and_drives() {
    // A person stands still at world (3, 1); the robot drives forward and turns. Detections are in
    // the base frame; with odometry the track must stay put in the world and be reported in base.
    let mut tr = PersonTracker::new(TrackerConfig::new()).unwrap();
    let world = Point2::new(3.0, 1.0);
    let mut id = None;
    for k in 0..50 {
        let t = k as f64 * DT;
        let s = Stamp::from_secs_f64(t);
        let odom = Pose2D::new(0.3 * t, 0.0, 0.4 * t);
        let b = odom.inverse_transform_point(world);
        let out = tr.process_detections(s, &[laser_det(s, b.x, b.y)], Some(odom));
        if k >= 5 {
            let tk = near(&out, b.x, b.y).expect("track");
            assert_eq!(*id.get_or_insert(tk.id), tk.id);
            // Standing still in the world, whatever the robot does.
            let sp = tk.vx.hypot(tk.vy);
            assert!(sp < 0.2, "speed {sp} at t={t}");
        }
    }
}

/// Seen in the frames whose bit is set in a repeating 20-frame pattern.
fn seen(pattern: u32, k: usize) -> bool {
    pattern >> (k % 20) & 1 == 1
}

#[test]
fn flickering_static_clutter_is_not_reported_but_a_standing_person_is() {
    // What a turning robot sees of a bin or a pillar: a "merged leg pair" in some scans only
    // (here 5 of every 20, in bursts that pass a 3-of-5 confirmation: 3 hits in 0.45 s at this
    // test's 10 Hz), at a fixed place in the world. A person standing still is seen in 10 of 20
    // scans (as far-away people on the simulator). The robot turns, with odometry.
    let clutter: u32 = 0b0000_0001_0100_0001_0101; // 5 of 20
                                                   // The default frame counts (tuned at 12 Hz) at this test's 10 Hz.
    let mut three_of_five = TrackerConfig::new();
    three_of_five.lifecycle.confirm_window_s = 0.45;
    three_of_five.lifecycle.stationary_window_s = 2.95;
    three_of_five.lifecycle.stationary_max_coast_s = 0.65;
    three_of_five.lifecycle.max_occluded_s = 2.05;
    let person: u32 = 0b1011_0110_1001_1010_1101; // 12 of 20
    let (cw, pw) = (Point2::new(4.0, -1.0), Point2::new(2.0, 1.5));
    let mut tr = PersonTracker::new(three_of_five).unwrap();
    let (mut clutter_frames, mut person_frames, mut ids) =
        (0, 0, std::collections::BTreeSet::new());
    let n = 200;
    for k in 0..n {
        let t = k as f64 * DT;
        let s = Stamp::from_secs_f64(t);
        let odom = Pose2D::new(0.0, 0.0, 0.4 * t);
        let mut dets = vec![];
        for (w, pat) in [(cw, clutter), (pw, person)] {
            if seen(pat, k) {
                let b = odom.inverse_transform_point(w);
                dets.push(laser_det(s, b.x, b.y));
            }
        }
        let out = tr.process_detections(s, &dets, Some(odom));
        let (cb, pb) = (
            odom.inverse_transform_point(cw),
            odom.inverse_transform_point(pw),
        );
        clutter_frames += near(&out, cb.x, cb.y).is_some() as usize;
        if let Some(tk) = near(&out, pb.x, pb.y) {
            person_frames += 1;
            ids.insert(tk.id);
        }
    }
    assert!(person_frames >= n * 9 / 10, "person in {person_frames}/{n}");
    assert_eq!(ids.len(), 1, "{ids:?}");
    // Without the stationary rule the clutter is reported in about 90% of the frames (it is
    // coasted through every gap).
    assert!(
        clutter_frames <= n / 10,
        "clutter reported in {clutter_frames}/{n}"
    );
    let mut cfg = three_of_five;
    cfg.lifecycle.stationary_min_hit_rate = 0.0;
    cfg.lifecycle.coast_limit_by_hits = false;
    let mut tr = PersonTracker::new(cfg).unwrap();
    let mut old = 0;
    for k in 0..n {
        let s = Stamp::from_secs_f64(k as f64 * DT);
        let dets: Vec<_> = seen(clutter, k)
            .then(|| laser_det(s, cw.x, cw.y))
            .into_iter()
            .collect();
        old += near(&tr.process_detections(s, &dets, None), cw.x, cw.y).is_some() as usize;
    }
    assert!(old >= n * 3 / 4, "old behaviour: clutter in {old}/{n}");
}

#[test]
fn a_standing_person_keeps_the_id_through_an_occlusion() {
    // Seen for 3 s, hidden for 1 s (someone walks past), seen again: not reported while hidden
    // for long (a stationary track must be seen in half its last 10 frames), but the same id.
    let mut tr = PersonTracker::new(TrackerConfig::new()).unwrap();
    let mut ids = std::collections::BTreeSet::new();
    for k in 0..60 {
        let t = k as f64 * DT;
        let s = Stamp::from_secs_f64(t);
        let hidden = (3.0..4.0).contains(&t);
        let dets: Vec<_> = (!hidden)
            .then(|| laser_det(s, 2.0, 0.5))
            .into_iter()
            .collect();
        let out = tr.process_detections(s, &dets, None);
        if let Some(tk) = near(&out, 2.0, 0.5) {
            ids.insert(tk.id);
        } else {
            // Reported again once seen in 5 of its last 10 frames (0.4 s after it reappears).
            assert!(hidden || k < 3 || (4.0..4.45).contains(&t), "lost at t={t}");
        }
    }
    assert_eq!(ids.len(), 1, "{ids:?}");
}

#[test]
fn a_briefly_seen_track_is_not_coasted_for_long() {
    // Confirmed after 4 detections of something moving (a segment sliding along a wall), then
    // gone: deleted after 4 frames, not flown on for max_occluded_s (1.7 s).
    let mut tr = PersonTracker::new(TrackerConfig::new()).unwrap();
    for k in 0..4 {
        let s = Stamp::from_secs_f64(k as f64 * DT);
        tr.process_detections(s, &[laser_det(s, 3.0, -0.6 + 0.2 * k as f64)], None);
    }
    assert_eq!(tr.tracks().len(), 1);
    let mut alive = 0;
    for k in 4..30 {
        let s = Stamp::from_secs_f64(k as f64 * DT);
        alive += !tr.process_detections(s, &[], None).is_empty() as usize;
    }
    assert!(alive <= 4, "coasted for {alive} frames");
}

/// A way to break a config, and the field the error must name.
type BadConfig = (fn(&mut TrackerConfig), &'static str);

#[test]
fn bad_config_is_an_error_naming_the_field() {
    let cases: [BadConfig; 12] = [
        (|c| c.kalman.accel_std = -1.0, "kalman.accel_std"),
        (|c| c.lifecycle.confirm_hits = 0, "lifecycle.confirm_hits"),
        (
            |c| c.lifecycle.confirm_window_s = 0.0,
            "lifecycle.confirm_window_s",
        ),
        (
            |c| c.lifecycle.max_occluded_s = f64::NAN,
            "lifecycle.max_occluded_s",
        ),
        (
            |c| c.lifecycle.stationary_window_s = f64::INFINITY,
            "lifecycle.stationary_window_s",
        ),
        (
            |c| c.lifecycle.stationary_max_coast_s = -1.0,
            "lifecycle.stationary_max_coast_s",
        ),
        (|c| c.lifecycle.max_weak_s = 1e9, "lifecycle.max_weak_s"),
        (
            |c| c.legs.track_min_confidence = f64::NAN,
            "legs.track_min_confidence",
        ),
        (
            |c| c.lifecycle.weak_max_distance = 0.0,
            "lifecycle.weak_max_distance",
        ),
        (
            |c| c.upper_body.max_height = f64::NAN,
            "upper_body.max_height",
        ),
        (|c| c.upper_body.min_range = 9.0, "upper_body.min_range"),
        (
            |c| c.upper_body.target_columns = 0,
            "upper_body.target_columns",
        ),
    ];
    for (break_it, field) in cases {
        let mut cfg = TrackerConfig::new();
        break_it(&mut cfg);
        let e = PersonTracker::new(cfg).unwrap_err().to_string();
        assert!(e.contains(field), "{e}");
    }
}

#[test]
fn swappable_distance_function() {
    let tr = PersonTracker::new(TrackerConfig::new())
        .unwrap()
        .with_distance(Box::new(EuclideanDistance { gate: 0.4 }));
    let mut tr = tr;
    for k in 0..10 {
        let s = Stamp::from_secs_f64(k as f64 * DT);
        tr.process_detections(s, &[laser_det(s, 2.0 + 0.05 * k as f64, 0.0)], None);
    }
    assert_eq!(tr.tracks().len(), 1);
}

// ---- End to end on rendered scans with the committed leg model ----

fn room() -> Vec<Wall> {
    let c = [(-4.0, -4.0), (8.0, -4.0), (8.0, 4.0), (-4.0, 4.0)];
    (0..4)
        .map(|i| Wall {
            a: Point2::new(c[i].0, c[i].1),
            b: Point2::new(c[(i + 1) % 4].0, c[(i + 1) % 4].1),
        })
        .collect()
}

#[test]
fn scans_of_a_person_standing_still_and_one_walking() {
    let g = ScanGeometry::full(1600);
    let mut tr = PersonTracker::new(TrackerConfig::new()).unwrap();
    let walls = room();
    let mut ids_static = std::collections::BTreeSet::new();
    let mut ids_walk = std::collections::BTreeSet::new();
    let mut found_static = 0;
    let mut found_walk = 0;
    let n = 60;
    for k in 0..n {
        let t = k as f64 * DT;
        let s = Stamp::from_secs_f64(t);
        let walker = (1.5 + 0.8 * t, -1.5);
        let stride = (t * 6.0).sin();
        let mut circles: Vec<Circle> = person_legs(2.5, 1.2, -2.0, 0.0).to_vec();
        circles.extend(person_legs(walker.0, walker.1, 0.0, stride));
        let scan = render_scan(s, &g, &circles, &walls, k as u64);
        let out = tr.process_scan(&scan, &mount0(), None).unwrap();
        if k >= 10 {
            if let Some(t) = near(&out, 2.5, 1.2) {
                ids_static.insert(t.id);
                found_static += 1;
            }
            if let Some(t) = near(&out, walker.0, walker.1) {
                ids_walk.insert(t.id);
                found_walk += 1;
            }
        }
    }
    let frames = n - 10;
    assert!(
        found_static >= frames * 9 / 10,
        "standing person tracked in {found_static}/{frames}"
    );
    assert!(
        found_walk >= frames * 8 / 10,
        "walker tracked in {found_walk}/{frames}"
    );
    assert_eq!(ids_static.len(), 1, "{ids_static:?}");
    assert_eq!(ids_walk.len(), 1, "{ids_walk:?}");
    // Nothing on the walls.
    assert!(tr.tracks().len() <= 2, "{:?}", tr.tracks());
}

#[test]
fn static_furniture_legs_do_not_become_people() {
    // A table with 3 cm metal legs (0.8 x 0.9 m, too far apart to pair) and a chair with 2 cm legs,
    // static, while one person walks past.
    let g = ScanGeometry::full(1600);
    let mut tr = PersonTracker::new(TrackerConfig::new()).unwrap();
    let mut furniture = Vec::new();
    for (x, y) in [(2.0, 1.0), (2.8, 1.0), (2.0, 1.9), (2.8, 1.9)] {
        furniture.push(Circle { x, y, r: 0.015 });
    }
    for (x, y) in [(1.5, -2.0), (1.9, -2.0)] {
        furniture.push(Circle { x, y, r: 0.01 });
    }
    for k in 0..80 {
        let t = k as f64 * DT;
        let s = Stamp::from_secs_f64(t);
        let mut circles = furniture.clone();
        circles.extend(person_legs(-2.0 + 0.6 * t, -0.8, 0.0, (t * 6.0).sin()));
        let scan = render_scan(s, &g, &circles, &room(), k as u64);
        let out = tr.process_scan(&scan, &mount0(), None).unwrap();
        for f in &furniture {
            assert!(
                near(&out, f.x, f.y).is_none_or(|t| (t.x - f.x).hypot(t.y - f.y) > 0.3),
                "furniture leg at ({}, {}) became a person at t={t}: {out:?}",
                f.x,
                f.y
            );
        }
    }
}

#[test]
fn fusion_keeps_modality_and_gates_at_half_a_metre() {
    use idtrack_track::{fuse_detections, FusionConfig, LaserPerson};
    let s = Stamp::ZERO;
    let laser = [
        LaserPerson {
            detection: laser_det(s, 2.0, 0.0).detection,
            legs: 2,
        },
        LaserPerson {
            detection: laser_det(s, 4.0, 1.0).detection,
            legs: 1,
        },
    ];
    let depth = [
        PersonDetection {
            stamp: s,
            x: 2.3,
            y: 0.1,
            z: 1.6,
            confidence: 0.8,
            modality: Modality {
                laser: false,
                depth: true,
            },
        },
        PersonDetection {
            stamp: s,
            x: 4.0,
            y: 1.6,
            z: 1.5,
            confidence: 0.8,
            modality: Modality {
                laser: false,
                depth: true,
            },
        },
    ];
    let f = fuse_detections(&laser, &depth, &FusionConfig::default());
    assert_eq!(f.len(), 3);
    let both: Vec<_> = f
        .iter()
        .filter(|d| d.detection.modality.laser && d.detection.modality.depth)
        .collect();
    assert_eq!(both.len(), 1);
    let b = &both[0].detection;
    assert_eq!((b.x, b.y, b.z), (2.0, 0.0, 1.6), "laser x, y and depth z");
    assert!(b.confidence > 0.9);
    assert_eq!(f.iter().filter(|d| !d.detection.modality.laser).count(), 1);
}

fn weak_det(stamp: Stamp, x: f64, y: f64) -> FusedDetection {
    let mut d = laser_det(stamp, x, y);
    d.detection.confidence = 0.3;
    d.legs = 1;
    d
}

/// A walker seen confidently for 2 s, then for 4 s only as weak legs while turning; `weak`
/// false gives the tracker nothing in those 4 s. Returns (frames of the weak part with a track on
/// the walker, ids seen there, the tracker).
fn walker_through_weak_legs(cfg: TrackerConfig, weak: bool) -> (usize, Vec<u64>, PersonTracker) {
    let mut tr = PersonTracker::new(cfg).unwrap();
    let (mut on, mut ids) = (0, Vec::new());
    for k in 0..60 {
        let t = k as f64 * DT;
        let s = Stamp::from_secs_f64(t);
        // 1 m/s along +y, then a quarter circle of 1 m radius and on along -x.
        let p = if t < 2.0 {
            (2.0, -2.0 + t)
        } else if t < 2.0 + std::f64::consts::FRAC_PI_2 {
            let a = t - 2.0;
            (1.0 + a.cos(), a.sin())
        } else {
            (1.0 - (t - 2.0 - std::f64::consts::FRAC_PI_2), 1.0)
        };
        let out = if t < 2.0 {
            tr.process_detections(s, &[laser_det(s, p.0, p.1)], None)
        } else {
            let w = [weak_det(s, p.0, p.1)];
            tr.process_detections_with_weak(s, &[], if weak { &w } else { &[] }, None)
        };
        if t >= 2.0 {
            if let Some(tk) = near(&out, p.0, p.1) {
                on += 1;
                if !ids.contains(&tk.id) {
                    ids.push(tk.id);
                }
            }
        }
    }
    (on, ids, tr)
}

#[test]
fn weak_legs_keep_a_walking_persons_track_but_never_start_one() {
    let cfg = TrackerConfig::new();
    // With the weak legs the track follows the turn under the same id for all 40 frames.
    let (on, ids, tr) = walker_through_weak_legs(cfg, true);
    assert_eq!(on, 40, "tracked in {on}/40 weak-only frames");
    assert_eq!(ids.len(), 1, "{ids:?}");
    assert!(!tr.tracks()[0].is_occluded);
    // Without them it coasts straight on, leaves the turning walker and is deleted.
    let (on, _, tr) = walker_through_weak_legs(cfg, false);
    assert!(on < 15, "coasting followed the turn for {on} frames");
    assert!(tr.tracks().is_empty(), "{:?}", tr.tracks());
    // Weak legs only update for `max_weak_s` since the last detection, then the track coasts.
    let mut short = cfg;
    short.lifecycle.max_weak_s = 10.0 * DT - 0.05;
    let (on, _, _) = walker_through_weak_legs(short, true);
    assert!((10..25).contains(&on), "{on}");
    // Weak legs alone never start or confirm a track, however long they last.
    let mut tr = PersonTracker::new(cfg).unwrap();
    for k in 0..50 {
        let s = Stamp::from_secs_f64(k as f64 * DT);
        let w = [weak_det(s, 2.0, -2.0 + 0.1 * k as f64)];
        assert!(tr.process_detections_with_weak(s, &[], &w, None).is_empty());
    }
    assert!(tr.all_tracks().is_empty());
}

#[test]
fn weak_legs_do_not_update_a_track_that_never_moved() {
    // A standing person (or a bin the classifier liked) confirmed from two-leg detections: weak
    // legs at the same spot do not count as seeing it, so its miss count grows.
    let mut tr = PersonTracker::new(TrackerConfig::new()).unwrap();
    for k in 0..20 {
        let s = Stamp::from_secs_f64(k as f64 * DT);
        tr.process_detections(s, &[laser_det(s, 3.0, 0.5)], None);
    }
    assert_eq!(tr.tracks().len(), 1);
    for k in 20..24 {
        let s = Stamp::from_secs_f64(k as f64 * DT);
        tr.process_detections_with_weak(s, &[], &[weak_det(s, 3.0, 0.5)], None);
    }
    let t = &tr.all_tracks()[0];
    assert_eq!(t.misses, 4, "{t:?}");
}

#[test]
fn leg_segments_between_the_two_thresholds_are_weak_legs() {
    use idtrack_track::{LegDetector, LegDetectorConfig};
    let g = ScanGeometry::full(1600);
    let circles = person_legs(3.0, 0.5, 0.0, 0.3);
    let scan = render_scan(Stamp::ZERO, &g, &circles, &room(), 3);
    // Every leg segment the default model calls a leg counts as a weak leg when the detection
    // threshold is out of reach, and none does with the weak threshold at the detection one.
    let strict = LegDetectorConfig {
        min_confidence: 1.01,
        track_min_confidence: 0.0,
        ..Default::default()
    };
    let normal = LegDetector::with_default_model(LegDetectorConfig::default())
        .detect(&scan, "t")
        .unwrap();
    assert!(!normal.legs.is_empty());
    let weak = LegDetector::with_default_model(strict)
        .detect(&scan, "t")
        .unwrap();
    assert!(weak.legs.is_empty());
    assert!(weak.weak_legs.len() >= normal.legs.len());
    assert_eq!(weak.weak_legs.len(), weak.weak_widths.len());
    let off = LegDetectorConfig {
        track_min_confidence: LegDetectorConfig::default().min_confidence,
        ..Default::default()
    };
    let none = LegDetector::with_default_model(off)
        .detect(&scan, "t")
        .unwrap();
    assert!(none.weak_legs.is_empty());
}
