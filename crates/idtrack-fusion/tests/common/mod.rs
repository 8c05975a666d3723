//! Scripted inputs: a camera on a robot, tracks and the faces a recogniser would report for people
//! at given base-frame positions.
#![allow(dead_code)]

use idtrack_core::{BoundingBox, CameraInfo, FaceObservation, SensorMount, Stamp, Track, UNKNOWN};
use idtrack_fusion::history::track;
use idtrack_fusion::{CameraGeometry, IdentityFusion};

pub fn s(t: f64) -> Stamp {
    Stamp::from_secs_f64(t)
}

/// A D435 at 1.2 m, 0.1 m ahead of and 0.05 m left of the base origin.
pub fn camera() -> CameraGeometry {
    CameraGeometry::new(
        CameraInfo::d435_640x480(),
        SensorMount {
            x: 0.1,
            y: 0.05,
            z: 1.2,
            yaw: 0.0,
            pitch: 0.0,
        },
    )
}

/// Base-frame position at `range` from the camera and `deg` heading from the camera axis.
pub fn at(range: f64, deg: f64) -> (f64, f64) {
    let c = camera();
    let a = deg.to_radians();
    (c.mount.x + range * a.cos(), c.mount.y + range * a.sin())
}

pub fn tr(id: u64, t: f64, p: (f64, f64)) -> Track {
    track(id, s(t), p.0, p.1, 0.0, 0.0)
}

/// The face of a person whose head is at base-frame `p`, 1.6 m up, as a recogniser reports it.
pub fn face(name: &str, t: f64, p: (f64, f64)) -> FaceObservation {
    let c = camera();
    let (u, v) = c.project(p.0, p.1, 1.6).expect("face in view");
    let range = c.range(p.0, p.1);
    let h = c.info.fy * 0.2 / range;
    FaceObservation {
        stamp: s(t),
        name: name.to_string(),
        score: if name == UNKNOWN { 0.2 } else { 0.8 },
        u,
        v,
        bbox: BoundingBox {
            x: u - h / 2.0,
            y: v - h / 2.0,
            w: h,
            h,
        },
    }
}

/// The name a fusion gives a track now.
pub fn name_of(f: &impl IdentityFusion, id: u64) -> Option<String> {
    f.people()
        .into_iter()
        .find(|p| p.track_id == Some(id))
        .and_then(|p| p.name)
}
