//! `tutor eval study`: every synthetic user talks to the tutor through the
//! user simulator; their memory datasets are written and ingested into the
//! study's own home (`OUT/home`), and `OUT/study.json` records what happened.

use crate::wiring::embed::{load_embedder, EmbedArgs};
use crate::wiring::engine::{build_manager, load_llm, trainer_config, EngineArgs};
use crate::wiring::home::Home;
use anyhow::{Context, Result};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::{json, Value};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;
use tutor_engine::eval::bio::{load_dir, Bio};
use tutor_engine::eval::simulator::UserSimulator;
use tutor_engine::eval::study::{drive, SimOpts};
use tutor_engine::memory::graph::ingest::Outcome;
use tutor_engine::session::{IngestTarget, Percentiles, Runner, SessionConfig};
use tutor_engine::SessionEvent;

#[derive(Args)]
pub struct StudyArgs {
    /// Folder of bios (TOML)
    #[arg(long, default_value = "data/users")]
    pub users: PathBuf,
    /// Seeds the pose outcomes and the models' sampling
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Output folder [default: $TUTOR_HOME/eval/study]
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Few users (2), for CI and a first look
    #[arg(long)]
    pub quick: bool,
    /// Only the first N users
    #[arg(long)]
    pub limit: Option<usize>,
    /// User turns per session at most
    #[arg(long, default_value_t = 16)]
    pub max_turns: usize,
    /// The simulator's GGUF model [default: the tutor's model, loaded a second time]
    #[arg(long)]
    pub sim_model: Option<PathBuf>,
    /// The simulator's model by manifest id
    #[arg(long, conflicts_with = "sim_model")]
    pub sim_model_id: Option<String>,
    #[command(flatten)]
    pub embed: EmbedArgs,
    #[command(flatten)]
    pub engine: EngineArgs,
}

pub fn default_out(home: &Home) -> PathBuf {
    home.root.join("eval/study")
}

/// Start from nothing: the study's home, logs and record from an earlier run go.
fn fresh(out: &Path) -> Result<()> {
    for sub in ["home", "sessions"] {
        let p = out.join(sub);
        if p.exists() {
            std::fs::remove_dir_all(&p).with_context(|| format!("removing {}", p.display()))?;
        }
    }
    for f in ["study.json", "study.md", "study.partial.json"] {
        let _ = std::fs::remove_file(out.join(f));
    }
    std::fs::create_dir_all(out.join("sessions"))
        .with_context(|| format!("creating {}", out.display()))?;
    Ok(())
}

/// Module failures of one session, as the paper's architecture success counts them.
fn failures(
    bio: &Bio,
    report: &tutor_engine::session::SessionReport,
    closed: bool,
    sim_errors: usize,
) -> Vec<String> {
    let mut f = Vec::new();
    let heard = report.user.as_deref().unwrap_or("");
    if !heard.eq_ignore_ascii_case(bio.first_name()) && !heard.eq_ignore_ascii_case(&bio.name) {
        f.push(format!("identify: the tutor took the name {heard:?}"));
    }
    if !closed {
        f.push("goodbye: the session did not close within the turn budget".into());
    }
    if !report.summary_written {
        f.push(format!(
            "summary: {}",
            report.summary_error.clone().unwrap_or_default()
        ));
    }
    match &report.ingest {
        None if report.summary_written => f.push("ingest: not run".into()),
        // The error as a JSON string (quoted), as the study always wrote it.
        Some(SessionEvent::IngestError { error, .. }) => {
            f.push(format!("ingest: {}", Value::from(error.as_str())))
        }
        Some(SessionEvent::Ingest { outcomes, .. }) => {
            let failed = outcomes
                .iter()
                .filter(|o| matches!(o, Outcome::Failed { .. }))
                .count();
            if failed > 0 {
                f.push(format!("ingest: {failed} session(s) failed"));
            }
        }
        Some(_) | None => {}
    }
    if sim_errors > 0 {
        f.push(format!("simulator: {sim_errors} failed replies"));
    }
    f
}

pub fn run(home: &Home, args: StudyArgs) -> Result<()> {
    let started = Instant::now();
    let out = args.out.clone().unwrap_or_else(|| default_out(home));
    let mut bios = load_dir(&args.users)?;
    let limit = args.limit.or(args.quick.then_some(2));
    if let Some(n) = limit {
        bios.truncate(n);
    }
    fresh(&out)?;
    let study_home = out.join("home");
    let memories = study_home.join("memories");
    std::fs::create_dir_all(&memories)?;

    let load_t = Instant::now();
    let tutor_llm = tutor_engine::shared::Shared::new(crate::wiring::engine::load_llm_seeded(
        home,
        &args.engine,
        args.seed,
    )?);
    let mut sim_args = args.engine.clone();
    if args.sim_model.is_some() || args.sim_model_id.is_some() {
        sim_args.model = args.sim_model.clone();
        sim_args.model_id = args.sim_model_id.clone();
    }
    let mut sim_llm = if sim_args.fake_llm.is_some() {
        load_llm(home, &sim_args)?
    } else {
        crate::wiring::engine::load_llm_seeded(home, &sim_args, args.seed.wrapping_add(1))?
    };
    let embedder = tutor_engine::shared::Shared::new(load_embedder(home, &args.embed)?);
    let load_s = load_t.elapsed().as_secs_f64();
    let tutor_model = tutor_llm.0.borrow().info().name;
    let sim_model = sim_llm.info().name;

    let bar = ProgressBar::new(bios.len() as u64);
    bar.set_style(
        ProgressStyle::with_template("{elapsed_precise} [{bar:30}] {pos}/{len} users  {msg}")
            .expect("a valid template")
            .progress_chars("=> "),
    );
    let opts = SimOpts {
        max_turns: args.max_turns,
        trainer: trainer_config(&args.engine),
    };
    let mut users: Vec<Value> = Vec::new();
    let mut all_latency = Vec::new();
    let (mut judged, mut right) = (0usize, 0usize);
    let mut failure_kinds: BTreeMap<String, usize> = BTreeMap::new();
    let (mut completed, mut architecture_ok) = (0usize, 0usize);
    // Each summary's fields against what the simulated person told.
    let mut fields = tutor_engine::eval::dialogues::DialogueReport::default();
    for bio in &bios {
        let t = Instant::now();
        bar.set_message(bio.name.clone());
        let log_path = out
            .join("sessions")
            .join(bio.file_name().replace(".toml", ".jsonl"));
        let mut log = std::io::BufWriter::new(std::fs::File::create(&log_path)?);
        let mut turn = 0usize;
        let name = bio.name.clone();
        let bar2 = bar.clone();
        let mut emit = |ev: &SessionEvent| {
            let _ = writeln!(log, "{ev}");
            if let SessionEvent::Turn { stage, .. } = ev {
                turn += 1;
                bar2.set_message(format!("{name}: turn {turn}, {stage}"));
            }
        };
        let manager = build_manager(
            &args.engine,
            &study_home,
            Box::new(tutor_llm.clone()),
            Some(bio.language),
        )?;
        let runner = Runner::new(
            manager,
            SessionConfig {
                memories: memories.clone(),
                trainer: opts.trainer.clone(),
                summary_attempts: 3,
                second_reader: args.engine.second_reader == crate::wiring::engine::Toggle::On,
            },
            &mut emit,
        )?
        .with_oracle(tutor_engine::eval::oracle::expected)
        .ingest_into(IngestTarget {
            home: study_home.clone(),
            embedder: Some(Box::new(embedder.clone())),
        });
        let mut runner = runner;
        let mut sim = UserSimulator::new(sim_llm.as_mut(), bio.clone(), args.seed);
        let outcome =
            drive(&mut runner, &mut sim, &opts).and_then(|log| Ok((log, runner.finish()?)));
        let draws = sim.draws.clone();
        let forced_facts = sim.forced_facts;
        let stated = sim.stated();
        let stated_json = json!(stated);
        let entry = match outcome {
            Ok((simlog, report)) => {
                let f = failures(bio, &report, simlog.closed, simlog.simulator_errors.len());
                for x in &f {
                    *failure_kinds
                        .entry(x.split(':').next().unwrap_or("").to_string())
                        .or_default() += 1;
                }
                architecture_ok += f.is_empty() as usize;
                completed += (simlog.closed && report.summary_written) as usize;
                judged += report.oracle_judged;
                right += report.oracle_matched;
                let summary =
                    Path::new(&report.session_dir).join(tutor_engine::memory::dataset::SUMMARY);
                let mut written = std::fs::read_to_string(&summary)
                    .map(|t| tutor_engine::memory::dataset::summary::fields(&t))
                    .unwrap_or_default();
                // The person's reactions to their poses are real difficulties
                // and feedback that no bio states: only the profile is scored.
                written.retain(|k, _| {
                    [
                        "current_sports",
                        "hobbies",
                        "past_sports",
                        "yoga_experience",
                    ]
                    .contains(&k.as_str())
                });
                if report.summary_written {
                    fields.add_summary(&stated, &written);
                }
                if let Ok(text) = std::fs::read_to_string(
                    Path::new(&report.session_dir).join(tutor_engine::memory::dataset::SESSION_LOG),
                ) {
                    for l in text.lines() {
                        if let Ok(SessionEvent::Turn { latency_ms, .. }) =
                            serde_json::from_str::<SessionEvent>(l)
                        {
                            all_latency.push(latency_ms);
                        }
                    }
                }
                json!({"bio": bio, "recorded_name": report.user, "session_dir": report.session_dir,
                    "closed": simlog.closed, "user_turns": simlog.user_turns, "failures": f,
                    "draws": draws, "simulator_ms": Percentiles::of(&simlog.simulator_ms),
                    "simulator_forced_facts": forced_facts, "stated": stated_json,
                    "report": report, "wall_s": t.elapsed().as_secs_f64()})
            }
            Err(e) => {
                *failure_kinds.entry("session".into()).or_default() += 1;
                json!({"bio": bio, "failures": [format!("session: {e}")], "draws": draws,
                    "wall_s": t.elapsed().as_secs_f64()})
            }
        };
        users.push(entry);
        // What is done survives an interrupted study.
        let partial = json!({"seed": args.seed, "partial": true, "users": users});
        tutor_engine::memory::dataset::write_atomic(
            &out.join("study.partial.json"),
            serde_json::to_string_pretty(&partial)?.as_bytes(),
        )?;
        bar.inc(1);
    }
    bar.finish_and_clear();
    let n = bios.len();
    let lat = Percentiles::of(&all_latency);
    let summary = json!({
        "users": n, "sessions_completed": completed,
        "interaction_success": if judged == 0 { 0.0 } else { right as f64 / judged as f64 },
        "turns_judged": judged, "turns_right": right,
        "architecture_success": architecture_ok as f64 / n.max(1) as f64,
        "module_failures": failure_kinds, "turn_latency_ms": lat,
        "wall_s": started.elapsed().as_secs_f64(), "model_load_s": load_s,
        "summary_fields": {
            "recall": fields.field_recall(), "precision": fields.field_precision(),
            "per_field": fields.fields.iter().map(|(k, f)| (k.clone(), json!({
                "found": f.found, "stated": f.stated, "supported": f.supported, "written": f.written,
            }))).collect::<serde_json::Map<String, Value>>(),
        },
    });
    let study = json!({"seed": args.seed, "users_dir": args.users.display().to_string(),
        "tutor_model": tutor_model, "simulator_model": sim_model, "threads": args.engine.threads,
        "max_turns": args.max_turns, "summary": summary, "users": users});
    tutor_engine::memory::dataset::write_atomic(
        &out.join("study.json"),
        serde_json::to_string_pretty(&study)?.as_bytes(),
    )?;
    tutor_engine::memory::dataset::write_atomic(
        &out.join("study.md"),
        study_markdown(&study).as_bytes(),
    )?;
    let _ = std::fs::remove_file(out.join("study.partial.json"));
    println!(
        "{}",
        serde_json::to_string(&json!({"out": out.display().to_string(), "summary": summary}))?
    );
    Ok(())
}

/// The study section of the report.
pub fn study_markdown(study: &Value) -> String {
    let s = &study["summary"];
    let pct = |v: &Value| format!("{:.0}%", v.as_f64().unwrap_or(0.0) * 100.0);
    let mut md = String::from("## The study run\n\n");
    md.push_str(&format!(
        "- users: {}, sessions completed (closed and summarised): {}\n- interaction success (stage oracle, every tutor turn): {} ({} of {} turns); the paper: 100% over 10 real users\n- architecture success (sessions with no module failure): {}; the paper: 60%\n- tutor turn latency: median {:.0} ms, p95 {:.0} ms (paper: 1.1 ± 0.26 s on cloud GPT-3.5)\n- tutor model: {}, simulator model: {}, threads: {}, seed: {}\n- study wall time: {:.0} s ({:.1} min)\n",
        s["users"], s["sessions_completed"], pct(&s["interaction_success"]), s["turns_right"], s["turns_judged"],
        pct(&s["architecture_success"]), s["turn_latency_ms"]["median"].as_f64().unwrap_or(0.0),
        s["turn_latency_ms"]["p95"].as_f64().unwrap_or(0.0), study["tutor_model"].as_str().unwrap_or(""),
        study["simulator_model"].as_str().unwrap_or(""), study["threads"], study["seed"],
        s["wall_s"].as_f64().unwrap_or(0.0), s["wall_s"].as_f64().unwrap_or(0.0) / 60.0
    ));
    let f = &s["summary_fields"];
    if f.is_object() {
        md.push_str(&format!(
            "- summary fields against what the simulated users told: recall {:.3}, precision {:.3}",
            f["recall"].as_f64().unwrap_or(0.0),
            f["precision"].as_f64().unwrap_or(0.0)
        ));
        if let Some(per) = f["per_field"].as_object() {
            let parts: Vec<String> = per
                .iter()
                .map(|(k, v)| {
                    format!(
                        "{k} {}/{} found, {}/{} supported",
                        v["found"], v["stated"], v["supported"], v["written"]
                    )
                })
                .collect();
            md.push_str(&format!(" ({})", parts.join("; ")));
        }
        md.push('\n');
    }
    if let Some(m) = s["module_failures"].as_object().filter(|m| !m.is_empty()) {
        md.push_str("- module failures: ");
        md.push_str(
            &m.iter()
                .map(|(k, v)| format!("{k} {v}"))
                .collect::<Vec<_>>()
                .join(", "),
        );
        md.push('\n');
    }
    md
}
