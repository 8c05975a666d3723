//! Locating the repository's own test data (`data/`: real leg_tracker bags, face photos) for tests,
//! examples and benchmarks. Runtime code never reads it: the simulator's photos are built in.

use std::path::PathBuf;

/// The repository's `data/` folder (`<workspace>/data`).
pub fn data_dir() -> PathBuf {
    // crates/idtrack-testdata -> workspace root.
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data")
}

/// Path of `rel` below `data/`.
///
/// # Panics
/// When the file is missing: the repository owns these files, so that is a broken checkout.
pub fn data_file(rel: &str) -> PathBuf {
    let p = data_dir().join(rel);
    assert!(
        p.exists(),
        "repository data file missing: {} (a broken checkout?)",
        p.display()
    );
    p
}
