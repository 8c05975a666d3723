//! Locating the read-only `shared/` data set (real leg_tracker bags, face photos) beside the repo.
//!
//! Tests reference the files in place; they are never copied into the repo. `IDTRACK_SHARED` overrides
//! the location. When `CI=true` a missing file is a failure (panic), otherwise the caller skips.

use std::path::PathBuf;

/// The `shared/` directory: `$IDTRACK_SHARED`, else `<workspace>/../shared`.
pub fn shared_dir() -> PathBuf {
    if let Ok(p) = std::env::var("IDTRACK_SHARED") {
        return PathBuf::from(p);
    }
    // crates/idtrack-core -> workspace root -> its parent.
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared")
}

/// Path of `rel` under `shared/`, or `None` (with a note on stderr) when it is missing outside CI.
///
/// # Panics
/// When the file is missing and the environment variable `CI` is `true`.
pub fn shared_file(rel: &str) -> Option<PathBuf> {
    let p = shared_dir().join(rel);
    if p.exists() {
        return Some(p);
    }
    if std::env::var("CI").map(|v| v == "true").unwrap_or(false) {
        panic!("shared data file missing in CI: {}", p.display());
    }
    eprintln!("skipping: shared data file not found: {}", p.display());
    None
}
