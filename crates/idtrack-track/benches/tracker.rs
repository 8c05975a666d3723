//! Per-scan cost of the laser pipeline: segmentation + features + classification + pairing +
//! tracking, on a 1600-beam 360 degree scan (an RPLIDAR A3 at 10 Hz) of a 16 x 16 m room with
//! 3, 10 and 100 people walking. `cargo bench -p idtrack-track --bench tracker`.
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use idtrack_core::{SensorMount, Stamp};
use idtrack_track::synth::{person_legs, render_scan, square_room, ScanGeometry};
use idtrack_track::{PersonTracker, TrackerConfig};

fn scenes(people: usize, frames: usize) -> Vec<idtrack_core::LaserScan> {
    let g = ScanGeometry::full(1600);
    let walls = square_room(8.0);
    (0..frames)
        .map(|k| {
            let t = k as f64 * 0.1;
            let mut circles = Vec::new();
            for p in 0..people {
                // People on rings around the sensor, walking tangentially.
                let ring = 1.5 + (p % 6) as f64 * 1.1;
                let a = p as f64 * 2.399 + t * 0.8 / ring;
                circles.extend(person_legs(
                    ring * a.cos(),
                    ring * a.sin(),
                    a + std::f64::consts::FRAC_PI_2,
                    (t * 6.0 + p as f64).sin(),
                ));
            }
            render_scan(Stamp::from_secs_f64(t), &g, &circles, &walls, k as u64)
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let mount = SensorMount {
        x: 0.0,
        y: 0.0,
        z: 0.3,
        yaw: 0.0,
        pitch: 0.0,
    };
    let mut group = c.benchmark_group("process_scan_1600_beams");
    for people in [3usize, 10, 100] {
        let scans = scenes(people, 50);
        group.bench_with_input(BenchmarkId::from_parameter(people), &scans, |b, scans| {
            let mut tr = PersonTracker::new(TrackerConfig::new()).unwrap();
            // Warm the tracker up so the tracks exist, then time steady-state scans.
            for s in scans.iter().take(20) {
                tr.process_scan(s, &mount, None).unwrap();
            }
            let mut i = 20;
            let mut offset = 0.0;
            b.iter(|| {
                let mut s = scans[i].clone();
                s.stamp = s.stamp + offset;
                tr.process_scan(&s, &mount, None).unwrap();
                i += 1;
                if i == scans.len() {
                    // Loop the recording forward in time (no clock jump back).
                    i = 20;
                    offset += 3.0;
                }
            });
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
