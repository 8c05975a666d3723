//! Fusion of laser and depth person detections (what SPENCER's detection aggregation does):
//! nearest neighbour in the base frame inside a gate, keeping which sensors saw each person.

use crate::legs::LaserPerson;
use idtrack_core::{Modality, PersonDetection};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct FusionConfig {
    /// Laser and depth detections closer than this are one person, metres (the 0.5 m:
    /// about a shoulder width, the scale of the depth detector's position error at 5 m).
    pub gate: f64,
}

impl Default for FusionConfig {
    fn default() -> Self {
        FusionConfig { gate: 0.5 }
    }
}

/// A person detection ready for the tracker, base frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FusedDetection {
    pub detection: PersonDetection,
    /// Legs the laser saw (0 when only the depth detector saw the person).
    pub legs: u8,
}

impl From<LaserPerson> for FusedDetection {
    fn from(l: LaserPerson) -> Self {
        FusedDetection {
            detection: l.detection,
            legs: l.legs,
        }
    }
}

impl FusedDetection {
    pub fn depth_only(d: PersonDetection) -> Self {
        FusedDetection {
            detection: d,
            legs: 0,
        }
    }
}

/// Greedy nearest-neighbour fusion, closest pair first. A fused detection takes x, y from the laser
/// (centimetre accurate), z from the depth detector (the laser cannot see height), the laser's stamp,
/// and confidence `1 - (1 - c_laser)(1 - c_depth)`. Unmatched detections pass through unchanged.
pub fn fuse_detections(
    laser: &[LaserPerson],
    depth: &[PersonDetection],
    cfg: &FusionConfig,
) -> Vec<FusedDetection> {
    let mut pairs = Vec::new();
    for (i, l) in laser.iter().enumerate() {
        for (j, d) in depth.iter().enumerate() {
            let dist = (l.detection.x - d.x).hypot(l.detection.y - d.y);
            if dist <= cfg.gate {
                pairs.push((dist, i, j));
            }
        }
    }
    pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut lu = vec![false; laser.len()];
    let mut du = vec![false; depth.len()];
    let mut out = Vec::with_capacity(laser.len() + depth.len());
    for (_, i, j) in pairs {
        if lu[i] || du[j] {
            continue;
        }
        lu[i] = true;
        du[j] = true;
        let (l, d) = (&laser[i].detection, &depth[j]);
        out.push(FusedDetection {
            detection: PersonDetection {
                stamp: l.stamp,
                x: l.x,
                y: l.y,
                z: d.z,
                confidence: 1.0 - (1.0 - l.confidence) * (1.0 - d.confidence),
                modality: Modality {
                    laser: true,
                    depth: true,
                },
            },
            legs: laser[i].legs,
        });
    }
    for (i, l) in laser.iter().enumerate() {
        if !lu[i] {
            out.push((*l).into());
        }
    }
    for (j, d) in depth.iter().enumerate() {
        if !du[j] {
            out.push(FusedDetection::depth_only(*d));
        }
    }
    out
}
