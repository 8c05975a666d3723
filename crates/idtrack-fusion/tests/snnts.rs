//! SNNTS on scripted cases (issue 6): the gate, two faces near one track, a face turned away, a
//! crossing that swaps tracks, and matching at the face's stamp.
mod common;
use common::*;
use idtrack_fusion::{IdentityFusion, Snnts, SnntsConfig};

fn snnts() -> Snnts {
    Snnts::new(SnntsConfig::default()).unwrap()
}

#[test]
fn face_outside_the_gate_does_not_name() {
    let cam = camera();
    let mut f = snnts();
    f.on_tracks(s(0.0), &[tr(1, 0.0, at(2.0, 0.0))]);
    f.on_faces(s(0.0), &[face("alice", 0.0, at(2.0, 16.0))], &cam);
    assert_eq!(name_of(&f, 1), None);
    f.on_faces(s(0.0), &[face("alice", 0.0, at(2.0, 14.0))], &cam);
    assert_eq!(name_of(&f, 1).as_deref(), Some("alice"));
}

#[test]
fn unknown_faces_are_ignored() {
    let cam = camera();
    let mut f = snnts();
    f.on_tracks(s(0.0), &[tr(1, 0.0, at(2.0, 0.0))]);
    f.on_faces(s(0.0), &[face("unknown", 0.0, at(2.0, 0.0))], &cam);
    assert_eq!(name_of(&f, 1), None);
    assert_eq!(f.stats.skipped_faces, 1);
}

#[test]
fn two_faces_near_one_track_nearest_heading_wins() {
    let cam = camera();
    let mut f = snnts();
    f.on_tracks(s(0.0), &[tr(1, 0.0, at(3.0, 0.0))]);
    f.on_faces(
        s(0.0),
        &[
            face("alice", 0.0, at(3.0, 6.0)),
            face("bob", 0.0, at(3.0, -2.0)),
        ],
        &cam,
    );
    assert_eq!(name_of(&f, 1).as_deref(), Some("bob"));
}

#[test]
fn one_face_names_every_track_in_its_gate_as_the_paper_does() {
    // The paper's per-track argmin: two people 8 degrees apart both take the one visible face.
    let cam = camera();
    let mut f = snnts();
    f.on_tracks(
        s(0.0),
        &[tr(1, 0.0, at(2.0, 0.0)), tr(2, 0.0, at(2.0, 8.0))],
    );
    f.on_faces(s(0.0), &[face("alice", 0.0, at(2.0, 1.0))], &cam);
    assert_eq!(name_of(&f, 1).as_deref(), Some("alice"));
    assert_eq!(name_of(&f, 2).as_deref(), Some("alice"));
}

#[test]
fn face_turned_away_for_three_seconds_keeps_the_name() {
    let cam = camera();
    let mut f = snnts();
    f.on_tracks(s(0.0), &[tr(1, 0.0, at(2.0, 0.0))]);
    f.on_faces(s(0.0), &[face("alice", 0.0, at(2.0, 0.0))], &cam);
    // 3 s of walking sideways with the face away: tracker at 10 Hz, images without faces at 15 Hz.
    for k in 1..=30 {
        let t = k as f64 * 0.1;
        f.on_tracks(s(t), &[tr(1, t, at(2.0, -10.0 * t))]);
        f.on_faces(s(t + 0.05), &[], &cam);
        assert_eq!(name_of(&f, 1).as_deref(), Some("alice"), "at {t}");
    }
}

#[test]
fn crossing_swaps_tracks_and_the_next_face_fixes_it() {
    let cam = camera();
    let mut f = snnts();
    let left = at(2.5, 12.0);
    let right = at(2.5, -12.0);
    f.on_tracks(s(0.0), &[tr(1, 0.0, left), tr(2, 0.0, right)]);
    f.on_faces(
        s(0.0),
        &[face("alice", 0.0, left), face("bob", 0.0, right)],
        &cam,
    );
    assert_eq!(name_of(&f, 1).as_deref(), Some("alice"));
    assert_eq!(name_of(&f, 2).as_deref(), Some("bob"));
    // Alice and Bob cross, and the tracker swaps its ids in the crossing: afterwards Bob is on the
    // left under track 1 and Alice on the right under track 2.
    f.on_tracks(s(1.0), &[tr(1, 1.0, left), tr(2, 1.0, right)]);
    // Faces turned away during the crossing: the names are now wrong.
    assert_eq!(name_of(&f, 1).as_deref(), Some("alice"));
    // The next faces fix it.
    f.on_faces(
        s(1.0),
        &[face("bob", 1.0, left), face("alice", 1.0, right)],
        &cam,
    );
    assert_eq!(name_of(&f, 1).as_deref(), Some("bob"));
    assert_eq!(name_of(&f, 2).as_deref(), Some("alice"));
    assert_eq!(f.stats.renames, 4);
}

#[test]
fn faces_match_tracks_at_the_face_stamp_not_the_latest_output() {
    let cam = camera();
    let mut f = snnts();
    // A walks quickly from -5 to +10 degrees while B stands at 0.
    f.on_tracks(
        s(0.0),
        &[tr(1, 0.0, at(2.0, -5.0)), tr(2, 0.0, at(2.0, 0.0))],
    );
    f.on_tracks(
        s(0.2),
        &[tr(1, 0.2, at(2.0, 10.0)), tr(2, 0.2, at(2.0, 0.0))],
    );
    // The recogniser is slow: the faces of the image at t = 0 arrive now.
    f.on_faces(
        s(0.0),
        &[
            face("alice", 0.0, at(2.0, -5.0)),
            face("bob", 0.0, at(2.0, 0.0)),
        ],
        &cam,
    );
    assert_eq!(name_of(&f, 1).as_deref(), Some("alice"));
    assert_eq!(name_of(&f, 2).as_deref(), Some("bob"));
}

#[test]
fn camera_mount_offset_matters_up_close() {
    // A camera 0.4 m to the left of the base origin. A person 0.8 m ahead of the base is 27
    // degrees to the right of the camera: matching in the base frame would accept a face at
    // heading 0 (the base's view); in the camera frame it is out of the gate.
    let mut cam = camera();
    cam.mount.y = 0.4;
    cam.mount.x = 0.0;
    let mut f = snnts();
    f.on_tracks(s(0.0), &[tr(1, 0.0, (0.8, 0.0))]);
    let (u, _) = cam.project(3.0, 0.4, 1.6).unwrap();
    let mut fc = face("alice", 0.0, at(2.0, 0.0));
    fc.u = u;
    f.on_faces(s(0.0), &[fc], &cam);
    assert_eq!(name_of(&f, 1), None);
}

#[test]
fn theta_thres_from_the_config_sets_the_gate() {
    // A face 20 degrees from the track: inside a 25 degree gate, outside the paper's 15.
    let cam = camera();
    let cfg: SnntsConfig = toml::from_str("theta_thres_deg = 25.0").unwrap();
    assert_eq!(cfg.history_s, SnntsConfig::default().history_s);
    let mut wide = Snnts::new(cfg).unwrap();
    let mut paper = snnts();
    for f in [&mut wide, &mut paper] {
        f.on_tracks(s(0.0), &[tr(1, 0.0, at(2.0, 0.0))]);
        f.on_faces(s(0.0), &[face("alice", 0.0, at(2.0, 20.0))], &cam);
    }
    assert_eq!(name_of(&wide, 1).as_deref(), Some("alice"));
    assert_eq!(name_of(&paper, 1), None);
    assert_eq!(paper.stats.namings, 0);
}

#[test]
fn bad_config_is_an_error_naming_the_field() {
    let e = Snnts::new(SnntsConfig {
        theta_thres_deg: f64::NAN,
        ..SnntsConfig::default()
    })
    .unwrap_err()
    .to_string();
    assert!(e.contains("theta_thres_deg"), "{e}");
}

#[test]
fn non_finite_input_is_skipped() {
    let cam = camera();
    let mut f = snnts();
    let mut bad = tr(2, 0.0, at(2.0, 0.0));
    bad.x = f64::INFINITY;
    f.on_tracks(s(0.0), &[tr(1, 0.0, at(2.0, 0.0)), bad]);
    let mut nan_face = face("bob", 0.0, at(2.0, 0.0));
    nan_face.u = f64::NAN;
    f.on_faces(s(0.0), &[nan_face, face("alice", 0.0, at(2.0, 0.0))], &cam);
    let people = f.people();
    assert_eq!(people.len(), 1);
    assert_eq!(people[0].name.as_deref(), Some("alice"));
}
