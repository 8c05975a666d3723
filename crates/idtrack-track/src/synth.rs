//! Synthetic laser scans of circles (legs, poles) and walls, by ray casting. Used by the tests and
//! the benchmark, and handy for trying the tracker without a robot.

use crate::forest::SplitMix;
use idtrack_core::{Frame, LaserScan, Stamp};
use nalgebra::{Point2, Vector2};

/// A vertical cylinder cut by the scan plane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Circle {
    pub x: f64,
    pub y: f64,
    pub r: f64,
}

/// A wall segment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wall {
    pub a: Point2<f64>,
    pub b: Point2<f64>,
}

/// Scanner geometry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScanGeometry {
    pub beams: usize,
    pub angle_min: f64,
    pub angle_increment: f64,
    pub range_max: f64,
    /// Gaussian range noise, metres.
    pub noise_std: f64,
}

impl ScanGeometry {
    /// A 360 degree scanner with `beams` beams (e.g. 1600 for an RPLIDAR A3 at 10 Hz).
    pub fn full(beams: usize) -> Self {
        let inc = std::f64::consts::TAU / beams as f64;
        ScanGeometry {
            beams,
            angle_min: -std::f64::consts::PI,
            angle_increment: inc,
            range_max: 20.0,
            noise_std: 0.005,
        }
    }
}

/// The four walls of a square room of side `2 * half` centred on the sensor.
pub fn square_room(half: f64) -> Vec<Wall> {
    let c = [(-half, -half), (half, -half), (half, half), (-half, half)];
    (0..4)
        .map(|i| Wall {
            a: Point2::new(c[i].0, c[i].1),
            b: Point2::new(c[(i + 1) % 4].0, c[(i + 1) % 4].1),
        })
        .collect()
}

/// The beam-count benchmark's scene: one 360 degree scan with `beams` beams of an 8 x 8 m room
/// with 4 people and 6 chair legs.
pub fn room_scan(beams: usize) -> LaserScan {
    let walls = square_room(4.0);
    let mut circles = Vec::new();
    for (k, (x, y)) in [(1.2, 0.3), (-2.0, 1.5), (0.5, -2.5), (2.8, 2.2)]
        .into_iter()
        .enumerate()
    {
        circles.extend(person_legs(x, y, k as f64, (k as f64).sin()));
    }
    for (x, y) in [
        (-1.0, -1.0),
        (-1.4, -1.0),
        (-1.0, -1.4),
        (-1.4, -1.4),
        (3.0, -3.0),
        (-3.0, 3.0),
    ] {
        circles.push(Circle { x, y, r: 0.02 });
    }
    render_scan(Stamp::ZERO, &ScanGeometry::full(beams), &circles, &walls, 7)
}

/// Two legs of a person standing (or walking, `stride` in [-1, 1]) at (x, y) facing `heading`.
pub fn person_legs(x: f64, y: f64, heading: f64, stride: f64) -> [Circle; 2] {
    let (s, c) = heading.sin_cos();
    let side = Vector2::new(-s, c) * 0.11;
    let fwd = Vector2::new(c, s) * 0.2 * stride;
    let p = Vector2::new(x, y);
    let l = p + side + fwd;
    let r = p - side - fwd;
    [
        Circle {
            x: l.x,
            y: l.y,
            r: 0.06,
        },
        Circle {
            x: r.x,
            y: r.y,
            r: 0.06,
        },
    ]
}

fn ray_circle(d: Vector2<f64>, c: &Circle) -> Option<f64> {
    // |t d - c|^2 = r^2, |d| = 1
    let cv = Vector2::new(c.x, c.y);
    let b = d.dot(&cv);
    let disc = b * b - (cv.norm_squared() - c.r * c.r);
    if disc < 0.0 {
        return None;
    }
    let t = b - disc.sqrt();
    (t > 1e-6).then_some(t)
}

fn ray_wall(d: Vector2<f64>, w: &Wall) -> Option<f64> {
    let e = w.b - w.a;
    let den = d.x * (-e.y) - d.y * (-e.x);
    if den.abs() < 1e-12 {
        return None;
    }
    let a = w.a.coords;
    let t = (a.x * (-e.y) - a.y * (-e.x)) / den;
    let u = (d.x * a.y - d.y * a.x) / den;
    (t > 1e-6 && (0.0..=1.0).contains(&u)).then_some(t)
}

/// Renders a scan: each beam returns the nearest hit, or `inf` when nothing is within range.
pub fn render_scan(
    stamp: Stamp,
    g: &ScanGeometry,
    circles: &[Circle],
    walls: &[Wall],
    seed: u64,
) -> LaserScan {
    let mut rng = SplitMix(seed);
    let mut gauss = move || rng.gauss();
    let ranges = (0..g.beams)
        .map(|i| {
            let a = g.angle_min + i as f64 * g.angle_increment;
            let d = Vector2::new(a.cos(), a.sin());
            let mut best = f64::INFINITY;
            for c in circles {
                if let Some(t) = ray_circle(d, c) {
                    best = best.min(t);
                }
            }
            for w in walls {
                if let Some(t) = ray_wall(d, w) {
                    best = best.min(t);
                }
            }
            if best <= g.range_max {
                (best + g.noise_std * gauss()) as f32
            } else {
                f32::INFINITY
            }
        })
        .collect();
    LaserScan {
        stamp,
        frame: Frame::Laser,
        frame_id: String::new(),
        angle_min: g.angle_min as f32,
        angle_increment: g.angle_increment as f32,
        time_increment: 0.0,
        scan_time: 0.1,
        range_min: 0.05,
        range_max: g.range_max as f32,
        ranges,
        intensities: vec![],
    }
}
