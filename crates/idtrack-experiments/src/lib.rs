//! idtrack-experiments (in progress).
