//! Hostile and clumsy input at the CLI's edge (issue 18): each case is
//! refused with a message that says what and where, and nothing is lost or
//! replaced. No model is needed: every refusal comes before one would load.

mod common;

use common::{run, scratch, stderr, tutor_bin};
use std::os::unix::fs::FileTypeExt;
use std::path::Path;
use std::process::Command;

fn mkfifo(p: &Path) -> bool {
    Command::new("mkfifo")
        .arg(p)
        .status()
        .is_ok_and(|s| s.success())
}

#[test]
fn without_any_home_nothing_is_written_to_the_current_folder() {
    let dir = scratch("no-home");
    let o = Command::new(tutor_bin())
        .args(["models", "list"])
        .env_clear()
        .env("PATH", std::env::var_os("PATH").unwrap_or_default())
        .current_dir(dir.path())
        .output()
        .unwrap();
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(
        e.contains("HOME is unset") && e.contains("TUTOR_HOME"),
        "{e}"
    );
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
}

#[test]
fn a_wav_output_that_is_not_a_file_is_refused_not_replaced() {
    let dir = scratch("say-fifo");
    let fifo = dir.path().join("out.wav");
    if !mkfifo(&fifo) {
        eprintln!("skipped: no mkfifo here");
        return;
    }
    let o = run(
        &["say", "hello", "--wav", fifo.to_str().unwrap()],
        dir.path(),
    );
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(
        e.contains("not a regular file") && e.contains("out.wav"),
        "{e}"
    );
    let ft = std::fs::symlink_metadata(&fifo).unwrap().file_type();
    assert!(ft.is_fifo(), "the FIFO is still a FIFO");
}

#[test]
fn errors_say_each_cause_once() {
    let dir = scratch("once");
    // espeak-ng speaks when the home has no Piper: no model needed.
    let o = run(
        &["say", "hi", "--wav", "/nonexistent/folder/x.wav"],
        dir.path(),
    );
    assert!(!o.status.success());
    let e = stderr(&o);
    let last = e.lines().last().unwrap_or_default();
    assert!(last.starts_with("error:"), "{e}");
    assert_eq!(last.matches("os error 2").count(), 1, "{last}");
    assert_eq!(
        last.matches("/nonexistent/folder/x.wav").count(),
        1,
        "{last}"
    );
}

/// A typed session for Ada (stages by code, the fake model's one reply is
/// the extraction of her summary), in `dir`.
fn ada_session(dir: &Path, replies: &str) -> (std::path::PathBuf, std::path::PathBuf) {
    let script = dir.join("ada.jsonl");
    std::fs::write(
        &script,
        concat!(
            "{\"say\": \"Hello, I am Ada Byron\"}\n",
            "{\"say\": \"I swim every Monday and I like knitting\"}\n",
            "{\"say\": \"yes, let us start\"}\n",
            "{\"say\": \"bye, thank you\"}\n"
        ),
    )
    .unwrap();
    let fake = dir.join("ada-replies.jsonl");
    std::fs::write(&fake, replies).unwrap();
    (script, fake)
}

fn session_command(home: &Path, script: &Path, fake: &Path) -> Command {
    let mut c = Command::new(tutor_bin());
    c.args(["session", "--script"])
        .arg(script)
        .args(["--stages", "code", "--fake-embedder", "--fake-llm"])
        .arg(fake)
        .env("TUTOR_HOME", home)
        .current_dir(common::repo());
    c
}

/// When the session's memory cannot be written (here its extraction fails:
/// the fake model has no reply), the session exits non-zero and says so,
/// and its raw files are on disk.
#[test]
fn a_session_whose_memory_was_not_written_exits_non_zero() {
    let home = scratch("memory-failure");
    let (script, fake) = ada_session(home.path(), "");
    let o = session_command(home.path(), &script, &fake)
        .output()
        .unwrap();
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(
        e.contains("not ingested into memory") && e.contains("raw files are in"),
        "{e}"
    );
    let report = common::last_json(&o);
    let dir = std::path::PathBuf::from(report["session_dir"].as_str().unwrap());
    assert!(dir.join("Summary.txt").is_file() && dir.join("Raw_Chat.txt").is_file());
}

/// Three `tutor memory ingest` runs on one home at the same moment: each
/// waits for the one before (the lock on the home), and every person's
/// graph facts and RAG chunks are there at the end. Without the lock each
/// wrote back the store it had read, and the last one won.
#[test]
fn concurrent_ingests_on_one_home_lose_nothing() {
    let home = scratch("concurrent");
    let sources = [
        "data/fixtures/memories",
        "data/fixtures/summaries",
        "data/dialogues/memories",
    ];
    let children: Vec<_> = sources
        .iter()
        .map(|src| {
            Command::new(tutor_bin())
                .args(["memory", "ingest", src, "--no-llm", "--fake-embedder"])
                .env("TUTOR_HOME", home.path())
                .current_dir(common::repo())
                .stdout(std::process::Stdio::piped())
                .stderr(std::process::Stdio::piped())
                .spawn()
                .unwrap()
        })
        .collect();
    // And a session beside them, which ingests Ada's session when it ends.
    let (script, fake) = ada_session(
        home.path(),
        concat!(
            "{\"current_sports\": [{\"name\": \"swimming\", \"frequency\": \"every Monday\"}], ",
            "\"past_sports\": [], \"hobbies\": [\"knitting\"], \"interests\": [], \"job\": [], ",
            "\"feedback\": [], \"emotions\": [], \"difficulties\": [], \"other\": []}\n"
        ),
    );
    let session = session_command(home.path(), &script, &fake)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    for c in children.into_iter().chain([session]) {
        let o = c.wait_with_output().unwrap();
        assert!(o.status.success(), "{}", stderr(&o));
    }
    let o = run(
        &[
            "graph",
            "query",
            "MATCH (p:Person)-[:PRACTISES]->(s:Sport) WHERE p.name = 'Ada' RETURN s.name AS sport",
            "--json",
        ],
        home.path(),
    );
    assert!(
        String::from_utf8_lossy(&o.stdout)
            .to_lowercase()
            .contains("swimming"),
        "Ada's sport is in the graph: {} {}",
        String::from_utf8_lossy(&o.stdout),
        stderr(&o)
    );
    let o = run(
        &[
            "graph",
            "query",
            "MATCH (p:Person) RETURN p.name AS name ORDER BY name",
            "--json",
        ],
        home.path(),
    );
    let rows: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let names: Vec<String> = rows
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["name"].as_str().unwrap().to_lowercase())
        .collect();
    for who in ["harriet", "declan", "ornella", "ettore", "giulia", "anna"] {
        assert!(names.iter().any(|n| n == who), "{who} is in {names:?}");
    }
    let chunks = std::fs::read_to_string(home.path().join("rag/chunks.json")).unwrap();
    for who in [
        "harriet", "declan", "ornella", "ettore", "giulia", "anna", "ada",
    ] {
        assert!(
            chunks.to_lowercase().contains(&format!("\"{who}\"")),
            "{who} has chunks"
        );
    }
}

/// A tmpfs mounted for one test, unmounted when dropped.
struct SmallDisk(std::path::PathBuf);

impl SmallDisk {
    /// `None` where mounting is not allowed (not root, no CAP_SYS_ADMIN).
    fn mount(at: &Path, kib: u32) -> Option<SmallDisk> {
        std::fs::create_dir_all(at).ok()?;
        let ok = Command::new("mount")
            .args(["-t", "tmpfs", "-o", &format!("size={kib}k"), "tmpfs"])
            .arg(at)
            .stderr(std::process::Stdio::null())
            .status()
            .is_ok_and(|s| s.success());
        ok.then(|| SmallDisk(at.to_path_buf()))
    }
}

impl Drop for SmallDisk {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.0).status();
    }
}

/// A disk that fills during the session: the step that could not write says
/// so (what and where), no temporary file is left, the session exits
/// non-zero, and its turns are on disk.
#[test]
fn a_full_disk_fails_the_session_loudly_and_leaves_no_temporary_files() {
    let dir = scratch("full-disk");
    let Some(disk) = SmallDisk::mount(&dir.path().join("disk"), 200) else {
        eprintln!("skipped: cannot mount a small tmpfs here (needs root)");
        return;
    };
    let home = disk.0.join("home");
    std::fs::create_dir_all(&home).unwrap();
    // Room for the session's raw files, not for its index.
    std::fs::write(disk.0.join("filler"), vec![0u8; 150 * 1024]).unwrap();
    let (script, fake) = ada_session(
        dir.path(),
        "{\"current_sports\": [], \"past_sports\": [], \"hobbies\": [], \"interests\": [], \"job\": [], \"feedback\": [], \"emotions\": [], \"difficulties\": [], \"other\": []}\n",
    );
    let o = session_command(&home, &script, &fake).output().unwrap();
    let e = stderr(&o);
    assert!(!o.status.success(), "{e}");
    assert!(e.contains("No space left on device"), "{e}");
    let mut temps = Vec::new();
    let mut stack = vec![home.clone()];
    while let Some(d) = stack.pop() {
        for f in std::fs::read_dir(&d).unwrap().flatten() {
            let p = f.path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "tmp") {
                temps.push(p);
            }
        }
    }
    assert!(temps.is_empty(), "temporary files left: {temps:?}");
    let chats: Vec<_> = std::fs::read_dir(home.join("memories/ada"))
        .unwrap()
        .flatten()
        .map(|s| std::fs::read_to_string(s.path().join("Raw_Chat.txt")).unwrap_or_default())
        .collect();
    assert!(
        chats
            .iter()
            .any(|c| c.contains("user: Hello, I am Ada Byron")),
        "{chats:?}"
    );
}
