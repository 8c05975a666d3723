//! `idtrack node` against eProsima Fast DDS, ROS 2's default middleware, from Debian's
//! `libfastrtps-dev` (no ROS install): a small C++ peer (scripts/fastdds_peer.cpp, types written
//! by hand) publishes the leg_tracker demo's first scans on `rt/scan` and decodes every `People`
//! on `rt/people`. Each scan must be answered once, in the scan's frame, with the tracks
//! `track-bag` finds in the same scans.
//!
//! Skipped, with the reason, when the Fast DDS headers or `g++` are missing (scripts/test.sh
//! installs them; with `CI=true` a missing peer fails instead).

use crate::node_cli::{first_scans, node_with_peer, track_bag_rows};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

const SCANS: usize = 300;
const HEADER: &str = "/usr/include/fastdds/dds/domain/DomainParticipantFactory.hpp";

/// The peer, built once per test target dir (again when its source is newer), or None after
/// a message.
fn fastdds_peer() -> Option<PathBuf> {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scripts/fastdds_peer.cpp");
    let why = if !Path::new(HEADER).exists() {
        format!("{HEADER} is missing (apt-get install libfastrtps-dev)")
    } else if Command::new("g++").arg("--version").output().is_err() {
        "g++ is missing".to_string()
    } else {
        let bin = Path::new(env!("CARGO_TARGET_TMPDIR")).join("fastdds_peer");
        let mtime = |p: &Path| std::fs::metadata(p).and_then(|m| m.modified()).ok();
        if mtime(&bin).is_none() || mtime(&bin) < mtime(&src) {
            let t0 = Instant::now();
            let out = Command::new("g++")
                .args(["-std=c++17", "-O1", "-o"])
                .arg(&bin)
                .arg(&src)
                .args(["-lfastrtps", "-lfastcdr"])
                .output()
                .unwrap();
            assert!(
                out.status.success(),
                "building the Fast DDS peer: {}",
                String::from_utf8_lossy(&out.stderr)
            );
            eprintln!(
                "built the Fast DDS peer in {:.1} s",
                t0.elapsed().as_secs_f64()
            );
        }
        return Some(bin);
    };
    if std::env::var("CI").is_ok_and(|v| v == "true") {
        panic!("the Fast DDS peer is missing in CI: {why}");
    }
    eprintln!("skipping the Fast DDS interop test: {why}");
    None
}

#[test]
fn node_answers_every_scan_of_a_fast_dds_peer_with_the_track_bag_tracks() {
    let Some(peer) = fastdds_peer() else {
        return;
    };
    let bag = idtrack_testdata::data_file("leg_tracker/demo_stationary_simple_environment.bag");
    let dir = std::env::temp_dir().join(format!("idtrack-node-fastdds-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (scans, stamps) = first_scans(&bag, &dir, SCANS);
    let want = track_bag_rows(&bag, &dir, None);

    let domain = 10 + (std::process::id() + 53) % 200;
    let (out, node_out) = node_with_peer(
        domain,
        SCANS as u64,
        Command::new(&peer).arg(domain.to_string()).arg(&scans),
    );
    let node_err = String::from_utf8_lossy(&node_out.stderr);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "Fast DDS peer: {}{node_err}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(node_out.status.success(), "node: {node_err}");
    assert!(
        stdout.contains(&format!("summary {SCANS} 0")),
        "answers missing: {}",
        stdout.lines().last().unwrap_or("")
    );

    let mut answers: BTreeMap<i64, Vec<Vec<&str>>> = BTreeMap::new();
    for line in stdout.lines().filter(|l| l.starts_with("people ")) {
        let f: Vec<&str> = line.split(' ').collect();
        let ns = f[1].parse::<i64>().unwrap() * 1_000_000_000 + f[2].parse::<i64>().unwrap();
        answers.entry(ns).or_default().push(f);
    }
    assert_eq!(answers.len(), SCANS);
    let (mut max_diff, mut compared) = (0.0f64, 0usize);
    for ns in &stamps {
        let a = &answers[ns];
        assert_eq!(a.len(), 1, "scan at {ns} ns answered {} times", a.len());
        let f = &a[0];
        assert_eq!(f[3], "laser", "no odometry: the scan's frame");
        let n: usize = f[4].parse().unwrap();
        assert_eq!(f.len(), 5 + 3 * n);
        let mut mine: Vec<(u64, f64, f64)> = (0..n)
            .map(|i| {
                let g = &f[5 + 3 * i..8 + 3 * i];
                (
                    g[0].parse().unwrap(),
                    g[1].parse().unwrap(),
                    g[2].parse().unwrap(),
                )
            })
            .collect();
        let mut theirs = want.get(ns).cloned().unwrap_or_default();
        mine.sort_by_key(|t| t.0);
        theirs.sort_by_key(|t| t.0);
        let ids = |v: &[(u64, f64, f64)]| v.iter().map(|t| t.0).collect::<Vec<_>>();
        assert_eq!(ids(&mine), ids(&theirs), "track ids at {ns} ns");
        for (m, t) in mine.iter().zip(&theirs) {
            max_diff = max_diff.max((m.1 - t.1).abs()).max((m.2 - t.2).abs());
            compared += 1;
        }
    }
    // track-bag writes 4 decimals; the peer prints 9 significant digits.
    assert!(
        max_diff <= 5e-5 + 1e-6,
        "max position difference {max_diff} m"
    );
    assert!(compared > 100, "only {compared} tracks compared");
    eprintln!(
        "Fast DDS interop: {SCANS} scans answered, {compared} tracks equal to track-bag within \
         {max_diff:.2e} m"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
