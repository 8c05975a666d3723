//! The track-guided face search and the once-per-track rule with the real networks on rendered
//! simulator frames (the built-in face photos on the simulated people's heads). The tracks are
//! the ground truth's people (a perfect tracker), so what is tested is the search, not the
//! tracker. Needs the installed models (`idtrack models install`); without them each test skips
//! with a message, and with `CI=true` fails.
#![cfg(feature = "real-faces")]

use idtrack_core::{
    BoundingBox, FaceObservation, GroundTruthFrame, RgbImage, RunMessage, SensorMessage, UNKNOWN,
};
use idtrack_experiments::real_faces::recogniser;
use idtrack_face::FaceRecogniser;
use idtrack_fusion::CameraGeometry;
use idtrack_pipeline::{GuidedSearch, OnceSettings, SearchKind, TrackHint, TrackSearchSettings};
use idtrack_sim::{GroundTruthController, Scenario, Simulator};

fn networks() -> Option<FaceRecogniser> {
    match recogniser(None, None) {
        Ok(r) => Some(r),
        Err(e) if std::env::var("CI").is_ok_and(|v| v == "true") => {
            panic!("face models missing in CI: {e:#}")
        }
        Err(e) => {
            eprintln!("skipping: {e:#}");
            None
        }
    }
}

/// One camera frame: the image, the ground truth and each person's pasted face box.
struct Frame {
    img: RgbImage,
    gt: GroundTruthFrame,
    boxes: Vec<Option<BoundingBox>>,
}

/// Every `every`-th camera frame of `exp` (seed 1) up to `seconds`, the robot driven by the
/// ground-truth controller.
fn frames(exp: &str, seconds: f64, every: usize) -> (Vec<Frame>, CameraGeometry) {
    let mut sc = Scenario::builtin(exp).unwrap();
    sc.duration_s = seconds;
    let mut sim = Simulator::new(&sc, 1).unwrap();
    let cam = CameraGeometry::new(sim.camera_info(), sim.camera_mount());
    let mut ctrl = GroundTruthController::for_scenario(&sc);
    let (mut out, mut k) = (Vec::new(), 0);
    while !sim.is_done() {
        let msgs = sim.step(&mut ctrl);
        let img = msgs.iter().find_map(|m| match m {
            RunMessage::Sensor(SensorMessage::Rgb(i)) => Some(i.clone()),
            _ => None,
        });
        let gt = msgs.iter().find_map(|m| match m {
            RunMessage::GroundTruth(g) => Some(g.clone()),
            _ => None,
        });
        if let (Some(img), Some(gt)) = (img, gt) {
            if k % every == 0 {
                let boxes = sim.face_boxes().to_vec();
                out.push(Frame { img, gt, boxes });
            }
            k += 1;
        }
    }
    (out, cam)
}

/// The ground truth's people as confirmed tracks (id = person index), named or not.
fn hints(f: &Frame, named: bool) -> Vec<TrackHint> {
    f.gt.people_in_base()
        .into_iter()
        .map(|(id, _, x, y)| TrackHint {
            id: id as u64,
            x,
            y,
            vx: 0.0,
            vy: 0.0,
            stamp: f.gt.stamp,
            named,
            in_doubt: false,
            coasting: false,
        })
        .collect()
}

/// The person whose pasted face box holds the observation's centre.
fn person_of(f: &Frame, o: &FaceObservation) -> Option<usize> {
    f.boxes.iter().position(|b| {
        b.is_some_and(|b| o.u >= b.x && o.u <= b.x + b.w && o.v >= b.y && o.v <= b.y + b.h)
    })
}

/// Never sweep the full frame after the first: every later frame is searched in the regions only.
fn regions_only() -> TrackSearchSettings {
    TrackSearchSettings {
        sweep_period_s: 1e6,
        ..Default::default()
    }
}

#[test]
fn the_guided_search_finds_the_faces_the_full_search_finds() {
    let Some(nets) = networks() else { return };
    let (frames, cam) = frames("exp5", 40.0, 10);
    let off = OnceSettings::default();
    let mut full = GuidedSearch::new(nets, SearchKind::Full, Default::default(), off.clone());
    let full_faces: Vec<Vec<FaceObservation>> = frames
        .iter()
        .map(|f| {
            full.faces_near(&f.img, &cam, Some(&hints(f, false)))
                .unwrap()
        })
        .collect();
    let mut guided = GuidedSearch::new(full.nets, SearchKind::Tracks, regions_only(), off);
    let (mut total, mut found, mut same_name, mut extra) = (0, 0, 0, 0);
    for (f, want) in frames.iter().zip(&full_faces) {
        let got = guided
            .faces_near(&f.img, &cam, Some(&hints(f, false)))
            .unwrap();
        for w in want.iter().filter(|w| person_of(f, w).is_some()) {
            total += 1;
            let near = got
                .iter()
                .find(|g| (g.u - w.u).hypot(g.v - w.v) < 0.3 * w.bbox.w.max(8.0));
            if let Some(g) = near {
                found += 1;
                same_name += usize::from(g.name == w.name);
            }
        }
        extra += got
            .iter()
            .filter(|g| {
                !want
                    .iter()
                    .any(|w| (g.u - w.u).hypot(g.v - w.v) < 0.3 * w.bbox.w.max(8.0))
            })
            .count();
    }
    let s = guided.stats;
    eprintln!(
        "{} frames: full search {total} faces on people, guided found {found} ({same_name} same name), {extra} extra; {s:?}",
        frames.len()
    );
    assert!(total >= 50, "too few faces to compare: {total}");
    assert!(
        found as f64 >= 0.95 * total as f64,
        "guided found {found} of {total}"
    );
    assert!(
        same_name as f64 >= 0.95 * found as f64,
        "{same_name} of {found} named alike"
    );
    // One full sweep (the first image), the rest in regions, a fraction of the pixels.
    assert_eq!(s.full_frames, 1);
    assert_eq!(s.region_frames, frames.len() as u64 - 1);
    let all = (frames.len() as u64) * 640 * 480;
    assert!(
        s.pixels_scanned * 2 < all,
        "{} of {all} pixels",
        s.pixels_scanned
    );
}

#[test]
fn once_per_track_names_people_as_well_as_every_face_through_a_crossing() {
    let Some(nets) = networks() else { return };
    // exp5_crossing: a bystander walks between the robot and its target.
    let (frames, cam) = frames("exp5_crossing", 45.0, 3);
    let run = |nets: FaceRecogniser, once: bool| {
        let rule = OnceSettings {
            enabled: once,
            ..Default::default()
        };
        let mut g = GuidedSearch::new(nets, SearchKind::Tracks, Default::default(), rule);
        let (mut right, mut faces, mut crossing_short, mut crossing_faces) = (0, 0, 0, 0);
        for f in &frames {
            let h = hints(f, true);
            let crossing = idtrack_pipeline::face_search::crossing_ids(&h, f.img.stamp, &cam, 10.0);
            let before = g.stats.embeddings;
            let got = g.faces_near(&f.img, &cam, Some(&h)).unwrap();
            for o in &got {
                let Some(p) = person_of(f, o) else { continue };
                faces += 1;
                let truth = &f.gt.people[p].name;
                right += usize::from(&o.name == truth || (o.name == UNKNOWN && !enrolled(truth)));
            }
            // Every face of a crossing track is embedded anew: a frame with fewer embeddings
            // than such faces is counted.
            let on_crossing = got
                .iter()
                .filter(|o| person_of(f, o).is_some_and(|p| crossing.contains(&(p as u64))))
                .count();
            crossing_faces += on_crossing;
            crossing_short += usize::from(((g.stats.embeddings - before) as usize) < on_crossing);
        }
        (g, right, faces, crossing_short, crossing_faces)
    };
    let (every, r_every, n_every, _, _) = run(nets, false);
    let (once, r_once, n_once, short, cf) = run(every.nets, true);
    eprintln!(
        "every face: {r_every} of {n_every} right, {:?}; once per track: {r_once} of {n_once} right, {:?}; crossing faces {cf}, frames short of embeddings {short}",
        every.stats, once.stats
    );
    assert!(n_every >= 100, "too few faces: {n_every}");
    assert_eq!(n_once, n_every, "the same search finds the same faces");
    assert!(cf >= 5, "the crossing was not seen: {cf} faces");
    assert_eq!(short, 0, "every face of a crossing track is embedded");
    // Skips most embeddings, and names as many faces rightly within 2 % of the faces.
    assert!(
        once.stats.embeddings * 2 < every.stats.embeddings,
        "{:?}",
        once.stats
    );
    assert!(
        r_once as f64 >= r_every as f64 - 0.02 * n_every as f64,
        "once per track {r_once} right against every face {r_every} (of {n_every})"
    );
}

fn enrolled(name: &str) -> bool {
    idtrack_sim::faces::enrolled_names()
        .iter()
        .any(|n| n == name)
}
