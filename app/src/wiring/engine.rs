//! The engine as the commands use it: which model, which manager, which
//! runner. Every command, bench and the console build their session here.

use crate::wiring::home::Home;
use anyhow::{anyhow, Context, Result};
use clap::Args;
use std::path::{Path, PathBuf};
use tutor_engine::agent::prompts::Prompts;
use tutor_engine::agent::{Manager, ManagerConfig};
use tutor_engine::lang::Lang;
use tutor_engine::llm::LanguageModel;
use tutor_engine::memory::graph::backend::GraphTarget;
use tutor_engine::memory::graph::recall::GraphRecall;
use tutor_engine::memory::recall::{FirstOf, SummaryRecall};
use tutor_engine::session::{
    seed_memories, IngestTarget, Observer, Runner, SessionConfig, SessionReport,
};
use tutor_engine::testing::FakeLlm;
use tutor_engine::trainer::{PoseLibrary, TrainerConfig};
use tutor_engine::Script;
use tutor_models::fetch::manifest::Manifest;
use tutor_models::llama::{LlamaConfig, LlamaLm, PromptCache};

#[derive(Args, Clone)]
pub struct EngineArgs {
    /// A GGUF chat model [default: the manifest's default LLM in $TUTOR_HOME/models]
    #[arg(long, env = "TUTOR_MODEL")]
    pub model: Option<PathBuf>,
    /// A model id from the manifest instead of a path (e.g. smollm2-135m-instruct)
    #[arg(long, conflicts_with = "model")]
    pub model_id: Option<String>,
    /// CPU threads for the LLM
    #[arg(long, default_value_t = 2)]
    pub threads: u32,
    /// Context size in tokens (at most what the model was trained on)
    #[arg(long, default_value_t = 4096, value_parser = clap::value_parser!(u32).range(512..=131_072))]
    pub ctx: u32,
    /// Messages of history in the prompt
    #[arg(long, default_value_t = 10)]
    pub history: usize,
    /// Session language (en, it); detected from the first words when absent
    #[arg(long)]
    pub lang: Option<Lang>,
    /// Sampling temperature for utterances (0 = greedy)
    #[arg(long, default_value_t = 0.3)]
    pub temperature: f32,
    /// Who decides each turn's stage: `code` reads what the user wants and
    /// follows the stage rules (the model writes only answers to questions);
    /// `model` lets the LLM pick among the legal tools (the earlier design)
    #[arg(long, value_enum, default_value_t = Stages::Code)]
    pub stages: Stages,
    /// Use the scripted FAKE model: a JSON-lines file of replies. For tests only.
    #[arg(long, value_name = "REPLIES")]
    pub fake_llm: Option<PathBuf>,
    /// Prompt templates directory (en/ and it/) instead of the built-in ones
    #[arg(long)]
    pub prompts: Option<PathBuf>,
    /// Pose files directory instead of the built-in poses
    #[arg(long)]
    pub poses: Option<PathBuf>,
    /// Joint tolerance in degrees, in (0, 90]
    #[arg(long, default_value_t = 30.0, value_parser = tutor_engine::trainer::parse_tolerance_deg)]
    pub tolerance: f64,
    /// Seconds a pose must be held, in (0, 600]
    #[arg(long, default_value_t = 10.0, value_parser = seconds_flag)]
    pub hold: f64,
    /// Seconds before a pose counts as failed, in (0, 600]
    #[arg(long, default_value_t = 60.0, value_parser = seconds_flag)]
    pub time_limit: f64,
    /// Evaluate the next answer's prompt between turns, while the tutor
    /// speaks and the user answers [default: on for live sessions (typed,
    /// the microphone, the console), off for scripted replays]
    #[arg(long, value_enum, value_name = "on|off")]
    pub evaluate_ahead: Option<Toggle>,
    /// After the session, the model reads again the user's lines that the
    /// word lists filed nothing from, and places each clause in a summary
    /// field or none (a choice of one word: it never writes a fact)
    #[arg(long, value_enum, value_name = "on|off", default_value_t = Toggle::Off)]
    pub second_reader: Toggle,
    /// Sample the model's answer to a question only to the end of its first
    /// sentence, the only one the tutor says; off samples the whole answer
    /// first, as before (the reference in `tutor bench turn`)
    #[arg(long, value_enum, value_name = "on|off", default_value_t = Toggle::On)]
    pub answer_one_sentence: Toggle,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Toggle {
    On,
    Off,
}

impl EngineArgs {
    /// Whether to evaluate ahead: as asked, else only where the time
    /// between turns is a live user's.
    pub fn ahead(&self, live: bool) -> bool {
        match self.evaluate_ahead {
            Some(t) => t == Toggle::On,
            None => live,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Stages {
    Code,
    Model,
}

pub fn model_path(home: &Home, args: &EngineArgs) -> Result<PathBuf> {
    if let Some(p) = &args.model {
        return Ok(p.clone());
    }
    let m = Manifest::load(None)?;
    let entry = match &args.model_id {
        Some(id) => m
            .get(id)
            .ok_or_else(|| anyhow!("no model {id:?} in the manifest; see `tutor models list`"))?,
        None => m
            .default_llm()
            .ok_or_else(|| anyhow!("the manifest has no default LLM"))?,
    };
    let path = home.models().join(&entry.file);
    if !path.exists() {
        return Err(anyhow!(
            "model {} is not at {}; run `tutor models fetch`{}",
            entry.id,
            path.display(),
            if entry.sets.iter().any(|s| s == "default") {
                String::new()
            } else {
                format!(" --with {}", entry.sets[0])
            }
        ));
    }
    Ok(path)
}

pub fn load_llm(home: &Home, args: &EngineArgs) -> Result<Box<dyn LanguageModel>> {
    load_llm_with(home, args, PromptCache::Off)
}

/// The LLM for answering questions from memory: its long system prompts (the
/// graph schema) are kept evaluated in the home's prompt cache, so a new
/// `tutor ask` process loads them instead of evaluating them again.
/// With `cache` false, the same model without the files: the reference the
/// cache is measured against (`tutor ask --no-prompt-cache`), which evaluates
/// the same batches and so gives the same answers.
pub fn load_llm_for_questions(
    home: &Home,
    args: &EngineArgs,
    cache: bool,
) -> Result<Box<dyn LanguageModel>> {
    let mode = if cache {
        PromptCache::Dir(home.prompt_cache())
    } else {
        PromptCache::Apart
    };
    load_llm_with(home, args, mode)
}

fn load_llm_with(
    home: &Home,
    args: &EngineArgs,
    prompt_cache: PromptCache,
) -> Result<Box<dyn LanguageModel>> {
    if let Some(f) = &args.fake_llm {
        let text = std::fs::read_to_string(f)
            .with_context(|| format!("reading fake replies {}", f.display()))?;
        let replies = text
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty())
            .map(|(i, l)| {
                serde_json::from_str(l)
                    .with_context(|| format!("{}:{}: not JSON", f.display(), i + 1))
            })
            .collect::<Result<Vec<serde_json::Value>>>()?;
        eprintln!("note: using the scripted FAKE model from {}", f.display());
        return Ok(Box::new(FakeLlm::new(replies)));
    }
    let path = model_path(home, args)?;
    let cfg = LlamaConfig {
        threads: args.threads,
        context: args.ctx,
        prompt_cache,
        ..Default::default()
    };
    Ok(Box::new(LlamaLm::load(&path, cfg)?))
}

/// The interaction manager over the memory under `root` (graph recall, then
/// summaries on disk).
pub fn build_manager(
    args: &EngineArgs,
    root: &Path,
    llm: Box<dyn LanguageModel>,
    lang: Option<Lang>,
) -> Result<Manager> {
    let prompts = match &args.prompts {
        Some(d) => Prompts::load(d)?,
        None => Prompts::embedded(),
    };
    let poses = match &args.poses {
        Some(d) => PoseLibrary::load(d)?,
        None => PoseLibrary::embedded(),
    };
    let cfg = ManagerConfig {
        history: args.history,
        temperature: args.temperature,
        lang: args.lang.or(lang),
        stages: match args.stages {
            Stages::Code => tutor_engine::agent::StageDecider::Code,
            Stages::Model => tutor_engine::agent::StageDecider::Model,
        },
        answer_one_sentence: args.answer_one_sentence == Toggle::On,
        ..Default::default()
    };
    // The graph knows what was ingested; summaries on disk cover sessions
    // that were not (seeded memories, an ingest that failed).
    // On a lab's server the graph is the memory of every robot: a summary
    // on this robot's disk is not recalled beside it (a person forgotten on
    // another robot would come back from it).
    let target = GraphTarget::for_home(root)?;
    let mut sources: Vec<Box<dyn tutor_engine::memory::recall::MemoryRecall>> = Vec::new();
    let embedded = target.is_embedded();
    sources.push(Box::new(GraphRecall::new(target)));
    if embedded {
        sources.push(Box::new(SummaryRecall::new(&root.join("memories"))));
    }
    let recall = Box::new(FirstOf(sources));
    Ok(Manager::new(llm, prompts, poses, recall, cfg))
}

/// The longest hold or time limit a pose may have: ten minutes is longer than
/// any pose is held; beyond it a typo (`--hold 1e9`) would hang a session.
pub const MAX_POSE_SECONDS: f64 = 600.0;

/// A flag's number, finite and in (0, `max`]; `what` names it in the refusal.
pub fn positive_up_to(text: &str, what: &str, max: f64) -> Result<f64, String> {
    match text.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 && v <= max => Ok(v),
        _ => Err(format!("{text:?}: {what} in (0, {max}]")),
    }
}

fn seconds_flag(text: &str) -> Result<f64, String> {
    positive_up_to(text, "a number of seconds", MAX_POSE_SECONDS)
}

pub fn trainer_config(args: &EngineArgs) -> TrainerConfig {
    TrainerConfig {
        tolerance_deg: args.tolerance,
        hold_s: args.hold,
        time_limit_s: args.time_limit,
        ..Default::default()
    }
}

pub fn run_script(
    home: &Home,
    args: &EngineArgs,
    script_path: &Path,
    llm: Box<dyn LanguageModel>,
    ingest: Option<IngestTarget>,
    // The perception and the robot and voice a live session has.
    devices: Option<(
        &crate::wiring::senses::SenseArgs,
        &crate::wiring::body::BodyArgs,
    )>,
    emit: Observer<'_>,
) -> Result<SessionReport> {
    let script = Script::load(script_path)?;
    let senses = match devices {
        Some((a, _)) => crate::wiring::senses::for_script(home, a, &script, args.lang)?,
        None => Default::default(),
    };
    let runner = new_runner(
        home,
        args,
        llm,
        ingest,
        script.meta.lang,
        script.meta.memories.as_deref(),
        emit,
    )?;
    let runner = match devices {
        Some((_, b)) => crate::wiring::body::equip(home, b, runner)?,
        None => runner,
    };
    Ok(runner.with_senses(senses).run(&script)?)
}

pub fn new_runner<'a>(
    home: &Home,
    args: &EngineArgs,
    llm: Box<dyn LanguageModel>,
    ingest: Option<IngestTarget>,
    lang: Option<Lang>,
    seed: Option<&Path>,
    emit: Observer<'a>,
) -> Result<Runner<'a>> {
    let memories = home.memories();
    std::fs::create_dir_all(&memories)
        .with_context(|| format!("creating {}", memories.display()))?;
    if let Some(seed) = seed {
        for user in seed_memories(seed, &memories)? {
            eprintln!(
                "note: seeded earlier sessions of {user} from {}",
                seed.display()
            );
        }
    }
    let manager = build_manager(args, &home.root, llm, lang)?;
    let trainer = trainer_config(args);
    let runner = Runner::new(
        manager,
        SessionConfig {
            memories,
            trainer,
            summary_attempts: 3,
            second_reader: args.second_reader == Toggle::On,
        },
        emit,
    )?
    // A live session's caller turns it on (`EngineArgs::ahead(true)`).
    .evaluate_ahead(args.ahead(false));
    Ok(match ingest {
        Some(t) => runner.ingest_into(t),
        None => runner,
    })
}

/// The LLM with the sampler seeded from `--seed`, so generation is repeatable.
pub fn load_llm_seeded(
    home: &Home,
    args: &EngineArgs,
    seed: u64,
) -> Result<Box<dyn tutor_engine::llm::LanguageModel>> {
    if args.fake_llm.is_some() {
        return load_llm(home, args);
    }
    let path = model_path(home, args)?;
    let cfg = tutor_models::llama::LlamaConfig {
        threads: args.threads,
        context: args.ctx,
        seed: seed as u32,
        ..Default::default()
    };
    Ok(Box::new(tutor_models::llama::LlamaLm::load(&path, cfg)?))
}
