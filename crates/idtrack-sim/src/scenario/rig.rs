//! The robot: its base and the sensors on it (laser, camera, odometry).

use serde::Deserialize;

/// A differential-drive base with Pioneer P3DX-like limits.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RobotConfig {
    pub x: f64,
    pub y: f64,
    pub yaw_deg: f64,
    /// Footprint radius, metres (P3DX: about 0.26 m).
    pub radius: f64,
    /// P3DX: 1.2 m/s.
    pub max_linear: f64,
    /// P3DX: 300 deg/s.
    pub max_angular_deg: f64,
    pub max_linear_acc: f64,
    pub max_angular_acc_deg: f64,
    pub colour: [u8; 3],
    /// The round the patrol controller (`controller = "patrol"`) drives, in order and then from
    /// the first again, world frame, metres.
    pub waypoints: Vec<PatrolPoint>,
}

/// A place on the robot's patrol round.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PatrolPoint {
    pub x: f64,
    pub y: f64,
}

impl Default for RobotConfig {
    fn default() -> Self {
        RobotConfig {
            x: 0.0,
            y: 0.0,
            yaw_deg: 0.0,
            radius: 0.26,
            max_linear: 1.2,
            max_angular_deg: 300.0,
            max_linear_acc: 1.0,
            max_angular_acc_deg: 200.0,
            colour: [200, 40, 30],
            waypoints: vec![],
        }
    }
}

/// Where a sensor sits on the base (see `idtrack_core::SensorMount`).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MountConfig {
    pub x: f64,
    #[serde(default)]
    pub y: f64,
    pub z: f64,
    #[serde(default)]
    pub yaw_deg: f64,
    /// Downward tilt of the sensor, degrees (positive looks down, as `SensorMount::pitch`). The
    /// camera renders it; the laser must be level (a tilted 2D scan plane is not simulated).
    #[serde(default)]
    pub pitch_deg: f64,
}
impl MountConfig {
    pub fn to_mount(&self) -> idtrack_core::SensorMount {
        idtrack_core::SensorMount {
            x: self.x,
            y: self.y,
            z: self.z,
            yaw: self.yaw_deg.to_radians(),
            pitch: self.pitch_deg.to_radians(),
        }
    }
}

/// A 2D LiDAR like the RPLIDAR A3 (360 deg, 0.225 deg, 10-15 Hz, 0.2-25 m).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LaserConfig {
    pub enabled: bool,
    pub rate_hz: f64,
    /// First scan's stamp, seconds (so scans do not line up with camera frames).
    pub phase_s: f64,
    /// Beams per scan. The resolution is `fov_deg / beams`.
    pub beams: usize,
    /// Field of view, degrees, centred straight ahead of the laser. 360 (the default) is a full
    /// turn starting behind (`angle_min = -pi`, `beams` equal steps); less than 360 spans
    /// `[-fov/2, +fov/2]` with both ends measured (`fov / (beams - 1)` apart), as a Hokuyo or SICK
    /// reports it.
    pub fov_deg: f64,
    pub range_min: f64,
    pub range_max: f64,
    /// Range noise standard deviation: `noise_std + noise_rel * range`, metres.
    pub noise_std: f64,
    pub noise_rel: f64,
    /// Probability that a beam returns nothing (reported as `inf`, or `0` for a fifth of them).
    pub dropout: f64,
    pub mount: MountConfig,
}
impl Default for LaserConfig {
    fn default() -> Self {
        LaserConfig {
            enabled: true,
            rate_hz: 12.0,
            phase_s: 0.013,
            beams: 1600,
            fov_deg: 360.0,
            range_min: 0.2,
            range_max: 25.0,
            noise_std: 0.006,
            noise_rel: 0.004,
            dropout: 0.004,
            mount: MountConfig {
                x: 0.12,
                y: 0.0,
                z: 0.25,
                yaw_deg: 0.0,
                pitch_deg: 0.0,
            },
        }
    }
}

/// An RGB-D camera like a RealSense D435 (640x480, 69 deg HFOV, depth aligned to colour).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CameraConfig {
    pub enabled: bool,
    /// Emit `Rgb`/`Depth` messages. When false the camera still runs at its rate for the ground
    /// truth (`visible_to_camera`, `face_visible`) but renders no images: fast runs for face models.
    pub images: bool,
    pub depth: bool,
    pub rate_hz: f64,
    pub phase_s: f64,
    pub width: u32,
    pub height: u32,
    pub hfov_deg: f64,
    pub mount: MountConfig,
    /// Valid depth range, metres (D435: about 0.3-8 m beyond which it reports 0).
    pub depth_min: f64,
    pub depth_max: f64,
    /// Depth noise standard deviation `depth_noise_a + depth_noise_k * Z^2` (RealSense RMS error
    /// grows with the square of distance).
    pub depth_noise_a: f64,
    pub depth_noise_k: f64,
    /// Stereo baseline used to size the invalid band beside near objects (D435: 50 mm).
    pub baseline_m: f64,
    /// RGB pixel noise amplitude (8-bit levels).
    pub rgb_noise: f64,
    /// A face is pasted only when the head faces the camera within this yaw.
    pub face_max_yaw_deg: f64,
    /// ... and at least this fraction of the face box is unoccluded and inside the image ...
    pub face_min_visible: f64,
    /// ... and the face is at least this many pixels wide.
    pub face_min_px: f64,
}
impl Default for CameraConfig {
    fn default() -> Self {
        CameraConfig {
            enabled: true,
            images: true,
            depth: true,
            rate_hz: 30.0,
            phase_s: 0.004,
            width: 640,
            height: 480,
            hfov_deg: 69.4,
            mount: MountConfig {
                x: 0.05,
                y: 0.0,
                z: 1.2,
                yaw_deg: 0.0,
                pitch_deg: 0.0,
            },
            depth_min: 0.3,
            depth_max: 8.0,
            depth_noise_a: 0.001,
            depth_noise_k: 0.0025,
            baseline_m: 0.05,
            rgb_noise: 3.0,
            face_max_yaw_deg: 50.0,
            face_min_visible: 0.7,
            face_min_px: 8.0,
        }
    }
}

/// Odometry: rate of `Robot` messages, drift and wheel slip. Every error is off by default (exact
/// odometry); each is what a real differential base does to its odometry.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OdomConfig {
    pub rate_hz: f64,
    pub phase_s: f64,
    /// Standard deviation of the (per-run) scale error of odometric speed, fraction: a wheel
    /// radius off by this much (tyre wear, load) scales every distance.
    pub linear_scale_std: f64,
    /// Random-walk yaw-rate bias noise, rad/s per sqrt(s): heading drift while moving.
    pub angular_noise: f64,
    /// Standard deviation of the (per-run) scale error of odometric yaw rate, fraction: the
    /// effective track width of a base differs from the nominal one (wheel contact patches), so
    /// every turn is reported too large or too small by the same fraction.
    pub yaw_scale_std: f64,
    /// Mean number of wheel-slip events per second (a Poisson process; 0 = none). A wheel spins
    /// on a smooth floor, a door sill or a cable, or is dragged while the other turns.
    pub slip_rate_hz: f64,
    /// Length of one slip event, seconds.
    pub slip_duration_s: f64,
    /// Standard deviation of the scale error of odometric speed during a slip event, fraction,
    /// drawn per event: positive over-reports (a wheel spins), negative under-reports (dragged).
    pub slip_linear_std: f64,
    /// Standard deviation of the scale error of odometric yaw rate during a slip event,
    /// fraction, drawn per event: a slipping wheel in a turn in place makes the largest heading
    /// errors of a real base.
    pub slip_angular_std: f64,
}
impl Default for OdomConfig {
    fn default() -> Self {
        OdomConfig {
            rate_hz: 50.0,
            phase_s: 0.0,
            linear_scale_std: 0.0,
            angular_noise: 0.0,
            yaw_scale_std: 0.0,
            slip_rate_hz: 0.0,
            slip_duration_s: 0.3,
            slip_linear_std: 0.0,
            slip_angular_std: 0.0,
        }
    }
}
