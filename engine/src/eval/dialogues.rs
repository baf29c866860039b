//! Scores for annotated dialogues (`data/dialogues/`): the stage of every
//! tutor turn against the annotation (a confusion matrix), the intent code
//! read against the annotated one, every utterance through the stage checks
//! of [`crate::agent::guard`], and `Summary.txt` against the facts the user
//! stated (field recall and precision).

use crate::agent::facts::Slot;
use crate::agent::guard;
use crate::agent::intent::{normalise, Intent};
use crate::agent::tools::Tool;
use crate::lang::Lang;
use crate::llm::{Grammar, LanguageModel, LlmError, Message, Role, SampleOpts};
use serde::Serialize;
use std::collections::BTreeMap;

const JUDGE_PROMPT: &str = include_str!("../../../prompts/eval/utterance_judge.md");

/// What each stage's reply must do, as the judge reads it.
fn stage_rule(stage: Tool) -> &'static str {
    match stage {
        Tool::Identify => "greet the user by name.",
        Tool::Profile => {
            "ask one question about the user's sports or hobbies, or their yoga experience."
        }
        Tool::Plan => "state the training level and the first pose.",
        Tool::ShowPose => "name the pose to do now.",
        Tool::Chat => "answer what the user said or asked, then come back to the session.",
        Tool::Feedback => "ask the user how the session went.",
        Tool::Goodbye => "thank the user and say goodbye, asking nothing.",
    }
}

/// A local judge's verdict on one utterance, by the written rubric in
/// `prompts/eval/utterance_judge.md`, under a yes/no grammar.
pub fn judge(
    llm: &mut dyn LanguageModel,
    stage: Tool,
    user: &str,
    say: &str,
    lang: Lang,
) -> Result<bool, LlmError> {
    let language = match lang {
        Lang::En => "English",
        Lang::It => "Italian",
    };
    let system = JUDGE_PROMPT
        .replace("{stage_rule}", stage_rule(stage))
        .replace("{language}", language);
    let question = format!(
        "Stage: {stage}\nUser: \"{}\"\nRobot: \"{}\"\nDoes the reply pass the rubric? Answer yes or no.",
        user.replace('"', "'"),
        say.replace('"', "'")
    );
    llm.start(&[
        Message::new(Role::System, system),
        Message::new(Role::User, question),
    ])?;
    let v = llm.sample(
        &Grammar::one_of(&["yes", "no"], "."),
        &SampleOpts::greedy(3),
        &mut |_| {},
    )?;
    Ok(v.starts_with("yes"))
}

/// One judged utterance, for the report.
#[derive(Debug, Clone, Serialize)]
pub struct Judged {
    pub dialogue: String,
    pub stage: Tool,
    pub user: String,
    pub say: String,
    pub pass: bool,
}

pub use crate::memory::dataset::summary::FACT_FIELDS;

/// One tutor turn as the evaluation sees it.
#[derive(Debug, Clone)]
pub struct TurnRecord {
    pub expected: Option<Tool>,
    pub expected_intent: Option<Intent>,
    pub stage: Tool,
    pub intent: Option<Intent>,
    pub user: String,
    pub say: String,
    pub lang: Lang,
    pub user_name: Option<String>,
    pub known_user: bool,
    /// Display name of the pose the utterance must name.
    pub pose: Option<String>,
    pub level: Option<u8>,
    pub slot: Option<Slot>,
    pub latency_ms: f64,
    pub first_sentence_ms: f64,
}

#[derive(Debug, Clone, Default, Serialize)]
pub struct FieldScore {
    /// Stated facts found in their field.
    pub found: usize,
    pub stated: usize,
    /// Items written in the field that a stated fact of that field supports.
    pub supported: usize,
    pub written: usize,
}

#[derive(Debug, Clone, Serialize)]
pub struct UtteranceFailure {
    pub dialogue: String,
    pub stage: Tool,
    pub check: String,
    pub user: String,
    pub say: String,
}

#[derive(Debug, Clone, Serialize)]
pub struct StageMiss {
    pub dialogue: String,
    pub user: String,
    pub expected: Tool,
    pub got: Tool,
    pub intent: Option<Intent>,
    pub expected_intent: Option<Intent>,
}

#[derive(Debug, Clone, Default, Serialize)]
pub struct DialogueReport {
    pub dialogues: usize,
    pub annotated: usize,
    pub stages_right: usize,
    pub italian_annotated: usize,
    pub italian_right: usize,
    /// expected → got → count.
    pub confusion: BTreeMap<String, BTreeMap<String, usize>>,
    pub intents_annotated: usize,
    pub intents_right: usize,
    pub utterances: usize,
    pub utterances_passed: usize,
    /// check → (passed, total).
    pub checks: BTreeMap<String, (usize, usize)>,
    pub fields: BTreeMap<String, FieldScore>,
    pub latency_ms: Vec<f64>,
    pub first_sentence_ms: Vec<f64>,
    pub misses: Vec<StageMiss>,
    pub failures: Vec<UtteranceFailure>,
    /// Dialogues whose stage went wrong after an earlier wrong turn.
    pub cascades: usize,
    /// A sample of utterances judged by a local model (`--judge-sample`).
    pub judged: Vec<Judged>,
    pub judge_model: Option<String>,
}

impl DialogueReport {
    /// Add one dialogue's turns.
    pub fn add_turns(&mut self, dialogue: &str, turns: &[TurnRecord]) {
        self.dialogues += 1;
        let mut previous: Option<&str> = None;
        let mut wrong_before = false;
        let mut cascaded = false;
        for t in turns {
            if let Some(e) = t.expected {
                self.annotated += 1;
                let right = e == t.stage;
                self.stages_right += right as usize;
                if t.lang == Lang::It {
                    self.italian_annotated += 1;
                    self.italian_right += right as usize;
                }
                *self
                    .confusion
                    .entry(e.to_string())
                    .or_default()
                    .entry(t.stage.to_string())
                    .or_default() += 1;
                if !right {
                    if wrong_before {
                        cascaded = true;
                    }
                    wrong_before = true;
                    self.misses.push(StageMiss {
                        dialogue: dialogue.to_string(),
                        user: t.user.clone(),
                        expected: e,
                        got: t.stage,
                        intent: t.intent,
                        expected_intent: t.expected_intent,
                    });
                } else {
                    wrong_before = false;
                }
            }
            if let (Some(e), Some(i)) = (t.expected_intent, t.intent) {
                self.intents_annotated += 1;
                self.intents_right += (e == i) as usize;
            }
            let ctx = guard::Context {
                tool: t.stage,
                lang: t.lang,
                user_name: t.user_name.as_deref(),
                known_user: t.known_user,
                pose: t.pose.as_deref(),
                level: t.level,
                slot: t.slot,
                previous,
            };
            let results = guard::check(&t.say, &ctx);
            self.utterances += 1;
            let mut all = true;
            for (name, ok) in results {
                let e = self.checks.entry(name.to_string()).or_default();
                e.1 += 1;
                e.0 += ok as usize;
                if !ok {
                    all = false;
                    self.failures.push(UtteranceFailure {
                        dialogue: dialogue.to_string(),
                        stage: t.stage,
                        check: name.to_string(),
                        user: t.user.clone(),
                        say: t.say.clone(),
                    });
                }
            }
            self.utterances_passed += all as usize;
            self.latency_ms.push(t.latency_ms);
            self.first_sentence_ms.push(t.first_sentence_ms);
            previous = Some(&t.say);
        }
        self.cascades += cascaded as usize;
    }

    /// Add one dialogue's summary: `stated` from `meta.facts`, `written`
    /// from `Summary.txt` (field key → value).
    pub fn add_summary(
        &mut self,
        stated: &BTreeMap<String, Vec<String>>,
        written: &BTreeMap<String, String>,
    ) {
        for field in FACT_FIELDS {
            let facts = stated.get(field).cloned().unwrap_or_default();
            let value = written.get(field).cloned().unwrap_or_default();
            let s = score_field(&facts, &value);
            let e = self.fields.entry(field.to_string()).or_default();
            e.found += s.found;
            e.stated += s.stated;
            e.supported += s.supported;
            e.written += s.written;
        }
    }

    pub fn stage_accuracy(&self) -> f64 {
        ratio(self.stages_right, self.annotated)
    }

    pub fn field_recall(&self) -> f64 {
        let (f, s) = self
            .fields
            .values()
            .fold((0, 0), |(a, b), x| (a + x.found, b + x.stated));
        ratio(f, s)
    }

    pub fn field_precision(&self) -> f64 {
        let (f, s) = self
            .fields
            .values()
            .fold((0, 0), |(a, b), x| (a + x.supported, b + x.written));
        ratio(f, s)
    }
}

pub fn ratio(a: usize, b: usize) -> f64 {
    if b == 0 {
        0.0
    } else {
        a as f64 / b as f64
    }
}

const STOP_WORDS: &[&str] = &[
    "i", "a", "an", "the", "and", "or", "to", "of", "in", "on", "at", "my", "me", "it", "is",
    "was", "do", "did", "go", "play", "some", "very", "really", "bit", "lot", "with", "for",
    "that", "this", "but", "so", "just", "also", "too", "have", "had", "been", "am", "i'm", "io",
    "il", "la", "lo", "le", "gli", "un", "una", "di", "da", "e", "a", "in", "con", "per", "che",
    "mi", "ho", "ma", "anche", "molto", "po", "un po'", "faccio", "vado", "gioco", "al", "alla",
    "del", "della", "ogni", "sono", "si", "sì",
];

/// Content words, stemmed to their first five letters so "cycling" and
/// "cycle", "nuoto" and "nuotare" meet.
fn content(s: &str) -> Vec<String> {
    normalise(s)
        .split_whitespace()
        .filter(|w| !STOP_WORDS.contains(w))
        .map(stem)
        .collect()
}

/// A crude stem, enough to match a fact across word forms ("I knit" and
/// "knitting", "reads" and "read", "baking" and "bake"): English endings
/// off, a doubled last consonant undone, then the first five letters. The
/// five letters alone (the first scorer) missed those three.
fn stem(w: &str) -> String {
    let mut w = w.to_string();
    if w.chars().count() > 4 {
        for suffix in ["ing", "ed", "es", "s", "e"] {
            if w.ends_with(suffix) && w.chars().count() - suffix.len() >= 3 {
                w.truncate(w.len() - suffix.len());
                break;
            }
        }
    } else if w.chars().count() == 4 && w.ends_with('e') {
        w.pop();
    }
    let c: Vec<char> = w.chars().collect();
    if c.len() >= 4 && c[c.len() - 1] == c[c.len() - 2] && !"aeiou".contains(c[c.len() - 1]) {
        w.pop();
    }
    w.chars().take(5).collect()
}

fn is_none_fact(s: &str) -> bool {
    matches!(
        normalise(s).trim(),
        "none" | "never" | "mai" | "nessuno" | "nessuna" | "niente" | "no"
    )
}

/// Whether `item` (a written fact) and `fact` (a stated one) say the same:
/// most of the smaller one's content words are in the other.
fn same_fact(item: &str, fact: &str) -> bool {
    if is_none_fact(fact) || is_none_fact(item) {
        return is_none_fact(fact) && is_none_fact(item);
    }
    let a = content(item);
    let b = content(fact);
    if a.is_empty() || b.is_empty() {
        return false;
    }
    let hit = b.iter().filter(|w| a.contains(w)).count();
    ratio(hit, b.len()) >= 0.5
}

/// The written value's items, as the scorer reads them.
fn items(written: &str) -> Vec<String> {
    written
        .split([',', ';'])
        .map(|x| x.trim().to_string())
        .filter(|x| !x.is_empty())
        .collect()
}

/// Recall and precision of one field.
pub fn score_field(stated: &[String], written: &str) -> FieldScore {
    let (missed, unsupported) = field_misses(stated, written);
    let real = items(written).iter().filter(|x| !is_none_fact(x)).count();
    FieldScore {
        found: stated.len() - missed.len(),
        stated: stated.len(),
        supported: real - unsupported.len(),
        written: real,
    }
}

/// What [`score_field`] counted against a field: the stated facts not
/// found, and the written items no stated fact supports.
pub fn field_misses(stated: &[String], written: &str) -> (Vec<String>, Vec<String>) {
    let items = items(written);
    let value_is_none = items.iter().all(|x| is_none_fact(x));
    let missed = stated
        .iter()
        .filter(|f| {
            if is_none_fact(f) {
                !value_is_none
            } else {
                !(same_fact(written, f) || items.iter().any(|i| same_fact(i, f)))
            }
        })
        .cloned()
        .collect();
    let unsupported = items
        .iter()
        .filter(|i| !is_none_fact(i))
        .filter(|i| !stated.iter().any(|f| same_fact(f, i) || same_fact(i, f)))
        .cloned()
        .collect();
    (missed, unsupported)
}

/// Median and 95th percentile.
pub fn percentiles(v: &[f64]) -> (f64, f64) {
    if v.is_empty() {
        return (0.0, 0.0);
    }
    let mut s = v.to_vec();
    s.sort_by(|a, b| a.total_cmp(b));
    let at = |q: f64| s[((s.len() - 1) as f64 * q).round() as usize];
    (at(0.5), at(0.95))
}

/// The report as Markdown: the figures, the confusion matrix, the checks,
/// the fields, and the misses.
pub fn markdown(r: &DialogueReport, title: &str) -> String {
    let mut s = format!("# {title}\n\n");
    let (lm, lp) = percentiles(&r.latency_ms);
    let (fm, fp) = percentiles(&r.first_sentence_ms);
    s.push_str(&format!(
        "- dialogues: {}\n- stages right: {}/{} ({:.1} %); Italian {}/{}\n- intents right: {}/{}\n- dialogues with a cascade (two wrong turns in a row): {}\n- utterances passing every check: {}/{} ({:.1} %)\n- summary field recall {:.3}, precision {:.3}\n- latency per turn: median {:.0} ms, p95 {:.0} ms; first sentence median {:.0} ms, p95 {:.0} ms\n\n",
        r.dialogues,
        r.stages_right,
        r.annotated,
        100.0 * r.stage_accuracy(),
        r.italian_right,
        r.italian_annotated,
        r.intents_right,
        r.intents_annotated,
        r.cascades,
        r.utterances_passed,
        r.utterances,
        100.0 * ratio(r.utterances_passed, r.utterances),
        r.field_recall(),
        r.field_precision(),
        lm,
        lp,
        fm,
        fp
    ));
    s.push_str("## Stages (rows: annotated, columns: chosen)\n\n| |");
    for t in Tool::ALL {
        s.push_str(&format!(" {t} |"));
    }
    s.push_str("\n|---|");
    for _ in Tool::ALL {
        s.push_str("---|");
    }
    s.push('\n');
    for e in Tool::ALL {
        s.push_str(&format!("| {e} |"));
        for g in Tool::ALL {
            let n = r
                .confusion
                .get(e.name())
                .and_then(|m| m.get(g.name()))
                .copied()
                .unwrap_or(0);
            s.push_str(&format!(" {n} |"));
        }
        s.push('\n');
    }
    s.push_str("\n## Utterance checks\n\n| check | passed |\n|---|---|\n");
    for (name, (p, t)) in &r.checks {
        s.push_str(&format!("| {name} | {p}/{t} |\n"));
    }
    s.push_str("\n## Summary fields\n\n| field | recall | precision |\n|---|---|---|\n");
    for (name, f) in &r.fields {
        s.push_str(&format!(
            "| {name} | {}/{} | {}/{} |\n",
            f.found, f.stated, f.supported, f.written
        ));
    }
    if !r.judged.is_empty() {
        let pass = r.judged.iter().filter(|j| j.pass).count();
        s.push_str(&format!(
            "\n## Judged sample ({}, rubric in prompts/eval/utterance_judge.md)\n\n{pass}/{} pass\n\n",
            r.judge_model.as_deref().unwrap_or("local judge"),
            r.judged.len()
        ));
        for j in &r.judged {
            s.push_str(&format!(
                "- {} [{}] {}: \"{}\" → \"{}\"\n",
                if j.pass { "pass" } else { "FAIL" },
                j.stage,
                j.dialogue,
                j.user,
                j.say
            ));
        }
    }
    if !r.misses.is_empty() {
        s.push_str("\n## Stage misses\n\n");
        for m in &r.misses {
            s.push_str(&format!(
                "- {}: \"{}\" expected {} got {} (intent {} / annotated {})\n",
                m.dialogue,
                m.user,
                m.expected,
                m.got,
                m.intent.map(|i| i.to_string()).unwrap_or_default(),
                m.expected_intent.map(|i| i.to_string()).unwrap_or_default()
            ));
        }
    }
    if !r.failures.is_empty() {
        s.push_str("\n## Utterance failures\n\n");
        for f in &r.failures {
            s.push_str(&format!(
                "- {} [{} / {}]: \"{}\" → \"{}\"\n",
                f.dialogue, f.stage, f.check, f.user, f.say
            ));
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fields_match_the_users_words() {
        let s = score_field(
            &["football twice a week".into(), "cycling on Sundays".into()],
            "I play football twice a week, I go cycling on Sundays",
        );
        assert_eq!((s.found, s.stated, s.supported, s.written), (2, 2, 2, 2));
        let s = score_field(&["swimming".into()], "knitting");
        assert_eq!((s.found, s.supported, s.written), (0, 0, 1));
        let s = score_field(&["none".into()], "none");
        assert_eq!((s.found, s.written), (1, 0));
    }
}
