//! `tutor ask`: answer a question from long-term memory with one method.

use crate::wiring::embed::{load_embedder, EmbedArgs};
use crate::wiring::engine::{load_llm, EngineArgs};
use crate::wiring::home::Home;
use anyhow::Result;
use clap::Args;
use tutor_engine::memory::qa::{answer_by_code, ask, AskOpts, Method};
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
    /// Include facts that later sessions contradicted
    #[arg(long)]
    pub with_history: bool,
    /// Print the query and its rows (graph-query, hybrid)
    #[arg(long)]
    pub show_query: bool,
    /// Print one JSON object: answer, method, context, query, rows, timings_ms
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub embed: EmbedArgs,
    #[command(flatten)]
    pub engine: EngineArgs,
}

pub fn run(home: &Home, args: AskArgs) -> Result<()> {
    let needs_rag = matches!(args.method, Method::Rag | Method::Hybrid);
    let mut embedder = if needs_rag {
        Some(load_embedder(home, &args.embed)?)
    } else {
        None
    };
    let mem = Memory::open_read(&home.root, embedder.as_deref(), &PoseLibrary::embedded())?;
    if mem.graph.graph().nodes.is_empty() {
        eprintln!("note: long-term memory is empty; run a session or `tutor memory ingest DIR`");
    }
    let opts = AskOpts {
        method: args.method,
        user: args.user.clone(),
        k: args.k,
        history: args.with_history,
    };
    // A question the code answers needs no model: no load, no prompt.
    let by_code = answer_by_code(
        &mem,
        embedder
            .as_mut()
            .map(|e| e.as_mut() as &mut dyn tutor_engine::memory::embed::Embedder),
        &args.question,
        &opts,
    );
    let a = match by_code {
        Some(a) => a?,
        None => {
            let mut llm = load_llm(home, &args.engine)?;
            let emb = embedder
                .as_mut()
                .map(|e| e.as_mut() as &mut dyn tutor_engine::memory::embed::Embedder);
            ask(llm.as_mut(), &mem, emb, &args.question, &opts)?
        }
    };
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
