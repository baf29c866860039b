//! Where tutor keeps its models and memories.

use std::path::{Path, PathBuf};

#[derive(Debug, Clone)]
pub struct Home {
    pub root: PathBuf,
}

impl Home {
    pub fn models(&self) -> PathBuf {
        self.root.join("models")
    }
    pub fn memories(&self) -> PathBuf {
        self.root.join("memories")
    }
}

/// `--home`, else `TUTOR_HOME`, else `$XDG_DATA_HOME/tutor`, else `~/.local/share/tutor`.
pub fn resolve(flag: Option<PathBuf>) -> Home {
    let root = flag
        .or_else(|| {
            std::env::var_os("TUTOR_HOME")
                .filter(|s| !s.is_empty())
                .map(PathBuf::from)
        })
        .or_else(|| {
            std::env::var_os("XDG_DATA_HOME")
                .filter(|s| !s.is_empty())
                .map(|d| Path::new(&d).join("tutor"))
        })
        .unwrap_or_else(|| {
            let home = std::env::var_os("HOME")
                .map(PathBuf::from)
                .unwrap_or_else(|| PathBuf::from("."));
            home.join(".local/share/tutor")
        });
    Home { root }
}
