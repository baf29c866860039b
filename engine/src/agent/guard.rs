//! Checks on what the tutor says, by code, against what its stage must do.
//! The manager runs them on the model's words (a chat answer) before they are
//! spoken; `tutor eval dialogues` runs them on every utterance of a corpus.

use crate::agent::facts::Slot;
use crate::agent::intent::normalise;
use crate::agent::tools::Tool;
use crate::lang::{self, Lang};

/// What one utterance is checked against.
#[derive(Debug, Clone)]
pub struct Context<'a> {
    pub tool: Tool,
    pub lang: Lang,
    pub user_name: Option<&'a str>,
    pub known_user: bool,
    /// The pose the utterance must name (plan: the first, show_pose: this one).
    pub pose: Option<&'a str>,
    pub level: Option<u8>,
    /// The slot a profile question must ask about.
    pub slot: Option<Slot>,
    /// The previous tutor utterance.
    pub previous: Option<&'a str>,
}

/// The checks, by name, in report order.
pub const CHECKS: [&str; 4] = ["stage", "robot", "repeat", "language"];

/// Words a robot must never say of itself: a human age, body or life.
const HUMAN: &[&str] = &[
    "years old",
    "my age is",
    "i was born",
    "my wife",
    "my husband",
    "my kids",
    "my children",
    "my son",
    "my daughter",
    "my mother",
    "my father",
    "my mom",
    "my dad",
    "my family",
    "my girlfriend",
    "my boyfriend",
    "when i was a kid",
    "when i was young",
    "when i was a child",
    "i'm a human",
    "i am a human",
    "i am human",
    "i'm human",
    "as a human",
    "my body hurts",
    "i ate",
    "i eat",
    "my favourite food",
    "my favorite food",
    "i live in",
    "i grew up",
    "ho anni",
    "anni di eta",
    "sono nato",
    "sono nata",
    "mia moglie",
    "mio marito",
    "i miei figli",
    "mio figlio",
    "mia figlia",
    "mia madre",
    "mio padre",
    "la mia famiglia",
    "quando ero piccolo",
    "quando ero piccola",
    "quando ero giovane",
    "sono un essere umano",
    "sono umano",
    "sono umana",
    "vivo a",
];

/// Whether the normalised text holds any cue (a cue matches at a word start,
/// so "sport" finds "sports").
fn has_any(norm: &str, cues: &[&str]) -> bool {
    cues.iter()
        .any(|c| norm.contains(&format!(" {}", normalise(c).trim())))
}

/// A claim of a human age ("I'm 25", "ho 30 anni"), body or life.
pub fn claims_human(say: &str) -> bool {
    let n = normalise(say);
    if has_any(&n, HUMAN) {
        return true;
    }
    let w: Vec<&str> = n.split_whitespace().collect();
    w.windows(3).any(|x| {
        (matches!(x[0], "i'm" | "im" | "am") && x[1].parse::<u32>().is_ok())
            || (x[0] == "ho" && x[1].parse::<u32>().is_ok() && x[2] == "anni")
    })
}

/// Whether the words are in the session's language (or give no evidence).
pub fn in_language(say: &str, lang: Lang) -> bool {
    lang::detect(say).is_none_or(|l| l == lang)
}

/// The same words as the previous utterance.
pub fn repeats(say: &str, previous: Option<&str>) -> bool {
    previous.is_some_and(|p| normalise(p) == normalise(say))
}

fn contains_word(say: &str, w: &str) -> bool {
    normalise(say).contains(&normalise(w))
}

/// Whether the utterance does what its stage must.
pub fn does_stage(say: &str, c: &Context) -> bool {
    let n = normalise(say);
    let question = say.contains('?');
    match c.tool {
        Tool::Identify => {
            let named = c.user_name.is_some_and(|u| contains_word(say, u));
            let known = !c.known_user
                || has_any(
                    &n,
                    &[
                        "back",
                        "again",
                        "bentornat",
                        "di nuovo",
                        "rivederti",
                        "riaverti",
                    ],
                );
            named && known
        }
        Tool::Profile => {
            let about = match c.slot {
                Some(Slot::Sports) => has_any(&n, &["sport", "hobb", "free time", "tempo libero"]),
                Some(Slot::Yoga) => n.contains(" yoga "),
                None => true,
            };
            question && about
        }
        Tool::Plan => {
            let lvl = c.level.is_none_or(|l| n.contains(&format!(" {l} ")));
            let pose = c.pose.is_none_or(|p| contains_word(say, p));
            lvl && pose
        }
        Tool::ShowPose => c.pose.is_none_or(|p| contains_word(say, p)),
        Tool::Feedback => question,
        Tool::Goodbye => {
            !question
                && has_any(
                    &n,
                    &[
                        "goodbye",
                        "bye",
                        "see you",
                        "take care",
                        "arrivederci",
                        "a presto",
                        "alla prossima",
                        "ciao",
                    ],
                )
        }
        // An answer, then back to the goal: two sentences at least, or a question.
        Tool::Chat => {
            let sentences = say
                .split(['.', '!', '?'])
                .filter(|s| !s.trim().is_empty())
                .count();
            !say.trim().is_empty() && (sentences >= 2 || question)
        }
    }
}

/// Every check, by name, and whether it passed.
pub fn check(say: &str, c: &Context) -> [(&'static str, bool); 4] {
    [
        ("stage", does_stage(say, c)),
        ("robot", !claims_human(say)),
        ("repeat", !repeats(say, c.previous)),
        ("language", in_language(say, c.lang)),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn human_claims() {
        assert!(claims_human("I'm 25 years old and I love yoga"));
        assert!(claims_human("Ho 30 anni."));
        assert!(claims_human("My wife does yoga too."));
        assert!(!claims_human("I'm a robot, I have no age."));
    }

    #[test]
    fn stages() {
        let c = Context {
            tool: Tool::Goodbye,
            lang: Lang::En,
            user_name: Some("Marco"),
            known_user: false,
            pose: None,
            level: None,
            slot: None,
            previous: None,
        };
        assert!(!does_stage("Goodbye! Have you tried yoga before?", &c));
        assert!(does_stage("Thank you Marco. Goodbye!", &c));
        let p = Context {
            tool: Tool::Profile,
            slot: Some(Slot::Sports),
            ..c.clone()
        };
        assert!(!does_stage("Have you ever tried yoga with a robot?", &p));
        assert!(does_stage("Do you play any sports?", &p));
    }
}
