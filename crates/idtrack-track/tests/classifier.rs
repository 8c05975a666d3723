//! Random forest training on a small labelled set of synthetic segments.
use idtrack_core::Stamp;
use idtrack_track::synth::{render_scan, Circle, ScanGeometry, Wall};
use idtrack_track::{
    compute_features, segment_scan, BinaryScores, ForestParams, LegClassifier, LegFeatures,
    RandomForest, SegmentConfig,
};
use nalgebra::Point2;

/// Legs (circles r 4-8 cm) vs walls, corners and big pillars at 0.5-6 m, with range noise.
fn dataset(seed: u64, n: usize) -> (Vec<LegFeatures>, Vec<bool>) {
    let mut x = Vec::new();
    let mut y = Vec::new();
    let g = ScanGeometry {
        noise_std: 0.01,
        ..ScanGeometry::full(1080)
    };
    let mut s = seed;
    let mut rnd = || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    for i in 0..n {
        let d = 0.5 + 5.5 * rnd();
        let a = (rnd() - 0.5) * 3.0;
        let (c, sn) = (a.cos(), a.sin());
        let leg = i % 2 == 0;
        let (circles, walls) = if leg {
            (
                vec![Circle {
                    x: d * c,
                    y: d * sn,
                    r: 0.04 + 0.04 * rnd(),
                }],
                vec![],
            )
        } else {
            match i % 6 {
                1 => {
                    let len = 0.3 + 1.5 * rnd();
                    let o = rnd() * 3.0;
                    let p = Point2::new(d * c, d * sn);
                    let dir = nalgebra::Vector2::new(o.cos(), o.sin()) * len / 2.0;
                    (
                        vec![],
                        vec![Wall {
                            a: p - dir,
                            b: p + dir,
                        }],
                    )
                }
                3 => {
                    // A corner.
                    let p = Point2::new(d * c, d * sn);
                    let u = nalgebra::Vector2::new(c, sn);
                    let v = nalgebra::Vector2::new(-sn, c);
                    (
                        vec![],
                        vec![
                            Wall {
                                a: p,
                                b: p + (u + v) * 0.3,
                            },
                            Wall {
                                a: p,
                                b: p + (u - v) * 0.3,
                            },
                        ],
                    )
                }
                _ => (
                    vec![Circle {
                        x: d * c,
                        y: d * sn,
                        r: 0.25 + 0.3 * rnd(),
                    }],
                    vec![],
                ),
            }
        };
        let scan = render_scan(Stamp::ZERO, &g, &circles, &walls, i as u64);
        let seg = segment_scan(&scan, &SegmentConfig::default(), "synthetic").unwrap();
        for sg in &seg.segments {
            x.push(compute_features(sg, &scan));
            y.push(leg);
        }
    }
    (x, y)
}

#[test]
fn forest_learns_legs_from_a_small_labelled_set() {
    let (xtr, ytr) = dataset(1, 600);
    let (xte, yte) = dataset(2, 300);
    assert!(ytr.iter().filter(|&&l| l).count() > 200);
    let params = ForestParams {
        n_trees: 20,
        ..Default::default()
    };
    let f = RandomForest::train(&xtr, &ytr, &params);
    let tr = BinaryScores::compute(&f, &xtr, &ytr, 0.5);
    let te = BinaryScores::compute(&f, &xte, &yte, 0.5);
    assert!(tr.f1 > 0.97, "train {tr:?}");
    assert!(te.f1 > 0.93, "held-out {te:?}");
    // Deterministic for a seed, and a round trip through JSON predicts the same.
    let g = RandomForest::train(&xtr, &ytr, &params);
    assert_eq!(f, g);
    let back = RandomForest::from_json(&f.to_json(), "mem").unwrap();
    for v in xte.iter().take(50) {
        assert!((f.probability(v) - back.probability(v)).abs() < 1e-6);
    }
}

#[test]
fn one_class_or_empty_training_sets_do_not_panic() {
    let (x, _) = dataset(3, 10);
    let f = RandomForest::train(&x, &vec![false; x.len()], &ForestParams::default());
    assert_eq!(f.probability(&x[0]), 0.0);
    let e = RandomForest::train(&[], &[], &ForestParams::default());
    assert!(e.probability(&x[0]).is_finite());
}

#[test]
fn corrupt_model_files_are_errors_naming_the_field() {
    let (x, y) = dataset(4, 40);
    let f = RandomForest::train(
        &x,
        &y,
        &ForestParams {
            n_trees: 2,
            ..Default::default()
        },
    );
    let good = f.to_json();
    let e = RandomForest::from_json("{", "m.json")
        .unwrap_err()
        .to_string();
    assert!(e.contains("m.json"), "{e}");
    let bad = good.replacen("\"num_points\"", "\"n_points\"", 1);
    let e = RandomForest::from_json(&bad, "m.json")
        .unwrap_err()
        .to_string();
    assert!(e.contains("feature_names"), "{e}");
    // A child index pointing backwards would loop forever: rejected.
    let mut v: serde_json::Value = serde_json::from_str(&good).unwrap();
    let l = &mut v["trees"][0]["l"];
    if l.as_array().unwrap().len() > 1 {
        l[0] = serde_json::json!(0);
        let e = RandomForest::from_json(&v.to_string(), "m.json")
            .unwrap_err()
            .to_string();
        assert!(e.contains("trees[0]"), "{e}");
    }
    let e = RandomForest::load(std::path::Path::new("/nonexistent/m.json"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("/nonexistent/m.json"), "{e}");
}

#[test]
fn default_model_loads() {
    let m = RandomForest::default_model();
    assert!(m.n_trees() >= 10);
    // Its provenance travels with it.
    assert!(m.meta.command.contains("legs train"), "{}", m.meta.command);
    assert!(m.meta.train_positives > 1000 && m.meta.test_positives > 100);
}

#[test]
fn adaboost_learns_legs_from_a_small_labelled_set() {
    let (xtr, ytr) = dataset(1, 600);
    let (xte, yte) = dataset(2, 300);
    let params = idtrack_track::BoostParams {
        rounds: 100,
        ..Default::default()
    };
    let b = idtrack_track::BoostedStumps::train(&xtr, &ytr, &[], &params);
    assert!(b.n_stumps() > 10, "{} stumps", b.n_stumps());
    let te = BinaryScores::compute(&b, &xte, &yte, 0.5);
    assert!(te.f1 > 0.9, "held-out {te:?}");
    // Saved and loaded through the generic loader, it predicts the same.
    let dir = std::env::temp_dir().join(format!("idtrack-boost-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("boost.json");
    b.save(&path).unwrap();
    let back = idtrack_track::load_classifier(&path).unwrap();
    for v in xte.iter().take(50) {
        assert!((b.probability(v) - back.probability(v)).abs() < 1e-6);
    }
    // A forest file loads through the same function; a broken stump is an error naming it.
    let f = RandomForest::train(&xtr, &ytr, &ForestParams::default());
    f.save(&path).unwrap();
    assert!(idtrack_track::load_classifier(&path).is_ok());
    let bad = b.to_json().replacen("\"f\":", "\"f\":99,\"x\":", 1);
    std::fs::write(&path, bad).unwrap();
    let e = idtrack_track::load_classifier(&path)
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("stumps[0]"), "{e}");
    std::fs::remove_dir_all(&dir).ok();
}

/// Model files name their features; a file whose list is in another order, or is a shorter list
/// from before features were added, is read by name and predicts what it predicted before.
#[test]
fn model_files_are_read_by_feature_name() {
    let (mut xtr, ytr) = dataset(1, 300);
    let (mut xte, _) = dataset(2, 60);
    // Features 17.. constant: no tree can use them, as in a model trained before they existed.
    for v in xtr.iter_mut().chain(xte.iter_mut()) {
        for f in v.0.iter_mut().skip(17) {
            *f = 0.0;
        }
    }
    let params = ForestParams {
        n_trees: 5,
        ..Default::default()
    };
    let f = RandomForest::train(&xtr, &ytr, &params);
    let json: serde_json::Value = serde_json::from_str(&f.to_json()).unwrap();
    let n = idtrack_track::NUM_FEATURES as u64;
    // Reversed list, tree feature indices rewritten to match.
    let mut rev = json.clone();
    rev["feature_names"].as_array_mut().unwrap().reverse();
    for t in rev["trees"].as_array_mut().unwrap() {
        for v in t["f"].as_array_mut().unwrap() {
            let i = v.as_u64().unwrap();
            if i < n {
                *v = serde_json::json!(n - 1 - i);
            }
        }
    }
    // The first 17 names only (the committed model of the previous session had these).
    let mut old = json.clone();
    old["feature_names"].as_array_mut().unwrap().truncate(17);
    for (what, v) in [("reversed", rev), ("17 features", old)] {
        let g = RandomForest::from_json(&v.to_string(), what).unwrap();
        for x in &xte {
            assert_eq!(f.probability(x), g.probability(x), "{what}");
        }
    }
    // A tree using a feature beyond a short list is an error naming the tree.
    let mut short = json.clone();
    short["feature_names"].as_array_mut().unwrap().truncate(1);
    let used_beyond = short["trees"].as_array().unwrap().iter().any(|t| {
        t["f"]
            .as_array()
            .unwrap()
            .iter()
            .any(|v| (1..n).contains(&v.as_u64().unwrap()))
    });
    if used_beyond {
        let e = RandomForest::from_json(&short.to_string(), "m.json")
            .unwrap_err()
            .to_string();
        assert!(e.contains("m.json") && e.contains("trees["), "{e}");
    }
}
