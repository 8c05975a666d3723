//! `segment_scan` against a straightforward reference (every return tested against every return of
//! its beam window, and across the seam of a 360 degree scan: the quadratic algorithm segmentation
//! used before it was made linear), on rendered scans of several widths and beam counts with bad
//! beams of every kind: the segments must be identical, bit for bit.
use idtrack_core::{DroppedBeams, LaserScan, Stamp};
use idtrack_track::synth::{person_legs, render_scan, square_room, Circle, ScanGeometry};
use idtrack_track::{
    compute_features, compute_scan_features, segment_scan_with, FeatureScan, Search, Segment,
    SegmentConfig, Segmentation,
};
use nalgebra::Point2;

/// The reference: for each return, every later return within `asin(jump / range) / increment`
/// beams (all of them when the range is at most the jump distance) closer than the jump distance
/// is in its segment; 360 degree scans are joined across the seam. The window saturates instead of
/// overflowing for absurdly small increments, the one change to the old code.
fn reference(scan: &LaserScan, cfg: &SegmentConfig) -> Segmentation {
    let (pts, dropped): (Vec<(usize, Point2<f64>)>, DroppedBeams) = scan.points();
    let n_beams = scan.ranges.len();
    let m = pts.len();
    let mut out = Segmentation {
        dropped,
        ..Default::default()
    };
    if m == 0 {
        return out;
    }
    let inc = (scan.angle_increment as f64).abs();
    let thr = cfg.jump_distance;
    let thr2 = thr * thr;
    let window = |r: f64| -> usize {
        if r <= thr {
            n_beams
        } else {
            (((thr / r).asin() / inc).ceil() as usize).saturating_add(1)
        }
    };
    let ranges: Vec<f64> = pts.iter().map(|(i, _)| scan.ranges[*i] as f64).collect();
    // Union-find with the smallest member as root.
    let mut parent: Vec<usize> = (0..m).collect();
    fn root(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            i = parent[i];
        }
        i
    }
    let join = |parent: &mut Vec<usize>, a: usize, b: usize| {
        let (ra, rb) = (root(parent, a), root(parent, b));
        parent[ra.max(rb)] = ra.min(rb);
    };
    for a in 0..m {
        let (ia, pa) = pts[a];
        let w = window(ranges[a]);
        for (b, (ib, pb)) in pts.iter().enumerate().skip(a + 1) {
            if *ib >= ia.saturating_add(w) {
                break;
            }
            if (pa - pb).norm_squared() < thr2 {
                join(&mut parent, a, b);
            }
        }
    }
    let full_circle = (n_beams as f64) * inc >= std::f64::consts::TAU - 1.5 * inc;
    if full_circle && m > 1 {
        for a in (0..m).rev() {
            let (ia, pa) = pts[a];
            let w = window(ranges[a]);
            if ia.saturating_add(w) < n_beams {
                break;
            }
            for (b, (ib, pb)) in pts.iter().enumerate() {
                if b >= a || ib + n_beams >= ia.saturating_add(w) {
                    break;
                }
                if (pa - pb).norm_squared() < thr2 {
                    join(&mut parent, a, b);
                }
            }
        }
    }
    // Segments in order of their first return.
    let mut slot = vec![usize::MAX; m];
    let mut groups: Vec<Vec<usize>> = Vec::new();
    for a in 0..m {
        let r = root(&mut parent, a);
        if slot[r] == usize::MAX {
            slot[r] = groups.len();
            groups.push(Vec::new());
        }
        groups[slot[r]].push(a);
    }
    for g in groups {
        let mut g = g;
        let (first, last) = (pts[g[0]].0, pts[g[g.len() - 1]].0);
        if full_circle && last - first > n_beams / 2 {
            g.sort_by_key(|&a| {
                let i = pts[a].0;
                if i < n_beams / 2 {
                    i + n_beams
                } else {
                    i
                }
            });
        }
        if g.len() < cfg.min_points || (cfg.max_points > 0 && g.len() > cfg.max_points) {
            out.rejected_segments += 1;
            continue;
        }
        out.segments.push(Segment {
            beams: g.iter().map(|&a| pts[a].0).collect(),
            points: g.iter().map(|&a| pts[a].1).collect(),
            ranges: g.iter().map(|&a| ranges[a]).collect(),
        });
    }
    out
}

/// `segment_scan` with every search, checked against the reference.
fn segment_scan(s: &LaserScan, cfg: &SegmentConfig, what: &str) -> Result<Segmentation, String> {
    let want = reference(s, cfg);
    for search in [Search::Auto, Search::Windowed, Search::Grid] {
        let got = segment_scan_with(s, cfg, what, search).map_err(|e| e.to_string())?;
        if got != want {
            return Err(format!("{what}: {search:?} differs from the reference"));
        }
    }
    Ok(want)
}

/// A deterministic generator for the scene layout and the bad beams.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// A room with people, poles and a table close to the sensor (returns nearer than the jump
/// distance), seen by `beams` beams over `fov` radians, with some beams NaN, inf, 0 or out of range.
fn scene(beams: usize, fov: f64, seed: u64) -> LaserScan {
    let mut rng = Rng(seed);
    let inc = fov / beams as f64;
    let g = ScanGeometry {
        beams,
        angle_min: -fov / 2.0,
        angle_increment: inc,
        range_max: 12.0,
        noise_std: 0.01,
    };
    let half = 2.5 + 2.0 * rng.unit();
    let walls = square_room(half);
    let mut circles = Vec::new();
    for _ in 0..5 {
        let (r, a) = (0.6 + 3.0 * rng.unit(), std::f64::consts::TAU * rng.unit());
        circles.extend(person_legs(
            r * a.cos(),
            r * a.sin(),
            rng.unit() * 6.0,
            rng.unit() * 2.0 - 1.0,
        ));
    }
    for _ in 0..8 {
        let (r, a) = (0.3 + 3.0 * rng.unit(), std::f64::consts::TAU * rng.unit());
        circles.push(Circle {
            x: r * a.cos(),
            y: r * a.sin(),
            r: 0.01 + 0.1 * rng.unit(),
        });
    }
    // Table legs nearer than the jump distance, on both sides of the seam.
    circles.push(Circle {
        x: -0.09,
        y: 0.01,
        r: 0.02,
    });
    circles.push(Circle {
        x: -0.09,
        y: -0.03,
        r: 0.02,
    });
    circles.push(Circle {
        x: 0.08,
        y: 0.05,
        r: 0.015,
    });
    let mut s = render_scan(Stamp::ZERO, &g, &circles, &walls, seed);
    s.range_min = 0.02;
    for r in s.ranges.iter_mut() {
        let u = rng.unit();
        if u < 0.01 {
            *r = f32::NAN;
        } else if u < 0.02 {
            *r = f32::INFINITY;
        } else if u < 0.03 {
            *r = 0.0;
        } else if u < 0.035 {
            *r = 0.01; // below range_min
        } else if u < 0.04 {
            *r = 30.0; // above range_max
        }
    }
    s
}

#[test]
fn segmentation_matches_the_reference_on_rendered_scans() {
    let tau = std::f64::consts::TAU;
    let configs = [
        SegmentConfig::default(),
        SegmentConfig {
            jump_distance: 0.3,
            min_points: 1,
            max_points: 40,
        },
    ];
    let mut segments = 0;
    let mut wrapped = 0;
    for (k, &beams) in [90usize, 361, 720, 1081, 1600, 4000].iter().enumerate() {
        for (j, fov) in [
            tau,
            1.5 * std::f64::consts::PI,
            std::f64::consts::PI,
            1.9 * std::f64::consts::PI,
        ]
        .into_iter()
        .enumerate()
        {
            for seed in 0..3u64 {
                let s = scene(beams, fov, seed * 31 + (k * 4 + j) as u64);
                for cfg in &configs {
                    let got = segment_scan(&s, cfg, "scene").unwrap();
                    let want = reference(&s, cfg);
                    assert_eq!(
                        got, want,
                        "{beams} beams, fov {fov:.3}, seed {seed}, {cfg:?}"
                    );
                    segments += got.segments.len();
                    wrapped += got
                        .segments
                        .iter()
                        .filter(|g| g.beams[0] > *g.beams.last().unwrap())
                        .count();
                }
            }
        }
    }
    // The scenes exercise what they are meant to: many segments, some across the seam.
    assert!(segments > 2000, "{segments} segments");
    assert!(wrapped > 0, "no segment across the seam");
}

#[test]
fn segmentation_matches_the_reference_on_dense_and_reversed_scans() {
    for (beams, seed) in [(20_000usize, 5u64), (30_000, 6)] {
        let mut s = scene(beams, std::f64::consts::TAU, seed);
        let cfg = SegmentConfig::default();
        assert_eq!(
            segment_scan(&s, &cfg, "dense").unwrap(),
            reference(&s, &cfg)
        );
        // A scanner turning the other way.
        s.angle_min = -s.angle_min;
        s.angle_increment = -s.angle_increment;
        assert_eq!(
            segment_scan(&s, &cfg, "reversed").unwrap(),
            reference(&s, &cfg)
        );
    }
}

#[test]
fn segmentation_matches_the_reference_on_random_ranges() {
    // No structure at all: ranges anywhere, many near the sensor, every kind of bad beam.
    let mut rng = Rng(99);
    for beams in [10usize, 50, 200, 1000] {
        for _ in 0..20 {
            let mut s = scene(beams, std::f64::consts::TAU, rng.next());
            for r in s.ranges.iter_mut() {
                let u = rng.unit();
                if u < 0.5 {
                    *r = (rng.unit() * rng.unit() * 3.0) as f32;
                }
            }
            let cfg = SegmentConfig::default();
            assert_eq!(
                segment_scan(&s, &cfg, "random").unwrap(),
                reference(&s, &cfg)
            );
        }
    }
}

#[test]
fn segmentation_matches_the_reference_on_absurd_ranges_and_increments() {
    // Returns beyond 10^8 m (off the grid) next to ordinary ones, with range_max infinite, and
    // beam increments so small that every return lies in every window.
    let mut rng = Rng(7);
    for beams in [50usize, 400, 2000] {
        for k in 0..6 {
            let mut s = scene(beams, std::f64::consts::TAU, rng.next());
            s.range_max = f32::INFINITY;
            for r in s.ranges.iter_mut() {
                let u = rng.unit();
                if u < 0.3 {
                    *r = 1e8 + (rng.unit() * 1e3) as f32;
                } else if u < 0.35 {
                    *r = 1e30;
                }
            }
            if k % 2 == 1 {
                s.angle_increment = 1e-20;
            }
            for cfg in [
                SegmentConfig::default(),
                SegmentConfig {
                    jump_distance: 500.0,
                    min_points: 1,
                    max_points: 0,
                },
            ] {
                assert_eq!(
                    segment_scan(&s, &cfg, "absurd").unwrap(),
                    reference(&s, &cfg),
                    "{beams} beams, case {k}, {cfg:?}"
                );
            }
        }
    }
}

/// The nearest-return features (`nearest_return`, `nearest_return_far_side`) as they were
/// computed before the grid: every beam of the window on each side of the segment.
fn reference_nearest(seg: &Segment, scan: &LaserScan, centre: Point2<f64>) -> (f64, f64) {
    const CAP: f64 = 1.0;
    let nb = scan.ranges.len();
    let n = seg.len();
    let inc = (scan.angle_increment as f64).abs();
    let full = nb as f64 * inc >= std::f64::consts::TAU - 1.5 * inc;
    let point = |j: isize| -> Option<Point2<f64>> {
        let j = if (0..nb as isize).contains(&j) {
            j
        } else if full {
            j.rem_euclid(nb as isize)
        } else {
            return None;
        } as usize;
        scan.classify(scan.ranges[j]).ok()?;
        let (r, a) = (scan.ranges[j] as f64, scan.angle(j));
        Some(Point2::new(r * a.cos(), r * a.sin()))
    };
    let first = seg.beams[0] as isize;
    let last = seg.beams[n - 1] as isize;
    let last = if last < first {
        last + nb as isize
    } else {
        last
    };
    let d = centre.coords.norm();
    let window = if d <= CAP {
        nb
    } else {
        (((CAP / d).asin() / inc).ceil() as usize).saturating_add(1)
    };
    let span = (last - first + 1) as usize;
    let window = window.min(nb.saturating_sub(span) / 2) as isize;
    let near = |dir: isize, from: isize| {
        (1..=window)
            .filter_map(|k| point(from + dir * k))
            .map(|q| (q - centre).norm())
            .fold(CAP, f64::min)
    };
    let (a, b) = (near(-1, first), near(1, last));
    (a.min(b), a.max(b))
}

#[test]
fn nearest_return_features_match_the_beam_by_beam_search() {
    let tau = std::f64::consts::TAU;
    let mut checked = 0;
    let mut rng = Rng(11);
    for beams in [361usize, 1081, 4000, 20_000] {
        for fov in [tau, 1.5 * std::f64::consts::PI, 0.5 * std::f64::consts::PI] {
            for k in 0..2 {
                let mut s = scene(beams, fov, rng.next());
                if k == 1 {
                    // Random ranges: segments close to the sensor and to each other.
                    for r in s.ranges.iter_mut() {
                        if rng.unit() < 0.5 {
                            *r = (rng.unit() * rng.unit() * 3.0) as f32;
                        }
                    }
                    s.angle_increment = -s.angle_increment;
                    s.angle_min = -s.angle_min;
                }
                let cfg = SegmentConfig {
                    min_points: 1,
                    ..Default::default()
                };
                let segs = segment_scan(&s, &cfg, "features").unwrap();
                let fs = FeatureScan::new(&s);
                for g in &segs.segments {
                    let f = compute_scan_features(g, &fs);
                    let (near, far) = reference_nearest(g, &s, g.centroid());
                    let got = (f.0[22].to_bits(), f.0[23].to_bits());
                    assert_eq!(got, (near.to_bits(), far.to_bits()), "{beams} beams, {g:?}");
                    assert_eq!(f, compute_features(g, &s));
                    checked += 1;
                }
            }
        }
    }
    assert!(checked > 1000, "{checked} segments");
}
