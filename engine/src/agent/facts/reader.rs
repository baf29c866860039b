//! A second reader, after the session, for what the word lists missed. Each
//! clause the user said that no filed fact covers is put to the model as a
//! constrained choice of one word (which field, or none), and filed as the
//! user said it. The model picks a field and never writes a fact, so nothing
//! it adds was not said; a clause it misfiles costs precision, which the
//! dialogue evaluation counts. The lists stay the floor: the reader only adds.

use super::clauses::{about_someone_else, is_ack, norm, statements, words_count};
use super::cues::{PAST, TRY_WISH, WISH};
use super::{never_or, Facts};
use crate::agent::intent::has;
use crate::agent::intent::is_filler;
use crate::llm::{Grammar, LanguageModel, LlmError, Message, Role, SampleOpts};
use serde::Serialize;

/// Where in the session a line was said: what it can be about.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Phase {
    /// Before the training: sports, pastimes, yoga experience.
    Profile,
    /// During the poses and at the feedback question: how it went.
    Training,
}

/// One line the user said, with the tutor's words before it.
#[derive(Debug, Clone, Serialize)]
pub struct Heard {
    pub phase: Phase,
    pub tutor: Option<String>,
    pub text: String,
}

/// A clause no filed fact covers, with its sentence for context.
#[derive(Debug, Clone, PartialEq)]
pub struct Candidate {
    pub phase: Phase,
    /// The clause speaks of the past: before the training it can only be
    /// a past sport or yoga experience.
    pub past: bool,
    pub tutor: Option<String>,
    pub sentence: String,
    pub text: String,
}

/// The fields the model may choose, by the one word it writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Label {
    Sport,
    Past,
    Hobby,
    Yoga,
    Hard,
    Opinion,
    Nothing,
}

impl Label {
    pub fn word(self) -> &'static str {
        match self {
            Label::Sport => "sport",
            Label::Past => "past",
            Label::Hobby => "hobby",
            Label::Yoga => "yoga",
            Label::Hard => "hard",
            Label::Opinion => "opinion",
            Label::Nothing => "nothing",
        }
    }

    /// What a line of this phase can be: a pose's strain is not a hobby,
    /// a sport named before the training is not about today's poses.
    fn allowed(phase: Phase, past: bool) -> &'static [Label] {
        match phase {
            Phase::Profile if past => &[Label::Past, Label::Yoga, Label::Nothing],
            Phase::Profile => &[
                Label::Sport,
                Label::Past,
                Label::Hobby,
                Label::Yoga,
                Label::Nothing,
            ],
            Phase::Training => &[Label::Hard, Label::Opinion, Label::Past, Label::Nothing],
        }
    }
}

/// The instructions and worked examples, evaluated once per session (the
/// prefix cache keeps them). The examples are invented for this prompt;
/// none comes from a corpus the reader is measured on.
const SYSTEM: &str =
    "You sort what a user told a yoga robot. Answer with one word and a full stop:\n\
sport: a sport or exercise the user does now\n\
past: a sport or exercise the user did before and no longer does\n\
hobby: a pastime of the user that is not a sport\n\
yoga: the user's own experience of yoga before today\n\
hard: something in today's poses that was hard, tiring or painful for the user\n\
opinion: what the user thinks of today's session or how it went\n\
nothing: none of these (a greeting, a name, a question, small talk, a wish, \
someone else's activity, the user's job)";

const EXAMPLES: &[(&str, &str, &str)] = &[
    (
        "Do you do any sport?",
        "I go to the pool on Tuesdays.",
        "sport",
    ),
    (
        "Do you do any sport?",
        "Back in school I was on the volleyball team.",
        "past",
    ),
    (
        "Do you do any sport?",
        "Mostly I bake bread and do crosswords.",
        "hobby",
    ),
    (
        "Have you done yoga before?",
        "A few classes at my gym, years ago.",
        "yoga",
    ),
    ("Hold the pose.", "My calves are burning.", "hard"),
    (
        "How did you find the session?",
        "Really relaxing, I liked it.",
        "opinion",
    ),
    ("Do you do any sport?", "My wife plays tennis.", "nothing"),
    (
        "Hello! What's your name?",
        "Lovely weather today.",
        "nothing",
    ),
    ("Fai sport?", "Vado in piscina il giovedì.", "sport"),
    (
        "Hai mai fatto yoga?",
        "Qualche lezione online durante il lockdown.",
        "yoga",
    ),
    ("Tieni la posizione.", "Mi tira la schiena.", "hard"),
    ("Com'è andata?", "Mi è piaciuta, rilassante.", "opinion"),
];

/// The clauses of what the user said that no filed fact covers.
pub fn candidates(heard: &[Heard], facts: &Facts) -> Vec<Candidate> {
    let filed: Vec<String> = [
        &facts.current_sports,
        &facts.hobbies,
        &facts.past_sports,
        &facts.yoga_experience,
        &facts.difficulties,
        &facts.feedback,
    ]
    .iter()
    .flat_map(|f| f.iter())
    .flat_map(|x| stems(x))
    .collect();
    let mut out: Vec<Candidate> = Vec::new();
    for h in heard {
        for s in statements(&h.text) {
            let left: Vec<&str> = s
                .pieces
                .iter()
                .filter(|p| !is_ack(&p.norm) && !is_filler(&p.norm))
                // What the lists know is no fact of the user's is never put
                // to the model: someone else's sport, a wish, an interjection
                // ("Ugh", "Man") standing before the clause.
                .filter(|p| {
                    !about_someone_else(&p.norm)
                        && !has(&p.norm, TRY_WISH)
                        && !has(&p.norm, WISH)
                        && words_count(&p.norm) >= 2
                })
                .filter(|p| {
                    let w = stems(&p.text);
                    !w.is_empty() && w.iter().filter(|x| filed.contains(x)).count() * 2 < w.len()
                })
                .map(|p| p.text.as_str())
                .collect();
            if left.is_empty() {
                continue;
            }
            let text = left.join(", ");
            if words_count(&text) < 2 || out.iter().any(|c| c.text == text) {
                continue;
            }
            out.push(Candidate {
                phase: h.phase,
                past: has(&norm(&text), PAST),
                tutor: h.tutor.clone(),
                sentence: s
                    .pieces
                    .iter()
                    .map(|p| p.text.as_str())
                    .collect::<Vec<_>>()
                    .join(", "),
                text,
            });
        }
    }
    out
}

/// Content words cut to five letters: enough to see that a clause's words
/// are already in a filed fact.
fn stems(text: &str) -> Vec<String> {
    const SMALL: &[&str] = &[
        "the", "and", "but", "with", "that", "this", "have", "was", "for", "very", "just", "una",
        "uno", "per", "con", "che", "del", "della", "sono", "anche", "molto", "really",
    ];
    norm(text)
        .split_whitespace()
        .filter(|w| w.chars().count() >= 3 && !SMALL.contains(w))
        .map(|w| w.chars().take(5).collect())
        .collect()
}

fn messages(c: &Candidate) -> Vec<Message> {
    let mut m = vec![Message::new(Role::System, SYSTEM)];
    for (robot, user, label) in EXAMPLES {
        m.push(Message::new(
            Role::User,
            format!("Robot: \"{robot}\"\nUser: \"{user}\""),
        ));
        m.push(Message::new(Role::Assistant, format!("{label}.")));
    }
    let robot = c.tutor.as_deref().unwrap_or("Hello!");
    let mut q = format!("Robot: \"{robot}\"\nUser: \"{}\"", c.sentence);
    if c.text != c.sentence {
        q.push_str(&format!("\nSort only: \"{}\"", c.text));
    }
    m.push(Message::new(Role::User, q));
    m
}

/// The model's choice for one clause, among those its phase allows.
pub fn label(llm: &mut dyn LanguageModel, c: &Candidate) -> Result<Label, LlmError> {
    llm.start(&messages(c))?;
    let allowed = Label::allowed(c.phase, c.past);
    let words: Vec<&str> = allowed.iter().map(|l| l.word()).collect();
    let picked = llm.sample(
        &Grammar::one_of(&words, "."),
        &SampleOpts::greedy(6),
        &mut |_| {},
    )?;
    let picked = picked.trim().trim_end_matches('.');
    // The grammar allows only these; a backend without grammars is held to
    // them here too.
    Ok(allowed
        .iter()
        .copied()
        .find(|l| l.word() == picked)
        .unwrap_or(Label::Nothing))
}

/// What the reader did, for the session's log and the evaluation.
#[derive(Debug, Clone, Default, Serialize)]
pub struct ReadReport {
    pub candidates: usize,
    /// (field key, clause) for each fact the reader filed.
    pub filed: Vec<(String, String)>,
}

/// Label every uncovered clause and file those the model placed in a field.
pub fn read(
    llm: &mut dyn LanguageModel,
    heard: &[Heard],
    facts: &mut Facts,
) -> Result<ReadReport, LlmError> {
    let cands = candidates(heard, facts);
    let mut report = ReadReport {
        candidates: cands.len(),
        ..Default::default()
    };
    for c in &cands {
        let (key, list) = match label(llm, c)? {
            Label::Sport => ("current_sports", &mut facts.current_sports),
            Label::Past => ("past_sports", &mut facts.past_sports),
            Label::Hobby => ("hobbies", &mut facts.hobbies),
            Label::Yoga => ("yoga_experience", &mut facts.yoga_experience),
            Label::Hard => ("difficulties", &mut facts.difficulties),
            Label::Opinion => ("feedback", &mut facts.feedback),
            Label::Nothing => continue,
        };
        let text = if key == "yoga_experience" {
            never_or(&c.text)
        } else {
            c.text.clone()
        };
        // The user's own "no" or "never", as the lists filed it, wins: a
        // clause beside it would contradict it (measured: replacing it lost
        // more true "never"s than it found experiences).
        let none = |x: &str| matches!(norm(x).trim(), "none" | "never" | "mai" | "nessuno");
        if list.iter().any(|x| none(x)) || none(&text) && !list.is_empty() {
            continue;
        }
        Facts::add(list, text.clone());
        report.filed.push((key.to_string(), text));
    }
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::llm::FakeLlm;

    fn heard(phase: Phase, text: &str) -> Heard {
        Heard {
            phase,
            tutor: None,
            text: text.into(),
        }
    }

    #[test]
    fn a_clause_already_filed_is_not_asked_again() {
        let mut f = Facts::default();
        f.current_sports.push("play football twice a week".into());
        let h = [heard(
            Phase::Profile,
            "I play football twice a week, and I restore old radios.",
        )];
        let c = candidates(&h, &f);
        assert_eq!(c.len(), 1, "{c:?}");
        assert_eq!(c[0].text, "I restore old radios");
    }

    #[test]
    fn what_the_lists_know_is_no_fact_is_never_asked() {
        let h = [
            heard(Phase::Profile, "My son plays rugby."),
            heard(
                Phase::Profile,
                "I'd love to try paddleboarding this summer.",
            ),
            heard(Phase::Training, "Ugh."),
        ];
        assert!(candidates(&h, &Facts::default()).is_empty());
    }

    #[test]
    fn a_clause_about_the_past_is_a_past_sport_or_nothing() {
        let c = candidates(
            &[heard(Phase::Profile, "I used to bowl in a league.")],
            &Facts::default(),
        );
        assert!(c[0].past);
        let mut llm = FakeLlm::new([serde_json::json!("hobby")]);
        assert_eq!(label(&mut llm, &c[0]).unwrap(), Label::Nothing);
    }

    #[test]
    fn questions_requests_and_acknowledgements_are_no_candidates() {
        let h = [
            heard(Phase::Profile, "Okay."),
            heard(Phase::Profile, "Can we start now?"),
            heard(Phase::Training, "What is this pose called?"),
        ];
        assert!(candidates(&h, &Facts::default()).is_empty());
    }

    #[test]
    fn the_model_chooses_the_field_and_the_users_words_are_filed() {
        let h = [
            heard(Phase::Profile, "I restore old radios."),
            heard(
                Phase::Training,
                "My wrists were complaining the whole time.",
            ),
            heard(Phase::Profile, "Sometimes I sit on the balcony."),
        ];
        let mut f = Facts::default();
        let mut llm = FakeLlm::new([
            serde_json::json!("hobby"),
            serde_json::json!("hard"),
            serde_json::json!("nothing"),
        ]);
        let r = read(&mut llm, &h, &mut f).unwrap();
        assert_eq!(r.candidates, 3);
        assert_eq!(r.filed.len(), 2);
        assert_eq!(f.hobbies, vec!["I restore old radios".to_string()]);
        assert_eq!(f.difficulties.len(), 1);
        assert!(f.difficulties[0].contains("wrists were complaining"));
        assert!(f.current_sports.is_empty() && f.feedback.is_empty());
    }

    #[test]
    fn the_users_own_never_is_kept() {
        let mut f = Facts::default();
        f.yoga_experience.push("never".into());
        let h = [heard(
            Phase::Profile,
            "My knees creak on the stairs these days.",
        )];
        let mut llm = FakeLlm::new([serde_json::json!("yoga")]);
        let r = read(&mut llm, &h, &mut f).unwrap();
        assert!(r.filed.is_empty());
        assert_eq!(f.yoga_experience, vec!["never".to_string()]);
    }

    #[test]
    fn a_field_the_phase_does_not_allow_is_never_chosen() {
        let c = Candidate {
            phase: Phase::Training,
            past: false,
            tutor: None,
            sentence: "My back is sore".into(),
            text: "My back is sore".into(),
        };
        let mut llm = FakeLlm::new([serde_json::json!("hobby"), serde_json::json!("hard")]);
        assert_eq!(label(&mut llm, &c).unwrap(), Label::Nothing);
        assert_eq!(label(&mut llm, &c).unwrap(), Label::Hard);
    }
}
