//! The paper's baselines: faces placed by depth, and tracks named once at the first frame.
mod common;
use common::*;
use idtrack_core::{DepthData, DepthImage, Stamp};
use idtrack_fusion::{FaceDepth, FaceDepthConfig, FirstFrameConfig, FirstFrameIds, IdentityFusion};
use nalgebra::Point3;

/// A depth image of a wall at 5 m with a head (a sphere of radius 0.1 m) at base-frame `head`.
fn depth_with_head(head: Point3<f64>, noise_seed: u64) -> DepthImage {
    let cam = camera();
    let (w, h) = (cam.info.width, cam.info.height);
    let mut data = vec![0f32; (w * h) as usize];
    let to_opt = cam.mount.optical_to_base().inverse();
    let c = to_opt * head;
    let mut rng = noise_seed;
    for v in 0..h {
        for u in 0..w {
            // Ray through the pixel (optical frame, z = 1).
            let d = cam.info.unproject(u as f64, v as f64, 1.0).coords;
            let dn = d.normalize();
            let b = dn.dot(&c.coords);
            let disc = b * b - (c.coords.norm_squared() - 0.1 * 0.1);
            let z = if disc >= 0.0 {
                (b - disc.sqrt()) * dn.z
            } else {
                5.0
            };
            rng = rng
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let n = ((rng >> 33) as f64 / (1u64 << 31) as f64 - 0.5) * 0.02 * z;
            // Some holes.
            data[(v * w + u) as usize] = if (rng >> 20).is_multiple_of(17) {
                0.0
            } else {
                (z + n) as f32
            };
        }
    }
    DepthImage {
        stamp: Stamp::ZERO,
        width: w,
        height: h,
        data: DepthData::F32(data),
    }
}

#[test]
fn face_depth_places_the_head_not_the_background() {
    let cam = camera();
    let base = FaceDepth::new(FaceDepthConfig::default()).unwrap();
    for &(range, deg) in &[(1.5, 0.0), (2.5, 15.0), (4.0, -20.0)] {
        let (x, y) = at(range, deg);
        let head = Point3::new(x, y, 1.6);
        let depth = depth_with_head(head, 7);
        let mut f = face("alice", 0.0, (x, y));
        // A generous detector box: half of it is background.
        f.bbox.x -= f.bbox.w * 0.5;
        f.bbox.w *= 2.0;
        let p = base.locate(&f, &depth, &cam).expect("located");
        let err = (p.x - x).hypot(p.y - y);
        assert!(err < 0.08, "range {range} deg {deg}: error {err}");
        assert!((p.z - 1.6).abs() < 0.1);
    }
}

#[test]
fn face_depth_reports_only_recent_frames_and_counts_missing_depth() {
    let cam = camera();
    let mut base = FaceDepth::new(FaceDepthConfig::default()).unwrap();
    let (x, y) = at(2.0, 0.0);
    let depth = depth_with_head(Point3::new(x, y, 1.6), 3);
    base.on_frame(
        Stamp::ZERO,
        &[
            face("alice", 0.0, (x, y)),
            face("unknown", 0.0, at(2.0, 20.0)),
        ],
        Some(&depth),
        &cam,
    );
    let p = base.people(s(0.1));
    assert_eq!(p.len(), 1);
    assert_eq!(p[0].name.as_deref(), Some("alice"));
    assert!(p[0].track_id.is_none());
    assert!(
        base.people(s(1.0)).is_empty(),
        "no memory beyond the last image"
    );
    // No depth pixels: skipped and counted.
    let empty = DepthImage {
        data: DepthData::U16Mm(vec![0; (cam.info.width * cam.info.height) as usize]),
        ..depth.clone()
    };
    base.on_frame(
        Stamp::ZERO,
        &[face("alice", 0.0, (x, y))],
        Some(&empty),
        &cam,
    );
    assert_eq!(base.stats.no_depth, 1);
    assert!(base.people(Stamp::ZERO).is_empty());
    // A depth image of the wrong size: no panic, nothing located.
    let wrong = DepthImage {
        width: 10,
        ..depth.clone()
    };
    base.on_frame(
        Stamp::ZERO,
        &[face("alice", 0.0, (x, y))],
        Some(&wrong),
        &cam,
    );
    assert_eq!(base.stats.no_depth, 2);
    // No depth image near in time.
    base.on_frame(s(5.0), &[face("alice", 5.0, (x, y))], Some(&depth), &cam);
    assert_eq!(base.stats.no_depth_image, 1);
}

#[test]
fn face_depth_keeps_one_person_per_name() {
    let cam = camera();
    let mut base = FaceDepth::new(FaceDepthConfig::default()).unwrap();
    let (x, y) = at(2.0, 0.0);
    let depth = depth_with_head(Point3::new(x, y, 1.6), 3);
    let mut weak = face("alice", 0.0, at(2.0, 25.0));
    weak.score = 0.5;
    base.on_frame(
        Stamp::ZERO,
        &[weak, face("alice", 0.0, (x, y))],
        Some(&depth),
        &cam,
    );
    let p = base.people(Stamp::ZERO);
    assert_eq!(p.len(), 1);
    assert!((p[0].y - y).abs() < 0.1);
    assert_eq!(base.stats.duplicate_names, 1);
}

#[test]
fn first_frame_ids_are_given_once_and_never_corrected() {
    let mut b = FirstFrameIds::new(FirstFrameConfig::default()).unwrap();
    let (l, r) = ((2.0, 1.0), (2.0, -1.0));
    b.on_tracks(s(0.0), &[tr(1, 0.0, l), tr(2, 0.0, r)]);
    assert!(!b.wants_labels(), "waits for the tracker to settle");
    b.on_tracks(
        s(1.0),
        &[tr(1, 1.0, l), tr(2, 1.0, r), tr(3, 1.0, (6.0, 0.0))],
    );
    assert!(b.wants_labels());
    b.label(&[("alice".into(), 2.1, 0.9), ("bob".into(), 1.9, -1.1)]);
    assert!(!b.wants_labels());
    let name = |b: &FirstFrameIds, id| {
        b.people()
            .into_iter()
            .find(|p| p.track_id == Some(id))
            .and_then(|p| p.name)
    };
    assert_eq!(name(&b, 1).as_deref(), Some("alice"));
    assert_eq!(name(&b, 2).as_deref(), Some("bob"));
    assert_eq!(name(&b, 3), None, "nobody there");
    // Faces are ignored; the tracker swapping ids is never corrected; a new track stays unnamed.
    b.on_faces(s(2.0), &[face("bob", 2.0, at(2.0, 0.0))], &camera());
    b.on_tracks(s(2.0), &[tr(1, 2.0, r), tr(2, 2.0, l)]);
    assert_eq!(name(&b, 1).as_deref(), Some("alice"));
    b.on_tracks(s(3.0), &[tr(9, 3.0, l)]);
    assert_eq!(name(&b, 9), None);
}
