//! A short memory of tracker outputs so that a face can be compared with the tracks *at the face's
//! stamp*.
//!
//! The camera (and the face recogniser, with its latency) and the laser tracker run at different
//! rates: a face stamped at `t` usually falls between two tracker outputs. Matching it to whatever
//! tracker output came last would compare headings of people who have since moved (at 1.5 m/s and
//! 2 m range, 70 ms is 3 degrees). [`TrackHistory::tracks_at`] interpolates between the two
//! bracketing outputs, and extrapolates with the track's velocity a short way past either end.

use idtrack_core::{Stamp, Track};
use std::collections::VecDeque;

/// Tracker outputs of the last few seconds.
#[derive(Debug, Clone)]
pub struct TrackHistory {
    /// How long outputs are kept, seconds.
    keep_s: f64,
    /// How far past the first or last output a track may be extrapolated, seconds.
    max_extrapolation_s: f64,
    frames: VecDeque<(Stamp, Vec<Track>)>,
    /// Tracks dropped because a field was not finite.
    pub dropped_non_finite: usize,
    /// Times the history was cleared because time went backwards (a looping bag).
    pub resets: usize,
}

impl TrackHistory {
    pub fn new(keep_s: f64, max_extrapolation_s: f64) -> Self {
        TrackHistory {
            keep_s,
            max_extrapolation_s,
            frames: VecDeque::new(),
            dropped_non_finite: 0,
            resets: 0,
        }
    }

    /// Record one tracker output (all tracks at one stamp). Tracks with non-finite fields are
    /// dropped and counted. A stamp earlier than the last one clears the history.
    pub fn push(&mut self, stamp: Stamp, tracks: &[Track]) {
        if let Some((last, _)) = self.frames.back() {
            if stamp < *last {
                self.frames.clear();
                self.resets += 1;
            }
        }
        let mut kept = Vec::with_capacity(tracks.len());
        for t in tracks {
            if [t.x, t.y, t.z, t.vx, t.vy].iter().all(|v| v.is_finite()) {
                kept.push(t.clone());
            } else {
                self.dropped_non_finite += 1;
            }
        }
        if let Some((last, frame)) = self.frames.back_mut() {
            if *last == stamp {
                *frame = kept;
                return;
            }
        }
        self.frames.push_back((stamp, kept));
        while let Some((first, _)) = self.frames.front() {
            if stamp.secs_since(*first) > self.keep_s && self.frames.len() > 1 {
                self.frames.pop_front();
            } else {
                break;
            }
        }
    }

    /// The latest tracker output.
    pub fn latest(&self) -> Option<(Stamp, &[Track])> {
        self.frames.back().map(|(s, t)| (*s, t.as_slice()))
    }

    /// Tracker outputs held.
    pub fn len(&self) -> usize {
        self.frames.len()
    }

    pub fn is_empty(&self) -> bool {
        self.frames.is_empty()
    }

    /// Track states at `stamp`: interpolated between the two outputs that bracket it, or
    /// extrapolated with each track's velocity by at most `max_extrapolation_s`. A track that ends
    /// (or starts) between the two outputs is extrapolated from the one it is in.
    pub fn tracks_at(&self, stamp: Stamp) -> Vec<Track> {
        if self.frames.is_empty() {
            return Vec::new();
        }
        // Index of the first frame strictly after `stamp`.
        let after = self.frames.partition_point(|(s, _)| *s <= stamp);
        let before = after.checked_sub(1).map(|i| &self.frames[i]);
        let next = self.frames.get(after);
        let mut out = Vec::new();
        match (before, next) {
            (Some((s0, f0)), Some((s1, f1))) => {
                let span = s1.secs_since(*s0);
                let a = if span > 0.0 {
                    stamp.secs_since(*s0) / span
                } else {
                    0.0
                };
                for t0 in f0 {
                    if let Some(t1) = f1.iter().find(|t| t.id == t0.id) {
                        out.push(lerp(t0, t1, a, stamp));
                    } else if let Some(t) = self.extrapolate(t0, *s0, stamp) {
                        out.push(t);
                    }
                }
                for t1 in f1 {
                    if !f0.iter().any(|t| t.id == t1.id) {
                        if let Some(t) = self.extrapolate(t1, *s1, stamp) {
                            out.push(t);
                        }
                    }
                }
            }
            (Some((s0, f0)), None) => {
                out.extend(f0.iter().filter_map(|t| self.extrapolate(t, *s0, stamp)));
            }
            (None, Some((s1, f1))) => {
                out.extend(f1.iter().filter_map(|t| self.extrapolate(t, *s1, stamp)));
            }
            (None, None) => {}
        }
        out
    }

    fn extrapolate(&self, t: &Track, from: Stamp, to: Stamp) -> Option<Track> {
        let dt = to.secs_since(from);
        if dt.abs() > self.max_extrapolation_s {
            return None;
        }
        Some(Track {
            stamp: to,
            x: t.x + t.vx * dt,
            y: t.y + t.vy * dt,
            ..t.clone()
        })
    }
}

fn lerp(t0: &Track, t1: &Track, a: f64, stamp: Stamp) -> Track {
    let l = |p: f64, q: f64| p + (q - p) * a;
    Track {
        stamp,
        x: l(t0.x, t1.x),
        y: l(t0.y, t1.y),
        z: l(t0.z, t1.z),
        vx: l(t0.vx, t1.vx),
        vy: l(t0.vy, t1.vy),
        ..t1.clone()
    }
}

/// A confirmed track at a position, for tests and scripted inputs.
pub fn track(id: u64, stamp: Stamp, x: f64, y: f64, vx: f64, vy: f64) -> Track {
    Track {
        id,
        stamp,
        x,
        y,
        z: 0.0,
        vx,
        vy,
        covariance: [0.01, 0.0, 0.0, 0.01],
        age: 10,
        hits: 10,
        misses: 0,
        is_occluded: false,
        confirmed: true,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn s(t: f64) -> Stamp {
        Stamp::from_secs_f64(t)
    }

    #[test]
    fn interpolates_between_outputs() {
        let mut h = TrackHistory::new(2.0, 0.5);
        h.push(s(0.0), &[track(1, s(0.0), 1.0, 0.0, 1.0, 0.0)]);
        h.push(s(0.1), &[track(1, s(0.1), 1.1, 0.2, 1.0, 0.0)]);
        let t = h.tracks_at(s(0.05));
        assert_eq!(t.len(), 1);
        assert!((t[0].x - 1.05).abs() < 1e-9 && (t[0].y - 0.1).abs() < 1e-9);
        assert_eq!(t[0].stamp, s(0.05));
    }

    #[test]
    fn extrapolates_a_short_way_only() {
        let mut h = TrackHistory::new(2.0, 0.5);
        h.push(s(1.0), &[track(1, s(1.0), 1.0, 0.0, 0.0, 1.0)]);
        let t = h.tracks_at(s(1.2));
        assert!((t[0].y - 0.2).abs() < 1e-9);
        assert!(h.tracks_at(s(1.6)).is_empty());
        // Before the first output, back-extrapolated.
        assert!((h.tracks_at(s(0.9))[0].y + 0.1).abs() < 1e-9);
    }

    #[test]
    fn track_ending_between_outputs_is_extrapolated() {
        let mut h = TrackHistory::new(2.0, 0.5);
        h.push(
            s(0.0),
            &[
                track(1, s(0.0), 1.0, 0.0, 0.0, 0.0),
                track(2, s(0.0), 2.0, 0.0, 1.0, 0.0),
            ],
        );
        h.push(s(0.1), &[track(1, s(0.1), 1.0, 0.0, 0.0, 0.0)]);
        let t = h.tracks_at(s(0.05));
        assert_eq!(t.len(), 2);
        let t2 = t.iter().find(|t| t.id == 2).unwrap();
        assert!((t2.x - 2.05).abs() < 1e-9);
    }

    #[test]
    fn bad_tracks_dropped_and_time_reversal_resets() {
        let mut h = TrackHistory::new(2.0, 0.5);
        h.push(s(5.0), &[track(1, s(5.0), f64::NAN, 0.0, 0.0, 0.0)]);
        assert_eq!(h.dropped_non_finite, 1);
        assert!(h.tracks_at(s(5.0)).is_empty());
        h.push(s(1.0), &[track(1, s(1.0), 1.0, 0.0, 0.0, 0.0)]);
        assert_eq!(h.resets, 1);
        assert_eq!(h.tracks_at(s(1.0)).len(), 1);
    }

    #[test]
    fn old_outputs_forgotten() {
        let mut h = TrackHistory::new(1.0, 0.2);
        for i in 0..30 {
            h.push(s(i as f64 * 0.1), &[track(1, s(0.0), 1.0, 0.0, 0.0, 0.0)]);
        }
        assert!(h.frames.len() <= 12);
        assert!(h.tracks_at(s(0.5)).is_empty());
    }
}
