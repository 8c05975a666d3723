//! Cost of segmentation and leg detection against the beam count: one 360 degree scan of a
//! 8 x 8 m room with 4 people and 6 chair legs, at 16k, 64k, 256k and 1M beams. The cost per scan
//! should grow linearly with the beams (criterion reports it per beam as throughput). `cargo bench -p idtrack-track --bench beams`.
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use idtrack_track::synth::room_scan;
use idtrack_track::{segment_scan, LegDetector, LegDetectorConfig, RandomForest, SegmentConfig};
use std::sync::Arc;

const BEAMS: [usize; 4] = [16_000, 64_000, 256_000, 1_000_000];

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("beams");
    group.sample_size(10);
    let detector = LegDetector::new(
        LegDetectorConfig::default(),
        Arc::new(RandomForest::default_model()),
    );
    for beams in BEAMS {
        let scan = room_scan(beams);
        group.throughput(Throughput::Elements(beams as u64));
        group.bench_with_input(BenchmarkId::new("segment", beams), &scan, |b, s| {
            b.iter(|| segment_scan(s, &SegmentConfig::default(), "bench").unwrap())
        });
        group.bench_with_input(BenchmarkId::new("detect", beams), &scan, |b, s| {
            b.iter(|| detector.detect(s, "bench").unwrap())
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
