//! Writing output files safely.

use crate::error::{Error, Result};
use std::io::Write;
use std::path::Path;

/// Write `bytes` to `path` atomically: into a temporary file in the same
/// directory, flushed, then renamed over the target, so an interrupted run
/// never leaves a half-written file where a good one was.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    write_atomic_with(path, |w| w.write_all(bytes))
}

/// [`write_atomic`] for output produced piece by piece: `produce` writes
/// into a buffered writer on the temporary file (nothing of the whole is
/// held in memory), which is then flushed, synced and renamed over `path`.
pub fn write_atomic_with(
    path: &Path,
    produce: impl FnOnce(&mut (dyn Write + Send)) -> std::io::Result<()>,
) -> Result<()> {
    write_atomic_file(path, |tmp| {
        let fail = |what: &str, e: std::io::Error| {
            Error::Invalid(format!("cannot write {}: {what}: {e}", path.display()))
        };
        let f = std::fs::File::create(tmp).map_err(|e| fail("create", e))?;
        let mut w = std::io::BufWriter::with_capacity(1 << 20, f);
        produce(&mut w).map_err(|e| fail("write", e))?;
        let f = w.into_inner().map_err(|e| fail("write", e.into_error()))?;
        f.sync_all().map_err(|e| fail("sync", e))
    })
}

/// [`write_atomic`] for a writer that takes a path (such as a netCDF
/// library's): `produce` writes the temporary file at the path it is
/// given, which is then renamed over `path`, or removed on failure.
pub fn write_atomic_file(path: &Path, produce: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    if path.is_dir() {
        return Err(Error::Invalid(format!(
            "cannot write {}: it is a directory",
            path.display()
        )));
    }
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => std::path::PathBuf::from("."),
    };
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = dir.join(format!(".{name}.tmp-{}", std::process::id()));
    let result = produce(&tmp).and_then(|()| {
        std::fs::rename(&tmp, path)
            .map_err(|e| Error::Invalid(format!("cannot write {}: rename: {e}", path.display())))
    });
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Check before computing that `path` can be written: its folder exists and
/// is a folder, and the path is not a folder itself.
pub fn check_writable(path: &Path) -> Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let bad = |reason: &str| Error::Io {
        action: "write",
        path: path.to_path_buf(),
        source: std::io::Error::new(std::io::ErrorKind::NotFound, reason.to_string()),
    };
    if !dir.is_dir() {
        return Err(bad("its directory does not exist"));
    }
    if path.is_dir() {
        return Err(bad("it is a directory"));
    }
    Ok(())
}
