//! [`Scratch`]: a fresh folder for a test, removed when it is dropped.

use std::ffi::OsStr;
use std::ops::Deref;
use std::path::Path;

/// A `tempfile::TempDir` named after its test (`tutor-NAME-XXXXXX` in the
/// system's temporary folder) that reads as the [`Path`] it is, so a test
/// passes `&dir` wherever a path goes. Keep it bound for as long as the
/// folder is used: it is deleted on drop, a failed test's included.
#[derive(Debug)]
pub struct Scratch(tempfile::TempDir);

impl Scratch {
    pub fn new(name: &str) -> Self {
        Scratch(
            tempfile::Builder::new()
                .prefix(&format!("tutor-{name}-"))
                .tempdir()
                .expect("a temporary folder"),
        )
    }

    pub fn path(&self) -> &Path {
        self.0.path()
    }
}

impl Deref for Scratch {
    type Target = Path;
    fn deref(&self) -> &Path {
        self.0.path()
    }
}

impl AsRef<Path> for Scratch {
    fn as_ref(&self) -> &Path {
        self.0.path()
    }
}

impl AsRef<OsStr> for Scratch {
    fn as_ref(&self) -> &OsStr {
        self.0.path().as_os_str()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_folder_is_there_until_dropped() {
        let d = Scratch::new("scratch");
        std::fs::write(d.join("x"), b"x").unwrap();
        let p = d.to_path_buf();
        assert!(p.join("x").is_file());
        assert!(p
            .file_name()
            .unwrap()
            .to_string_lossy()
            .starts_with("tutor-scratch-"));
        drop(d);
        assert!(!p.exists());
    }
}
