//! `tutor eval dialogues`: every annotated dialogue of a corpus
//! (`data/dialogues/dev` by default) through the whole runner on the chosen
//! model, each in a home of its own; the stage of every turn against its
//! annotation, every utterance through the stage checks, the `Summary.txt`
//! fields against the facts the user stated, and the latency.
//! `OUT/dialogues.md` and `OUT/dialogues.json`.

use crate::wiring::engine::{load_llm, run_script, EngineArgs};
use crate::wiring::home::Home;
use anyhow::{Context, Result};
use clap::Args;
use std::path::{Path, PathBuf};
use tutor_engine::agent::facts::Slot;
use tutor_engine::eval::dialogues::{self, DialogueReport, TurnRecord};
use tutor_engine::trainer::PoseLibrary;
use tutor_engine::Script;
use tutor_engine::{Lang, SessionEvent, Tool, ToolCall};

#[derive(Args)]
pub struct DialoguesArgs {
    /// Folder of annotated dialogues (JSON-lines scripts with `expect`,
    /// `intent` and `meta.facts`)
    #[arg(long, default_value = "data/dialogues/dev")]
    pub corpus: PathBuf,
    /// Output folder [default: $TUTOR_HOME/eval/dialogues]
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Only the first N dialogues
    #[arg(long)]
    pub limit: Option<usize>,
    /// Utterances judged by a local model against the written rubric
    /// (prompts/eval/utterance_judge.md), spread evenly over the corpus; 0: none
    #[arg(long, default_value_t = 20)]
    pub judge_sample: usize,
    /// The judge by manifest id [default: the session's model]
    #[arg(long)]
    pub judge_model_id: Option<String>,
    #[command(flatten)]
    pub engine: EngineArgs,
}

fn corpus(dir: &Path) -> Result<Vec<PathBuf>> {
    let v = tutor_engine::eval::replay::corpus(dir)
        .with_context(|| format!("reading the corpus {}", dir.display()))?;
    if v.is_empty() {
        anyhow::bail!("{} holds no .jsonl dialogues", dir.display());
    }
    Ok(v)
}

pub fn run(home: &Home, args: DialoguesArgs) -> Result<()> {
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| home.root.join("eval/dialogues"));
    let poses = PoseLibrary::embedded();
    let mut report = DialogueReport::default();
    let mut all_turns: Vec<(String, TurnRecord)> = Vec::new();
    let mut files = corpus(&args.corpus)?;
    if let Some(n) = args.limit {
        files.truncate(n);
    }
    // One model for the whole corpus: each session gets a handle to it.
    let llm = tutor_engine::shared::Shared::new(load_llm(home, &args.engine)?);
    for path in &files {
        let name = path
            .file_stem()
            .map(|s| s.to_string_lossy().to_string())
            .unwrap_or_default();
        let script = Script::load(path)?;
        // A home per dialogue: a returning user's past comes only from the
        // dialogue's own memories, and no dialogue sees another's.
        let root = out.join("homes").join(&name);
        if root.exists() {
            std::fs::remove_dir_all(&root)
                .with_context(|| format!("removing {}", root.display()))?;
        }
        std::fs::create_dir_all(&root)?;
        std::os::unix::fs::symlink(home.models(), root.join("models"))
            .with_context(|| format!("linking the models into {}", root.display()))?;
        let eval_home = Home { root: root.clone() };
        let mut events: Vec<SessionEvent> = Vec::new();
        let mut emit = |ev: &SessionEvent| events.push(ev.clone());
        let r = run_script(
            &eval_home,
            &args.engine,
            path,
            Box::new(llm.clone()),
            None,
            None,
            &mut emit,
        )?;
        let lang = script.meta.lang.unwrap_or(Lang::En);
        let mut turns = Vec::new();
        for ev in &events {
            let SessionEvent::Turn {
                line,
                user,
                stage,
                tool,
                intent,
                expected,
                utterance,
                latency_ms,
                first_sentence_ms,
                working_memory,
                ..
            } = ev
            else {
                continue;
            };
            let wm = working_memory;
            let display = |p: &str| {
                poses
                    .get(p)
                    .map(|s| s.display.get(lang).to_string())
                    .unwrap_or_else(|_| p.to_string())
            };
            let (pose, level) = match tool {
                ToolCall::ShowPose { pose } => (Some(display(pose)), None),
                ToolCall::Plan { level } => (
                    poses
                        .level(*level)
                        .first()
                        .map(|p| p.display.get(lang).to_string()),
                    Some(*level),
                ),
                _ => (None, None),
            };
            let slot = match (stage, wm.get("asked").and_then(|a| a.as_str())) {
                (Tool::Profile, Some("sports")) => Some(Slot::Sports),
                (Tool::Profile, Some("yoga")) => Some(Slot::Yoga),
                _ => None,
            };
            turns.push(TurnRecord {
                expected: *expected,
                expected_intent: script.intents.get(line).copied(),
                stage: *stage,
                intent: *intent,
                user: user.clone(),
                say: utterance.clone(),
                lang,
                user_name: wm
                    .get("user_name")
                    .and_then(|n| n.as_str())
                    .map(String::from),
                known_user: wm
                    .get("known_user")
                    .and_then(|k| k.as_bool())
                    .unwrap_or(false),
                pose,
                level,
                slot,
                latency_ms: *latency_ms,
                first_sentence_ms: first_sentence_ms.unwrap_or(*latency_ms),
            });
        }
        report.add_turns(&name, &turns);
        all_turns.extend(turns.iter().map(|t| (name.clone(), t.clone())));
        if let Some(stated) = &script.meta.facts {
            let summary = std::fs::read_to_string(
                Path::new(&r.session_dir).join(tutor_engine::memory::dataset::SUMMARY),
            )
            .unwrap_or_default();
            report.add_summary(
                stated,
                &tutor_engine::memory::dataset::summary::fields(&summary),
            );
        }
        eprintln!(
            "{name}: {}/{} stages",
            turns
                .iter()
                .filter(|t| t.expected.is_some_and(|e| e == t.stage))
                .count(),
            turns.iter().filter(|t| t.expected.is_some()).count()
        );
    }
    if args.judge_sample > 0 && !all_turns.is_empty() {
        let mut e = args.engine.clone();
        if args.judge_model_id.is_some() {
            e.model_id = args.judge_model_id.clone();
            e.model = None;
        }
        let mut judge = load_llm(home, &e)?;
        report.judge_model = Some(judge.info().name);
        let step = (all_turns.len() / args.judge_sample).max(1);
        for (name, t) in all_turns.iter().step_by(step).take(args.judge_sample) {
            let pass = dialogues::judge(judge.as_mut(), t.stage, &t.user, &t.say, t.lang)?;
            report.judged.push(dialogues::Judged {
                dialogue: name.clone(),
                stage: t.stage,
                user: t.user.clone(),
                say: t.say.clone(),
                pass,
            });
        }
    }
    let title = format!(
        "Dialogues: {} ({})",
        args.corpus.display(),
        match args.engine.stages {
            crate::wiring::engine::Stages::Code => "stages by code",
            crate::wiring::engine::Stages::Model => "stages by the model",
        }
    );
    let md = dialogues::markdown(&report, &title);
    tutor_engine::util::write_atomic(&out.join("dialogues.md"), md.as_bytes())?;
    let json = serde_json::to_vec_pretty(&report)?;
    tutor_engine::util::write_atomic(&out.join("dialogues.json"), &json)?;
    println!("{md}");
    Ok(())
}
