//! `tutor bench ask`: `tutor ask` as a lab member or a script runs it, a new
//! process each time, on a temporary home holding the paper fixtures' memory.
//! Per method, questions the model must help with (the planner has no shape
//! for them), each asked with the home's prompt cache and, as the reference
//! in the same run, without it (`--no-prompt-cache`); and one question the
//! code answers. Wall time of the whole process, median and p95.

use crate::wiring::engine::{model_path, EngineArgs};
use crate::wiring::home::Home;
use anyhow::{anyhow, Context, Result};
use serde_json::{json, Value};
use std::path::Path;
use std::process::Command;
use std::time::Instant;
use tutor_engine::session::Percentiles;

/// Questions outside the planner's shapes (negation, two filters, free
/// questions about what people said), so the model writes the query or the
/// answer; each run asks another, as a person would, and the same question
/// with and without the cache.
/// (Since 2026-12-25 the planner answers a plain negation of one filter
/// itself, so the first few no longer go to the model; the last four
/// were added then to keep enough that do.)
const GRAPH_QUESTIONS: [&str; 14] = [
    "Who does not practise swimming?",
    "Who practises cycling but not running?",
    "Which people do not enjoy painting?",
    "Who is not a beginner?",
    "How many people do not speak Italian?",
    "Who practises swimming and enjoys reading?",
    "Which people never did yoga and are advanced?",
    "Who does not enjoy reading?",
    "Which people play tennis and also run?",
    "Who is neither a beginner nor advanced?",
    "Who practises more than one sport?",
    "Which sport do most people practise?",
    "Who speaks Italian and is a beginner?",
    "Which people have done yoga before and play football?",
];
const RAG_QUESTIONS: [&str; 10] = [
    "What did people say about the robot?",
    "What difficulties did people have during the session?",
    "What do people do in their free time?",
    "Which sports did people give up?",
    "How did people feel about their first yoga session?",
    "What did people find hard about balance?",
    "What do people say about their families?",
    "Which poses were the hardest for people?",
    "What did people enjoy most in the sessions?",
    "What did people say about their knees or wrists?",
];

fn questions(method: &str) -> &'static [&'static str] {
    if method == "rag" {
        &RAG_QUESTIONS
    } else {
        &GRAPH_QUESTIONS
    }
}

const METHODS: [&str; 4] = ["graph-query", "hybrid", "naive-graph", "rag"];

/// A question the code answers for every method: no model is loaded.
const CODE_QUESTION: &str = "How many people practise swimming? List them.";

fn ask(
    home: &Path,
    model: &Path,
    threads: u32,
    method: &str,
    q: &str,
    cache: bool,
) -> Result<(f64, Value)> {
    let exe = std::env::current_exe()?;
    let mut cmd = Command::new(exe);
    // The bench's home has an embedded graph of its own, whatever --graph says.
    cmd.env_remove(tutor_engine::memory::graph::backend::GRAPH_ENV)
        .arg("--home")
        .arg(home)
        .args(["ask", q, "--method", method, "--json", "--model"])
        .arg(model)
        .args(["--threads", &threads.to_string()]);
    if !cache {
        cmd.arg("--no-prompt-cache");
    }
    let t = Instant::now();
    let o = cmd.output().context("running tutor ask")?;
    let wall = t.elapsed().as_secs_f64();
    if !o.status.success() {
        return Err(anyhow!(
            "tutor ask --method {method} {q:?} failed: {}",
            String::from_utf8_lossy(&o.stderr)
        ));
    }
    let stdout = String::from_utf8_lossy(&o.stdout);
    let a: Value = serde_json::from_str(stdout.lines().last().unwrap_or("{}"))
        .with_context(|| format!("tutor ask printed no JSON: {stdout}"))?;
    Ok((wall, a))
}

fn row(name: &str, n: usize, p: &Percentiles) -> String {
    format!("{name:<44} {n:>5} {:>9.2} {:>7.2}", p.median, p.p95)
}

pub fn run(home: &Home, memory: &Path, runs: usize, engine: &EngineArgs) -> Result<()> {
    if runs == 0 {
        return Err(anyhow!("--runs 0: allowed 1 or more"));
    }
    let model = model_path(home, engine)?;
    let tmp = std::env::temp_dir().join(format!("tutor-bench-ask-{}", std::process::id()));
    std::fs::create_dir_all(&tmp).with_context(|| format!("creating {}", tmp.display()))?;
    let result = measure(home, &tmp, &model, memory, runs, engine.threads);
    let _ = std::fs::remove_dir_all(&tmp);
    result
}

fn measure(
    home: &Home,
    h: &Path,
    model: &Path,
    memory: &Path,
    runs: usize,
    threads: u32,
) -> Result<()> {
    #[cfg(unix)]
    std::os::unix::fs::symlink(home.models(), h.join("models"))
        .context("linking the models into the bench's home")?;
    let t = Instant::now();
    let o = Command::new(std::env::current_exe()?)
        .env_remove(tutor_engine::memory::graph::backend::GRAPH_ENV)
        .arg("--home")
        .arg(h)
        .args(["memory", "ingest"])
        .arg(memory)
        .output()
        .context("running tutor memory ingest")?;
    if !o.status.success() {
        return Err(anyhow!(
            "tutor memory ingest {} failed: {}",
            memory.display(),
            String::from_utf8_lossy(&o.stderr)
        ));
    }
    println!(
        "memory: {} ingested in {:.1} s; model {}; {runs} runs each, a new process per run",
        memory.display(),
        t.elapsed().as_secs_f64(),
        model.display()
    );
    println!("{:<44} {:>5} {:>9} {:>7}", "ask", "n", "median_s", "p95_s");
    let mut report = Vec::new();
    for method in METHODS {
        // The first two questions are a new home's first: the cache has not
        // seen their prompts (the schema prompt is saved the second time it
        // is seen). A question the code answers after all is left out.
        let mut first = Vec::new();
        let (mut with, mut without, mut same) = (Vec::new(), Vec::new(), 0);
        for q in questions(method) {
            if with.len() == runs {
                break;
            }
            let cold = first.len() < 2;
            let (s, plain) = ask(h, model, threads, method, q, cold)?;
            // The model writes the query, the answer, or both; a question
            // the planner understands needs neither.
            let t = &plain["timings_ms"];
            if t.get("answer").is_none() && t.get("write_query").is_none() {
                println!("  ({method} {q:?}: answered by code, left out)");
                continue;
            }
            if cold {
                first.push(s);
                continue;
            }
            without.push(s);
            let (s, cached) = ask(h, model, threads, method, q, true)?;
            with.push(s);
            same += usize::from(plain["answer"] == cached["answer"]);
        }
        if with.len() < runs {
            return Err(anyhow!(
                "--runs {runs}: only {} of {method}'s questions go to the model",
                with.len()
            ));
        }
        let (pw, po) = (Percentiles::of(&with), Percentiles::of(&without));
        println!(
            "{}",
            row(&format!("{method}, model, prompt cache"), runs, &pw)
        );
        println!(
            "{}",
            row(&format!("{method}, model, no cache (reference)"), runs, &po)
        );
        println!(
            "{:<44} {:>5} {:>9.2} {:>7.2}   (the first ask, the second: cache cold)",
            format!("{method}, model, first asks"),
            2,
            first[0],
            first[1]
        );
        println!("  same answer with and without the cache: {same}/{runs}");
        report.push(json!({
            "method": method, "by": "model",
            "cache": {"median_s": pw.median, "p95_s": pw.p95, "n": runs},
            "reference": {"median_s": po.median, "p95_s": po.p95, "n": runs},
            "first_s": first, "same_answers": same,
        }));
    }
    for method in METHODS {
        let mut s = Vec::new();
        for _ in 0..runs {
            s.push(ask(h, model, threads, method, CODE_QUESTION, true)?.0);
        }
        let p = Percentiles::of(&s);
        println!("{}", row(&format!("{method}, by code"), runs, &p));
        report.push(json!({
            "method": method, "question": CODE_QUESTION, "by": "code",
            "median_s": p.median, "p95_s": p.p95, "n": runs,
        }));
    }
    println!(
        "{}",
        json!({ "bench": "ask", "runs": runs, "results": report })
    );
    Ok(())
}
