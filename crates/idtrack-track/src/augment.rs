//! Training-time augmentation of real scans, so a model trained on one scanner's data works on
//! others: coarser angular resolution ([`decimate`]) and noisier ranges ([`add_range_noise`]).
//!
//! The leg_tracker training bags come from a scanner whose returns off a leg at 3-4 m lie within
//! 2-6 mm of a circle; low-cost 360 degree scanners (RPLIDAR A2/A3: accuracy about 1 % of the
//! range) scatter them by 1-2 cm there. A forest that never saw such noise calls those legs
//! clutter more often. (On the simulator this augmentation did not pay: `legs train
//! --range-noise 0,0.005` raised the real held-out balanced F1 from 0.916 to 0.935 but let more
//! simulated clutter through, so the committed model is trained without it.)

use crate::forest::SplitMix;
use idtrack_core::LaserScan;

/// Every `k`-th beam of a scan (a coarser scanner over the same scene). `k <= 1`: a copy.
pub fn decimate(scan: &LaserScan, k: usize) -> LaserScan {
    if k <= 1 {
        return scan.clone();
    }
    let mut s = scan.clone();
    s.angle_increment *= k as f32;
    s.ranges = scan.ranges.iter().step_by(k).copied().collect();
    s.intensities = if scan.intensities.is_empty() {
        vec![]
    } else {
        scan.intensities.iter().step_by(k).copied().collect()
    };
    s
}

/// The scan with independent Gaussian noise of standard deviation `rel_std * range` added to
/// every usable return (a range-proportional error, as scanner datasheets state it). Beams without
/// a usable return (inf, NaN, 0, outside the limits) are left as they are, and a noisy range is
/// kept within `[range_min, range_max]` so that no return is lost or invented. Deterministic for
/// a given `seed`.
pub fn add_range_noise(scan: &LaserScan, rel_std: f64, seed: u64) -> LaserScan {
    let mut s = scan.clone();
    if !(rel_std.is_finite() && rel_std > 0.0) {
        return s;
    }
    let mut rng = SplitMix(seed);
    let (lo, hi) = (scan.range_min, scan.range_max);
    for r in s.ranges.iter_mut() {
        if scan.classify(*r).is_ok() {
            let v = *r as f64 * (1.0 + rel_std * rng.gauss());
            *r = (v as f32).clamp(lo, hi);
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use idtrack_core::{Frame, Stamp};

    fn scan(ranges: Vec<f32>) -> LaserScan {
        LaserScan {
            stamp: Stamp::ZERO,
            frame: Frame::Laser,
            frame_id: String::new(),
            angle_min: -1.0,
            angle_increment: 0.01,
            time_increment: 0.0,
            scan_time: 0.1,
            range_min: 0.1,
            range_max: 10.0,
            intensities: vec![],
            ranges,
        }
    }

    #[test]
    fn range_noise_scales_with_range_and_keeps_bad_beams() {
        let mut r = vec![2.0f32; 4000];
        r.extend(vec![4.0f32; 4000]);
        r.extend([f32::INFINITY, f32::NAN, 0.0, 12.0]);
        let s = scan(r.clone());
        let n = add_range_noise(&s, 0.01, 7);
        assert_eq!(n.ranges.len(), r.len());
        let std = |from: usize, mean: f64| {
            let v: Vec<f64> = n.ranges[from..from + 4000]
                .iter()
                .map(|x| *x as f64 - mean)
                .collect();
            let m = v.iter().sum::<f64>() / v.len() as f64;
            assert!(m.abs() < 0.003 * mean, "bias {m}");
            (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt()
        };
        let (s2, s4) = (std(0, 2.0), std(4000, 4.0));
        assert!((s2 - 0.02).abs() < 0.002, "{s2}");
        assert!((s4 - 0.04).abs() < 0.004, "{s4}");
        // Unusable beams stay unusable, unchanged.
        let tail = &n.ranges[8000..];
        assert!(tail[0].is_infinite() && tail[1].is_nan() && tail[2] == 0.0 && tail[3] == 12.0);
        // Deterministic per seed, different across seeds; 0 is a plain copy.
        assert_eq!(add_range_noise(&s, 0.01, 7).ranges[..10], n.ranges[..10]);
        assert_ne!(add_range_noise(&s, 0.01, 8).ranges[..10], n.ranges[..10]);
        assert_eq!(add_range_noise(&s, 0.0, 7).ranges[..10], r[..10]);
    }

    #[test]
    fn decimate_keeps_every_kth_beam() {
        let s = scan((0..10).map(|i| 1.0 + i as f32).collect());
        let d = decimate(&s, 3);
        assert_eq!(d.ranges, vec![1.0, 4.0, 7.0, 10.0]);
        assert!((d.angle_increment - 0.03).abs() < 1e-7);
        assert_eq!(decimate(&s, 1).ranges, s.ranges);
    }
}
