//! Long-term memory as one thing: the knowledge graph and the RAG index under
//! `$TUTOR_HOME`, fed from memory dataset folders and emptied of a person on
//! request.

use crate::memory::dataset::user_dir_name;
use crate::memory::embed::Embedder;
use crate::memory::graph::backend::{BadTarget, GraphBackend, GraphTarget};
use crate::memory::graph::forget::{self, Forgotten};
use crate::memory::graph::ingest::{self, Extractor, IngestError, Outcome};
use crate::memory::graph::resolve::Resolver;
use crate::memory::graph::sources::{self, SessionDoc, SourceError};
use crate::memory::graph::store::StoreError;
use crate::memory::rag::{RagError, RagIndex};
use crate::trainer::PoseLibrary;
use std::path::{Path, PathBuf};

pub mod check;
pub mod dataset;
pub mod embed;
pub mod from_rows;
pub mod graph;
pub mod lock;
pub mod planner;
pub mod qa;
pub mod rag;
pub mod recall;

#[derive(Debug, thiserror::Error)]
pub enum MemoryError {
    #[error(transparent)]
    Store(#[from] StoreError),
    #[error(transparent)]
    Ingest(#[from] IngestError),
    #[error(transparent)]
    Rag(#[from] RagError),
    #[error(transparent)]
    Lock(#[from] lock::LockError),
    #[error(transparent)]
    Target(#[from] BadTarget),
    #[error(
        "the RAG index at {path} is missing while the graph knows {people} people; \
         rebuild it with `tutor memory ingest <memories folder>` (answering from an empty index \
         would answer from nothing)"
    )]
    RagMissing { path: PathBuf, people: usize },
    #[error(transparent)]
    BadName(#[from] forget::BadName),
    #[error("removing {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
}

/// Where the graph and the index live under a home folder.
pub fn graph_path(home: &Path) -> PathBuf {
    home.join("graph").join("graph.kg")
}

pub fn rag_dir(home: &Path) -> PathBuf {
    home.join("rag")
}

/// Memory folders whose ingest found the graph server unreachable, one path
/// a line: the next ingest on this home adds them first. The folders stay the
/// truth; this only remembers which to read again.
pub fn pending_path(home: &Path) -> PathBuf {
    home.join("graph").join("pending-ingest.txt")
}

/// The queued folders that still exist.
pub fn pending(home: &Path) -> Vec<PathBuf> {
    std::fs::read_to_string(pending_path(home))
        .unwrap_or_default()
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(PathBuf::from)
        .filter(|p| p.exists())
        .collect()
}

/// Add `dir` to the queue (once), or with `None` empty it.
pub fn set_pending(home: &Path, dir: Option<&Path>) -> Result<(), MemoryError> {
    let path = pending_path(home);
    let io = |source| MemoryError::Io {
        path: path.clone(),
        source,
    };
    let mut all = pending(home);
    match dir {
        Some(d) if !all.iter().any(|p| p == d) => all.push(d.to_path_buf()),
        Some(_) => return Ok(()),
        None => all.clear(),
    }
    if all.is_empty() {
        return match std::fs::remove_file(&path) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(io(e)),
            _ => Ok(()),
        };
    }
    std::fs::create_dir_all(home.join("graph")).map_err(io)?;
    let text: String = all.iter().map(|p| format!("{}\n", p.display())).collect();
    crate::util::write_atomic(&path, text.as_bytes()).map_err(|e| MemoryError::Io {
        path: e.path,
        source: e.cause,
    })
}

impl MemoryError {
    /// The graph server could not be reached (the session goes on; its
    /// ingest waits in the queue).
    pub fn is_unreachable(&self) -> bool {
        matches!(
            self,
            MemoryError::Store(StoreError::Unreachable { .. })
                | MemoryError::Ingest(IngestError::Store(StoreError::Unreachable { .. }))
        )
    }
}

#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct IngestReport {
    pub outcomes: Vec<Outcome>,
    pub unreadable: Vec<String>,
    pub chunks_added: usize,
}

impl IngestReport {
    pub fn failed(&self) -> usize {
        self.outcomes
            .iter()
            .filter(|o| matches!(o, Outcome::Failed { .. }))
            .count()
            + self.unreadable.len()
    }
}

pub struct Memory {
    home: PathBuf,
    pub graph: Box<dyn GraphBackend>,
    pub rag: Option<RagIndex>,
    pub resolver: Resolver,
    /// Held by a writer from before the store is read until it is dropped.
    _lock: Option<lock::HomeLock>,
}

impl Memory {
    /// The graph and the RAG index at `home`. Without an embedder the index
    /// can be pruned (forget) but not extended or searched.
    pub fn open(
        home: &Path,
        embedder: Option<&dyn Embedder>,
        poses: &PoseLibrary,
    ) -> Result<Self, MemoryError> {
        Self::open_on(home, &GraphTarget::for_home(home)?, embedder, poses)
    }

    /// As [`Memory::open`], with the graph at `target` (the home's own
    /// store, or a lab's server).
    pub fn open_on(
        home: &Path,
        target: &GraphTarget,
        embedder: Option<&dyn Embedder>,
        poses: &PoseLibrary,
    ) -> Result<Self, MemoryError> {
        // Taken before anything is read: a writer that read before another
        // wrote would write back without the other's people. (On a server,
        // it still guards this home's index; the server orders the writes.)
        let lock = lock::HomeLock::acquire(home, &mut |s| tracing::warn!("{s}"))?;
        let graph = target.open()?;
        let rag = Some(RagIndex::open(&rag_dir(home), embedder)?);
        Ok(Memory {
            home: home.to_path_buf(),
            graph,
            rag,
            resolver: Resolver::new(poses),
            _lock: Some(lock),
        })
    }

    /// For questions only: no lock (a reader never waits for a session's
    /// ingest), and the memory is not changed: only the RAG text index,
    /// derived from the chunks, is rebuilt when it lags them (a commit cut
    /// off by a crash). A missing RAG index beside a graph that knows people
    /// is refused, never searched as if empty.
    pub fn open_read(
        home: &Path,
        embedder: Option<&dyn Embedder>,
        poses: &PoseLibrary,
    ) -> Result<Self, MemoryError> {
        let target = GraphTarget::for_home(home)?;
        let graph = target.open()?;
        let dir = rag_dir(home);
        let rag = match embedder {
            None => None,
            // A shared server knows the people other robots met; this
            // home's index holds only the sessions ingested here.
            Some(e) if !dir.join("chunks.json").exists() && !target.is_embedded() => {
                Some(RagIndex::in_memory(e)?)
            }
            Some(e) if !dir.join("chunks.json").exists() => {
                let people = graph
                    .graph()
                    .nodes
                    .iter()
                    .filter(|n| n.label == "Person")
                    .count();
                if people > 0 {
                    return Err(MemoryError::RagMissing { path: dir, people });
                }
                // Nobody known yet: an empty index is the truth.
                Some(RagIndex::in_memory(e)?)
            }
            Some(e) => Some(RagIndex::open(&dir, Some(e))?),
        };
        Ok(Memory {
            home: home.to_path_buf(),
            graph,
            rag,
            resolver: Resolver::new(poses),
            _lock: None,
        })
    }

    /// Ingest every session under `paths`, oldest first. A session that fails
    /// extraction is reported and left out of both the graph and the index.
    pub fn ingest(
        &mut self,
        paths: &[PathBuf],
        extractor: &mut dyn Extractor,
        mut embedder: Option<&mut dyn Embedder>,
        progress: &mut dyn FnMut(&Outcome),
    ) -> Result<IngestReport, MemoryError> {
        let (docs, errors) = sources::collect(paths);
        let mut report = IngestReport {
            unreadable: errors.iter().map(SourceError::to_string).collect(),
            ..Default::default()
        };
        for doc in &docs {
            if let Some(at) = self.forgotten_before(doc)? {
                let outcome = Outcome::Forgotten {
                    user: doc.user.clone(),
                    session: doc.session.clone(),
                    at,
                };
                self.log(&outcome);
                progress(&outcome);
                report.outcomes.push(outcome);
                continue;
            }
            let outcome = ingest::ingest(self.graph.as_mut(), &self.resolver, extractor, doc)?;
            if !matches!(outcome, Outcome::Failed { .. }) {
                if let (Some(rag), Some(e)) = (self.rag.as_mut(), embedder.as_deref_mut()) {
                    report.chunks_added += rag.add(doc, e)?;
                }
            }
            self.log(&outcome);
            progress(&outcome);
            report.outcomes.push(outcome);
        }
        Ok(report)
    }

    /// When `doc`'s person was forgotten on a process sharing the graph
    /// after `doc`'s session (an id that is no time counts as older): the
    /// session's folder here and its index entries are removed.
    fn forgotten_before(&mut self, doc: &SessionDoc) -> Result<Option<String>, MemoryError> {
        let Some(at) = self.graph.forgotten_at(&doc.user)? else {
            return Ok(None);
        };
        // Same shape as the mark (a time to the millisecond) and not before
        // it: a session since the forgetting.
        let timed = |s: &str| {
            s.len() == at.len()
                && s.bytes()
                    .zip(at.bytes())
                    .all(|(a, b)| a == b || (a.is_ascii_digit() && b.is_ascii_digit()))
        };
        if timed(&doc.session) && doc.session.as_str() >= at.as_str() {
            return Ok(None);
        }
        if let Some(rag) = self.rag.as_mut() {
            rag.remove_session(&doc.user, &doc.session)?;
        }
        let dir = if doc.source.is_dir() {
            Some(doc.source.clone())
        } else {
            doc.source.parent().map(Path::to_path_buf)
        };
        if let Some(d) = dir.filter(|d| d.starts_with(self.home.join("memories"))) {
            match std::fs::remove_dir_all(&d) {
                Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                    return Err(MemoryError::Io { path: d, source: e })
                }
                _ => {}
            }
        }
        Ok(Some(at))
    }

    /// Every ingest outcome, failures with their error, goes to
    /// `graph/ingest.log` (JSON lines): the record of what could not be read.
    fn log(&self, outcome: &Outcome) {
        use std::io::Write;
        let path = self.home.join("graph").join("ingest.log");
        let line = serde_json::json!({"at_unix_s": std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_secs()).unwrap_or(0), "outcome": outcome});
        let _ = std::fs::create_dir_all(self.home.join("graph"));
        if let Ok(mut f) = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(&path)
        {
            let _ = writeln!(f, "{line}");
        }
    }

    /// Remove `user` from the graph, the index and the memory dataset. A
    /// name that [`forget::check_name`] refuses removes nothing.
    pub fn forget(&mut self, user: &str, memories: &Path) -> Result<ForgetReport, MemoryError> {
        forget::check_name(user)?;
        let mut r = ForgetReport {
            user: user.to_string(),
            ..Default::default()
        };
        if let Some((cs, f)) = forget::plan(self.graph.graph(), user) {
            self.graph.apply(&cs)?;
            r.graph = f;
        }
        // A session id's shape: its start in UTC to the millisecond, so ids
        // compare as times.
        self.graph
            .mark_forgotten(user, &crate::session::new_session_id())?;
        if let Some(rag) = self.rag.as_mut() {
            r.chunks = rag.remove_user(user)?;
        }
        // The ingest log names people too.
        let log = self.home.join("graph").join("ingest.log");
        if let Ok(text) = std::fs::read_to_string(&log) {
            let key = crate::memory::graph::resolve::normalise(user);
            let kept: String = text
                .lines()
                .filter(|l| {
                    serde_json::from_str::<serde_json::Value>(l)
                        .ok()
                        .and_then(|v| {
                            v["outcome"]["user"]
                                .as_str()
                                .map(crate::memory::graph::resolve::normalise)
                        })
                        .is_none_or(|u| u != key)
                })
                .map(|l| format!("{l}\n"))
                .collect();
            crate::util::write_atomic(&log, kept.as_bytes()).map_err(|e| MemoryError::Io {
                path: e.path,
                source: e.cause,
            })?;
        }
        let dir = memories.join(user_dir_name(user));
        if dir.is_dir() {
            r.dataset_sessions = std::fs::read_dir(&dir).map(|d| d.count()).unwrap_or(0);
            std::fs::remove_dir_all(&dir).map_err(|source| MemoryError::Io {
                path: dir.clone(),
                source,
            })?;
            r.dataset_dir = Some(dir.display().to_string());
        }
        Ok(r)
    }
}

#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct ForgetReport {
    pub user: String,
    pub graph: Forgotten,
    pub chunks: usize,
    pub dataset_sessions: usize,
    pub dataset_dir: Option<String>,
}

impl ForgetReport {
    pub fn found(&self) -> bool {
        self.graph.nodes > 0 || self.chunks > 0 || self.dataset_dir.is_some()
    }
}

#[cfg(test)]
mod forget_tests {
    use super::*;

    #[test]
    fn forget_refuses_empty_and_pattern_like_names_and_removes_nothing() {
        let d = tempfile::tempdir().unwrap();
        let home = d.path().join("home");
        let memories = home.join("memories");
        for user in ["unknown", "anna", "_"] {
            let s = memories.join(user).join("s1");
            std::fs::create_dir_all(&s).unwrap();
            std::fs::write(s.join(crate::memory::dataset::SUMMARY), "Name: none\n").unwrap();
        }
        let mut m = Memory::open(&home, None, &PoseLibrary::embedded()).unwrap();
        let log = home.join("graph").join("ingest.log");
        std::fs::create_dir_all(log.parent().unwrap()).unwrap();
        let lines = "{\"outcome\":{\"user\":\"\"}}\n{\"outcome\":{\"user\":\"anna\"}}\n";
        std::fs::write(&log, lines).unwrap();
        for name in [
            "",
            "   ",
            "\t\n",
            "*",
            "anna*",
            "?",
            "%",
            "a%",
            "..",
            "../anna",
            "/",
            "a/b",
            "a\\b",
            "an\u{0}na",
            "anna\n",
            "\u{7f}",
            "unknown",
            " Unknown ",
            "--",
            "_",
        ] {
            match m.forget(name, &memories) {
                Err(MemoryError::BadName(e)) => {
                    assert_eq!(e.name, name);
                    assert!(e.to_string().contains("refusing to forget"), "{e}");
                }
                other => panic!("{name:?} was not refused: {other:?}"),
            }
        }
        for user in ["unknown", "anna", "_"] {
            assert!(
                memories.join(user).join("s1").is_dir(),
                "{user} was removed"
            );
        }
        assert_eq!(std::fs::read_to_string(&log).unwrap(), lines);
        let e = m.forget("", &memories).unwrap_err().to_string();
        assert!(e.contains("the name is empty"), "{e}");
        // A real name still goes.
        assert!(m.forget("anna", &memories).unwrap().dataset_dir.is_some());
        assert!(!memories.join("anna").exists());
    }
}
