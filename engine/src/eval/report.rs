//! Results of a QA run: one row per question and method, `results.csv`, and
//! `report.md` with the paper's published figures beside ours.

use super::questions::{Question, Scope};
use super::truth::fmt_num;
use crate::memory::qa::Method;
use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt::Write as _;

#[derive(Debug, Clone, Serialize)]
pub struct ResultRow {
    pub id: String,
    pub scope: Scope,
    pub category: String,
    pub kind: String,
    pub method: String,
    pub question: String,
    pub ground_truth: String,
    pub answer: String,
    pub query: Option<String>,
    pub context_chars: usize,
    pub correct: Option<bool>,
    pub precision: Option<f64>,
    pub recall: Option<f64>,
    pub statements: usize,
    /// Faithfulness against the ground truth (how the paper's code scored).
    pub faith_reference: Option<f64>,
    /// Faithfulness against the context the method retrieved.
    pub faith_grounded: Option<f64>,
    pub answer_ms: f64,
    pub judge_ms: f64,
    pub error: Option<String>,
}

impl ResultRow {
    pub fn new(q: &Question, method: Method) -> Self {
        Self {
            id: q.id.clone(),
            scope: q.scope,
            category: q.category.clone(),
            kind: q.truth.kind().into(),
            method: method.as_str().into(),
            question: q.question.clone(),
            ground_truth: q.truth.render(),
            answer: String::new(),
            query: None,
            context_chars: 0,
            correct: None,
            precision: None,
            recall: None,
            statements: 0,
            faith_reference: None,
            faith_grounded: None,
            answer_ms: 0.0,
            judge_ms: 0.0,
            error: None,
        }
    }
}

fn csv_cell(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

fn opt(v: Option<f64>) -> String {
    v.map(|x| format!("{x:.3}")).unwrap_or_default()
}

pub fn csv(rows: &[ResultRow]) -> String {
    let mut out = String::from("id,scope,category,type,method,question,ground_truth,answer,query,context_chars,correct,precision,recall,statements,faithfulness_reference,faithfulness_grounded,answer_ms,judge_ms,error\n");
    for r in rows {
        let cells = [
            r.id.clone(),
            r.scope.as_str().into(),
            r.category.clone(),
            r.kind.clone(),
            r.method.clone(),
            r.question.clone(),
            r.ground_truth.clone(),
            r.answer.clone(),
            r.query.clone().unwrap_or_default(),
            r.context_chars.to_string(),
            r.correct.map(|c| (c as u8).to_string()).unwrap_or_default(),
            opt(r.precision),
            opt(r.recall),
            r.statements.to_string(),
            opt(r.faith_reference),
            opt(r.faith_grounded),
            format!("{:.0}", r.answer_ms),
            format!("{:.0}", r.judge_ms),
            r.error.clone().unwrap_or_default(),
        ];
        let line: Vec<String> = cells.iter().map(|c| csv_cell(c)).collect();
        out.push_str(&line.join(","));
        out.push('\n');
    }
    out
}

/// A mean and how many values it is of.
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct Mean {
    pub mean: Option<f64>,
    pub n: usize,
}

impl Mean {
    pub fn of(values: impl IntoIterator<Item = f64>) -> Self {
        let v: Vec<f64> = values.into_iter().collect();
        Mean {
            mean: (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64),
            n: v.len(),
        }
    }

    fn cell(self) -> String {
        match self.mean {
            Some(m) => format!("{m:.2} (n={})", self.n),
            None => "–".into(),
        }
    }
}

/// Figures per method and scope, for the tables and the charts.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Aggregate {
    pub faith_reference: Mean,
    pub faith_grounded: Mean,
    pub accuracy: Mean,
    pub precision: Mean,
    pub recall: Mean,
    pub answer_ms: Mean,
    pub judge_ms: Mean,
    pub errors: usize,
    pub no_statement: usize,
}

pub fn aggregate<'a>(rows: impl IntoIterator<Item = &'a ResultRow>) -> Aggregate {
    let rows: Vec<&ResultRow> = rows.into_iter().collect();
    Aggregate {
        faith_reference: Mean::of(rows.iter().filter_map(|r| r.faith_reference)),
        faith_grounded: Mean::of(rows.iter().filter_map(|r| r.faith_grounded)),
        accuracy: Mean::of(
            rows.iter()
                .filter_map(|r| r.correct.map(|c| c as u8 as f64)),
        ),
        precision: Mean::of(rows.iter().filter_map(|r| r.precision)),
        recall: Mean::of(rows.iter().filter_map(|r| r.recall)),
        answer_ms: Mean::of(
            rows.iter()
                .filter(|r| r.error.is_none())
                .map(|r| r.answer_ms),
        ),
        judge_ms: Mean::of(rows.iter().filter(|r| r.judge_ms > 0.0).map(|r| r.judge_ms)),
        errors: rows.iter().filter(|r| r.error.is_some()).count(),
        no_statement: rows
            .iter()
            .filter(|r| r.error.is_none() && r.statements == 0 && r.judge_ms > 0.0)
            .count(),
    }
}

/// Per method and scope.
pub fn by_method(rows: &[ResultRow]) -> BTreeMap<(String, Scope), Aggregate> {
    let mut keys: Vec<(String, Scope)> = rows.iter().map(|r| (r.method.clone(), r.scope)).collect();
    keys.sort_by(|a, b| (a.0.as_str(), a.1.as_str()).cmp(&(b.0.as_str(), b.1.as_str())));
    keys.dedup();
    keys.into_iter()
        .map(|k| {
            let a = aggregate(rows.iter().filter(|r| r.method == k.0 && r.scope == k.1));
            (k, a)
        })
        .collect()
}

/// The paper's published faithfulness (user, population) per method.
pub fn paper(method: &str) -> Option<(f64, f64)> {
    match method {
        "rag" => Some((0.82, 0.57)),
        "naive-graph" => Some((0.81, 0.49)),
        "graph-query" => Some((0.80, 0.73)),
        _ => None,
    }
}

fn paper_name(method: &str) -> &str {
    match method {
        "rag" => "RAG",
        "naive-graph" => "Naive Graph",
        "graph-query" => "GraphCypherQA (graph-query)",
        "hybrid" => "hybrid (ours)",
        m => m,
    }
}

/// What goes at the top of the report besides the results.
#[derive(Debug, Clone, Default)]
pub struct ReportMeta {
    pub title: String,
    /// Lines of `key: value` about models, seed, sizes.
    pub setup: Vec<(String, String)>,
    /// A Markdown section about the study run, when there was one.
    pub study: Option<String>,
    pub wall_s: f64,
    /// Seconds per stage of the QA run.
    pub stages: Vec<(String, f64)>,
    pub charts: Vec<String>,
}

pub fn markdown(meta: &ReportMeta, rows: &[ResultRow], methods: &[Method]) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# {}\n", meta.title);
    for (k, v) in &meta.setup {
        let _ = writeln!(s, "- {k}: {v}");
    }
    let _ = writeln!(s, "- QA wall time: {:.0} s", meta.wall_s);
    if let Some(st) = &meta.study {
        let _ = writeln!(s, "\n{st}");
    }
    let agg = by_method(rows);
    let get = |m: Method, sc: Scope| {
        agg.get(&(m.as_str().to_string(), sc))
            .cloned()
            .unwrap_or_default()
    };
    let _ = writeln!(s, "\n## Faithfulness (Ragas definition, local judge)\n");
    let _ = writeln!(s, "\"vs ground truth\" judges the answer against the ground truth, as the paper's code did; \"grounded\" judges it against the context the method actually retrieved, which is what faithfulness is meant to measure.\n");
    let _ = writeln!(s, "| method | user: paper | user: vs ground truth | user: grounded | population: paper | population: vs ground truth | population: grounded |");
    let _ = writeln!(s, "|---|---|---|---|---|---|---|");
    for m in methods {
        let (u, p) = (get(*m, Scope::User), get(*m, Scope::Population));
        let (pu, pp) = paper(m.as_str())
            .map(|(a, b)| (format!("{a:.2}"), format!("{b:.2}")))
            .unwrap_or(("–".into(), "–".into()));
        let _ = writeln!(
            s,
            "| {} | {pu} | {} | {} | {pp} | {} | {} |",
            paper_name(m.as_str()),
            u.faith_reference.cell(),
            u.faith_grounded.cell(),
            p.faith_reference.cell(),
            p.faith_grounded.cell()
        );
    }
    let _ = writeln!(s, "\n## Exact accuracy on countable questions\n");
    let _ = writeln!(s, "Counts must give the right number; lists are right when every expected item and no wrong one is named (precision and recall of the named items beside); yes/no and numbers must match. The paper reported no accuracy.\n");
    let _ = writeln!(s, "| method | user accuracy | user precision / recall | population accuracy | population precision / recall | errors |");
    let _ = writeln!(s, "|---|---|---|---|---|---|");
    for m in methods {
        let (u, p) = (get(*m, Scope::User), get(*m, Scope::Population));
        let pr = |a: &Aggregate| match (a.precision.mean, a.recall.mean) {
            (Some(x), Some(y)) => format!("{x:.2} / {y:.2}"),
            _ => "–".into(),
        };
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} |",
            m.as_str(),
            u.accuracy.cell(),
            pr(&u),
            p.accuracy.cell(),
            pr(&p),
            u.errors + p.errors
        );
    }
    // Per question type and category.
    let _ = writeln!(s, "\n## Per question category\n");
    let mut header = String::from("| category | type | n |");
    let mut rule = String::from("|---|---|---|");
    for m in methods {
        let _ = write!(
            header,
            " {} acc. | {} faith. (grounded) |",
            m.as_str(),
            m.as_str()
        );
        rule.push_str("---|---|");
    }
    let _ = writeln!(s, "{header}\n{rule}");
    let mut cats: Vec<(String, String, Scope)> = rows
        .iter()
        .map(|r| (r.category.clone(), r.kind.clone(), r.scope))
        .collect();
    cats.sort_by(|a, b| (a.2.as_str(), &a.0).cmp(&(b.2.as_str(), &b.0)));
    cats.dedup();
    for (c, kind, sc) in cats {
        let n = rows
            .iter()
            .filter(|r| r.category == c && r.scope == sc)
            .map(|r| &r.id)
            .collect::<std::collections::BTreeSet<_>>()
            .len();
        let mut line = format!("| {} {c} | {kind} | {n} |", sc.as_str());
        for m in methods {
            let a = aggregate(
                rows.iter()
                    .filter(|r| r.category == c && r.scope == sc && r.method == m.as_str()),
            );
            let acc = a
                .accuracy
                .mean
                .map(|x| format!("{x:.2}"))
                .unwrap_or("–".into());
            let f = a
                .faith_grounded
                .mean
                .map(|x| format!("{x:.2}"))
                .unwrap_or("–".into());
            let _ = write!(line, " {acc} | {f} |");
        }
        let _ = writeln!(s, "{line}");
    }
    let _ = writeln!(s, "\n## Timings\n");
    let _ = writeln!(
        s,
        "| method | answer, mean ms | judge, mean ms | answers without a statement |"
    );
    let _ = writeln!(s, "|---|---|---|---|");
    for m in methods {
        let a = aggregate(rows.iter().filter(|r| r.method == m.as_str()));
        let f = |x: Mean| x.mean.map(|v| format!("{v:.0}")).unwrap_or("–".into());
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} |",
            m.as_str(),
            f(a.answer_ms),
            f(a.judge_ms),
            a.no_statement
        );
    }
    if !meta.stages.is_empty() {
        let _ = writeln!(s, "\nStages of this run:\n");
        for (k, v) in &meta.stages {
            let _ = writeln!(s, "- {k}: {v:.1} s");
        }
    }
    if !meta.charts.is_empty() {
        let _ = writeln!(s, "\n## Charts\n");
        for c in &meta.charts {
            let _ = writeln!(s, "![{c}]({c})");
        }
    }
    let _ = writeln!(s, "\n## How this differs from the paper's evaluation\n");
    let _ = writeln!(s, "- The paper's scoring context was the ground truth (the user's summary, or a hand-written answer), not what was retrieved; its RAG retrieved every chunk. We report that mode (\"vs ground truth\") for comparison, and the grounded mode, with the top-k retrieved chunks only.");
    let _ = writeln!(s, "- Our ground truth is computed from the bios and the recorded performance files, not written by hand; facts a simulated user never mentioned still count against the memory.");
    let _ = writeln!(s, "- Faithfulness rewards an answer for repeating its context, right or wrong; the exact accuracy says whether the answer is right.");
    let _ = writeln!(
        s,
        "- Answers, judge and simulator are small local models (see setup above), not GPT-4o mini."
    );
    s
}

/// Rounded figure for a chart label.
pub fn label(v: Option<f64>) -> String {
    v.map(fmt_num).unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eval::truth::Truth;

    fn q() -> Question {
        Question {
            id: "population:count_sport:1".into(),
            scope: Scope::Population,
            category: "count_sport".into(),
            user: None,
            question: "How many people practise swimming? List them.".into(),
            truth: Truth::Count {
                n: 2,
                names: vec!["Ada".into(), "Bea".into()],
            },
            reference: "2: Ada, Bea.".into(),
        }
    }

    #[test]
    fn csv_quotes_and_aggregates() {
        let mut a = ResultRow::new(&q(), Method::Rag);
        a.answer = "Two, \"Ada\" and Bea".into();
        a.correct = Some(true);
        a.faith_grounded = Some(0.5);
        let mut b = ResultRow::new(&q(), Method::Rag);
        b.correct = Some(false);
        b.faith_grounded = Some(1.0);
        let c = csv(&[a.clone(), b.clone()]);
        assert!(
            c.lines()
                .nth(1)
                .unwrap()
                .contains("\"Two, \"\"Ada\"\" and Bea\""),
            "{c}"
        );
        assert_eq!(c.lines().count(), 3);
        let agg = aggregate([&a, &b]);
        assert_eq!(agg.accuracy.mean, Some(0.5));
        assert_eq!(agg.faith_grounded.mean, Some(0.75));
        let md = markdown(
            &ReportMeta {
                title: "t".into(),
                ..Default::default()
            },
            &[a, b],
            &[Method::Rag],
        );
        assert!(md.contains("| RAG | 0.82 |"), "{md}");
        assert!(md.contains("0.50 (n=2)"), "{md}");
    }
}
