//! idtrack-eval (in progress).
