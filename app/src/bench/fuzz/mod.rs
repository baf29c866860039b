//! `tutor bench fuzz`: a mutational fuzzer for every parser that reads
//! outside input (session scripts, Cypher, summaries and performance
//! tables, pose, keys and manifest TOML, the paper's pose JSON, the speech
//! protocol, WAV headers), on the stable toolchain: cargo-fuzz needs nightly
//! and sanitizer builds of the whole engine, which take hours on a small
//! machine.
//!
//! Feedback is cheap and coarse: an input that reaches a signature not seen
//! before (accepted or refused, and the shape of the result or the start of
//! the error message) joins the corpus. A panic or a broken property is a
//! crash; an input running past [`HANG`] is a hang; an abort (a stack
//! overflow, an allocation failure) is caught by a signal handler. Each
//! writes its input under the artifacts folder and fails the run.

mod dict;
mod guard;
mod mutate;
mod speech;
mod targets;

use anyhow::{anyhow, Context, Result};
use guard::{artifact_name, epoch, Live, LIVE};
use mutate::Rng;
use serde_json::{json, Value};
use std::cell::{Cell, RefCell};
use std::collections::HashSet;
use std::hash::{Hash, Hasher};
use std::panic::{self, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering::SeqCst;
use std::sync::Once;
use std::time::{Duration, Instant};
use targets::Target;

/// What a parser made of one input.
pub enum Outcome {
    /// With the shape of the result.
    Accepted(String),
    /// With the error message.
    Refused(String),
}

/// Longest input tried: past every parser's own size limit (Cypher's is
/// 64 KiB), short enough that one execution stays in milliseconds.
const MAX_LEN: usize = 128 * 1024;
/// An input running longer than this is a hang.
pub(crate) const HANG: Duration = Duration::from_secs(10);
/// The stack of the thread that runs the inputs: the default of every
/// spawned thread, where the engine's parsers run in a session.
const STACK: usize = 2 * 1024 * 1024;
/// Corpus entries kept at most; past it new ones replace old ones.
const CORPUS_CAP: usize = 4096;

thread_local! {
    static FUZZING: Cell<bool> = const { Cell::new(false) };
    static LAST_PANIC: RefCell<Option<String>> = const { RefCell::new(None) };
}

/// Panics on a fuzzing thread are recorded, not printed: thousands of
/// expected-looking messages would bury the one that matters. Other
/// threads keep the hook they had.
fn quiet_panics() {
    static HOOK: Once = Once::new();
    HOOK.call_once(|| {
        let previous = panic::take_hook();
        panic::set_hook(Box::new(move |info| {
            if FUZZING.with(Cell::get) {
                LAST_PANIC.with(|p| *p.borrow_mut() = Some(info.to_string()));
            } else {
                previous(info)
            }
        }));
    });
}

#[derive(Debug, Clone, Default)]
pub struct Stats {
    pub target: String,
    pub seconds: f64,
    pub executions: u64,
    pub accepted: u64,
    pub refused: u64,
    pub signatures: usize,
    pub seeds: usize,
    pub corpus: usize,
    pub slowest_ms: f64,
}

impl Stats {
    fn json(&self) -> Value {
        json!({
            "target": self.target, "seconds": (self.seconds * 10.0).round() / 10.0,
            "executions": self.executions,
            "exec_per_s": (self.executions as f64 / self.seconds.max(1e-9)).round(),
            "accepted": self.accepted, "refused": self.refused, "signatures": self.signatures,
            "seeds": self.seeds, "corpus": self.corpus,
            "slowest_ms": (self.slowest_ms * 100.0).round() / 100.0,
        })
    }
}

#[derive(Debug)]
pub struct Crash {
    pub message: String,
    pub input: Vec<u8>,
    pub stats: Stats,
}

/// How long a target runs: wall time for the bench, a count for the tests.
#[derive(Clone, Copy)]
enum Budget {
    Time(Duration),
    #[cfg_attr(not(test), allow(dead_code))]
    Executions(u64),
}

/// The shape of an error message: its plain words, with what it quotes,
/// its numbers, paths and other words made of the input left out, so that
/// "the same kind of refusal" does not depend on the bytes refused (or
/// every input would look new). The first and last lines count (TOML puts
/// the position first and the reason last); the quoted source lines and
/// carets between them do not.
fn normalise(msg: &str) -> String {
    let text: Vec<&str> = msg
        .lines()
        .filter(|l| {
            let t = l
                .trim_start()
                .trim_start_matches(|c: char| c.is_ascii_digit());
            !t.trim().is_empty() && !t.trim_start().starts_with('|')
        })
        .collect();
    // Quotes first, over the whole message: what they quote may hold newlines.
    let mut plain = String::new();
    let (mut quoted, mut escaped) = (None, false);
    let joined = text.join("\n");
    let mut chars = joined.chars().peekable();
    while let Some(c) = chars.next() {
        // A quote inside the quoted bytes (serde leaves backticks as they
        // are) closes nothing: the closing one is followed by punctuation.
        let closes = matches!(
            chars.peek(),
            None | Some(',' | ' ' | ':' | ';' | ')' | '\n')
        );
        match quoted {
            Some(_) if escaped => escaped = false,
            Some(_) if c == '\\' => escaped = true,
            Some(q) if c == q && closes => quoted = None,
            Some(_) => {}
            None if c == '"' || c == '`' => {
                quoted = Some(c);
                plain.push(' ');
            }
            None => plain.push(c),
        }
    }
    let lines: Vec<String> = plain.lines().map(words).collect();
    let mut out = String::new();
    for (i, l) in lines.iter().enumerate() {
        if i == 0 || i + 1 == lines.len() {
            out.extend(l.chars().take(100));
            out.push('|');
        }
    }
    out
}

/// The plain words of a line; anything else is `~`.
fn words(line: &str) -> String {
    let mut words: Vec<&str> = Vec::new();
    for w in line.split_whitespace() {
        let core = w.trim_end_matches([':', ',', ';', '.', ')']);
        let word = if !core.is_empty() && core.chars().all(|c| c.is_ascii_alphabetic()) {
            core
        } else {
            "~"
        };
        if !(word == "~" && words.last() == Some(&"~")) {
            words.push(word);
        }
    }
    words.join(" ")
}

fn signature(o: &Outcome) -> u64 {
    let mut h = std::hash::DefaultHasher::new();
    match o {
        Outcome::Accepted(k) => (true, k).hash(&mut h),
        Outcome::Refused(m) => (false, normalise(m)).hash(&mut h),
    }
    h.finish()
}

/// Fuzz one target on the calling thread; `live`, when given, is told
/// where the running input is (for the watchdog and the abort handler).
fn fuzz(
    target: &Target,
    budget: Budget,
    seed: u64,
    root: &Path,
    live: Option<&Live>,
    progress: bool,
) -> Result<Stats, Box<Crash>> {
    quiet_panics();
    let mut run = (target.make)();
    let mut corpus: Vec<Vec<u8>> = Vec::new();
    let mut seen_inputs = HashSet::new();
    for mut s in (target.seeds)(root) {
        s.truncate(MAX_LEN);
        if seen_inputs.insert(s.clone()) {
            corpus.push(s);
        }
    }
    let mut stats = Stats {
        target: target.name.into(),
        seeds: corpus.len(),
        ..Stats::default()
    };
    let seeds = corpus.clone();
    if corpus.is_empty() {
        corpus.push(Vec::new());
    }
    // One stream per target, so that adding a target changes no other's run.
    let mut rng = Rng(target
        .name
        .bytes()
        .fold(seed, |h, b| h.rotate_left(8) ^ u64::from(b)));
    let mut signatures = HashSet::new();
    let mut cur: Vec<u8> = Vec::with_capacity(MAX_LEN);
    let mut child = Vec::new();
    if let Some(l) = live {
        l.ptr.store(cur.as_mut_ptr(), SeqCst);
    }
    let start = Instant::now();
    let mut next_report = 30.0;
    let mut i = 0usize;
    let result = loop {
        let elapsed = start.elapsed();
        match budget {
            Budget::Time(d) if elapsed >= d => break Ok(()),
            Budget::Executions(n) if stats.executions >= n => break Ok(()),
            _ => {}
        }
        if progress && elapsed.as_secs_f64() >= next_report {
            eprintln!(
                "fuzz: {} {:.0} s, {} executions, {} signatures, corpus {}",
                target.name,
                elapsed.as_secs_f64(),
                stats.executions,
                signatures.len(),
                corpus.len()
            );
            next_report += 30.0;
        }
        // The seeds as they are first, then children of the corpus.
        child.clear();
        if i < seeds.len() {
            child.extend_from_slice(&seeds[i]);
        } else {
            child.extend_from_slice(&corpus[rng.below(corpus.len())]);
            mutate::mutate(&mut rng, &mut child, &corpus, target.dict, MAX_LEN);
        }
        i += 1;
        cur.clear();
        cur.extend_from_slice(&child);
        if let Some(l) = live {
            l.len.store(cur.len(), SeqCst);
            let t = epoch().elapsed().as_millis() as u64 + 1;
            l.started.store(t, SeqCst);
        }
        FUZZING.with(|f| f.set(true));
        let t = Instant::now();
        let out = panic::catch_unwind(AssertUnwindSafe(|| run(&cur)));
        let ms = t.elapsed().as_secs_f64() * 1000.0;
        FUZZING.with(|f| f.set(false));
        if let Some(l) = live {
            l.started.store(0, SeqCst);
        }
        stats.executions += 1;
        stats.slowest_ms = stats.slowest_ms.max(ms);
        let out = match out {
            Ok(o) => o,
            Err(payload) => {
                let message = LAST_PANIC
                    .with(|p| p.borrow_mut().take())
                    .unwrap_or_else(|| {
                        payload
                            .downcast_ref::<String>()
                            .cloned()
                            .or_else(|| payload.downcast_ref::<&str>().map(|s| s.to_string()))
                            .unwrap_or_else(|| "a panic".into())
                    });
                break Err(message);
            }
        };
        match out {
            Outcome::Accepted(_) => stats.accepted += 1,
            Outcome::Refused(_) => stats.refused += 1,
        }
        if signatures.insert(signature(&out)) && i > seeds.len() {
            if corpus.len() < CORPUS_CAP {
                corpus.push(cur.clone());
            } else {
                // Keep the seeds; replace a later find.
                let kept = seeds.len().min(CORPUS_CAP - 1);
                corpus[kept + rng.below(CORPUS_CAP - kept)] = cur.clone();
            }
        }
    };
    if let Some(l) = live {
        l.ptr.store(std::ptr::null_mut(), SeqCst);
        l.len.store(0, SeqCst);
    }
    stats.seconds = start.elapsed().as_secs_f64();
    stats.signatures = signatures.len();
    stats.corpus = corpus.len();
    match result {
        Ok(()) => Ok(stats),
        Err(message) => Err(Box::new(Crash {
            message,
            input: cur,
            stats,
        })),
    }
}

pub fn run(names: &[String], seconds: u64, seed: u64, artifacts: Option<&Path>) -> Result<()> {
    let all = targets::all();
    let chosen: Vec<&Target> = if names.is_empty() {
        all.iter().collect()
    } else {
        names
            .iter()
            .map(|n| {
                all.iter().find(|t| t.name == n).ok_or_else(|| {
                    let known: Vec<_> = all.iter().map(|t| t.name).collect();
                    anyhow!("unknown fuzz target {n:?}; targets: {}", known.join(", "))
                })
            })
            .collect::<Result<_>>()?
    };
    let base = artifacts.map_or_else(|| PathBuf::from("fuzz-artifacts"), Path::to_path_buf);
    let budget = Budget::Time(Duration::from_secs(seconds));
    run_targets(&chosen, budget, seed, &base)
}

/// The targets one after another, each on its own thread, to the first
/// crash.
fn run_targets(chosen: &[&Target], budget: Budget, seed: u64, base: &Path) -> Result<()> {
    // The seeds are the checkout's files, wherever the binary is run from.
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    guard::watchdog();
    guard::catch_aborts();
    println!(
        "{:<9} {:>8} {:>11} {:>8} {:>9} {:>9} {:>10} {:>7} {:>11}",
        "target",
        "seconds",
        "executions",
        "exec/s",
        "accepted",
        "refused",
        "signatures",
        "corpus",
        "slowest_ms"
    );
    let mut done = Vec::new();
    let mut crash = None;
    for &t in chosen {
        let dir = base.join(t.name);
        std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
        *LIVE.target.lock().unwrap() = Some((t.name.to_string(), dir.clone()));
        let abort = std::ffi::CString::new(
            dir.join(format!("abort-{}", std::process::id()))
                .to_string_lossy()
                .into_owned(),
        )?;
        let old = LIVE.abort_path.swap(abort.into_raw(), SeqCst);
        if !old.is_null() {
            // SAFETY: made by CString::into_raw above, in an earlier round.
            drop(unsafe { std::ffi::CString::from_raw(old) });
        }
        let result = std::thread::scope(|s| {
            std::thread::Builder::new()
                .name(format!("fuzz-{}", t.name))
                .stack_size(STACK)
                .spawn_scoped(s, || fuzz(t, budget, seed, &root, Some(&LIVE), true))
                .map(|h| h.join())
        })
        .context("starting the fuzz thread")?
        .map_err(|_| anyhow!("{}: the target panicked while setting up", t.name))?;
        match result {
            Ok(s) => {
                println!(
                    "{:<9} {:>8.1} {:>11} {:>8.0} {:>9} {:>9} {:>10} {:>7} {:>11.2}",
                    s.target,
                    s.seconds,
                    s.executions,
                    s.executions as f64 / s.seconds.max(1e-9),
                    s.accepted,
                    s.refused,
                    s.signatures,
                    s.corpus,
                    s.slowest_ms
                );
                // Nothing found: leave no empty folders behind.
                let _ = std::fs::remove_dir(&dir);
                done.push(s);
            }
            Err(c) => {
                let path = dir.join(artifact_name("crash", &c.input));
                std::fs::write(&path, &c.input)
                    .with_context(|| format!("saving the input to {}", path.display()))?;
                eprintln!(
                    "fuzz: {} crashed after {} executions\ninput: {}\n{}",
                    t.name,
                    c.stats.executions,
                    path.display(),
                    c.message
                );
                crash = Some((t.name, path, c.message.clone()));
                done.push(c.stats);
                break;
            }
        }
    }
    let _ = std::fs::remove_dir(base);
    let executions: u64 = done.iter().map(|s| s.executions).sum();
    println!(
        "{}",
        json!({
            "bench": "fuzz", "seed": seed,
            "seconds_per_target": match budget { Budget::Time(d) => Some(d.as_secs()), _ => None },
            "executions": executions,
            "targets": done.iter().map(Stats::json).collect::<Vec<_>>(),
            "crash": crash.as_ref().map(|(t, p, m)| json!({"target": t, "input": p, "message": m})),
        })
    );
    match crash {
        Some((t, p, _)) => Err(anyhow!("fuzz: {t} crashed; the input is {}", p.display())),
        None => {
            eprintln!(
                "fuzz: {} targets, {executions} executions, no crash",
                done.len()
            );
            Ok(())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// On a thread with the bench's stack, as the bench runs it.
    fn on_fuzz_thread<T: Send>(f: impl FnOnce() -> T + Send) -> T {
        std::thread::scope(|s| {
            std::thread::Builder::new()
                .stack_size(STACK)
                .spawn_scoped(s, f)
                .expect("a thread")
                .join()
                .expect("the harness itself does not panic")
        })
    }

    fn root() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
    }

    /// A parser that panics on any input holding an `x`.
    fn boom() -> Target {
        Target {
            name: "boom",
            dict: &[b"x"],
            seeds: |_| vec![b"aaaa".to_vec()],
            make: || {
                Box::new(|b| {
                    if b.contains(&b'x') {
                        panic!("boom at {}", b.len());
                    }
                    Outcome::Refused("no x".into())
                })
            },
        }
    }

    #[test]
    fn a_panicking_parser_is_reported_with_its_input() {
        let t = boom();
        let r = on_fuzz_thread(|| fuzz(&t, Budget::Executions(100_000), 1, &root(), None, false));
        let c = r.expect_err("the fuzzer finds the x");
        assert!(c.input.contains(&b'x'), "{:?}", c.input);
        assert!(c.message.contains("boom at"), "{}", c.message);
        assert!(c.message.contains("fuzz/mod.rs"), "where: {}", c.message);
        assert!(c.stats.executions >= 1);
    }

    #[test]
    fn a_crash_saves_its_input_and_fails_the_run() {
        let t = boom();
        let dir = std::env::temp_dir().join(format!("tutor-fuzz-test-{}", std::process::id()));
        let r = run_targets(&[&t], Budget::Executions(100_000), 3, &dir);
        let e = r.expect_err("a crash fails the run").to_string();
        assert!(e.contains("boom crashed"), "{e}");
        let saved: Vec<_> = std::fs::read_dir(dir.join("boom"))
            .expect("the target's folder")
            .map(|e| std::fs::read(e.unwrap().path()).unwrap())
            .collect();
        let _ = std::fs::remove_dir_all(&dir);
        assert_eq!(saved.len(), 1);
        assert!(saved[0].contains(&b'x'), "{:?}", saved[0]);
    }

    #[test]
    fn every_parser_survives_a_short_run() {
        let all = targets::all();
        let stats = on_fuzz_thread(|| {
            all.iter()
                .map(|t| {
                    fuzz(t, Budget::Executions(300), 42, &root(), None, false)
                        .unwrap_or_else(|c| panic!("{}: {} on {:?}", t.name, c.message, c.input))
                })
                .collect::<Vec<_>>()
        });
        for s in &stats {
            assert_eq!(s.executions, 300, "{}", s.target);
            assert!(s.seeds > 0, "{} has seeds", s.target);
            assert!(s.signatures > 1, "{}: {s:?}", s.target);
            assert!(s.accepted > 0, "{}: the seeds parse: {s:?}", s.target);
        }
    }

    #[test]
    fn refusals_differ_by_kind_not_by_the_bytes_quoted() {
        assert_eq!(
            normalise("x.jsonl:3: meta.facts.hobbes: unknown field \"a\\\"b\" at 1:17"),
            normalise("x.jsonl:12: meta.facts.k[urr: unknown field \"zz\" at 3:2")
        );
        assert_ne!(
            normalise("unknown key \"abc\""),
            normalise("unknown action \"abc\"")
        );
        assert_eq!(
            normalise("TOML parse error at line 1, column 2\n  |\n1 | x\"\n  | ^\nexpected `=`"),
            "TOML parse error at line ~ column ~|expected|"
        );
    }
}
