//! `tutor bench agent`: per-turn latency and prompt accounting on a scripted
//! session with the real model. Figures, not assertions.

use crate::wiring::engine::{load_llm, run_script, EngineArgs};
use crate::wiring::home::Home;
use anyhow::Result;
use serde_json::json;
use std::path::Path;
use tutor_engine::session::Percentiles;

pub fn run(home: &Home, script: &Path, keep: bool, engine: &EngineArgs) -> Result<()> {
    let llm = load_llm(home, engine)?;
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
    let report = run_script(&run_home, engine, script, llm, None, None, &mut emit)?;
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
