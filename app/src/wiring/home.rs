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
    /// Evaluated system prompts kept between processes (`tutor ask`): safe to
    /// delete at any time.
    pub fn prompt_cache(&self) -> PathBuf {
        self.root.join("cache").join("prompts")
    }
}

/// `--home`, else `TUTOR_HOME`, else `$XDG_DATA_HOME/tutor`, else
/// `~/.local/share/tutor`. With none of them (and `HOME` unset or relative)
/// there is no place that is the user's: refusing beats writing personal
/// data into whatever folder the command ran in.
pub fn resolve(flag: Option<PathBuf>) -> anyhow::Result<Home> {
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
        .or_else(|| {
            std::env::var_os("HOME")
                .map(PathBuf::from)
                .filter(|h| h.is_absolute())
                .map(|h| h.join(".local/share/tutor"))
        });
    match root {
        Some(root) => Ok(Home { root }),
        None => anyhow::bail!(
            "no data folder: HOME is unset (or not an absolute path) and neither --home, \
             TUTOR_HOME nor XDG_DATA_HOME is set; set one of them"
        ),
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn a_flag_wins_and_nothing_falls_back_to_the_current_folder() {
        let h = super::resolve(Some("/tmp/x".into())).unwrap();
        assert_eq!(h.root, std::path::PathBuf::from("/tmp/x"));
        // The environment is the process's: only the flag is tested here;
        // the unset-HOME case runs in the CLI tests with a clean env.
    }
}
