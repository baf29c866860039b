//! `tutor ask`: answer a question from long-term memory with one method.

use crate::wiring::embed::{load_embedder, EmbedArgs};
use crate::wiring::engine::{load_llm_for_questions, EngineArgs};
use crate::wiring::home::Home;
use anyhow::{bail, Result};
use clap::builder::TypedValueParser as _;
use clap::Args;
use tutor_engine::memory::embed::Embedder;
use tutor_engine::memory::qa::{answer_by_code, ask_by_model, Answer, AskOpts, Method};
use tutor_engine::memory::Memory;
use tutor_engine::trainer::PoseLibrary;

#[derive(Args)]
pub struct AskArgs {
    /// The question
    pub question: String,
    /// rag, naive-graph, graph-query or hybrid
    #[arg(long, default_value = "graph-query")]
    pub method: Method,
    /// Restrict to one person (user questions)
    #[arg(long)]
    pub user: Option<String>,
    /// Summary chunks retrieved by rag and hybrid
    #[arg(long, default_value_t = 4)]
    pub k: usize,
    /// Lines of the retrieved sessions the model reads when it answers
    /// (rag, hybrid): the ones nearest the question; 0 gives it the chunks
    /// whole, as the paper's baseline did
    #[arg(long, default_value_t = tutor_engine::memory::rag::focus::LINES)]
    pub lines: usize,
    /// Queries the model may write for graph-query and hybrid, 1 to 5,
    /// each after seeing the error of the one before (2: the behaviour
    /// before 2026-12-25, whose second query was never valid when measured)
    #[arg(long, default_value_t = tutor_engine::memory::qa::QUERY_ATTEMPTS, value_parser = clap::value_parser!(u8).range(1..=5).map(usize::from))]
    pub query_attempts: usize,
    /// Include facts that later sessions contradicted
    #[arg(long)]
    pub with_history: bool,
    /// Print the query and its rows (graph-query, hybrid)
    #[arg(long)]
    pub show_query: bool,
    /// Print one JSON object: answer, method, context, query, rows, timings_ms
    #[arg(long)]
    pub json: bool,
    /// Evaluate the model's system prompts afresh instead of loading them
    /// from the home's prompt cache (`cache/prompts`), and save none
    #[arg(long)]
    pub no_prompt_cache: bool,
    #[command(flatten)]
    pub embed: EmbedArgs,
    #[command(flatten)]
    pub engine: EngineArgs,
}

pub fn run(home: &Home, args: AskArgs) -> Result<()> {
    let opts = AskOpts {
        method: args.method,
        user: args.user.clone(),
        k: args.k,
        history: args.with_history,
        lines: args.lines,
        query_attempts: args.query_attempts,
    };
    let a = answer(
        home,
        &args.question,
        &opts,
        &args.embed,
        Some(&args.engine),
        !args.no_prompt_cache,
    )?;
    if args.json {
        println!("{}", serde_json::to_string(&a)?);
        return Ok(());
    }
    if args.show_query {
        if let Some(q) = &a.query {
            println!("query: {q}");
        }
        if let Some(e) = &a.query_error {
            println!("query error: {e}");
        }
        if let Some(rows) = &a.rows {
            for r in rows {
                println!("row: {r}");
            }
        }
    }
    println!("{}", a.answer);
    Ok(())
}

/// One memory question, the same way for `tutor ask` and the console: the
/// code's answer first, with no model loaded; else the model (`engine`),
/// with the home's prompt cache unless `prompt_cache` is false. Without
/// `engine` a question the code does not understand is an error that says so.
pub fn answer(
    home: &Home,
    question: &str,
    opts: &AskOpts,
    embed: &EmbedArgs,
    engine: Option<&EngineArgs>,
    prompt_cache: bool,
) -> Result<Answer> {
    let needs_rag = matches!(opts.method, Method::Rag | Method::Hybrid);
    let mut embedder = if needs_rag {
        Some(load_embedder(home, embed)?)
    } else {
        None
    };
    let mem = Memory::open_read(&home.root, embedder.as_deref(), &PoseLibrary::embedded())?;
    if mem.graph.graph().nodes.is_empty() {
        eprintln!("note: long-term memory is empty; run a session or `tutor memory ingest DIR`");
    }
    let by_code = answer_by_code(
        &mem,
        embedder.as_mut().map(|e| e.as_mut() as &mut dyn Embedder),
        question,
        opts,
    );
    if let Some(a) = by_code {
        return Ok(a?);
    }
    let Some(engine) = engine else {
        bail!(
            "the code does not understand this question and no real model is loaded here to \
             write the query; ask it with `tutor ask` (or rephrase: how many / who / which …)"
        );
    };
    let mut llm = load_llm_for_questions(home, engine, prompt_cache)?;
    let emb = embedder.as_mut().map(|e| e.as_mut() as &mut dyn Embedder);
    Ok(ask_by_model(llm.as_mut(), &mem, emb, question, opts)?)
}
