//! `tutor memory check`: damage named, repairs that keep copies.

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
    assert!(kept.join("rag/chunks.tmp").is_file() && kept.join("rag/vectors-999.f32").is_file());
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

/// A session's ingest killed between the graph's commit and the index's
/// leaves its folder queued: the missing index is crash residue the next
/// ingest finishes, not damage; with nothing queued it is damage.
#[test]
fn an_index_behind_a_queued_ingest_is_residue() {
    let d = tempfile::tempdir().unwrap();
    let home = d.path();
    home_with_ada(home);
    std::fs::remove_dir_all(home.join("rag")).unwrap();
    let r = check(home, false, None).unwrap();
    assert_eq!(r.unrepaired(), 1, "{:?}", r.findings);
    crate::memory::set_pending(home, Some(&home.join("memories/ada/s1"))).unwrap();
    let r = check(home, false, None).unwrap();
    let f = &r.findings[0];
    assert!(
        f.notice && f.problem.contains("ingest was cut off"),
        "{f:?}"
    );
    assert_eq!(r.unrepaired(), 0, "{:?}", r.findings);
}
