//! Tracking metrics for idtrack.
//!
//! * [`MotAccumulator`]: CLEAR-MOT (MOTA, MOTP, switches, fragmentations, mostly tracked / lost,
//!   precision, recall) and IDF1 / IDP / IDR, frame by frame, giving the same numbers as
//!   py-motmetrics 1.4 on the same input (checked by `scripts/parity_motmetrics.sh`).
//! * [`IdentityScorer`]: the paper's identity-aware metrics for named estimates (mean absolute
//!   error, frames all-correct / incorrect / missed, for all people and a target).
//! * [`files`]: the MOTChallenge and `frame,id,x,y[,z][,name]` file formats and offline scoring,
//!   used by `idtrack eval`.
//!
//! Both scorers are online: feed one frame at a time while a run goes on and read the metrics at
//! any point; the offline path is the same code driven by files.

pub mod assign;
pub mod distance;
pub mod error;
pub mod files;
pub mod identity;
pub mod mot;

pub use error::EvalError;
pub use identity::{
    FrameCategory, FrameIdentity, IdentityConfig, IdentityMetrics, IdentityScorer, NameIds,
    PersonIdentityStats, PersonOutcome, TargetIdentityStats,
};
pub use mot::{
    FrameEvents, HypId, MotAccumulator, MotConfig, MotEvent, MotEventKind, MotMetrics, ObjId,
};
