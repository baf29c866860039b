//! `tutor eval qa`: the study's questions through each retrieval method,
//! scored exactly and for faithfulness (two modes) by a local judge, written
//! as `report.md`, `results.csv` and SVG charts.

use crate::wiring::embed::{load_embedder, EmbedArgs};
use crate::wiring::engine::{load_llm, load_llm_for_questions, model_path, EngineArgs};
use crate::wiring::home::Home;
use anyhow::{anyhow, bail, Context, Result};
use clap::builder::TypedValueParser as _;
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::time::Instant;
use tutor_engine::eval::bio::Bio;
use tutor_engine::eval::harness::{run_one, QaSetup};
use tutor_engine::eval::questions::{
    load_external, population_questions, user_questions, Question, Scope,
};
use tutor_engine::eval::report::{self, ReportMeta, ResultRow};
use tutor_engine::eval::truth::{read_record, Record};
use tutor_engine::llm::LanguageModel;
use tutor_engine::memory::qa::Method;
use tutor_engine::memory::Memory;
use tutor_engine::shared::Shared;
use tutor_engine::trainer::PoseLibrary;

#[derive(Args)]
pub struct QaArgs {
    /// The study folder written by `tutor eval study` [default: $TUTOR_HOME/eval/study]
    #[arg(long)]
    pub study: Option<PathBuf>,
    /// all, or a comma-separated list of rag, naive-graph, graph-query, hybrid
    #[arg(long, default_value = "all")]
    pub methods: String,
    /// Output folder [default: $TUTOR_HOME/eval/qa]
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Picks the population questions' pairs
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// A few questions of each scope, for CI and a first look
    #[arg(long)]
    pub quick: bool,
    /// External questions: a JSON list of {question, ground_truth, category, user?, type?}
    #[arg(long)]
    pub questions: Option<PathBuf>,
    /// A memory dataset folder to ingest and ask about instead of the study's memory
    #[arg(long, requires = "questions")]
    pub memories: Option<PathBuf>,
    /// A folder of summaries in the paper's layouts with a `truth.json`
    /// (`data/fixtures/paper/held`): ingested, and asked population questions
    /// and user questions that name the person (no --user), truth computed
    /// from the file
    #[arg(long, conflicts_with_all = ["questions", "memories", "study"])]
    pub paper: Option<PathBuf>,
    /// The judge model (GGUF) [default: the manifest's quality model, qwen2.5-coder-1.5b-instruct]
    #[arg(long)]
    pub judge_model: Option<PathBuf>,
    /// The judge model by manifest id
    #[arg(long, conflicts_with = "judge_model")]
    pub judge_model_id: Option<String>,
    /// Exact scores only: no faithfulness judge
    #[arg(long)]
    pub no_judge: bool,
    /// Summary chunks retrieved by rag and hybrid
    #[arg(long, default_value_t = 4)]
    pub k: usize,
    /// Lines of the retrieved sessions the model reads when it answers
    /// (rag, hybrid): the ones nearest the question; 0 gives it the chunks
    /// whole, as the paper's baseline did
    #[arg(long, default_value_t = tutor_engine::memory::rag::focus::LINES)]
    pub lines: usize,
    /// Queries the model may write for graph-query and hybrid, 1 to 5,
    /// each after seeing the error of the one before (2: the behaviour
    /// before 2026-12-25, whose second query was never valid when measured)
    #[arg(long, default_value_t = tutor_engine::memory::qa::QUERY_ATTEMPTS, value_parser = clap::value_parser!(u8).range(1..=5).map(usize::from))]
    pub query_attempts: usize,
    #[command(flatten)]
    pub embed: EmbedArgs,
    #[command(flatten)]
    pub engine: EngineArgs,
}

pub const DEFAULT_JUDGE: &str = "qwen2.5-coder-1.5b-instruct";

fn methods(s: &str) -> Result<Vec<Method>> {
    if s == "all" {
        return Ok(Method::ALL.to_vec());
    }
    s.split(',')
        .map(|m| m.trim().parse::<Method>().map_err(|e| anyhow!(e)))
        .collect()
}

#[derive(serde::Deserialize)]
struct StudyUser {
    bio: Bio,
    session_dir: Option<String>,
}

fn records(study: &Path) -> Result<(Vec<Record>, Value)> {
    let path = study.join("study.json");
    let text = std::fs::read_to_string(&path)
        .with_context(|| format!("reading {}; run `tutor eval study` first", path.display()))?;
    let v: Value =
        serde_json::from_str(&text).with_context(|| format!("{}: not JSON", path.display()))?;
    let users: Vec<StudyUser> = serde_json::from_value(v["users"].clone())
        .with_context(|| format!("{}: users", path.display()))?;
    let mut out = Vec::new();
    for u in users {
        let Some(dir) = u.session_dir else {
            eprintln!(
                "note: {} has no session (it failed); left out of the questions",
                u.bio.name
            );
            continue;
        };
        out.push(read_record(u.bio, Path::new(&dir))?);
    }
    Ok((out, v))
}

/// A handful of each scope: the first users' key templates, one population
/// question per category kind.
fn quick_pick(qs: Vec<Question>) -> Vec<Question> {
    let mut users: Vec<String> = Vec::new();
    let mut out = Vec::new();
    for q in &qs {
        if q.scope == Scope::User {
            let u = q.user.clone().unwrap_or_default();
            if !users.contains(&u) {
                users.push(u.clone());
            }
            if users.iter().position(|x| *x == u) == Some(0)
                && ["sports", "poses_completed", "training_level"].contains(&q.category.as_str())
            {
                out.push(q.clone());
            }
        }
    }
    for c in [
        "count_sport",
        "co_interest",
        "level_success_rate",
        "best_performer",
    ] {
        if let Some(q) = qs.iter().find(|q| q.category == c) {
            out.push(q.clone());
        }
    }
    out
}

fn judge_path(home: &Home, args: &QaArgs) -> Result<PathBuf> {
    let mut e = args.engine.clone();
    e.model = args.judge_model.clone();
    e.model_id = Some(
        args.judge_model_id
            .clone()
            .unwrap_or_else(|| DEFAULT_JUDGE.into()),
    );
    if e.model.is_some() {
        e.model_id = None;
    }
    model_path(home, &e).map_err(|err| {
        anyhow!("{err:#}\n(the judge defaults to {DEFAULT_JUDGE}: `tutor models fetch --with quality`, or choose one with --judge-model-id, or --no-judge)")
    })
}

/// A fresh home under `out` with `dir` ingested into it (the extractor is
/// the answering model, for summaries the code does not read).
fn ingest_fresh(
    out: &Path,
    dir: &Path,
    answerer: &Shared<dyn LanguageModel>,
    embedder: &mut Option<Box<dyn tutor_engine::memory::embed::Embedder>>,
) -> Result<(PathBuf, Memory)> {
    let root = out.join("home");
    if root.exists() {
        std::fs::remove_dir_all(&root)?;
    }
    let mut mem = Memory::open(&root, embedder.as_deref(), &PoseLibrary::embedded())?;
    let mut llm = answerer.clone();
    let mut ex = tutor_engine::memory::graph::extract::LlmExtractor { llm: &mut llm };
    let emb = embedder
        .as_mut()
        .map(|e| e.as_mut() as &mut dyn tutor_engine::memory::embed::Embedder);
    let r = mem.ingest(&[dir.to_path_buf()], &mut ex, emb, &mut |_| {})?;
    eprintln!(
        "ingested {} sessions from {} ({} failed)",
        r.outcomes.len(),
        dir.display(),
        r.failed()
    );
    Ok((root, mem))
}

pub fn run(home: &Home, args: QaArgs) -> Result<()> {
    let started = Instant::now();
    let mut stages: Vec<(String, f64)> = Vec::new();
    let methods = methods(&args.methods)?;
    let study_dir = args
        .study
        .clone()
        .unwrap_or_else(|| super::study::default_out(home));
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| home.root.join("eval/qa"));
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;

    let t = Instant::now();
    let needs_rag = methods
        .iter()
        .any(|m| matches!(m, Method::Rag | Method::Hybrid));
    let mut embedder = if needs_rag {
        Some(load_embedder(home, &args.embed)?)
    } else {
        None
    };
    let answer_path = if args.engine.fake_llm.is_some() {
        None
    } else {
        Some(model_path(home, &args.engine)?)
    };
    let answerer = Shared::new(load_llm_for_questions(home, &args.engine, true)?);
    let judge: Option<Shared<dyn LanguageModel>> = if args.no_judge {
        None
    } else if args.engine.fake_llm.is_some() {
        Some(answerer.clone())
    } else {
        let jp = judge_path(home, &args)?;
        if Some(&jp) == answer_path.as_ref() {
            Some(answerer.clone())
        } else {
            let mut e = args.engine.clone();
            e.model = Some(jp);
            e.model_id = None;
            Some(Shared::new(load_llm(home, &e)?))
        }
    };
    stages.push(("load models".into(), t.elapsed().as_secs_f64()));

    let t = Instant::now();
    let (memory_root, study, questions, people) = if let Some(dir) = &args.paper {
        let (root, mem) = ingest_fresh(&out, dir, &answerer, &mut embedder)?;
        let tpath = dir.join("truth.json");
        let truth: Value = serde_json::from_str(
            &std::fs::read_to_string(&tpath)
                .with_context(|| format!("reading {}", tpath.display()))?,
        )
        .with_context(|| format!("{}: not JSON", tpath.display()))?;
        let people = tutor_engine::eval::paper::people(&truth, &mem.resolver);
        let mut qs = tutor_engine::eval::paper::population(&people);
        qs.extend(tutor_engine::eval::paper::user(&people));
        if args.quick {
            qs = qs.into_iter().step_by(5).collect();
        }
        let names = people.iter().map(|p| p.name.clone()).collect();
        (root, None, qs, names)
    } else if let Some(mem_dir) = &args.memories {
        let (root, mem) = ingest_fresh(&out, mem_dir, &answerer, &mut embedder)?;
        let qs = load_external(args.questions.as_deref().expect("clap requires it"))?;
        let g = mem.graph.graph();
        let people: Vec<String> = g
            .with_label("Person")
            .iter()
            .map(|n| g.nodes[*n].name().to_string())
            .collect();
        (root, None, qs, people)
    } else {
        let (recs, study) = records(&study_dir)?;
        if recs.is_empty() {
            bail!(
                "the study in {} has no completed session to ask about",
                study_dir.display()
            );
        }
        let mut qs = match &args.questions {
            Some(f) => load_external(f)?,
            None => {
                let mut q = user_questions(&recs);
                q.extend(population_questions(&recs, args.seed));
                q
            }
        };
        if args.quick {
            qs = quick_pick(qs);
        }
        let people = recs.iter().map(|r| r.name.clone()).collect();
        (study_dir.join("home"), Some(study), qs, people)
    };
    // Questions only read: no writer lock, so a study's home can be asked
    // while something else writes elsewhere, and a deleted index is refused.
    let memory = Memory::open_read(&memory_root, embedder.as_deref(), &PoseLibrary::embedded())?;
    stages.push((
        "questions and ground truth".into(),
        t.elapsed().as_secs_f64(),
    ));
    let qjson = serde_json::to_string_pretty(&questions)?;
    tutor_engine::memory::dataset::write_atomic(&out.join("questions.json"), qjson.as_bytes())?;

    let total = (questions.len() * methods.len()) as u64;
    let bar = ProgressBar::new(total);
    bar.set_style(
        ProgressStyle::with_template(
            "{elapsed_precise} [{bar:30}] {pos}/{len} answers  eta {eta}  {msg}",
        )
        .expect("a valid template")
        .progress_chars("=> "),
    );
    let mut ans = answerer.clone();
    let mut jud = judge.clone();
    let mut setup = QaSetup {
        answerer: &mut ans,
        judge: jud.as_mut().map(|j| j as &mut dyn LanguageModel),
        memory: &memory,
        embedder: embedder
            .as_mut()
            .map(|e| e.as_mut() as &mut dyn tutor_engine::memory::embed::Embedder),
        k: args.k,
        lines: args.lines,
        query_attempts: args.query_attempts,
        people,
    };
    let mut rows: Vec<ResultRow> = Vec::new();
    let t = Instant::now();
    for q in &questions {
        for m in &methods {
            bar.set_message(format!("{} {}", m.as_str(), q.id));
            rows.push(run_one(&mut setup, q, *m));
            bar.inc(1);
        }
        // Partial results survive an interrupted run.
        tutor_engine::memory::dataset::write_atomic(
            &out.join("results.csv"),
            report::csv(&rows).as_bytes(),
        )?;
    }
    bar.finish_and_clear();
    let answering: f64 = rows.iter().map(|r| r.answer_ms).sum::<f64>() / 1000.0;
    let judging: f64 = rows.iter().map(|r| r.judge_ms).sum::<f64>() / 1000.0;
    stages.push(("answering".into(), answering));
    stages.push(("judging".into(), judging));
    stages.push(("questions x methods".into(), t.elapsed().as_secs_f64()));

    let mut charts = Vec::new();
    let names: Vec<String> = methods.iter().map(|m| m.as_str().to_string()).collect();
    let agg = report::by_method(&rows);
    let get = |m: &Method, sc: Scope| {
        agg.get(&(m.as_str().to_string(), sc))
            .cloned()
            .unwrap_or_default()
    };
    for (sc, file, title) in [
        (
            Scope::User,
            "faithfulness_user.svg",
            "Faithfulness, user questions",
        ),
        (
            Scope::Population,
            "faithfulness_population.svg",
            "Faithfulness, population questions",
        ),
    ] {
        let paper: Vec<Option<f64>> = methods
            .iter()
            .map(|m| report::paper(m.as_str()).map(|p| if sc == Scope::User { p.0 } else { p.1 }))
            .collect();
        let reference: Vec<Option<f64>> = methods
            .iter()
            .map(|m| get(m, sc).faith_reference.mean)
            .collect();
        let grounded: Vec<Option<f64>> = methods
            .iter()
            .map(|m| get(m, sc).faith_grounded.mean)
            .collect();
        super::charts::grouped_bars(
            &out.join(file),
            title,
            &names,
            &[
                ("paper", paper),
                ("ours, vs ground truth", reference),
                ("ours, grounded", grounded),
            ],
        )?;
        charts.push(file.to_string());
    }
    let ua: Vec<Option<f64>> = methods
        .iter()
        .map(|m| get(m, Scope::User).accuracy.mean)
        .collect();
    let pa: Vec<Option<f64>> = methods
        .iter()
        .map(|m| get(m, Scope::Population).accuracy.mean)
        .collect();
    super::charts::grouped_bars(
        &out.join("accuracy.svg"),
        "Exact accuracy, countable questions",
        &names,
        &[("user", ua), ("population", pa)],
    )?;
    charts.push("accuracy.svg".into());

    let info = |l: &Shared<dyn LanguageModel>| l.0.borrow().info().name;
    let mut setup_lines = vec![
        (
            "answer model".to_string(),
            format!("{} ({} threads)", info(&answerer), args.engine.threads),
        ),
        (
            "judge model".to_string(),
            judge
                .as_ref()
                .map(info)
                .unwrap_or_else(|| "none (--no-judge)".into()),
        ),
        (
            "questions".to_string(),
            format!(
                "{} user, {} population{}",
                questions.iter().filter(|q| q.scope == Scope::User).count(),
                questions
                    .iter()
                    .filter(|q| q.scope == Scope::Population)
                    .count(),
                if args.quick { " (--quick)" } else { "" }
            ),
        ),
        ("methods".to_string(), names.join(", ")),
        (
            "retrieved chunks (rag, hybrid)".to_string(),
            args.k.to_string(),
        ),
        ("seed".to_string(), args.seed.to_string()),
        ("memory".to_string(), memory_root.display().to_string()),
    ];
    if let Some(q) = &args.questions {
        setup_lines.push(("question file".into(), q.display().to_string()));
    }
    let meta = ReportMeta {
        title: "tutor: the virtual study, retrieval evaluation".into(),
        setup: setup_lines,
        study: study.as_ref().map(super::study::study_markdown),
        wall_s: started.elapsed().as_secs_f64(),
        stages,
        charts,
    };
    let md = report::markdown(&meta, &rows, &methods);
    tutor_engine::memory::dataset::write_atomic(&out.join("report.md"), md.as_bytes())?;
    tutor_engine::memory::dataset::write_atomic(
        &out.join("results.csv"),
        report::csv(&rows).as_bytes(),
    )?;
    let summary: serde_json::Map<String, Value> = agg
        .iter()
        .map(|((m, sc), a)| {
            (
                format!("{m}/{}", sc.as_str()),
                serde_json::to_value(a).expect("serialises"),
            )
        })
        .collect();
    println!(
        "{}",
        serde_json::json!({"out": out.display().to_string(), "rows": rows.len(), "wall_s": meta.wall_s, "summary": summary})
    );
    Ok(())
}
