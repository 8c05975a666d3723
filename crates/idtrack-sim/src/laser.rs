//! The 2D LiDAR (RPLIDAR A3-like): the shared 2D ray caster at the laser's height.

use crate::geom::{cast_nearest_where, Owner, Prim};
use crate::scenario::LaserConfig;
use crate::world::gauss;
use idtrack_core::{Frame, LaserScan, Pose2D, Stamp};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// Laser renderer with its per-beam direction table and scratch buffer.
pub struct LaserSim {
    pub cfg: LaserConfig,
    angle_min: f64,
    increment: f64,
    /// Beam directions in the laser frame.
    dirs: Vec<(f64, f64)>,
    scratch: Vec<Prim>,
    /// Per primitive in `scratch`: the cone of laser-frame directions that can hit it, as the
    /// unit vector of its centre bearing and the cosine of its half-width plus one beam, so a beam
    /// tests only the few primitives around its bearing (a dot product, whatever the field of view).
    cones: Vec<Cone>,
}

/// A cone of directions, laser frame: `dir . beam >= cos_half`.
#[derive(Debug, Clone, Copy)]
struct Cone {
    dir: (f64, f64),
    cos_half: f64,
}
impl Cone {
    const ALL: Cone = Cone {
        dir: (1.0, 0.0),
        cos_half: -2.0,
    };
}

/// First beam's angle and the step between beams, radians, for a field of view of `fov_deg`
/// degrees and `n` beams (see [`LaserConfig::fov_deg`]): a full turn from behind in `n` equal
/// steps, or `[-fov/2, +fov/2]` with both ends measured.
pub fn scan_angles(fov_deg: f64, n: usize) -> (f64, f64) {
    if fov_deg >= 360.0 {
        let increment = 2.0 * std::f64::consts::PI / n as f64;
        (-std::f64::consts::PI, increment)
    } else {
        let fov = fov_deg.to_radians();
        (-0.5 * fov, fov / (n.max(2) - 1) as f64)
    }
}

/// A scan plus who it saw.
pub struct LaserFrame {
    pub scan: LaserScan,
    /// Per person: number of valid returns on their legs.
    pub leg_returns: Vec<u32>,
}

impl LaserSim {
    pub fn new(cfg: &LaserConfig) -> LaserSim {
        let n = cfg.beams;
        let (angle_min, increment) = scan_angles(cfg.fov_deg, n);
        let dirs = (0..n)
            .map(|i| {
                let a = angle_min + i as f64 * increment;
                (a.cos(), a.sin())
            })
            .collect();
        LaserSim {
            cfg: cfg.clone(),
            angle_min,
            increment,
            dirs,
            scratch: Vec::with_capacity(128),
            cones: Vec::with_capacity(128),
        }
    }

    /// One scan from the laser's world pose `pose` at height `height`.
    pub fn render(
        &mut self,
        stamp: Stamp,
        pose: Pose2D,
        height: f64,
        prims: &[Prim],
        n_people: usize,
        rng: &mut ChaCha8Rng,
    ) -> LaserFrame {
        self.scratch.clear();
        self.scratch
            .extend(prims.iter().filter(|p| p.z0 <= height && p.z1 >= height));
        let (s, c) = pose.theta.sin_cos();
        let o = [pose.x, pose.y];
        self.cones.clear();
        let margin = self.increment.abs();
        for p in &self.scratch {
            self.cones.push(match p.bearing_interval(o, pose.theta) {
                // The laser is inside the primitive's bounding circle: every beam may hit it.
                None => Cone::ALL,
                Some((lo, hi)) => {
                    let mid = 0.5 * (lo + hi);
                    Cone {
                        dir: (mid.cos(), mid.sin()),
                        // The interval is under half a turn, so the cone is under a full one.
                        cos_half: (0.5 * (hi - lo) + margin).min(std::f64::consts::PI).cos(),
                    }
                }
            });
        }
        let mut ranges = Vec::with_capacity(self.dirs.len());
        let mut leg_returns = vec![0u32; n_people];
        let cfg = &self.cfg;
        let cones = &self.cones;
        for &(dc, ds) in self.dirs.iter() {
            let d = [c * dc - s * ds, s * dc + c * ds];
            let keep = |i: usize| {
                let k = &cones[i];
                k.dir.0 * dc + k.dir.1 * ds >= k.cos_half
            };
            let Some((i, hit)) = cast_nearest_where(&self.scratch, o, d, keep) else {
                ranges.push(f32::INFINITY);
                continue;
            };
            if cfg.dropout > 0.0 && rng.gen::<f64>() < cfg.dropout {
                // Dark or specular surfaces: most drivers report inf, some 0.
                ranges.push(if rng.gen::<f64>() < 0.2 {
                    0.0
                } else {
                    f32::INFINITY
                });
                continue;
            }
            let r = hit.t_in + (cfg.noise_std + cfg.noise_rel * hit.t_in) * gauss(rng);
            if r > cfg.range_max {
                ranges.push(f32::INFINITY);
                continue;
            }
            if r >= cfg.range_min {
                if let Owner::Person { idx, part } = self.scratch[i].owner {
                    if part.is_leg() {
                        leg_returns[idx as usize] += 1;
                    }
                }
            }
            ranges.push(r as f32);
        }
        let period = 1.0 / cfg.rate_hz;
        LaserFrame {
            scan: LaserScan {
                stamp,
                frame: Frame::Laser,
                frame_id: Frame::Laser.ros_name().into(),
                angle_min: self.angle_min as f32,
                angle_increment: self.increment as f32,
                // The simulated scan is instantaneous (all beams at `stamp`).
                time_increment: 0.0,
                scan_time: period as f32,
                range_min: cfg.range_min as f32,
                range_max: cfg.range_max as f32,
                ranges,
                intensities: vec![],
            },
            leg_returns,
        }
    }
}
