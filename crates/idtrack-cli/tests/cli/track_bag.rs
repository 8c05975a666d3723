//! `idtrack track-bag` and `idtrack legs eval` on the real leg_tracker bags.

use crate::common::{failed, idtrack, succeeded};

#[test]
fn track_bag_on_the_leg_tracker_demo() {
    let bag = idtrack_testdata::data_file("leg_tracker/demo_stationary_simple_environment.bag");
    let dir = std::env::temp_dir().join(format!("idtrack-track-bag-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let csv = dir.join("tracks.csv");
    let png = dir.join("tracks.png");
    let out = idtrack()
        .args([
            "track-bag",
            bag.to_str().unwrap(),
            "--scan-topic",
            "/scan",
            "--out",
        ])
        .arg(&csv)
        .arg("--png")
        .arg(&png)
        .output()
        .unwrap();
    succeeded(out, "track-bag on the demo bag");
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some("stamp_ns,scan_index,track_id,x,y,z,occluded")
    );
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse::<f64>().unwrap()).collect())
        .collect();
    assert!(rows.len() > 500, "only {} track rows", rows.len());
    let scans: std::collections::BTreeSet<i64> = rows.iter().map(|r| r[1] as i64).collect();
    // People walk in front of the robot for most of the bag (1265 scans).
    assert!(scans.len() > 600, "tracks in only {} scans", scans.len());
    let ids: std::collections::BTreeSet<i64> = rows.iter().map(|r| r[2] as i64).collect();
    assert!(ids.len() >= 2 && ids.len() <= 40, "{} track ids", ids.len());
    for r in &rows {
        // A 180 degree scanner looking along +x, range 5.6 m: tracks are in front, within range
        // (plus what an occluded track may coast).
        assert!(r[3] > -1.0 && r[3] < 8.0 && r[4].abs() < 8.0, "{r:?}");
        assert!(r[6] == 0.0 || r[6] == 1.0);
    }
    // At most a handful of people at once.
    let mut per_scan = std::collections::BTreeMap::<i64, usize>::new();
    for r in &rows {
        *per_scan.entry(r[1] as i64).or_default() += 1;
    }
    assert!(per_scan.values().all(|&n| n <= 8));
    let png_bytes = std::fs::read(&png).unwrap();
    assert_eq!(&png_bytes[1..4], b"PNG");
    // A missing topic names the topics there are.
    let out = idtrack()
        .args([
            "track-bag",
            bag.to_str().unwrap(),
            "--scan-topic",
            "/nope",
            "--out",
        ])
        .arg(dir.join("x.csv"))
        .output()
        .unwrap();
    let err = failed(out);
    assert!(err.contains("/nope") && err.contains("/scan"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn committed_leg_model_on_held_out_real_data() {
    let dir = idtrack_testdata::data_file("leg_tracker");
    let out = idtrack()
        .args(["legs", "eval", "--data"])
        .arg(&dir)
        .output()
        .unwrap();
    let out = succeeded(out, "legs eval");
    let s = String::from_utf8_lossy(&out.stdout);
    let line = s
        .lines()
        .find(|l| l.starts_with("held-out"))
        .expect("scores printed");
    let num = |key: &str| -> f64 {
        let i = line.find(key).unwrap() + key.len();
        line[i..]
            .split_whitespace()
            .next()
            .unwrap()
            .trim_end_matches(';')
            .parse()
            .unwrap()
    };
    let recall = num("recall ");
    assert!(recall >= 0.85, "{line}");
    // The last F1 on the line is the balanced one (measured 0.916 at the tracker's threshold).
    let bf1: f64 = line.rsplit("F1 ").next().unwrap().trim().parse().unwrap();
    assert!(bf1 >= 0.90, "{line}");
}

/// The scan cropped to `[-half_fov, half_fov]` (radians) and every `step`-th beam kept, optionally
/// reversed (a scanner mounted upside down reports negative increments): what a 270 deg or a
/// narrow scanner of another resolution would see of the same scene.
fn crop(
    scan: &idtrack_core::LaserScan,
    half_fov: f64,
    step: usize,
    reverse: bool,
) -> idtrack_core::LaserScan {
    let mut s = scan.clone();
    let idx: Vec<usize> = (0..scan.ranges.len())
        .filter(|&i| {
            let a = scan.angle_min as f64 + i as f64 * scan.angle_increment as f64;
            a.abs() <= half_fov
        })
        .step_by(step)
        .collect();
    let a0 = scan.angle_min as f64 + idx[0] as f64 * scan.angle_increment as f64;
    s.angle_min = a0 as f32;
    s.angle_increment = scan.angle_increment * step as f32;
    s.ranges = idx.iter().map(|&i| scan.ranges[i]).collect();
    s.intensities = if scan.intensities.is_empty() {
        vec![]
    } else {
        idx.iter().map(|&i| scan.intensities[i]).collect()
    };
    if reverse {
        s.angle_min = (a0 + (idx.len() - 1) as f64 * s.angle_increment as f64) as f32;
        s.angle_increment = -s.angle_increment;
        s.ranges.reverse();
        s.intensities.reverse();
    }
    s
}

/// A simulated run (Exp 3: the robot turns on the spot while three people walk, among chairs,
/// tables, bins and a pillar) recorded as MCAP with scans of several fields of view and
/// resolutions; `track-bag` must find the people each scanner can see, using the run's odometry.
#[test]
fn track_bag_on_mcap_runs_of_any_field_of_view() {
    use idtrack_core::{RunMessage, SensorMessage};
    let mut sc = idtrack_sim::Scenario::builtin("exp3").unwrap();
    sc.camera.enabled = false;
    let mut sim = idtrack_sim::Simulator::new(&sc, 3).unwrap();
    let mut ctrl = idtrack_sim::GroundTruthController::for_scenario(&sc);
    let mount = sim.laser_mount();
    let mut msgs = Vec::new();
    while !sim.is_done() && sim.time() < 15.0 {
        msgs.extend(sim.step(&mut ctrl));
    }
    let dir = std::env::temp_dir().join(format!("idtrack-track-mcap-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let variants: [(&str, f64, usize, bool); 4] = [
        ("360deg_1600", 4.0, 1, false),
        ("270deg_1200", 135f64.to_radians(), 1, false),
        ("90deg_200_reversed", 45f64.to_radians(), 2, true),
        ("180deg_200", 90f64.to_radians(), 4, false),
    ];
    for (name, half, step, rev) in variants {
        let path = dir.join(format!("{name}.mcap"));
        let mut w = idtrack_io::RunWriter::create(&path).unwrap();
        let mut gt_at = std::collections::BTreeMap::new();
        for m in &msgs {
            match m {
                RunMessage::Sensor(SensorMessage::Scan(s)) => w
                    .write(&SensorMessage::Scan(crop(s, half, step, rev)).into())
                    .unwrap(),
                RunMessage::GroundTruth(g) => {
                    gt_at.insert(g.stamp.nanos(), g.clone());
                    w.write(m).unwrap();
                }
                other => w.write(other).unwrap(),
            }
        }
        w.finish().unwrap();
        let csv = dir.join(format!("{name}.csv"));
        let out = idtrack()
            .args(["track-bag"])
            .arg(&path)
            .args([
                "--scan-topic",
                "/scan",
                "--laser-mount",
                "0.12,0,0.25,0,0",
                "--out",
            ])
            .arg(&csv)
            .output()
            .unwrap();
        let out = succeeded(out, &format!("track-bag on {name}"));
        assert!(String::from_utf8_lossy(&out.stderr).contains("odometry"));
        let text = std::fs::read_to_string(&csv).unwrap();
        let mut by_stamp = std::collections::BTreeMap::<i64, Vec<(f64, f64)>>::new();
        for l in text.lines().skip(1) {
            let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            by_stamp.entry(v[0] as i64).or_default().push((v[3], v[4]));
        }
        // People in the laser frame, visible to the full scanner and inside this one's view.
        let (mut seen, mut found, mut rows, mut false_rows) = (0, 0, 0, 0);
        let mut err_sum = 0.0;
        for (stamp, g) in &gt_at {
            if !msgs
                .iter()
                .any(|m| matches!(m, RunMessage::Sensor(SensorMessage::Scan(s)) if s.stamp.nanos() == *stamp))
            {
                continue;
            }
            let people: Vec<(f64, f64, bool)> = g
                .people
                .iter()
                .map(|p| {
                    let b = g
                        .robot
                        .inverse_transform_point(nalgebra::Point2::new(p.x, p.y));
                    let l = idtrack_track::legs::base_to_laser(&mount, b.x, b.y);
                    let inside = l.y.atan2(l.x).abs() < half - 0.1 && l.x.hypot(l.y) < 7.0;
                    (l.x, l.y, p.visible_to_laser && inside)
                })
                .collect();
            let tracks = by_stamp.get(stamp).cloned().unwrap_or_default();
            if g.stamp.secs_f64() > 2.0 {
                for &(x, y, vis) in &people {
                    if vis {
                        seen += 1;
                        let d = tracks
                            .iter()
                            .map(|t| (t.0 - x).hypot(t.1 - y))
                            .fold(f64::INFINITY, f64::min);
                        if d < 0.5 {
                            found += 1;
                            err_sum += d;
                        }
                    }
                }
            }
            for t in &tracks {
                rows += 1;
                false_rows += people.iter().all(|p| (t.0 - p.0).hypot(t.1 - p.1) > 0.75) as usize;
            }
        }
        assert!(seen > 100, "{name}: only {seen} visible person-frames");
        let recall = found as f64 / seen as f64;
        let false_frac = false_rows as f64 / rows.max(1) as f64;
        let err = err_sum / found.max(1) as f64;
        eprintln!(
            "{name}: recall {recall:.3} ({found}/{seen}), mean error {err:.3} m, false rows \
             {false_rows}/{rows}"
        );
        assert!(recall > 0.85, "{name}: recall {recall:.3} ({found}/{seen})");
        // Measured (deterministic: seed 3): 0-6.7 % of the rows with the run's odometry (the
        // rest is the flickering bins and pillar, see docs/tracker.md), 10.3 % with `--no-odom`.
        assert!(
            false_frac < 0.1,
            "{name}: {false_rows} of {rows} track rows are on no person"
        );
    }
    // An MCAP without the scan topic names the topics it has.
    let out = idtrack()
        .arg("track-bag")
        .arg(dir.join("360deg_1600.mcap"))
        .args(["--scan-topic", "/front_scan", "--out"])
        .arg(dir.join("x.csv"))
        .output()
        .unwrap();
    let err = failed(out);
    assert!(
        err.contains("/front_scan") && err.contains("/scan"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// `track-bag --config` reads the same pipeline file as `identify`: its `[tracker]` section sets
/// what the flags set (to the byte), and a misspelt field or a bad value stops the run, naming
/// the file and the field, before any output is written.
#[test]
fn track_bag_config_is_the_pipeline_file() {
    let bag = idtrack_testdata::data_file("leg_tracker/demo_stationary_simple_environment.bag");
    let dir = std::env::temp_dir().join(format!("idtrack-track-bag-cfg-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let run = |name: &str, args: &[&str]| {
        let out = dir.join(name);
        let o = idtrack()
            .arg("track-bag")
            .arg(&bag)
            .args(args)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        (o, out)
    };
    let cfg = dir.join("greedy.toml");
    std::fs::write(&cfg, "[tracker.association]\nmethod = \"greedy\"\n").unwrap();
    let (o, file_csv) = run("file.csv", &["--config", cfg.to_str().unwrap()]);
    succeeded(o, "track-bag --config");
    let (o, flag_csv) = run("flag.csv", &["--association", "greedy"]);
    succeeded(o, "track-bag --association greedy");
    let (o, default_csv) = run("default.csv", &[]);
    succeeded(o, "track-bag");
    let read = |p: &std::path::Path| std::fs::read_to_string(p).unwrap();
    assert!(
        read(&file_csv) == read(&flag_csv),
        "--config and the flag differ"
    );
    // A lifecycle knob (no flag has it) reaches the tracker: tracks confirm later, fewer rows.
    let slow = dir.join("slow.toml");
    std::fs::write(
        &slow,
        "[tracker.lifecycle]\nconfirm_hits = 5\nconfirm_window_s = 0.375\n",
    )
    .unwrap();
    let (o, slow_csv) = run("slow.csv", &["--config", slow.to_str().unwrap()]);
    succeeded(o, "track-bag --config slow.toml");
    let (n_slow, n_default) = (
        read(&slow_csv).lines().count(),
        read(&default_csv).lines().count(),
    );
    assert!(
        n_slow < n_default,
        "{n_slow} rows with confirm_hits 5, {n_default} by default"
    );
    for (name, text, field) in [
        (
            "typo.toml",
            "[tracker.lifecycle]\nconfirm_hitz = 2\n",
            "confirm_hitz",
        ),
        (
            "bad.toml",
            "[tracker.lifecycle]\nconfirm_hits = 0\n",
            "confirm_hits",
        ),
        (
            "frames.toml",
            "[tracker.lifecycle]\nmax_occluded_frames = 20\n",
            "tracker.lifecycle.max_occluded_s",
        ),
    ] {
        let f = dir.join(name);
        std::fs::write(&f, text).unwrap();
        let (o, out) = run(&format!("{name}.csv"), &["--config", f.to_str().unwrap()]);
        let err = failed(o);
        assert!(err.contains(name) && err.contains(field), "{name}: {err}");
        assert!(!out.exists(), "{name}: output written");
    }
}

/// An output that names an input is refused before anything is written: the recording survives.
#[test]
fn outputs_never_overwrite_the_recording() {
    let src = idtrack_testdata::data_file("leg_tracker/demo_stationary_simple_environment.bag");
    let dir = std::env::temp_dir().join(format!("idtrack-track-bag-self-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bag = dir.join("x.bag");
    std::fs::copy(&src, &bag).unwrap();
    let before = std::fs::read(&bag).unwrap();
    let csv = dir.join("t.csv");
    for (flag, out) in [("--out", &bag), ("--png", &bag)] {
        let mut c = idtrack();
        c.arg("track-bag").arg(&bag);
        if flag == "--png" {
            c.arg("--out").arg(&csv);
        }
        // The same file by another spelling of its path.
        let other = dir.join(".").join("x.bag");
        let out = if flag == "--png" { out.clone() } else { other };
        let err = failed(c.arg(flag).arg(&out).output().unwrap());
        assert!(err.contains(flag) && err.contains("input"), "{flag}: {err}");
    }
    assert!(std::fs::read(&bag).unwrap() == before, "the bag changed");
    assert!(!csv.exists());
}

/// A recording whose scan topic holds no scan is an error, and no CSV is left behind.
#[test]
fn a_recording_without_scans_is_an_error_and_writes_nothing() {
    let dir = std::env::temp_dir().join(format!("idtrack-track-bag-empty-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let run = dir.join("no_scans.mcap");
    let mut w = idtrack_io::RunWriter::create(&run).unwrap();
    w.write(&idtrack_core::RunMessage::Command {
        stamp: idtrack_core::Stamp::ZERO,
        twist: idtrack_core::Twist::ZERO,
    })
    .unwrap();
    w.finish().unwrap();
    let csv = dir.join("t.csv");
    let err = failed(
        idtrack()
            .arg("track-bag")
            .arg(&run)
            .arg("--out")
            .arg(&csv)
            .output()
            .unwrap(),
    );
    assert!(
        err.contains("no_scans.mcap") && err.contains("no laser scans"),
        "{err}"
    );
    assert!(!csv.exists());
}
