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

/// `dir`'s entries whose own type (a symlink is never followed here: a
/// repair's chmod would reach whatever it points at) passes `want`, with
/// that metadata, sorted by path; none when `dir` cannot be read.
fn entries(dir: &Path, want: fn(&std::fs::Metadata) -> bool) -> Vec<(PathBuf, std::fs::Metadata)> {
    let Ok(rd) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut out: Vec<(PathBuf, std::fs::Metadata)> = rd
        .flatten()
        .map(|e| e.path())
        .filter_map(|p| std::fs::symlink_metadata(&p).ok().map(|m| (p, m)))
        .filter(|(_, m)| want(m))
        .collect();
    out.sort_by(|a, b| a.0.cmp(&b.0));
    out
}

/// A temporary file of a killed write, noticed and, on repair, kept aside.
fn stray_temp(c: &mut Checker, t: &Path) -> Result<(), MemoryError> {
    let i = c.notice(
        t,
        "a temporary file of a write that never finished (the file it was replacing is intact)"
            .into(),
        Some("keep it aside"),
    );
    if c.repair {
        c.keep(t)?;
        c.done(i);
    }
    Ok(())
}

/// Temporary files a killed write left in `dir` (the file each was to
/// replace is intact). Only a writer makes them, so none is in use while the
/// caller holds the lock; a plain check may see one mid-write, which is why
/// they are notices.
/// In the index folder, a vectors file other than the one `chunks.json`
/// names (`vectors`) is a commit's leftover too.
fn stray_temps(c: &mut Checker, dir: &Path, vectors: Option<&str>) -> Result<(), MemoryError> {
    let leftover = |p: &Path| {
        let name = p.file_name().and_then(|n| n.to_str()).unwrap_or_default();
        p.extension().is_some_and(|x| x == "tmp")
            || vectors
                .is_some_and(|v| name != v && name.starts_with("vectors") && name.ends_with(".f32"))
    };
    for (t, _) in entries(dir, std::fs::Metadata::is_file) {
        if leftover(&t) {
            stray_temp(c, &t)?;
        }
    }
    Ok(())
}

/// The graph's people (their names as stored), after any repair.
fn check_graph(c: &mut Checker) -> Result<Vec<String>, MemoryError> {
    let target = super::graph::backend::GraphTarget::for_home(c.home)?;
    if !target.is_embedded() {
        // A server's graph has no files here to tear; what it holds is read.
        let g = target.open()?;
        return Ok(people(g.graph()));
    }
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
    Ok(people(store.graph()))
}

fn people(g: &super::graph::model::Graph) -> Vec<String> {
    g.nodes
        .iter()
        .filter(|n| n.label == "Person")
        .map(|n| n.name().to_string())
        .collect()
}

/// Session folders: cut off by a crash, temporary files of a write that never
/// finished, folders and files others can read.
fn check_dataset(c: &mut Checker) -> Result<(), MemoryError> {
    use std::os::unix::fs::PermissionsExt;
    let memories = c.home.join("memories");
    for (user, meta) in entries(&memories, std::fs::Metadata::is_dir) {
        let pending = user.file_name().is_some_and(|n| n == ".pending");
        check_mode(c, &user, 0o700, meta.permissions().mode())?;
        for (s, m) in entries(&user, std::fs::Metadata::is_dir) {
            c.report.sessions += 1;
            check_mode(c, &s, 0o700, m.permissions().mode())?;
            let live = dataset::in_use(&s);
            for (f, m) in entries(&s, std::fs::Metadata::is_file) {
                if f.extension().is_some_and(|x| x == "tmp") && !live {
                    stray_temp(c, &f)?;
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
    let repair = "keep what is there aside and rebuild the index from the memory dataset";
    // A session's ingest cut off between the graph's commit and the
    // index's: its folder is still queued, and the next ingest finishes it.
    let queued = super::pending(c.home);
    let i = if queued.is_empty() {
        c.find(&dir, problem, Some(repair))
    } else {
        c.notice(
            &dir,
            format!(
                "{problem}: an ingest was cut off ({} queued; the next session or `tutor memory ingest` finishes it)",
                queued.len()
            ),
            Some(repair),
        )
    };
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
#[path = "check_tests.rs"]
mod tests;
