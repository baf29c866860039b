//! An annotated dialogue replayed through the manager alone, with stages by
//! code: every stage and every summary field the lists file are exactly what
//! the whole runner decides, in milliseconds, because the model writes only
//! chat answers. Those answers come from a FAKE model that says one fixed
//! sentence (named as such in the report); the words are measured by
//! `tutor eval dialogues` on the real model. A real model can be given as
//! the after-session reader ([`crate::agent::facts::reader`]), the one step
//! here whose result depends on a model.

use crate::agent::facts::reader::ReadReport;
use crate::agent::intent::Intent;
use crate::agent::prompts::Prompts;
use crate::agent::summary::fields_from_facts;
use crate::agent::{Effect, Manager, ManagerConfig, StageDecider};
use crate::llm::{LanguageModel, LlmError};
use crate::memory::recall::{MemoryRecall, SummaryRecall};
use crate::session::script::{Event, FrameSource, Script, ScriptError};
use crate::testing::llm::FakeLlm;
use crate::testing::recall::FakeRecall;
use crate::trainer::{PoseLibrary, PoseOutcome};
use std::collections::BTreeMap;
use std::path::Path;

/// What the fake says for every chat answer.
pub const FAKE_CHAT: &str = "Yoga is good for you.";

/// One dialogue's replay.
#[derive(Debug, Default)]
pub struct Replayed {
    pub right: usize,
    pub total: usize,
    /// One line per wrong turn: where, what was said, expected and got.
    pub misses: Vec<String>,
    /// `meta.facts`, when the dialogue states them.
    pub stated: Option<BTreeMap<String, Vec<String>>>,
    /// The summary fields, field key → value.
    pub written: BTreeMap<String, String>,
    /// The after-session reader's work, when one was given.
    pub reread: Option<ReadReport>,
}

#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    #[error(transparent)]
    Script(#[from] ScriptError),
    #[error("the after-session reader: {0}")]
    Reader(#[from] LlmError),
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

/// The dialogues of a corpus folder (`*.jsonl`), sorted.
pub fn corpus(dir: &Path) -> std::io::Result<Vec<std::path::PathBuf>> {
    let mut v: Vec<std::path::PathBuf> = std::fs::read_dir(dir)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "jsonl"))
        .collect();
    v.sort();
    Ok(v)
}

/// Replay `path`; with `reader`, read the user's lines again after the
/// session before the fields are taken.
pub fn replay(
    path: &Path,
    reader: Option<&mut dyn LanguageModel>,
) -> Result<Replayed, ReplayError> {
    let script = Script::load(path)?;
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().to_string())
        .unwrap_or_default();
    let recall: Box<dyn MemoryRecall> = match &script.meta.memories {
        Some(m) => Box::new(SummaryRecall::new(m)),
        // Nobody known: a new user's dialogue has no past.
        None => Box::new(FakeRecall::default()),
    };
    let cfg = ManagerConfig {
        lang: script.meta.lang,
        stages: StageDecider::Code,
        ..Default::default()
    };
    let llm = FakeLlm::new((0..400).map(|_| serde_json::json!(FAKE_CHAT)));
    let mut m = Manager::new(
        Box::new(llm),
        Prompts::embedded(),
        PoseLibrary::embedded(),
        recall,
        cfg,
    );
    let mut out = Replayed {
        stated: script.meta.facts.clone(),
        ..Default::default()
    };
    let mut pose: Option<String> = None;
    // Every turn with what the tutor made of it, for reading one dialogue.
    let trace = std::env::var_os("TUTOR_REPLAY_TRACE").is_some();
    for sl in &script.events {
        match &sl.event {
            Event::Face { name: Some(n) } => {
                // A face the recall cannot place is a new user: nothing to load.
                let _ = m.face_seen(n);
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
                        out.total += expect.is_some() as usize;
                        out.misses.push(format!(
                            "{name}:{}: {text:?} after the session closed",
                            sl.line
                        ));
                        continue;
                    }
                };
                if let Effect::StartPose(spec) = &r.effect {
                    pose = Some(spec.name.clone());
                }
                if trace {
                    eprintln!(
                        "{name}:{} [{}] {text:?} -> {} {:?}",
                        sl.line,
                        r.intent,
                        r.reply.call.tool(),
                        r.reply.say
                    );
                }
                if let Some(e) = expect {
                    out.total += 1;
                    if *e == r.reply.call.tool() {
                        out.right += 1;
                    } else {
                        out.misses.push(format!(
                            "{name}:{}: {text:?} expected {e} got {} (intent {}, annotated {:?}) say {:?}",
                            sl.line,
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
                        m.pose_finished(&outcome(&p, spec.seconds < 60.0));
                        pose = None;
                    }
                }
            }
            _ => {}
        }
    }
    if let Some(llm) = reader {
        out.reread = Some(m.read_again(Some(llm))?);
    }
    out.written = fields_from_facts(&m.wm).into_iter().collect();
    if trace {
        eprintln!("{name}: facts {:?}", m.wm.facts);
    }
    Ok(out)
}
