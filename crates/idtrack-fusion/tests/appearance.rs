//! The appearance cue on frames the simulator renders (its RGB and depth images of one stamp),
//! with ground-truth positions standing in for the tracker (the extraction takes tracks; here
//! they are exact so that what is tested is the extraction). Fast: a few frames of Exp 1.
use idtrack_core::{
    ControlInput, Controller, DepthData, DepthImage, GroundTruthFrame, RgbImage, RunMessage,
    SensorMessage, Stamp, Twist,
};
use idtrack_fusion::appearance::extract;
use idtrack_fusion::history::track;
use idtrack_fusion::{AppearanceConfig, AppearanceDescriptor, CameraGeometry};
use idtrack_sim::{Scenario, Simulator};
use std::collections::HashMap;

struct Still;
impl Controller for Still {
    fn on_message(&mut self, _: &ControlInput<'_>) -> Option<Twist> {
        None
    }
}

/// One rendered frame: colour, depth and where everyone was.
struct Frame {
    rgb: RgbImage,
    depth: DepthImage,
    gt: GroundTruthFrame,
}

/// Frames of a scenario at the given times (seconds), seed 1.
fn frames(sc: &Scenario, at: &[f64]) -> (Vec<Frame>, CameraGeometry) {
    let mut sim = Simulator::new(sc, 1).expect("scenario");
    let cam = CameraGeometry::new(sim.camera_info(), sim.camera_mount());
    let mut out = Vec::new();
    let mut next = 0;
    while !sim.is_done() && next < at.len() {
        let msgs = sim.step(&mut Still);
        let rgb = msgs.iter().find_map(|m| match m {
            RunMessage::Sensor(SensorMessage::Rgb(i)) => Some(i.clone()),
            _ => None,
        });
        let depth = msgs.iter().find_map(|m| match m {
            RunMessage::Sensor(SensorMessage::Depth(d)) => Some(d.clone()),
            _ => None,
        });
        let gt = msgs.iter().find_map(|m| match m {
            RunMessage::GroundTruth(g) => Some(g.clone()),
            _ => None,
        });
        if let (Some(rgb), Some(depth), Some(gt)) = (rgb, depth, gt) {
            if rgb.stamp.secs_f64() >= at[next] {
                out.push(Frame { rgb, depth, gt });
                next += 1;
            }
        }
    }
    assert_eq!(out.len(), at.len(), "frames rendered");
    (out, cam)
}

/// Each person's descriptor in a frame, the tracks placed at the true positions.
fn descriptors(
    f: &Frame,
    cam: &CameraGeometry,
    cfg: &AppearanceConfig,
) -> HashMap<String, AppearanceDescriptor> {
    let people = f.gt.people_in_base();
    let tracks: Vec<_> = people
        .iter()
        .map(|p| track(p.0 as u64, f.rgb.stamp, p.2, p.3, 0.0, 0.0))
        .collect();
    let out = extract(&f.rgb, &f.depth, cam, &tracks, cfg).expect("images of one frame");
    out.into_iter()
        .filter_map(|(id, d)| {
            let name = people.iter().find(|p| p.0 as u64 == id)?.1.to_string();
            Some((name, d.ok()?))
        })
        .collect()
}

#[test]
fn one_person_at_two_times_is_closer_than_two_people() {
    let sc = Scenario::builtin("exp1").unwrap();
    let (fr, cam) = frames(&sc, &[0.5, 8.0]);
    let cfg = AppearanceConfig::default();
    let a = descriptors(&fr[0], &cam, &cfg);
    let b = descriptors(&fr[1], &cam, &cfg);
    let names = ["obama", "biden", "kit_harington"];
    for n in names {
        assert!(a.contains_key(n) && b.contains_key(n), "{n} described");
    }
    for n in names {
        let same = a[n].distance(&b[n]);
        for m in names.iter().filter(|m| **m != n) {
            let other = a[n].distance(&b[*m]);
            eprintln!("{n}: same {same:.2}, vs {m} {other:.2}");
            // Same person: about one spread unit; different clothes: several.
            assert!(same < 2.0, "{n} at two times: {same}");
            assert!(
                other > 3.0 * same.max(1.0),
                "{n} vs {m}: {other} (same {same})"
            );
        }
    }
    // The shirts as rendered: Kit's brown one is red-heavy, Obama's dark blue one blue-heavy.
    assert!(a["kit_harington"].torso.chroma[0] > 0.45);
    assert!(a["obama"].torso.chroma[0] + a["obama"].torso.chroma[1] < 0.55);
}

#[test]
fn an_occluded_person_does_not_take_the_occluders_colour() {
    let clear = Scenario::builtin("exp1").unwrap();
    let mut sc = clear.clone();
    // Obama steps between the robot (at -2.5, 0) and Kit (at 1.4, -0.1), covering about two thirds
    // of Kit's torso: Obama 2.8 m from the robot, Kit 3.9 m.
    let obama = sc.people.iter().position(|p| p.name == "obama").unwrap();
    sc.people[obama].start = [0.3, 0.2];
    let (fr, cam) = frames(&sc, &[0.5]);
    let (fc, _) = frames(&clear, &[0.5]);
    let cfg = AppearanceConfig::default();
    let occ = descriptors(&fr[0], &cam, &cfg);
    let free = descriptors(&fc[0], &cam, &cfg);
    let kit_occ = occ["kit_harington"];
    let kit = free["kit_harington"];
    let ob = occ["obama"];
    // Part of Kit is hidden: fewer torso pixels than in the clear view.
    assert!(
        (kit_occ.torso.pixels as f64) < 0.8 * kit.torso.pixels as f64,
        "Kit occluded: {} px, clear: {} px",
        kit_occ.torso.pixels,
        kit.torso.pixels
    );
    let to_kit = kit_occ.distance(&kit);
    let to_obama = kit_occ.distance(&ob);
    eprintln!("occluded Kit: to Kit {to_kit:.2}, to Obama {to_obama:.2}");
    assert!(to_kit < 2.0, "{to_kit}");
    assert!(to_obama > 3.0 * to_kit.max(1.0), "{to_obama}");
    // Without the depth mask the same box would take Obama's colour in: the mask is what keeps
    // it out (this is what the test checks).
    let loose = AppearanceConfig {
        depth_window_m: 10.0,
        depth_keep_m: 10.0,
        ..cfg
    };
    let mixed = descriptors(&fr[0], &cam, &loose)["kit_harington"];
    assert!(
        mixed.distance(&kit) > to_kit + 1.0,
        "unmasked {} vs masked {to_kit}",
        mixed.distance(&kit)
    );
}

#[test]
fn bad_images_are_errors_not_panics() {
    let sc = Scenario::builtin("exp1").unwrap();
    let (fr, cam) = frames(&sc, &[0.5]);
    let f = &fr[0];
    let cfg = AppearanceConfig::default();
    let t = [track(1, f.rgb.stamp, 3.0, 0.0, 0.0, 0.0)];
    // Depth of another size.
    let small = DepthImage {
        width: 4,
        height: 4,
        data: DepthData::U16Mm(vec![1000; 16]),
        ..f.depth.clone()
    };
    let e = extract(&f.rgb, &small, &cam, &t, &cfg).unwrap_err();
    assert!(e.to_string().contains("width/height"), "{e}");
    // Depth of another stamp.
    let later = DepthImage {
        stamp: Stamp::from_secs_f64(f.depth.stamp.secs_f64() + 0.1),
        ..f.depth.clone()
    };
    let e = extract(&f.rgb, &later, &cam, &t, &cfg).unwrap_err();
    assert!(e.to_string().contains("stamp"), "{e}");
    // A colour buffer shorter than its declared size.
    let mut short = f.rgb.clone();
    short.data.truncate(100);
    assert!(extract(&short, &f.depth, &cam, &t, &cfg).is_err());
    // NaN depth and a NaN track: no descriptor, no panic.
    let nan = DepthImage {
        data: DepthData::F32(vec![f32::NAN; (f.depth.width * f.depth.height) as usize]),
        ..f.depth.clone()
    };
    let bad_track = [track(2, f.rgb.stamp, f64::NAN, 0.0, 0.0, 0.0)];
    let r = extract(&f.rgb, &nan, &cam, &t, &cfg).unwrap();
    assert!(r[0].1.is_err());
    let r = extract(&f.rgb, &f.depth, &cam, &bad_track, &cfg).unwrap();
    assert!(r[0].1.is_err());
    // Bad config fields are named.
    let e = AppearanceConfig {
        torso_band: [0.8, 0.5],
        ..cfg.clone()
    }
    .validate()
    .unwrap_err();
    assert!(e.to_string().contains("torso_band"), "{e}");
    let e = AppearanceConfig {
        depth_keep_m: f64::NAN,
        ..cfg
    }
    .validate()
    .unwrap_err();
    assert!(e.to_string().contains("depth_keep_m"), "{e}");
}
