//! Where a command's output files go: each is written beside its destination and renamed into
//! place when complete, so a failed or interrupted run leaves the old file or none, never half a
//! file. `--json PATH` works this way in every command; `--json -` prints to standard output.
use anyhow::Context;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// An output file being written; it appears at its path only on [`OutputFile::commit`].
pub struct OutputFile {
    dest: PathBuf,
    w: BufWriter<tempfile::NamedTempFile>,
}

impl OutputFile {
    pub fn create(dest: &Path) -> anyhow::Result<OutputFile> {
        let dir = match dest.parent() {
            Some(d) if !d.as_os_str().is_empty() => d,
            _ => Path::new("."),
        };
        let tmp = tempfile::NamedTempFile::new_in(dir)
            .with_context(|| format!("creating {} (a temporary file beside it)", dest.display()))?;
        Ok(OutputFile {
            dest: dest.to_path_buf(),
            w: BufWriter::new(tmp),
        })
    }

    /// Flush and move the file into place.
    pub fn commit(self) -> anyhow::Result<()> {
        let dest = self.dest;
        let tmp = self
            .w
            .into_inner()
            .map_err(|e| e.into_error())
            .with_context(|| format!("writing {}", dest.display()))?;
        tmp.persist(&dest)
            .with_context(|| format!("writing {}", dest.display()))?;
        Ok(())
    }
}

impl Write for OutputFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.w.write(buf)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.w.flush()
    }
}

/// Whether an output path is `-`, standard output.
pub fn is_stdout(dest: &Path) -> bool {
    dest.as_os_str() == "-"
}

/// Write `text` to `dest`, or to standard output when `dest` is `-`.
pub fn write_text(dest: &Path, text: &str) -> anyhow::Result<()> {
    if is_stdout(dest) {
        let mut out = std::io::stdout().lock();
        out.write_all(text.as_bytes())?;
        return Ok(out.flush()?);
    }
    let mut f = OutputFile::create(dest)?;
    f.write_all(text.as_bytes())
        .with_context(|| format!("writing {}", dest.display()))?;
    f.commit()
}

/// Refuses outputs that would overwrite an input (`track-bag x.bag --out x.bag` would destroy
/// the recording): each `(flag, path)` in `outputs` is compared with every input, as the same
/// file on disk when both exist, else by absolute path.
pub fn refuse_inputs(outputs: &[(&str, &Path)], inputs: &[&Path]) -> anyhow::Result<()> {
    let key = |p: &Path| std::fs::canonicalize(p).or_else(|_| std::path::absolute(p));
    for (flag, out) in outputs {
        if is_stdout(out) {
            continue;
        }
        let Ok(o) = key(out) else { continue };
        for input in inputs {
            if key(input).is_ok_and(|i| i == o) {
                anyhow::bail!(
                    "{flag} {} is an input of this command: refusing to overwrite it",
                    out.display()
                );
            }
        }
    }
    Ok(())
}
