//! Exact scorers for answers with countable truths: the number said, the
//! names mentioned (precision and recall against the truth, wrong names from
//! the vocabulary counted against precision), yes/no. Faithfulness says whether
//! an answer is grounded; these say whether it is right.

use super::truth::Truth;
use serde::Serialize;

#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct Exact {
    /// Right or wrong; `None` for free-text truths.
    pub correct: Option<bool>,
    pub precision: Option<f64>,
    pub recall: Option<f64>,
}

/// Lowercase words, punctuation as spaces, a trailing plural `s` dropped, so
/// that "Swimming." and "swimming" and "poses"/"pose" meet.
fn words(s: &str) -> Vec<String> {
    s.to_lowercase()
        .split(|c: char| !c.is_alphanumeric() && c != '%' && c != '.')
        .flat_map(|w| w.split('.'))
        .filter(|w| !w.is_empty())
        .map(|w| {
            let w = w.replace('_', " ");
            if w.len() > 3 && w.ends_with('s') && !w.ends_with("ss") {
                w[..w.len() - 1].to_string()
            } else {
                w
            }
        })
        .collect()
}

/// Whether `answer` names `item` (all its words, in order, as whole words).
pub fn mentions(answer: &str, item: &str) -> bool {
    let a = words(answer);
    let i: Vec<String> = words(&item.replace('_', " "));
    if i.is_empty() {
        return false;
    }
    a.windows(i.len()).any(|w| w == i.as_slice())
}

const NUMBER_WORDS: [(&str, u32); 42] = [
    ("zero", 0),
    ("none", 0),
    ("nobody", 0),
    ("no one", 0),
    ("one", 1),
    ("two", 2),
    ("three", 3),
    ("four", 4),
    ("five", 5),
    ("six", 6),
    ("seven", 7),
    ("eight", 8),
    ("nine", 9),
    ("ten", 10),
    ("eleven", 11),
    ("twelve", 12),
    ("thirteen", 13),
    ("fourteen", 14),
    ("fifteen", 15),
    ("sixteen", 16),
    ("seventeen", 17),
    ("eighteen", 18),
    ("nineteen", 19),
    ("twenty", 20),
    ("nessuno", 0),
    ("uno", 1),
    ("una", 1),
    ("due", 2),
    ("tre", 3),
    ("quattro", 4),
    ("cinque", 5),
    ("sei", 6),
    ("sette", 7),
    ("otto", 8),
    ("nove", 9),
    ("dieci", 10),
    ("undici", 11),
    ("dodici", 12),
    ("tredici", 13),
    ("quattordici", 14),
    ("quindici", 15),
    ("venti", 20),
];

/// The first number in `answer`, in digits or words.
pub fn first_number(answer: &str) -> Option<f64> {
    let lower = answer.to_lowercase();
    let mut best: Option<(usize, f64)> = None;
    // Digits, with an optional decimal part.
    let bytes: Vec<char> = lower.chars().collect();
    let mut i = 0;
    let mut pos = 0;
    while i < bytes.len() {
        if bytes[i].is_ascii_digit() {
            let start = i;
            while i < bytes.len()
                && (bytes[i].is_ascii_digit()
                    || (bytes[i] == '.' && i + 1 < bytes.len() && bytes[i + 1].is_ascii_digit()))
            {
                i += 1;
            }
            let s: String = bytes[start..i].iter().collect();
            if let Ok(v) = s.parse::<f64>() {
                best = Some((pos, v));
            }
            break;
        }
        pos += bytes[i].len_utf8();
        i += 1;
    }
    let ws = words(&lower);
    let joined = format!(" {} ", ws.join(" "));
    for (w, v) in NUMBER_WORDS {
        if let Some(p) = joined.find(&format!(" {w} ")) {
            // Compare positions in the word-joined text against the digit's
            // position in the original: close enough for "first".
            let p = lower.find(w.split(' ').next().unwrap_or(w)).unwrap_or(p);
            if best.is_none_or(|(bp, _)| p < bp) {
                best = Some((p, v as f64));
            }
        }
    }
    best.map(|(_, v)| v)
}

/// Yes or no, from the first word that says either.
pub fn yes_no(answer: &str) -> Option<bool> {
    for w in words(answer) {
        match w.as_str() {
            "yes" | "yeah" | "yep" | "sì" | "si" | "certo" | "true" | "indeed" => {
                return Some(true)
            }
            "no" | "not" | "nobody" | "none" | "non" | "nessuno" | "false" | "neither" => {
                return Some(false)
            }
            _ => {}
        }
    }
    None
}

fn prf(answer: &str, truth: &[String], vocabulary: &[String]) -> (f64, f64) {
    let hit = truth.iter().filter(|t| mentions(answer, t)).count();
    let named = vocabulary
        .iter()
        .chain(truth.iter().filter(|t| !vocabulary.contains(t)))
        .filter(|v| mentions(answer, v))
        .count();
    let recall = if truth.is_empty() {
        if named == 0 {
            1.0
        } else {
            0.0
        }
    } else {
        hit as f64 / truth.len() as f64
    };
    let precision = if named == 0 {
        if truth.is_empty() {
            1.0
        } else {
            0.0
        }
    } else {
        hit as f64 / named as f64
    };
    (precision, recall)
}

/// Score `answer` against `truth`. For a count with names, the vocabulary of
/// names is `people` (everyone in the study).
pub fn score(answer: &str, truth: &Truth, people: &[String]) -> Exact {
    match truth {
        Truth::Count { n, names } => {
            let said = first_number(answer);
            let correct = said.is_some_and(|v| (v - *n as f64).abs() < 1e-9);
            if names.is_empty() {
                Exact {
                    correct: Some(correct),
                    precision: None,
                    recall: None,
                }
            } else {
                let (p, r) = prf(answer, names, people);
                Exact {
                    correct: Some(correct),
                    precision: Some(p),
                    recall: Some(r),
                }
            }
        }
        Truth::List { items, vocabulary } => {
            let (p, r) = prf(answer, items, vocabulary);
            Exact {
                correct: Some(p == 1.0 && r == 1.0),
                precision: Some(p),
                recall: Some(r),
            }
        }
        Truth::YesNo { yes } => Exact {
            correct: Some(yes_no(answer) == Some(*yes)),
            ..Default::default()
        },
        Truth::Number { value, tolerance } => Exact {
            correct: Some(
                first_number(answer).is_some_and(|v| (v - value).abs() <= *tolerance + 1e-9),
            ),
            ..Default::default()
        },
        Truth::Text { .. } => Exact::default(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn people() -> Vec<String> {
        ["Giulia", "Hana", "Nora", "Tom", "Alex"]
            .map(String::from)
            .to_vec()
    }

    #[test]
    fn counts_need_the_number_and_the_names() {
        let t = Truth::Count {
            n: 3,
            names: vec!["Giulia".into(), "Hana".into(), "Nora".into()],
        };
        let right = score("Three people swim: Giulia, Hana and Nora.", &t, &people());
        assert_eq!(
            right,
            Exact {
                correct: Some(true),
                precision: Some(1.0),
                recall: Some(1.0)
            }
        );
        let wrong = score("2 people: Tom and Alex.", &t, &people());
        assert_eq!(wrong.correct, Some(false));
        assert_eq!(wrong.recall, Some(0.0));
        assert_eq!(wrong.precision, Some(0.0));
        let half = score("3: Giulia and Tom.", &t, &people());
        assert_eq!(half.correct, Some(true));
        assert!((half.recall.unwrap() - 1.0 / 3.0).abs() < 1e-9);
        assert_eq!(half.precision, Some(0.5));
        assert_eq!(
            score(
                "Nobody does.",
                &Truth::Count {
                    n: 0,
                    names: vec![]
                },
                &people()
            )
            .correct,
            Some(true)
        );
        assert_eq!(score("I don't know.", &t, &people()).correct, Some(false));
    }

    #[test]
    fn lists_yes_no_and_numbers() {
        let vocab: Vec<String> = ["tree", "chair", "mountain", "half_moon"]
            .map(String::from)
            .to_vec();
        let t = Truth::List {
            items: vec!["tree".into(), "half_moon".into()],
            vocabulary: vocab,
        };
        assert_eq!(
            score("The tree pose and the half moon pose.", &t, &[]).correct,
            Some(true)
        );
        let e = score("Chair and mountain poses.", &t, &[]);
        assert_eq!(
            (e.correct, e.precision, e.recall),
            (Some(false), Some(0.0), Some(0.0))
        );
        let yes = Truth::YesNo { yes: true };
        assert_eq!(score("Yes, Giulia does.", &yes, &[]).correct, Some(true));
        assert_eq!(score("No, nobody is.", &yes, &[]).correct, Some(false));
        assert_eq!(score("Sì, Giulia.", &yes, &[]).correct, Some(true));
        let n = Truth::Number {
            value: 66.7,
            tolerance: 5.0,
        };
        assert_eq!(score("About 65% of them.", &n, &[]).correct, Some(true));
        assert_eq!(score("40%.", &n, &[]).correct, Some(false));
        assert_eq!(
            score(
                "Level 2.",
                &Truth::Number {
                    value: 2.0,
                    tolerance: 0.0
                },
                &[]
            )
            .correct,
            Some(true)
        );
        assert_eq!(
            score("anything", &Truth::Text { text: "x".into() }, &[]),
            Exact::default()
        );
    }

    #[test]
    fn mentions_whole_words_only() {
        assert!(mentions("Giulia swims", "giulia"));
        assert!(!mentions("Giuliana swims", "Giulia"));
        assert!(mentions("science fiction and cooking", "science fiction"));
        assert!(mentions("She likes paintings", "painting"));
        assert_eq!(first_number("two, maybe 3"), Some(2.0));
        assert_eq!(first_number("level 3"), Some(3.0));
        assert_eq!(first_number("no digits"), None);
    }
}
