//! Output files written beside their destination and renamed onto it when complete, so an
//! interrupted or failed write leaves the previous file (or none) at the path, and a
//! `.<name>.*.partial` file that is removed unless the process was killed. The temporary file is
//! created readable by its owner only (0600), as every idtrack output is.

use crate::error::IoError;
use std::fs::File;
use std::path::Path;

/// A new hidden temporary file beside `path`; it is deleted when the returned path is dropped.
pub(crate) fn create(path: &Path) -> Result<(File, tempfile::TempPath), IoError> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let name = path.file_name().unwrap_or_default().to_string_lossy();
    let tmp = tempfile::Builder::new()
        .prefix(&format!(".{name}."))
        .suffix(".partial")
        .tempfile_in(dir)
        .map_err(|e| IoError::os(path, e))?;
    Ok(tmp.into_parts())
}

/// Moves a complete temporary file onto `path`.
pub(crate) fn persist(tmp: tempfile::TempPath, path: &Path) -> Result<(), IoError> {
    tmp.persist(path).map_err(|e| IoError::os(path, e.error))
}
