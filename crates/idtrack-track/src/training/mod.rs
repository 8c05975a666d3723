//! Training and scoring the leg classifier on labelled laser segments (what `idtrack legs
//! train|eval` run). The caller reads the scans (bags, the simulator) and hands them in; this
//! module labels, splits and fits.
//!
//! - [`samples`]: labelled segments from positive, negative and simulated scans, split into
//!   training and held-out time blocks, with augmented copies of the scans.
//! - [`fit`]: fitting a random forest or AdaBoost, hard-negative mining, cross-validation over
//!   the time blocks, threshold sweeps.

pub mod fit;
pub mod samples;

pub use fit::{
    cross_validate, fit, threshold_sweep, ClassifierKind, CvReport, Design, FitConfig, FitStep,
    Model, SweepRow,
};
pub use samples::{bag_salt, simulated_samples, Labeller, LoadStats, Sample, Split, Variant};
