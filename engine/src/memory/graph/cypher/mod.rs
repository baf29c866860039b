//! Read-only openCypher over the knowledge graph: parsed by the `open-cypher`
//! crate, compiled to a small plan, validated against the schema, executed
//! by our own executor on the graph loaded from indradb.

pub mod bounds;
pub mod compile;
pub mod eval;
pub mod exec;
pub mod funcs;
pub mod plan;
mod project;
pub mod validate;
pub mod value;

use super::model::Graph;
use super::schema::Schema;
use serde_json::Value;
use std::collections::BTreeSet;
use std::time::{Duration, Instant};

#[derive(Debug, Clone, thiserror::Error, PartialEq)]
pub enum CypherError {
    #[error("invalid Cypher at {line}:{col}: {message}")]
    Syntax {
        line: usize,
        col: usize,
        message: String,
        /// The parser's full report, with the line and a caret.
        report: String,
    },
    #[error("{clause} at {line}:{col} is refused: queries are read-only (the graph changes only through `tutor memory ingest` and `tutor forget`)")]
    Write {
        clause: String,
        line: usize,
        col: usize,
    },
    #[error("{what} at {line}:{col} is not supported")]
    Unsupported {
        what: String,
        line: usize,
        col: usize,
    },
    #[error("unknown {kind} {name:?} at {line}:{col}; known: {known}")]
    Unknown {
        kind: String,
        name: String,
        line: usize,
        col: usize,
        known: String,
    },
    #[error("the query is {bytes} bytes long; at most {max} bytes are allowed")]
    TooLong { bytes: usize, max: usize },
    #[error("the query nests more than {max} levels deep at {line}:{col} (operators in one chain and brackets count); split it into WITH steps, or use a list and IN")]
    TooDeep { line: usize, col: usize, max: usize },
    #[error("query error: {0}")]
    Runtime(String),
    #[error("the query ran past its time limit of {0} ms")]
    Timeout(u64),
    #[error("the query produced more than {0} rows on the way; add a WHERE or a LIMIT")]
    TooManyRows(usize),
}

/// Line and column (1-based, in characters) of a byte offset.
pub fn line_col(src: &str, offset: usize) -> (usize, usize) {
    let before = &src[..offset.min(src.len())];
    let line = before.matches('\n').count() + 1;
    let col = before
        .rsplit('\n')
        .next()
        .map(|l| l.chars().count())
        .unwrap_or(0)
        + 1;
    (line, col)
}

#[derive(Debug, Clone)]
pub struct QueryOpts {
    /// Include facts that a later session contradicted.
    pub history: bool,
    /// Rows returned at most; more are cut and `truncated` is set.
    pub row_limit: usize,
    /// Rows any clause may produce on the way.
    pub max_rows: usize,
    pub time_limit: Duration,
}

impl Default for QueryOpts {
    fn default() -> Self {
        Self {
            history: false,
            row_limit: 1000,
            max_rows: 2_000_000,
            time_limit: Duration::from_secs(5),
        }
    }
}

#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct QueryResult {
    pub columns: Vec<String>,
    pub rows: Vec<Vec<Value>>,
    pub truncated: bool,
}

impl QueryResult {
    /// Rows as JSON objects keyed by the RETURN names.
    pub fn objects(&self) -> Vec<Value> {
        self.rows
            .iter()
            .map(|r| {
                Value::Object(
                    self.columns
                        .iter()
                        .cloned()
                        .zip(r.iter().cloned())
                        .collect(),
                )
            })
            .collect()
    }

    /// A plain-text table.
    pub fn table(&self) -> String {
        fn cell(v: &Value) -> String {
            match v {
                Value::String(s) => s.clone(),
                // Lists read as prose: models copy brackets and quotes badly.
                Value::Array(a) if a.is_empty() => "(none)".into(),
                Value::Array(a) => a.iter().map(cell).collect::<Vec<_>>().join(", "),
                other => other.to_string(),
            }
        }
        let cells: Vec<Vec<String>> = self
            .rows
            .iter()
            .map(|r| r.iter().map(cell).collect())
            .collect();
        let mut w: Vec<usize> = self.columns.iter().map(|c| c.chars().count()).collect();
        for r in &cells {
            for (i, c) in r.iter().enumerate() {
                w[i] = w[i].max(c.chars().count()).min(60);
            }
        }
        let line = |vals: &[String]| {
            vals.iter()
                .enumerate()
                // A long value (a list of names) runs past its column
                // rather than being cut: the answering model reads it.
                .map(|(i, v)| format!("{v:<width$}", width = w[i]))
                .collect::<Vec<_>>()
                .join(" | ")
                .trim_end()
                .to_string()
        };
        let mut s = line(&self.columns);
        s.push('\n');
        s.push_str(
            &w.iter()
                .map(|n| "-".repeat(*n))
                .collect::<Vec<_>>()
                .join("-+-"),
        );
        s.push('\n');
        for r in &cells {
            s.push_str(&line(r));
            s.push('\n');
        }
        s.push_str(&format!(
            "({} row{}{})\n",
            self.rows.len(),
            if self.rows.len() == 1 { "" } else { "s" },
            if self.truncated {
                ", cut at the row limit"
            } else {
                ""
            }
        ));
        s
    }
}

/// Labels in the graph that the schema does not define.
pub fn custom_labels(g: &Graph, schema: &Schema) -> BTreeSet<String> {
    g.labels()
        .filter(|l| schema.label(l).is_none())
        .cloned()
        .collect()
}

/// Parse, validate and compile `src` without running it.
pub fn prepare(g: &Graph, src: &str) -> Result<plan::Plan, CypherError> {
    let schema = Schema::embedded();
    let plan = compile::compile(src)?;
    let custom = custom_labels(g, schema);
    validate::Validator {
        src,
        schema,
        custom: &custom,
    }
    .check(&plan)?;
    Ok(plan)
}

/// Run a read-only query.
pub fn query(g: &Graph, src: &str, opts: &QueryOpts) -> Result<QueryResult, CypherError> {
    let plan = prepare(g, src)?;
    let limits = exec::Limits {
        deadline: Instant::now() + opts.time_limit,
        time_limit_ms: opts.time_limit.as_millis() as u64,
        max_rows: opts.max_rows,
    };
    let t = exec::run(g, &plan, opts.history, &limits)?;
    let truncated = t.rows.len() > opts.row_limit;
    Ok(QueryResult {
        columns: t.cols,
        rows: t
            .rows
            .iter()
            .take(opts.row_limit)
            .map(|r| r.iter().map(|v| v.to_json(g)).collect())
            .collect(),
        truncated,
    })
}

#[cfg(test)]
mod tests;
