//! idtrack-fusion (in progress).
