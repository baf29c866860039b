//! The after-session reader measured on the dialogue corpus: each dialogue
//! replayed twice in the same run, the word lists alone and the lists with
//! the real model reading again what they left, both scored against
//! `meta.facts`. A measurement, not a test (minutes per split on two
//! cores): `cargo test -p tutor-e2e --test dialogue_reader -- --ignored
//! --nocapture`; `TUTOR_READER_MODEL` names the GGUF file in the models
//! folder (default the 0.5B). Held-out dialogues print only totals.

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;
use tutor_engine::eval::dialogues::{field_misses, DialogueReport, FACT_FIELDS};
use tutor_engine::eval::replay::replay;
use tutor_engine::llm::LanguageModel;
use tutor_models::llama::{LlamaConfig, LlamaLm};

fn corpus(split: &str) -> Vec<PathBuf> {
    tutor_engine::eval::replay::corpus(&common::repo().join("data/dialogues").join(split)).unwrap()
}

fn line(label: &str, r: &DialogueReport) {
    eprintln!(
        "  {label}: recall {:.3}, precision {:.3}",
        r.field_recall(),
        r.field_precision()
    );
    for (field, s) in &r.fields {
        eprintln!(
            "    {field}: recall {}/{}, precision {}/{}",
            s.found, s.stated, s.supported, s.written
        );
    }
}

fn measure(split: &str, llm: &mut LlamaLm, show: bool) {
    let (mut lists, mut read) = (DialogueReport::default(), DialogueReport::default());
    let mut ms = Vec::new();
    let mut asked = 0;
    let (mut right, mut total) = (0, 0);
    for path in corpus(split) {
        let plain = replay(&path, None).unwrap();
        right += plain.right;
        total += plain.total;
        let t = Instant::now();
        let again = replay(&path, Some(&mut *llm as &mut dyn LanguageModel)).unwrap();
        ms.push(t.elapsed().as_secs_f64() * 1000.0);
        let Some(stated) = &plain.stated else {
            continue;
        };
        lists.add_summary(stated, &plain.written);
        read.add_summary(stated, &again.written);
        let rr = again.reread.as_ref().expect("a reader was given");
        asked += rr.candidates;
        if show {
            report_changes(&path, stated, &plain.written, &again.written);
        }
    }
    let (p50, p95) = tutor_engine::eval::dialogues::percentiles(&ms);
    eprintln!(
        "{split}: stages {right}/{total}; {asked} clauses asked; reader per dialogue median {p50:.0} ms, p95 {p95:.0} ms"
    );
    line("lists", &lists);
    line("lists + reader", &read);
}

/// Development dialogues only: what the reader changed, field by field.
fn report_changes(
    path: &Path,
    stated: &BTreeMap<String, Vec<String>>,
    before: &BTreeMap<String, String>,
    after: &BTreeMap<String, String>,
) {
    let name = path.file_name().unwrap().to_string_lossy();
    for field in FACT_FIELDS {
        let (b, a) = (
            before.get(field).cloned().unwrap_or_default(),
            after.get(field).cloned().unwrap_or_default(),
        );
        if a == b {
            continue;
        }
        let facts = stated.get(field).cloned().unwrap_or_default();
        let (missed, unsupported) = field_misses(&facts, &a);
        eprintln!(
            "{name}: {field}: {b:?} -> {a:?}; still missed {missed:?}, unsupported {unsupported:?}"
        );
    }
}

#[test]
#[ignore = "a measurement with the real model: run with --ignored --nocapture"]
fn the_reader_beside_the_lists() {
    let _guard = common::real_model_lock();
    let file = std::env::var("TUTOR_READER_MODEL")
        .unwrap_or_else(|_| "qwen2.5-coder-0.5b-instruct-q4_k_m.gguf".into());
    let mut llm = LlamaLm::load(&common::model(&file), LlamaConfig::default()).unwrap();
    let splits = std::env::var("TUTOR_READER_SPLITS").unwrap_or_else(|_| "dev,held".into());
    for split in splits.split(',') {
        measure(split, &mut llm, split == "dev");
    }
}
