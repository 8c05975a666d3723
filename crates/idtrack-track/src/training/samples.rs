//! Labelled segments from scans the caller has read: leg_tracker's positive scans (with the leg
//! centroids listed per scan), its negative scans (no person in view: every segment is a non-leg),
//! and simulated scans (labelled from the simulator's leg positions).
//!
//! Held-out data are time blocks within each bag (or, for positives, whole bags, which the caller
//! decides), so that near-identical consecutive scans never sit on both sides of the split.

use crate::augment::{add_range_noise, decimate};
use crate::features::LegFeatures;
use crate::legs::LegDetector;
use idtrack_core::{InputError, LaserScan, Pose2D};

/// One labelled segment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    pub f: LegFeatures,
    pub y: bool,
    pub test: bool,
    /// 0 real (leg_tracker bags), 1 simulated.
    pub source: u8,
    /// Time block in its bag (`u64::MAX`: always training, e.g. simulated samples).
    pub block: u64,
    /// At the sensor's own resolution (not a decimated copy).
    pub native: bool,
}

/// One augmented copy of the training scans: every `k`-th beam, then range noise of
/// `noise * range` (standard deviation). `(1, 0.0)` is the scan as recorded.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Variant {
    pub k: usize,
    pub noise: f64,
}

impl Variant {
    pub const NATIVE: Variant = Variant { k: 1, noise: 0.0 };

    pub fn native(&self) -> bool {
        *self == Self::NATIVE
    }

    /// Every combination of the decimation factors and noise fractions, decimation outermost.
    /// The caller checks the values (factors >= 1, fractions in [0, 0.2)).
    pub fn grid(decimate: &[usize], range_noise: &[f64]) -> Vec<Variant> {
        let mut v = Vec::new();
        for &k in decimate {
            for &noise in range_noise {
                v.push(Variant { k, noise });
            }
        }
        v
    }

    /// The variant of `scan`; the noise seed is taken from the scan's stamp, the decimation and
    /// `salt` (which bag or topic), so retraining reproduces the same samples.
    pub fn apply(&self, scan: &LaserScan, salt: u64) -> LaserScan {
        let s = decimate(scan, self.k);
        if self.noise > 0.0 {
            let seed = (scan.stamp.nanos() as u64)
                ^ salt.wrapping_mul(0x9E37_79B9_7F4A_7C15)
                ^ ((self.k as u64) << 56)
                ^ self.noise.to_bits();
            add_range_noise(&s, self.noise, seed)
        } else {
            s
        }
    }
}

/// A stable number for a bag or topic name (FNV-1a), to seed its noise.
pub fn bag_salt(name: &str) -> u64 {
    name.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ b as u64).wrapping_mul(0x0100_0000_01b3)
    })
}

/// The time-block split and the labelling radius of positives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Split {
    /// Scans are split by time blocks of this many seconds from the start of their bag ...
    pub block_secs: f64,
    /// ... and every N-th block is held out (0: none).
    pub test_every: u64,
    /// Positives are held out by whole bags (the caller says which), not by time blocks.
    pub positives_by_bag: bool,
    /// A segment is a positive when its centroid is this close to a listed leg, metres.
    pub match_radius: f64,
    /// Cross-validation will follow: held-out blocks get every variant too.
    pub cv: bool,
}

impl Split {
    /// Index of the time block holding `secs` (from the start of its bag).
    pub fn block_of(&self, secs: f64) -> u64 {
        (secs.max(0.0) / self.block_secs) as u64
    }

    /// Whether the block holding `secs` is held out.
    pub fn is_test_block(&self, secs: f64) -> bool {
        self.test_every > 0 && self.block_of(secs) % self.test_every == self.test_every - 1
    }

    /// The variants a scan is described at: held-out data is scored at the sensor's own
    /// resolution only (cross-validation needs every block at every resolution: each is training
    /// data in other folds).
    fn variants_for<'v>(&self, test: bool, variants: &'v [Variant]) -> &'v [Variant] {
        if test && !self.cv {
            &[Variant::NATIVE]
        } else {
            variants
        }
    }
}

/// What labelling the real data counted (at the native resolution).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct LoadStats {
    pub pos_scans: usize,
    pub pos_listed: usize,
    pub pos_matched: usize,
    /// Matched legs whose segment centroid is not the listed position (> 1 mm): our segmentation
    /// cut that leg differently from leg_tracker's.
    pub pos_inexact: usize,
    pub neg_scans: usize,
}

/// Turns scans into labelled samples: segments and features from `det` (its classifier is not
/// used), one copy per variant.
pub struct Labeller<'a> {
    pub det: &'a LegDetector,
    pub variants: &'a [Variant],
    pub split: Split,
}

impl Labeller<'_> {
    /// A positive scan `secs` after the start of its bag, with leg_tracker's leg centroids
    /// `(x, y, z)`: each listed leg labels the segment whose centroid is nearest, within the match
    /// radius. `bag_test`: the whole bag is held out. `salt` seeds the range noise.
    #[allow(clippy::too_many_arguments)]
    pub fn positive_scan(
        &self,
        scan: &LaserScan,
        legs: &[(f64, f64, f64)],
        secs: f64,
        bag_test: bool,
        salt: u64,
        src: &str,
        stats: &mut LoadStats,
    ) -> Result<Vec<Sample>, InputError> {
        let d = &self.split;
        stats.pos_scans += 1;
        let test = bag_test || (!d.positives_by_bag && d.is_test_block(secs));
        let block = d.block_of(secs);
        let mut out = Vec::new();
        for v in d.variants_for(test, self.variants) {
            let s = v.apply(scan, salt);
            let (seg, feats) = self.det.describe(&s, src)?;
            let cents: Vec<_> = seg.segments.iter().map(|s| s.centroid()).collect();
            for &(lx, ly, _) in legs {
                if v.native() {
                    stats.pos_listed += 1;
                }
                let best = cents
                    .iter()
                    .enumerate()
                    .map(|(i, c)| (i, (c.x - lx).hypot(c.y - ly)))
                    .min_by(|a, b| a.1.total_cmp(&b.1));
                if let Some((i, dist)) = best {
                    if dist <= d.match_radius {
                        if v.native() {
                            stats.pos_matched += 1;
                            stats.pos_inexact += (dist > 1e-3) as usize;
                        }
                        out.push(Sample {
                            f: feats[i],
                            y: true,
                            test,
                            source: 0,
                            block,
                            native: v.native(),
                        });
                    }
                }
            }
        }
        Ok(out)
    }

    /// A negative scan `secs` after the start of its bag: every segment is a non-leg.
    pub fn negative_scan(
        &self,
        scan: &LaserScan,
        secs: f64,
        salt: u64,
        src: &str,
        stats: &mut LoadStats,
    ) -> Result<Vec<Sample>, InputError> {
        let d = &self.split;
        stats.neg_scans += 1;
        let test = d.is_test_block(secs);
        let block = d.block_of(secs);
        let mut out = Vec::new();
        for v in d.variants_for(test, self.variants) {
            let s = v.apply(scan, salt);
            let (_, feats) = self.det.describe(&s, src)?;
            out.extend(feats.into_iter().map(|f| Sample {
                f,
                y: false,
                test,
                source: 0,
                block,
                native: v.native(),
            }));
        }
        Ok(out)
    }
}

/// A simulated scan taken at laser pose `pose` (world frame), with the world positions of
/// every person's two legs. A segment is a leg when its centroid is within 0.12 m of a leg
/// centre (a leg's front arc is a leg radius, 0.06 m, from its centre) or of the midpoint of
/// two legs less than 0.3 m apart (both legs in one segment); it is clutter when it is more
/// than 0.5 m from every leg; anything between is ambiguous and left out. Training only, at
/// every variant.
pub fn simulated_samples(
    det: &LegDetector,
    variants: &[Variant],
    scan: &LaserScan,
    pose: Pose2D,
    people_legs: &[[[f64; 2]; 2]],
    salt: u64,
    src: &str,
) -> Result<Vec<Sample>, InputError> {
    let legs: Vec<[f64; 2]> = people_legs.iter().flatten().copied().collect();
    let mids: Vec<[f64; 2]> = people_legs
        .iter()
        .filter(|l| (l[0][0] - l[1][0]).hypot(l[0][1] - l[1][1]) < 0.3)
        .map(|l| [(l[0][0] + l[1][0]) / 2.0, (l[0][1] + l[1][1]) / 2.0])
        .collect();
    let mut out = Vec::new();
    for v in variants {
        let s = v.apply(scan, salt);
        let (seg, feats) = det.describe(&s, src)?;
        for (g, f) in seg.segments.iter().zip(feats) {
            let w = pose.transform_point(g.centroid());
            let d = |v: &[[f64; 2]]| {
                v.iter()
                    .map(|q| (q[0] - w.x).hypot(q[1] - w.y))
                    .fold(f64::INFINITY, f64::min)
            };
            let (dl, dm) = (d(&legs), d(&mids));
            let y = if dl < 0.12 || dm < 0.12 {
                true
            } else if dl > 0.5 {
                false
            } else {
                continue;
            };
            out.push(Sample {
                f,
                y,
                test: false,
                source: 1,
                block: u64::MAX,
                native: v.native(),
            });
        }
    }
    Ok(out)
}
