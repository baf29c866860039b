//! The memory dataset of one session, written as it happens: every finished
//! turn and frame is on disk (flushed) before the next one starts, and files
//! that are rewritten (`Meta_Performance.csv`, `Summary.txt`) are replaced
//! atomically, so a kill at any moment loses nothing that was finished.

use crate::trainer::{FrameScore, Joint, PoseOutcome};
use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};

pub mod paper;
pub mod summary;

/// The memory dataset's files, one session folder each (the paper's layout,
/// `../shared/reference/paper-data-formats.md`): named here once.
pub const SUMMARY: &str = "Summary.txt";
pub const META_PERFORMANCE: &str = "Meta_Performance.csv";
pub const RAW_CHAT: &str = "Raw_Chat.txt";
pub const RAW_PERFORMANCE: &str = "Raw_Performance.csv";
pub const SESSION_LOG: &str = "session.log";

#[derive(Debug, thiserror::Error)]
#[error("memory dataset {path}: {source}")]
pub struct DatasetError {
    pub path: PathBuf,
    pub source: std::io::Error,
}

fn err(path: &Path) -> impl FnOnce(std::io::Error) -> DatasetError + '_ {
    move |source| DatasetError {
        path: path.into(),
        source,
    }
}

pub struct Dataset {
    memories: PathBuf,
    session_id: String,
    dir: PathBuf,
    user: Option<String>,
    chat: File,
    perf: File,
    log: File,
    outcomes: Vec<PoseOutcome>,
}

/// Write `contents` to `path` atomically ([`crate::util::write_atomic`]), with
/// the dataset's error.
pub fn write_atomic(path: &Path, contents: &[u8]) -> Result<(), DatasetError> {
    crate::util::write_atomic_mode(path, contents, 0o600).map_err(|e| DatasetError {
        path: e.path,
        source: e.cause,
    })
}

/// The longest folder name a user gets, in characters: file systems refuse
/// names over 255 bytes, and a 500-character name must not end a session.
pub const MAX_USER_DIR_CHARS: usize = 64;

/// The folder name a user's sessions live under: the one mapping from a
/// person's name to a path. Letters and digits are kept (lower-cased, any
/// script), everything else becomes `_`, so no name can climb out of the
/// memories folder or carry control characters. A name longer than
/// `MAX_USER_DIR_CHARS` is cut and given a stable hash of the whole name, so
/// two long names that share a beginning stay apart. The display name itself
/// is kept inside the folder (the summary's `Name:` line).
pub fn user_dir_name(user: &str) -> String {
    let s: String = user
        .trim()
        .to_lowercase()
        .chars()
        .map(|c| if c.is_alphanumeric() { c } else { '_' })
        .collect();
    if s.is_empty() {
        return "unknown".into();
    }
    crate::util::cap_with_hash(&s, MAX_USER_DIR_CHARS)
}

fn append(path: &Path) -> Result<File, DatasetError> {
    use std::os::unix::fs::OpenOptionsExt;
    OpenOptions::new()
        .create(true)
        .append(true)
        .mode(0o600)
        .open(path)
        .map_err(err(path))
}

/// What people said is theirs: the memory folders are the owner's only, like
/// the face database (`0700`), and their files `0600`.
/// A folder that is a symlink is refused: `memories/anna` linked to a folder
/// elsewhere would write her sessions outside the home.
fn private_dir(dir: &Path) -> Result<(), DatasetError> {
    use std::os::unix::fs::{DirBuilderExt, PermissionsExt};
    if std::fs::symlink_metadata(dir).is_ok_and(|m| m.file_type().is_symlink()) {
        return Err(DatasetError {
            path: dir.into(),
            source: std::io::Error::new(
                std::io::ErrorKind::InvalidInput,
                "a symlink: memory folders are written only inside the home, never through a link",
            ),
        });
    }
    std::fs::DirBuilder::new()
        .recursive(true)
        .mode(0o700)
        .create(dir)
        .map_err(err(dir))?;
    std::fs::set_permissions(dir, std::fs::Permissions::from_mode(0o700)).map_err(err(dir))
}

/// Whether a session is still being written by a running process: its log
/// is locked ([`Dataset::create`]).
/// When in doubt (the log cannot be opened as a regular file, or locks are
/// not supported here) the session counts as running: a repair then leaves
/// it alone.
pub fn in_use(session_dir: &Path) -> bool {
    match crate::util::open_regular(&session_dir.join(SESSION_LOG)) {
        Ok(f) => f.try_lock_shared().is_err(),
        Err(e) => e.kind() != std::io::ErrorKind::NotFound,
    }
}

impl Dataset {
    /// Open a new session under `memories/.pending/` until the user is known.
    pub fn create(memories: &Path, session_id: &str) -> Result<Self, DatasetError> {
        let dir = memories.join(".pending").join(session_id);
        private_dir(memories)?;
        private_dir(&memories.join(".pending"))?;
        private_dir(&dir)?;
        let chat = append(&dir.join(RAW_CHAT))?;
        let mut perf = append(&dir.join(RAW_PERFORMANCE))?;
        let header: Vec<&str> = Joint::ALL.iter().map(|j| j.name()).collect();
        writeln!(
            perf,
            "t_s,pose,{},within,done,worst_joint",
            header.join(",")
        )
        .map_err(err(&dir))?;
        let log = append(&dir.join(SESSION_LOG))?;
        // Held while the session runs (the lock follows the open file through
        // the rename to the user's folder; the kernel drops it when the
        // process ends, killed or not), so `tutor memory check` can tell a
        // session cut off by a crash from one still running.
        // Blocking: a check's probe holds its shared lock for a moment only.
        if let Err(e) = log.lock() {
            tracing::warn!(dir = %dir.display(), "cannot lock the session log ({e}): `tutor memory check` will take this session for a running one");
        }
        Ok(Self {
            memories: memories.into(),
            session_id: session_id.into(),
            dir,
            user: None,
            chat,
            perf,
            log,
            outcomes: Vec::new(),
        })
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Move the session under the user's folder once their name is known. Open
    /// files stay valid across the rename.
    pub fn assign_user(&mut self, user: &str) -> Result<(), DatasetError> {
        if self.user.as_deref() == Some(user) {
            return Ok(());
        }
        let parent = self.memories.join(user_dir_name(user));
        private_dir(&parent)?;
        let to = parent.join(&self.session_id);
        std::fs::rename(&self.dir, &to).map_err(err(&to))?;
        self.dir = to;
        self.user = Some(user.to_string());
        Ok(())
    }

    /// Close a session whose user never said their name.
    pub fn finish_anonymous(&mut self) -> Result<(), DatasetError> {
        if self.user.is_none() {
            self.assign_user("unknown")?;
        }
        Ok(())
    }

    pub fn chat(&mut self, t_s: f64, who: &str, text: &str) -> Result<(), DatasetError> {
        let line = format!("[{t_s:8.1}s] {who}: {}\n", text.replace('\n', " "));
        self.chat
            .write_all(line.as_bytes())
            .map_err(err(&self.dir))?;
        self.chat.sync_data().map_err(err(&self.dir))
    }

    pub fn frame(&mut self, pose: &str, s: &FrameScore) -> Result<(), DatasetError> {
        let errs: Vec<String> = s
            .errors
            .iter()
            .map(|e| e.map(|v| format!("{v:.1}")).unwrap_or_default())
            .collect();
        let line = format!(
            "{:.2},{pose},{},{},{},{}\n",
            s.t,
            errs.join(","),
            s.within as u8,
            s.done as u8,
            s.worst.map(|j| j.name()).unwrap_or("")
        );
        self.perf.write_all(line.as_bytes()).map_err(err(&self.dir))
    }

    /// Frames are flushed at the end of each pose (and each turn), not per frame.
    pub fn flush_frames(&mut self) -> Result<(), DatasetError> {
        self.perf.sync_data().map_err(err(&self.dir))
    }

    pub fn log(&mut self, event: &serde_json::Value) -> Result<(), DatasetError> {
        let line = format!("{event}\n");
        self.log.write_all(line.as_bytes()).map_err(err(&self.dir))
    }

    pub fn pose_outcome(&mut self, o: PoseOutcome) -> Result<(), DatasetError> {
        self.outcomes.push(o);
        let header: Vec<String> = Joint::ALL
            .iter()
            .map(|j| format!("mean_{}", j.name()))
            .collect();
        let mut csv = format!(
            "pose,success,{},time_to_success_s,time_held_s,frames\n",
            header.join(",")
        );
        for o in &self.outcomes {
            let means: Vec<String> = o
                .mean_errors
                .iter()
                .map(|e| e.map(|v| format!("{v:.1}")).unwrap_or_default())
                .collect();
            csv.push_str(&format!(
                "{},{},{},{},{:.1},{}\n",
                o.pose,
                o.success as u8,
                means.join(","),
                o.time_to_success_s
                    .map(|t| format!("{t:.1}"))
                    .unwrap_or_default(),
                o.held_s,
                o.frames
            ));
        }
        self.flush_frames()?;
        write_atomic(&self.dir.join(META_PERFORMANCE), csv.as_bytes())
    }

    pub fn write_summary(&mut self, text: &str) -> Result<(), DatasetError> {
        write_atomic(&self.dir.join(SUMMARY), text.as_bytes())
    }
}

#[cfg(test)]
mod name_tests {
    use super::*;

    #[test]
    fn a_memory_folder_that_is_a_symlink_is_refused() {
        let d = tempfile::tempdir().unwrap();
        let memories = d.path().join("memories");
        let outside = d.path().join("elsewhere");
        std::fs::create_dir_all(&memories).unwrap();
        std::fs::create_dir_all(&outside).unwrap();
        std::os::unix::fs::symlink(&outside, memories.join("anna")).unwrap();
        let mut ds = Dataset::create(&memories, "s1").unwrap();
        let e = ds.assign_user("Anna").unwrap_err().to_string();
        assert!(e.contains("a symlink"), "{e}");
        assert_eq!(std::fs::read_dir(&outside).unwrap().count(), 0);
        // The session stays where it was: nothing is lost.
        assert!(memories.join(".pending/s1/Raw_Chat.txt").is_file());
    }

    #[test]
    fn names_become_safe_bounded_folder_names() {
        assert_eq!(user_dir_name("Anna Maria"), "anna_maria");
        assert_eq!(user_dir_name("../../etc"), "______etc");
        assert!(!user_dir_name("../x").contains('/'));
        assert!(!user_dir_name("a\u{0}b\nc").chars().any(char::is_control));
        assert_eq!(user_dir_name("  "), "unknown");
        let long = "a".repeat(500);
        let d = user_dir_name(&long);
        assert_eq!(d.chars().count(), MAX_USER_DIR_CHARS);
        assert_eq!(d, user_dir_name(&long), "stable");
        let other = format!("{}b", "a".repeat(499));
        assert_ne!(
            user_dir_name(&other),
            d,
            "long names that share a start stay apart"
        );
    }

    #[test]
    fn memory_folders_and_files_are_the_owners_only() {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().unwrap();
        let memories = dir.path().join("memories");
        let mut d = Dataset::create(&memories, "s1").unwrap();
        d.chat(0.0, "user", "hello").unwrap();
        d.assign_user("Ada").unwrap();
        let mode = |p: &Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode(&memories), 0o700);
        assert_eq!(mode(&memories.join("ada")), 0o700);
        assert_eq!(mode(&memories.join("ada/s1")), 0o700);
        assert_eq!(mode(&memories.join("ada/s1").join(RAW_CHAT)), 0o600);
    }
}
