//! The paper's identity metrics on hand-worked frames.

use idtrack_eval::{FrameCategory, IdentityConfig, IdentityScorer, NameIds, PersonOutcome};
use nalgebra::Point2;

fn p(x: f64, y: f64) -> Point2<f64> {
    Point2::new(x, y)
}

fn scorer(target: Option<&str>) -> IdentityScorer {
    IdentityScorer::new(IdentityConfig {
        target: target.map(str::to_string),
        ..IdentityConfig::default()
    })
    .unwrap()
}

#[test]
fn categories_and_precedence() {
    let mut s = scorer(Some("bob"));
    let gt = [("alice", p(0.0, 0.0)), ("bob", p(3.0, 0.0))];

    // Both named correctly, 0.25 m and 0.5 m off.
    let f = s
        .update(
            &gt,
            &[(Some("alice"), p(0.25, 0.0)), (Some("bob"), p(3.0, 0.5))],
        )
        .unwrap();
    assert_eq!(f.category, FrameCategory::AllCorrect);
    assert_eq!(f.target, Some(PersonOutcome::Correct));

    // Names swapped: both incorrect, error = 3 m each.
    let f = s
        .update(
            &gt,
            &[(Some("bob"), p(0.0, 0.0)), (Some("alice"), p(3.0, 0.0))],
        )
        .unwrap();
    assert_eq!(f.category, FrameCategory::Incorrect);
    assert_eq!(f.people[0].1, PersonOutcome::Incorrect);
    assert_eq!(f.people[0].2, Some(3.0));

    // Alice correct, Bob not seen at all: missed.
    let f = s.update(&gt, &[(Some("alice"), p(0.0, 0.0))]).unwrap();
    assert_eq!(f.category, FrameCategory::Missed);
    assert_eq!(f.target, Some(PersonOutcome::Missed));

    // Alice missed AND Bob covered by an unexplained "carol": incorrect wins over missed.
    let f = s.update(&gt, &[(Some("carol"), p(3.1, 0.0))]).unwrap();
    assert_eq!(f.category, FrameCategory::Incorrect);
    assert_eq!(f.people[0].1, PersonOutcome::Missed);
    assert_eq!(f.target, Some(PersonOutcome::Incorrect));

    // Bob covered by an unnamed track ("unknown" counts as unnamed): unidentified -> missed frame.
    let f = s
        .update(
            &gt,
            &[(Some("alice"), p(0.0, 0.0)), (Some("unknown"), p(3.0, 0.0))],
        )
        .unwrap();
    assert_eq!(f.people[1].1, PersonOutcome::Unidentified);
    assert_eq!(f.category, FrameCategory::Missed);

    // Nobody in the frame: not counted in the fractions.
    let f = s.update(&[], &[(Some("bob"), p(9.0, 9.0))]).unwrap();
    assert_eq!(f.category, FrameCategory::NoPeople);

    let m = s.metrics();
    assert_eq!(m.num_identity_frames, 6);
    assert_eq!(m.num_frames_with_people, 5);
    assert_eq!(
        (
            m.num_frames_all_correct,
            m.num_frames_incorrect,
            m.num_frames_missed
        ),
        (1, 2, 2)
    );
    assert_eq!(m.frames_all_correct, 0.2);
    assert_eq!(m.frames_incorrect, 0.4);
    // Errors: alice 0.25, 3, 0, 0 (frames 1-3, 5); bob 0.5, 3 -> pooled mean over 6 pairs.
    let mean = (0.25 + 3.0 + 0.0 + 0.0 + 0.5 + 3.0) / 6.0;
    assert!((m.mean_abs_error_m - mean).abs() < 1e-12);
    assert_eq!(m.error_coverage, 6.0 / 10.0);
    let bob = &m.per_person["bob"];
    assert_eq!(
        (
            bob.frames_present,
            bob.correct,
            bob.incorrect,
            bob.missed,
            bob.unidentified
        ),
        (5, 1, 2, 1, 1)
    );
    assert!((bob.mean_abs_error_m - 1.75).abs() < 1e-12);
    let t = m.target.as_ref().unwrap();
    assert_eq!((t.num_correct, t.num_incorrect, t.num_missed), (1, 2, 2));
    assert_eq!(
        t.frames_named_while_absent, 1,
        "bob named in the empty frame"
    );
    assert_eq!(m.target_frames_correct, 0.2);
    let json = serde_json::to_value(&m).unwrap();
    assert_eq!(json["frames_missed"], 0.4);
}

#[test]
fn people_standing_close_together() {
    // Alice and Bob 0.4 m apart, both inside each other's gate.
    let mut s = scorer(None);
    let gt = [("alice", p(0.0, 0.0)), ("bob", p(0.4, 0.0))];
    // Both correct: Bob's estimate near Alice is explained by Bob.
    let f = s
        .update(
            &gt,
            &[(Some("alice"), p(0.0, 0.0)), (Some("bob"), p(0.4, 0.0))],
        )
        .unwrap();
    assert_eq!(f.category, FrameCategory::AllCorrect);
    // Only Bob tracked: Alice is missed, not incorrect.
    let f = s.update(&gt, &[(Some("bob"), p(0.4, 0.0))]).unwrap();
    assert_eq!(f.people[0].1, PersonOutcome::Missed);
    assert_eq!(f.category, FrameCategory::Missed);
    // Alice's name placed 2 m away: incorrect even though nothing wrong stands on her.
    let f = s
        .update(
            &gt,
            &[(Some("alice"), p(2.0, 0.0)), (Some("bob"), p(0.4, 0.0))],
        )
        .unwrap();
    assert_eq!(f.people[0].1, PersonOutcome::Incorrect);
    assert_eq!(f.people[0].2, Some(2.0));
    // Duplicate names: the nearest estimate named Alice decides.
    let f = s
        .update(
            &gt,
            &[
                (Some("alice"), p(5.0, 0.0)),
                (Some("alice"), p(0.1, 0.0)),
                (Some("bob"), p(0.4, 0.0)),
            ],
        )
        .unwrap();
    assert_eq!(f.people[0].1, PersonOutcome::Correct);
    assert!((f.people[0].2.unwrap() - 0.1).abs() < 1e-12);
}

#[test]
fn no_estimates_and_bad_input() {
    let mut s = scorer(Some("alice"));
    let f = s.update(&[("alice", p(0.0, 0.0))], &[]).unwrap();
    assert_eq!(f.category, FrameCategory::Missed);
    let m = s.metrics();
    assert!(
        m.mean_abs_error_m.is_nan(),
        "no estimate named anyone: no error to average"
    );
    assert_eq!(m.error_coverage, 0.0);
    assert_eq!(m.target_frames_missed, 1.0);

    assert!(s.update(&[("a", p(f64::NAN, 0.0))], &[]).is_err());
    assert!(s
        .update(&[("a", p(0.0, 0.0)), ("a", p(1.0, 0.0))], &[])
        .is_err());
    assert!(s.update(&[], &[(None, p(0.0, f64::INFINITY))]).is_err());
    assert!(IdentityScorer::new(IdentityConfig {
        gate: f64::NAN,
        target: None
    })
    .is_err());
    // Nothing recorded by the rejected frames; a scorer without frames gives NaN fractions.
    assert_eq!(s.metrics().num_identity_frames, 1);
    assert!(scorer(None).metrics().frames_all_correct.is_nan());
}

#[test]
fn name_ids_are_stable() {
    let mut n = NameIds::new();
    assert_eq!((n.id("alice"), n.id("bob"), n.id("alice")), (0, 1, 0));
    assert_eq!(n.get("bob"), Some(1));
    assert_eq!(n.get("carol"), None);
}
