//! Reading memory datasets for ingest: session folders (`Summary.txt` with
//! optional `Meta_Performance.csv`), user and memories folders that hold them,
//! and folders of plain per-user summary files with no performance data.

use super::store::hex;
use crate::memory::dataset::summary::is_none;
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// One attempt at one pose, from a `Meta_Performance.csv` row or, without one,
/// from the summary's "Poses done/failed" lines.
#[derive(Debug, Clone, PartialEq)]
pub struct PoseAttempt {
    pub pose: String,
    pub success: bool,
    pub mean_errors: BTreeMap<String, f64>,
    pub time_to_success_s: Option<f64>,
    pub time_held_s: Option<f64>,
    pub frames: Option<u64>,
}

/// A session to ingest.
#[derive(Debug, Clone, PartialEq)]
pub struct SessionDoc {
    pub user: String,
    pub session: String,
    pub language: Option<String>,
    pub level: Option<u8>,
    pub summary: String,
    pub attempts: Vec<PoseAttempt>,
    pub source: PathBuf,
    /// Of the summary and performance files: an unchanged session is skipped.
    pub digest: String,
    /// The summary read as one of the original system's layouts: its facts
    /// are then read by code (`prose`), not by the extractor.
    pub paper: Option<crate::memory::dataset::paper::PaperSummary>,
}

#[derive(Debug, Clone, thiserror::Error)]
#[error("{path}: {message}")]
pub struct SourceError {
    pub path: PathBuf,
    pub message: String,
}

fn serr(path: &Path, message: impl Into<String>) -> SourceError {
    SourceError {
        path: path.into(),
        message: message.into(),
    }
}

fn list(v: Option<&String>) -> Vec<String> {
    v.map(|s| {
        s.split(',')
            .map(|p| p.trim().to_string())
            .filter(|p| !p.is_empty() && !is_none(p))
            .collect()
    })
    .unwrap_or_default()
}

/// The largest number a `Meta_Performance.csv` cell may hold (degrees,
/// seconds, frames: a billion is past any real session).
pub const MAX_META_VALUE: f64 = 1e9;

/// Parse `Meta_Performance.csv` as written by the dataset writer.
pub fn parse_meta(path: &Path, text: &str) -> Result<Vec<PoseAttempt>, SourceError> {
    let mut lines = text.lines().filter(|l| !l.trim().is_empty());
    let header: Vec<&str> = lines
        .next()
        .ok_or_else(|| serr(path, "empty file"))?
        .split(',')
        .collect();
    let col = |name: &str| header.iter().position(|h| *h == name);
    let (Some(pose), Some(success)) = (col("pose"), col("success")) else {
        return Err(serr(path, "header lacks pose and success columns"));
    };
    let mut out = Vec::new();
    for (i, line) in lines.enumerate() {
        let cells: Vec<&str> = line.split(',').collect();
        if cells.len() != header.len() {
            return Err(serr(
                path,
                format!(
                    "line {}: {} cells, header has {}",
                    i + 2,
                    cells.len(),
                    header.len()
                ),
            ));
        }
        let num = |c: Option<usize>| -> Result<Option<f64>, SourceError> {
            match c.map(|c| cells[c].trim()) {
                None | Some("") => Ok(None),
                Some(s) => match s.parse::<f64>() {
                    // Errors in degrees, times in seconds and frame counts:
                    // NaN, a negative or 1e30 would be stored as given (or
                    // wrap in the frame count).
                    Ok(v) if v.is_finite() && (0.0..=MAX_META_VALUE).contains(&v) => Ok(Some(v)),
                    Ok(_) => Err(serr(
                        path,
                        format!(
                            "line {}: {s:?} is out of range; allowed: 0..={MAX_META_VALUE}",
                            i + 2
                        ),
                    )),
                    Err(_) => Err(serr(path, format!("line {}: {s:?} is not a number", i + 2))),
                },
            }
        };
        let mut mean_errors = BTreeMap::new();
        for (c, h) in header.iter().enumerate() {
            if let Some(j) = h.strip_prefix("mean_") {
                if let Some(v) = num(Some(c))? {
                    mean_errors.insert(j.to_string(), v);
                }
            }
        }
        out.push(PoseAttempt {
            pose: cells[pose].trim().to_string(),
            success: matches!(cells[success].trim(), "1" | "true"),
            mean_errors,
            time_to_success_s: num(col("time_to_success_s"))?,
            time_held_s: num(col("time_held_s"))?,
            frames: num(col("frames"))?.map(|f| f as u64),
        });
    }
    Ok(out)
}

fn read(path: &Path) -> Result<String, SourceError> {
    crate::util::read_regular(path).map_err(|e| serr(path, e.to_string()))
}

/// What a path in an ingested tree is, without following a symlink out of
/// it: opening a FIFO (or a device) blocks ingest forever, and a symlink to
/// a file outside the tree would copy someone else's text into memory.
#[derive(Debug, Clone, PartialEq)]
enum Entry {
    File,
    Dir,
    Missing,
    /// Anything else, with what it is.
    Other(String),
}

fn kind(ft: std::fs::FileType) -> &'static str {
    use std::os::unix::fs::FileTypeExt;
    if ft.is_fifo() {
        "a FIFO"
    } else if ft.is_socket() {
        "a socket"
    } else if ft.is_block_device() || ft.is_char_device() {
        "a device"
    } else {
        "not a regular file"
    }
}

/// `path` as an [`Entry`], symlinks followed only to a file or folder
/// inside `root` (canonical).
fn entry(root: &Path, path: &Path) -> Entry {
    let ft = match std::fs::symlink_metadata(path) {
        Ok(m) => m.file_type(),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Entry::Missing,
        Err(e) => return Entry::Other(e.to_string()),
    };
    if ft.is_file() {
        return Entry::File;
    }
    if ft.is_dir() {
        return Entry::Dir;
    }
    if !ft.is_symlink() {
        return Entry::Other(kind(ft).into());
    }
    let target = match std::fs::canonicalize(path) {
        Ok(t) => t,
        Err(e) => return Entry::Other(format!("a symlink that does not resolve ({e})")),
    };
    if !target.starts_with(root) {
        return Entry::Other(format!(
            "a symlink to {}, outside {}",
            target.display(),
            root.display()
        ));
    }
    match std::fs::metadata(&target) {
        Ok(m) if m.is_file() => Entry::File,
        Ok(m) if m.is_dir() => Entry::Dir,
        Ok(m) => Entry::Other(format!("a symlink to {}", kind(m.file_type()))),
        Err(e) => Entry::Other(e.to_string()),
    }
}

/// The canonical form of an ingest root, or the root as given when it does
/// not resolve (its reads then fail with the reason).
fn canonical_root(path: &Path) -> PathBuf {
    std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf())
}

/// A session folder: `Summary.txt`, and `Meta_Performance.csv` if present.
pub fn read_session_dir(dir: &Path) -> Result<SessionDoc, SourceError> {
    read_session_in(&canonical_root(dir), dir)
}

/// A session folder inside the ingested tree `root`: both files must be
/// regular files (or symlinks to ones inside `root`), or the session is
/// refused, naming the file and what it is.
fn read_session_in(root: &Path, dir: &Path) -> Result<SessionDoc, SourceError> {
    let summary_path = dir.join(crate::memory::dataset::SUMMARY);
    match entry(root, &summary_path) {
        Entry::File => {}
        Entry::Missing => return Err(serr(&summary_path, "no such file")),
        Entry::Dir => return Err(serr(&summary_path, "a folder, not a regular file")),
        Entry::Other(what) => return Err(serr(&summary_path, format!("{what}; not read"))),
    }
    let summary = read(&summary_path)?;
    let meta_path = dir.join(crate::memory::dataset::META_PERFORMANCE);
    let meta = match entry(root, &meta_path) {
        Entry::File => Some(read(&meta_path)?),
        Entry::Missing => None,
        Entry::Dir => return Err(serr(&meta_path, "a folder, not a regular file")),
        Entry::Other(what) => return Err(serr(&meta_path, format!("{what}; not read"))),
    };
    let fallback_user = dir
        .parent()
        .and_then(|p| p.file_name())
        .map(|s| s.to_string_lossy().to_string());
    let fallback_session = dir.file_name().map(|s| s.to_string_lossy().to_string());
    doc(
        &summary_path,
        &summary,
        meta.as_deref().map(|m| (meta_path.as_path(), m)),
        fallback_user,
        fallback_session,
    )
}

/// A plain summary file: the user is its `Name:` line or the file's stem.
pub fn read_plain_summary(path: &Path) -> Result<SessionDoc, SourceError> {
    let summary = read(path)?;
    let stem = path.file_stem().map(|s| s.to_string_lossy().to_string());
    doc(path, &summary, None, stem, None)
}

fn doc(
    path: &Path,
    summary: &str,
    meta: Option<(&Path, &str)>,
    fallback_user: Option<String>,
    fallback_session: Option<String>,
) -> Result<SessionDoc, SourceError> {
    if summary.trim().is_empty() {
        return Err(serr(path, "the summary is empty"));
    }
    let f = crate::memory::dataset::summary::parse(summary);
    let paper = crate::memory::dataset::paper::read(summary);
    let user = paper
        .as_ref()
        .and_then(|p| p.name.clone())
        .or_else(|| {
            f.get("name")
                .or(f.get("nome"))
                .filter(|n| !is_none(n))
                .cloned()
        })
        .or(fallback_user)
        .filter(|u| !u.trim().is_empty() && u != "unknown")
        .ok_or_else(|| {
            serr(
                path,
                "no Name: line and no user folder to say whose summary this is",
            )
        })?;
    let mut h = Sha256::new();
    h.update(summary.as_bytes());
    if let Some((_, m)) = meta {
        h.update(m.as_bytes());
    }
    let digest = hex(&h.finalize());
    let session = f
        .get("session")
        .filter(|s| !is_none(s))
        .cloned()
        .or(fallback_session)
        .unwrap_or_else(|| {
            format!(
                "summary-{}-{}",
                super::resolve::normalise(&user).replace(' ', "_"),
                &digest[..8]
            )
        });
    let attempts = match (meta, &paper) {
        (Some((mp, m)), _) => parse_meta(mp, m)?,
        // The paper's two lists: every pose practiced, a success when it is
        // also among those done correctly.
        (None, Some(p)) => {
            let mut names: Vec<&String> = p.practiced.iter().collect();
            names.extend(p.correct.iter().filter(|c| !p.practiced.contains(c)));
            names
                .into_iter()
                .map(|pose| PoseAttempt {
                    pose: pose.clone(),
                    success: p.correct.contains(pose),
                    mean_errors: BTreeMap::new(),
                    time_to_success_s: None,
                    time_held_s: None,
                    frames: None,
                })
                .collect()
        }
        (None, None) => {
            let mut a = Vec::new();
            for (key, success) in [("poses done", true), ("poses failed", false)] {
                for p in list(f.get(key)) {
                    a.push(PoseAttempt {
                        pose: p,
                        success,
                        mean_errors: BTreeMap::new(),
                        time_to_success_s: None,
                        time_held_s: None,
                        frames: None,
                    });
                }
            }
            a
        }
    };
    let level = match &paper {
        Some(p) => p.level,
        None => f
            .get("training level")
            .and_then(|l| l.trim().chars().next())
            .and_then(|c| c.to_digit(10))
            .filter(|d| (1..=3).contains(d))
            .map(|d| d as u8),
    };
    let language = match &paper {
        Some(p) => p.language.clone(),
        None => f.get("language").filter(|l| !is_none(l)).cloned(),
    };
    Ok(SessionDoc {
        user: user.trim().to_string(),
        session,
        language,
        level,
        summary: summary.to_string(),
        attempts,
        source: path.into(),
        digest,
        paper,
    })
}

/// A summary's text as a session of `user`: for text that was not read
/// from a file (retrieved chunks, joined again).
pub fn doc_from_text(text: &str, user: &str, session: &str) -> Option<SessionDoc> {
    let mut d = doc(
        Path::new("(retrieved text)"),
        text,
        None,
        Some(user.to_string()),
        Some(session.to_string()),
    )
    .ok()?;
    d.user = user.to_string();
    d.session = session.to_string();
    Some(d)
}

/// Every session under `paths`, sorted by session id (oldest first, since
/// ids start with the start time), and an error for each unreadable one.
pub fn collect(paths: &[PathBuf]) -> (Vec<SessionDoc>, Vec<SourceError>) {
    let mut docs = Vec::new();
    let mut errors = Vec::new();
    for p in paths {
        // A path named on the command line is followed wherever it points;
        // what lies under it stays under it.
        let root = canonical_root(p);
        match std::fs::metadata(p) {
            Ok(m) if m.is_file() => push(read_plain_summary(p), &mut docs, &mut errors),
            Ok(m) if m.is_dir() => walk(&root, p, &mut docs, &mut errors, 0),
            Ok(m) => errors.push(serr(
                p,
                format!(
                    "{}, not a regular file or folder; not read",
                    kind(m.file_type())
                ),
            )),
            Err(_) => errors.push(serr(p, "no such file or folder")),
        }
    }
    docs.sort_by(|a, b| a.session.cmp(&b.session));
    (docs, errors)
}

fn push(
    r: Result<SessionDoc, SourceError>,
    docs: &mut Vec<SessionDoc>,
    errors: &mut Vec<SourceError>,
) {
    match r {
        Ok(d) => docs.push(d),
        Err(e) => errors.push(e),
    }
}

fn walk(
    root: &Path,
    dir: &Path,
    docs: &mut Vec<SessionDoc>,
    errors: &mut Vec<SourceError>,
    depth: usize,
) {
    // A folder with a `Summary.txt` of any kind is a session: one that
    // cannot be read is reported, not walked into.
    if entry(root, &dir.join(crate::memory::dataset::SUMMARY)) != Entry::Missing {
        push(read_session_in(root, dir), docs, errors);
        return;
    }
    if depth > 4 {
        return;
    }
    let mut entries: Vec<PathBuf> = match std::fs::read_dir(dir) {
        Ok(rd) => rd.filter_map(|e| e.ok().map(|e| e.path())).collect(),
        Err(e) => {
            errors.push(serr(dir, e.to_string()));
            return;
        }
    };
    entries.sort();
    for e in entries {
        let name = e
            .file_name()
            .map(|s| s.to_string_lossy().to_string())
            .unwrap_or_default();
        // .pending sessions are not finished; unknown/ holds sessions of people
        // who never said their name, which no person can own.
        if name.starts_with('.') {
            continue;
        }
        match entry(root, &e) {
            Entry::Dir if name == "unknown" => {}
            Entry::Dir => walk(root, &e, docs, errors, depth + 1),
            Entry::File if name.ends_with(".txt") && name != crate::memory::dataset::RAW_CHAT => {
                push(read_plain_summary(&e), docs, errors)
            }
            Entry::File | Entry::Missing => {}
            // Skipped like any other file that is not a summary, with a
            // warning: it is not a session that failed.
            Entry::Other(what) => {
                tracing::warn!(path = %e.display(), "skipped in ingest: {what}");
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn meta_performance_numbers_out_of_range_are_refused() {
        let head = "pose,success,mean_neck,time_to_success_s,frames\n";
        for bad in ["NaN", "inf", "-5", "1e30"] {
            let csv = format!("{head}tree,1,{bad},1.0,10\ntree,1,1.0,1.0,{bad}\n");
            let e = parse_meta(Path::new("m.csv"), &csv)
                .unwrap_err()
                .to_string();
            assert!(
                e.contains("m.csv") && e.contains("line 2") && e.contains("0..="),
                "{bad}: {e}"
            );
        }
    }

    #[test]
    fn meta_performance_rows_parse() {
        let csv = "pose,success,mean_neck,mean_left_knee,time_to_success_s,time_held_s,frames\n\
                   tree,1,5.0,12.5,8.2,10.0,120\nchair,0,,40.0,,3.5,200\n";
        let a = parse_meta(Path::new("m.csv"), csv).unwrap();
        assert_eq!(a.len(), 2);
        assert!(a[0].success && !a[1].success);
        assert_eq!(a[0].mean_errors["left_knee"], 12.5);
        assert_eq!(a[1].time_to_success_s, None);
        assert_eq!(a[1].frames, Some(200));
        let e = parse_meta(Path::new("m.csv"), "pose,success\ntree,1,2\n").unwrap_err();
        assert!(e.to_string().contains("line 2"), "{e}");
    }

    /// A FIFO at `path`, or `None` (with a note) where mkfifo is absent.
    fn mkfifo(path: &Path) -> Option<()> {
        match std::process::Command::new("mkfifo").arg(path).status() {
            Ok(s) if s.success() => Some(()),
            other => {
                println!("skipped: mkfifo is not available ({other:?})");
                None
            }
        }
    }

    /// `collect` on another thread, so that a read that blocks fails the
    /// test instead of hanging it.
    fn collect_within(paths: Vec<PathBuf>) -> (Vec<SessionDoc>, Vec<SourceError>) {
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            let _ = tx.send(collect(&paths));
        });
        rx.recv_timeout(std::time::Duration::from_secs(20))
            .expect("ingest blocked reading something that is not a regular file")
    }

    #[test]
    fn ingest_reads_only_regular_files_inside_the_tree() {
        let tree = tempfile::tempdir().unwrap();
        let outside = tempfile::tempdir().unwrap();
        let root = tree.path();
        std::fs::write(root.join("anna.txt"), "Anna likes hiking.\n").unwrap();
        let secret = outside.path().join("secret.txt");
        std::fs::write(&secret, "Name: Mallory\nMallory's private notes.\n").unwrap();
        std::os::unix::fs::symlink(&secret, root.join("leak.txt")).unwrap();
        std::os::unix::fs::symlink(root.join("anna.txt"), root.join("bea.txt")).unwrap();
        // A session whose summary lives outside: refused, named.
        let s = root.join("carl").join("s1");
        std::fs::create_dir_all(&s).unwrap();
        std::os::unix::fs::symlink(&secret, s.join(crate::memory::dataset::SUMMARY)).unwrap();
        // A session whose performance file lives outside: refused too.
        let d = root.join("dora").join("s1");
        std::fs::create_dir_all(&d).unwrap();
        std::fs::write(d.join(crate::memory::dataset::SUMMARY), "Name: Dora\n").unwrap();
        std::os::unix::fs::symlink(&secret, d.join(crate::memory::dataset::META_PERFORMANCE))
            .unwrap();
        let fifo = mkfifo(&root.join("x.txt")).is_some();
        if fifo {
            let e = root.join("eve").join("s1");
            std::fs::create_dir_all(&e).unwrap();
            mkfifo(&e.join(crate::memory::dataset::SUMMARY)).unwrap();
        }

        let (docs, errors) = collect_within(vec![root.to_path_buf()]);
        let users: Vec<&str> = docs.iter().map(|d| d.user.as_str()).collect();
        assert_eq!(users.len(), 2, "{users:?}");
        assert!(
            users.iter().all(|u| *u == "anna" || *u == "bea"),
            "{users:?}"
        );
        assert!(docs.iter().all(|d| !d.summary.contains("Mallory")));
        let says = |file: &str, what: &str| {
            errors
                .iter()
                .any(|e| e.path.to_string_lossy().contains(file) && e.message.contains(what))
        };
        assert!(says("carl", "outside"), "{errors:?}");
        assert!(says("dora", "outside"), "{errors:?}");
        if fifo {
            assert!(says("eve", "a FIFO"), "{errors:?}");
        }
        assert_eq!(
            errors.len(),
            2 + fifo as usize,
            "the FIFO x.txt is skipped: {errors:?}"
        );

        // Named on the command line, a FIFO is refused, not opened.
        if fifo {
            let (docs, errors) = collect_within(vec![root.join("x.txt")]);
            assert!(docs.is_empty());
            assert!(errors[0].message.contains("a FIFO"), "{errors:?}");
        }
    }

    #[test]
    fn a_plain_summary_names_its_user_and_poses() {
        let d = doc(
            Path::new("anna.txt"),
            "Anna likes hiking.\nPoses done: tree, chair\nPoses failed: dancer\nTraining level: 2\n",
            None,
            Some("anna".into()),
            None,
        )
        .unwrap();
        assert_eq!(d.user, "anna");
        assert_eq!(d.level, Some(2));
        assert_eq!(d.attempts.len(), 3);
        assert!(d.session.starts_with("summary-anna-"));
        assert!(doc(Path::new("x.txt"), "  ", None, Some("x".into()), None).is_err());
    }
}
