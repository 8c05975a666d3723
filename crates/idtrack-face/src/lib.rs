//! idtrack-face (in progress).
