//! The QA run: every question through every method, each answer scored
//! exactly (countable truths) and for faithfulness in the two modes.

use super::faithfulness::{self, JudgeError};
use super::questions::{Question, Scope};
use super::report::ResultRow;
use super::score;
use crate::llm::LanguageModel;
use crate::memory::embed::Embedder;
use crate::memory::qa::{ask, AskOpts, Method};
use crate::memory::Memory;
use std::time::Instant;

pub struct QaSetup<'a> {
    pub answerer: &'a mut dyn LanguageModel,
    /// The judge; `None` skips faithfulness (exact scores only).
    pub judge: Option<&'a mut dyn LanguageModel>,
    pub memory: &'a Memory,
    pub embedder: Option<&'a mut dyn Embedder>,
    pub k: usize,
    /// Lines of the retrieved sessions the answering model reads (0: whole chunks).
    pub lines: usize,
    /// Queries the model may write for one question (graph-query, hybrid).
    pub query_attempts: usize,
    /// Everyone in the study, the vocabulary for counted names.
    pub people: Vec<String>,
}

fn ms(t: Instant) -> f64 {
    (t.elapsed().as_secs_f64() * 1e4).round() / 10.0
}

/// Answer and score one question with one method. Errors become the row's
/// `error` (the run goes on): a method that cannot answer scores nothing.
pub fn run_one(setup: &mut QaSetup<'_>, q: &Question, method: Method) -> ResultRow {
    let mut row = ResultRow::new(q, method);
    let opts = AskOpts {
        method,
        // User questions are asked about one person, as the paper did (the
        // naive method takes that person's subgraph).
        user: if q.scope == Scope::User {
            q.user.clone()
        } else {
            None
        },
        k: setup.k,
        history: false,
        lines: setup.lines,
        query_attempts: setup.query_attempts,
    };
    let t = Instant::now();
    let emb: Option<&mut dyn Embedder> = match setup.embedder.as_mut() {
        Some(e) => Some(&mut **e),
        None => None,
    };
    let answer = match ask(setup.answerer, setup.memory, emb, &q.question, &opts) {
        Ok(a) => a,
        Err(e) => {
            row.error = Some(e.to_string());
            row.answer_ms = ms(t);
            return row;
        }
    };
    row.answer_ms = ms(t);
    row.answer = answer.answer.clone();
    row.query = answer.query.clone();
    row.context_chars = answer.context.chars().count();
    let exact = score::score(&answer.answer, &q.truth, &setup.people);
    row.correct = exact.correct;
    row.precision = exact.precision;
    row.recall = exact.recall;
    if let Some(judge) = setup.judge.as_mut() {
        let t = Instant::now();
        match judge_both(&mut **judge, q, &answer.answer, &answer.context) {
            Ok((statements, reference, grounded)) => {
                row.statements = statements;
                row.faith_reference = reference;
                row.faith_grounded = grounded;
            }
            Err(e) => row.error = Some(format!("judge: {e}")),
        }
        row.judge_ms = ms(t);
    }
    row
}

/// One split into statements, two sets of verdicts: against the ground truth
/// (the paper's scoring) and against the retrieved context (grounded).
fn judge_both(
    judge: &mut dyn LanguageModel,
    q: &Question,
    answer: &str,
    context: &str,
) -> Result<(usize, Option<f64>, Option<f64>), JudgeError> {
    let st = faithfulness::statements(judge, &q.question, answer)?;
    let reference = faithfulness::verdicts(judge, &q.reference, &st)?;
    let grounded = faithfulness::verdicts(judge, context, &st)?;
    Ok((
        st.len(),
        faithfulness::score(&reference),
        faithfulness::score(&grounded),
    ))
}
