//! `tutor memory ingest`: feeding long-term memory (the knowledge graph and
//! the RAG index under $TUTOR_HOME).

use crate::wiring::embed::{load_embedder, EmbedArgs};
use crate::wiring::engine::{load_llm, EngineArgs};
use crate::wiring::home::Home;
use anyhow::{anyhow, Result};
use clap::Subcommand;
use std::path::PathBuf;
use tutor_engine::memory::graph::extract::LlmExtractor;
use tutor_engine::memory::graph::ingest::{Extractor, NoExtractor, Outcome};
use tutor_engine::memory::lock::HomeLock;
use tutor_engine::memory::Memory;
use tutor_engine::trainer::PoseLibrary;

/// The extractor's model, loaded at the first summary that needs it: the
/// paper's summaries and unchanged sessions are read without it, so a lab's
/// folder of them ingests in seconds, not after a model load.
struct LazyLlm<'h> {
    load: Box<dyn FnMut() -> Result<Box<dyn tutor_engine::llm::LanguageModel>> + 'h>,
    llm: Option<Box<dyn tutor_engine::llm::LanguageModel>>,
    /// Why the model could not be loaded: said for every session that needs
    /// it, and not tried again.
    failed: Option<String>,
}

impl Extractor for LazyLlm<'_> {
    fn extract(
        &mut self,
        doc: &tutor_engine::memory::graph::sources::SessionDoc,
    ) -> Result<
        Vec<tutor_engine::memory::graph::ingest::Fact>,
        tutor_engine::memory::graph::ingest::ExtractError,
    > {
        let unloaded =
            |message: &str| tutor_engine::memory::graph::ingest::ExtractError::Malformed {
                field: "(model)".into(),
                message: format!("the extraction model could not be loaded: {message}"),
            };
        if let Some(why) = &self.failed {
            return Err(unloaded(why));
        }
        if self.llm.is_none() {
            match (self.load)() {
                Ok(llm) => self.llm = Some(llm),
                Err(e) => {
                    let why = format!("{e:#}");
                    self.failed = Some(why.clone());
                    return Err(unloaded(&why));
                }
            }
        }
        let llm = self.llm.as_mut().expect("just loaded");
        LlmExtractor { llm: llm.as_mut() }.extract(doc)
    }
}

#[derive(Subcommand)]
pub enum MemoryCommand {
    /// Build or update the knowledge graph and the RAG index from memory dataset
    /// folders (session folders, user folders, a memories folder, or folders of
    /// plain per-user summary .txt files)
    Ingest {
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// Only the deterministic facts (name, level, language, poses): no LLM
        #[arg(long)]
        no_llm: bool,
        /// Print one JSON object per session and a final report
        #[arg(long)]
        json: bool,
        #[command(flatten)]
        embed: EmbedArgs,
        #[command(flatten)]
        engine: EngineArgs,
    },
    /// Look for damage in the home's memory (a torn or corrupt graph, a
    /// missing or unreadable RAG index, sessions cut off by a crash, temporary
    /// files, folders others can read) and name it; exits non-zero if any is
    /// left. Reads only, unless --repair
    Check {
        /// Mend what can be mended, keeping a copy of whatever is dropped
        /// under $TUTOR_HOME/repair/<time>/ (waits for other writers)
        #[arg(long)]
        repair: bool,
        /// Print the report as one JSON object
        #[arg(long)]
        json: bool,
        #[command(flatten)]
        embed: EmbedArgs,
    },
}

pub fn run(home: &Home, cmd: MemoryCommand) -> Result<()> {
    let (dirs, no_llm, json, embed, engine) = match cmd {
        MemoryCommand::Ingest {
            dirs,
            no_llm,
            json,
            embed,
            engine,
        } => (dirs, no_llm, json, embed, engine),
        MemoryCommand::Check {
            repair,
            json,
            embed,
        } => return check(home, repair, json, &embed),
    };
    let mut embedder = load_embedder(home, &embed)?;
    let poses = PoseLibrary::embedded();
    let mut mem = Memory::open(&home.root, Some(embedder.as_ref()), &poses)?;
    let mut none = NoExtractor;
    let mut lazy;
    let extractor: &mut dyn Extractor = if no_llm {
        &mut none
    } else {
        lazy = LazyLlm {
            load: Box::new(|| load_llm(home, &engine)),
            llm: None,
            failed: None,
        };
        &mut lazy
    };
    let mut progress = |o: &Outcome| {
        if json {
            println!("{}", serde_json::to_string(o).expect("serialises"));
        } else {
            match o {
                Outcome::Added {
                    user,
                    session,
                    facts,
                    nodes,
                    edges,
                } => {
                    println!("added    {user} {session}: {facts} extracted facts, {nodes} nodes and {edges} relationships written")
                }
                Outcome::Unchanged { user, session } => println!("unchanged {user} {session}"),
                Outcome::Failed {
                    user,
                    session,
                    error,
                } => println!("FAILED   {user} {session}: {error}"),
                Outcome::Forgotten { user, session, at } => println!(
                    "removed  {user} {session}: forgotten at {at} on a robot sharing this graph"
                ),
            }
        }
    };
    let report = mem.ingest(&dirs, extractor, Some(embedder.as_mut()), &mut progress)?;
    for u in &report.unreadable {
        eprintln!("unreadable: {u}");
    }
    let g = mem.graph.graph();
    let summary = serde_json::json!({
        "sessions": report.outcomes.len(),
        "added": report.outcomes.iter().filter(|o| matches!(o, Outcome::Added { .. })).count(),
        "unchanged": report.outcomes.iter().filter(|o| matches!(o, Outcome::Unchanged { .. })).count(),
        "failed": report.failed(),
        "rag_chunks_added": report.chunks_added,
        "graph": {"nodes": g.nodes.len(), "relationships": g.rels.len(), "people": g.with_label("Person").len()},
    });
    if json {
        println!("{summary}");
    } else {
        println!(
            "{} sessions: {} added, {} unchanged, {} failed; {} RAG chunks added; the graph has {} people, {} nodes, {} relationships",
            summary["sessions"], summary["added"], summary["unchanged"], summary["failed"], report.chunks_added,
            g.with_label("Person").len(), g.nodes.len(), g.rels.len()
        );
    }
    if report.failed() > 0 {
        return Err(anyhow!(
            "{} session(s) could not be ingested (see above); the graph holds the others",
            report.failed()
        ));
    }
    Ok(())
}

fn check(home: &Home, repair: bool, json: bool, embed: &EmbedArgs) -> Result<()> {
    // A repair writes: it waits for any other writer, as an ingest does. A
    // plain check reads, like a question, and takes no lock.
    let _lock = if repair {
        Some(HomeLock::acquire(&home.root, &mut |s| eprintln!("{s}"))?)
    } else {
        None
    };
    let mut embedder = if repair {
        match load_embedder(home, embed) {
            Ok(e) => Some(e),
            Err(e) => {
                eprintln!(
                    "note: without the embedder a missing RAG index cannot be rebuilt: {e:#}"
                );
                None
            }
        }
    } else {
        None
    };
    let report = tutor_engine::memory::check::check(
        &home.root,
        repair,
        embedder
            .as_mut()
            .map(|e| e.as_mut() as &mut dyn tutor_engine::memory::embed::Embedder),
    )?;
    if json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        for f in &report.findings {
            let state = if f.notice {
                "notice"
            } else if f.repaired {
                "repaired"
            } else {
                "DAMAGED"
            };
            println!("{state:9} {}: {}", f.path, f.problem);
            if let (false, false, Some(r)) = (f.repaired, f.notice, &f.repair) {
                println!("          --repair would: {r}");
            }
        }
        println!(
            "{}: {} people, {} sessions, {} RAG chunks; {} finding(s), {} left{}",
            home.root.display(),
            report.people,
            report.sessions,
            report.chunks,
            report.findings.len(),
            report.unrepaired(),
            report
                .kept
                .as_deref()
                .map(|k| format!("; what was dropped is kept in {k}"))
                .unwrap_or_default()
        );
    }
    match report.unrepaired() {
        0 => Ok(()),
        n if repair => Err(anyhow!("{n} problem(s) could not be repaired (see above)")),
        n => Err(anyhow!(
            "{n} problem(s) found; `tutor memory check --repair` mends them, keeping a copy"
        )),
    }
}
