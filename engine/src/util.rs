//! File, hashing and clock helpers that depend on nothing else in the engine, so the
//! memory dataset, the graph store and the RAG index can all use them without
//! importing one another (they once formed a circle through `write_atomic`).

use std::io::Write;
use std::path::{Path, PathBuf};

/// A failed write, with the path that failed (the temporary file or the target).
/// The cause is in the message and not also a `source`, so a chain printed
/// with `{:#}` says it once.
#[derive(Debug, thiserror::Error)]
#[error("{path}: {cause}")]
pub struct WriteError {
    pub path: PathBuf,
    pub cause: std::io::Error,
}

/// Write `contents` to `path` through a temporary file and a rename, so a
/// reader sees the old file or the new one, never half of either.
///
/// A rename replaces whatever the target is, so a target that exists and is
/// not a regular file (a device node, a FIFO, a folder) is refused first:
/// `tutor say --wav /dev/...` must not turn a device into a file. A failed
/// write removes its temporary file (a full disk leaves nothing behind).
pub fn write_atomic(path: &Path, contents: &[u8]) -> Result<(), WriteError> {
    write_atomic_mode(path, contents, 0o666)
}

/// [`write_atomic`] with the new file's permission bits (before the umask):
/// `0o600` for what only its owner may read.
pub fn write_atomic_mode(path: &Path, contents: &[u8], mode: u32) -> Result<(), WriteError> {
    use std::os::unix::fs::OpenOptionsExt;
    let err = |p: &Path| {
        let p = p.to_path_buf();
        move |cause| WriteError { path: p, cause }
    };
    check_replaceable(path).map_err(err(path))?;
    let tmp = path.with_extension("tmp");
    let written = (|| {
        let mut f = std::fs::OpenOptions::new()
            .write(true)
            .create(true)
            .truncate(true)
            .mode(mode)
            .open(&tmp)?;
        f.write_all(contents)?;
        f.sync_all()
    })();
    if let Err(e) = written {
        let _ = std::fs::remove_file(&tmp);
        return Err(err(&tmp)(e));
    }
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        err(path)(e)
    })
}

/// Open `path` for reading only if it is a regular file, decided on the open
/// file itself: a check before the open leaves a window in which a file can
/// be swapped for a FIFO (whose open blocks forever) or a device. The open
/// never blocks (`O_NONBLOCK`, which regular files ignore afterwards).
pub fn open_regular(path: &Path) -> std::io::Result<std::fs::File> {
    use std::os::unix::fs::OpenOptionsExt;
    let f = std::fs::OpenOptions::new()
        .read(true)
        .custom_flags(libc::O_NONBLOCK)
        .open(path)?;
    if !f.metadata()?.is_file() {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "not a regular file (a FIFO, device, socket or folder)",
        ));
    }
    Ok(f)
}

/// The text of a regular file (see [`open_regular`]).
pub fn read_regular(path: &Path) -> std::io::Result<String> {
    use std::io::Read;
    let mut s = String::new();
    open_regular(path)?.read_to_string(&mut s)?;
    Ok(s)
}

/// Copy a regular file (see [`open_regular`]) to a new file `to`, owner
/// only (`0600`: what is copied here is someone's memory); a copy that fails
/// halfway is removed.
pub fn copy_regular(from: &Path, to: &Path) -> std::io::Result<u64> {
    use std::os::unix::fs::OpenOptionsExt;
    let mut src = open_regular(from)?;
    let mut dst = std::fs::OpenOptions::new()
        .write(true)
        .create(true)
        .truncate(true)
        .mode(0o600)
        .open(to)?;
    std::io::copy(&mut src, &mut dst).inspect_err(|_| {
        let _ = std::fs::remove_file(to);
    })
}

/// `Ok` when `path` is absent or a regular file (or a link to one): what a
/// write by rename may replace.
pub fn check_replaceable(path: &Path) -> std::io::Result<()> {
    match std::fs::metadata(path) {
        Ok(m) if !m.is_file() => Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "exists and is not a regular file (a device, FIFO, socket or folder): refusing to replace it",
        )),
        Ok(_) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(e),
    }
}

/// `name` cut to `max_chars` characters with a stable hash of the whole
/// name in its last nine (`-` and 8 hex digits), so that long names which
/// share a beginning stay apart; names that fit are kept as they are.
pub fn cap_with_hash(name: &str, max_chars: usize) -> String {
    if name.chars().count() <= max_chars {
        return name.to_string();
    }
    use sha2::Digest;
    let hash = hex(&sha2::Sha256::digest(name.as_bytes())[..4]);
    let head: String = name.chars().take(max_chars.saturating_sub(9)).collect();
    format!("{head}-{hash}")
}

/// Lower-case hex of a digest.
pub fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// Now as `YYYY-MM-DDTHH:MM:SSZ`.
pub fn now_rfc3339() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap_or_default()
        .as_secs() as i64;
    let (y, mo, d) = civil_from_days(secs.div_euclid(86_400));
    let s = secs.rem_euclid(86_400);
    format!(
        "{y:04}-{mo:02}-{d:02}T{:02}:{:02}:{:02}Z",
        s / 3600,
        (s / 60) % 60,
        s % 60
    )
}

/// Days since 1970-01-01 to a civil date (Howard Hinnant's algorithm).
pub fn civil_from_days(z: i64) -> (i64, u32, u32) {
    let z = z + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let m = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    (yoe + era * 400 + i64::from(m <= 2), m, d)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn write_atomic_refuses_to_replace_what_is_not_a_file() {
        let dir = tempfile::tempdir().unwrap();
        let sub = dir.path().join("a_folder");
        std::fs::create_dir(&sub).unwrap();
        let e = write_atomic(&sub, b"x").unwrap_err();
        assert!(e.to_string().contains("not a regular file"), "{e}");
        assert!(sub.is_dir());
        // A FIFO stands for a device node: tests never go near /dev.
        let fifo = dir.path().join("fifo.wav");
        if std::process::Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .is_ok_and(|s| s.success())
        {
            let e = write_atomic(&fifo, b"x").unwrap_err();
            assert!(e.to_string().contains("not a regular file"), "{e}");
            use std::os::unix::fs::FileTypeExt;
            assert!(std::fs::symlink_metadata(&fifo)
                .unwrap()
                .file_type()
                .is_fifo());
        }
        let f = dir.path().join("f.txt");
        write_atomic(&f, b"one").unwrap();
        write_atomic(&f, b"two").unwrap();
        assert_eq!(std::fs::read(&f).unwrap(), b"two");
    }

    #[test]
    fn reading_a_fifo_is_refused_at_once_not_blocked_on() {
        let dir = tempfile::tempdir().unwrap();
        let fifo = dir.path().join("Summary.txt");
        if !std::process::Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .is_ok_and(|s| s.success())
        {
            return;
        }
        // No writer ever opens it: a plain open would wait for one forever.
        let e = read_regular(&fifo).unwrap_err();
        assert!(e.to_string().contains("not a regular file"), "{e}");
        let e = copy_regular(&fifo, &dir.path().join("copy")).unwrap_err();
        assert!(e.to_string().contains("not a regular file"), "{e}");
        assert!(read_regular(dir.path()).is_err(), "a folder is no file");
        let f = dir.path().join("f.txt");
        std::fs::write(&f, "text").unwrap();
        assert_eq!(read_regular(&f).unwrap(), "text");
    }

    #[test]
    fn a_refused_or_failed_write_leaves_no_temporary_file() {
        let dir = tempfile::tempdir().unwrap();
        assert!(write_atomic(&dir.path().join("no/f.txt"), b"x").is_err());
        let sub = dir.path().join("d.txt");
        std::fs::create_dir(&sub).unwrap();
        assert!(write_atomic(&sub, b"x").is_err());
        let left: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
        assert_eq!(left.len(), 1, "only the folder: {left:?}");
    }
}
