//! Atomic file output: write a temporary file beside the target, then rename it over the
//! target, so a reader never sees a half-written file (the temporary is deleted on any error:
//! dropped without [`persist`]).

use std::path::Path;

use tempfile::NamedTempFile;

use crate::error::IoError;

/// A temporary file in the target's directory, named `.<name>.<random>.tmp`.
pub(crate) fn temp_beside(path: &Path) -> Result<NamedTempFile, IoError> {
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let file_name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    tempfile::Builder::new()
        .prefix(&format!(".{file_name}."))
        .suffix(".tmp")
        .tempfile_in(dir)
        .map_err(|source| IoError::Io { path: path.to_path_buf(), source })
}

/// Gives the temporary the permissions of an ordinary file and renames it to `path`.
pub(crate) fn persist(tmp: NamedTempFile, path: &Path) -> Result<(), IoError> {
    let io_err = |source| IoError::Io { path: path.to_path_buf(), source };
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        // tempfile creates 0600; an output is an ordinary, shareable file.
        std::fs::set_permissions(tmp.path(), std::fs::Permissions::from_mode(0o644))
            .map_err(io_err)?;
    }
    tmp.persist(path).map_err(|e| io_err(e.error))?;
    Ok(())
}
