//! File and hashing helpers that depend on nothing else in the engine, so the
//! memory dataset, the graph store and the RAG index can all use them without
//! importing one another (they once formed a circle through `write_atomic`).

use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};

/// A failed write, with the path that failed (the temporary file or the target).
#[derive(Debug, thiserror::Error)]
#[error("{path}: {source}")]
pub struct WriteError {
    pub path: PathBuf,
    pub source: std::io::Error,
}

/// Write `contents` to `path` through a temporary file and a rename, so a
/// reader sees the old file or the new one, never half of either.
pub fn write_atomic(path: &Path, contents: &[u8]) -> Result<(), WriteError> {
    let err = |p: &Path| {
        let p = p.to_path_buf();
        move |source| WriteError { path: p, source }
    };
    let tmp = path.with_extension("tmp");
    let mut f = File::create(&tmp).map_err(err(&tmp))?;
    f.write_all(contents).map_err(err(&tmp))?;
    f.sync_all().map_err(err(&tmp))?;
    std::fs::rename(&tmp, path).map_err(err(path))
}

/// Lower-case hex of a digest.
pub fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}
