//! Session languages and a small detector: the paper's study ran in Italian, and
//! the first user utterance usually says which language the session is in.

use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Lang {
    En,
    It,
}

impl Lang {
    pub fn code(self) -> &'static str {
        match self {
            Lang::En => "en",
            Lang::It => "it",
        }
    }
}

impl fmt::Display for Lang {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.code())
    }
}

impl FromStr for Lang {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.to_ascii_lowercase().as_str() {
            "en" | "english" => Ok(Lang::En),
            "it" | "italian" | "italiano" => Ok(Lang::It),
            other => Err(format!("unknown language {other:?} (expected en or it)")),
        }
    }
}

const IT_WORDS: &[&str] = &[
    "ciao",
    "sono",
    "mi",
    "chiamo",
    "il",
    "la",
    "che",
    "non",
    "di",
    "e",
    "è",
    "un",
    "una",
    "per",
    "come",
    "sto",
    "bene",
    "grazie",
    "buongiorno",
    "faccio",
    "gioco",
    "mio",
    "nome",
    "si",
    "sì",
    "anche",
    "ho",
    "mi",
    "piace",
    "molto",
    "io",
    "allora",
    "va",
    "vorrei",
    "basta",
    "pronto",
    "pronta",
];
const EN_WORDS: &[&str] = &[
    "hi", "hello", "i", "am", "i'm", "my", "name", "is", "the", "and", "a", "to", "you", "yes",
    "no", "do", "like", "play", "ready", "it", "that", "what", "good", "thanks", "thank", "was",
    "of", "me",
];

/// A function word of either language ("the", "che"): never a name.
pub fn is_common_word(w: &str) -> bool {
    IT_WORDS.contains(&w) || EN_WORDS.contains(&w)
}

/// The more likely language of `text`, or `None` when there is no evidence.
pub fn detect(text: &str) -> Option<Lang> {
    let lower = text.to_lowercase();
    let words: Vec<&str> = lower
        .split(|c: char| !(c.is_alphanumeric() || c == '\'' || c == 'è' || c == 'ì'))
        .filter(|w| !w.is_empty())
        .collect();
    let it = words.iter().filter(|w| IT_WORDS.contains(w)).count();
    let en = words.iter().filter(|w| EN_WORDS.contains(w)).count();
    match it.cmp(&en) {
        std::cmp::Ordering::Greater => Some(Lang::It),
        std::cmp::Ordering::Less => Some(Lang::En),
        std::cmp::Ordering::Equal => None,
    }
}

/// The days of the week in both languages (Italian with and without the
/// accent, as people type them): a day says when, never who or what.
pub const WEEKDAYS: &[&str] = &[
    "monday",
    "tuesday",
    "wednesday",
    "thursday",
    "friday",
    "saturday",
    "sunday",
    "lunedi",
    "martedi",
    "mercoledi",
    "giovedi",
    "venerdi",
    "lunedì",
    "martedì",
    "mercoledì",
    "giovedì",
    "venerdì",
    "sabato",
    "domenica",
];

/// A day of the week, or days ("mondays").
pub fn is_weekday(w: &str) -> bool {
    WEEKDAYS.contains(&w) || w.strip_suffix('s').is_some_and(|d| WEEKDAYS.contains(&d))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn detects_both_languages() {
        assert_eq!(detect("Ciao, mi chiamo Giulia"), Some(Lang::It));
        assert_eq!(detect("Hello, my name is Marco"), Some(Lang::En));
        assert_eq!(detect("Marco"), None);
    }
}
