//! One writer at a time per home. The graph snapshot, its journal and the RAG
//! index are each read whole at open and written back whole; two processes
//! that both opened before either wrote would each write back what they had,
//! and the later one would drop the other's people. An advisory lock on
//! `$TUTOR_HOME/memory.lock`, held from before the store is read until the
//! writer is dropped, makes the second writer read what the first wrote.
//!
//! Advisory (`flock`): every tutor process takes it; nothing else writes
//! there. The kernel drops it when the holder dies, so a `kill -9` leaves no
//! stale lock behind.

use std::fs::{File, OpenOptions, TryLockError};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// How long a writer waits for another before giving up. An ingest of a
/// whole study takes minutes; a session's own ingest seconds. Ten minutes
/// covers both without hanging a script forever.
pub const MAX_LOCK_WAIT: Duration = Duration::from_secs(600);

const POLL: Duration = Duration::from_millis(100);

#[derive(Debug, thiserror::Error)]
pub enum LockError {
    #[error("{path}: {cause}")]
    Io {
        path: PathBuf,
        cause: std::io::Error,
    },
    #[error(
        "another tutor process ({holder}) has been writing the memory at {home} for {waited_s} s \
         (lock {path}); try again when it has finished"
    )]
    Busy {
        home: PathBuf,
        path: PathBuf,
        holder: String,
        waited_s: u64,
    },
}

/// Held while a process writes the memory; released when dropped.
#[derive(Debug)]
pub struct HomeLock {
    _file: File,
}

pub fn lock_path(home: &Path) -> PathBuf {
    home.join("memory.lock")
}

impl HomeLock {
    /// Take the lock, waiting up to `MAX_LOCK_WAIT` for another writer;
    /// `waiting` is told once when that happens, so a person knows why
    /// nothing moves.
    pub fn acquire(home: &Path, waiting: &mut dyn FnMut(&str)) -> Result<Self, LockError> {
        Self::acquire_within(home, MAX_LOCK_WAIT, waiting)
    }

    pub fn acquire_within(
        home: &Path,
        wait: Duration,
        waiting: &mut dyn FnMut(&str),
    ) -> Result<Self, LockError> {
        let path = lock_path(home);
        let io = |cause| LockError::Io {
            path: path.clone(),
            cause,
        };
        std::fs::create_dir_all(home).map_err(|cause| LockError::Io {
            path: home.to_path_buf(),
            cause,
        })?;
        let mut file = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .map_err(io)?;
        let start = Instant::now();
        let mut told = false;
        loop {
            match file.try_lock() {
                Ok(()) => break,
                Err(TryLockError::WouldBlock) => {
                    let holder = std::fs::read_to_string(&path)
                        .ok()
                        .map(|s| s.trim().to_string())
                        .filter(|s| !s.is_empty())
                        .unwrap_or_else(|| "unknown pid".into());
                    if start.elapsed() >= wait {
                        return Err(LockError::Busy {
                            home: home.to_path_buf(),
                            path,
                            holder,
                            waited_s: start.elapsed().as_secs(),
                        });
                    }
                    if !told {
                        waiting(&format!(
                            "waiting for another tutor process ({holder}) to finish writing the memory at {}",
                            home.display()
                        ));
                        told = true;
                    }
                    std::thread::sleep(POLL);
                }
                Err(TryLockError::Error(e)) => return Err(io(e)),
            }
        }
        // Who holds it, for the message a waiting process prints.
        let _ = file.set_len(0);
        let _ = write!(file, "pid {}", std::process::id());
        let _ = file.flush();
        Ok(HomeLock { _file: file })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_writer_waits_then_refuses_with_who_holds_it() {
        let dir = tempfile::tempdir().unwrap();
        let first = HomeLock::acquire(dir.path(), &mut |_| {}).unwrap();
        let mut said = Vec::new();
        let e = HomeLock::acquire_within(dir.path(), Duration::from_millis(300), &mut |s| {
            said.push(s.to_string())
        })
        .unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.contains(&format!("pid {}", std::process::id())),
            "{msg}"
        );
        assert!(msg.contains("memory.lock"), "{msg}");
        assert_eq!(said.len(), 1, "told once: {said:?}");
        drop(first);
        HomeLock::acquire_within(dir.path(), Duration::from_millis(300), &mut |_| {})
            .expect("free once the first is dropped");
    }
}
