//! The stage decisions on the annotated dialogue corpus, through the manager
//! with code-decided stages ([`tutor_engine::eval::replay`]). The stages no
//! longer depend on the model (it writes chat answers only), so a fake model
//! that answers every question with the same words measures them exactly;
//! `tutor eval dialogues` runs the same corpus through the whole runner on
//! the real model.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use tutor_engine::eval::dialogues::{field_misses, score_field, DialogueReport, FACT_FIELDS};
use tutor_engine::eval::replay::replay as replay_one;

fn corpus(split: &str) -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../data/dialogues")
        .join(split);
    tutor_engine::eval::replay::corpus(&dir).unwrap()
}

/// What one split's replay measured.
struct Replay {
    right: usize,
    total: usize,
    misses: Vec<String>,
    /// Summary fields (from the facts code filed) against `meta.facts`.
    summaries: DialogueReport,
    /// Stated facts not found and written items not stated, per dialogue.
    fact_misses: Vec<String>,
}

fn replay(split: &str) -> Replay {
    let mut summaries = DialogueReport::default();
    let mut fact_misses = Vec::new();
    let mut right = 0;
    let mut total = 0;
    let mut misses = Vec::new();
    for path in corpus(split) {
        let r = replay_one(&path, None).unwrap();
        right += r.right;
        total += r.total;
        misses.extend(r.misses);
        if let Some(stated) = &r.stated {
            summaries.add_summary(stated, &r.written);
            let name = path.file_name().unwrap().to_string_lossy().to_string();
            for field in FACT_FIELDS {
                let facts = stated.get(field).cloned().unwrap_or_default();
                let value = r.written.get(field).cloned().unwrap_or_default();
                let s = score_field(&facts, &value);
                if s.found < s.stated || s.supported < s.written {
                    let (missed, unsupported) = field_misses(&facts, &value);
                    fact_misses.push(format!(
                        "{name}: {field}: missed {missed:?} unsupported {unsupported:?} (written {value:?})"
                    ));
                }
            }
        }
    }
    Replay {
        right,
        total,
        misses,
        summaries,
        fact_misses,
    }
}

/// A dialogue written in a test, replayed; the misses are printed.
fn replay_written(name: &str, dialogue: &str) -> tutor_engine::eval::replay::Replayed {
    let dir = tutor_engine::testing::Scratch::new(name);
    let path = dir.join(format!("{name}.jsonl"));
    std::fs::write(&path, dialogue).unwrap();
    let r = replay_one(&path, None).unwrap();
    for m in &r.misses {
        eprintln!("{m}");
    }
    r
}

#[test]
fn development_dialogues_get_their_stages() {
    let Replay {
        right,
        total,
        misses,
        ..
    } = replay("dev");
    for m in &misses {
        eprintln!("{m}");
    }
    let acc = right as f64 / total as f64;
    eprintln!("dev: {right}/{total} = {acc:.3}");
    assert!(
        total >= 300,
        "the development corpus has {total} annotated turns"
    );
    assert!(acc >= 0.97, "stage accuracy {acc:.3} on dev");
}

/// The summary's fields come from the facts code filed as the user spoke;
/// on the development corpus they must hold what the users said and nothing
/// else.
#[test]
fn development_summaries_hold_what_was_said() {
    let r = replay("dev");
    for m in &r.fact_misses {
        eprintln!("{m}");
    }
    let (recall, precision) = (r.summaries.field_recall(), r.summaries.field_precision());
    eprintln!("dev summaries: recall {recall:.3}, precision {precision:.3}");
    for (field, s) in &r.summaries.fields {
        eprintln!(
            "  {field}: recall {}/{}, precision {}/{}",
            s.found, s.stated, s.supported, s.written
        );
    }
    // The issue's bar is 0.95 on unseen dialogues; this guards what the
    // rules reach on the corpus they were written against: 0.903 / 0.885
    // on the 183 dialogues after batch 12 (0.591 / 0.691 before its
    // rules, 0.939 / 0.887 after); 0.891 / 0.878
    // on the 147 dialogues of 2026-12-25 (batches 8 and 9 joined after
    // their measurements: 0.624 / 0.800 and 0.693 / 0.779 before their
    // rules); 0.896 / 0.880 on the 123 dialogues of 2026-12-22 (fresh batches 5-7 joined after
    // their one measurement); 0.898 / 0.862 on the 87 dialogues (the 12 of the fourth batch scored 0.700 / 0.662
    // before the rules met them, 0.814 / 0.805 after; 0.910 / 0.866 on the
    // 75 before them, whose third batch went 0.682 / 0.667 → 0.848 / 0.800).
    assert!(recall >= 0.89, "summary field recall {recall:.3} on dev");
    assert!(
        precision >= 0.85,
        "summary field precision {precision:.3} on dev"
    );
}

/// Measured, never tuned on: the figures go in the README.
#[test]
#[ignore = "the held-out split is for measuring: run with --ignored"]
fn held_out_dialogues_measured() {
    // `TUTOR_SPLIT=fresh` measures a new batch the same way before it is read.
    let split = std::env::var("TUTOR_SPLIT").unwrap_or_else(|_| "held".into());
    let r = replay(&split);
    // Not the turns that were missed: reading them would tune the rules to
    // the split. The count of misses per expected stage is enough to see
    // where the figure comes from.
    let mut per_stage: BTreeMap<String, usize> = BTreeMap::new();
    for m in &r.misses {
        let stage = m
            .split(" expected ")
            .nth(1)
            .and_then(|t| t.split_whitespace().next())
            .unwrap_or("closed");
        *per_stage.entry(stage.to_string()).or_default() += 1;
    }
    eprintln!("held misses by expected stage: {per_stage:?}");
    // Only the figures per field: what was missed is not read, so the
    // split stays unseen by the rules.
    for (field, s) in &r.summaries.fields {
        eprintln!(
            "  {field}: recall {}/{}, precision {}/{}",
            s.found, s.stated, s.supported, s.written
        );
    }
    eprintln!(
        "{split}: stages {}/{} = {:.3}; summaries recall {:.3}, precision {:.3}",
        r.right,
        r.total,
        r.right as f64 / r.total as f64,
        r.summaries.field_recall(),
        r.summaries.field_precision()
    );
}

/// No cascade from a plan given a turn early: a profile answer after the
/// plan and before the first pose ("stretching" read as the yoga answer,
/// then "never done yoga") gives the plan again with it, and the next
/// go-ahead starts the first pose.
/// Without the rule the answer started the pose and every turn after it
/// ran one stage ahead (five misses in one dev dialogue).
#[test]
fn a_late_profile_answer_gives_the_plan_again_not_a_pose() {
    let r = replay_written(
        "late-answer",
        r#"{"meta": {"title": "late yoga answer", "lang": "en", "facts": {"name": "Rosa", "current_sports": ["tennis twice a week"], "yoga_experience": ["never"]}}}
{"face": null}
{"say": "Hi, I'm Rosa.", "expect": "identify"}
{"say": "I play tennis twice a week.", "expect": "profile"}
{"say": "I do some stretching after tennis", "expect": "plan"}
{"say": "But no, I have never done yoga.", "expect": "plan"}
{"say": "Alright, let's go.", "expect": "show_pose"}
"#,
    );
    assert!(r.misses.is_empty(), "{:?}", r.misses);
    assert!(
        r.written
            .get("yoga_experience")
            .is_some_and(|v| v.to_lowercase().contains("never")),
        "{:?}",
        r.written
    );
}

/// No cascade from a stop that was not meant: asked for feedback after it,
/// the user asks to go on, and the training takes up the next pose instead
/// of closing (before the rule the tutor said goodbye and every later turn
/// found the session closed); a plain "ok" there still answers the question.
#[test]
fn a_go_on_after_an_early_stop_takes_the_training_up_again() {
    let r = replay_written(
        "go-on",
        r#"{"meta": {"title": "go on after a stop", "lang": "en", "facts": {"name": "Rosa"}}}
{"face": null}
{"say": "Hi, I'm Rosa.", "expect": "identify"}
{"say": "I play tennis twice a week.", "expect": "profile"}
{"say": "Never done yoga.", "expect": "plan"}
{"say": "Alright, let's go.", "expect": "show_pose"}
{"frames": {"synth": {"seconds": 12, "fps": 2, "seed": 1}}}
{"say": "I'm done, let's stop.", "expect": "feedback"}
{"say": "No wait, sorry, carry on with the next one.", "expect": "show_pose"}
{"frames": {"synth": {"seconds": 12, "fps": 2, "seed": 2}}}
{"say": "Next.", "expect": "show_pose"}
{"frames": {"synth": {"seconds": 12, "fps": 2, "seed": 3}}}
{"say": "That was good.", "expect": "feedback"}
{"say": "Ok.", "expect": "goodbye"}
"#,
    );
    assert!(r.misses.is_empty(), "{:?}", r.misses);
}

/// No cascade from the question a chat answer asks on its way back: the
/// answer to it is filed under that slot though no word list knows its
/// sport ("hurling"), and before training a "skip" that tells ("the last
/// drill I always skip") is an answer. Without the first rule the sports
/// question came again and every later turn ran one stage behind.
#[test]
fn the_question_a_chat_asks_on_its_way_back_is_answered() {
    let r = replay_written(
        "chat-asks",
        r#"{"meta": {"title": "chat asks the slot", "lang": "en", "facts": {"name": "Dan"}}}
{"face": null}
{"say": "Dan.", "expect": "identify"}
{"say": "are you filming me", "expect": "chat"}
{"say": "hurling on sundays, the last drill I always skip", "expect": "profile"}
{"say": "nope", "expect": "plan"}
{"say": "go on then", "expect": "show_pose"}
"#,
    );
    assert!(r.misses.is_empty(), "{:?}", r.misses);
}
