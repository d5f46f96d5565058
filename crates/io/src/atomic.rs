//! Outputs that are never half-written: a file is written to a temporary file beside its
//! destination and renamed over it only when the whole write succeeded. A failed run (an error,
//! a panic, a kill) leaves any earlier file at the destination untouched, and an output that is
//! also one of the run's inputs is refused before anything is written.
//!
//! ```
//! use std::io::Write;
//! use infraloc_io::atomic::AtomicFile;
//!
//! let dir = std::env::temp_dir().join(format!("infraloc-atomic-doc-{}", std::process::id()));
//! std::fs::create_dir_all(&dir).unwrap();
//! let path = dir.join("out.csv");
//! std::fs::write(&path, "old, good result\n").unwrap();
//! {
//!     let mut out = AtomicFile::create(&path).unwrap();
//!     writeln!(out, "half a result").unwrap();
//!     // dropped without `commit` (an error happened): the old file stays.
//! }
//! assert_eq!(std::fs::read_to_string(&path).unwrap(), "old, good result\n");
//! let mut out = AtomicFile::create(&path).unwrap();
//! writeln!(out, "t,x").unwrap();
//! out.commit().unwrap();
//! assert_eq!(std::fs::read_to_string(&path).unwrap(), "t,x\n");
//! # std::fs::remove_dir_all(&dir).unwrap();
//! ```

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use crate::error::IoError;

/// Buffer of the writer in front of the temporary file, bytes.
const WRITE_BUFFER_BYTES: usize = 256 * 1024;

/// A file being written: a temporary file beside `path`, renamed to `path` by
/// [`AtomicFile::commit`] and deleted if dropped without it.
pub struct AtomicFile {
    path: PathBuf,
    tmp: tempfile::TempPath,
    writer: BufWriter<File>,
}

impl AtomicFile {
    /// Starts writing `path` (its directory must exist). Nothing at `path` changes until
    /// [`Self::commit`].
    pub fn create(path: impl AsRef<Path>) -> Result<Self, IoError> {
        Self::create_with_suffix(path, ".tmp")
    }

    /// As [`Self::create`], but the temporary file keeps the destination's extension
    /// (`.out.png.XXXX.png`), for writers that choose the format by the file name (an image
    /// encoder writing [`Self::temp_path`]).
    pub fn create_keeping_extension(path: impl AsRef<Path>) -> Result<Self, IoError> {
        let ext = path.as_ref().extension().map(|e| format!(".{}", e.to_string_lossy()));
        Self::create_with_suffix(path, ext.as_deref().unwrap_or(".tmp"))
    }

    fn create_with_suffix(path: impl AsRef<Path>, suffix: &str) -> Result<Self, IoError> {
        let path = path.as_ref().to_path_buf();
        let io_err = |source| IoError::Io { path: path.clone(), source };
        let dir = match path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p,
            _ => Path::new("."),
        };
        let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        let (file, tmp) = tempfile::Builder::new()
            .prefix(&format!(".{name}."))
            .suffix(suffix)
            .tempfile_in(dir)
            .map_err(io_err)?
            .into_parts();
        Ok(AtomicFile { writer: BufWriter::with_capacity(WRITE_BUFFER_BYTES, file), tmp, path })
    }

    /// The destination path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The temporary file being written (for writers that need a path, e.g. SQLite).
    pub fn temp_path(&self) -> &Path {
        &self.tmp
    }

    /// Flushes, syncs and renames the temporary file over the destination (permissions as an
    /// ordinary file: `0644` on Unix, where the temporary file was `0600`).
    pub fn commit(self) -> Result<(), IoError> {
        self.commit_with_mode(0o644)
    }

    /// As [`Self::commit`], but the file keeps the temporary file's mode `0600` (owner only)
    /// on Unix: for secrets such as private keys, never readable by others, not even briefly.
    pub fn commit_private(self) -> Result<(), IoError> {
        self.commit_with_mode(0o600)
    }

    fn commit_with_mode(
        self,
        #[cfg_attr(not(unix), allow(unused))] mode: u32,
    ) -> Result<(), IoError> {
        let AtomicFile { path, tmp, writer } = self;
        let io_err = |source| IoError::Io { path: path.clone(), source };
        let file = writer.into_inner().map_err(|e| io_err(e.into_error()))?;
        file.sync_all().map_err(io_err)?;
        drop(file);
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            std::fs::set_permissions(&tmp, std::fs::Permissions::from_mode(mode))
                .map_err(io_err)?;
        }
        tmp.persist(&path).map_err(|e| io_err(e.error))?;
        Ok(())
    }
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.writer.write(buf)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.writer.flush()
    }
}

/// Writes `bytes` to `path` atomically.
pub fn write_atomic(path: impl AsRef<Path>, bytes: &[u8]) -> Result<(), IoError> {
    let mut f = AtomicFile::create(path)?;
    f.write_all(bytes).map_err(|source| IoError::Io { path: f.path().to_path_buf(), source })?;
    f.commit()
}

/// Refuses an output path that names the same file as one of the inputs (also through a
/// different spelling, a symlink or a hard link), before anything is written: writing it would
/// destroy the input.
pub fn refuse_output_over_input(output: &Path, inputs: &[&Path]) -> Result<(), IoError> {
    let Ok(out_meta) = std::fs::metadata(output) else { return Ok(()) }; // nothing there yet
    for input in inputs {
        let Ok(in_meta) = std::fs::metadata(input) else { continue };
        if same_file(&out_meta, &in_meta) {
            return Err(IoError::InvalidArgument {
                name: "output".into(),
                message: format!(
                    "{} is also an input ({}); refusing to overwrite it",
                    output.display(),
                    input.display()
                ),
            });
        }
    }
    Ok(())
}

#[cfg(unix)]
fn same_file(a: &std::fs::Metadata, b: &std::fs::Metadata) -> bool {
    use std::os::unix::fs::MetadataExt;
    a.dev() == b.dev() && a.ino() == b.ino()
}

#[cfg(not(unix))]
fn same_file(_a: &std::fs::Metadata, _b: &std::fs::Metadata) -> bool {
    false
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("infraloc-atomic-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn uncommitted_write_leaves_no_trace_and_keeps_the_old_file() {
        let d = dir("drop");
        let p = d.join("a.csv");
        std::fs::write(&p, b"old").unwrap();
        {
            let mut f = AtomicFile::create(&p).unwrap();
            f.write_all(b"new but failed").unwrap();
        }
        assert_eq!(std::fs::read(&p).unwrap(), b"old");
        assert_eq!(std::fs::read_dir(&d).unwrap().count(), 1, "temporary file left behind");
        write_atomic(&p, b"new").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"new");
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn output_equal_to_an_input_is_refused() {
        let d = dir("same");
        let p = d.join("run.mcap");
        std::fs::write(&p, b"log").unwrap();
        let other = d.join("./run.mcap");
        let err = refuse_output_over_input(&other, &[&p]).unwrap_err();
        assert!(err.to_string().contains("also an input"), "{err}");
        refuse_output_over_input(&d.join("est.csv"), &[&p]).unwrap();
        std::fs::write(d.join("est.csv"), b"x").unwrap();
        refuse_output_over_input(&d.join("est.csv"), &[&p]).unwrap();
        #[cfg(unix)]
        {
            std::os::unix::fs::symlink(&p, d.join("link.mcap")).unwrap();
            assert!(refuse_output_over_input(&d.join("link.mcap"), &[&p]).is_err());
        }
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn missing_directory_is_an_error_naming_the_file() {
        let err = AtomicFile::create("/nonexistent-infraloc-dir/x.csv").err().unwrap();
        assert!(err.to_string().contains("x.csv"), "{err}");
    }
}
