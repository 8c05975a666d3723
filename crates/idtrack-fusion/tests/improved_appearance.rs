//! The improved fusion's appearance cue (change 12) on scripted tracks, faces and appearances:
//! a name's clothing colour is learnt while a face names a track, and names a track that comes
//! back without a face; a different colour names nothing.
mod common;
use common::{at, camera, face, s, tr};
use idtrack_fusion::{
    AppearanceDescriptor, IdentityFusion, ImprovedConfig, ImprovedFusion, RegionColour,
};

fn look(torso: [f64; 2], legs: [f64; 2], ratio: f64, wobble: f64) -> AppearanceDescriptor {
    let region = |c: [f64; 2], b: f64| RegionColour {
        chroma: [c[0] + wobble, c[1] - wobble],
        brightness: b,
        pixels: 400,
    };
    AppearanceDescriptor {
        torso: region(torso, 300.0 * ratio),
        legs: Some(region(legs, 300.0)),
    }
}

/// Alice's red shirt, Bob's blue one, Carol's green one (as the simulator's shirts: chromaticity
/// differences of 0.1-0.3, where one person's spread is ~0.01).
fn alice(w: f64) -> AppearanceDescriptor {
    look([0.50, 0.29], [0.33, 0.33], 1.2, w)
}
fn bob(w: f64) -> AppearanceDescriptor {
    look([0.20, 0.27], [0.30, 0.30], 1.5, w)
}
fn carol(w: f64) -> AppearanceDescriptor {
    look([0.25, 0.50], [0.33, 0.33], 1.2, w)
}

/// Alice (track 1, at `pa`) and Bob (track 2, at `pb`) for 2 s at 30 Hz: their colours in every
/// image, their faces in every sixth.
fn learn_alice_and_bob(cfg: ImprovedConfig, pa: (f64, f64), pb: (f64, f64)) -> ImprovedFusion {
    let cam = camera();
    let mut f = ImprovedFusion::new(cfg).unwrap();
    for k in 0..60 {
        let t = k as f64 / 30.0;
        let w = 0.005 * ((k % 5) as f64 - 2.0);
        f.on_tracks(s(t), &[tr(1, t, pa), tr(2, t, pb)]);
        if k % 6 == 0 {
            f.on_faces(s(t), &[face("alice", t, pa), face("bob", t, pb)], &cam);
        }
        f.on_appearance(s(t), &[(1, alice(w)), (2, bob(w))]);
    }
    f
}

/// Alice (track 1) and Bob (track 2) are recognised for 2 s at 30 Hz while their colours are
/// measured; Alice then walks out of the sensors' reach (track 1 ends at 2.5 s). At 10 s (past
/// any handover) track 7 appears elsewhere, its face not seen, wearing `returning`; its colours
/// are measured for 1 s. Returns the fusion at 11 s.
fn leave_and_return(
    cfg: ImprovedConfig,
    returning: fn(f64) -> AppearanceDescriptor,
) -> ImprovedFusion {
    let (pa, pb) = (at(2.0, 0.0), at(3.0, -20.0));
    let mut f = learn_alice_and_bob(cfg, pa, pb);
    f.on_tracks(s(2.5), &[tr(2, 2.5, pb)]);
    let pr = at(2.5, 25.0);
    for k in 0..30 {
        let t = 10.0 + k as f64 / 30.0;
        let w = 0.005 * ((k % 5) as f64 - 2.0);
        f.on_tracks(s(t), &[tr(2, t, pb), tr(7, t, pr)]);
        f.on_appearance(s(t), &[(2, bob(w)), (7, returning(w))]);
    }
    f
}

fn on() -> ImprovedConfig {
    ImprovedConfig {
        appearance: true,
        ..ImprovedConfig::default()
    }
}

#[test]
fn a_returning_person_is_named_by_their_clothes() {
    let f = leave_and_return(on(), alice);
    let (_, learnt) = f.name_appearance("alice").expect("alice's colours learnt");
    assert!(learnt >= 30, "{learnt}");
    // Named by evidence, with a confidence the follower acts on (>= 0.4): not a guess (0.2).
    let (name, conf) = f.label_of(7).expect("track 7 named");
    assert_eq!(name, "alice");
    assert!(conf >= 0.4, "confidence {conf}");
    assert!(f.evidence_of(7, "alice") >= f.config().min_evidence);
    assert!(f.stats.appearance_namings >= 1);
    // Bob keeps his name; nothing went to his track.
    assert_eq!(f.label_of(2).map(|l| l.0), Some("bob"));
    let p = f.people();
    assert_eq!(
        p.iter()
            .filter(|p| p.name.as_deref() == Some("alice"))
            .count(),
        1
    );
}

#[test]
fn without_the_cue_the_returning_person_is_only_guessed() {
    let f = leave_and_return(ImprovedConfig::default(), alice);
    assert!(!f.config().appearance, "off by default");
    assert_eq!(f.evidence_of(7, "alice"), 0.0);
    // Elimination still guesses the free name, below the follower's threshold.
    let conf = f.label_of(7).map_or(0.0, |l| l.1);
    assert!(conf < 0.4, "{conf}");
    assert_eq!(f.stats.appearance_learnt, 0);
}

#[test]
fn someone_dressed_differently_is_not_named() {
    let f = leave_and_return(on(), carol);
    assert_eq!(f.evidence_of(7, "alice"), 0.0);
    assert_eq!(f.evidence_of(7, "bob"), 0.0);
    assert_eq!(f.stats.appearance_matches, 0);
    let conf = f.label_of(7).map_or(0.0, |l| l.1);
    assert!(conf < 0.4, "a guess at most: {conf}");
}

#[test]
fn someone_dressed_like_a_person_in_view_is_not_given_that_name() {
    // Track 7 wears Bob's colours while Bob's track holds his name by his faces.
    let f = leave_and_return(on(), bob);
    assert_eq!(f.evidence_of(7, "bob"), 0.0);
    assert_eq!(f.label_of(2).map(|l| l.0), Some("bob"));
}

#[test]
fn a_face_overrides_the_colour() {
    let cam = camera();
    let mut f = leave_and_return(on(), alice);
    // Track 7's face turns out to be Carol's: two faces rename it.
    let pr = at(2.5, 25.0);
    let pb = at(3.0, -20.0);
    for k in 0..2 {
        let t = 11.0 + 0.2 * k as f64;
        f.on_tracks(s(t), &[tr(2, t, pb), tr(7, t, pr)]);
        f.on_faces(s(t), &[face("carol", t, pr)], &cam);
    }
    assert_eq!(f.label_of(7).map(|l| l.0), Some("carol"));
}

#[test]
fn bad_appearance_config_is_named() {
    for (cfg, field) in [
        (
            ImprovedConfig {
                appearance_max_distance: f64::NAN,
                ..on()
            },
            "appearance_max_distance",
        ),
        (
            ImprovedConfig {
                appearance_min_name_images: 0,
                ..on()
            },
            "appearance_min_name_images",
        ),
        (
            ImprovedConfig {
                appearance_learn_min_confidence: 1.5,
                ..on()
            },
            "appearance_learn_min_confidence",
        ),
        (
            ImprovedConfig {
                appearance_regions: idtrack_fusion::AppearanceConfig {
                    stride: 0,
                    ..Default::default()
                },
                ..on()
            },
            "stride",
        ),
    ] {
        let e = ImprovedFusion::new(cfg).unwrap_err().to_string();
        assert!(e.contains(field), "{e}");
    }
}

/// Alice (track 1) and Bob (track 2) are learnt for 2 s, then stand together (0.3 m apart) for
/// 4 s, longer than motion can tell (`swap_motion_max_s`), and part: both names in doubt. Then
/// for 1 s track 1 wears `one` and track 2 wears `two`, no face.
fn meet_and_part(
    cfg: ImprovedConfig,
    one: fn(f64) -> AppearanceDescriptor,
    two: fn(f64) -> AppearanceDescriptor,
) -> (ImprovedFusion, bool) {
    let (pa, pb) = (at(2.0, 15.0), at(2.0, -15.0));
    let mut f = learn_alice_and_bob(cfg, pa, pb);
    let m = at(2.0, 0.0);
    for k in 0..40 {
        let t = 2.0 + 0.1 * k as f64;
        f.on_tracks(
            s(t),
            &[tr(1, t, (m.0, m.1 + 0.15)), tr(2, t, (m.0, m.1 - 0.15))],
        );
    }
    let mut doubt = false;
    for k in 0..30 {
        let t = 6.0 + k as f64 / 30.0;
        let w = 0.005 * ((k % 5) as f64 - 2.0);
        f.on_tracks(s(t), &[tr(1, t, pa), tr(2, t, pb)]);
        doubt |= f.in_doubt(1) && f.in_doubt(2);
        f.on_appearance(s(t), &[(1, one(w)), (2, two(w))]);
    }
    (f, doubt)
}

#[test]
fn a_doubt_after_an_encounter_is_settled_by_the_clothes() {
    // The ids kept: the doubt ends, names as they were.
    let (f, doubted) = meet_and_part(on(), alice, bob);
    assert!(doubted, "the encounter put both names in doubt");
    assert!(!f.in_doubt(1) && !f.in_doubt(2));
    assert_eq!(f.label_of(1).map(|l| l.0), Some("alice"));
    assert_eq!(f.label_of(2).map(|l| l.0), Some("bob"));
    assert_eq!(f.stats.appearance_doubt_kept, 1);
    // The tracker swapped them: track 1 now wears Bob's clothes; the names are exchanged.
    let (f, _) = meet_and_part(on(), bob, alice);
    assert!(!f.in_doubt(1) && !f.in_doubt(2));
    assert_eq!(f.label_of(1).map(|l| l.0), Some("bob"));
    assert_eq!(f.label_of(2).map(|l| l.0), Some("alice"));
    assert_eq!(f.stats.appearance_doubt_swapped, 1);
    // Without it a face is needed: the doubt stays.
    let (f, _) = meet_and_part(
        ImprovedConfig {
            appearance_settles_doubt: false,
            ..on()
        },
        bob,
        alice,
    );
    assert!(f.in_doubt(1) && f.in_doubt(2));
    // Clothes that match neither name settle nothing.
    let (f, _) = meet_and_part(on(), carol, carol);
    assert!(f.in_doubt(1) && f.in_doubt(2));
}
