//! The track-guided search's head regions on rendered simulator frames: every face the simulator
//! pastes lies inside the region projected from its person's base-frame position (the tracker's
//! view, here taken from the ground truth), through the camera mount.

use idtrack_core::{RunMessage, SensorMessage};
use idtrack_fusion::CameraGeometry;
use idtrack_pipeline::face_search::project_head;
use idtrack_pipeline::{TrackHint, TrackSearchSettings};
use idtrack_sim::{GroundTruthController, Scenario, Simulator};

#[test]
fn every_pasted_face_lies_in_its_persons_projected_head_region() {
    let s = TrackSearchSettings::default();
    let (mut faces, mut inside, mut area, mut frames) = (0, 0, 0u64, 0u64);
    for exp in ["exp5", "exp5_crossing", "exp3"] {
        let mut sc = Scenario::builtin(exp).unwrap();
        sc.duration_s = 40.0;
        sc.camera.rate_hz = 5.0;
        let mut sim = Simulator::new(&sc, 2).unwrap();
        let cam = CameraGeometry::new(sim.camera_info(), sim.camera_mount());
        let mut ctrl = GroundTruthController::for_scenario(&sc);
        while !sim.is_done() {
            let msgs = sim.step(&mut ctrl);
            let image = msgs
                .iter()
                .any(|m| matches!(m, RunMessage::Sensor(SensorMessage::Rgb(_))));
            let Some(gt) = msgs.iter().find_map(|m| match m {
                RunMessage::GroundTruth(g) => Some(g),
                _ => None,
            }) else {
                continue;
            };
            if !image {
                continue;
            }
            frames += 1;
            let people = gt.people_in_base();
            for ((id, name, x, y), b) in people.iter().zip(sim.face_boxes()) {
                let Some(b) = b else { continue };
                let hint = TrackHint {
                    id: *id as u64,
                    x: *x,
                    y: *y,
                    vx: 0.0,
                    vy: 0.0,
                    stamp: gt.stamp,
                    named: false,
                    in_doubt: false,
                    coasting: false,
                };
                faces += 1;
                let Some(h) = project_head(&hint, gt.stamp, &cam, &s) else {
                    panic!("{exp} {name} at ({x:.2}, {y:.2}): face {b:?} but no region");
                };
                area += h.rect.area();
                let (u, v) = b.centre();
                // The pasted box may run off the image; the region is clipped to it.
                let (w, ht) = (cam.info.width as f64, cam.info.height as f64);
                let ok = b.x.max(0.0) >= h.rect.x0 as f64 - 1.0
                    && (b.x + b.w).min(w) <= h.rect.x1 as f64 + 1.0
                    && b.y.max(0.0) >= h.rect.y0 as f64 - 1.0
                    && (b.y + b.h).min(ht) <= h.rect.y1 as f64 + 1.0;
                inside += usize::from(ok);
                assert!(
                    h.rect
                        .contains(u.clamp(0.0, w - 1.0), v.clamp(0.0, ht - 1.0)),
                    "{exp} {name} at ({x:.2}, {y:.2}): face {b:?} centre outside {:?}",
                    h.rect
                );
            }
        }
    }
    eprintln!("{faces} faces in {frames} frames, {inside} wholly inside their region");
    assert!(faces >= 200, "too few pasted faces: {faces}");
    assert_eq!(inside, faces, "faces wholly inside their region");
    // The regions are a fraction of the image per face (the point of the search).
    let per_face = area as f64 / faces as f64;
    assert!(per_face < 0.25 * 640.0 * 480.0, "{per_face} px a region");
}
