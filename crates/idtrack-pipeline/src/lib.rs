//! The idtrack runtime: one [`Pipeline`] built from one [`PipelineConfig`].
//!
//! A pipeline takes the stamped [`SensorMessage`]s of a robot (a recording, the simulator, a live
//! driver) in stamp order and gives, per laser scan, who is where ([`IdentifiedPerson`]s in the
//! base frame) and, when following is on, the [`FollowCommand`]. Time comes only with the data: no
//! stage reads a clock. The stages, in the order one scan passes them:
//!
//! 1. the anonymous tracker ([`idtrack_track::PersonTracker`]: laser legs plus depth upper bodies);
//! 2. the face source ([`FaceSource`], on colour images, at most `faces.rate_hz`);
//! 3. the identity fusion (a `Box<dyn` [`IdentityFusion`]`>`: SNNTS, the improved fusion, or one
//!    of the paper's two baselines);
//! 4. the follower ([`idtrack_fusion::FollowController`] with the scan's returns as obstacles).
//!
//! Ground truth never enters: scoring and the simulator's oracles sit beside the pipeline, in the
//! crates that run experiments.
//!
//! [`SensorMessage`]: idtrack_core::SensorMessage
//! [`IdentifiedPerson`]: idtrack_core::IdentifiedPerson
//! [`FollowCommand`]: idtrack_core::FollowCommand
//! [`IdentityFusion`]: idtrack_fusion::IdentityFusion

pub mod config;
pub mod face_guided;
pub mod face_search;
pub mod faces;
pub mod follower;
pub mod frames;
pub mod pipeline;

pub use config::{
    ConfigError, FaceSettings, FollowKind, FollowSettings, FusionMethod, FusionSettings, Mounts,
    PipelineConfig,
};
pub use face_guided::{FaceNetworks, GuidedSearch, OnceSettings, SearchStats};
pub use face_search::{SearchKind, TrackHint, TrackSearchSettings};
pub use faces::{FaceSchedule, FaceSource, FaceStats};
pub use follower::{closest_return_m, returns_in_base, FollowStats, Follower};
pub use frames::{FrameStats, Frames, FramesConfig};
pub use pipeline::{Pipeline, PipelineErrors, ScanOutput};
