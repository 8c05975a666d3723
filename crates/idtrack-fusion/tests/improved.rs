//! The improved fusion on the cases where SNNTS goes wrong, each beside SNNTS's answer.
mod common;
use common::*;
use idtrack_fusion::{IdentityFusion, ImprovedConfig, ImprovedFusion, Snnts, SnntsConfig};

fn improved() -> ImprovedFusion {
    ImprovedFusion::new(ImprovedConfig::default()).unwrap()
}
fn snnts() -> Snnts {
    Snnts::new(SnntsConfig::default()).unwrap()
}

#[test]
fn one_face_names_one_track() {
    let cam = camera();
    let tracks = [tr(1, 0.0, at(2.0, 0.0)), tr(2, 0.0, at(2.0, 8.0))];
    let faces = [face("alice", 0.0, at(2.0, 1.0))];
    let mut a = improved();
    let mut b = snnts();
    for f in [&mut a as &mut dyn IdentityFusion, &mut b] {
        f.on_tracks(s(0.0), &tracks);
        f.on_faces(s(0.0), &faces, &cam);
    }
    assert_eq!(name_of(&a, 1).as_deref(), Some("alice"));
    assert_eq!(name_of(&a, 2), None);
    assert_eq!(name_of(&b, 2).as_deref(), Some("alice"), "SNNTS names both");
}

#[test]
fn one_misrecognition_does_not_rename_but_two_consistent_faces_do() {
    let cam = camera();
    let p = at(2.0, 0.0);
    let mut a = improved();
    let mut b = snnts();
    for f in [&mut a as &mut dyn IdentityFusion, &mut b] {
        for k in 0..3 {
            let t = 0.1 * k as f64;
            f.on_tracks(s(t), &[tr(1, t, p)]);
            f.on_faces(s(t), &[face("alice", t, p)], &cam);
        }
        f.on_tracks(s(0.4), &[tr(1, 0.4, p)]);
        f.on_faces(s(0.4), &[face("bob", 0.4, p)], &cam);
    }
    assert_eq!(a.stats.assigned_faces, 4);
    assert_eq!(name_of(&a, 1).as_deref(), Some("alice"));
    assert_eq!(
        name_of(&b, 1).as_deref(),
        Some("bob"),
        "SNNTS: last writer wins"
    );
    // It really is Bob now (a swap): a second Bob face settles it.
    a.on_tracks(s(0.5), &[tr(1, 0.5, p)]);
    a.on_faces(s(0.5), &[face("bob", 0.5, p)], &cam);
    a.on_tracks(s(0.6), &[tr(1, 0.6, p)]);
    a.on_faces(s(0.6), &[face("bob", 0.6, p)], &cam);
    assert_eq!(name_of(&a, 1).as_deref(), Some("bob"));
}

#[test]
fn names_are_unique_among_tracks() {
    let cam = camera();
    let mut a = improved();
    let (l, r) = (at(2.5, 10.0), at(2.5, -10.0));
    a.on_tracks(s(0.0), &[tr(1, 0.0, l), tr(2, 0.0, r)]);
    a.on_faces(s(0.0), &[face("alice", 0.0, l)], &cam);
    a.on_faces(s(0.1), &[face("alice", 0.1, r)], &cam);
    a.on_faces(s(0.2), &[face("alice", 0.2, r)], &cam);
    let named: Vec<_> = a
        .people()
        .into_iter()
        .filter(|p| p.name.as_deref() == Some("alice"))
        .collect();
    assert_eq!(named.len(), 1);
    assert_eq!(named[0].track_id, Some(2));
}

#[test]
fn gate_depends_on_distance() {
    let cam = camera();
    // Far: a face 8 degrees off a track 6 m away is someone else (SNNTS accepts it).
    let mut a = improved();
    let mut b = snnts();
    for f in [&mut a as &mut dyn IdentityFusion, &mut b] {
        f.on_tracks(s(0.0), &[tr(1, 0.0, at(6.0, 0.0))]);
        f.on_faces(s(0.0), &[face("alice", 0.0, at(6.0, 8.0))], &cam);
    }
    assert_eq!(name_of(&a, 1), None);
    assert_eq!(name_of(&b, 1).as_deref(), Some("alice"));
    // Near: at 1 m a face 17 degrees off the track centre is still on the person (SNNTS rejects).
    let mut a = improved();
    let mut b = snnts();
    for f in [&mut a as &mut dyn IdentityFusion, &mut b] {
        f.on_tracks(s(0.0), &[tr(1, 0.0, at(1.0, 0.0))]);
        f.on_faces(s(0.0), &[face("alice", 0.0, at(1.0, 17.0))], &cam);
    }
    assert_eq!(name_of(&a, 1).as_deref(), Some("alice"));
    assert_eq!(name_of(&b, 1), None);
    let g = improved();
    assert!((g.gate_rad(0.5).to_degrees() - 20.0).abs() < 1e-9);
    assert!((g.gate_rad(20.0).to_degrees() - 4.0).abs() < 1e-9);
}

#[test]
fn face_size_tells_near_from_far_at_similar_headings() {
    let cam = camera();
    let mut a = improved();
    // Two people 7 degrees apart, at 1.5 m and 4 m. The face is the far person's.
    let near = at(1.5, 0.0);
    let far = at(4.0, 7.0);
    a.on_tracks(s(0.0), &[tr(1, 0.0, near), tr(2, 0.0, far)]);
    let mut fc = face("carol", 0.0, far);
    fc.u = cam.project(at(4.0, 3.0).0, at(4.0, 3.0).1, 1.6).unwrap().0;
    a.on_faces(s(0.0), &[fc], &cam);
    assert_eq!(name_of(&a, 2).as_deref(), Some("carol"));
    assert_eq!(name_of(&a, 1), None);
}

#[test]
fn a_hidden_head_cannot_own_the_face() {
    let cam = camera();
    let mut a = improved();
    // Bob stands right behind Alice; the face seen is Alice's, whatever its box says.
    a.on_tracks(
        s(0.0),
        &[tr(1, 0.0, at(1.5, 0.0)), tr(2, 0.0, at(3.0, 0.5))],
    );
    let mut fc = face("alice", 0.0, at(3.0, 0.5));
    fc.bbox.h = 0.0; // no size cue
    a.on_faces(s(0.0), &[fc], &cam);
    assert_eq!(name_of(&a, 1).as_deref(), Some("alice"));
    assert_eq!(name_of(&a, 2), None);
    assert_eq!(a.stats.rejected_by_occlusion, 1);
}

#[test]
fn a_lost_track_hands_its_name_to_its_successor() {
    let cam = camera();
    let mut a = improved();
    let mut b = snnts();
    let p = at(2.0, 0.0);
    for f in [&mut a as &mut dyn IdentityFusion, &mut b] {
        f.on_tracks(s(0.0), &[tr(1, 0.0, p), tr(2, 0.0, at(3.0, -20.0))]);
        f.on_faces(s(0.0), &[face("alice", 0.0, p)], &cam);
        // Track 1 is lost in an occlusion; 0.8 s later a new track starts 0.4 m away, and another
        // one far away.
        f.on_tracks(s(0.5), &[tr(2, 0.5, at(3.0, -20.0))]);
        f.on_tracks(
            s(1.3),
            &[
                tr(2, 1.3, at(3.0, -20.0)),
                tr(7, 1.3, (p.0 + 0.4, p.1)),
                tr(8, 1.3, at(5.0, 25.0)),
            ],
        );
    }
    assert_eq!(name_of(&a, 7).as_deref(), Some("alice"));
    assert_eq!(name_of(&a, 8), None);
    assert_eq!(a.stats.handovers, 1);
    assert_eq!(name_of(&b, 7), None, "SNNTS starts the new track unnamed");
}

#[test]
fn no_handover_after_the_gap() {
    let cam = camera();
    let mut a = ImprovedFusion::new(ImprovedConfig {
        elimination: false,
        ..ImprovedConfig::default()
    })
    .unwrap();
    let p = at(2.0, 0.0);
    for k in 0..3 {
        let t = 0.1 * k as f64;
        a.on_tracks(s(t), &[tr(1, t, p)]);
        a.on_faces(s(t), &[face("alice", t, p)], &cam);
    }
    a.on_tracks(s(0.5), &[]);
    a.on_tracks(s(6.0), &[tr(7, 6.0, p)]);
    assert_eq!(name_of(&a, 7), None);
    assert_eq!(a.stats.handovers, 0);
}

#[test]
fn a_name_no_track_holds_is_guessed_onto_an_unnamed_track_with_low_confidence() {
    let cam = camera();
    let mut a = improved();
    let (pa, pb) = (at(2.0, 0.0), at(3.0, -20.0));
    // Alice (track 1) and Bob (track 2) are both recognised a few times.
    for k in 0..3 {
        let t = 0.1 * k as f64;
        a.on_tracks(s(t), &[tr(1, t, pa), tr(2, t, pb)]);
        a.on_faces(s(t), &[face("alice", t, pa), face("bob", t, pb)], &cam);
    }
    // Alice's track is lost; 10 s later (past any handover) two unnamed tracks exist: one near
    // where she was last seen (7), one far off (8).
    a.on_tracks(s(0.5), &[tr(2, 0.5, pb)]);
    let far = at(5.0, 30.0);
    a.on_tracks(
        s(10.0),
        &[
            tr(2, 10.0, pb),
            tr(7, 10.0, (pa.0 + 0.8, pa.1)),
            tr(8, 10.0, far),
        ],
    );
    assert_eq!(a.stats.handovers, 0);
    let (n, c) = a.label_of(7).expect("a guess");
    assert_eq!(n, "alice");
    assert!((c - ImprovedConfig::default().elimination_confidence).abs() < 1e-12);
    assert_eq!(name_of(&a, 8), None, "one free name, one guess");
    assert_eq!(name_of(&a, 2).as_deref(), Some("bob"));
    // The guess does not hop when the other unnamed track comes nearer to where she was.
    a.on_tracks(
        s(10.1),
        &[tr(2, 10.1, pb), tr(7, 10.1, at(3.5, 15.0)), tr(8, 10.1, pa)],
    );
    assert_eq!(name_of(&a, 7).as_deref(), Some("alice"));
    assert_eq!(name_of(&a, 8), None);
    // A face settles it: track 8 is Alice after all, track 7 loses the guess.
    for k in 0..2 {
        let t = 10.2 + 0.1 * k as f64;
        a.on_tracks(s(t), &[tr(2, t, pb), tr(7, t, at(3.5, 15.0)), tr(8, t, pa)]);
        a.on_faces(s(t), &[face("alice", t, pa)], &cam);
    }
    let (n, c) = a.label_of(8).unwrap();
    assert_eq!(n, "alice");
    assert!(c > 0.4, "{c}");
    assert_eq!(name_of(&a, 7), None);
    // The follower does not follow a guess (it is below its confidence threshold).
    assert!(
        ImprovedConfig::default().elimination_confidence
            < idtrack_fusion::FollowConfig::default().min_name_confidence
    );
}

/// Exp 5: a bystander recognised once walks out of the sensors' reach; half a minute later the
/// only unnamed track is clutter (or someone else). Such guesses made most of the improved
/// fusion's 21.6 % incorrect frames there; a name is guessed only while it was held
/// recently (`elimination_max_unheld_s`), counted from when a track last held it, not from its
/// last face, and a guess made in time stays.
#[test]
fn a_name_not_held_for_long_is_not_guessed_but_a_recent_guess_stays() {
    let cam = camera();
    let (pa, pb) = (at(2.0, 0.0), at(3.0, -20.0));
    let recognise = |a: &mut ImprovedFusion| {
        for k in 0..3 {
            let t = 0.1 * k as f64;
            a.on_tracks(s(t), &[tr(1, t, pa), tr(2, t, pb)]);
            a.on_faces(s(t), &[face("alice", t, pa), face("bob", t, pb)], &cam);
        }
    };
    // Alice's track is lost at 0.5 s; a new unnamed track appears 40 s later.
    let mut a = improved();
    recognise(&mut a);
    a.on_tracks(s(0.5), &[tr(2, 0.5, pb)]);
    let late = 40.5;
    a.on_tracks(s(late), &[tr(2, late, pb), tr(7, late, (pa.0 + 0.8, pa.1))]);
    assert_eq!(name_of(&a, 2).as_deref(), Some("bob"));
    assert_eq!(
        name_of(&a, 7),
        None,
        "alice was not held for {} s",
        late - 0.5
    );
    assert_eq!(a.stats.guesses, 0);
    // Without the limit the old behaviour: the name is guessed.
    let mut b = ImprovedFusion::new(ImprovedConfig {
        elimination_max_unheld_s: f64::INFINITY,
        ..ImprovedConfig::default()
    })
    .unwrap();
    recognise(&mut b);
    b.on_tracks(s(0.5), &[tr(2, 0.5, pb)]);
    b.on_tracks(s(late), &[tr(2, late, pb), tr(7, late, (pa.0 + 0.8, pa.1))]);
    assert_eq!(name_of(&b, 7).as_deref(), Some("alice"));
    let max = ImprovedConfig::default().elimination_max_unheld_s;
    assert!((10.0..40.0).contains(&max), "{max}");

    // The clock runs from when a track last held the name: Alice's track lives on (no more
    // faces) until `max` s, and a track born `max / 2` s after its loss is guessed; the guess
    // stays on it long after the limit.
    let mut c = improved();
    recognise(&mut c);
    let mut t = 0.3;
    while t < max {
        c.on_tracks(s(t), &[tr(1, t, pa), tr(2, t, pb)]);
        t += 0.5;
    }
    assert_eq!(name_of(&c, 1).as_deref(), Some("alice"));
    c.on_tracks(s(max), &[tr(2, max, pb)]);
    let born = max + max / 2.0;
    for k in 0..=(2.0 * max) as usize {
        let t = born + k as f64;
        c.on_tracks(s(t), &[tr(2, t, pb), tr(7, t, (pa.0 + 0.8, pa.1))]);
        assert_eq!(name_of(&c, 7).as_deref(), Some("alice"), "at {t} s");
    }
    assert_eq!(c.stats.handovers, 0);
}

#[test]
fn a_single_face_is_not_enough_to_guess_from() {
    let cam = camera();
    let mut a = improved();
    let p = at(2.0, 0.0);
    a.on_tracks(s(0.0), &[tr(1, 0.0, p)]);
    a.on_faces(s(0.0), &[face("alice", 0.0, p)], &cam);
    a.on_tracks(s(0.5), &[]);
    a.on_tracks(s(6.0), &[tr(7, 6.0, p)]);
    assert_eq!(name_of(&a, 7), None);
}

#[test]
fn confidence_grows_with_consistent_faces() {
    let cam = camera();
    let mut a = improved();
    let p = at(2.0, 0.0);
    a.on_tracks(s(0.0), &[tr(1, 0.0, p)]);
    a.on_faces(s(0.0), &[face("alice", 0.0, p)], &cam);
    let c1 = a.label_of(1).unwrap().1;
    for k in 1..5 {
        let t = 0.1 * k as f64;
        a.on_tracks(s(t), &[tr(1, t, p)]);
        a.on_faces(s(t), &[face("alice", t, p)], &cam);
    }
    let c5 = a.label_of(1).unwrap().1;
    assert!(c1 > 0.5 && c5 > c1 && c5 < 1.0, "{c1} {c5}");
}

/// A face recognised while its person's track is still tentative (the tracker needs several
/// detections to confirm one) names the track once it is confirmed; without `pending_face_s`
/// the face is lost and the person stays unnamed until the next one.
fn face_before_confirmation(cfg: ImprovedConfig, confirm_at: f64) -> ImprovedFusion {
    let cam = camera();
    let mut a = ImprovedFusion::new(cfg).unwrap();
    let p = at(2.5, 5.0);
    let clutter = at(3.0, -25.0);
    let tentative = |id: u64, t: f64, q: (f64, f64)| idtrack_core::Track {
        confirmed: t >= confirm_at,
        ..tr(id, t, q)
    };
    for k in 0..=10 {
        let t = 0.1 * k as f64;
        a.on_tracks(s(t), &[tentative(1, t, p), tentative(2, t, clutter)]);
        if k == 1 {
            a.on_faces(s(t + 0.03), &[face("alice", t + 0.03, p)], &cam);
        }
    }
    for k in 11..=((confirm_at + 0.5) * 10.0).round() as usize {
        let t = 0.1 * k as f64;
        a.on_tracks(s(t), &[tentative(1, t, p), tentative(2, t, clutter)]);
    }
    a
}

#[test]
fn a_face_seen_before_its_track_is_confirmed_names_it_once_confirmed() {
    let a = face_before_confirmation(ImprovedConfig::default(), 0.6);
    assert_eq!(name_of(&a, 1).as_deref(), Some("alice"));
    assert_eq!(name_of(&a, 2), None, "the face is not at the other track");
    assert_eq!(a.stats.late_assigned_faces, 1);
    let off = face_before_confirmation(
        ImprovedConfig {
            pending_face_s: 0.0,
            ..ImprovedConfig::default()
        },
        0.6,
    );
    assert_eq!(name_of(&off, 1), None, "without it the face is lost");
    // A face older than `pending_face_s` when the track is confirmed is not used.
    let late = face_before_confirmation(ImprovedConfig::default(), 2.5);
    assert_eq!(name_of(&late, 1), None);
    assert_eq!(late.stats.late_assigned_faces, 0);
}

/// The error `ImprovedFusion::new` gives for `cfg`.
fn config_error(cfg: ImprovedConfig) -> String {
    ImprovedFusion::new(cfg).unwrap_err().to_string()
}

#[test]
fn bad_config_named() {
    let e = config_error(ImprovedConfig {
        exclusion: 1.5,
        ..ImprovedConfig::default()
    });
    assert!(e.contains("exclusion"), "{e}");
    let e = config_error(ImprovedConfig {
        swap_mix: 0.7,
        ..ImprovedConfig::default()
    });
    assert!(e.contains("swap_mix"), "{e}");
    for bad in [0.0, -1.0, f64::NAN] {
        let e = config_error(ImprovedConfig {
            elimination_max_unheld_s: bad,
            ..ImprovedConfig::default()
        });
        assert!(e.contains("elimination_max_unheld_s"), "{e}");
    }
    for bad in [-0.1, 2.5, f64::NAN] {
        let e = config_error(ImprovedConfig {
            pending_face_s: bad,
            ..ImprovedConfig::default()
        });
        assert!(e.contains("pending_face_s"), "{e}");
    }
}

/// Alice (track 1, right) and Bob (track 2, left) are named by many faces; then they meet in
/// front of the robot and walk apart again with the tracker's ids swapped (track 1 is Bob now).
/// Returns the fusion after the encounter, before any new face, and the positions after it.
fn meet_and_swap(cfg: ImprovedConfig) -> (ImprovedFusion, (f64, f64), (f64, f64)) {
    let cam = camera();
    let (right, left) = (at(2.5, -12.0), at(2.5, 12.0));
    let mut f = ImprovedFusion::new(cfg).unwrap();
    for k in 0..10 {
        let t = 0.1 * k as f64;
        f.on_tracks(s(t), &[tr(1, t, right), tr(2, t, left)]);
        f.on_faces(s(t), &[face("alice", t, right), face("bob", t, left)], &cam);
    }
    // They meet (0.2 m apart), stand together for 4 s (longer than motion can tell about) and
    // part with the ids swapped: no face meanwhile.
    let (mid_r, mid_l) = (at(2.5, -2.0), at(2.5, 2.0));
    for k in 10..60 {
        let t = 0.1 * k as f64;
        let (p1, p2) = if k < 50 {
            (mid_r, mid_l)
        } else {
            (left, right)
        };
        f.on_tracks(s(t), &[tr(1, t, p1), tr(2, t, p2)]);
    }
    (f, left, right)
}

fn confidence_of(f: &ImprovedFusion, id: u64) -> f64 {
    f.people()
        .into_iter()
        .find(|p| p.track_id == Some(id))
        .map_or(0.0, |p| p.name_confidence)
}

#[test]
fn a_close_encounter_puts_both_names_in_doubt_until_a_face_settles_it() {
    let cam = camera();
    let (mut f, left, right) = meet_and_swap(ImprovedConfig::default());
    assert_eq!(f.stats.encounters, 1, "one encounter, counted once");
    // Standing together longer than motion can tell about: the names stay (no face says
    // otherwise) but neither is trusted: a follower would look.
    assert_eq!(name_of(&f, 1).as_deref(), Some("alice"));
    assert_eq!(name_of(&f, 2).as_deref(), Some("bob"));
    let cap = f.config().swap_confidence;
    assert!(confidence_of(&f, 1) <= cap && confidence_of(&f, 2) <= cap);
    assert!(f.in_doubt(1) && f.in_doubt(2));
    // One face of Bob on track 1 (on the left now) swaps the names back and ends the doubt.
    f.on_tracks(s(6.0), &[tr(1, 6.0, left), tr(2, 6.0, right)]);
    f.on_faces(s(6.0), &[face("bob", 6.0, left)], &cam);
    assert_eq!(name_of(&f, 1).as_deref(), Some("bob"));
    assert_eq!(name_of(&f, 2).as_deref(), Some("alice"));
    assert!(!f.in_doubt(1) && !f.in_doubt(2));
    assert!(confidence_of(&f, 1) > 0.4 && confidence_of(&f, 2) > 0.4);
}

#[test]
fn without_the_encounter_rule_the_swapped_names_stay_confident() {
    let cam = camera();
    let cfg = ImprovedConfig {
        swap_radius_m: 0.0,
        ..ImprovedConfig::default()
    };
    let (mut f, left, right) = meet_and_swap(cfg);
    assert_eq!(f.stats.encounters, 0);
    assert!(
        confidence_of(&f, 1) > 0.9,
        "Alice's name sits on Bob, trusted"
    );
    f.on_tracks(s(6.0), &[tr(1, 6.0, left), tr(2, 6.0, right)]);
    f.on_faces(s(6.0), &[face("bob", 6.0, left)], &cam);
    assert_eq!(
        name_of(&f, 1).as_deref(),
        Some("alice"),
        "one face is not enough"
    );
}

/// Alice (track 1) walks left at 1 m/s, Bob (track 2) right, 0.3 m apart in depth: they pass
/// within the encounter radius. `swap`: after the meeting the tracker's ids change paths.
fn walk_past(swap: bool) -> ImprovedFusion {
    use idtrack_fusion::history::track;
    let cam = camera();
    let mut f = improved();
    let at_t = |id: u64, t: f64| {
        let w = (t - 1.0).max(0.0);
        let crossed = swap && w > 1.5;
        let alice = id == 1;
        if alice != crossed {
            track(id, s(t), 2.5, -1.5 + w, 0.0, 1.0)
        } else {
            track(id, s(t), 2.8, 1.5 - w, 0.0, -1.0)
        }
    };
    for k in 0..10 {
        let t = 0.1 * k as f64;
        let (a, b) = (at_t(1, t), at_t(2, t));
        f.on_tracks(s(t), &[a.clone(), b.clone()]);
        let faces = [face("alice", t, (a.x, a.y)), face("bob", t, (b.x, b.y))];
        f.on_faces(s(t), &faces, &cam);
    }
    for k in 10..40 {
        let t = 0.1 * k as f64;
        f.on_tracks(s(t), &[at_t(1, t), at_t(2, t)]);
        if k == 25 {
            // While they pass nothing is doubted yet (the robot keeps following).
            assert!(!f.in_doubt(1) && !f.in_doubt(2));
        }
    }
    assert_eq!(f.stats.encounters, 1);
    f
}

#[test]
fn people_walking_past_each_other_keep_their_names_by_motion() {
    let f = walk_past(false);
    assert_eq!(f.stats.encounters_kept_by_motion, 1);
    assert!(!f.in_doubt(1) && !f.in_doubt(2), "no face needed");
    assert_eq!(name_of(&f, 1).as_deref(), Some("alice"));
    assert!(confidence_of(&f, 1) > 0.4);
}

#[test]
fn a_tracker_swap_against_the_motion_swaps_the_names_back() {
    let f = walk_past(true);
    assert_eq!(f.stats.encounters_swapped_by_motion, 1);
    // Track 1 walks Bob's path now: it carries Bob's name, still in doubt until a face.
    assert_eq!(name_of(&f, 1).as_deref(), Some("bob"));
    assert_eq!(name_of(&f, 2).as_deref(), Some("alice"));
    assert!(f.in_doubt(1) && f.in_doubt(2));
}

/// Alice (track 1) is recognised; Bob walks on track 2 at the same time, 2 m away, and his
/// face is never seen. Alice walks out of the tracker's reach. Returns the fusion then, with a
/// new track (7) born 2 s later where Alice left.
fn seen_apart(apart: bool) -> (ImprovedFusion, f64) {
    let cam = camera();
    let mut a = ImprovedFusion::new(ImprovedConfig {
        elimination_apart: apart,
        ..ImprovedConfig::default()
    })
    .unwrap();
    let (pa, pb) = (at(3.0, -15.0), at(2.0, 40.0));
    for k in 0..20 {
        let t = 0.1 * k as f64;
        a.on_tracks(s(t), &[tr(1, t, pa), tr(2, t, pb)]);
        if k < 3 {
            a.on_faces(s(t), &[face("alice", t, pa)], &cam);
        }
    }
    // Alice gone, past the handover: only Bob's track is left.
    let mut t = 2.0;
    while t < 8.0 {
        a.on_tracks(s(t), &[tr(2, t, pb)]);
        t += 0.5;
    }
    let bob_named = name_of(&a, 2).is_some() as u8 as f64;
    a.on_tracks(s(8.0), &[tr(2, 8.0, pb), tr(7, 8.0, pa)]);
    (a, bob_named)
}

#[test]
fn a_name_is_not_guessed_onto_a_track_seen_apart_from_its_holder() {
    let (a, bob_named) = seen_apart(true);
    assert_eq!(
        bob_named, 0.0,
        "Bob's track was seen beside Alice's: not her"
    );
    assert_eq!(name_of(&a, 2), None);
    // A track born after she left may be her.
    assert_eq!(name_of(&a, 7).as_deref(), Some("alice"));
    // Without the rule her name went to Bob's track, the only unnamed one, as soon as she left.
    let (b, bob_named) = seen_apart(false);
    assert_eq!(bob_named, 1.0);
    assert_eq!(name_of(&b, 2).as_deref(), Some("alice"));
}

/// Track 1 is named Alice by her faces while track 2 walks 2.5 m away, unnamed: track 2 is
/// marked "not Alice". Then faces show track 1 is Carol (the tracker had swapped). Returns the
/// fusion after a few more scans of both.
fn holder_renamed(revoke: bool) -> ImprovedFusion {
    let cam = camera();
    let mut a = ImprovedFusion::new(ImprovedConfig {
        elimination_apart_revoke: revoke,
        ..ImprovedConfig::default()
    })
    .unwrap();
    let (p1, p2) = (at(2.0, -10.0), at(3.0, 40.0));
    let mut t = 0.0;
    for k in 0..40 {
        a.on_tracks(s(t), &[tr(1, t, p1), tr(2, t, p2)]);
        if k < 4 {
            a.on_faces(s(t), &[face("alice", t, p1)], &cam);
        } else if (10..20).contains(&k) {
            a.on_faces(s(t), &[face("carol", t, p1)], &cam);
        }
        t += 0.1;
    }
    a
}

#[test]
fn a_holder_renamed_by_its_faces_withdraws_its_seen_apart_marks() {
    let a = holder_renamed(true);
    assert_eq!(name_of(&a, 1).as_deref(), Some("carol"));
    assert!(a.stats.apart_revoked >= 1);
    // Alice is free and her wrong holder's mark is gone: the only unnamed track may be her.
    assert_eq!(name_of(&a, 2).as_deref(), Some("alice"));
    // Without the withdrawal the wrong holder's mark keeps her name off that track.
    let b = holder_renamed(false);
    assert_eq!(name_of(&b, 1).as_deref(), Some("carol"));
    assert_eq!(b.stats.apart_revoked, 0);
    assert_eq!(name_of(&b, 2), None);
}
