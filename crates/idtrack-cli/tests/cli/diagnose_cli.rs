//! `idtrack diagnose ...` and `idtrack bench render|face` on a few simulated seconds: each prints
//! its table's header and rows whose numbers parse. `diagnose trace`: one line a second, the
//! window's scans, and the target named from its first faces on.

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

/// Runs `idtrack ARGS`, asserts it succeeded, and returns its stdout.
fn stdout(args: &[&str]) -> String {
    let out = succeeded(idtrack().args(args).output().unwrap(), &args.join(" "));
    String::from_utf8(out.stdout).unwrap()
}

/// The numbers of `line` (words that parse as f64 once stripped of `%`, `(`, `)`, `,`, `;`, `:`).
fn numbers(line: &str) -> Vec<f64> {
    line.split_whitespace()
        .map(|w| w.trim_matches(|c: char| "%(),;:|".contains(c)))
        .filter_map(|w| w.parse::<f64>().ok())
        .collect()
}

/// The first line starting with `prefix`, or a panic showing the whole output.
fn line<'a>(text: &'a str, prefix: &str) -> &'a str {
    text.lines()
        .find(|l| l.starts_with(prefix))
        .unwrap_or_else(|| panic!("no line starting with {prefix:?} in:\n{text}"))
}

/// The per-cause lines below a seed's headline (indented four spaces): each ends in a share
/// of the scans, and the shares are at most 100 %.
fn shares(text: &str) -> Vec<f64> {
    text.lines()
        .filter(|l| l.starts_with("    ") && l.contains('%'))
        .map(|l| {
            let n = numbers(l.split('%').next().unwrap());
            *n.last().unwrap_or_else(|| panic!("no share in {l:?}"))
        })
        .collect()
}

#[test]
fn seeds_prints_one_row_per_seed_and_a_mean() {
    let text = stdout(&[
        "diagnose",
        "seeds",
        "--exp",
        "exp5",
        "--methods",
        "snnts",
        "--seeds",
        "1,2",
        "--duration",
        "3",
        "--jobs",
        "1",
    ]);
    let header = text.lines().next().unwrap();
    for col in [
        "exp", "method", "seed", "MOTA", "strict", "trMOTA", "follow", "clear",
    ] {
        assert!(header.contains(col), "{text}");
    }
    let rows: Vec<&str> = text.lines().filter(|l| l.starts_with("exp5")).collect();
    assert_eq!(rows.len(), 3, "two seeds and the mean:\n{text}");
    for r in &rows[..2] {
        let n = numbers(r);
        // seed, MOTA, strict, target, trMOTA, trSw, follow, dist, miss, fp, trFP, clear
        assert_eq!(n.len(), 12, "{r}");
        assert!(n[1].is_finite() && n[1] <= 100.0, "{r}");
    }
    assert!(
        rows[2].contains("mean") && numbers(rows[2]).len() == 6,
        "{text}"
    );
    let err = failed(
        idtrack()
            .args(["diagnose", "seeds", "--methods", "snnts,oracle"])
            .output()
            .unwrap(),
    );
    assert!(err.contains("--methods") && err.contains("oracle"), "{err}");
}

#[test]
fn misnames_unnamed_and_doubt_holds_split_the_scans_by_cause() {
    let run = ["--seeds", "1", "--duration", "4"];
    let text = stdout(&[&["diagnose", "misnames", "--exp", "exp5"][..], &run].concat());
    let n = numbers(line(&text, "seed 1: incorrect scans"));
    assert!(
        n.len() == 4 && (0.0..=100.0).contains(&n[1]) && n[2] > 10.0,
        "{text}"
    );
    let n = numbers(line(&text, "all: incorrect scans"));
    assert!(n[1] > 10.0 && n[2] >= 0.0, "{text}");
    assert!(
        shares(&text).iter().all(|s| (0.0..=100.0).contains(s)),
        "{text}"
    );
    assert!(text.contains("  guesses all"), "{text}");

    let text = stdout(&[&["diagnose", "unnamed", "--exp", "exp4"][..], &run].concat());
    let n = numbers(line(&text, "seed 1: missed/unidentified"));
    assert!((0.0..=100.0).contains(&n[1]) && n[2] > 10.0, "{text}");
    line(&text, "all: missed/unidentified");
    assert!(text.contains("face first in view"), "{text}");

    let text = stdout(
        &[
            &[
                "diagnose",
                "doubt-holds",
                "--exp",
                "exp5",
                "--improved-off",
                "pending",
            ][..],
            &run,
        ]
        .concat(),
    );
    let n = numbers(line(&text, "seed 1: "));
    assert!(n[1] > 10.0, "{text}");
    let total: f64 = shares(&text).iter().sum();
    // Per seed and for all seeds: each set of shares sums to 100 %.
    assert!(
        (total - 200.0).abs() < 1.0,
        "shares sum to {total}:\n{text}"
    );
    let err = failed(
        idtrack()
            .args(["diagnose", "doubt-holds", "--improved-off", "apart,nothing"])
            .output()
            .unwrap(),
    );
    assert!(
        err.contains("--improved-off") && err.contains("nothing"),
        "{err}"
    );
}

#[test]
fn ablation_prints_a_row_per_variant_with_four_figures_per_experiment() {
    let text = stdout(&[
        "diagnose",
        "ablation",
        "--exp",
        "exp2,exp5",
        "--seeds",
        "1",
        "--duration",
        "3",
    ]);
    assert!(
        text.lines().any(|l| l == "| variant | exp2 | exp5 |"),
        "{text}"
    );
    let rows: Vec<&str> = text
        .lines()
        .filter(|l| l.starts_with("| ") && !l.starts_with("| variant") && !l.contains("following"))
        .collect();
    assert_eq!(
        rows.len(),
        11,
        "SNNTS, improved and nine changes off:\n{text}"
    );
    for r in &rows {
        let cells: Vec<&str> = r.trim_matches('|').split('|').skip(1).collect();
        assert_eq!(cells.len(), 2, "{r}");
        for (c, has_target) in cells.iter().zip([false, true]) {
            let n = numbers(&c.replace('/', " "));
            assert!(n.len() == 4 && n[..3].iter().all(|v| v.is_finite()), "{r}");
            // Exp 2 has no target: its target-correct share is NaN.
            assert_eq!(n[3].is_finite(), has_target, "{r}");
        }
    }
    let follow = line(&text, "| following at the end (driver) |");
    assert!(
        follow.contains(" - |") && follow.contains(" of 1 |"),
        "{text}"
    );
}

#[test]
fn appearance_distances_compare_same_and_different_people() {
    let text = stdout(&[
        "diagnose",
        "appearance-distances",
        "--exp",
        "exp2",
        "--duration",
        "8",
    ]);
    for label in ["per image: same person", "means of 10 images: same person"] {
        let n = numbers(line(&text, label));
        assert!(n.len() >= 10, "{text}");
    }
    assert!(text.contains("  <= 3: same"), "{text}");
}

#[test]
fn miss_causes_and_visibility_tabulate_people_from_the_sensors() {
    let text = stdout(&[
        "diagnose",
        "miss-causes",
        "--scenario",
        "exp5",
        "--from",
        "1",
        "--to",
        "4",
    ]);
    assert!(
        text.contains("| range m | scans | hidden: by target |"),
        "{text}"
    );
    let all: Vec<&str> = text.lines().filter(|l| l.starts_with("| all |")).collect();
    assert_eq!(all.len(), 2, "target and others:\n{text}");
    for r in all {
        let n = numbers(r);
        // scans, then value and share for each of the 14 columns
        assert_eq!(n.len(), 29, "{r}");
        assert!(n[0] > 0.0, "{r}");
    }
    let err = failed(
        idtrack()
            .args(["diagnose", "miss-causes", "--from", "9", "--to", "4"])
            .output()
            .unwrap(),
    );
    assert!(err.contains("--from"), "{err}");

    let text = stdout(&[
        "diagnose",
        "visibility",
        "--scenario",
        "exp3",
        "--seeds",
        "1",
        "--duration",
        "3",
    ]);
    assert!(line(&text, "exp3: person, seed, laser-visible %").contains("longest still"));
    let people: Vec<&str> = text.lines().filter(|l| l.starts_with("  ")).collect();
    assert!(!people.is_empty(), "{text}");
    for p in people {
        let n = numbers(p);
        assert!(n[0] == 1.0 && (0.0..=100.0).contains(&n[1]), "{p}");
    }
}

#[test]
fn sim_digest_and_bench_render_print_their_figures() {
    let text = stdout(&[
        "diagnose",
        "sim-digest",
        "--scenario",
        "exp2",
        "--duration",
        "1",
    ]);
    let words: Vec<&str> = text.split_whitespace().collect();
    assert_eq!(words[..2], ["exp2", "1s"], "{text}");
    for stream in ["scan", "rgb", "depth", "gt"] {
        let k = words.iter().position(|w| *w == stream).unwrap();
        let h = words[k + 1];
        assert!(
            h.len() == 16 && u64::from_str_radix(h, 16).is_ok(),
            "{text}"
        );
    }
    // The same run twice gives the same hashes.
    assert_eq!(
        text,
        stdout(&[
            "diagnose",
            "sim-digest",
            "--scenario",
            "exp2",
            "--duration",
            "1"
        ])
    );

    let text = stdout(&["bench", "render"]);
    let n = numbers(line(&text, "camera frame min"));
    assert!(n.len() == 2 && n.iter().all(|v| *v > 0.0), "{text}");
    assert!(text.starts_with("phase minima"), "{text}");
}

/// The real-network diagnostics and `bench face`, where the models are installed.
#[cfg(feature = "face")]
#[test]
fn face_fidelity_profile_net_and_bench_face_with_the_real_models() {
    use crate::common::face_models_or_skip;
    use idtrack_face::models::{MOBILEFACENET, ONET, PNET, RNET};
    if face_models_or_skip(&[PNET, RNET, ONET, MOBILEFACENET]).is_none() {
        return;
    }
    let text = stdout(&[
        "diagnose",
        "face-fidelity",
        "--exp",
        "exp5_target_leaves",
        "--duration",
        "2",
        "--camera-rate",
        "2",
    ]);
    let n = numbers(text.lines().next().unwrap());
    assert!(n[0] >= 3.0, "{text}");
    for src in ["real", "model"] {
        let head = line(&text, &format!("=== {src}: "));
        assert!(numbers(head)[0] >= 0.0, "{text}");
    }
    assert_eq!(
        text.matches("heading error of detected faces").count(),
        2,
        "{text}"
    );

    let store = idtrack_face::ModelStore::new(None);
    let net = store.dir.join(MOBILEFACENET.file);
    let text = stdout(&[
        "diagnose",
        "profile-net",
        net.to_str().unwrap(),
        "--shape",
        "1,112,112,3",
        "--iters",
        "1",
        "--top",
        "3",
    ]);
    let n = numbers(text.lines().next().unwrap());
    assert!(n.len() >= 2 && n.iter().all(|v| *v > 0.0), "{text}");
    assert!(
        text.contains("\nby op kind:") && text.contains("\ntop 3 nodes:"),
        "{text}"
    );

    let photos = idtrack_testdata::data_dir().join("faces");
    let text = stdout(&[
        "bench",
        "face",
        "--iters",
        "1",
        "--detector",
        "mtcnn",
        "--photos",
        photos.to_str().unwrap(),
    ]);
    assert!(text.contains("frame        faces"), "{text}");
    for frame in ["one_face", "three_faces"] {
        let n = numbers(line(&text, frame));
        // faces, then wall / CPU ms of detect, align, embed, total
        assert_eq!(n.len(), 9, "{text}");
        assert!(n[1..].iter().all(|v| *v >= 0.0), "{text}");
    }
    // Every face of the frame is found; MTCNN at 20 px reports 2 in the one-face frame here (the
    // bench times whatever the detector finds, so the count is a floor).
    assert!(numbers(line(&text, "one_face"))[0] >= 1.0, "{text}");
    assert!(numbers(line(&text, "three_faces"))[0] >= 3.0, "{text}");
}
