//! `tutor forget NAME`: remove a person's facts, sessions, index entries and
//! face everywhere.

use crate::wiring::home::Home;
use anyhow::Result;
use clap::Args;
use tutor_engine::memory::Memory;
use tutor_engine::trainer::PoseLibrary;

#[derive(Args)]
pub struct ForgetArgs {
    /// The person to forget
    pub name: String,
    #[arg(long)]
    pub json: bool,
}

pub fn run(home: &Home, args: ForgetArgs) -> Result<()> {
    let mut mem = Memory::open(&home.root, None, &PoseLibrary::embedded())?;
    let r = mem.forget(&args.name, &home.memories())?;
    // The face too: an embedding is biometric data. No face models are
    // needed to delete one, only the database's files.
    let face = tutor_engine::perception::faces::FaceDb::remove(
        &crate::wiring::senses::faces_dir(home),
        &args.name,
    )
    .map_err(|e| anyhow::anyhow!("{e}"))?;
    if args.json {
        let mut v = serde_json::to_value(&r)?;
        v["face"] = serde_json::json!(face);
        println!("{v}");
    } else if !r.found() && !face {
        println!("nothing is known about {:?}: nothing removed", args.name);
    } else {
        println!(
            "forgot {}: {} graph nodes ({} sessions) and {} relationships, {} RAG chunks, {} memory dataset folder(s){}",
            args.name,
            r.graph.nodes,
            r.graph.sessions,
            r.graph.relationships,
            r.chunks,
            r.dataset_sessions,
            r.dataset_dir.as_deref().map(|d| format!(" in {d}")).unwrap_or_default()
        );
        if face {
            println!("forgot {}'s face", args.name);
        }
    }
    Ok(())
}
