//! `tutor bench llm`: sampling under a grammar on the real model, each token
//! picked first and matched alone against the grammar (the default) against
//! the grammar matched over the whole vocabulary at every step (the
//! reference), alternating in the same run on the same loaded model. The
//! spans are those the hot paths sample: a chat answer (free text, greedy
//! and at the session's temperature), and a Cypher query for `tutor ask`.

use crate::wiring::engine::{model_path, EngineArgs};
use crate::wiring::home::Home;
use anyhow::Result;
use serde_json::json;
use std::time::Instant;
use tutor_engine::llm::{Grammar, LanguageModel, Message, Role, SampleOpts};
use tutor_engine::session::Percentiles;
use tutor_models::llama::{LlamaConfig, LlamaLm};

struct Task {
    name: &'static str,
    messages: Vec<Message>,
    prefix: &'static str,
    grammar: Grammar,
    opts: SampleOpts,
}

fn tasks() -> Vec<Task> {
    let tutor = "You are a friendly robot yoga tutor. Answer the user's question in one short \
                 sentence, then go back to the session. Reply in JSON: {\"tool\":..., \"say\":...}.";
    let chat = |q: &str| {
        vec![
            Message::new(Role::System, tutor),
            Message::new(Role::User, format!("The user says: \"{q}\"")),
        ]
    };
    let free = Grammar::text(120, "\"");
    vec![
        Task {
            name: "chat answer, greedy",
            messages: chat("What is the tree pose good for?"),
            prefix: "{\"tool\":\"chat\",\"say\":\"",
            grammar: free.clone(),
            opts: SampleOpts::greedy(36),
        },
        Task {
            name: "chat answer, temperature 0.3",
            messages: chat("Do robots ever get tired of yoga?"),
            prefix: "{\"tool\":\"chat\",\"say\":\"",
            grammar: free,
            opts: SampleOpts {
                temperature: 0.3,
                ..SampleOpts::greedy(36)
            },
        },
        Task {
            name: "cypher query, greedy",
            messages: vec![
                Message::new(Role::System, tutor_engine::memory::qa::cypher_prompt()),
                Message::new(
                    Role::User,
                    "Q: Which people practise swimming and also like reading?",
                ),
            ],
            prefix: "{\"cypher\":\"MATCH ",
            grammar: Grammar::text(400, "\"}"),
            opts: SampleOpts::greedy(160),
        },
    ]
}

/// One span: (milliseconds, tokens sampled, text). The prompt is evaluated
/// first, apart from the timing.
fn span(llm: &mut LlamaLm, t: &Task) -> Result<(f64, usize, String)> {
    llm.prefill(&t.messages)?;
    llm.push(t.prefix)?;
    let mut pieces = 0usize;
    let t0 = Instant::now();
    let out = llm.sample(&t.grammar, &t.opts, &mut |_| pieces += 1)?;
    Ok((t0.elapsed().as_secs_f64() * 1000.0, pieces, out))
}

pub fn run(home: &Home, runs: usize, engine: &EngineArgs) -> Result<()> {
    let cfg = LlamaConfig {
        threads: engine.threads,
        context: engine.ctx,
        ..Default::default()
    };
    let mut llm = LlamaLm::load(&model_path(home, engine)?, cfg)?;
    let tasks = tasks();
    let modes = [
        ("pick first", true),
        ("whole vocabulary (reference)", false),
    ];
    // [task][mode] -> per run (ms per token, ms, text)
    let mut got: Vec<Vec<Vec<(f64, f64, String)>>> = vec![vec![Vec::new(); 2]; tasks.len()];
    for r in 0..runs {
        for (ti, t) in tasks.iter().enumerate() {
            // Alternate which mode goes first, so neither always meets a
            // warmer machine.
            let order: Vec<usize> = if r % 2 == 0 { vec![0, 1] } else { vec![1, 0] };
            for mi in order {
                llm.set_grammar_pick_first(modes[mi].1);
                let (ms, n, text) = span(&mut llm, t)?;
                eprintln!(
                    "run {} {:<30} {:<30} {:>4} tokens {:>7.0} ms",
                    r + 1,
                    t.name,
                    modes[mi].0,
                    n,
                    ms
                );
                got[ti][mi].push((ms / n.max(1) as f64, ms, text));
            }
        }
    }
    println!(
        "\n{:<30} {:<30} {:>22} {:>22} {:>10}",
        "span", "grammar", "ms per token (med/p95)", "ms per span (med/p95)", "same text"
    );
    let mut lines = Vec::new();
    for (ti, t) in tasks.iter().enumerate() {
        // Greedy spans must come out the same either way; sampled ones may not.
        let same = (0..runs)
            .filter(|&i| got[ti][0][i].2 == got[ti][1][i].2)
            .count();
        for (mi, (mode, _)) in modes.iter().enumerate() {
            let per: Vec<f64> = got[ti][mi].iter().map(|x| x.0).collect();
            let whole: Vec<f64> = got[ti][mi].iter().map(|x| x.1).collect();
            let (p, w) = (Percentiles::of(&per), Percentiles::of(&whole));
            println!(
                "{:<30} {:<30} {:>10.1} / {:>9.1} {:>10.0} / {:>9.0} {:>6}/{}",
                t.name, mode, p.median, p.p95, w.median, w.p95, same, runs
            );
            lines.push(json!({
                "span": t.name,
                "grammar": mode,
                "ms_per_token": {"median": p.median, "p95": p.p95},
                "ms_per_span": {"median": w.median, "p95": w.p95},
                "same_text": same,
                "runs": runs,
            }));
        }
    }
    println!(
        "{}",
        json!({"bench": "llm", "threads": engine.threads, "results": lines})
    );
    Ok(())
}
