//! What the tutor remembers about a user from earlier sessions, behind
//! [`MemoryRecall`]: from the knowledge graph
//! ([`crate::memory::graph::recall::GraphRecall`]), from the user's previous
//! `Summary.txt` files on disk ([`SummaryRecall`]), or the first of several
//! that knows the user ([`FirstOf`]). What every recall promises is
//! [`crate::testing::contract::memory_recall`].

use std::path::{Path, PathBuf};

#[derive(Debug, Clone, PartialEq)]
pub struct Recollection {
    pub user: String,
    pub sessions: usize,
    /// Compact text for the prompt.
    pub facts: String,
    /// The training level last known: the plan starts from it.
    pub level: Option<u8>,
}

#[derive(Debug, thiserror::Error)]
pub enum RecallError {
    #[error("cannot read memories at {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("cannot read the knowledge graph: {0}")]
    Graph(String),
}

pub trait MemoryRecall {
    /// What is known about `user`, or `None` for someone never met.
    fn recall(&self, user: &str) -> Result<Option<Recollection>, RecallError>;
}

/// The first recall that knows the user.
pub struct FirstOf(pub Vec<Box<dyn MemoryRecall>>);

impl MemoryRecall for FirstOf {
    fn recall(&self, user: &str) -> Result<Option<Recollection>, RecallError> {
        for r in &self.0 {
            if let Some(x) = r.recall(user)? {
                return Ok(Some(x));
            }
        }
        Ok(None)
    }
}

pub use crate::memory::dataset::user_dir_name;

/// Recall from `<memories>/<user>/<session>/Summary.txt`: the latest summary.
pub struct SummaryRecall {
    pub memories: PathBuf,
    /// Characters of summary kept for the prompt.
    pub max_chars: usize,
}

impl SummaryRecall {
    pub fn new(memories: &Path) -> Self {
        Self {
            memories: memories.into(),
            max_chars: 700,
        }
    }
}

impl MemoryRecall for SummaryRecall {
    fn recall(&self, user: &str) -> Result<Option<Recollection>, RecallError> {
        let dir = self.memories.join(user_dir_name(user));
        let rd = match std::fs::read_dir(&dir) {
            Ok(rd) => rd,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(source) => return Err(RecallError::Io { path: dir, source }),
        };
        let mut with_summary: Vec<PathBuf> = rd
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.join(crate::memory::dataset::SUMMARY).is_file())
            .collect();
        if with_summary.is_empty() {
            return Ok(None);
        }
        // Session folders are named by start time, so the last sorts last.
        with_summary.sort();
        let latest = with_summary
            .last()
            .expect("not empty")
            .join(crate::memory::dataset::SUMMARY);
        let text = std::fs::read_to_string(&latest).map_err(|source| RecallError::Io {
            path: latest,
            source,
        })?;
        let facts: String = compact(&text).chars().take(self.max_chars).collect();
        let level = crate::memory::dataset::summary::parse(&text)
            .get("training level")
            .and_then(|l| l.trim().parse().ok())
            .filter(|l| (1..=3).contains(l));
        Ok(Some(Recollection {
            user: user.to_string(),
            sessions: with_summary.len(),
            facts,
            level,
        }))
    }
}

/// Summary text on few lines: headings and empty lines dropped.
fn compact(text: &str) -> String {
    text.lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
        .collect::<Vec<_>>()
        .join("\n")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn latest_summary_of_the_user_is_recalled() {
        let dir = tempfile::TempDir::new().unwrap();
        let tmp = dir.path();
        for (s, text) in [
            ("20260101-100000", "# A\nold"),
            ("20260201-100000", "# A\nplays tennis\nTraining level: 2"),
        ] {
            let d = tmp.join("marco").join(s);
            std::fs::create_dir_all(&d).unwrap();
            std::fs::write(d.join("Summary.txt"), text).unwrap();
        }
        let r = SummaryRecall::new(tmp).recall("Marco").unwrap().unwrap();
        assert_eq!(r.sessions, 2);
        assert_eq!(r.facts, "plays tennis\nTraining level: 2");
        assert_eq!(r.level, Some(2));
        assert!(SummaryRecall::new(tmp).recall("Nobody").unwrap().is_none());
    }
}
