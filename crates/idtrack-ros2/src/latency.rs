//! Wall-clock latencies of the live node (a scan taken from DDS to its `People` published, an
//! image taken to its faces in the fusion), as a histogram of fixed size: memory stays flat
//! however long the node runs, and the quantiles are within one bucket (5 %) of the truth.

use std::time::Duration;

/// Bucket `i` holds latencies in `[GROWTH^i, GROWTH^(i+1))` microseconds.
const GROWTH: f64 = 1.05;
/// Up to 1.05^500 us (about 11 hours); longer ones go in the last bucket.
const BUCKETS: usize = 500;

/// Counts of latencies by size.
#[derive(Debug, Clone)]
pub struct Latency {
    buckets: Box<[u64; BUCKETS]>,
    count: u64,
    max_us: u64,
}

impl Default for Latency {
    fn default() -> Self {
        Latency {
            buckets: Box::new([0; BUCKETS]),
            count: 0,
            max_us: 0,
        }
    }
}

/// A latency summary, microseconds (`Eq`, so snapshots of it compare).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct Quantiles {
    pub count: u64,
    pub p50_us: u64,
    pub p99_us: u64,
    pub max_us: u64,
}

impl std::fmt::Display for Quantiles {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.count == 0 {
            return write!(f, "none");
        }
        let ms = |us: u64| us as f64 / 1000.0;
        write!(
            f,
            "p50 {:.2} ms, p99 {:.2} ms, max {:.2} ms over {}",
            ms(self.p50_us),
            ms(self.p99_us),
            ms(self.max_us),
            self.count
        )
    }
}

impl Latency {
    pub fn record(&mut self, d: Duration) {
        let us = d.as_micros().min(u64::MAX as u128) as u64;
        let i = if us <= 1 {
            0
        } else {
            ((us as f64).ln() / GROWTH.ln()) as usize
        };
        self.buckets[i.min(BUCKETS - 1)] += 1;
        self.count += 1;
        self.max_us = self.max_us.max(us);
    }

    pub fn count(&self) -> u64 {
        self.count
    }

    /// The latency below which a share `q` (0 to 1) of the recorded ones lie: the upper edge
    /// of its bucket, capped at the largest seen.
    pub fn quantile_us(&self, q: f64) -> u64 {
        if self.count == 0 {
            return 0;
        }
        let rank = ((q * self.count as f64).ceil() as u64).clamp(1, self.count);
        let mut seen = 0;
        for (i, n) in self.buckets.iter().enumerate() {
            seen += n;
            if seen >= rank {
                let upper = GROWTH.powi(i as i32 + 1).ceil() as u64;
                return upper.min(self.max_us);
            }
        }
        self.max_us
    }

    pub fn quantiles(&self) -> Quantiles {
        Quantiles {
            count: self.count,
            p50_us: self.quantile_us(0.5),
            p99_us: self.quantile_us(0.99),
            max_us: self.max_us,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_are_within_a_bucket_and_memory_does_not_grow() {
        let mut l = Latency::default();
        assert_eq!(l.quantiles(), Quantiles::default());
        // 1..=1000 us: p50 is 500, p99 is 990, each within 5 %.
        for us in 1..=1000u64 {
            l.record(Duration::from_micros(us));
        }
        let q = l.quantiles();
        assert_eq!((q.count, q.max_us), (1000, 1000));
        assert!((500..=525).contains(&q.p50_us), "{q:?}");
        assert!((990..=1000).contains(&q.p99_us), "{q:?}");
        // An hour-long outlier lands in the last bucket; p99 does not move much.
        l.record(Duration::from_secs(7200));
        assert_eq!(l.quantile_us(1.0), 7_200_000_000);
        assert!((990..=1050).contains(&l.quantile_us(0.99)));
        assert_eq!(std::mem::size_of_val(&*l.buckets), BUCKETS * 8);
    }
}
