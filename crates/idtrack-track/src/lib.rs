//! Anonymous person tracker, the first half of the paper's pipeline (its "Person Tracker", taken
//! from SPENCER): laser legs and depth upper bodies are detected, fused, and tracked with a
//! constant-velocity Kalman filter per person. Output: [`idtrack_core::Track`]s `[id, x, y, z]` in
//! the robot base frame at the laser rate.
//!
//! Stages, each a plain type with one config:
//! - [`segment`]: scan -> segments (jump distance 0.13 m, min 3 points; bad beams counted)
//! - [`features`]: segment -> 17 geometric features (Arras et al. 2007 + leg_tracker's)
//! - [`forest`]: features -> leg probability (random forest trained by `idtrack legs train`)
//! - [`boost`]: the same with AdaBoost over decision stumps (Arras et al.), `--classifier adaboost`
//! - [`legs`]: legs -> people (pairing, single legs allowed)
//! - [`depth`]: depth image -> upper-body detections (any size, u16 mm or f32 m)
//! - [`fusion`]: laser + depth detections -> fused detections (0.5 m gate)
//! - [`tracker`]: [`PersonTracker`], everything above plus tracking.
//! - [`augment`]: training-time scan augmentation (coarser beams, noisier ranges).
//! - [`static_map`]: [`StaticMap`], static structure in the odometry frame, whose legs are dropped.
//! - [`visibility`]: what a scan shows where a track coasts (seen through, behind structure).
//! - [`odom`]: [`OdomBuffer`], the base pose at a scan's stamp from odometry at its own rate.
//! - [`training`]: labelling segments and fitting the leg classifier (`idtrack legs train|eval`).

pub mod augment;
pub mod bench;
pub mod boost;
mod connect;
pub mod depth;
pub mod features;
pub mod forest;
pub mod fusion;
pub mod legs;
mod nearest;
pub mod odom;
pub mod segment;
pub mod static_map;
pub mod synth;
pub mod tracker;
pub mod training;
pub mod visibility;

pub use boost::{BoostParams, BoostedStumps};
pub use depth::{UpperBodyConfig, UpperBodyDetector};
pub use features::{
    compute_features, compute_scan_features, FeatureScan, LegFeatures, FEATURE_NAMES, NUM_FEATURES,
};
pub use forest::{
    load_classifier, BinaryScores, ForestParams, LegClassifier, ModelError, RandomForest,
};
pub use fusion::{fuse_detections, FusedDetection, FusionConfig};
pub use legs::{pair_legs, LaserPerson, LegDetector, LegDetectorConfig, LegScan, PairingConfig};
pub use odom::OdomBuffer;
pub use segment::{segment_scan, segment_scan_with, Search, Segment, SegmentConfig, Segmentation};
pub use static_map::{StaticMap, StaticMapConfig};
pub use tracker::{
    AssociationConfig, AssociationMethod, EuclideanDistance, KalmanConfig, LifecycleConfig,
    MahalanobisDistance, PersonTracker, TrackDistance, TrackView, TrackerConfig, TrackerStats,
    RENAMED_FIELDS, STATIONARY_MIN_SPAN_S,
};
pub use visibility::{ScanView, Visibility, VisibilityConfig};
