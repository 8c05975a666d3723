//! idtrack-track (in progress).
