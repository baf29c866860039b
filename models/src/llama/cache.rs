//! Evaluated system prompts kept on disk between processes.
//!
//! Every `tutor ask` is a new process, and the query-writing prompt (the graph
//! schema, ~1,000 tokens) costs seconds to evaluate on two cores each time.
//! Its keys and values are the same every time for one model, so the first
//! process saves them and later ones load them in milliseconds. The file name
//! is a hash of the model's identity and the prompt's tokens; the file itself
//! holds the tokens too, and a load whose tokens differ is treated as a miss.
//! A prompt is saved the second time it is seen (an empty `.seen` file marks
//! the first): a system prompt that carries one question's context never
//! comes back, and writing megabytes for it would be waste.

use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};
use std::time::SystemTime;

/// System prompts shorter than this evaluate faster than a file is written.
pub const MIN_TOKENS: usize = 256;

/// Files kept in the cache directory; the least recently used go first. A
/// state is ~12 KB a token for the 0.5B (~12 MB for the schema prompt), ~28 KB
/// for the 1.5B.
pub const MAX_FILES: usize = 8;

/// What makes one model's cached keys and values valid for another process:
/// the same file (path, size and modification time) and the same build of
/// this adapter (the file format and the numerics are llama.cpp's).
pub fn model_identity(path: &Path) -> String {
    let canonical = std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf());
    let (len, mtime) = std::fs::metadata(path)
        .map(|m| {
            let t = m
                .modified()
                .ok()
                .and_then(|t| t.duration_since(SystemTime::UNIX_EPOCH).ok())
                .map(|d| d.as_nanos())
                .unwrap_or(0);
            (m.len(), t)
        })
        .unwrap_or((0, 0));
    format!(
        "{}|{len}|{mtime}|tutor-models {}|kv f16",
        canonical.display(),
        env!("CARGO_PKG_VERSION")
    )
}

/// The file for `tokens` of the model `identity` in `dir`.
pub fn path_for(dir: &Path, identity: &str, tokens: &[i32]) -> PathBuf {
    let mut h = Sha256::new();
    h.update(identity.as_bytes());
    h.update([0u8]);
    for t in tokens {
        h.update(t.to_le_bytes());
    }
    let hex: String = h
        .finalize()
        .iter()
        .take(16)
        .map(|b| format!("{b:02x}"))
        .collect();
    dir.join(format!("{hex}.kv"))
}

/// The mark that `path`'s prompt was evaluated once and not saved.
pub fn seen_for(path: &Path) -> PathBuf {
    path.with_extension("seen")
}

/// Marks kept: more than states, since most prompts are seen once.
pub const MAX_SEEN: usize = 64;

/// A temporary name beside `path`, unique to this process.
pub fn temp_for(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(".{name}.{}.tmp", std::process::id()))
}

/// Whether a rename onto `path` may replace what is there: only a regular
/// file or nothing (a rename would replace a device node or a directory's
/// link as readily as a file).
pub fn replaceable(path: &Path) -> bool {
    match std::fs::symlink_metadata(path) {
        Ok(m) => m.file_type().is_file(),
        Err(e) => e.kind() == std::io::ErrorKind::NotFound,
    }
}

/// What a state file starts with; the version changes with the layout.
const MAGIC: &[u8; 8] = b"TUTORKV1";

/// Write `tokens` and llama.cpp's bytes for them to `path`: the magic, the
/// sha256 of the rest, the token count and tokens, the bytes. By a temporary
/// file and a rename, never over anything but a regular file. The checksum
/// is what makes loading safe: llama.cpp aborts the process on a truncated
/// state file of its own format, so only bytes known to be whole reach it.
pub fn write_state(dir: &Path, path: &Path, tokens: &[i32], payload: &[u8]) -> Result<(), String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    if !replaceable(path) {
        return Err(format!("{} is not a regular file", path.display()));
    }
    let mut body = Vec::with_capacity(4 + 4 * tokens.len() + payload.len());
    body.extend_from_slice(&(tokens.len() as u32).to_le_bytes());
    for t in tokens {
        body.extend_from_slice(&t.to_le_bytes());
    }
    body.extend_from_slice(payload);
    let digest = Sha256::digest(&body);
    let tmp = temp_for(path);
    let written = (|| -> std::io::Result<()> {
        use std::io::Write;
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(MAGIC)?;
        f.write_all(&digest)?;
        f.write_all(&body)?;
        f.flush()
    })();
    if let Err(e) = written.and_then(|()| std::fs::rename(&tmp, path)) {
        let _ = std::fs::remove_file(&tmp);
        return Err(format!("{}: {e}", path.display()));
    }
    Ok(())
}

/// The tokens and llama.cpp's bytes in `path`, when it is a whole state file
/// (its checksum agrees); otherwise none, and the caller evaluates again.
pub fn read_state(path: &Path) -> Option<(Vec<i32>, Vec<u8>)> {
    let data = std::fs::read(path).ok()?;
    if data.len() < 8 + 32 + 4 || &data[..8] != MAGIC {
        return None;
    }
    let (digest, body) = data[8..].split_at(32);
    if Sha256::digest(body).as_slice() != digest {
        return None;
    }
    let n = u32::from_le_bytes(body[..4].try_into().ok()?) as usize;
    let end = 4usize.checked_add(n.checked_mul(4)?)?;
    if end > body.len() {
        return None;
    }
    let tokens = body[4..end]
        .chunks_exact(4)
        .map(|c| i32::from_le_bytes(c.try_into().expect("four bytes")))
        .collect();
    Some((tokens, body[end..].to_vec()))
}

/// Mark `path` as just used, so eviction keeps it.
pub fn touch(path: &Path) {
    if let Ok(f) = std::fs::OpenOptions::new().append(true).open(path) {
        let _ = f.set_modified(SystemTime::now());
    }
}

/// Remove all but the `keep` most recently used state files in `dir`, and
/// temporaries that a killed process left (older than a minute).
pub fn evict(dir: &Path, keep: usize) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    let now = SystemTime::now();
    let mut states: Vec<(SystemTime, PathBuf)> = Vec::new();
    let mut seen: Vec<(SystemTime, PathBuf)> = Vec::new();
    for e in entries.flatten() {
        let p = e.path();
        let Ok(m) = e.metadata() else { continue };
        if !m.file_type().is_file() {
            continue;
        }
        let t = m.modified().unwrap_or(SystemTime::UNIX_EPOCH);
        let name = e.file_name().to_string_lossy().into_owned();
        if name.starts_with('.') && name.ends_with(".tmp") {
            if now
                .duration_since(t)
                .map(|d| d.as_secs() > 60)
                .unwrap_or(false)
            {
                let _ = std::fs::remove_file(&p);
            }
        } else if name.ends_with(".kv") {
            states.push((t, p));
        } else if name.ends_with(".seen") {
            seen.push((t, p));
        }
    }
    for (mut files, keep) in [(states, keep), (seen, MAX_SEEN)] {
        files.sort_by_key(|f| std::cmp::Reverse(f.0));
        for (_, p) in files.into_iter().skip(keep) {
            let _ = std::fs::remove_file(p);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_key_changes_with_the_model_and_every_token() {
        let d = Path::new("/x");
        let a = path_for(d, "m1", &[1, 2, 3]);
        assert_eq!(a, path_for(d, "m1", &[1, 2, 3]));
        assert_ne!(a, path_for(d, "m2", &[1, 2, 3]));
        assert_ne!(a, path_for(d, "m1", &[1, 2, 4]));
        assert_ne!(a, path_for(d, "m1", &[1, 2]));
    }

    #[test]
    fn eviction_keeps_the_most_recent_states_and_nothing_else_is_touched() {
        let dir = tempfile::tempdir().unwrap();
        let old = SystemTime::now() - std::time::Duration::from_secs(3600);
        for i in 0..5 {
            let p = dir.path().join(format!("{i}.kv"));
            std::fs::write(&p, b"x").unwrap();
            let f = std::fs::OpenOptions::new().append(true).open(&p).unwrap();
            f.set_modified(old + std::time::Duration::from_secs(i))
                .unwrap();
        }
        let stale = dir.path().join(".4.kv.1.tmp");
        std::fs::write(&stale, b"x").unwrap();
        std::fs::OpenOptions::new()
            .append(true)
            .open(&stale)
            .unwrap()
            .set_modified(old)
            .unwrap();
        std::fs::write(dir.path().join("notes.txt"), b"mine").unwrap();
        evict(dir.path(), 2);
        let mut left: Vec<String> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        left.sort();
        assert_eq!(left, ["3.kv", "4.kv", "notes.txt"]);
    }

    #[test]
    fn a_state_reads_back_whole_or_not_at_all() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("cache").join("a.kv");
        let payload: Vec<u8> = (0..5000u32).map(|i| (i % 251) as u8).collect();
        write_state(&dir.path().join("cache"), &p, &[7, -1, 42], &payload).unwrap();
        assert_eq!(read_state(&p), Some((vec![7, -1, 42], payload.clone())));
        let whole = std::fs::read(&p).unwrap();
        for cut in [0, 7, 43, whole.len() / 2, whole.len() - 1] {
            std::fs::write(&p, &whole[..cut]).unwrap();
            assert_eq!(read_state(&p), None, "cut at {cut}");
        }
        let mut flipped = whole.clone();
        let last = flipped.len() - 1;
        flipped[last] ^= 1;
        std::fs::write(&p, &flipped).unwrap();
        assert_eq!(read_state(&p), None, "one bit changed");
        assert_eq!(read_state(&dir.path().join("absent.kv")), None);
    }

    #[test]
    fn only_a_regular_file_or_nothing_is_replaced() {
        let dir = tempfile::tempdir().unwrap();
        assert!(replaceable(&dir.path().join("absent.kv")));
        std::fs::write(dir.path().join("f.kv"), b"x").unwrap();
        assert!(replaceable(&dir.path().join("f.kv")));
        assert!(!replaceable(dir.path()));
        #[cfg(unix)]
        {
            std::os::unix::fs::symlink("/dev/null", dir.path().join("l.kv")).unwrap();
            assert!(!replaceable(&dir.path().join("l.kv")));
        }
    }
}
