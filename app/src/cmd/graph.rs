//! `tutor graph query|export|schema`: the knowledge graph for operators.

use crate::wiring::home::Home;
use anyhow::{Context, Result};
use clap::Subcommand;
use std::path::PathBuf;
use std::time::Duration;
use tutor_engine::memory::graph::backend::GraphTarget;
use tutor_engine::memory::graph::cypher::QueryOpts;
use tutor_engine::memory::graph::export::{export, Format};
use tutor_engine::memory::graph::schema::Schema;

#[derive(Subcommand)]
pub enum GraphCommand {
    /// Run a read-only openCypher query and print a table
    Query {
        cypher: String,
        /// Print a JSON array of row objects keyed by the RETURN names
        #[arg(long)]
        json: bool,
        /// Include facts that later sessions contradicted
        #[arg(long)]
        with_history: bool,
        /// Rows printed at most
        #[arg(long, default_value_t = 1000)]
        limit: usize,
        /// Time limit in milliseconds
        #[arg(long, default_value_t = 5000)]
        timeout_ms: u64,
    },
    /// Write the whole graph for another tool
    Export {
        /// cypher (Neo4j), graphml (Gephi), dot (Graphviz) or json
        #[arg(long, default_value = "json")]
        format: Format,
        /// Output file [default: standard output]
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Print the schema (labels, relations, extraction fields) as Markdown
    Schema,
}

pub fn run(home: &Home, cmd: GraphCommand) -> Result<()> {
    if let GraphCommand::Schema = cmd {
        print!("{}", Schema::embedded().markdown());
        return Ok(());
    }
    let store = GraphTarget::for_home(&home.root)?.open()?;
    let g = store.graph();
    match cmd {
        GraphCommand::Query {
            cypher,
            json,
            with_history,
            limit,
            timeout_ms,
        } => {
            let opts = QueryOpts {
                history: with_history,
                row_limit: limit,
                time_limit: Duration::from_millis(timeout_ms),
                ..Default::default()
            };
            let r = store.query(&cypher, &opts)?;
            if json {
                println!("{}", serde_json::to_string(&r.objects())?);
                if r.truncated {
                    eprintln!("note: cut at {limit} rows (--limit)");
                }
            } else {
                print!("{}", r.table());
            }
        }
        GraphCommand::Export { format, out } => {
            let text = export(g, format);
            match out {
                Some(p) => {
                    std::fs::write(&p, text).with_context(|| format!("writing {}", p.display()))?
                }
                None => print!("{text}"),
            }
        }
        GraphCommand::Schema => unreachable!("handled above"),
    }
    Ok(())
}
