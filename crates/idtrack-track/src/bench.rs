//! CPU time of segmentation and leg detection per scan and per beam (`idtrack bench beams`), on
//! the benchmark's room scan (`synth::room_scan`): the process's own CPU time
//! (`/proc/self/schedstat`), so the figures hold on a loaded machine where wall-clock medians do
//! not.

use crate::legs::{LegDetector, LegDetectorConfig};
use crate::segment::{segment_scan, SegmentConfig};
use crate::synth::room_scan;

/// One row of the table: beams, then seconds per scan for segmentation and for detection.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BeamCost {
    pub beams: usize,
    pub segment_s: f64,
    pub detect_s: f64,
}

/// CPU time of this process so far, seconds (Linux; NaN elsewhere).
fn cpu_seconds() -> f64 {
    std::fs::read_to_string("/proc/self/schedstat")
        .ok()
        .and_then(|s| s.split_whitespace().next()?.parse::<f64>().ok())
        .map_or(f64::NAN, |ns| ns * 1e-9)
}

/// Times both stages at each beam count (enough repetitions for about a second of work each).
pub fn beam_costs(beams: &[usize]) -> Vec<BeamCost> {
    let detector = LegDetector::with_default_model(LegDetectorConfig::default());
    beams
        .iter()
        .map(|&n| {
            let scan = room_scan(n);
            let reps = (4_000_000 / n.max(1)).max(1);
            let time = |f: &dyn Fn()| {
                f();
                let t = cpu_seconds();
                for _ in 0..reps {
                    f();
                }
                (cpu_seconds() - t) / reps as f64
            };
            let segment_s = time(&|| {
                let _ = segment_scan(&scan, &SegmentConfig::default(), "bench");
            });
            let detect_s = time(&|| {
                let _ = detector.detect(&scan, "bench");
            });
            BeamCost {
                beams: n,
                segment_s,
                detect_s,
            }
        })
        .collect()
}
