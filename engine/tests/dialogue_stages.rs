//! The stage decisions on the annotated dialogue corpus, through the manager
//! with code-decided stages. The stages no longer depend on the model (it
//! writes chat answers only), so a fake model that answers every question
//! with the same words measures them exactly; `tutor eval dialogues` runs the
//! same corpus through the whole runner on the real model.

use std::path::{Path, PathBuf};
use tutor_engine::agent::intent::Intent;
use tutor_engine::agent::prompts::Prompts;
use tutor_engine::agent::{Effect, Manager, ManagerConfig, StageDecider};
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

/// (right, annotated, misses) over one split.
fn replay(split: &str) -> (usize, usize, Vec<String>) {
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
    }
    (right, total, misses)
}

#[test]
fn development_dialogues_get_their_stages() {
    let (right, total, misses) = replay("dev");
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

/// Measured, never tuned on: the figure goes in the README.
#[test]
#[ignore = "the held-out split is for measuring: run with --ignored"]
fn held_out_dialogues_measured() {
    let (right, total, misses) = replay("held");
    for m in &misses {
        eprintln!("{m}");
    }
    eprintln!("held: {right}/{total} = {:.3}", right as f64 / total as f64);
}
