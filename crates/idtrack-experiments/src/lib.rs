//! Reproduces the paper's evaluation (Sec. V-VI) in the simulator: Exp 1-5 with every method,
//! several seeds, the paper's metrics plus CLEAR-MOT / IDF1, Table I and Table II with the paper's
//! numbers beside ours, bar charts and `results.json`.
//!
//! * [`face_model`]: the fast statistical recogniser for `--faces model`.
//! * [`scoring`]: per-run scoring with idtrack-eval.
//! * [`report`], [`charts`]: tables, JSON, Markdown, PNG.
//! * [`hard_moment`]: the README's top-down picture of a frame where SNNTS and ours disagree.

pub mod calibrate;
pub mod charts;
pub mod diagnose;
pub mod face_model;
pub mod hard_moment;
pub mod report;
pub mod scoring;

use serde::{Deserialize, Serialize};

/// The four methods compared.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum Method {
    /// Baseline (a), the paper's "FaceNet": recognised faces placed by depth, no tracker.
    FaceDepth,
    /// Baseline (b), the paper's "SPENCER": the tracker named by hand at the first frame.
    FirstFrameIds,
    /// The paper's SNNTS.
    Snnts,
    /// Our improved fusion.
    Improved,
}

impl Method {
    pub const ALL: [Method; 4] = [
        Method::FaceDepth,
        Method::FirstFrameIds,
        Method::Snnts,
        Method::Improved,
    ];

    /// The key in `results.json`.
    pub fn key(self) -> &'static str {
        match self {
            Method::FaceDepth => "facenet_depth",
            Method::FirstFrameIds => "tracker_first_frame_ids",
            Method::Snnts => "snnts",
            Method::Improved => "improved",
        }
    }

    /// Column header: ours, with the paper's name.
    pub fn label(self) -> &'static str {
        match self {
            Method::FaceDepth => "facenet_depth (paper: FaceNet)",
            Method::FirstFrameIds => "tracker_first_frame_ids (paper: SPENCER)",
            Method::Snnts => "snnts (paper: proposed)",
            Method::Improved => "improved (ours)",
        }
    }

    pub fn from_key(s: &str) -> Option<Method> {
        Method::ALL.into_iter().find(|m| m.key() == s)
    }

    /// The runtime's fusion of this method.
    pub fn fusion(self) -> idtrack_pipeline::FusionMethod {
        use idtrack_pipeline::FusionMethod as F;
        match self {
            Method::FaceDepth => F::FaceDepth,
            Method::FirstFrameIds => F::FirstFrameIds,
            Method::Snnts => F::Snnts,
            Method::Improved => F::Improved,
        }
    }
}

#[cfg(feature = "real-faces")]
pub mod face_stream;
pub mod pipeline;
#[cfg(feature = "real-faces")]
pub mod real_faces;
pub mod runner;
