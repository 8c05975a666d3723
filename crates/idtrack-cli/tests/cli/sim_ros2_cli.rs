//! `idtrack sim --ros2` as a ROS 2 peer: a Cyclone DDS peer (scripts/ros2_sim_peer.py) drives its
//! robot on `/cmd_vel` and reads `/odom`, `/scan`, `/clock` and `/tf_static`; and the closed loop,
//! `sim --ros2` and `idtrack node` following in separate processes over DDS, against the same
//! scenario and seed run in one process.

use crate::common::{idtrack, succeeded};
use crate::node_cli::cyclonedds_python;
use idtrack_core::{ControlInput, Controller, GroundTruthFrame, RunMessage, Twist};
use idtrack_fusion::FollowMode;
use idtrack_pipeline::{FollowSettings, Pipeline, PipelineConfig};
use serde_json::Value;
use std::path::Path;
use std::process::{Command, Stdio};

fn domain(salt: u32) -> u32 {
    10 + (std::process::id() + salt) % 200
}

#[test]
fn sim_ros2_moves_its_robot_as_a_cyclone_dds_peer_commands_and_stops_when_commands_stop() {
    let Some(python) = cyclonedds_python() else {
        return;
    };
    let dir = std::env::temp_dir().join(format!("idtrack-sim-ros2-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let d = domain(31);
    let sim = idtrack()
        .args([
            "sim",
            "--ros2",
            "--scenario",
            "exp1",
            "--seed",
            "1",
            "--no-camera",
        ])
        .args(["--duration", "30", "--warmup-s", "0"])
        .env("ROS_DOMAIN_ID", d.to_string())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let out = dir.join("peer.json");
    // Backwards, away from the people of exp1 in front, turning left.
    let (v, w, drive_s) = (-0.2, 0.2, 3.0);
    let peer = Command::new(&python)
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scripts/ros2_sim_peer.py"))
        .args(["--domain", &d.to_string(), "--linear", &v.to_string()])
        .args([
            "--angular",
            &w.to_string(),
            "--drive-s",
            &drive_s.to_string(),
        ])
        .args(["--watch-s", "2", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let mut sim = sim;
    let _ = sim.kill();
    let sim_out = sim.wait_with_output().unwrap();
    let peer = succeeded(peer, "the Cyclone DDS sim peer");
    eprintln!(
        "{}{}",
        String::from_utf8_lossy(&peer.stdout),
        String::from_utf8_lossy(&sim_out.stderr)
    );
    let r: Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    let mounts: Vec<(String, String)> = r["tf_static"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| (m[0].as_str().unwrap().into(), m[1].as_str().unwrap().into()))
        .collect();
    for child in ["laser", "camera_color_optical_frame"] {
        assert!(
            mounts.contains(&("base_link".into(), child.into())),
            "{mounts:?}"
        );
    }
    assert_eq!(r["scan_frame"], "laser");
    let clock = r["clock"].as_array().unwrap();
    assert!(
        clock[1].as_f64().unwrap() > clock[0].as_f64().unwrap() + 4.0,
        "{clock:?}"
    );
    let odom: Vec<[f64; 6]> = r["odom"]
        .as_array()
        .unwrap()
        .iter()
        .map(|o| std::array::from_fn(|i| o[i].as_f64().unwrap()))
        .collect();
    let (t0, t1) = (
        r["drive_start_sim_s"].as_f64().unwrap(),
        r["drive_end_sim_s"].as_f64().unwrap(),
    );
    assert!(t1 - t0 > drive_s - 0.5, "drove {t0}..{t1} s of sim time");
    let at = |t: f64| *odom.iter().rfind(|o| o[0] <= t).expect("odometry by then");
    // Still before the first command, moving at the commanded speed while commanded (after a
    // moment to accelerate), still again once the commands stop for the base's timeout.
    let before = at(t0);
    assert!(odom
        .iter()
        .filter(|o| o[0] <= t0)
        .all(|o| (o[1], o[2]) == (before[1], before[2])));
    let driving: Vec<&[f64; 6]> = odom
        .iter()
        .filter(|o| o[0] > t0 + 0.5 && o[0] <= t1)
        .collect();
    assert!(
        driving.len() > 20,
        "{} odometry messages while driving",
        driving.len()
    );
    let mean = |i: usize| driving.iter().map(|o| o[i]).sum::<f64>() / driving.len() as f64;
    assert!((mean(4) - v).abs() < 0.05, "linear {} for {v}", mean(4));
    assert!((mean(5) - w).abs() < 0.05, "angular {} for {w}", mean(5));
    let end = at(t1);
    let moved = (end[1] - before[1]).hypot(end[2] - before[2]);
    let want = v.abs() * (t1 - t0);
    assert!(
        (moved - want).abs() < 0.25 * want,
        "moved {moved:.3} m, commanded {want:.3} m"
    );
    let timeout = idtrack_sim_ros2::CMD_VEL_TIMEOUT_S;
    let stopped: Vec<&[f64; 6]> = odom.iter().filter(|o| o[0] > t1 + timeout + 0.2).collect();
    assert!(
        stopped.len() > 20,
        "{} odometry messages after",
        stopped.len()
    );
    let rest = stopped[0];
    for o in &stopped {
        assert_eq!((o[4], o[5]), (0.0, 0.0), "still moving at {} s", o[0]);
        assert_eq!((o[1], o[2], o[3]), (rest[1], rest[2], rest[3]));
    }
    eprintln!(
        "sim --ros2: moved {moved:.3} m in {:.2} s of commands (commanded {want:.3} m), \
         stopped after the {timeout} s timeout",
        t1 - t0
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Whom the closed-loop test follows. Laser only, the node names nobody, so it follows the
/// closest person (the target stands closest at the start of Exp 5). With faces in the node, set
/// this to `FollowMode::FollowTarget("obama".into())` (and the node's `follow.mode: target`,
/// `follow.target: obama`, camera on).
fn closed_loop_mode() -> FollowMode {
    FollowMode::FollowClosest
}

/// The node's parameter file for [`closed_loop_mode`].
fn node_params(mode: &FollowMode) -> String {
    let s = FollowSettings::with_mode(mode);
    let kind = serde_json::to_value(s.mode).unwrap();
    let target = s
        .target
        .map(|t| format!("      target: {t}\n"))
        .unwrap_or_default();
    format!(
        "idtrack:\n  ros__parameters:\n    follow:\n      mode: {}\n{target}",
        kind.as_str().unwrap()
    )
}

/// The in-process run: the same pipeline following, called by the simulator at every message.
struct InProcess(Pipeline);

impl Controller for InProcess {
    fn on_message(&mut self, input: &ControlInput<'_>) -> Option<Twist> {
        self.0.on_message(input.message).map(|c| c.twist)
    }
}

/// Distance from the robot to the target (or, following the closest, to the closest person)
/// at each ground-truth frame: (time, distance).
fn distances(gt: &[GroundTruthFrame], target: &str, mode: &FollowMode) -> Vec<(f64, f64)> {
    gt.iter()
        .map(|g| {
            let people = g.people_in_base();
            let d = people
                .iter()
                .filter(|p| matches!(mode, FollowMode::FollowClosest) || p.1 == target)
                .map(|p| p.2.hypot(p.3))
                .fold(f64::INFINITY, f64::min);
            (g.stamp.secs_f64(), d)
        })
        .collect()
}

fn summary(d: &[(f64, f64)], from: f64) -> (f64, f64) {
    let tail: Vec<f64> = d.iter().filter(|x| x.0 >= from).map(|x| x.1).collect();
    let mean = tail.iter().sum::<f64>() / tail.len().max(1) as f64;
    (mean, tail.iter().cloned().fold(0.0, f64::max))
}

#[test]
fn closed_loop_exp5_over_dds_follows_like_the_in_process_run() {
    let Some(_python) = cyclonedds_python() else {
        return;
    };
    const SECONDS: f64 = 20.0;
    const SEED: u64 = 1;
    let mode = closed_loop_mode();
    let dir = std::env::temp_dir().join(format!("idtrack-closed-loop-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let params = dir.join("params.yaml");
    std::fs::write(&params, node_params(&mode)).unwrap();
    let d = domain(53);
    let node = idtrack()
        .arg("node")
        .arg("--params")
        .arg(&params)
        .args(["--timeout-s", "90"])
        .env("ROS_DOMAIN_ID", d.to_string())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let rec = dir.join("rec");
    let sim = idtrack()
        .args([
            "sim",
            "--ros2",
            "--scenario",
            "exp5",
            "--no-camera",
            "--warmup-s",
            "3",
        ])
        .args([
            "--seed",
            &SEED.to_string(),
            "--duration",
            &SECONDS.to_string(),
        ])
        .arg("--record")
        .arg(&rec)
        .env("ROS_DOMAIN_ID", d.to_string())
        .output()
        .unwrap();
    let mut node = node;
    let _ = node.kill();
    let node_out = node.wait_with_output().unwrap();
    let sim = succeeded(sim, "idtrack sim --ros2");
    let sim_text = String::from_utf8_lossy(&sim.stdout).into_owned();
    eprintln!("{sim_text}{}", String::from_utf8_lossy(&node_out.stderr));
    assert!(sim_text.contains(" 0 refused"), "{sim_text}");

    let run = idtrack_io::RunReader::read_all(rec.join("run.mcap")).unwrap();
    let gt: Vec<GroundTruthFrame> = run
        .iter()
        .filter_map(|m| match m {
            RunMessage::GroundTruth(g) => Some(g.clone()),
            _ => None,
        })
        .collect();
    assert!(gt.last().unwrap().stamp.secs_f64() > SECONDS - 0.5);
    let commands = run
        .iter()
        .filter(|m| matches!(m, RunMessage::Command { .. }))
        .count();
    assert!(commands > 10, "{commands} commands recorded");

    // The same scenario and seed in one process, the pipeline driving.
    let mut sc = idtrack_sim::Scenario::builtin("exp5").unwrap();
    sc.duration_s = SECONDS;
    sc.camera.enabled = false;
    let target = sc.target.clone().unwrap();
    let mut sim = idtrack_sim::Simulator::new(&sc, SEED).unwrap();
    let mut cfg = PipelineConfig {
        follow: FollowSettings::with_mode(&mode),
        ..Default::default()
    };
    cfg.mounts.laser = sim.laser_mount();
    let mut ctrl = InProcess(Pipeline::new(&cfg).unwrap());
    let mut gt_local = Vec::new();
    sim.run_to_end(&mut ctrl, |m| {
        if let RunMessage::GroundTruth(g) = m {
            gt_local.push(g.clone());
        }
    });

    let mut watch_dds = idtrack_experiments::runner::EndWatch::new(mode.clone());
    gt.iter().for_each(|g| watch_dds.update(g));
    let mut watch_local = idtrack_experiments::runner::EndWatch::new(mode.clone());
    gt_local.iter().for_each(|g| watch_local.update(g));
    let (dds, local) = (
        distances(&gt, &target, &mode),
        distances(&gt_local, &target, &mode),
    );
    let start = gt[0].stamp.secs_f64();
    let robot_moved = (gt.last().unwrap().robot.x - gt[0].robot.x)
        .hypot(gt.last().unwrap().robot.y - gt[0].robot.y);
    let (half, end) = (SECONDS / 2.0, dds.last().unwrap().1);
    let (dds_mean, dds_max) = summary(&dds, half);
    let (local_mean, local_max) = summary(&local, half);
    let target_dds = distances(&gt, &target, &FollowMode::FollowTarget(target.clone()));
    let (dds_target_mean, _) = summary(&target_dds, half);
    eprintln!(
        "closed loop exp5 seed {SEED}, {SECONDS} s, {mode:?}: over DDS the robot moved \
         {robot_moved:.2} m, distance over the second half mean {dds_mean:.2} m max {dds_max:.2} m \
         (to {target}: mean {dds_target_mean:.2} m), end {end:.2} m, following at end {}; in \
         process mean {local_mean:.2} m max {local_max:.2} m, end {:.2} m, following at end {} \
         (first stamp {start:.2} s)",
        watch_dds.following_at_end(),
        local.last().unwrap().1,
        watch_local.following_at_end(),
    );
    assert!(watch_local.following_at_end(), "the in-process run follows");
    assert!(
        robot_moved > 1.0,
        "the robot followed: moved {robot_moved:.2} m"
    );
    assert!(
        watch_dds.following_at_end(),
        "over DDS the robot follows to the end"
    );
    // The same controller, delayed by DDS and the wall clock: distances like the in-process run.
    assert!(
        (dds_mean - local_mean).abs() < 0.5,
        "mean distance {dds_mean:.2} m over DDS, {local_mean:.2} m in process"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
