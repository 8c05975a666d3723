//! A moving robot's recording exported the way a real robot records it (ROS1 bag and rosbag2
//! MCAP with `/scan`, `/odom`, `/tf`, `/tf_static`): `track-bag` must give the same tracks from
//! odometry (`--odom-topic`) and from the transform tree (`--fixed-frame odom`), with the laser
//! mount taken from `/tf_static`, as from the idtrack run itself.

use crate::common::{failed, idtrack, succeeded};
use std::path::{Path, PathBuf};

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("idtrack-moving-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// `track-bag` rows as (stamp, id, x, y); stderr too.
fn track_bag(input: &Path, args: &[&str], out: &Path) -> (Vec<(i64, u64, f64, f64)>, String) {
    let o = succeeded(
        idtrack()
            .arg("track-bag")
            .arg(input)
            .args(args)
            .arg("--out")
            .arg(out)
            .output()
            .unwrap(),
        &format!("track-bag {} {args:?}", input.display()),
    );
    let rows = std::fs::read_to_string(out)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| {
            let v: Vec<&str> = l.split(',').collect();
            (
                v[0].parse().unwrap(),
                v[2].parse().unwrap(),
                v[3].parse().unwrap(),
                v[4].parse().unwrap(),
            )
        })
        .collect();
    (rows, String::from_utf8_lossy(&o.stderr).into_owned())
}

fn same(a: &[(i64, u64, f64, f64)], b: &[(i64, u64, f64, f64)], what: &str) {
    assert_eq!(a.len(), b.len(), "{what}: row counts differ");
    for (x, y) in a.iter().zip(b) {
        assert_eq!((x.0, x.1), (y.0, y.1), "{what}");
        assert!(
            (x.2 - y.2).abs() <= 2e-4 && (x.3 - y.3).abs() <= 2e-4,
            "{what}: {x:?} vs {y:?}"
        );
    }
}

#[test]
fn exported_bags_track_like_the_run_from_odometry_and_from_tf() {
    let d = dir("export");
    let run = d.join("run.mcap");
    // Exp 4: the robot follows the closest person round the room (it drives and turns).
    succeeded(
        idtrack()
            .args([
                "sim",
                "--scenario",
                "exp4",
                "--seed",
                "2",
                "--duration",
                "20",
            ])
            .args(["--no-camera", "--quiet", "--out"])
            .arg(&run)
            .output()
            .unwrap(),
        "sim",
    );
    let (bag, mcap) = (d.join("run.bag"), d.join("run_ros2.mcap"));
    crate::common::export(&run, &bag, &mcap);
    // The run itself, its odometry and the simulator's mount given by hand.
    let (want, _) = track_bag(
        &run,
        &["--laser-mount", "0.12,0,0.25,0,0"],
        &d.join("run.csv"),
    );
    assert!(want.len() > 200, "{} rows", want.len());
    for (input, name) in [(&bag, "bag"), (&mcap, "ros2 mcap")] {
        let (odom, err) = track_bag(input, &["--odom-topic", "/odom"], &d.join("odom.csv"));
        assert!(err.contains("laser mount from the transform tree"), "{err}");
        same(&want, &odom, &format!("{name} --odom-topic"));
        let (tf, err) = track_bag(input, &["--fixed-frame", "odom"], &d.join("tf.csv"));
        assert!(err.contains("0 base-pose lookups failed"), "{err}");
        same(&want, &tf, &format!("{name} --fixed-frame odom"));
        // In the fixed frame the output is the laser-frame output moved by the robot's pose:
        // people are where they are in the room, whatever the robot did.
        let (fixed, _) = track_bag(
            input,
            &["--fixed-frame", "odom", "--output-frame", "fixed"],
            &d.join("fixed.csv"),
        );
        assert_eq!(fixed.len(), want.len());
        assert!(fixed
            .iter()
            .zip(&want)
            .any(|(f, w)| (f.2 - w.2).abs() > 0.1));
    }
    // Without the tree's base frame the lookup fails: an error naming the frame, no output.
    let csv = d.join("none.csv");
    let err = failed(
        idtrack()
            .arg("track-bag")
            .arg(&bag)
            .args(["--fixed-frame", "map", "--out"])
            .arg(&csv)
            .output()
            .unwrap(),
    );
    assert!(err.contains("map"), "{err}");
    assert!(!csv.exists());
    let _ = std::fs::remove_dir_all(&d);
}
