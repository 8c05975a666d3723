//! Labelling and fitting for `legs train`: synthetic scans with known legs stand in for the bags.
use idtrack_core::{Pose2D, Stamp};
use idtrack_track::synth::{render_scan, Circle, ScanGeometry, Wall};
use idtrack_track::training::{
    bag_salt, cross_validate, fit, simulated_samples, threshold_sweep, ClassifierKind, Design,
    FitConfig, Labeller, LoadStats, Split, Variant,
};
use idtrack_track::{BoostParams, ForestParams, LegDetector, LegDetectorConfig};
use nalgebra::Point2;

const LEGS: [[f64; 2]; 2] = [[2.0, 0.3], [2.0, 0.7]];

fn split() -> Split {
    Split {
        block_secs: 10.0,
        test_every: 5,
        positives_by_bag: false,
        match_radius: 0.1,
        cv: false,
    }
}

/// Two legs at (2, 0.3) and (2, 0.7) in front of a wall 5 m away; the leg centroids as the scan
/// sees them.
fn scene(stamp: Stamp) -> (idtrack_core::LaserScan, Vec<(f64, f64, f64)>) {
    let g = ScanGeometry::full(1080);
    let legs = LEGS.map(|[x, y]| Circle { x, y, r: 0.06 });
    let wall = Wall {
        a: Point2::new(5.0, -5.0),
        b: Point2::new(5.0, 5.0),
    };
    let scan = render_scan(stamp, &g, &legs, &[wall], 1);
    let det = LegDetector::with_default_model(LegDetectorConfig::default());
    let (seg, _) = det.describe(&scan, "scene").unwrap();
    let marks = seg
        .segments
        .iter()
        .map(|s| s.centroid())
        .filter(|c| (c.x - 2.0).hypot(c.y - 0.5) < 0.3)
        .map(|c| (c.x, c.y, 0.0))
        .collect();
    (scan, marks)
}

#[test]
fn split_holds_out_every_nth_time_block() {
    let s = split();
    assert_eq!(s.block_of(0.0), 0);
    assert_eq!(s.block_of(39.9), 3);
    assert!(!s.is_test_block(39.9));
    assert!(s.is_test_block(40.0));
    assert!(s.is_test_block(49.9));
    assert!(!s.is_test_block(50.0));
    assert!(!Split { test_every: 0, ..s }.is_test_block(40.0));
}

#[test]
fn variant_grid_is_decimation_outermost() {
    let v = Variant::grid(&[1, 2], &[0.0, 0.01]);
    let kn: Vec<(usize, f64)> = v.iter().map(|v| (v.k, v.noise)).collect();
    assert_eq!(kn, vec![(1, 0.0), (1, 0.01), (2, 0.0), (2, 0.01)]);
    assert!(v[0].native() && !v[1].native() && !v[2].native());
    assert_ne!(bag_salt("a.bag"), bag_salt("b.bag"));
}

#[test]
fn listed_legs_label_their_segments_and_negatives_label_all() {
    let det = LegDetector::with_default_model(LegDetectorConfig::default());
    let variants = Variant::grid(&[1, 2], &[0.0]);
    let lab = Labeller {
        det: &det,
        variants: &variants,
        split: split(),
    };
    let (scan, marks) = scene(Stamp::from_secs_f64(100.0));
    assert_eq!(marks.len(), 2, "two separate leg segments in the scene");
    let mut st = LoadStats::default();
    // A training block: both variants; the held-out block: the native scan only.
    let train = lab
        .positive_scan(&scan, &marks, 5.0, false, 1, "t", &mut st)
        .unwrap();
    assert!(train.iter().all(|s| s.y && !s.test && s.block == 0));
    assert_eq!(train.iter().filter(|s| s.native).count(), 2);
    assert!(train.iter().any(|s| !s.native));
    let test = lab
        .positive_scan(&scan, &marks, 45.0, false, 1, "t", &mut st)
        .unwrap();
    assert_eq!(test.len(), 2);
    assert!(test
        .iter()
        .all(|s| s.y && s.test && s.native && s.block == 4));
    assert_eq!((st.pos_scans, st.pos_listed, st.pos_matched), (2, 4, 4));
    assert_eq!(st.pos_inexact, 0);
    // A leg far from every segment matches nothing.
    let none = lab
        .positive_scan(&scan, &[(0.0, -3.0, 0.0)], 5.0, false, 1, "t", &mut st)
        .unwrap();
    assert!(none.is_empty());

    let neg = lab.negative_scan(&scan, 5.0, 1, "t", &mut st).unwrap();
    let (seg, _) = det.describe(&scan, "t").unwrap();
    assert_eq!(neg.iter().filter(|s| s.native).count(), seg.segments.len());
    assert!(neg.iter().all(|s| !s.y && !s.test));
    assert_eq!(st.neg_scans, 1);
}

#[test]
fn simulated_segments_are_labelled_by_distance_to_legs() {
    let det = LegDetector::with_default_model(LegDetectorConfig::default());
    let (scan, _) = scene(Stamp::from_secs_f64(1.0));
    let legs: Vec<[[f64; 2]; 2]> = vec![LEGS];
    let s = simulated_samples(
        &det,
        &[Variant::NATIVE],
        &scan,
        Pose2D::default(),
        &legs,
        1,
        "sim",
    )
    .unwrap();
    assert_eq!(s.iter().filter(|s| s.y).count(), 2, "the two legs");
    assert!(s.iter().any(|s| !s.y), "the wall");
    assert!(s
        .iter()
        .all(|s| s.source == 1 && !s.test && s.block == u64::MAX));
}

#[test]
fn sweep_counts_and_balances() {
    let p = [0.9, 0.7, 0.35, 0.1, 0.5, 0.2];
    let y = [true, true, true, false, false, false];
    let rows = threshold_sweep(&p, &y);
    assert_eq!(rows.len(), 6);
    let r = rows[1]; // threshold 0.4: tp 2, fp 1
    assert!((r.threshold - 0.4).abs() < 1e-12);
    assert!((r.recall - 2.0 / 3.0).abs() < 1e-12);
    assert!((r.precision - 2.0 / 3.0).abs() < 1e-12);
    assert!((r.false_positive_rate - 1.0 / 3.0).abs() < 1e-12);
    // As many negatives as positives: balancing changes nothing.
    assert!((r.balanced_precision - r.precision).abs() < 1e-12);
}

#[test]
fn fitting_separates_legs_from_walls_and_cross_validation_covers_every_block() {
    let det = LegDetector::with_default_model(LegDetectorConfig::default());
    let variants = [Variant::NATIVE];
    let lab = Labeller {
        det: &det,
        variants: &variants,
        split: Split {
            cv: true,
            ..split()
        },
    };
    let mut st = LoadStats::default();
    let mut samples = Vec::new();
    for i in 0..50 {
        let secs = i as f64;
        let (scan, marks) = scene(Stamp::from_secs_f64(secs));
        samples.extend(
            lab.positive_scan(&scan, &marks, secs, false, 1, "t", &mut st)
                .unwrap(),
        );
        let wall = render_scan(
            Stamp::from_secs_f64(secs),
            &ScanGeometry::full(1080),
            &[],
            &[Wall {
                a: Point2::new(1.0 + 0.05 * i as f64, -3.0),
                b: Point2::new(3.0, 3.0),
            }],
            i,
        );
        samples.extend(lab.negative_scan(&wall, secs, 2, "t", &mut st).unwrap());
    }
    let cfg = FitConfig {
        kind: ClassifierKind::Forest,
        forest: ForestParams {
            n_trees: 5,
            ..Default::default()
        },
        boost: BoostParams::default(),
        hard_negative_weight: 2.0,
        threshold: 0.5,
    };
    let all: Vec<_> = samples.iter().collect();
    let d = Design::of(&all, 1.0);
    let (model, steps) = fit(&cfg, &d.x, &d.y, &d.w);
    assert_eq!(steps.len(), 3, "fit, hard negatives, fit again: {steps:?}");
    let clf = model.classifier();
    let hits =
        d.x.iter()
            .zip(&d.y)
            .filter(|(x, &y)| (clf.probability(x) >= 0.5) == y)
            .count();
    assert!(
        hits as f64 >= 0.95 * d.x.len() as f64,
        "{hits} of {}",
        d.x.len()
    );

    let cv = cross_validate(&samples, &cfg, 5, false, 1.0);
    assert_eq!(cv.folds.len(), 5);
    assert_eq!(cv.labels.len(), samples.len(), "every sample scored once");
    let cv_train = cross_validate(&samples, &cfg, 5, true, 1.0);
    assert_eq!(cv_train.folds.len(), 4);
    assert_eq!(
        cv_train.labels.len(),
        samples.iter().filter(|s| !s.test).count()
    );
}
