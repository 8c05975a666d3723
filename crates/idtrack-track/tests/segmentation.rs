//! Segmentation and features on crafted scans.
use idtrack_core::{Frame, LaserScan, Stamp};
use idtrack_track::synth::{render_scan, Circle, ScanGeometry, Wall};
use idtrack_track::{compute_features, segment_scan, SegmentConfig};
use nalgebra::Point2;

fn scan(angle_min: f32, inc: f32, ranges: Vec<f32>) -> LaserScan {
    LaserScan {
        stamp: Stamp::ZERO,
        frame: Frame::Laser,
        frame_id: String::new(),
        angle_min,
        angle_increment: inc,
        time_increment: 0.0,
        scan_time: 0.1,
        range_min: 0.1,
        range_max: 20.0,
        ranges,
        intensities: vec![],
    }
}

#[test]
fn empty_scan_gives_no_segments() {
    let s = scan(0.0, 0.01, vec![]);
    let r = segment_scan(&s, &SegmentConfig::default(), "empty").unwrap();
    assert!(r.segments.is_empty());
    assert_eq!(r.dropped.total(), 0);
}

#[test]
fn bad_beams_are_dropped_and_counted() {
    // Two objects of 5 returns at 2 m separated by bad beams of every kind.
    let mut ranges = vec![2.0f32; 5];
    ranges.extend([f32::NAN, f32::INFINITY, f32::NEG_INFINITY, 0.0, 0.05, 25.0]);
    ranges.extend(vec![3.0f32; 5]);
    let s = scan(0.0, 0.005, ranges);
    let r = segment_scan(&s, &SegmentConfig::default(), "crafted").unwrap();
    assert_eq!(r.dropped.non_finite, 3);
    assert_eq!(r.dropped.zero, 1);
    assert_eq!(r.dropped.below_min, 1);
    assert_eq!(r.dropped.above_max, 1);
    assert_eq!(r.segments.len(), 2, "{:?}", r.segments);
    assert_eq!(r.segments[0].beams, vec![0, 1, 2, 3, 4]);
    assert_eq!(r.segments[1].beams, (11..16).collect::<Vec<_>>());
    // All-bad scan: no segment, everything counted.
    let s = scan(0.0, 0.01, vec![f32::NAN; 7]);
    let r = segment_scan(&s, &SegmentConfig::default(), "nan").unwrap();
    assert!(r.segments.is_empty());
    assert_eq!(r.dropped.non_finite, 7);
}

#[test]
fn jump_distance_splits_and_small_segments_are_rejected() {
    // 6 returns at 1 m, then a 0.5 m jump to 6 returns at 1.5 m, then 2 returns at 4 m.
    let mut ranges = vec![1.0f32; 6];
    ranges.extend(vec![1.5f32; 6]);
    ranges.extend(vec![4.0f32; 2]);
    let s = scan(0.0, 0.01, ranges);
    let r = segment_scan(&s, &SegmentConfig::default(), "x").unwrap();
    assert_eq!(r.segments.len(), 2);
    assert_eq!(r.rejected_segments, 1);
    assert!(r.segments.iter().all(|g| g.len() == 6));
}

#[test]
fn a_dropped_beam_inside_a_leg_does_not_split_it() {
    let mut ranges = vec![1.0f32; 9];
    ranges[4] = f32::NAN;
    let s = scan(0.0, 0.01, ranges);
    let r = segment_scan(&s, &SegmentConfig::default(), "x").unwrap();
    assert_eq!(r.segments.len(), 1);
    assert_eq!(r.segments[0].len(), 8);
}

#[test]
fn full_circle_scan_is_joined_across_the_seam() {
    // A pole straight behind the sensor (angle pi) straddles the first and last beams.
    let g = ScanGeometry::full(720);
    let s = render_scan(
        Stamp::ZERO,
        &g,
        &[Circle {
            x: -1.5,
            y: 0.0,
            r: 0.1,
        }],
        &[],
        1,
    );
    let r = segment_scan(&s, &SegmentConfig::default(), "x").unwrap();
    assert_eq!(r.segments.len(), 1, "pole cut in two at the seam");
    let seg = &r.segments[0];
    // Ordered along the scan: tail beams before head beams.
    assert!(seg.beams[0] > 600 && *seg.beams.last().unwrap() < 100);
    let c = seg.centroid();
    assert!((c.x + 1.42).abs() < 0.05 && c.y.abs() < 0.01, "{c:?}");
}

#[test]
fn bad_header_is_an_error_naming_the_source() {
    let s = scan(0.0, 0.0, vec![1.0; 10]);
    let e = segment_scan(&s, &SegmentConfig::default(), "run.bag:/scan")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("run.bag:/scan") && e.contains("angle_increment"),
        "{e}"
    );
    let bad = SegmentConfig {
        jump_distance: f64::NAN,
        ..Default::default()
    };
    let s = scan(0.0, 0.01, vec![1.0; 10]);
    let e = segment_scan(&s, &bad, "cfg").unwrap_err().to_string();
    assert!(e.contains("jump_distance"), "{e}");
}

#[test]
fn circle_of_radius_r_gives_radius_r() {
    for &(r, dist) in &[(0.05, 1.0), (0.08, 2.0), (0.1, 3.0), (0.3, 4.0)] {
        let g = ScanGeometry {
            noise_std: 0.0,
            ..ScanGeometry::full(1600)
        };
        let s = render_scan(Stamp::ZERO, &g, &[Circle { x: dist, y: 0.3, r }], &[], 3);
        let seg = segment_scan(&s, &SegmentConfig::default(), "x").unwrap();
        assert_eq!(seg.segments.len(), 1);
        let f = compute_features(&seg.segments[0], &s);
        let fitted = f.get("radius").unwrap();
        assert!(
            (fitted - r).abs() < 0.002 * r.max(0.1) * 10.0,
            "r {r}: fitted {fitted}"
        );
        assert!(f.get("circularity").unwrap() < 1e-8);
        // Mean curvature of a circle is 1/r, and it bulges toward the sensor.
        let k = f.get("mean_curvature").unwrap();
        assert!((k - 1.0 / r).abs() < 0.05 / r, "r {r}: curvature {k}");
        let d = f.get("distance").unwrap();
        // The component-wise median of an arc lies a little behind its nearest point.
        let nearest = (dist * dist + 0.09f64).sqrt() - r;
        assert!(
            d >= nearest - 1e-3 && d < nearest + 0.25 * r,
            "distance {d} vs {nearest}"
        );
        assert!(f.0.iter().all(|v| v.is_finite()));
    }
}

#[test]
fn straight_wall_is_linear_with_large_radius() {
    let g = ScanGeometry {
        noise_std: 0.0,
        ..ScanGeometry::full(1600)
    };
    let w = Wall {
        a: Point2::new(2.0, -0.3),
        b: Point2::new(2.0, 0.3),
    };
    let s = render_scan(Stamp::ZERO, &g, &[], &[w], 1);
    let seg = segment_scan(&s, &SegmentConfig::default(), "x").unwrap();
    assert_eq!(seg.segments.len(), 1);
    let f = compute_features(&seg.segments[0], &s);
    assert!(f.get("linearity").unwrap() < 1e-10);
    assert_eq!(f.get("radius").unwrap(), 5.0);
    let width = f.get("width").unwrap();
    assert!((width - 0.6).abs() < 0.02, "width {width}");
    assert!((f.get("boundary_length").unwrap() - width).abs() < 1e-6);
    // Angles of a straight line are all pi.
    assert!((f.get("mean_angular_difference").unwrap() - std::f64::consts::PI).abs() < 1e-3);
    assert!((f.get("inscribed_angle_mean").unwrap() - std::f64::consts::PI).abs() < 1e-3);
    assert_eq!(f.get("num_points").unwrap(), seg.segments[0].len() as f64);
}

#[test]
fn occlusion_flags_see_what_is_in_front() {
    // A pole at 3 m partly hidden on its left (higher angles) by a pole at 1 m.
    let g = ScanGeometry {
        noise_std: 0.0,
        ..ScanGeometry::full(1600)
    };
    let s = render_scan(
        Stamp::ZERO,
        &g,
        &[
            Circle {
                x: 3.0,
                y: 0.0,
                r: 0.1,
            },
            Circle {
                x: 1.0,
                y: 0.06,
                r: 0.05,
            },
        ],
        &[],
        1,
    );
    let seg = segment_scan(&s, &SegmentConfig::default(), "x").unwrap();
    let far = seg
        .segments
        .iter()
        .find(|g| g.centroid().x > 2.0)
        .expect("far pole");
    let f = compute_features(far, &s);
    assert_eq!(f.get("occluded_left").unwrap(), 0.0);
    assert_eq!(f.get("occluded_right").unwrap(), 1.0);
    let near = seg.segments.iter().find(|g| g.centroid().x < 2.0).unwrap();
    let f = compute_features(near, &s);
    assert_eq!(
        f.get("occluded_left").unwrap() + f.get("occluded_right").unwrap(),
        0.0
    );
}

#[test]
fn neighbourhood_features_measure_what_is_around_the_segment() {
    let g = ScanGeometry {
        noise_std: 0.0,
        ..ScanGeometry::full(1600)
    };
    let leg = Circle {
        x: 2.0,
        y: 0.0,
        r: 0.06,
    };
    let features_of_leg = |s: &LaserScan| {
        let seg = segment_scan(s, &SegmentConfig::default(), "x").unwrap();
        let g = seg
            .segments
            .iter()
            .find(|g| (g.centroid() - Point2::new(1.95, 0.0)).norm() < 0.05)
            .expect("the leg's segment");
        compute_features(g, s)
    };
    // Alone in an empty world: nothing within the 1 m cap.
    let s = render_scan(Stamp::ZERO, &g, &[leg], &[], 1);
    let f = features_of_leg(&s);
    for name in ["jump_prev", "jump_next", "nearest_return"] {
        assert_eq!(f.get(name).unwrap(), 1.0, "{name}");
    }
    // Its scale-free shape: on the circle, far from a line.
    assert!(f.get("circle_rms").unwrap() < 1e-6);
    assert!(f.get("line_rms").unwrap() > 0.003);
    let n = f.get("num_points").unwrap();
    assert!((f.get("distance_per_point").unwrap() - f.get("distance").unwrap() / n).abs() < 1e-12);
    // The other leg 0.3 m to its side: the nearest return is that leg's near side.
    let other = Circle {
        x: 2.0,
        y: 0.3,
        r: 0.06,
    };
    let s = render_scan(Stamp::ZERO, &g, &[leg, other], &[], 1);
    let f = features_of_leg(&s);
    let near = f.get("nearest_return").unwrap();
    assert!(near > 0.2 && near < 0.3, "nearest return {near}");
    // Beams between the legs miss both, so the jumps to the neighbouring beams are still "nothing".
    assert_eq!(f.get("jump_prev").unwrap(), 1.0);
    // A wall 0.4 m behind: every neighbouring beam hits it, 0.4-0.5 m behind the leg's ends.
    let w = Wall {
        a: Point2::new(2.4, -3.0),
        b: Point2::new(2.4, 3.0),
    };
    let s = render_scan(Stamp::ZERO, &g, &[leg], &[w], 1);
    let f = features_of_leg(&s);
    for name in ["jump_prev", "jump_next"] {
        let j = f.get(name).unwrap();
        assert!(j > 0.35 && j < 0.5, "{name} {j}");
    }
    let near = f.get("nearest_return").unwrap();
    assert!(near > 0.4 && near < 0.5, "nearest return {near}");
    assert!(f.0.iter().all(|v| v.is_finite()));
}
