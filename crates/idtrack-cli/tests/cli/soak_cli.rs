//! `idtrack diagnose soak` on two simulated minutes: the CSV has a sample every 10 s, and no
//! collection the pipeline holds grows from the first minute to the second (the hour-long run of
//! `docs/reliability.md` is the same command with `--seconds 3600`).

use crate::common::{idtrack, succeeded};

#[test]
fn pipeline_collections_stay_bounded_over_a_closed_loop_run() {
    let csv = std::env::temp_dir().join(format!("idtrack-soak-{}.csv", std::process::id()));
    let out = succeeded(
        idtrack()
            .args(["diagnose", "soak", "--seconds", "120", "--every", "10"])
            .arg("--csv")
            .arg(&csv)
            .output()
            .unwrap(),
        "diagnose soak",
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("| series |"));
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(&header[..2], &["t_s", "rss_mib"]);
    assert!(header.contains(&"tracker.tracks") && header.contains(&"fusion.history"));
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    assert!(rows.len() >= 12, "{} samples", rows.len());
    let half = rows.len() / 2;
    for (c, name) in header.iter().enumerate().skip(2) {
        let first = rows[..half].iter().map(|r| r[c]).fold(0.0, f64::max);
        let second = rows[half..].iter().map(|r| r[c]).fold(0.0, f64::max);
        // Bounded: the second minute holds no more than the first did, give or take a few
        // entries (people come and go; a leaking map grows with every track).
        assert!(
            second <= first * 1.5 + 5.0,
            "{name}: at most {first} in the first minute, {second} in the second"
        );
    }
    let _ = std::fs::remove_file(&csv);
}
