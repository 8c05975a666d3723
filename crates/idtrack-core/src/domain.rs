//! The objects that flow between pipeline stages, named as the paper names them.

use crate::time::Stamp;
use serde::{Deserialize, Serialize};

/// Which sensor saw a detection.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
pub struct Modality {
    pub laser: bool,
    pub depth: bool,
}

/// A laser segment classified as a human leg, in the base (or scan) frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LegDetection {
    pub x: f64,
    pub y: f64,
    /// Classifier confidence in [0, 1].
    pub confidence: f64,
}

/// A person detected in one sensor frame (from legs, an upper body, or both), base frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PersonDetection {
    pub stamp: Stamp,
    pub x: f64,
    pub y: f64,
    /// Height of the detected head / upper body centre (0 when only legs saw it).
    pub z: f64,
    pub confidence: f64,
    pub modality: Modality,
}

/// An anonymous person track: the tracker's output `[id, x, y, z]` plus its state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Track {
    pub id: u64,
    pub stamp: Stamp,
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub vx: f64,
    pub vy: f64,
    /// Position covariance (row-major 2x2), m^2.
    pub covariance: [f64; 4],
    /// Frames since creation.
    pub age: u32,
    pub hits: u32,
    /// Consecutive frames without a detection.
    pub misses: u32,
    /// Predicted by the motion model this frame, not observed.
    pub is_occluded: bool,
    /// Confirmed (n of m hits reached).
    pub confirmed: bool,
}

/// An axis-aligned image box, pixels: top-left corner and size.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct BoundingBox {
    pub x: f64,
    pub y: f64,
    pub w: f64,
    pub h: f64,
}

impl BoundingBox {
    pub fn centre(&self) -> (f64, f64) {
        (self.x + self.w / 2.0, self.y + self.h / 2.0)
    }
    pub fn area(&self) -> f64 {
        self.w.max(0.0) * self.h.max(0.0)
    }
    /// Intersection over union.
    pub fn iou(&self, o: &BoundingBox) -> f64 {
        let x0 = self.x.max(o.x);
        let y0 = self.y.max(o.y);
        let x1 = (self.x + self.w).min(o.x + o.w);
        let y1 = (self.y + self.h).min(o.y + o.h);
        let inter = (x1 - x0).max(0.0) * (y1 - y0).max(0.0);
        let union = self.area() + o.area() - inter;
        if union <= 0.0 {
            0.0
        } else {
            inter / union
        }
    }
}

/// The name given to faces below the recognition threshold.
pub const UNKNOWN: &str = "unknown";

/// A recognised (or unknown) face: the face recogniser's output `[name, u, v]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FaceObservation {
    pub stamp: Stamp,
    /// Gallery name, or [`UNKNOWN`].
    pub name: String,
    /// Classifier score (cosine similarity for the nearest-neighbour classifier).
    pub score: f64,
    /// Bounding-box centre, pixels (u = column, v = row).
    pub u: f64,
    pub v: f64,
    pub bbox: BoundingBox,
}

impl FaceObservation {
    pub fn is_known(&self) -> bool {
        self.name != UNKNOWN
    }
}

/// A tracked person with an identity: SNNTS's output `[name, x, y, z]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IdentifiedPerson {
    pub stamp: Stamp,
    /// `None` until a face has named the track.
    pub name: Option<String>,
    /// The anonymous track this came from (`None` for methods without a tracker).
    pub track_id: Option<u64>,
    pub x: f64,
    pub y: f64,
    pub z: f64,
    /// Confidence in the name, [0, 1] (1 for methods without a notion of it).
    pub name_confidence: f64,
}

/// Why a controller stopped the robot.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    /// The target is not among the identified people.
    TargetLost,
    /// The target's identity confidence is below the controller's threshold.
    IdentityUncertain,
    /// Something is closer than the safety distance.
    SafetyStop,
    /// No laser scan for too long: the robot cannot see what is ahead.
    SensorStale,
}

/// What a following controller asks of the base.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FollowCommand {
    pub stamp: Stamp,
    pub twist: crate::geometry::Twist,
    /// Set when the command is a stop for a reason other than having arrived.
    pub stop: Option<StopReason>,
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn iou() {
        let a = BoundingBox {
            x: 0.0,
            y: 0.0,
            w: 2.0,
            h: 2.0,
        };
        let b = BoundingBox {
            x: 1.0,
            y: 0.0,
            w: 2.0,
            h: 2.0,
        };
        assert!((a.iou(&b) - 2.0 / 6.0).abs() < 1e-12);
        assert_eq!(a.iou(&BoundingBox { x: 5.0, ..a }), 0.0);
    }
}
