//! idtrack-sim (in progress).
