//! `tutor eval users`: more synthetic users, written by the LLM and validated.

use crate::wiring::engine::{load_llm_seeded, EngineArgs};
use crate::wiring::home::Home;
use anyhow::{anyhow, Context, Result};
use clap::Args;
use std::path::PathBuf;
use tutor_engine::eval::bio::{load_dir, Bio};
use tutor_engine::eval::generate;
use tutor_engine::eval::rng::Rng;

#[derive(Args)]
pub struct UsersArgs {
    /// How many new bios
    #[arg(long, default_value_t = 4)]
    pub n: usize,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Existing bios whose names must not repeat [default: data/users if present]
    #[arg(long)]
    pub users: Option<PathBuf>,
    /// Where to write the new bios [default: $TUTOR_HOME/eval/users]
    #[arg(long)]
    pub out: Option<PathBuf>,
    #[command(flatten)]
    pub engine: EngineArgs,
}

pub fn run(home: &Home, args: UsersArgs) -> Result<()> {
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| home.root.join("eval/users"));
    let mut known: Vec<Bio> = Vec::new();
    let existing = args
        .users
        .clone()
        .or_else(|| Some(PathBuf::from("data/users")).filter(|p| p.is_dir()));
    if let Some(d) = &existing {
        known.extend(load_dir(d)?);
    }
    if out.is_dir() && existing.as_deref() != Some(out.as_path()) {
        if let Ok(b) = load_dir(&out) {
            known.extend(b);
        }
    }
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let mut engine = args.engine.clone();
    if engine.temperature == 0.3 {
        engine.temperature = 0.9;
    }
    let mut llm = load_llm_seeded(home, &engine, args.seed)?;
    let mut rng = Rng::new(args.seed);
    let mut written = Vec::new();
    for i in 0..args.n {
        let bio = generate::one(llm.as_mut(), &mut rng, &known)
            .map_err(|e| anyhow!("bio {} of {}: {e}", i + 1, args.n))?;
        let path = out.join(bio.file_name());
        tutor_engine::memory::dataset::write_atomic(&path, bio.to_toml().as_bytes())?;
        eprintln!("wrote {} ({}, {})", path.display(), bio.name, bio.age);
        written.push(path.display().to_string());
        known.push(bio);
    }
    println!(
        "{}",
        serde_json::json!({"written": written, "out": out.display().to_string()})
    );
    Ok(())
}
