//! CPU time of segmentation and leg detection per scan and per beam, for the benchmark's room
//! scan (`synth::room_scan`) at 16k to 1M beams: the process's own CPU time
//! (`/proc/self/schedstat`), so the figures hold on a loaded machine where criterion's wall-clock
//! medians do not. `cargo run --release -p idtrack-track --example beam_cost [-- BEAMS...]`.
use idtrack_track::synth::room_scan;
use idtrack_track::{segment_scan, LegDetector, LegDetectorConfig, SegmentConfig};

/// CPU time of this process so far, seconds (Linux).
fn cpu_seconds() -> f64 {
    std::fs::read_to_string("/proc/self/schedstat")
        .ok()
        .and_then(|s| s.split_whitespace().next()?.parse::<f64>().ok())
        .map_or(f64::NAN, |ns| ns * 1e-9)
}

fn main() {
    let beams: Vec<usize> = std::env::args()
        .skip(1)
        .map(|a| a.parse().expect("beam counts"))
        .collect();
    let beams = if beams.is_empty() {
        vec![16_000, 64_000, 256_000, 1_000_000]
    } else {
        beams
    };
    let detector = LegDetector::with_default_model(LegDetectorConfig::default());
    println!("| beams | segment (ms) | ns per beam | detect (ms) | ns per beam |");
    println!("|---|---|---|---|---|");
    for n in beams {
        let scan = room_scan(n);
        // Enough repetitions for about a second of the faster code; at least one.
        let reps = (4_000_000 / n).max(1);
        let time = |f: &dyn Fn()| {
            f();
            let t = cpu_seconds();
            for _ in 0..reps {
                f();
            }
            (cpu_seconds() - t) / reps as f64
        };
        let seg = time(&|| {
            segment_scan(&scan, &SegmentConfig::default(), "bench").unwrap();
        });
        let det = time(&|| {
            detector.detect(&scan, "bench").unwrap();
        });
        println!(
            "| {n} | {:.2} | {:.0} | {:.2} | {:.0} |",
            seg * 1e3,
            seg * 1e9 / n as f64,
            det * 1e3,
            det * 1e9 / n as f64
        );
    }
}
