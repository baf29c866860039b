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
                Some(s) => s
                    .parse()
                    .map(Some)
                    .map_err(|_| serr(path, format!("line {}: {s:?} is not a number", i + 2))),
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
    std::fs::read_to_string(path).map_err(|e| serr(path, e.to_string()))
}

/// A session folder: `Summary.txt`, and `Meta_Performance.csv` if present.
pub fn read_session_dir(dir: &Path) -> Result<SessionDoc, SourceError> {
    let summary_path = dir.join(crate::memory::dataset::SUMMARY);
    let summary = read(&summary_path)?;
    let meta_path = dir.join(crate::memory::dataset::META_PERFORMANCE);
    let meta = if meta_path.is_file() {
        Some(read(&meta_path)?)
    } else {
        None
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
    let user = f
        .get("name")
        .or(f.get("nome"))
        .filter(|n| !is_none(n))
        .cloned()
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
    let attempts = match meta {
        Some((mp, m)) => parse_meta(mp, m)?,
        None => {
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
    let level = f
        .get("training level")
        .and_then(|l| l.trim().chars().next())
        .and_then(|c| c.to_digit(10))
        .filter(|d| (1..=3).contains(d))
        .map(|d| d as u8);
    Ok(SessionDoc {
        user: user.trim().to_string(),
        session,
        language: f.get("language").filter(|l| !is_none(l)).cloned(),
        level,
        summary: summary.to_string(),
        attempts,
        source: path.into(),
        digest,
    })
}

/// Every session under `paths`, sorted by session id (oldest first, since
/// ids start with the start time), and an error for each unreadable one.
pub fn collect(paths: &[PathBuf]) -> (Vec<SessionDoc>, Vec<SourceError>) {
    let mut docs = Vec::new();
    let mut errors = Vec::new();
    for p in paths {
        if p.is_file() {
            push(read_plain_summary(p), &mut docs, &mut errors);
        } else if p.is_dir() {
            walk(p, &mut docs, &mut errors, 0);
        } else {
            errors.push(serr(p, "no such file or folder"));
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

fn walk(dir: &Path, docs: &mut Vec<SessionDoc>, errors: &mut Vec<SourceError>, depth: usize) {
    if dir.join(crate::memory::dataset::SUMMARY).is_file() {
        push(read_session_dir(dir), docs, errors);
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
        if name.starts_with('.') || (name == "unknown" && e.is_dir()) {
            continue;
        }
        if e.is_dir() {
            walk(&e, docs, errors, depth + 1);
        } else if name.ends_with(".txt") && name != crate::memory::dataset::RAW_CHAT {
            push(read_plain_summary(&e), docs, errors);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
