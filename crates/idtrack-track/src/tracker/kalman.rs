//! The constant-velocity Kalman filter of one track: state `[x, y, vx, vy]` in the odometry
//! frame, white-noise acceleration, position-only measurements.

use nalgebra::{Matrix2, Matrix4, Vector2, Vector4};
use serde::{Deserialize, Serialize};

/// Kalman filter noise model.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct KalmanConfig {
    /// White-noise acceleration, m/s^2 (people start, stop and turn within about a second).
    pub accel_std: f64,
    /// Position noise of laser (leg-pair) detections, m.
    pub laser_std: f64,
    /// Position noise of a single leg (the person centre is up to a leg radius + half a stride off), m.
    pub single_leg_std: f64,
    /// Position noise of depth-only detections, m (D435 depth error grows with range).
    pub depth_std: f64,
    /// Initial velocity uncertainty of a new track, m/s (walking speed).
    pub initial_velocity_std: f64,
}

impl Default for KalmanConfig {
    fn default() -> Self {
        KalmanConfig {
            accel_std: 1.5,
            laser_std: 0.08,
            single_leg_std: 0.15,
            depth_std: 0.2,
            initial_velocity_std: 1.0,
        }
    }
}

impl KalmanConfig {
    /// Variance of a detection's position, m^2, from how many legs it was seen with (0: depth only).
    pub(crate) fn measurement_var(&self, legs: u8) -> f64 {
        let std = if legs >= 2 {
            self.laser_std
        } else if legs == 1 {
            self.single_leg_std
        } else {
            self.depth_std
        };
        std * std
    }

    /// The state and covariance of a track started at `(x, y)` with position variance `var`, at rest.
    pub(crate) fn initial(&self, x: f64, y: f64, var: f64) -> (Vector4<f64>, Matrix4<f64>) {
        let v0 = self.initial_velocity_std.powi(2);
        let mut p = Matrix4::zeros();
        p[(0, 0)] = var;
        p[(1, 1)] = var;
        p[(2, 2)] = v0;
        p[(3, 3)] = v0;
        (Vector4::new(x, y, 0.0, 0.0), p)
    }
}

/// The prediction over one time step, the same for every track: built once per update.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Prediction {
    f: Matrix4<f64>,
    q: Matrix4<f64>,
}

impl Prediction {
    pub(crate) fn new(dt: f64, accel_std: f64) -> Self {
        let f = Matrix4::new(
            1.0, 0.0, dt, 0.0, 0.0, 1.0, 0.0, dt, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0,
        );
        let q = {
            let a2 = accel_std * accel_std;
            let (d2, d3, d4) = (dt * dt, dt * dt * dt / 2.0, dt.powi(4) / 4.0);
            Matrix4::new(
                d4, 0.0, d3, 0.0, 0.0, d4, 0.0, d3, d3, 0.0, d2, 0.0, 0.0, d3, 0.0, d2,
            ) * a2
        };
        Prediction { f, q }
    }

    pub(crate) fn apply(&self, x: &mut Vector4<f64>, p: &mut Matrix4<f64>) {
        *x = self.f * *x;
        *p = self.f * *p * self.f.transpose() + self.q;
    }
}

/// Measurement update with position `z` of variance `var` (Joseph form). A singular innovation
/// covariance leaves the state as it was.
pub(crate) fn update(x: &mut Vector4<f64>, p: &mut Matrix4<f64>, z: Vector2<f64>, var: f64) {
    let pxx = p.fixed_view::<2, 2>(0, 0).into_owned();
    let s = pxx + Matrix2::identity() * var;
    let Some(si) = s.try_inverse() else {
        return;
    };
    let pht = p.fixed_view::<4, 2>(0, 0).into_owned(); // P H^T
    let k = pht * si;
    let nu = z - Vector2::new(x[0], x[1]);
    *x += k * nu;
    // Joseph form for numerical symmetry.
    let mut h = nalgebra::Matrix2x4::zeros();
    h[(0, 0)] = 1.0;
    h[(1, 1)] = 1.0;
    let ikh = Matrix4::identity() - k * h;
    *p = ikh * *p * ikh.transpose() + k * (Matrix2::identity() * var) * k.transpose();
}
