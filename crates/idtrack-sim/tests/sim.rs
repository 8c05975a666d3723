//! Simulator behaviour checked against its own ground truth: frames, determinism, every scenario,
//! sensor properties, missing faces.

use idtrack_core::{
    wrap_angle, Controller, DepthData, GroundTruthFrame, Pose2D, RunMessage, SensorMessage,
    Stationary,
};
use idtrack_sim::faces::FaceSet;
use idtrack_sim::scenario::PersonConfig;
use idtrack_sim::world::LEG_RADIUS;
use idtrack_sim::{GroundTruthController, Scenario, Simulator};
use nalgebra::{Point2, Point3};
use std::collections::hash_map::DefaultHasher;
use std::hash::{Hash, Hasher};
use std::sync::{Arc, OnceLock};

fn faces() -> Arc<FaceSet> {
    static F: OnceLock<Arc<FaceSet>> = OnceLock::new();
    F.get_or_init(|| Arc::new(FaceSet::embedded().unwrap()))
        .clone()
}

/// Run `sim` to the end, collecting every message.
fn collect(sim: &mut Simulator, ctrl: &mut dyn Controller) -> Vec<RunMessage> {
    let mut out = vec![];
    sim.run_to_end(ctrl, |m| out.push(m.clone()));
    out
}

/// One standing person at a known place, the robot turned a little, nothing else moving.
fn one_person(x: f64, y: f64, yaw_deg: f64) -> Scenario {
    let mut sc = Scenario {
        name: "one".into(),
        duration_s: 0.5,
        waypoint_jitter_m: 0.0,
        ..Default::default()
    };
    sc.robot.x = -1.0;
    sc.robot.y = -0.5;
    sc.robot.yaw_deg = 15.0;
    sc.people.push(PersonConfig {
        name: "obama".into(),
        start: [x, y],
        yaw_deg,
        look_around_deg: 0.0,
        ..Default::default()
    });
    sc.laser.noise_std = 0.0;
    sc.laser.noise_rel = 0.0;
    sc.laser.dropout = 0.0;
    sc
}

/// The last message `pick` selects.
fn last<T>(msgs: &[RunMessage], pick: impl Fn(&RunMessage) -> Option<T>) -> T {
    msgs.iter().rev().find_map(pick).expect("no such message")
}

fn last_depth(msgs: &[RunMessage]) -> idtrack_core::DepthImage {
    last(msgs, |m| match m {
        RunMessage::Sensor(SensorMessage::Depth(d)) => Some(d.clone()),
        _ => None,
    })
}

fn base_point(gt: &GroundTruthFrame, x: f64, y: f64) -> Point2<f64> {
    gt.robot.inverse_transform_point(Point2::new(x, y))
}

#[test]
fn person_appears_at_expected_laser_bearing_and_image_column() {
    let sc = one_person(1.8, 0.6, 180.0);
    let mut sim = Simulator::with_faces(&sc, 3, faces()).unwrap();
    let msgs = collect(&mut sim, &mut Stationary);
    let scan = last(&msgs, |m| match m {
        RunMessage::Sensor(SensorMessage::Scan(s)) => Some(s.clone()),
        _ => None,
    });
    let gt = sim.ground_truth();
    let p = &gt.people[0];
    // Expected bearing of the person in the laser frame (mount: x forward of the base).
    let lm = sim.laser_mount();
    let b = base_point(&gt, p.x, p.y);
    let expected = (b.y - lm.y).atan2(b.x - lm.x);
    let dist = ((b.x - lm.x).powi(2) + (b.y - lm.y).powi(2)).sqrt();
    let (pts, _) = scan.points();
    let near: Vec<f64> = pts
        .iter()
        .filter(|(_, q)| ((q.x - (b.x - lm.x)).powi(2) + (q.y - (b.y - lm.y)).powi(2)).sqrt() < 0.3)
        .map(|(i, _)| scan.angle(*i))
        .collect();
    assert!(near.len() >= 10, "leg returns: {}", near.len());
    let mean = near.iter().sum::<f64>() / near.len() as f64;
    assert!(
        wrap_angle(mean - expected).abs() < 0.01,
        "bearing {mean} vs {expected}"
    );
    // The legs are 2.5-3 m away: the nearest return is a leg surface.
    let rmin = near
        .iter()
        .map(|a| {
            let i = ((a - scan.angle_min as f64) / scan.angle_increment as f64).round() as usize;
            scan.ranges[i] as f64
        })
        .fold(f64::INFINITY, f64::min);
    assert!(rmin > dist - 0.25 && rmin < dist, "{rmin} vs {dist}");

    // Camera: project the torso centre through the mount and the intrinsics.
    let info = sim.camera_info();
    let cam = sim.camera_mount().optical_to_base();
    let torso_z = 0.66 * 1.75;
    let q = cam.inverse_transform_point(&Point3::new(b.x, b.y, torso_z));
    let (u, v) = info.project(&q).unwrap();
    let torso_label = 1 + 1; // person 0, part 1
    let row = v.round() as u32;
    let cols: Vec<u32> = (0..info.width)
        .filter(|&c| sim.camera().label_at(c, row) == torso_label)
        .collect();
    assert!(!cols.is_empty());
    let centre = (cols[0] + cols[cols.len() - 1]) as f64 / 2.0;
    assert!((centre - u).abs() < 2.0, "torso column {centre} vs {u}");
    // Its width is the torso's 0.4 m seen from the front.
    let width = (cols[cols.len() - 1] - cols[0] + 1) as f64;
    let expect_w = info.fx * 0.4 / q.z;
    assert!(
        (width - expect_w).abs() < 0.2 * expect_w,
        "{width} vs {expect_w}"
    );
    // Depth at the torso is the distance to its front surface (0.12 m in front of the centre).
    let d = sim.camera().depth_at(u.round() as u32, row) as f64;
    assert!(
        (d - (q.z - 0.12)).abs() < 0.03,
        "depth {d} vs {}",
        q.z - 0.12
    );
}

fn digest(msgs: &[RunMessage]) -> u64 {
    let mut h = DefaultHasher::new();
    for m in msgs {
        match m {
            RunMessage::Sensor(SensorMessage::Scan(s)) => {
                s.stamp.hash(&mut h);
                for r in &s.ranges {
                    r.to_bits().hash(&mut h);
                }
            }
            RunMessage::Sensor(SensorMessage::Rgb(i)) => {
                i.stamp.hash(&mut h);
                i.data.hash(&mut h);
            }
            RunMessage::Sensor(SensorMessage::Depth(d)) => {
                d.stamp.hash(&mut h);
                match &d.data {
                    DepthData::U16Mm(v) => v.hash(&mut h),
                    DepthData::F32(v) => v.iter().for_each(|x| x.to_bits().hash(&mut h)),
                }
            }
            other => format!("{other:?}").hash(&mut h),
        }
    }
    h.finish()
}

fn small(name: &str, seconds: f64) -> Scenario {
    let mut sc = Scenario::builtin(name).unwrap();
    sc.duration_s = seconds;
    sc.camera.width = 160;
    sc.camera.height = 120;
    sc.camera.rate_hz = 10.0;
    sc
}

#[test]
fn same_seed_same_messages_other_seed_differs() {
    let sc = small("exp3", 4.0);
    let run = |seed| {
        let mut sim = Simulator::with_faces(&sc, seed, faces()).unwrap();
        let mut ctrl = GroundTruthController::for_scenario(&sc);
        digest(&collect(&mut sim, &mut ctrl))
    };
    let a = run(7);
    assert_eq!(a, run(7));
    assert_ne!(a, run(8));
}

#[test]
fn streams_have_own_clocks_and_ground_truth_at_every_stamp() {
    let sc = small("exp2", 3.0);
    let mut sim = Simulator::with_faces(&sc, 1, faces()).unwrap();
    let mut ctrl = Stationary;
    let mut last = idtrack_core::Stamp(i64::MIN);
    let (mut scans, mut rgbs, mut shared) = (vec![], vec![], 0);
    let mut first = true;
    while !sim.is_done() {
        let msgs = sim.step(&mut ctrl);
        if msgs.is_empty() {
            break;
        }
        if first {
            assert!(matches!(
                msgs[0],
                RunMessage::Sensor(SensorMessage::CameraInfo { .. })
            ));
            first = false;
        }
        let stamp = msgs[0].stamp();
        assert!(stamp > last, "stamps strictly increase between steps");
        last = stamp;
        assert!(msgs.iter().all(|m| m.stamp() == stamp));
        let has_gt = msgs
            .iter()
            .any(|m| matches!(m, RunMessage::GroundTruth(g) if g.stamp == stamp));
        assert!(has_gt, "ground truth at {stamp}");
        let s = msgs
            .iter()
            .any(|m| matches!(m, RunMessage::Sensor(SensorMessage::Scan(_))));
        let r = msgs
            .iter()
            .any(|m| matches!(m, RunMessage::Sensor(SensorMessage::Rgb(_))));
        let d = msgs
            .iter()
            .any(|m| matches!(m, RunMessage::Sensor(SensorMessage::Depth(_))));
        assert_eq!(r, d, "depth is aligned with colour");
        if s {
            scans.push(stamp.secs_f64());
        }
        if r {
            rgbs.push(stamp.secs_f64());
        }
        if s && r {
            shared += 1;
        }
    }
    // 12 Hz laser with a 13 ms phase, 10 Hz camera with 4 ms: rates hold, stamps rarely coincide.
    assert_eq!(scans.len(), 36);
    assert_eq!(rgbs.len(), 30);
    assert!((scans[1] - scans[0] - 1.0 / 12.0).abs() < 1e-6);
    assert!((scans[0] - 0.013).abs() < 1e-9);
    assert!(shared <= 1, "{shared}");
}

#[test]
fn every_scenario_runs_to_the_end() {
    for name in Scenario::builtin_names() {
        let mut sc = Scenario::builtin(name).unwrap();
        // Full length, camera ground truth without images (the column pass still runs).
        sc.camera.images = false;
        sc.camera.rate_hz = 10.0;
        sc.laser.rate_hz = 6.0;
        let mut sim = Simulator::with_faces(&sc, 2, faces()).unwrap();
        let mut ctrl = GroundTruthController::for_scenario(&sc);
        let mut last_gt = None;
        let mut gts = 0usize;
        let mut faces_seen = vec![0usize; sc.people.len()];
        let mut target_bearing = vec![];
        let mut target_dist = vec![];
        let n_people = sc.people.len();
        // Per person: since when hidden from the laser, the longest hidden stretch that ended
        // with the person seen again, and (last place, since when there, longest time there).
        let mut hidden_since: Vec<Option<f64>> = vec![None; n_people];
        let mut left_and_came_back = vec![0.0f64; n_people];
        let mut still: Vec<((f64, f64), f64, f64)> =
            vec![((f64::NAN, f64::NAN), 0.0, 0.0); n_people];
        sim.run_to_end(&mut ctrl, |m| {
            if let RunMessage::GroundTruth(g) = m {
                gts += 1;
                let t = g.stamp.secs_f64();
                for (i, p) in g.people.iter().enumerate() {
                    faces_seen[i] += p.face_visible as usize;
                    match (p.visible_to_laser, hidden_since[i]) {
                        (false, None) => hidden_since[i] = Some(t),
                        (true, Some(t0)) => {
                            left_and_came_back[i] = left_and_came_back[i].max(t - t0);
                            hidden_since[i] = None;
                        }
                        _ => {}
                    }
                    let (at, since, longest) = &mut still[i];
                    if (p.x - at.0).hypot(p.y - at.1) > 0.02 || at.0.is_nan() {
                        *at = (p.x, p.y);
                        *since = t;
                    }
                    *longest = longest.max(t - *since);
                    // Nobody walks through walls.
                    assert!(
                        p.x.abs() < sc.room.width / 2.0 && p.y.abs() < sc.room.depth / 2.0,
                        "{name}: {} at {} {}",
                        p.name,
                        p.x,
                        p.y
                    );
                }
                if let Some(t) = sc.target_index() {
                    let b = base_point(g, g.people[t].x, g.people[t].y);
                    target_bearing.push(b.y.atan2(b.x).abs());
                    target_dist.push(b.x.hypot(b.y));
                }
                last_gt = Some(g.clone());
            }
        });
        let last = last_gt.unwrap();
        assert!(sim.is_done());
        assert!(
            (last.stamp.secs_f64() - sc.duration_s).abs() < 0.05,
            "{name}: ended at {}",
            last.stamp
        );
        assert!(
            gts as f64 > sc.duration_s * 50.0,
            "{name}: {gts} ground-truth frames"
        );
        // Faces show up: for most identities, and always for the target.
        let showing = faces_seen.iter().filter(|&&n| n > 0).count();
        assert!(showing >= 2, "{name}: faces seen per person {faces_seen:?}");
        if let Some(t) = sc.target_index() {
            assert!(faces_seen[t] > 0, "{name}: the target never shows a face");
        }
        // Nobody is jammed (behind furniture, in the screen's doorway): nobody stands still much
        // longer than their plan says (waypoint waits, start delay).
        for (i, p) in sc.people.iter().enumerate() {
            if p.waypoints.is_empty() || !p.looped {
                continue; // Standing people (Exp 1) and plans that end.
            }
            let planned = p
                .waypoints
                .iter()
                .map(|w| w.wait)
                .fold(p.start_delay, f64::max);
            assert!(
                still[i].2 < planned + 3.0,
                "{name}: {} stood still {:.1} s at {:?} (plan: at most {planned} s)",
                p.name,
                still[i].2,
                still[i].0
            );
        }
        // Exp 2-5: people leave the robot's view (behind the screen) and come back, as the
        // paper's do; at least two of the three, for more than 6 s at a time. In
        // exp5_target_leaves the target does.
        let leavers: Vec<usize> = (0..n_people)
            .filter(|&i| left_and_came_back[i] > 6.0)
            .collect();
        if ["exp2", "exp3", "exp4", "exp5"].contains(&name) {
            assert!(
                leavers.len() >= 2,
                "{name}: longest hidden-then-seen stretch per person {left_and_came_back:?}"
            );
        }
        if name == "exp5_target_leaves" {
            assert_eq!(
                leavers,
                vec![sc.target_index().unwrap()],
                "{name}: longest hidden-then-seen stretch per person {left_and_came_back:?}"
            );
        }
        let n = target_bearing.len().max(1) as f64;
        match name {
            "exp3" => {
                let mean = target_bearing.iter().sum::<f64>() / n;
                assert!(
                    mean < 0.35,
                    "exp3: robot faces the target, mean |bearing| {mean}"
                );
            }
            "exp5" => {
                let tail = &target_dist[target_dist.len() * 3 / 4..];
                let mean = tail.iter().sum::<f64>() / tail.len() as f64;
                assert!(mean < 2.0, "exp5: robot keeps up with the target: {mean} m");
            }
            _ => {}
        }
    }
}

#[test]
fn laser_returns_lie_on_legs_of_every_visible_person() {
    let mut sc = small("exp2", 20.0);
    sc.camera.enabled = false;
    let mut sim = Simulator::with_faces(&sc, 5, faces()).unwrap();
    let mut ctrl = Stationary;
    let (mut checked, mut invisible) = (0, 0);
    while !sim.is_done() {
        let msgs = sim.step(&mut ctrl);
        let Some(scan) = msgs.iter().find_map(|m| match m {
            RunMessage::Sensor(SensorMessage::Scan(s)) => Some(s),
            _ => None,
        }) else {
            continue;
        };
        let (pts, _) = scan.points();
        let (lpose, _) = {
            let (s, p) = sim.last_scan().unwrap();
            (p, s.stamp)
        };
        let world: Vec<(f64, f64)> = pts
            .iter()
            .map(|(_, q)| {
                let (s, c) = lpose.theta.sin_cos();
                (lpose.x + c * q.x - s * q.y, lpose.y + s * q.x + c * q.y)
            })
            .collect();
        let gt = sim.ground_truth();
        for (i, person) in sim.people().iter().enumerate() {
            let legs = person.legs();
            let on_leg = world.iter().filter(|(x, y)| {
                legs.iter().any(|l| {
                    (((x - l[0]).powi(2) + (y - l[1]).powi(2)).sqrt() - LEG_RADIUS).abs() < 0.05
                })
            });
            if gt.people[i].visible_to_laser {
                assert!(
                    on_leg.count() > 0,
                    "{} visible but no return on a leg",
                    person.cfg.name
                );
                checked += 1;
            } else {
                invisible += 1;
            }
        }
    }
    assert!(checked > 100, "{checked}");
    // People walking behind each other or the furniture are sometimes hidden from the laser.
    assert!(invisible > 0, "someone is occluded at some point");
}

#[test]
fn table_and_chair_legs_give_leg_like_returns() {
    let mut sc = one_person(0.0, -2.5, 0.0);
    sc.tables.push(idtrack_sim::scenario::TableConfig {
        x: 1.5,
        y: 0.5,
        yaw_deg: 0.0,
        width: 1.2,
        depth: 0.7,
        height: 0.74,
        leg_radius: 0.03,
        colour: [1, 2, 3],
    });
    let mut sim = Simulator::with_faces(&sc, 1, faces()).unwrap();
    collect(&mut sim, &mut Stationary);
    let (scan, pose) = sim.last_scan().unwrap();
    let (pts, _) = scan.points();
    let leg = (1.5 - 0.54, 0.5 - 0.29); // the table's near leg
    let hits = pts
        .iter()
        .filter(|(_, q)| {
            let (s, c) = pose.theta.sin_cos();
            let (x, y) = (pose.x + c * q.x - s * q.y, pose.y + s * q.x + c * q.y);
            (((x - leg.0).powi(2) + (y - leg.1).powi(2)).sqrt() - 0.03).abs() < 0.01
        })
        .count();
    assert!(
        hits >= 3,
        "a 6 cm table leg at 2.5 m gives a few returns: {hits}"
    );
}

#[test]
fn faces_pasted_only_when_facing_and_depth_matches_distance() {
    let mut sc = Scenario::builtin("exp2").unwrap();
    sc.duration_s = 25.0;
    sc.camera.rate_hz = 5.0;
    let mut sim = Simulator::with_faces(&sc, 3, faces()).unwrap();
    let mut ctrl = Stationary;
    let info = sim.camera_info();
    let (mut pasted, mut plain, mut depth_checked) = (0, 0, 0);
    while !sim.is_done() {
        let msgs = sim.step(&mut ctrl);
        let Some(rgb) = msgs.iter().find_map(|m| match m {
            RunMessage::Sensor(SensorMessage::Rgb(i)) => Some(i),
            _ => None,
        }) else {
            continue;
        };
        let depth = msgs
            .iter()
            .find_map(|m| match m {
                RunMessage::Sensor(SensorMessage::Depth(d)) => Some(d),
                _ => None,
            })
            .unwrap();
        let gt = sim.ground_truth();
        let cam_pose = {
            let m = sim.camera_mount();
            let r = gt.robot;
            Pose2D::new(
                r.x + m.x * r.theta.cos(),
                r.y + m.x * r.theta.sin(),
                r.theta,
            )
        };
        for (i, p) in gt.people.iter().enumerate() {
            let to_cam = (cam_pose.y - p.y).atan2(cam_pose.x - p.x);
            let rel = wrap_angle(p.head_yaw - to_cam).abs();
            // Chromaticity of this person's (non-dark) head pixels.
            let head_label = 1 + 8 * i as u16 + 4;
            let mut chroma = vec![];
            for v in (0..info.height).step_by(2) {
                for u in (0..info.width).step_by(2) {
                    if sim.camera().label_at(u, v) == head_label {
                        let c = rgb.get(u, v).map(|x| x as f64);
                        let sum = c[0] + c[1] + c[2];
                        if sum > 120.0 {
                            chroma.push([c[0] / sum, c[1] / sum]);
                        }
                    }
                }
            }
            if p.face_visible {
                assert!(
                    rel < 50f64.to_radians() + 1e-9,
                    "face pasted at relative yaw {rel}"
                );
                assert!(sim.face_boxes()[i].is_some());
                pasted += 1;
            } else if chroma.len() > 30 {
                // No photo: every head pixel is the plain hair or skin colour (shaded, noisy).
                let cfg = &sc.people[i];
                let plain_c: Vec<[f64; 2]> = [cfg.hair, cfg.skin]
                    .iter()
                    .map(|c| {
                        let s = c.iter().map(|&x| x as f64).sum::<f64>();
                        [c[0] as f64 / s, c[1] as f64 / s]
                    })
                    .collect();
                let ok = chroma
                    .iter()
                    .filter(|c| {
                        plain_c
                            .iter()
                            .any(|p| (c[0] - p[0]).abs() < 0.04 && (c[1] - p[1]).abs() < 0.04)
                    })
                    .count();
                assert!(
                    ok as f64 >= 0.9 * chroma.len() as f64,
                    "{}: head shows texture without a face ({ok} of {})",
                    p.name,
                    chroma.len()
                );
                plain += 1;
            }
            // Depth at the torso centre is the distance to the torso's front (noise ~ 1 % at 2 m).
            let b = base_point(&gt, p.x, p.y);
            let q = sim
                .camera_mount()
                .optical_to_base()
                .inverse_transform_point(&Point3::new(b.x, b.y, 0.66 * sc.people[i].height));
            if let Some((u, v)) = info.project(&q).filter(|(u, v)| *u >= 2.0 && *v >= 2.0) {
                let (u, v) = (u.round() as u32, v.round() as u32);
                if u < info.width
                    && v < info.height
                    && sim.camera().label_at(u, v) == 1 + 8 * i as u16 + 1
                {
                    // Valid torso pixels only: the stereo shadow of a nearer person may blank some.
                    let torso = 1 + 8 * i as u16 + 1;
                    let mut vals: Vec<f32> = (u.saturating_sub(2)..=(u + 2).min(info.width - 1))
                        .flat_map(|x| (v - 2..=(v + 2).min(info.height - 1)).map(move |y| (x, y)))
                        .filter(|&(x, y)| sim.camera().label_at(x, y) == torso)
                        .filter_map(|(x, y)| depth.metres(x, y))
                        .collect();
                    if vals.len() >= 5 {
                        vals.sort_by(f32::total_cmp);
                        let med = vals[vals.len() / 2] as f64;
                        // Torso front is 0.12-0.2 m in front of the centre depending on yaw.
                        assert!(
                            med > q.z - 0.3 && med < q.z,
                            "{}: depth {med} vs centre {}",
                            p.name,
                            q.z
                        );
                        depth_checked += 1;
                    }
                }
            }
        }
    }
    assert!(
        pasted > 10 && plain > 5 && depth_checked > 50,
        "{pasted} {plain} {depth_checked}"
    );
}

#[test]
fn a_person_without_a_photo_is_an_error_unless_plain_heads_are_asked_for() {
    let sc = small("exp1", 2.0);
    let mut set = FaceSet::embedded().unwrap();
    let who = sc.people[0].name.clone();
    set.faces.retain(|f| f.name != who);
    let err = Simulator::with_faces(&sc, 1, Arc::new(set.clone()))
        .err()
        .expect("a person the camera would show without a face")
        .to_string();
    assert!(
        err.contains(&format!("`{who}`")) && err.contains("--faces-dir"),
        "{err}"
    );
    // Without images nothing is pasted, so nothing is missing.
    let mut blind = sc.clone();
    blind.camera.images = false;
    Simulator::with_faces(&blind, 1, Arc::new(set)).unwrap();
}

#[test]
fn missing_face_photos_give_plain_heads_and_a_count() {
    let sc = small("exp1", 2.0);
    let mut sim = Simulator::with_faces(&sc, 1, Arc::new(FaceSet::plain_heads())).unwrap();
    let msgs = collect(&mut sim, &mut Stationary);
    assert!(msgs
        .iter()
        .any(|m| matches!(m, RunMessage::Sensor(SensorMessage::Rgb(_)))));
    for m in &msgs {
        if let RunMessage::GroundTruth(g) = m {
            assert!(g.people.iter().all(|p| !p.face_visible));
        }
    }
    assert!(sim.stats().faces_missing > 0);
}

#[test]
fn bad_scenario_file_error_names_file_line_and_field() {
    let dir = std::env::temp_dir().join(format!("idtrack-sim-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("broken.toml");
    let mut text = Scenario::builtin_names()
        .first()
        .map(|n| {
            std::fs::read_to_string(
                std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                    .join(format!("scenarios/{n}.toml")),
            )
            .unwrap()
        })
        .unwrap();
    // A typo in the third person's table.
    let pos = text.match_indices("[[person]]").nth(2).unwrap().0;
    text.insert_str(pos + "[[person]]\n".len(), "hieght = 1.8\n");
    std::fs::write(&path, &text).unwrap();
    let line = text[..pos].lines().count() + 2;
    let e = Scenario::from_file(&path).unwrap_err();
    assert_eq!(e.line, line, "{e}");
    assert_eq!(e.field, "person[2].hieght");
    let msg = e.to_string();
    assert!(
        msg.contains("broken.toml") && msg.contains(&format!(":{line}:")),
        "{msg}"
    );
    // Edited in code into something impossible: named too.
    let mut sc = Scenario::builtin("exp2").unwrap();
    sc.camera.rate_hz = 0.0;
    let e = Simulator::new(&sc, 1).err().unwrap().to_string();
    assert!(e.contains("camera.rate_hz"), "{e}");
    std::fs::remove_dir_all(&dir).ok();
}

/// Pixel `(u, v)` at optical depth `z` as a world point, through the camera mount's
/// `optical_to_base()` (the transform the tracker and the face projection use) and the robot pose.
fn pixel_to_world(sim: &Simulator, robot: Pose2D, u: u32, v: u32, z: f64) -> Point3<f64> {
    let info = sim.camera_info();
    let p = Point3::new(
        (u as f64 - info.cx) / info.fx * z,
        (v as f64 - info.cy) / info.fy * z,
        z,
    );
    let b = sim.camera_mount().optical_to_base() * p;
    let w = robot.transform_point(Point2::new(b.x, b.y));
    Point3::new(w.x, w.y, b.z)
}

/// A world point projected into the image through the same transforms, with its optical depth.
fn world_to_pixel(sim: &Simulator, robot: Pose2D, p: Point3<f64>) -> Option<(f64, f64, f64)> {
    let b = robot.inverse_transform_point(Point2::new(p.x, p.y));
    let q = sim
        .camera_mount()
        .optical_to_base()
        .inverse_transform_point(&Point3::new(b.x, b.y, p.z));
    let (u, v) = sim.camera_info().project(&q)?;
    Some((u, v, q.z))
}

#[test]
fn pitched_camera_sees_floor_and_walls_at_the_depth_the_mount_predicts() {
    for pitch in [20.0, -10.0] {
        let mut sc = one_person(1.8, 0.6, 180.0);
        sc.camera.mount.pitch_deg = pitch;
        let mut sim = Simulator::with_faces(&sc, 3, faces()).unwrap();
        let msgs = collect(&mut sim, &mut Stationary);
        let robot = sim.ground_truth().robot;
        let depth = last_depth(&msgs);
        let DepthData::U16Mm(mm) = &depth.data else {
            panic!("depth is u16 mm")
        };
        let info = sim.camera_info();
        // Where the floor appears depends on the pitch: the horizon is at cy - fy tan(pitch).
        let horizon = info.cy - info.fy * pitch.to_radians().tan();
        let (mut floor_px, mut wall_px, mut noisy) = (0, 0, vec![]);
        for u in [30u32, 80, 560, 610] {
            for v in (0..info.height).step_by(7) {
                let z = sim.camera().depth_at(u, v) as f64;
                assert!(z > 0.0, "pitch {pitch}: no depth at ({u}, {v})");
                assert_eq!(sim.camera().label_at(u, v), 0, "({u}, {v}) is not room");
                let p = pixel_to_world(&sim, robot, u, v, z);
                let to_wall = (4.0 - p.x.abs()).min(4.0 - p.y.abs());
                if p.z.abs() < 0.005 {
                    // On the floor: below the horizon only.
                    assert!(v as f64 > horizon, "pitch {pitch}: floor at row {v}");
                    floor_px += 1;
                } else {
                    assert!(
                        to_wall.abs() < 0.02 || (p.z - 2.7).abs() < 0.005,
                        "pitch {pitch}: ({u}, {v}) at {p:?} is neither floor, wall nor ceiling"
                    );
                    wall_px += (to_wall.abs() < 0.02) as u32;
                }
                let d = mm[(v * info.width + u) as usize];
                if d > 0 {
                    noisy.push((d as f64 / 1000.0 - z) / (0.001 + 0.0025 * z * z));
                }
            }
        }
        assert!(
            floor_px > 15 && wall_px > 40,
            "pitch {pitch}: floor {floor_px} wall {wall_px}"
        );
        // The sensor's depth agrees with the geometry within its noise model.
        let n = noisy.len() as f64;
        let mean = noisy.iter().sum::<f64>() / n;
        let sd = (noisy.iter().map(|x| x * x).sum::<f64>() / n).sqrt();
        assert!(n > 200.0 && mean.abs() < 0.3 && sd < 1.5, "{n} {mean} {sd}");
    }
}

#[test]
fn pitched_camera_shows_a_person_where_the_ground_truth_projects() {
    for pitch in [0.0, 15.0, -8.0] {
        let mut sc = one_person(1.8, 0.6, 180.0);
        sc.camera.mount.pitch_deg = pitch;
        let mut sim = Simulator::with_faces(&sc, 3, faces()).unwrap();
        let _ = collect(&mut sim, &mut Stationary);
        assert!((sim.camera_mount().pitch - pitch.to_radians()).abs() < 1e-12);
        let gt = sim.ground_truth();
        let p = &gt.people[0];
        assert!(p.visible_to_camera, "pitch {pitch}");
        // The torso's centre line and the head's centre: (height, label, surface distance from
        // the axis: the torso ellipse's 0.12-0.2 m semi-axes, the head's radius).
        for (z, label, r_lo, r_hi) in [(0.66 * 1.75, 2u16, 0.1, 0.22), (p.z, 5, 0.07, 0.12)] {
            let (u, v, zc) = world_to_pixel(&sim, gt.robot, Point3::new(p.x, p.y, z)).unwrap();
            let (ur, vr) = (u.round() as u32, v.round() as u32);
            assert_eq!(
                sim.camera().label_at(ur, vr),
                label,
                "pitch {pitch}: label at ({u:.1}, {v:.1})"
            );
            let cols: Vec<u32> = (0..sim.camera_info().width)
                .filter(|&c| sim.camera().label_at(c, vr) == label)
                .collect();
            let centre = (cols[0] + cols[cols.len() - 1]) as f64 / 2.0;
            assert!(
                (centre - u).abs() < 2.5,
                "pitch {pitch}: part {label} centred at column {centre}, projects to {u}"
            );
            let d = sim.camera().depth_at(ur, vr) as f64;
            assert!(
                d < zc && d > zc - r_hi - 0.05,
                "pitch {pitch}: depth {d} vs {zc}"
            );
            // Back through the mount, the pixel's depth lands on the part's surface.
            let back = pixel_to_world(&sim, gt.robot, ur, vr, d);
            let r = (back.x - p.x).hypot(back.y - p.y);
            assert!(
                (back.z - z).abs() < 0.03 && r > r_lo && r < r_hi,
                "pitch {pitch}: part {label} pixel back-projects to {back:?}, {r:.3} m off the axis"
            );
        }
    }
}

#[test]
fn pitched_runs_are_deterministic_and_bad_pitch_is_an_error() {
    let mut sc = small("exp2", 1.0);
    sc.camera.mount.pitch_deg = 12.0;
    let run = |sc: &Scenario| {
        digest(&collect(
            &mut Simulator::with_faces(sc, 5, faces()).unwrap(),
            &mut Stationary,
        ))
    };
    assert_eq!(run(&sc), run(&sc));
    let error = |sc: &Scenario| {
        Simulator::with_faces(sc, 5, faces())
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default()
    };
    sc.camera.mount.pitch_deg = 60.0;
    assert!(
        error(&sc).contains("camera.mount.pitch_deg"),
        "{}",
        error(&sc)
    );
    sc.camera.mount.pitch_deg = 0.0;
    sc.laser.mount.pitch_deg = 3.0;
    assert!(
        error(&sc).contains("laser.mount.pitch_deg"),
        "{}",
        error(&sc)
    );
}

#[test]
fn depth_upper_body_detector_finds_the_person_with_a_pitched_camera() {
    // The tracker's detector unprojects depth through `optical_to_base()`: with the mount's pitch
    // rendered, it must find the person where the ground truth is, level or tilted.
    let det = idtrack_track::UpperBodyDetector::new(Default::default());
    for pitch in [0.0, 15.0] {
        let mut sc = one_person(1.8, 0.6, 180.0);
        sc.camera.mount.pitch_deg = pitch;
        let mut sim = Simulator::with_faces(&sc, 3, faces()).unwrap();
        let msgs = collect(&mut sim, &mut Stationary);
        let depth = last_depth(&msgs);
        let gt = sim.ground_truth();
        let b = base_point(&gt, gt.people[0].x, gt.people[0].y);
        let found = det
            .detect(&depth, &sim.camera_info(), &sim.camera_mount(), "sim")
            .unwrap();
        let best = found
            .iter()
            .map(|d| ((d.x - b.x).hypot(d.y - b.y), d.z))
            .min_by(|a, b| a.0.total_cmp(&b.0));
        let Some((off, z)) = best else {
            panic!(
                "pitch {pitch}: no upper body found in {} detections",
                found.len()
            )
        };
        assert!(
            off < 0.25,
            "pitch {pitch}: nearest detection {off:.2} m off"
        );
        assert!(
            (z - gt.people[0].z).abs() < 0.25,
            "pitch {pitch}: head at {z:.2} m vs {:.2}",
            gt.people[0].z
        );
    }
}

#[test]
fn depth_upper_body_detector_ignores_a_pillar_cut_off_by_the_image_top() {
    // A pillar 0.8 m in front of the camera leaves the image at about 1.5 m: a "top" in the head
    // corridor that is only the image's edge. In exp4 a robot following people to the screened
    // corner stood in front of the pillar there, following this ghost, for the last 20 s. The
    // person 3 m away is still found.
    let det = idtrack_track::UpperBodyDetector::new(Default::default());
    let mut sc = one_person(2.0, 0.6, 200.0);
    let yaw = sc.robot.yaw_deg.to_radians();
    let (px, py) = (
        sc.robot.x + 0.8 * yaw.cos() - 0.45 * yaw.sin(),
        sc.robot.y + 0.8 * yaw.sin() + 0.45 * yaw.cos(),
    );
    sc.pillars.push(idtrack_sim::scenario::CylinderConfig {
        x: px,
        y: py,
        radius: 0.15,
        height: 2.7,
        colour: [170, 170, 170],
    });
    let mut sim = Simulator::with_faces(&sc, 3, faces()).unwrap();
    let msgs = collect(&mut sim, &mut Stationary);
    let depth = last_depth(&msgs);
    let gt = sim.ground_truth();
    let found = det
        .detect(&depth, &sim.camera_info(), &sim.camera_mount(), "sim")
        .unwrap();
    let near = |x: f64, y: f64, r: f64| {
        let b = base_point(&gt, x, y);
        found.iter().any(|d| (d.x - b.x).hypot(d.y - b.y) < r)
    };
    assert!(!near(px, py, 0.4), "pillar taken for a person: {found:?}");
    assert!(
        near(gt.people[0].x, gt.people[0].y, 0.25),
        "person missed: {found:?}"
    );
}
