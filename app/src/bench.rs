//! `tutor bench agent`: per-turn latency and prompt accounting on a scripted
//! session with the real model. Figures, not assertions.

use crate::home::Home;
use crate::session_cmd::{load_llm, run_script, EngineArgs};
use anyhow::Result;
use clap::Subcommand;
use serde_json::json;
use std::path::PathBuf;
use tutor_engine::session::Percentiles;

#[derive(Subcommand)]
pub enum BenchCommand {
    /// Run a scripted session and print per-turn latency and evaluated prompt tokens
    Agent {
        /// The script [default: data/scripts/new_user.jsonl]
        #[arg(long, default_value = "data/scripts/new_user.jsonl")]
        script: PathBuf,
        /// Keep the memories written by the benchmark in --home (default: a temporary home)
        #[arg(long)]
        keep: bool,
        #[command(flatten)]
        engine: EngineArgs,
    },
    /// Long-term memory on a generated population: identity retrieval, a
    /// two-hop Cypher aggregation, a RAG query, ingesting one session
    Memory {
        /// Users to generate
        #[arg(long, default_value_t = 10_000)]
        users: usize,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Time this Cypher query instead of the built-in two-hop aggregation
        #[arg(long)]
        query: Option<String>,
    },
    /// Speech to text (real-time factor, end-of-speech latency), pose frames
    /// a second and face identification per frame, on the real models
    Perception {
        /// Frames to time for pose and faces
        #[arg(long, default_value_t = 30)]
        frames: usize,
        /// Leave out speech (it takes minutes)
        #[arg(long)]
        no_speech: bool,
        #[command(flatten)]
        senses: crate::senses::SenseArgs,
    },
    /// YARP rpc round trips on loopback (a real yarpserver and `yarp
    /// rpcserver --echo`, in a private network namespace)
    Robot {
        /// Where yarpserver and yarp are [default: what ./setup-yarp.sh built]
        #[arg(long)]
        yarp_bin: Option<PathBuf>,
        /// Round trips per measurement
        #[arg(long, default_value_t = 500)]
        n: usize,
    },
    /// Text to speech: time to first audio and real-time factor, Piper and espeak-ng
    Voice {
        #[command(flatten)]
        voice: crate::body::VoiceArgs,
    },
    /// The console: milliseconds to draw one frame at 200x60, 100x30, 80x24
    Tui {
        /// Frames to time per size
        #[arg(long, default_value_t = 300)]
        frames: usize,
    },
}

pub fn run(home: &Home, cmd: BenchCommand) -> Result<()> {
    let (script, keep, engine) = match cmd {
        BenchCommand::Agent {
            script,
            keep,
            engine,
        } => (script, keep, engine),
        BenchCommand::Memory { users, seed, query } => {
            let minilm = tutor_models::minilm::MiniLm::load(&home.models())
                .map(|m| Box::new(m) as Box<dyn tutor_engine::memory::embed::Embedder>)
                .map_err(|e| eprintln!("note: no MiniLM query embedding timing: {e}"))
                .ok();
            return crate::bench_memory::run(users, seed, query.as_deref(), minilm);
        }
        BenchCommand::Robot { yarp_bin, n } => {
            let dir = yarp_bin.unwrap_or_else(|| {
                let cache = std::env::var_os("XDG_CACHE_HOME")
                    .map(PathBuf::from)
                    .unwrap_or_else(|| {
                        PathBuf::from(std::env::var_os("HOME").unwrap_or_default()).join(".cache")
                    });
                std::env::var_os("TUTOR_YARP_DIR")
                    .map(PathBuf::from)
                    .unwrap_or_else(|| cache.join("tutor/yarp"))
                    .join("bin")
            });
            return crate::bench_robot::robot(&dir, n);
        }
        BenchCommand::Voice { voice } => return crate::bench_robot::voice(home, &voice),
        BenchCommand::Tui { frames } => return crate::bench_tui::run(frames),
        BenchCommand::Perception {
            frames,
            no_speech,
            senses,
        } => {
            return crate::bench_perception::run(home, &senses, frames, !no_speech);
        }
    };
    let llm = load_llm(home, &engine)?;
    let tmp = std::env::temp_dir().join(format!("tutor-bench-{}", std::process::id()));
    let run_home = if keep {
        home.clone()
    } else {
        Home { root: tmp.clone() }
    };
    // The benchmark's memories go to a scratch home, but the model comes from the real one.
    let mut turns: Vec<(f64, f64, f64, f64)> = Vec::new();
    let mut emit = |ev: &tutor_engine::SessionEvent| {
        if let tutor_engine::SessionEvent::Turn {
            latency_ms,
            first_sentence_ms,
            prompt_tokens_evaluated,
            prompt_tokens,
            stage,
            ..
        } = ev
        {
            let t = (
                *latency_ms,
                first_sentence_ms.unwrap_or(0.0),
                *prompt_tokens_evaluated as f64,
                *prompt_tokens as f64,
            );
            eprintln!(
                "turn {:>2}  {:>7.0} ms reply  {:>7.0} ms first sentence  {:>4} of {:>4} prompt tokens evaluated  [{}]",
                turns.len() + 1,
                t.0,
                t.1,
                t.2,
                t.3,
                stage
            );
            turns.push(t);
        }
    };
    let report = run_script(&run_home, &engine, &script, llm, None, None, &mut emit)?;
    if !keep {
        let _ = std::fs::remove_dir_all(&tmp);
    }
    let col = |i: usize| {
        turns
            .iter()
            .map(|t| [t.0, t.1, t.2, t.3][i])
            .collect::<Vec<_>>()
    };
    let mean = |v: &[f64]| {
        if v.is_empty() {
            0.0
        } else {
            v.iter().sum::<f64>() / v.len() as f64
        }
    };
    let lat = Percentiles::of(&col(0));
    let first = Percentiles::of(&col(1));
    eprintln!(
        "reply median {:.0} ms, p95 {:.0} ms; first sentence median {:.0} ms; evaluated {:.0} of {:.0} prompt tokens per turn",
        lat.median,
        lat.p95,
        first.median,
        mean(&col(2)),
        mean(&col(3))
    );
    println!(
        "{}",
        json!({"model": report.model, "threads": engine.threads, "turns": turns.len(),
            "latency_ms": lat, "first_sentence_ms": {"median": first.median, "p95": first.p95},
            "prompt_tokens_evaluated": mean(&col(2)), "prompt_tokens_total": mean(&col(3)),
            "interaction_success": report.interaction_success})
    );
    Ok(())
}
