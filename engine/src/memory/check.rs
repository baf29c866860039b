//! `tutor memory check [--repair]`: what is damaged in a home, named, and
//! mended only when asked. Damage is never mended silently by a reader (a
//! question must not change the store); a repair keeps a copy of everything
//! it drops, under `$TUTOR_HOME/repair/<unix s>/` (or, for a torn journal
//! tail, beside the journal as every writer does).

use super::dataset::{self, SESSION_LOG, SUMMARY};
use super::embed::Embedder;
use super::graph::sources;
use super::graph::store::GraphStore;
use super::rag::RagIndex;
use super::{graph_path, rag_dir, MemoryError};
use std::path::{Path, PathBuf};

/// One thing found wrong, and what was done about it.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Finding {
    pub path: String,
    pub problem: String,
    /// What `--repair` does (or did) about it; `None`: nothing it can do.
    pub repair: Option<String>,
    pub repaired: bool,
    /// Worth knowing, not damage (a session cut off by a crash keeps its
    /// turns): never counted as unrepaired.
    pub notice: bool,
}

#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct CheckReport {
    pub findings: Vec<Finding>,
    pub people: usize,
    pub chunks: usize,
    pub sessions: usize,
    /// Where the copies of what a repair dropped are, if it dropped any.
    pub kept: Option<String>,
}

impl CheckReport {
    /// Findings still standing: damage not (or not yet) repaired.
    pub fn unrepaired(&self) -> usize {
        self.findings
            .iter()
            .filter(|f| !f.repaired && !f.notice)
            .count()
    }
}

struct Checker<'a> {
    home: &'a Path,
    repair: bool,
    report: CheckReport,
    stamp: String,
}

impl Checker<'_> {
    fn find(&mut self, path: &Path, problem: String, repair: Option<&str>) -> usize {
        self.report.findings.push(Finding {
            path: path.display().to_string(),
            problem,
            repair: repair.map(String::from),
            repaired: false,
            notice: false,
        });
        self.report.findings.len() - 1
    }

    /// A finding that is crash residue, not damage: nothing is lost or
    /// wrong, but an operator should know (and `--repair` tidies it).
    fn notice(&mut self, path: &Path, problem: String, repair: Option<&str>) -> usize {
        let i = self.find(path, problem, repair);
        self.report.findings[i].notice = true;
        i
    }

    fn done(&mut self, i: usize) {
        self.report.findings[i].repaired = true;
    }

    /// Where what a repair drops is kept: `repair/<unix s>/<path in home>`.
    fn keep(&mut self, path: &Path) -> Result<PathBuf, MemoryError> {
        let base = self.home.join("repair").join(&self.stamp);
        let rel = path.strip_prefix(self.home).unwrap_or(path);
        // Never onto something kept already: a rename would replace it.
        let mut to = base.join(rel);
        let mut n = 1;
        while std::fs::symlink_metadata(&to).is_ok() {
            let mut name = base.join(rel).into_os_string();
            name.push(format!(".{n}"));
            to = PathBuf::from(name);
            n += 1;
        }
        let io = |path: &Path| {
            let path = path.to_path_buf();
            move |source| MemoryError::Io { path, source }
        };
        if let Some(parent) = to.parent() {
            std::fs::create_dir_all(parent).map_err(io(parent))?;
        }
        std::fs::rename(path, &to).map_err(io(path))?;
        self.report.kept = Some(base.display().to_string());
        Ok(to)
    }
}

/// Check the home at `home`. With `repair` (the caller holds the home's
/// writer lock), mend what can be mended; rebuilding a missing or corrupt
/// RAG index needs the `embedder` it is built with.
pub fn check(
    home: &Path,
    repair: bool,
    embedder: Option<&mut dyn Embedder>,
) -> Result<CheckReport, MemoryError> {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0);
    // Seconds and pid: two repairs never share a folder of kept copies.
    let stamp = format!("{secs}-{}", std::process::id());
    let mut c = Checker {
        home,
        repair,
        report: CheckReport::default(),
        stamp,
    };
    stray_temps(&mut c, &home.join("graph"), None)?;
    let people = check_graph(&mut c)?;
    c.report.people = people.len();
    check_dataset(&mut c)?;
    let vectors = check_rag(&mut c, &people, embedder)?;
    // After the index: a damaged one is kept aside whole, leftovers with it.
    if vectors.is_some() {
        stray_temps(&mut c, &rag_dir(home), vectors.as_deref())?;
    }
    Ok(c.report)
}

/// Temporary files a killed write left in `dir` (the file each was to
/// replace is intact). Only a writer makes them, so none is in use while the
/// caller holds the lock; a plain check may see one mid-write, which is why
/// they are notices.
/// In the index folder, a vectors file other than the one `chunks.json`
/// names (`vectors`) is a commit's leftover too.
fn stray_temps(c: &mut Checker, dir: &Path, vectors: Option<&str>) -> Result<(), MemoryError> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Ok(());
    };
    let leftover = |p: &Path| {
        let name = p.file_name().and_then(|n| n.to_str()).unwrap_or_default();
        p.extension().is_some_and(|x| x == "tmp")
            || vectors
                .is_some_and(|v| name != v && name.starts_with("vectors") && name.ends_with(".f32"))
    };
    let mut temps: Vec<PathBuf> = entries
        .flatten()
        .map(|e| e.path())
        .filter(|p| leftover(p) && std::fs::symlink_metadata(p).is_ok_and(|m| m.is_file()))
        .collect();
    temps.sort();
    for t in temps {
        let i = c.notice(
            &t,
            "a temporary file of a write that never finished (the file it was replacing is intact)"
                .into(),
            Some("keep it aside"),
        );
        if c.repair {
            c.keep(&t)?;
            c.done(i);
        }
    }
    Ok(())
}

/// The graph's people (their names as stored), after any repair.
fn check_graph(c: &mut Checker) -> Result<Vec<String>, MemoryError> {
    let path = graph_path(c.home);
    let journal = path.with_extension("journal");
    let store = match GraphStore::open(&path) {
        Ok(s) => s,
        Err(e @ super::graph::store::StoreError::Corrupt { .. }) => {
            let i = c.find(
                &path,
                e.to_string(),
                Some("keep the snapshot and journal aside and start an empty graph (then `tutor memory ingest` the memories folder)"),
            );
            if c.repair {
                for p in [&path, &journal] {
                    if p.exists() {
                        c.keep(p)?;
                    }
                }
                c.done(i);
            }
            return Ok(Vec::new());
        }
        Err(e) => return Err(e.into()),
    };
    let torn = store.torn_bytes();
    let mut store = store;
    if torn > 0 {
        let i = c.find(
            &journal,
            format!("ends in {torn} bytes of a record torn by a crash (ignored when read)"),
            Some("copy the torn bytes beside the journal and cut them off"),
        );
        if c.repair {
            store.set_torn_aside_now()?;
            c.done(i);
        }
    }
    Ok(store
        .graph()
        .nodes
        .iter()
        .filter(|n| n.label == "Person")
        .map(|n| n.name().to_string())
        .collect())
}

/// Session folders: cut off by a crash, temporary files of a write that never
/// finished, folders and files others can read.
fn check_dataset(c: &mut Checker) -> Result<(), MemoryError> {
    use std::os::unix::fs::PermissionsExt;
    let memories = c.home.join("memories");
    let Ok(users) = std::fs::read_dir(&memories) else {
        return Ok(());
    };
    let mut dirs: Vec<PathBuf> = users.flatten().map(|e| e.path()).collect();
    dirs.sort();
    for user in dirs {
        let Ok(meta) = std::fs::symlink_metadata(&user) else {
            continue;
        };
        if !meta.is_dir() {
            continue;
        }
        let pending = user.file_name().is_some_and(|n| n == ".pending");
        let mut sessions: Vec<PathBuf> = std::fs::read_dir(&user)
            .map(|r| {
                r.flatten()
                    .map(|e| e.path())
                    // Not through a symlink: a repair's chmod would reach
                    // whatever it points at.
                    .filter(|p| std::fs::symlink_metadata(p).is_ok_and(|m| m.is_dir()))
                    .collect()
            })
            .unwrap_or_default();
        sessions.sort();
        check_mode(c, &user, 0o700, meta.permissions().mode())?;
        for s in sessions {
            c.report.sessions += 1;
            if let Ok(m) = std::fs::symlink_metadata(&s) {
                check_mode(c, &s, 0o700, m.permissions().mode())?;
            }
            let live = dataset::in_use(&s);
            let mut files: Vec<PathBuf> = std::fs::read_dir(&s)
                .map(|r| r.flatten().map(|e| e.path()).collect())
                .unwrap_or_default();
            files.sort();
            for f in files {
                let Ok(m) = std::fs::symlink_metadata(&f) else {
                    continue;
                };
                if !m.is_file() {
                    continue;
                }
                if f.extension().is_some_and(|x| x == "tmp") && !live {
                    let i = c.notice(
                        &f,
                        "a temporary file of a write that never finished (the file it was replacing is intact)".into(),
                        Some("keep it aside"),
                    );
                    if c.repair {
                        c.keep(&f)?;
                        c.done(i);
                    }
                    continue;
                }
                check_mode(c, &f, 0o600, m.permissions().mode())?;
            }
            if live {
                continue;
            }
            let has_log = s.join(SESSION_LOG).is_file();
            if pending && has_log {
                let i = c.notice(
                    &s,
                    "a session cut off before the user said their name".into(),
                    Some("move it to the anonymous sessions (memories/unknown/)"),
                );
                if c.repair {
                    let to = memories.join("unknown");
                    std::fs::create_dir_all(&to).map_err(|source| MemoryError::Io {
                        path: to.clone(),
                        source,
                    })?;
                    let _ = std::fs::set_permissions(&to, std::fs::Permissions::from_mode(0o700));
                    let dest = to.join(s.file_name().unwrap_or_default());
                    std::fs::rename(&s, &dest)
                        .map_err(|source| MemoryError::Io { path: dest, source })?;
                    c.done(i);
                }
            } else if has_log && !s.join(SUMMARY).is_file() {
                // Not damage to mend: the turns are on disk; nothing wrote a
                // summary. Reported so an operator knows.
                c.notice(
                    &s,
                    "a session cut off before its summary was written (its turns are on disk)"
                        .into(),
                    None,
                );
            }
        }
    }
    Ok(())
}

fn check_mode(c: &mut Checker, path: &Path, want: u32, mode: u32) -> Result<(), MemoryError> {
    use std::os::unix::fs::PermissionsExt;
    if mode & 0o077 == 0 {
        return Ok(());
    }
    let i = c.find(
        path,
        format!(
            "readable by others (mode {:o}, want {want:o}): memories are personal",
            mode & 0o777
        ),
        Some("set the owner-only mode"),
    );
    if c.repair {
        std::fs::set_permissions(path, std::fs::Permissions::from_mode(want)).map_err(
            |source| MemoryError::Io {
                path: path.into(),
                source,
            },
        )?;
        c.done(i);
    }
    Ok(())
}

/// The RAG index: present when the graph knows people, readable, and
/// holding chunks for each person the memory dataset has sessions of.
/// Returns the vectors file the index uses when it is readable (after any
/// rebuild), for the leftover check.
fn check_rag(
    c: &mut Checker,
    people: &[String],
    embedder: Option<&mut dyn Embedder>,
) -> Result<Option<String>, MemoryError> {
    let dir = rag_dir(c.home);
    // Read only: opening the index for use would rebuild a text index that
    // lags its chunks, which a check must not do.
    let problem = if !dir.join("chunks.json").exists() {
        if people.is_empty() {
            return Ok(None);
        }
        format!("missing while the graph knows {} people", people.len())
    } else {
        match super::rag::inspect(&dir) {
            Ok(r) if r.text_index => {
                c.report.chunks = r.chunks;
                return Ok(Some(r.vectors_file));
            }
            Ok(r) => {
                // The chunks are whole: only their text index is to rebuild.
                c.report.chunks = r.chunks;
                let i = c.find(
                    &dir.join("tantivy"),
                    "the text index is missing (the chunks and vectors are whole)".into(),
                    Some("rebuild the text index from the chunks"),
                );
                if c.repair {
                    RagIndex::open(&dir, None)?;
                    c.done(i);
                }
                return Ok(Some(r.vectors_file));
            }
            Err(e) => e.to_string(),
        }
    };
    let i = c.find(
        &dir,
        problem,
        Some("keep what is there aside and rebuild the index from the memory dataset"),
    );
    if !c.repair {
        return Ok(None);
    }
    let Some(embedder) = embedder else {
        c.report.findings[i].problem += " (rebuilding needs the embedder: not loaded)";
        return Ok(None);
    };
    if dir.exists() {
        c.keep(&dir)?;
    }
    let mut rag = RagIndex::open(&dir, Some(&*embedder))?;
    let (docs, _) = sources::collect(&[c.home.join("memories")]);
    for doc in &docs {
        rag.add(doc, embedder)?;
    }
    c.report.chunks = rag.chunks().len();
    let indexed: std::collections::BTreeSet<String> = rag
        .chunks()
        .iter()
        .map(|ch| ch.user.to_lowercase())
        .collect();
    let missing: Vec<&str> = people
        .iter()
        .filter(|p| !indexed.contains(&p.to_lowercase()))
        .map(String::as_str)
        .collect();
    if missing.is_empty() {
        c.done(i);
    } else {
        // Their sessions were ingested from folders outside the home.
        c.report.findings[i].problem += &format!(
            "; rebuilt from the memory dataset, but {} of the graph's people have no session there ({}): ingest the folders they came from again",
            missing.len(),
            missing.join(", ")
        );
    }
    Ok(super::rag::inspect(&dir).ok().map(|r| r.vectors_file))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::memory::dataset::Dataset;
    use crate::memory::graph::ingest::NoExtractor;
    use crate::memory::Memory;
    use crate::testing::embed::FakeEmbedder;
    use crate::trainer::PoseLibrary;
    use std::os::unix::fs::PermissionsExt;

    const SUMMARY_TEXT: &str = "# General information\nName: Ada\nSession: s1\nLanguage: en\nTraining level: 1\n\n# Interests and activities\nHobbies: knitting\nCurrent sports: swimming\n";

    /// A home whose memory holds Ada's session, ingested.
    fn home_with_ada(root: &Path) {
        let memories = root.join("memories");
        let mut d = Dataset::create(&memories, "s1").unwrap();
        d.chat(0.0, "user", "I am Ada").unwrap();
        d.assign_user("Ada").unwrap();
        d.write_summary(SUMMARY_TEXT).unwrap();
        drop(d);
        let mut emb = FakeEmbedder { dim: 16 };
        let mut m = Memory::open(root, Some(&emb), &PoseLibrary::embedded()).unwrap();
        let r = m
            .ingest(&[memories], &mut NoExtractor, Some(&mut emb), &mut |_| {})
            .unwrap();
        assert_eq!(r.failed(), 0, "{r:?}");
        assert!(r.chunks_added > 0);
    }

    #[test]
    fn a_clean_home_has_no_findings() {
        let d = tempfile::tempdir().unwrap();
        home_with_ada(d.path());
        let r = check(d.path(), false, None).unwrap();
        assert!(r.findings.is_empty(), "{:?}", r.findings);
        assert_eq!((r.people, r.sessions), (1, 1));
        assert!(r.chunks > 0);
    }

    #[test]
    fn damage_is_named_then_repaired_with_a_copy_of_what_was_dropped() {
        let d = tempfile::tempdir().unwrap();
        let home = d.path();
        home_with_ada(home);
        let session = home.join("memories/ada/s1");
        // A crash mid-append, mid-write, a loose mode, a session killed
        // before the name, and the index deleted.
        let journal = home.join("graph/graph.journal");
        let mut j = std::fs::read(&journal).unwrap_or_default();
        j.extend_from_slice(b"0123abc half a record");
        std::fs::write(&journal, &j).unwrap();
        std::fs::write(session.join("Summary.tmp"), "half").unwrap();
        std::fs::set_permissions(
            session.join("Summary.txt"),
            std::fs::Permissions::from_mode(0o644),
        )
        .unwrap();
        drop(Dataset::create(&home.join("memories"), "s2").unwrap());
        std::fs::remove_dir_all(home.join("rag")).unwrap();

        let r = check(home, false, None).unwrap();
        let problems: Vec<&str> = r.findings.iter().map(|f| f.problem.as_str()).collect();
        assert_eq!(r.unrepaired(), 3, "{problems:#?}");
        assert_eq!(r.findings.len(), 5, "{problems:#?}");
        for want in [
            "torn by a crash",
            "temporary file",
            "mode 644",
            "before the user said",
            "missing while the graph knows 1",
        ] {
            assert!(
                problems.iter().any(|p| p.contains(want)),
                "{want}: {problems:#?}"
            );
        }
        // A check changes nothing.
        assert!(session.join("Summary.tmp").exists() && !home.join("rag").exists());

        let mut emb = FakeEmbedder { dim: 16 };
        let r = check(home, true, Some(&mut emb)).unwrap();
        assert_eq!(r.unrepaired(), 0, "{:#?}", r.findings);
        let kept = PathBuf::from(r.kept.unwrap());
        assert_eq!(
            std::fs::read_to_string(kept.join("memories/ada/s1/Summary.tmp")).unwrap(),
            "half"
        );
        let aside: Vec<_> = std::fs::read_dir(home.join("graph"))
            .unwrap()
            .flatten()
            .filter(|e| {
                e.file_name()
                    .to_string_lossy()
                    .starts_with("graph.journal.torn-")
            })
            .collect();
        assert_eq!(
            std::fs::read(aside[0].path()).unwrap(),
            b"0123abc half a record"
        );
        assert!(home.join("memories/unknown/s2/session.log").is_file());

        let r = check(home, false, None).unwrap();
        assert_eq!(r.unrepaired(), 0, "{:#?}", r.findings);
        assert!(r.chunks > 0, "the index was rebuilt from Ada's session");
        // The cut-off session stays a notice: its turns are kept.
        assert!(r.findings.iter().all(|f| f.notice), "{:#?}", r.findings);
    }

    #[test]
    fn a_plain_check_changes_nothing_and_a_lost_text_index_comes_back_from_the_chunks() {
        let d = tempfile::tempdir().unwrap();
        let home = d.path();
        home_with_ada(home);
        let rag = home.join("rag");
        let chunks = std::fs::read(rag.join("chunks.json")).unwrap();
        std::fs::remove_dir_all(rag.join("tantivy")).unwrap();
        std::fs::write(rag.join("chunks.tmp"), "half").unwrap();
        // A commit killed after writing its new vectors, before chunks.json.
        std::fs::write(rag.join("vectors-999.f32"), [0u8; 64]).unwrap();
        let r = check(home, false, None).unwrap();
        assert_eq!(r.unrepaired(), 1, "{:#?}", r.findings);
        assert!(r
            .findings
            .iter()
            .any(|f| f.problem.contains("text index is missing")));
        assert_eq!(
            r.findings.iter().filter(|f| f.notice).count(),
            2,
            "{:#?}",
            r.findings
        );
        assert!(!rag.join("tantivy").exists(), "a check builds nothing");
        let r = check(home, true, None).unwrap();
        assert_eq!(r.unrepaired(), 0, "{:#?}", r.findings);
        assert!(r.findings.iter().all(|f| f.repaired), "{:#?}", r.findings);
        assert_eq!(std::fs::read(rag.join("chunks.json")).unwrap(), chunks);
        assert!(!rag.join("chunks.tmp").exists() && !rag.join("vectors-999.f32").exists());
        let kept = PathBuf::from(r.kept.unwrap());
        assert!(
            kept.join("rag/chunks.tmp").is_file() && kept.join("rag/vectors-999.f32").is_file()
        );
        assert!(check(home, false, None).unwrap().findings.is_empty());
        let emb = FakeEmbedder { dim: 16 };
        assert!(!RagIndex::open(&rag, Some(&emb))
            .unwrap()
            .chunks()
            .is_empty());
    }

    #[test]
    fn a_repair_of_a_damaged_index_with_leftovers_keeps_both() {
        let d = tempfile::tempdir().unwrap();
        let home = d.path();
        home_with_ada(home);
        let rag = home.join("rag");
        std::fs::write(rag.join("chunks.json"), "{ not json").unwrap();
        std::fs::write(rag.join("chunks.tmp"), "half").unwrap();
        let mut emb = FakeEmbedder { dim: 16 };
        let r = check(home, true, Some(&mut emb)).unwrap();
        assert_eq!(r.unrepaired(), 0, "{:#?}", r.findings);
        let kept = PathBuf::from(r.kept.unwrap());
        assert_eq!(
            std::fs::read_to_string(kept.join("rag/chunks.json")).unwrap(),
            "{ not json"
        );
        assert!(kept.join("rag/chunks.tmp").is_file());
        assert!(check(home, false, None).unwrap().findings.is_empty());
    }

    #[test]
    fn a_session_still_running_is_not_called_cut_off() {
        let d = tempfile::tempdir().unwrap();
        let live = Dataset::create(&d.path().join("memories"), "s9").unwrap();
        let r = check(d.path(), false, None).unwrap();
        assert!(r.findings.is_empty(), "{:#?}", r.findings);
        drop(live);
        let r = check(d.path(), false, None).unwrap();
        assert!(r.findings.iter().any(|f| f.problem.contains("cut off")));
    }
}
