//! CLEAR-MOT and IDF1 on small hand-worked cases. Each expected value was worked out by hand
//! from py-motmetrics' rules (and agrees with py-motmetrics 1.4 on the same input).

use idtrack_eval::{EvalError, MotAccumulator, MotConfig, MotEventKind, MotMetrics};
use nalgebra::Point2;

type Frame = (Vec<(u64, Point2<f64>)>, Vec<(u64, Point2<f64>)>);

fn p(x: f64, y: f64) -> Point2<f64> {
    Point2::new(x, y)
}
const A: (f64, f64) = (0.0, 0.0);
const B: (f64, f64) = (4.0, 0.0);
/// A hypothesis 0.25 m beside a person (exact in binary, so MOTP is exactly 0.25).
fn near(q: (f64, f64)) -> Point2<f64> {
    p(q.0 + 0.25, q.1)
}
fn at(q: (f64, f64)) -> Point2<f64> {
    p(q.0, q.1)
}

fn run(frames: &[Frame]) -> MotMetrics {
    let mut acc = MotAccumulator::new(MotConfig::default()).unwrap();
    for (g, h) in frames {
        acc.update_points(g, h).unwrap();
    }
    acc.metrics()
}

#[test]
fn one_id_swap() {
    // Two people far apart; hypotheses 10 and 20 follow them for 3 frames, then swap for 3.
    let before: Frame = (
        vec![(1, at(A)), (2, at(B))],
        vec![(10, near(A)), (20, near(B))],
    );
    let after: Frame = (
        vec![(1, at(A)), (2, at(B))],
        vec![(10, near(B)), (20, near(A))],
    );
    let mut frames = vec![before; 3];
    frames.extend(vec![after; 3]);
    let m = run(&frames);
    assert_eq!(m.num_frames, 6);
    assert_eq!(m.num_objects, 12);
    assert_eq!(m.num_matches, 10);
    assert_eq!(m.num_switches, 2, "both people switch once, at frame 3");
    assert_eq!(m.num_transfer, 2);
    assert_eq!((m.num_ascend, m.num_migrate), (0, 0));
    assert_eq!((m.num_misses, m.num_false_positives), (0, 0));
    assert_eq!(m.mota, 1.0 - 2.0 / 12.0);
    assert_eq!(m.motp, 0.25);
    assert_eq!(
        (m.mostly_tracked, m.partially_tracked, m.mostly_lost),
        (2, 0, 0)
    );
    assert_eq!(m.num_fragmentations, 0);
    // Each hypothesis covers each person for 3 of 6 frames: best matching shares 6 of 12 frames.
    assert_eq!((m.idtp, m.idfp, m.idfn), (6, 6, 6));
    assert_eq!((m.idf1, m.idp, m.idr), (0.5, 0.5, 0.5));
}

#[test]
fn one_miss() {
    let seen: Frame = (vec![(1, at(A))], vec![(10, near(A))]);
    let lost: Frame = (vec![(1, at(A))], vec![]);
    let m = run(&[seen.clone(), seen.clone(), lost, seen.clone(), seen]);
    assert_eq!((m.num_matches, m.num_misses, m.num_switches), (4, 1, 0));
    assert_eq!(m.num_fragmentations, 1);
    assert_eq!(m.mota, 0.8);
    assert_eq!((m.precision, m.recall), (1.0, 0.8));
    // 4 of 5 frames tracked is exactly the 80 % boundary: mostly tracked.
    assert_eq!(
        (m.mostly_tracked, m.partially_tracked, m.mostly_lost),
        (1, 0, 0)
    );
    assert_eq!((m.idtp, m.idfp, m.idfn), (4, 0, 1));
    assert!((m.idf1 - 8.0 / 9.0).abs() < 1e-15);
}

#[test]
fn a_track_that_jumps_between_two_people() {
    // One hypothesis: on A for 2 frames, on B for 2 frames, back on A for the last frame.
    let on = |q| -> Frame { (vec![(1, at(A)), (2, at(B))], vec![(10, near(q))]) };
    let m = run(&[on(A), on(A), on(B), on(B), on(A)]);
    assert_eq!(m.num_objects, 10);
    assert_eq!((m.num_matches, m.num_misses), (5, 5));
    // Moving to B is not a switch (B had no hypothesis before) but a transfer of 10, and a
    // migrate (B was never tracked). Coming back to A re-establishes A's old match in step 1:
    // no switch and no transfer.
    assert_eq!(m.num_switches, 0);
    assert_eq!((m.num_transfer, m.num_migrate, m.num_ascend), (1, 1, 0));
    assert_eq!(m.mota, 0.5);
    // A: tracked, tracked, missed, missed, tracked -> one fragmentation. B's trailing miss does
    // not count (it is after B's last tracked frame).
    assert_eq!(m.num_fragmentations, 1);
    assert_eq!(
        (m.mostly_tracked, m.partially_tracked, m.mostly_lost),
        (0, 2, 0)
    );
    assert_eq!((m.idtp, m.idfp, m.idfn), (3, 2, 7));
    assert_eq!((m.idp, m.idr), (0.6, 0.3));
    assert!((m.idf1 - 0.4).abs() < 1e-15);
}

#[test]
fn established_match_is_kept_while_within_the_gate() {
    // Frame 1: hypothesis 20 is closer to A, but A's match 10 is still within 0.75 m: kept.
    let mut acc = MotAccumulator::new(MotConfig::default()).unwrap();
    acc.update_points(&[(1, at(A))], &[(10, p(0.1, 0.0))])
        .unwrap();
    let ev = acc
        .update_points(&[(1, at(A))], &[(20, p(0.05, 0.0)), (10, p(0.7, 0.0))])
        .unwrap();
    assert_eq!(ev.hyp_of(1), Some(10));
    assert_eq!(ev.count(MotEventKind::FalsePositive), 1);
    // Frame 2: 10 is now beyond the gate: the assignment picks 20, a switch to a new hypothesis.
    let ev = acc
        .update_points(&[(1, at(A))], &[(20, p(0.05, 0.0)), (10, p(0.8, 0.0))])
        .unwrap();
    assert_eq!(ev.hyp_of(1), Some(20));
    assert_eq!(ev.count(MotEventKind::Switch), 1);
    assert_eq!(
        ev.count(MotEventKind::Ascend),
        1,
        "20 was never matched before"
    );
    let m = acc.metrics();
    assert_eq!(
        (m.num_switches, m.num_ascend, m.num_false_positives),
        (1, 1, 2)
    );
}

#[test]
fn assignment_maximises_pairs_before_minimising_distance() {
    // A at 0, B at 1 m; hypothesis 10 at 0.5 (both within the gate), 11 at -0.6 (only A).
    // The cheapest single pair would be A-10 (0.5), but CLEAR-MOT pairs both: A-11 and B-10.
    let mut acc = MotAccumulator::new(MotConfig::default()).unwrap();
    let ev = acc
        .update_points(
            &[(1, p(0.0, 0.0)), (2, p(1.0, 0.0))],
            &[(10, p(0.5, 0.0)), (11, p(-0.6, 0.0))],
        )
        .unwrap();
    assert_eq!((ev.hyp_of(1), ev.hyp_of(2)), (Some(11), Some(10)));
}

#[test]
fn max_switch_time_forgives_a_long_absence() {
    let cfg = MotConfig {
        max_switch_time: Some(5.0),
        ..MotConfig::default()
    };
    let mut acc = MotAccumulator::new(cfg).unwrap();
    acc.update_points_at(0, &[(1, at(A))], &[(10, at(A))])
        .unwrap();
    // Back after 10 frames with a new hypothesis: beyond max_switch_time, not a switch.
    acc.update_points_at(10, &[(1, at(A))], &[(11, at(A))])
        .unwrap();
    assert_eq!(acc.metrics().num_switches, 0);
    // Within 5 frames another change is a switch again.
    acc.update_points_at(12, &[(1, at(A))], &[(12, at(A))])
        .unwrap();
    assert_eq!(acc.metrics().num_switches, 1);
}

#[test]
fn empty_frames_no_ground_truth_and_no_hypotheses() {
    let m = run(&[(vec![], vec![]), (vec![], vec![]), (vec![], vec![])]);
    assert_eq!((m.num_frames, m.num_objects, m.num_predictions), (3, 0, 0));
    assert!(m.mota.is_nan() && m.motp.is_nan() && m.idf1.is_nan());

    // Only hypotheses: all false positives, MOTA = 1 - 3/0 = -inf (py-motmetrics too).
    let m = run(&vec![(vec![], vec![(10, at(A))]); 3]);
    assert_eq!(m.num_false_positives, 3);
    assert_eq!(m.mota, f64::NEG_INFINITY);
    assert_eq!((m.precision, m.idf1, m.idfp), (0.0, 0.0, 3));

    // Only ground truth: all misses, mostly lost.
    let m = run(&vec![(vec![(1, at(A))], vec![]); 3]);
    assert_eq!(
        (m.num_misses, m.mostly_lost, m.num_fragmentations),
        (3, 1, 0)
    );
    assert_eq!((m.mota, m.recall), (0.0, 0.0));
    assert!(m.precision.is_nan());

    // An empty frame in the middle still counts as a frame and does not fragment anything.
    let seen: Frame = (vec![(1, at(A))], vec![(10, near(A))]);
    let m = run(&[seen.clone(), (vec![], vec![]), seen]);
    assert_eq!(
        (m.num_frames, m.num_matches, m.num_fragmentations),
        (3, 2, 0)
    );
    let json = serde_json::to_value(&m).unwrap();
    assert_eq!(json["num_matches"], 2);
    assert_eq!(json["mota"], 1.0);
}

#[test]
fn distance_matrix_variant_and_nan_means_no_pair() {
    let mut acc = MotAccumulator::new(MotConfig::default()).unwrap();
    let nan = f64::NAN;
    acc.update_distances(&[1, 2], &[10, 20], &[0.2, nan, nan, f64::INFINITY])
        .unwrap();
    let m = acc.metrics();
    assert_eq!(
        (m.num_matches, m.num_misses, m.num_false_positives),
        (1, 1, 1)
    );
    assert!((m.motp - 0.2).abs() < 1e-15);
}

#[test]
fn bad_input_is_an_error_not_a_panic() {
    let mut acc = MotAccumulator::new(MotConfig::default()).unwrap();
    let e = acc
        .update_points(&[(1, at(A)), (1, at(B))], &[])
        .unwrap_err();
    assert!(matches!(e, EvalError::DuplicateId { id: 1, .. }), "{e}");
    let e = acc
        .update_points(&[(1, p(f64::NAN, 0.0))], &[])
        .unwrap_err();
    assert!(e.to_string().contains("not finite"), "{e}");
    let e = acc.update_distances(&[1], &[2, 3], &[0.1]).unwrap_err();
    assert!(
        e.to_string().contains("expected 1 objects x 2 hypotheses"),
        "{e}"
    );
    acc.update_points_at(5, &[], &[]).unwrap();
    assert!(matches!(
        acc.update_points_at(5, &[], &[]),
        Err(EvalError::FrameOrder {
            frame: 5,
            previous: 5
        })
    ));
    // Nothing was recorded by the rejected calls.
    assert_eq!(acc.metrics().num_frames, 1);
    assert!(MotAccumulator::new(MotConfig {
        max_dist: -1.0,
        ..MotConfig::default()
    })
    .is_err());
}

#[test]
fn boxes_with_iou() {
    use idtrack_core::BoundingBox;
    let b = |x: f64| BoundingBox {
        x,
        y: 0.0,
        w: 10.0,
        h: 10.0,
    };
    let mut acc = MotAccumulator::new(MotConfig::default()).unwrap();
    // IoU(shift 2) = 80/120 -> distance 1/3: match; IoU(shift 6) = 40/160 -> 0.75 > 0.5: no match.
    acc.update_boxes(
        &[(1, b(0.0)), (2, b(100.0))],
        &[(10, b(2.0)), (20, b(106.0))],
    )
    .unwrap();
    let m = acc.metrics();
    assert_eq!(
        (m.num_matches, m.num_misses, m.num_false_positives),
        (1, 1, 1)
    );
    assert!((m.motp - (1.0 - 80.0 / 120.0)).abs() < 1e-15);
}
