//! Coordinate frames over time, as ROS's tf2 keeps them: a tree of named frames whose edges are
//! stamped transforms (`/tf`, interpolated in time) or fixed ones (`/tf_static`). A recording or a
//! live robot gives the transforms; [`TfBuffer::lookup`] answers "where was frame A in frame B at
//! this stamp" through the tree.
//!
//! Invariants: every frame has at most one parent (a second parent for the same child replaces
//! the first, as tf2 warns and does); a dynamic edge keeps `history` seconds of samples in stamp
//! order; a sample older than the newest of its edge by more than `history` clears that edge (a
//! bag that loops, a clock that jumps back) and is counted.

use crate::time::Stamp;
use nalgebra::{Isometry3, Translation3};
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, VecDeque};

/// One transform, as `geometry_msgs/TransformStamped`: the pose of `child` in `parent`, so it
/// maps `child` coordinates into `parent` coordinates.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FrameTransform {
    pub stamp: Stamp,
    pub parent: String,
    pub child: String,
    pub transform: Isometry3<f64>,
}

/// Why a lookup failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TfError {
    #[error("frame {0:?} is not in the transform tree")]
    UnknownFrame(String),
    #[error("frames {0:?} and {1:?} are not connected in the transform tree")]
    NotConnected(String, String),
    #[error(
        "transform {parent:?} -> {child:?} has no data near {stamp} (held: {first} to {last}; \
         extrapolation is limited to {limit} s)"
    )]
    Extrapolation {
        parent: String,
        child: String,
        stamp: Stamp,
        first: Stamp,
        last: Stamp,
        limit: f64,
    },
}

/// Counters of what the buffer did with odd input.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct TfStats {
    /// Transforms inserted.
    pub inserted: u64,
    /// Transforms refused: non-finite numbers, an empty frame name, or a frame its own parent.
    pub rejected: u64,
    /// Edges cleared because a sample went back in time by more than `history`.
    pub time_jumps: u64,
    /// Edges whose parent changed.
    pub reparented: u64,
}

#[derive(Debug, Clone)]
struct Edge {
    parent: String,
    /// `Some` for a static edge.
    fixed: Option<Isometry3<f64>>,
    samples: VecDeque<(Stamp, Isometry3<f64>)>,
}

/// The transform tree over time.
#[derive(Debug, Clone)]
pub struct TfBuffer {
    /// Edges by child frame.
    edges: BTreeMap<String, Edge>,
    /// Seconds of samples kept per dynamic edge (tf2 keeps 10 s).
    pub history: f64,
    /// How far past an edge's newest (or before its oldest) sample a lookup may extrapolate
    /// (holding the end sample), seconds. tf2 allows none; a small tolerance lets a scan stamped a
    /// few milliseconds after the last `/tf` message be answered without waiting.
    pub max_extrapolation: f64,
    stats: TfStats,
}

impl Default for TfBuffer {
    /// 10 s of history (tf2's default), 0.1 s of extrapolation.
    fn default() -> Self {
        TfBuffer::new(10.0, 0.1)
    }
}

fn finite(t: &Isometry3<f64>) -> bool {
    t.translation.vector.iter().all(|v| v.is_finite())
        && t.rotation.coords.iter().all(|v| v.is_finite())
}

fn interpolate(
    a: &(Stamp, Isometry3<f64>),
    b: &(Stamp, Isometry3<f64>),
    t: Stamp,
) -> Isometry3<f64> {
    let span = b.0.secs_since(a.0);
    if span <= 0.0 {
        return b.1;
    }
    let f = (t.secs_since(a.0) / span).clamp(0.0, 1.0);
    let tr = a.1.translation.vector.lerp(&b.1.translation.vector, f);
    let rot =
        a.1.rotation
            .try_slerp(&b.1.rotation, f, 1e-9)
            .unwrap_or(b.1.rotation);
    Isometry3::from_parts(Translation3::from(tr), rot)
}

impl TfBuffer {
    pub fn new(history: f64, max_extrapolation: f64) -> Self {
        TfBuffer {
            edges: BTreeMap::new(),
            history,
            max_extrapolation,
            stats: TfStats::default(),
        }
    }

    pub fn stats(&self) -> TfStats {
        self.stats
    }

    /// Whether `frame` is known (as a child or as a parent).
    pub fn has_frame(&self, frame: &str) -> bool {
        self.edges.contains_key(frame) || self.edges.values().any(|e| e.parent == frame)
    }

    /// Every frame name known, sorted.
    pub fn frames(&self) -> Vec<String> {
        let mut v: Vec<String> = self
            .edges
            .iter()
            .flat_map(|(c, e)| [c.clone(), e.parent.clone()])
            .collect();
        v.sort();
        v.dedup();
        v
    }

    /// Adds a transform; `is_static` for `/tf_static`. Returns false when it was refused
    /// (counted in [`TfStats::rejected`]).
    pub fn insert(&mut self, t: &FrameTransform, is_static: bool) -> bool {
        if !finite(&t.transform) || t.parent.is_empty() || t.child.is_empty() || t.parent == t.child
        {
            self.stats.rejected += 1;
            return false;
        }
        let history = self.history;
        let edge = self.edges.entry(t.child.clone()).or_insert_with(|| Edge {
            parent: t.parent.clone(),
            fixed: None,
            samples: VecDeque::new(),
        });
        if edge.parent != t.parent {
            edge.parent = t.parent.clone();
            edge.fixed = None;
            edge.samples.clear();
            self.stats.reparented += 1;
        }
        self.stats.inserted += 1;
        if is_static {
            edge.fixed = Some(t.transform);
            edge.samples.clear();
            return true;
        }
        edge.fixed = None;
        if let Some(&(last, _)) = edge.samples.back() {
            if t.stamp.secs_since(last) < -history {
                edge.samples.clear();
                self.stats.time_jumps += 1;
            }
        }
        // Keep stamp order: out-of-order samples (two publishers) go to their place.
        let i = edge.samples.partition_point(|(s, _)| *s <= t.stamp);
        if i > 0 && edge.samples[i - 1].0 == t.stamp {
            edge.samples[i - 1].1 = t.transform;
        } else {
            edge.samples.insert(i, (t.stamp, t.transform));
        }
        let newest = edge.samples.back().map(|(s, _)| *s).unwrap_or(t.stamp);
        while edge.samples.len() > 2
            && edge
                .samples
                .front()
                .is_some_and(|(s, _)| newest.secs_since(*s) > history)
        {
            edge.samples.pop_front();
        }
        true
    }

    /// The transform of edge `child` (its pose in its parent) at `stamp`.
    fn edge_at(&self, child: &str, e: &Edge, stamp: Stamp) -> Result<Isometry3<f64>, TfError> {
        if let Some(f) = e.fixed {
            return Ok(f);
        }
        let (Some(first), Some(last)) = (e.samples.front(), e.samples.back()) else {
            return Err(TfError::UnknownFrame(child.to_string()));
        };
        let out_of_range = stamp.secs_since(last.0) > self.max_extrapolation
            || first.0.secs_since(stamp) > self.max_extrapolation;
        if out_of_range {
            return Err(TfError::Extrapolation {
                parent: e.parent.clone(),
                child: child.to_string(),
                stamp,
                first: first.0,
                last: last.0,
                limit: self.max_extrapolation,
            });
        }
        if stamp >= last.0 {
            return Ok(last.1);
        }
        if stamp <= first.0 {
            return Ok(first.1);
        }
        let i = e.samples.partition_point(|(s, _)| *s <= stamp);
        Ok(interpolate(&e.samples[i - 1], &e.samples[i], stamp))
    }

    /// `frame` and its ancestors, root last (stops at a cycle).
    fn ancestors<'a>(&'a self, frame: &'a str) -> Vec<&'a str> {
        let mut up = vec![];
        let mut cur = frame;
        up.push(cur);
        while let Some(e) = self.edges.get(cur) {
            if up.len() > self.edges.len() {
                break; // a cycle (a -> b -> a)
            }
            cur = &e.parent;
            up.push(cur);
        }
        up
    }

    /// The pose of `frame` in its ancestor `up_to` at `stamp` (only the edges in between are
    /// asked, as tf2 does: a laser's static mount is answered however old the odometry is).
    fn pose_in_ancestor(
        &self,
        frame: &str,
        up_to: &str,
        stamp: Stamp,
    ) -> Result<Isometry3<f64>, TfError> {
        let mut acc = Isometry3::identity();
        let mut cur = frame;
        while cur != up_to {
            let Some(e) = self.edges.get(cur) else {
                return Err(TfError::UnknownFrame(cur.to_string()));
            };
            acc = self.edge_at(cur, e, stamp)? * acc;
            cur = &e.parent;
        }
        Ok(acc)
    }

    /// The pose of `source` in `target` at `stamp`: it maps `source` coordinates into `target`
    /// coordinates (tf2's `lookupTransform(target, source, stamp)`).
    pub fn lookup(
        &self,
        target: &str,
        source: &str,
        stamp: Stamp,
    ) -> Result<Isometry3<f64>, TfError> {
        if target == source {
            return Ok(Isometry3::identity());
        }
        for f in [target, source] {
            if !self.has_frame(f) {
                return Err(TfError::UnknownFrame(f.to_string()));
            }
        }
        let s = self.ancestors(source);
        let t = self.ancestors(target);
        let Some(common) = s.iter().find(|f| t.contains(f)) else {
            return Err(TfError::NotConnected(target.into(), source.into()));
        };
        let source_in_common = self.pose_in_ancestor(source, common, stamp)?;
        let target_in_common = self.pose_in_ancestor(target, common, stamp)?;
        Ok(target_in_common.inverse() * source_in_common)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Point3, UnitQuaternion, Vector3};

    fn tf(stamp: f64, parent: &str, child: &str, x: f64, y: f64, yaw: f64) -> FrameTransform {
        FrameTransform {
            stamp: Stamp::from_secs_f64(stamp),
            parent: parent.into(),
            child: child.into(),
            transform: Isometry3::from_parts(
                Translation3::new(x, y, 0.0),
                UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw),
            ),
        }
    }

    /// odom -> base_link moving, base_link -> laser static, map -> odom static: a laser point
    /// goes to odom and back, with interpolation between samples.
    #[test]
    fn chains_interpolates_and_inverts() {
        let mut b = TfBuffer::default();
        b.insert(&tf(0.0, "base_link", "laser", 0.2, 0.0, 0.0), true);
        b.insert(&tf(1.0, "odom", "base_link", 0.0, 0.0, 0.0), false);
        b.insert(
            &tf(
                2.0,
                "odom",
                "base_link",
                1.0,
                0.0,
                std::f64::consts::FRAC_PI_2,
            ),
            false,
        );
        let at = Stamp::from_secs_f64(1.5);
        let t = b.lookup("odom", "laser", at).unwrap();
        // Base at (0.5, 0) turned 45 deg; the laser 0.2 ahead of it.
        let p = t * Point3::new(1.0, 0.0, 0.0);
        let c = std::f64::consts::FRAC_PI_4.cos();
        assert!((p.x - (0.5 + 1.2 * c)).abs() < 1e-9, "{p:?}");
        assert!((p.y - 1.2 * c).abs() < 1e-9, "{p:?}");
        let back = b.lookup("laser", "odom", at).unwrap() * p;
        assert!((back - Point3::new(1.0, 0.0, 0.0)).norm() < 1e-9);
        // Siblings: laser in base_link is the static mount at any stamp.
        let m = b
            .lookup("base_link", "laser", Stamp::from_secs_f64(99.0))
            .unwrap();
        assert!((m.translation.x - 0.2).abs() < 1e-12);
    }

    #[test]
    fn refuses_what_it_cannot_answer() {
        let mut b = TfBuffer::default();
        b.insert(&tf(1.0, "odom", "base_link", 0.0, 0.0, 0.0), false);
        b.insert(&tf(2.0, "odom", "base_link", 1.0, 0.0, 0.0), false);
        b.insert(&tf(0.0, "map", "other", 0.0, 0.0, 0.0), true);
        assert!(matches!(
            b.lookup("odom", "laser", Stamp::from_secs_f64(1.5)),
            Err(TfError::UnknownFrame(f)) if f == "laser"
        ));
        assert!(matches!(
            b.lookup("odom", "other", Stamp::from_secs_f64(1.5)),
            Err(TfError::NotConnected(..))
        ));
        // 0.05 s past the last sample is held; 0.5 s past is refused.
        assert!(b
            .lookup("odom", "base_link", Stamp::from_secs_f64(2.05))
            .is_ok());
        let e = b.lookup("odom", "base_link", Stamp::from_secs_f64(2.5));
        assert!(matches!(e, Err(TfError::Extrapolation { .. })), "{e:?}");
        // Bad input is refused and counted.
        let mut nan = tf(3.0, "odom", "base_link", f64::NAN, 0.0, 0.0);
        assert!(!b.insert(&nan, false));
        nan = tf(3.0, "odom", "odom", 0.0, 0.0, 0.0);
        assert!(!b.insert(&nan, false));
        assert_eq!(b.stats().rejected, 2);
    }

    #[test]
    fn a_jump_back_clears_the_edge_and_history_is_bounded() {
        let mut b = TfBuffer::new(1.0, 0.1);
        for k in 0..1000 {
            b.insert(
                &tf(
                    100.0 + 0.02 * k as f64,
                    "odom",
                    "base_link",
                    k as f64,
                    0.0,
                    0.0,
                ),
                false,
            );
        }
        assert!(b.edges["base_link"].samples.len() <= 52);
        // A bag that loops: back to t = 100.
        b.insert(&tf(100.0, "odom", "base_link", -5.0, 0.0, 0.0), false);
        assert_eq!(b.stats().time_jumps, 1);
        let t = b
            .lookup("odom", "base_link", Stamp::from_secs_f64(100.0))
            .unwrap();
        assert_eq!(t.translation.x, -5.0);
    }
}
