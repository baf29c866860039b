//! The stage decisions on the annotated dialogue corpus, through the manager
//! with code-decided stages. The stages no longer depend on the model (it
//! writes chat answers only), so a fake model that answers every question
//! with the same words measures them exactly; `tutor eval dialogues` runs the
//! same corpus through the whole runner on the real model.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use tutor_engine::agent::intent::Intent;
use tutor_engine::agent::prompts::Prompts;
use tutor_engine::agent::summary::fields_from_facts;
use tutor_engine::agent::{Effect, Manager, ManagerConfig, StageDecider};
use tutor_engine::eval::dialogues::{field_misses, score_field, DialogueReport, FACT_FIELDS};
use tutor_engine::memory::recall::{MemoryRecall, SummaryRecall};
use tutor_engine::session::script::{Event, FrameSource, Script};
use tutor_engine::testing::llm::FakeLlm;
use tutor_engine::trainer::{PoseLibrary, PoseOutcome};

fn corpus(split: &str) -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../data/dialogues")
        .join(split);
    let mut v: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "jsonl"))
        .collect();
    v.sort();
    v
}

struct Empty;
impl MemoryRecall for Empty {
    fn recall(
        &self,
        _: &str,
    ) -> Result<
        Option<tutor_engine::memory::recall::Recollection>,
        tutor_engine::memory::recall::RecallError,
    > {
        Ok(None)
    }
}

fn outcome(pose: &str, success: bool) -> PoseOutcome {
    PoseOutcome {
        pose: pose.to_string(),
        success,
        mean_errors: [None; 9],
        time_to_success_s: None,
        held_s: 0.0,
        frames: 0,
    }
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
        let script = Script::load(&path).unwrap();
        let recall: Box<dyn MemoryRecall> = match &script.meta.memories {
            Some(m) => Box::new(SummaryRecall::new(m)),
            None => Box::new(Empty),
        };
        let cfg = ManagerConfig {
            lang: script.meta.lang,
            stages: StageDecider::Code,
            ..Default::default()
        };
        let llm = FakeLlm::new((0..200).map(|_| serde_json::json!("Yoga is good for you.")));
        let mut m = Manager::new(
            Box::new(llm),
            Prompts::embedded(),
            PoseLibrary::embedded(),
            recall,
            cfg,
        );
        let mut pose: Option<String> = None;
        for sl in &script.events {
            match &sl.event {
                Event::Face { name: Some(n) } => {
                    m.face_seen(n).unwrap();
                }
                Event::Say { text, expect } => {
                    let mut intent = m.classify(text);
                    if let Some(p) = pose.clone() {
                        if matches!(intent, Intent::Stop | Intent::Skip | Intent::Ready) {
                            m.pose_finished(&outcome(&p, false));
                            pose = None;
                            if intent != Intent::Stop {
                                intent = Intent::Ready;
                            }
                        }
                    }
                    let r = match m.user_turn_as(text, intent, &mut |_| {}) {
                        Ok(r) => r,
                        Err(_) => {
                            // Closed early: every turn left counts as wrong.
                            total += expect.is_some() as usize;
                            misses.push(format!(
                                "{}:{}: {text:?} after the session closed",
                                path.file_name().unwrap().to_string_lossy(),
                                sl.line
                            ));
                            continue;
                        }
                    };
                    if let Effect::StartPose(spec) = &r.effect {
                        pose = Some(spec.name.clone());
                    }
                    if let Some(e) = expect {
                        total += 1;
                        if *e == r.reply.call.tool() {
                            right += 1;
                        } else {
                            misses.push(format!(
                                "{}:{}: {:?} expected {e} got {} (intent {}, annotated {:?}) say {:?}",
                                path.file_name().unwrap().to_string_lossy(),
                                sl.line,
                                text,
                                r.reply.call.tool(),
                                r.intent,
                                script.intents.get(&sl.line).map(|i| i.name()),
                                r.reply.say
                            ));
                        }
                    }
                }
                Event::Frames(FrameSource::Synth(spec)) => {
                    if let Some(p) = pose.clone() {
                        if spec.seconds >= 10.0 {
                            let held = spec.seconds < 60.0;
                            m.pose_finished(&outcome(&p, held));
                            pose = None;
                        }
                    }
                }
                _ => {}
            }
        }
        if let Some(stated) = &script.meta.facts {
            let written: BTreeMap<String, String> = fields_from_facts(&m.wm).into_iter().collect();
            summaries.add_summary(stated, &written);
            let name = path.file_name().unwrap().to_string_lossy().to_string();
            for field in FACT_FIELDS {
                let facts = stated.get(field).cloned().unwrap_or_default();
                let value = written.get(field).cloned().unwrap_or_default();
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
    // The bar is 0.95 on unseen dialogues; this guards what the
    // rules reach on the corpus they were written against: 0.915 / 0.882 on
    // the 63 dialogues (0.879 / 0.860 when the last 10 were added, before
    // the rules met them; 0.928 / 0.905 on the 53 before those).
    assert!(recall >= 0.90, "summary field recall {recall:.3} on dev");
    assert!(
        precision >= 0.87,
        "summary field precision {precision:.3} on dev"
    );
}

/// Measured, never tuned on: the figures go in the README.
#[test]
#[ignore = "the held-out split is for measuring: run with --ignored"]
fn held_out_dialogues_measured() {
    let r = replay("held");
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
        "held: stages {}/{} = {:.3}; summaries recall {:.3}, precision {:.3}",
        r.right,
        r.total,
        r.right as f64 / r.total as f64,
        r.summaries.field_recall(),
        r.summaries.field_precision()
    );
}
