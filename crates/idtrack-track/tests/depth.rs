//! Upper-body detector on depth images rendered by ray casting from a simple body model (a
//! different one from the detector's template: sphere head, cylinders, arms).
use idtrack_core::{CameraInfo, DepthData, DepthImage, SensorMount, Stamp};
use idtrack_track::{UpperBodyConfig, UpperBodyDetector};
use nalgebra::{Point3, Vector3};

#[derive(Clone, Copy)]
enum Prim {
    Sphere {
        c: Point3<f64>,
        r: f64,
    },
    /// Vertical elliptic cylinder: centre, semi-axes along x and y, z range.
    Cyl {
        x: f64,
        y: f64,
        a: f64,
        b: f64,
        z0: f64,
        z1: f64,
    },
    /// Axis-aligned box.
    Box {
        lo: Point3<f64>,
        hi: Point3<f64>,
    },
}

fn hit(p: &Prim, o: &Point3<f64>, d: &Vector3<f64>) -> Option<f64> {
    match *p {
        Prim::Sphere { c, r } => {
            let oc = o - c;
            let (a, b, cc) = (d.dot(d), 2.0 * oc.dot(d), oc.dot(&oc) - r * r);
            let disc = b * b - 4.0 * a * cc;
            (disc >= 0.0)
                .then(|| (-b - disc.sqrt()) / (2.0 * a))
                .filter(|t| *t > 0.0)
        }
        Prim::Cyl { x, y, a, b, z0, z1 } => {
            let (ox, oy) = ((o.x - x) / a, (o.y - y) / b);
            let (dx, dy) = (d.x / a, d.y / b);
            let qa = dx * dx + dy * dy;
            let qb = 2.0 * (ox * dx + oy * dy);
            let qc = ox * ox + oy * oy - 1.0;
            let disc = qb * qb - 4.0 * qa * qc;
            if disc < 0.0 || qa == 0.0 {
                return None;
            }
            let t = (-qb - disc.sqrt()) / (2.0 * qa);
            let z = o.z + t * d.z;
            (t > 0.0 && z >= z0 && z <= z1).then_some(t)
        }
        Prim::Box { lo, hi } => {
            let (mut t0, mut t1) = (0.0f64, f64::MAX);
            for k in 0..3 {
                if d[k].abs() < 1e-12 {
                    if o[k] < lo[k] || o[k] > hi[k] {
                        return None;
                    }
                    continue;
                }
                let (a, b) = ((lo[k] - o[k]) / d[k], (hi[k] - o[k]) / d[k]);
                t0 = t0.max(a.min(b));
                t1 = t1.min(a.max(b));
            }
            (t0 <= t1 && t0 > 0.0).then_some(t0)
        }
    }
}

/// A person of height `h` at (x, y), facing the origin.
fn person(x: f64, y: f64, h: f64) -> Vec<Prim> {
    let r = x.hypot(y);
    let (fx, fy) = (x / r, y / r); // line of sight
    let (lx, ly) = (-fy, fx); // lateral
    let mut v = vec![
        Prim::Sphere {
            c: Point3::new(x, y, h - 0.11),
            r: 0.105,
        },
        Prim::Cyl {
            x,
            y,
            a: 0.055,
            b: 0.055,
            z0: h - 0.33,
            z1: h - 0.2,
        },
    ];
    // Torso: approximate the rotated ellipse by a circle-ish cylinder of the larger axis
    // along the lateral direction, built from three overlapping cylinders.
    for k in [-1.0, 0.0, 1.0] {
        let (cx, cy) = (x + lx * 0.12 * k, y + ly * 0.12 * k);
        let top = if k == 0.0 { h - 0.28 } else { h - 0.34 };
        v.push(Prim::Cyl {
            x: cx,
            y: cy,
            a: 0.12,
            b: 0.12,
            z0: 0.85,
            z1: top,
        });
    }
    for k in [-1.0, 1.0] {
        let (cx, cy) = (x + lx * 0.27 * k, y + ly * 0.27 * k);
        v.push(Prim::Cyl {
            x: cx,
            y: cy,
            a: 0.045,
            b: 0.045,
            z0: 0.8,
            z1: h - 0.36,
        });
        let (cx, cy) = (x + lx * 0.1 * k, y + ly * 0.1 * k);
        v.push(Prim::Cyl {
            x: cx,
            y: cy,
            a: 0.07,
            b: 0.07,
            z0: 0.0,
            z1: 0.9,
        });
    }
    v
}

fn render(info: &CameraInfo, mount: &SensorMount, scene: &[Prim], mm: bool) -> DepthImage {
    let t = mount.optical_to_base();
    let o = t * Point3::origin();
    let mut depth = Vec::with_capacity((info.width * info.height) as usize);
    for v in 0..info.height {
        for u in 0..info.width {
            let dopt = Vector3::new(
                (u as f64 - info.cx) / info.fx,
                (v as f64 - info.cy) / info.fy,
                1.0,
            );
            let d = t.rotation * dopt;
            let mut best = f64::MAX;
            for p in scene {
                if let Some(tt) = hit(p, &o, &d) {
                    best = best.min(tt);
                }
            }
            // Ground plane z = 0.
            if d.z < 0.0 {
                best = best.min(-o.z / d.z);
            }
            // t is the optical depth because dopt.z = 1; the sensor sees up to 10 m.
            depth.push(if best < 10.0 { best } else { 0.0 });
        }
    }
    DepthImage {
        stamp: Stamp::from_secs_f64(1.0),
        width: info.width,
        height: info.height,
        data: if mm {
            DepthData::U16Mm(depth.iter().map(|d| (d * 1000.0).round() as u16).collect())
        } else {
            DepthData::F32(
                depth
                    .iter()
                    .map(|&d| if d > 0.0 { d as f32 } else { f32::NAN })
                    .collect(),
            )
        },
    }
}

fn mount() -> SensorMount {
    SensorMount {
        x: 0.1,
        y: 0.0,
        z: 1.25,
        yaw: 0.0,
        pitch: 0.08,
    }
}

fn room() -> Vec<Prim> {
    vec![
        Prim::Box {
            lo: Point3::new(8.0, -6.0, 0.0),
            hi: Point3::new(8.2, 6.0, 2.8),
        },
        Prim::Box {
            lo: Point3::new(-1.0, 4.5, 0.0),
            hi: Point3::new(8.0, 4.7, 2.8),
        },
    ]
}

fn people() -> Vec<(f64, f64, f64)> {
    vec![(2.0, 0.5, 1.75), (3.8, -1.2, 1.62), (5.8, 0.2, 1.88)]
}

fn check_people(dets: &[idtrack_core::PersonDetection], label: &str) {
    assert_eq!(dets.len(), 3, "{label}: {dets:?}");
    for &(x, y, h) in &people() {
        let d = dets
            .iter()
            .find(|d| (d.x - x).hypot(d.y - y) < 0.35)
            .unwrap_or_else(|| panic!("{label}: nobody near ({x}, {y}): {dets:?}"));
        assert!(
            (d.z - (h - 0.11)).abs() < 0.12,
            "{label}: head height {} vs {}",
            d.z,
            h - 0.11
        );
        assert!(d.modality.depth && !d.modality.laser);
        assert!(d.confidence > 0.6 && d.confidence <= 1.0);
    }
}

fn scene() -> Vec<Prim> {
    let mut s = room();
    for (x, y, h) in people() {
        s.extend(person(x, y, h));
    }
    s
}

#[test]
fn detects_people_at_two_to_six_metres_u16_mm_640x480() {
    let info = CameraInfo::d435_640x480();
    let img = render(&info, &mount(), &scene(), true);
    let det = UpperBodyDetector::new(UpperBodyConfig::default());
    check_people(
        &det.detect(&img, &info, &mount(), "synthetic").unwrap(),
        "640x480 u16",
    );
}

#[test]
fn any_image_size_and_f32_metres() {
    let det = UpperBodyDetector::new(UpperBodyConfig::default());
    for (w, h, hfov) in [
        (320u32, 240u32, 69.4f64),
        (848, 480, 87.0),
        (1280, 720, 69.4),
    ] {
        let info = CameraInfo::from_hfov(w, h, hfov.to_radians());
        let img = render(&info, &mount(), &scene(), false);
        check_people(
            &det.detect(&img, &info, &mount(), "synthetic").unwrap(),
            &format!("{w}x{h} f32"),
        );
    }
}

#[test]
fn clutter_is_not_a_person() {
    let mut s = room();
    // A tall cabinet, a pole, a table, a coat-stand-high box and a wall corner.
    s.push(Prim::Box {
        lo: Point3::new(3.0, -1.5, 0.0),
        hi: Point3::new(3.4, -0.9, 1.8),
    });
    s.push(Prim::Cyl {
        x: 2.5,
        y: 0.8,
        a: 0.04,
        b: 0.04,
        z0: 0.0,
        z1: 2.0,
    });
    s.push(Prim::Box {
        lo: Point3::new(2.0, -0.4, 0.72),
        hi: Point3::new(2.8, 0.4, 0.76),
    });
    s.push(Prim::Box {
        lo: Point3::new(5.0, 0.8, 0.0),
        hi: Point3::new(5.1, 2.5, 2.2),
    });
    let info = CameraInfo::d435_640x480();
    let img = render(&info, &mount(), &s, true);
    let det = UpperBodyDetector::new(UpperBodyConfig::default());
    let d = det.detect(&img, &info, &mount(), "synthetic").unwrap();
    assert!(d.is_empty(), "{d:?}");
}

#[test]
fn beyond_seven_metres_and_below_the_corridor_are_ignored() {
    let mut s = vec![Prim::Box {
        lo: Point3::new(12.0, -6.0, 0.0),
        hi: Point3::new(12.2, 6.0, 2.8),
    }];
    s.extend(person(8.5, 0.0, 1.8)); // too far
    s.extend(person(3.0, 1.0, 0.95)); // a child below 1.0 m
    let info = CameraInfo::d435_640x480();
    let img = render(&info, &mount(), &s, true);
    let det = UpperBodyDetector::new(UpperBodyConfig::default());
    let d = det.detect(&img, &info, &mount(), "synthetic").unwrap();
    assert!(d.is_empty(), "{d:?}");
    // An empty (all zero) image gives nothing.
    let blank = DepthImage {
        data: DepthData::U16Mm(vec![0; 640 * 480]),
        ..img
    };
    assert!(det
        .detect(&blank, &info, &mount(), "blank")
        .unwrap()
        .is_empty());
}

#[test]
fn wrong_sizes_are_errors_naming_the_field() {
    let info = CameraInfo::d435_640x480();
    let det = UpperBodyDetector::default();
    let bad = DepthImage {
        stamp: Stamp::ZERO,
        width: 640,
        height: 480,
        data: DepthData::U16Mm(vec![0; 100]),
    };
    let e = det
        .detect(&bad, &info, &mount(), "cam.bag:/depth")
        .unwrap_err()
        .to_string();
    assert!(e.contains("cam.bag:/depth") && e.contains("data"), "{e}");
    let small = DepthImage {
        stamp: Stamp::ZERO,
        width: 320,
        height: 240,
        data: DepthData::F32(vec![1.0; 320 * 240]),
    };
    let e = det
        .detect(&small, &info, &mount(), "cam")
        .unwrap_err()
        .to_string();
    assert!(e.contains("width/height"), "{e}");
}
