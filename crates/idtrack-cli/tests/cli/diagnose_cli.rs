//! `idtrack diagnose trace` on the first seconds of Exp 5: one line a second, the window's scans,
//! and the target named from its first faces on.

use crate::common::{failed, idtrack, succeeded};

#[test]
fn trace_follows_the_target_second_by_second() {
    let out = succeeded(
        idtrack()
            .args(["diagnose", "trace", "--exp", "exp5", "--duration", "6"])
            .args(["--window", "2,2.3"])
            .output()
            .unwrap(),
        "diagnose trace",
    );
    let text = String::from_utf8(out.stdout).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert!(
        lines[0].contains("target gt") && lines[0].contains("cmd v w stop"),
        "{text}"
    );
    let seconds: Vec<&str> = lines[1..]
        .iter()
        .copied()
        .filter(|l| l.split('|').count() == 5)
        .collect();
    assert!((6..=8).contains(&seconds.len()), "{text}");
    // From 2 s on the method holds the target (a conf 1.00 estimate on a track).
    assert!(
        seconds[2..].iter().all(|l| l.contains("Some(")),
        "target not held: {text}"
    );
    let window: Vec<&&str> = lines.iter().filter(|l| l.contains(" truth ")).collect();
    assert!(
        (2..=5).contains(&window.len()) && window.iter().all(|l| l.contains("tracks #")),
        "{text}"
    );
    assert!(lines.last().unwrap().starts_with("known faces"), "{text}");
    let err = failed(
        idtrack()
            .args(["diagnose", "trace", "--method", "oracle"])
            .output()
            .unwrap(),
    );
    assert!(err.contains("--method") && err.contains("snnts"), "{err}");
}
