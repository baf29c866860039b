//! Question answering over long-term memory with the four methods the study
//! compares: the graph as text (naive-graph), an LLM-written Cypher query
//! (graph-query), retrieved summary chunks (rag), and both (hybrid).

use crate::llm::{Grammar, LanguageModel, LlmError, Message, Role, SampleOpts};
use crate::memory::embed::Embedder;
use crate::memory::graph::cypher::{self, QueryOpts};
use crate::memory::graph::render;
use crate::memory::graph::schema::Schema;
use crate::memory::rag::{focus, RagError};
use crate::memory::Memory;
use crate::memory::{from_rows, planner};
use serde_json::Value;
use std::collections::BTreeMap;
use std::time::Instant;

const CYPHER_PROMPT: &str = include_str!("../../../prompts/qa/cypher.md");
const ANSWER_PROMPT: &str = include_str!("../../../prompts/qa/answer.md");
/// Context given to the answering model at most, in characters (about 2,500
/// tokens): a whole graph of many users does not fit, which is the naive
/// method's known weakness; the cut is reported.
pub const MAX_CONTEXT_CHARS: usize = 10_000;
/// Query result rows shown to the answering model.
const MAX_ROWS_IN_CONTEXT: usize = 40;

#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    NaiveGraph,
    GraphQuery,
    Rag,
    Hybrid,
}

impl Method {
    pub const ALL: [Method; 4] = [
        Method::Rag,
        Method::NaiveGraph,
        Method::GraphQuery,
        Method::Hybrid,
    ];

    pub fn as_str(self) -> &'static str {
        match self {
            Method::NaiveGraph => "naive-graph",
            Method::GraphQuery => "graph-query",
            Method::Rag => "rag",
            Method::Hybrid => "hybrid",
        }
    }
}

impl std::str::FromStr for Method {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Method::ALL
            .into_iter()
            .find(|m| m.as_str() == s)
            .ok_or_else(|| {
                format!("unknown method {s:?}; methods: rag, naive-graph, graph-query, hybrid")
            })
    }
}

#[derive(Debug, thiserror::Error)]
pub enum QaError {
    #[error(transparent)]
    Llm(#[from] LlmError),
    #[error(transparent)]
    Rag(#[from] RagError),
    #[error(transparent)]
    Embed(#[from] crate::memory::embed::EmbedError),
    #[error("method {0} needs the RAG index and the embedding model; run `tutor models fetch`")]
    NoRag(&'static str),
    #[error("no person called {0:?} in memory")]
    UnknownUser(String),
}

#[derive(Debug, Clone)]
pub struct AskOpts {
    pub method: Method,
    pub user: Option<String>,
    /// Chunks retrieved by rag and hybrid.
    pub k: usize,
    pub history: bool,
    /// Lines of the retrieved sessions the model reads when it answers
    /// (rag, hybrid); 0: the retrieved chunks whole, as the paper's baseline
    /// gave them.
    pub lines: usize,
    /// Queries the model may write for graph-query and hybrid, each after
    /// seeing the error of the one before.
    pub query_attempts: usize,
}

impl AskOpts {
    /// A question about everyone with `tutor ask`'s defaults, for callers
    /// that have no flags of their own (the console, tests).
    pub fn defaults(method: Method) -> Self {
        AskOpts {
            method,
            user: None,
            k: 4,
            history: false,
            lines: focus::LINES,
            query_attempts: QUERY_ATTEMPTS,
        }
    }
}

/// One query by default. On 20 questions outside the planner's shapes
/// (2026-12-25), the 0.5B's second query, written after seeing its
/// first one's error, was valid 0 times in 8, and it took ~3 s each time.
pub const QUERY_ATTEMPTS: usize = 1;

#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct Answer {
    pub answer: String,
    pub method: String,
    pub context: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub query: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rows: Option<Vec<Value>>,
    /// The error of the last query attempt when no query ran.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub query_error: Option<String>,
    pub query_attempts: usize,
    pub context_truncated: bool,
    pub timings_ms: BTreeMap<String, f64>,
}

fn ms(t: Instant) -> f64 {
    (t.elapsed().as_secs_f64() * 1e4).round() / 10.0
}

fn cut(s: &str, max: usize) -> (String, bool) {
    if s.chars().count() <= max {
        (s.to_string(), false)
    } else {
        (s.chars().take(max).collect(), true)
    }
}

/// The Cypher-writing prompt, with the schema generated from `data/graph/schema.toml`.
pub fn cypher_prompt() -> String {
    CYPHER_PROMPT.replace("{schema}", &Schema::embedded().prompt_text())
}

/// Ask the model for a query; parse and validate it; on an error, show the
/// model the error and ask again, up to `attempts` queries in all.
pub fn write_query(
    llm: &mut dyn LanguageModel,
    memory: &Memory,
    question: &str,
    user: Option<&str>,
    attempts: usize,
) -> Result<(Option<String>, Option<String>, usize), LlmError> {
    let attempts = attempts.max(1);
    let q = match user {
        Some(u) => format!("Q: {question} (the person is {u})"),
        None => format!("Q: {question}"),
    };
    let mut messages = vec![
        Message::new(Role::System, cypher_prompt()),
        Message::new(Role::User, q),
    ];
    let mut last_err = None;
    for attempt in 1..=attempts {
        llm.start(&messages)?;
        llm.push("{\"cypher\":\"MATCH ")?;
        let raw = llm.sample(
            &Grammar::text(400, "\"}"),
            &SampleOpts::greedy(160),
            &mut |_| {},
        )?;
        let mut text = format!("MATCH {}", raw.trim_end_matches("\"}").trim());
        if cypher::prepare(memory.graph.graph(), &text).is_err() {
            if let Some(r) = patterns_joined_by_and(&text) {
                if cypher::prepare(memory.graph.graph(), &r).is_ok() {
                    text = r;
                }
            }
        }
        match cypher::prepare(memory.graph.graph(), &text) {
            Ok(_) => return Ok((Some(text), None, attempt)),
            Err(e) => {
                let msg = e.to_string();
                messages.push(Message::new(
                    Role::Assistant,
                    format!("{{\"cypher\":\"{text}\"}}"),
                ));
                messages.push(Message::new(
                    Role::User,
                    format!("That query is wrong: {msg}. Write a corrected query."),
                ));
                last_err = Some((text, msg));
            }
        }
    }
    let (text, msg) = last_err.expect("every attempt failed");
    Ok((Some(text), Some(msg), attempts))
}

/// "MATCH (p)-[:PRACTISES]->(s) AND (p)-[:ENJOYS]->(h) RETURN …": two
/// patterns joined by AND, as the 0.5B model writes a question with two
/// conditions, mean the two patterns of one MATCH; with a comma the query
/// is valid and needs no second attempt (~3 s of sampling).
fn patterns_joined_by_and(q: &str) -> Option<String> {
    // ASCII upper case keeps every byte where it was.
    let upper = q.to_ascii_uppercase();
    let end = [" WHERE ", " RETURN ", " WITH "]
        .iter()
        .filter_map(|k| upper.find(k))
        .min()
        .unwrap_or(q.len());
    let mut out = String::with_capacity(q.len());
    let mut rest = &q[..end];
    let mut changed = false;
    while let Some(i) = rest.to_ascii_uppercase().find(" AND ") {
        let before = rest[..i].trim_end();
        let after = rest[i + 5..].trim_start();
        if before.ends_with(')') && after.starts_with('(') {
            out.push_str(before);
            out.push_str(", ");
            changed = true;
            rest = after;
        } else {
            out.push_str(&rest[..i + 5]);
            rest = &rest[i + 5..];
        }
    }
    out.push_str(rest);
    out.push_str(&q[end..]);
    changed.then_some(out)
}

/// The person a question is about: the one asked for, else the one person
/// the question names (resolved against the graph: "sofia", "Sofia
/// Ferarro"). Rag then retrieves only that person's chunks and the naive
/// method takes that person's subgraph.
fn person_asked(memory: &Memory, question: &str, user: Option<&str>) -> Option<String> {
    if let Some(u) = user {
        return Some(u.to_string());
    }
    let named: Vec<String> = planner::people_named(memory.graph.graph(), question)
        .into_iter()
        .filter_map(|w| match w {
            planner::Who::Known(n) => Some(n),
            planner::Who::Unknown(_) => None,
        })
        .collect();
    match named.as_slice() {
        [one] => Some(one.clone()),
        _ => None,
    }
}

/// The answer code can give with no model: a question about someone memory
/// does not know (any method), or one the planner understands (graph-query
/// and hybrid). `None`: the model is needed. A caller that loads the model
/// only when it is needed (`tutor ask`) asks this first.
pub fn answer_by_code(
    memory: &Memory,
    embedder: Option<&mut dyn Embedder>,
    question: &str,
    opts: &AskOpts,
) -> Option<Result<Answer, QaError>> {
    let total = Instant::now();
    let g = memory.graph.graph();
    if let Some(u) = &opts.user {
        if g.person(u).is_none() {
            return Some(Err(QaError::UnknownUser(u.clone())));
        }
    }
    let t = Instant::now();
    let understood = planner::plan(g, &memory.resolver, question, opts.user.as_deref());
    let mut a = Answer {
        method: opts.method.as_str().to_string(),
        ..Default::default()
    };
    a.timings_ms.insert("plan".into(), ms(t));
    let planned = match understood? {
        planner::Understood::Unknown(name) => {
            a.answer = format!("I have no memory of anyone called {name}.");
            a.timings_ms.insert("total".into(), ms(total));
            return Some(Ok(a));
        }
        planner::Understood::Planned(p) => p,
    };
    if opts.method == Method::Rag {
        return rag_by_code(memory, embedder?, question, opts, &planned, a, total);
    }
    if !matches!(opts.method, Method::GraphQuery | Method::Hybrid) {
        return None;
    }
    let t = Instant::now();
    let qo = QueryOpts {
        history: opts.history,
        ..Default::default()
    };
    let r = match memory.graph.query(&planned.cypher, &qo) {
        Ok(r) => r,
        Err(e) => {
            tracing::warn!(query = %planned.cypher, "the planned query failed: {e}");
            return None;
        }
    };
    a.timings_ms.insert("execute".into(), ms(t));
    let rows = r.objects();
    a.answer = planner::render(&planned.render, &rows);
    let mut context = format!("Query: {}\nResult:\n{}", planned.cypher, r.table());
    if opts.method == Method::Hybrid {
        if let (Some(rag), Some(emb)) = (memory.rag.as_ref(), embedder) {
            let t = Instant::now();
            let who = person_asked(memory, question, opts.user.as_deref());
            if let Ok(mut v) = emb.embed(&[question.to_string()]) {
                if let Ok(hits) = rag.search(question, &v.remove(0), who.as_deref(), opts.k) {
                    for h in hits {
                        context.push_str(&format!(
                            "\n\n[{} / session {}]\n{}",
                            h.chunk.user, h.chunk.session, h.chunk.text
                        ));
                    }
                }
            }
            a.timings_ms.insert("retrieve".into(), ms(t));
        }
    }
    let (context, truncated) = cut(&context, MAX_CONTEXT_CHARS);
    a.context = context;
    a.context_truncated = truncated;
    a.query = Some(planned.cypher);
    a.rows = Some(rows);
    a.timings_ms.insert("total".into(), ms(total));
    Some(Ok(a))
}

/// Rag for a question the planner understands: the chunks retrieved (the
/// named person's only), joined back into their sessions' text, read by the
/// same code that reads summaries at ingest, and the planned query run on
/// what they say alone. The answer comes from the retrieved text and nothing
/// else, without a model: the 0.5B model took 25-40 s per answer here and
/// read a husband's golf as the user's sport. Text in no layout the code
/// reads leaves the question to the model.
fn rag_by_code(
    memory: &Memory,
    emb: &mut dyn Embedder,
    question: &str,
    opts: &AskOpts,
    planned: &planner::Planned,
    mut a: Answer,
    total: Instant,
) -> Option<Result<Answer, QaError>> {
    use crate::memory::graph::{ingest, model::Graph, prose, schema::Schema, sources};
    let rag = memory.rag.as_ref()?;
    let who = person_asked(memory, question, opts.user.as_deref());
    let t = Instant::now();
    let qv = match emb.embed(&[question.to_string()]) {
        Ok(mut v) => v.remove(0),
        Err(e) => return Some(Err(e.into())),
    };
    a.timings_ms.insert("embed_question".into(), ms(t));
    let t = Instant::now();
    let hits = match rag.search(question, &qv, who.as_deref(), opts.k) {
        Ok(h) => h,
        Err(e) => return Some(Err(e.into())),
    };
    a.timings_ms.insert("retrieve".into(), ms(t));
    // The retrieved chunks of each session, in their order.
    type Session = ((String, String), Vec<(u64, String)>);
    let mut sessions: Vec<Session> = Vec::new();
    for h in &hits {
        let key = (h.chunk.user.clone(), h.chunk.session.clone());
        match sessions.iter_mut().find(|(k, _)| *k == key) {
            Some((_, v)) => v.push((h.chunk.id, h.chunk.text.clone())),
            None => sessions.push((key, vec![(h.chunk.id, h.chunk.text.clone())])),
        }
    }
    let mut g = Graph::build(Vec::new(), Vec::new());
    let mut context = Vec::new();
    for ((user, session), mut chunks) in sessions {
        chunks.sort();
        let text: Vec<String> = chunks.into_iter().map(|c| c.1).collect();
        let text = text.join("\n");
        context.push(format!("[{user} / session {session}]\n{text}"));
        let doc = sources::doc_from_text(&text, &user, &session)?;
        let paper = doc.paper.as_ref()?;
        let facts = prose::facts(paper, &memory.resolver);
        let cs = ingest::plan(&g, Schema::embedded(), &memory.resolver, &doc, &facts);
        // Distinct sessions only add: a write the graph cannot apply in
        // place leaves the question to the model.
        if !g.apply(&cs.nodes, &cs.edges) {
            return None;
        }
    }
    let rows = match cypher::query(&g, &planned.cypher, &QueryOpts::default()) {
        Ok(r) => r.objects(),
        Err(e) => {
            tracing::warn!(query = %planned.cypher, "the planned query failed on the retrieved text: {e}");
            return None;
        }
    };
    a.answer = planner::render(&planned.render, &rows);
    let (context, truncated) = cut(&context.join("\n\n"), MAX_CONTEXT_CHARS);
    a.context = context;
    a.context_truncated = truncated;
    a.rows = Some(rows);
    a.timings_ms.insert("total".into(), ms(total));
    Some(Ok(a))
}

/// Answer `question` with `opts.method`.
pub fn ask(
    llm: &mut dyn LanguageModel,
    memory: &Memory,
    mut embedder: Option<&mut dyn Embedder>,
    question: &str,
    opts: &AskOpts,
) -> Result<Answer, QaError> {
    let by_code = {
        let emb: Option<&mut dyn Embedder> = match embedder.as_mut() {
            Some(e) => Some(&mut **e),
            None => None,
        };
        answer_by_code(memory, emb, question, opts)
    };
    if let Some(a) = by_code {
        return a;
    }
    ask_by_model(llm, memory, embedder, question, opts)
}

/// Answer `question` with the model, without trying the code's answer first
/// (for a caller that already tried it: `tutor ask` loads no model when the
/// code answers).
pub fn ask_by_model(
    llm: &mut dyn LanguageModel,
    memory: &Memory,
    embedder: Option<&mut dyn Embedder>,
    question: &str,
    opts: &AskOpts,
) -> Result<Answer, QaError> {
    let total = Instant::now();
    let g = memory.graph.graph();
    let mut a = Answer {
        method: opts.method.as_str().to_string(),
        ..Default::default()
    };
    let user = person_asked(memory, question, opts.user.as_deref());
    let person = match &user {
        Some(u) => Some(g.person(u).ok_or_else(|| QaError::UnknownUser(u.clone()))?),
        None => None,
    };
    let mut parts: Vec<String> = Vec::new();
    // A count or a list the query's rows say whole, or a query that could
    // not be written: no model answers it.
    let mut by_rows: Option<String> = None;
    if matches!(opts.method, Method::GraphQuery | Method::Hybrid) {
        let t = Instant::now();
        let (query, err, attempts) = write_query(
            llm,
            memory,
            question,
            opts.user.as_deref(),
            opts.query_attempts,
        )?;
        a.timings_ms.insert("write_query".into(), ms(t));
        a.query_attempts = attempts;
        a.query = query;
        match err {
            Some(e) => {
                // With nothing else to read, the model answered from the
                // error alone ("The yoga tutor practices swimming and
                // enjoys reading."): say what happened instead.
                if opts.method == Method::GraphQuery {
                    by_rows = Some(
                        "I could not turn that question into a valid query of the graph; \
                         try rephrasing it, or ask with --method hybrid or rag."
                            .to_string(),
                    );
                }
                parts.push(format!("The query failed: {e}"));
                a.query_error = Some(e);
            }
            None => {
                let t = Instant::now();
                let qo = QueryOpts {
                    history: opts.history,
                    ..Default::default()
                };
                match memory
                    .graph
                    .query(a.query.as_deref().expect("a query"), &qo)
                {
                    Ok(r) => {
                        by_rows = from_rows::answer(question, &r);
                        let mut shown = r.clone();
                        shown.rows.truncate(MAX_ROWS_IN_CONTEXT);
                        parts.push(format!(
                            "Query: {}\nResult:\n{}",
                            a.query.as_deref().unwrap_or(""),
                            shown.table()
                        ));
                        a.rows = Some(r.objects());
                    }
                    Err(e) => {
                        parts.push(format!("The query failed: {e}"));
                        a.query_error = Some(e.to_string());
                    }
                }
                a.timings_ms.insert("execute".into(), ms(t));
            }
        }
    }
    if opts.method == Method::NaiveGraph {
        let t = Instant::now();
        parts.push(match person {
            Some(p) => render::subgraph(g, p, 6),
            None => render::whole(g, opts.history),
        });
        a.timings_ms.insert("retrieve".into(), ms(t));
    }
    if matches!(opts.method, Method::Rag | Method::Hybrid) {
        let t = Instant::now();
        let (Some(rag), Some(emb)) = (memory.rag.as_ref(), embedder) else {
            return Err(QaError::NoRag(opts.method.as_str()));
        };
        let qv = emb.embed(&[question.to_string()])?.remove(0);
        a.timings_ms.insert("embed_question".into(), ms(t));
        let t = Instant::now();
        let hits = rag.search(question, &qv, user.as_deref(), opts.k)?;
        a.timings_ms.insert("retrieve".into(), ms(t));
        let chunks: Vec<String> = if opts.lines == 0 {
            hits.iter()
                .map(|h| {
                    format!(
                        "[{} / session {}]\n{}",
                        h.chunk.user, h.chunk.session, h.chunk.text
                    )
                })
                .collect()
        } else {
            let t = Instant::now();
            let kept = focus::focus(rag, emb, &qv, &hits, opts.lines)?;
            a.timings_ms.insert("focus".into(), ms(t));
            kept.iter().map(focus::Focused::render).collect()
        };
        parts.push(if chunks.is_empty() {
            "No summary matched.".to_string()
        } else {
            chunks.join("\n\n")
        });
    }
    // The answer is sampled inside a JSON string whose grammar ends at a
    // double quote: a quoted pose name copied from the context ("ruota")
    // ended the answer there ("…when he pushed up into the").
    let (context, truncated) = cut(&parts.join("\n\n").replace('"', "'"), MAX_CONTEXT_CHARS);
    a.context = context;
    a.context_truncated = truncated;
    if let Some(answer) = by_rows {
        a.answer = answer;
        a.timings_ms.insert("total".into(), ms(total));
        return Ok(a);
    }
    let t = Instant::now();
    let system = ANSWER_PROMPT
        .replace("{method}", opts.method.as_str())
        .replace("{context}", &a.context);
    llm.start(&[
        Message::new(Role::System, system),
        Message::new(Role::User, question.to_string()),
    ])?;
    llm.push("{\"answer\":\"")?;
    let raw = llm.sample(
        &Grammar::text(400, "\"}"),
        &SampleOpts::greedy(100),
        &mut |_| {},
    )?;
    a.answer = raw.trim_end_matches("\"}").trim().to_string();
    a.timings_ms.insert("answer".into(), ms(t));
    a.timings_ms.insert("total".into(), ms(total));
    Ok(a)
}

#[cfg(test)]
mod tests {
    use super::patterns_joined_by_and as join;

    #[test]
    fn two_patterns_joined_by_and_are_one_match() {
        assert_eq!(
            join("MATCH (p:Person)-[:PRACTISES]->(s:Sport {name: 'tennis'}) AND (p)-[:ENJOYS]->(h) RETURN p.name").as_deref(),
            Some("MATCH (p:Person)-[:PRACTISES]->(s:Sport {name: 'tennis'}), (p)-[:ENJOYS]->(h) RETURN p.name")
        );
        // AND in WHERE is Cypher's own.
        assert_eq!(join("MATCH (p) WHERE p.a = 1 AND (p.b = 2) RETURN p"), None);
        assert_eq!(join("MATCH (p {name: 'Zoë'}) RETURN p"), None);
    }
}
