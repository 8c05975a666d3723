//! idtrack-io (in progress).
