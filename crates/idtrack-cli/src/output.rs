//! Where a command's machine-readable output goes: `--json PATH` writes PATH whole or not at all
//! (a temporary file beside it, renamed into place), `--json -` prints to standard output. Every
//! command that has `--json` takes it this way.
use anyhow::Context;
use std::io::Write;
use std::path::Path;

/// Write `text` to `dest`, or to standard output when `dest` is `-`.
pub fn write_text(dest: &Path, text: &str) -> anyhow::Result<()> {
    if dest.as_os_str() == "-" {
        let mut out = std::io::stdout().lock();
        out.write_all(text.as_bytes())?;
        return Ok(out.flush()?);
    }
    let dir = match dest.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let mut tmp = tempfile::NamedTempFile::new_in(dir)
        .with_context(|| format!("creating a temporary file beside {}", dest.display()))?;
    tmp.write_all(text.as_bytes())
        .with_context(|| format!("writing {}", dest.display()))?;
    tmp.persist(dest)
        .with_context(|| format!("writing {}", dest.display()))?;
    Ok(())
}
