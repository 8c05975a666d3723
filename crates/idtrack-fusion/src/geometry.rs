//! Headings of tracks and faces in one common frame.
//!
//! The paper compares `atan2(y, x)` of a track with `atan2(u, f_x)` of a face. Both must be measured
//! from the same origin and axis or the comparison is biased: the camera usually sits ahead of (and
//! above, possibly yawed or tilted relative to) the base origin the tracker reports in, and a person
//! 1 m away seen from a camera 0.15 m to the side is 8 degrees off. So track positions are first moved
//! into the **camera body frame** (x forward along the camera axis, y left, z up; the camera mount
//! gives the transform) and only then is `atan2(y, x)` taken. The face heading uses the pixel column
//! relative to the principal point, `atan2(-(u - c_x), f_x)` ([`CameraInfo::column_heading`]): the
//! paper's `atan2(u, f_x)` assumes `u` is already centred and that left is positive.

use idtrack_core::{CameraInfo, SensorMount};
use nalgebra::Point3;

/// The camera's intrinsics and where it sits on the robot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraGeometry {
    pub info: CameraInfo,
    pub mount: SensorMount,
}

impl CameraGeometry {
    pub fn new(info: CameraInfo, mount: SensorMount) -> Self {
        CameraGeometry { info, mount }
    }

    /// A base-frame point in the camera body frame.
    pub fn to_camera_body(&self, x: f64, y: f64, z: f64) -> Point3<f64> {
        self.mount
            .body_to_base()
            .inverse_transform_point(&Point3::new(x, y, z))
    }

    /// Heading of a base-frame point seen from the camera, radians, counter-clockwise positive
    /// (the quantity [`CameraInfo::column_heading`] gives for a pixel column).
    pub fn point_heading(&self, x: f64, y: f64, z: f64) -> f64 {
        let p = self.to_camera_body(x, y, z);
        p.y.atan2(p.x)
    }

    /// Heading of a pixel column, radians.
    pub fn column_heading(&self, u: f64) -> f64 {
        self.info.column_heading(u)
    }

    /// Horizontal distance from the camera to a base-frame point, metres.
    pub fn range(&self, x: f64, y: f64) -> f64 {
        let p = self.to_camera_body(x, y, self.mount.z);
        p.x.hypot(p.y)
    }

    /// Pixel of a base-frame point; `None` when it is behind the camera or outside the image.
    pub fn project(&self, x: f64, y: f64, z: f64) -> Option<(f64, f64)> {
        let optical = self
            .mount
            .optical_to_base()
            .inverse_transform_point(&Point3::new(x, y, z));
        let (u, v) = self.info.project(&optical)?;
        let inside = u >= -0.5
            && v >= -0.5
            && u <= self.info.width as f64 - 0.5
            && v <= self.info.height as f64 - 0.5;
        inside.then_some((u, v))
    }

    /// Back-project pixel `(u, v)` at optical depth `depth` to a base-frame point.
    pub fn unproject_to_base(&self, u: f64, v: f64, depth: f64) -> Point3<f64> {
        self.mount.optical_to_base() * self.info.unproject(u, v, depth)
    }
}

/// Head height used for a track that carries none (laser-only tracks report `z = 0`), metres.
/// Only matters for a tilted camera.
pub const DEFAULT_HEAD_HEIGHT_M: f64 = 1.6;

/// The height at which a track's face is expected: its own `z` when an upper-body detection set one.
pub fn head_height(track_z: f64) -> f64 {
    if track_z.is_finite() && track_z > 0.8 {
        track_z
    } else {
        DEFAULT_HEAD_HEIGHT_M
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mount() -> SensorMount {
        SensorMount {
            x: 0.2,
            y: -0.15,
            z: 1.2,
            yaw: 0.0,
            pitch: 0.0,
        }
    }

    #[test]
    fn mount_offset_is_removed_before_atan2() {
        let g = CameraGeometry::new(CameraInfo::d435_640x480(), mount());
        // A person straight ahead of the camera, 1 m in front of it.
        let h = g.point_heading(1.2, -0.15, 1.6);
        assert!(h.abs() < 1e-12, "{h}");
        // In the base frame the same person is 7 degrees to the right.
        assert!((-0.15f64).atan2(1.2).to_degrees() < -7.0);
    }

    #[test]
    fn face_and_track_headings_agree_through_projection() {
        let mut m = mount();
        m.yaw = 0.3;
        m.pitch = 0.2;
        let g = CameraGeometry::new(CameraInfo::d435_640x480(), m);
        for &(x, y, z) in &[(2.0, 0.5, 1.6), (3.0, 1.5, 1.7), (1.5, 0.2, 1.5)] {
            let (u, _v) = g.project(x, y, z).expect("in view");
            let face = g.column_heading(u);
            let track = g.point_heading(x, y, z);
            assert!((face - track).abs() < 1e-9, "{face} vs {track}");
        }
    }

    #[test]
    fn unproject_inverts_project() {
        let g = CameraGeometry::new(CameraInfo::d435_640x480(), mount());
        let (u, v) = g.project(2.5, 0.4, 1.55).unwrap();
        let depth = g
            .mount
            .optical_to_base()
            .inverse_transform_point(&Point3::new(2.5, 0.4, 1.55))
            .z;
        let p = g.unproject_to_base(u, v, depth);
        assert!((p - Point3::new(2.5, 0.4, 1.55)).norm() < 1e-9);
        assert!(g.project(-2.0, 0.0, 1.5).is_none());
    }
}
