//! The original system's `Summary.txt` (`../shared/reference/paper-data-formats.md`):
//! an LLM-written summary in one of two layouts, then a block of `- Key: value`
//! facts its code appended. A lab moving to tutor brings these files; they are
//! read here so that what they say reaches the graph whole, without asking a
//! model for what the code wrote plainly.
//!
//! Labels are matched by meaning, not by string: the model that wrote them
//! varied its wording from file to file ("User sport practiced currently:",
//! "… and frequency:", "Sports currently practiced by the user:").

use super::summary::is_none;

/// Which of the paper's two layouts a summary is in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Layout {
    /// Numbered fields under bold headings.
    Structured,
    /// Free paragraphs, then "The user's most important information is:".
    Narrative,
}

/// What a paper summary says, by field.
#[derive(Debug, Clone, PartialEq)]
pub struct PaperSummary {
    pub layout: Layout,
    pub name: Option<String>,
    /// As written ("English", "Italian").
    pub language: Option<String>,
    pub level: Option<u8>,
    pub practiced: Vec<String>,
    pub correct: Vec<String>,
    /// Labelled free-text fields, by the keys of
    /// [`super::summary::FACT_FIELDS`], only those that hold a value.
    pub fields: Vec<(&'static str, String)>,
    /// The narrative's paragraphs (empty in the structured layout).
    pub prose: String,
}

impl PaperSummary {
    pub fn field(&self, key: &str) -> Option<&str> {
        self.fields
            .iter()
            .find(|(k, _)| *k == key)
            .map(|(_, v)| v.as_str())
    }
}

/// What a label means.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Meaning {
    Name,
    Language,
    Level,
    Practiced,
    Correct,
    Field(&'static str),
}

/// The label of `line` with its markup and numbering taken off, lowercased:
/// `**2) User sport practiced currently:**` → `user sport practiced currently`.
fn bare_label(label: &str) -> String {
    let l = label.trim().trim_matches(|c: char| "*#-•_ \t".contains(c));
    // "1)", "1.", "(1)", "1 -"
    let l = l.trim_start_matches('(');
    let digits = l.chars().take_while(char::is_ascii_digit).count();
    let l = if digits > 0 && digits < 3 {
        l[digits..].trim_start_matches([')', '.', '-', ' '])
    } else {
        l
    };
    l.trim_matches(|c: char| "*#-•_ :\t".contains(c))
        .to_lowercase()
}

fn has(l: &str, words: &[&str]) -> bool {
    words.iter().any(|w| l.contains(w))
}

/// What a label says it holds, by the words in it (English or Italian).
fn meaning(label: &str) -> Option<Meaning> {
    let l = bare_label(label);
    if l.is_empty() || l.len() > 80 {
        return None;
    }
    if has(&l, &["pose", "posizion", "asana"]) {
        if has(&l, &["correct", "success", "corrett", "riuscit"]) {
            return Some(Meaning::Correct);
        }
        if has(
            &l,
            &[
                "practi", "done", "perform", "attempt", "tried", "pratic", "eseguit", "svolt",
            ],
        ) {
            return Some(Meaning::Practiced);
        }
    }
    if has(
        &l,
        &["difficult", "problem", "struggl", "challeng", "difficolt"],
    ) {
        return Some(Meaning::Field("difficulties"));
    }
    if has(
        &l,
        &["feedback", "opinion", "comment", "impression", "opinione"],
    ) {
        return Some(Meaning::Field("feedback"));
    }
    if l.contains("yoga") {
        return Some(Meaning::Field("yoga_experience"));
    }
    if l.contains("sport") {
        let past = has(
            &l,
            &["past", "previous", "former", "used", "passat", "precedent"],
        );
        return Some(Meaning::Field(if past {
            "past_sports"
        } else {
            "current_sports"
        }));
    }
    if has(
        &l,
        &[
            "hobb",
            "interest",
            "interess",
            "pastime",
            "passion",
            "passatemp",
        ],
    ) {
        return Some(Meaning::Field("hobbies"));
    }
    // Short labels only from here: "name" inside a long label is prose.
    if l.split_whitespace().count() > 4 {
        return None;
    }
    // Whole words: "allenamento" holds "name".
    let word = |w: &[&str]| l.split_whitespace().any(|x| w.contains(&x));
    if word(&["level", "livello"]) {
        return Some(Meaning::Level);
    }
    if word(&["language", "lingua"]) {
        return Some(Meaning::Language);
    }
    if word(&["name", "nome"]) {
        return Some(Meaning::Name);
    }
    None
}

/// `Label: value` when `line` is one whose label means something.
fn labelled(line: &str) -> Option<(Meaning, &str)> {
    let (label, value) = line.split_once(':')?;
    // A value that starts with "//" is a URL's scheme, not a label's end.
    if value.starts_with("//") {
        return None;
    }
    meaning(label).map(|m| (m, value.trim().trim_matches('*').trim()))
}

/// A bold heading (`**Training Session:**`, `**Additional Information**:`)
/// or a Markdown one.
fn is_heading(line: &str) -> bool {
    let t = line.trim().trim_end_matches(':');
    (t.starts_with("**") && t.ends_with("**") && labelled(t).is_none()) || t.starts_with('#')
}

/// The line that opens the narrative layout's block of facts.
fn opens_facts(line: &str) -> bool {
    let l = line.trim().to_lowercase();
    (l.contains("most important information") || l.contains("informazioni più importanti"))
        && l.ends_with(':')
}

/// "Beginner" → 1, "Intermediate" → 2, "Advanced" → 3 (and the Italian words,
/// and a digit).
pub fn level_word(s: &str) -> Option<u8> {
    let l = s.trim().to_lowercase();
    if let Some(d) = l
        .chars()
        .find(char::is_ascii_digit)
        .and_then(|c| c.to_digit(10))
    {
        return (1..=3).contains(&d).then_some(d as u8);
    }
    if has(
        &l,
        &[
            "beginner",
            "principiant",
            "base",
            "easy",
            "facile",
            "elementar",
        ],
    ) {
        Some(1)
    } else if has(&l, &["intermedi", "medium", "medio"]) {
        Some(2)
    } else if has(
        &l,
        &[
            "advanced",
            "avanzat",
            "expert",
            "esperto",
            "difficile",
            "hard",
        ],
    ) {
        Some(3)
    } else {
        None
    }
}

/// A Python list literal of pose names (`['aeroplano', 'granchio']`), or a
/// plain comma-separated list.
pub fn pose_list(s: &str) -> Vec<String> {
    s.trim()
        .trim_start_matches('[')
        .trim_end_matches(|c: char| c == ']' || c == '.' || c.is_whitespace())
        .split(',')
        .map(|p| {
            p.trim()
                .trim_matches(|c: char| c == '\'' || c == '"' || c == '`')
                .trim()
                .to_string()
        })
        .filter(|p| !p.is_empty() && !is_none(p))
        .collect()
}

/// Phrases by which the summaries say a field has no value.
const NO_VALUE: &[&str] = &[
    "not mentioned",
    "not explicitly",
    "none mentioned",
    "nothing mentioned",
    "no information",
    "no info",
    "not specified",
    "not provided",
    "not stated",
    "not discussed",
    "not available",
    "did not mention",
    "didn't mention",
    "does not mention",
    "did not provide",
    "did not specify",
    "did not share",
    "did not say",
    "did not give",
    "no specific",
    "no particular",
    "no feedback",
    "no hobbies",
    "no hobby",
    "no difficulties",
    "no past sport",
    "non menzionat",
    "non è stat",
    "non sono stat",
    "non ha menzionato",
    "non ha specificato",
    "non ha fornito",
    "non specificat",
    "nessuna informazione",
    "nessun ",
    "nessuna ",
    "non indicat",
];

/// Whether a sentence only says that there is nothing to say.
pub fn says_nothing(sentence: &str) -> bool {
    let l = sentence.trim().to_lowercase();
    if is_none(&l) || l == "n/a" || l == "-" {
        return true;
    }
    has(&l, NO_VALUE)
}

/// Sentences of a free-text value, split where a sentence ends (a pose name
/// in quotes or an abbreviation such as "e.g." does not end one).
pub fn sentences(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut cur = String::new();
    let chars: Vec<char> = text.chars().collect();
    for (i, &c) in chars.iter().enumerate() {
        cur.push(c);
        let next = chars.get(i + 1).copied();
        let ends = matches!(c, '.' | '!' | '?' | ';') && next.is_none_or(char::is_whitespace);
        let abbrev = c == '.' && {
            let w = cur.trim_end_matches('.');
            let last = w.rsplit(' ').next().unwrap_or("").to_lowercase();
            matches!(
                last.as_str(),
                "e.g" | "i.e" | "etc" | "vs" | "approx" | "es"
            ) || last.chars().count() == 1
        };
        if (ends && !abbrev) || c == '\n' {
            let s = cur.trim().trim_end_matches(['.', ';']).trim().to_string();
            if !s.is_empty() {
                out.push(s);
            }
            cur.clear();
        }
    }
    let s = cur.trim().trim_end_matches(['.', ';']).trim().to_string();
    if !s.is_empty() {
        out.push(s);
    }
    out
}

/// A field's value without the sentences that say there is none.
fn value_of(text: &str) -> Option<String> {
    // "Not explicitly mentioned, but the user said this was his first
    // time": the part after "but" is the value.
    let kept: Vec<String> = sentences(text)
        .into_iter()
        .filter_map(|s| {
            if !says_nothing(&s) {
                return Some(s);
            }
            let rest = s.split_once(", but ").or_else(|| s.split_once(", ma "))?.1;
            (!says_nothing(rest)).then(|| rest.to_string())
        })
        .collect();
    (!kept.is_empty()).then(|| kept.join(". ") + ".")
}

/// Read `text` as one of the paper's layouts; `None` when it is not one
/// (tutor's own layout, a plain notes file).
pub fn read(text: &str) -> Option<PaperSummary> {
    let lines: Vec<&str> = text.lines().collect();
    // The paper's facts are `- Key: value` lines; tutor's own summary has
    // `Key: value` without the dash, and a `# General information` heading.
    if text.contains("# General information") {
        return None;
    }
    let fact_line = |l: &str| {
        let t = l.trim_start();
        let rest = ["- ", "* ", "• "].iter().find_map(|b| t.strip_prefix(b));
        rest.is_some_and(|rest| {
            matches!(
                labelled(rest),
                Some((
                    Meaning::Name
                        | Meaning::Language
                        | Meaning::Level
                        | Meaning::Practiced
                        | Meaning::Correct,
                    _
                ))
            )
        })
    };
    let numbered_fields = lines
        .iter()
        .filter(|l| {
            let b = l.trim_start().trim_start_matches('*');
            b.chars().next().is_some_and(|c| c.is_ascii_digit())
                && matches!(labelled(b), Some((Meaning::Field(_), _)))
        })
        .count();
    // One "- Name: x" line in a notes file is not the paper's layout: its
    // block of facts has a heading or several keys, or numbered fields.
    let facts = lines.iter().filter(|l| fact_line(l)).count();
    let heading = lines.iter().any(|l| opens_facts(l));
    if !(heading || facts >= 2 || numbered_fields >= 2) {
        return None;
    }
    let mut s = PaperSummary {
        layout: Layout::Narrative,
        name: None,
        language: None,
        level: None,
        practiced: Vec::new(),
        correct: Vec::new(),
        fields: Vec::new(),
        prose: String::new(),
    };
    let structured = numbered_fields >= 2 || lines.iter().any(|l| labelled_field(l).is_some());
    s.layout = if structured && !lines.iter().any(|l| opens_facts(l)) {
        Layout::Structured
    } else {
        Layout::Narrative
    };
    let mut prose = Vec::new();
    let mut current: Option<(&'static str, String)> = None;
    let mut in_facts = false;
    let flush = |cur: &mut Option<(&'static str, String)>,
                 fields: &mut Vec<(&'static str, String)>| {
        if let Some((k, v)) = cur.take() {
            if let Some(v) = value_of(&v) {
                match fields.iter_mut().find(|(f, _)| *f == k) {
                    Some((_, old)) => {
                        old.push(' ');
                        old.push_str(&v);
                    }
                    None => fields.push((k, v)),
                }
            }
        }
    };
    for line in &lines {
        let t = line.trim();
        if t.is_empty() {
            flush(&mut current, &mut s.fields);
            continue;
        }
        if opens_facts(t) {
            flush(&mut current, &mut s.fields);
            in_facts = true;
            continue;
        }
        let bare = t.trim_start_matches(['-', '*', '•']).trim_start();
        match labelled(bare) {
            Some((Meaning::Field(k), v)) if s.layout == Layout::Structured || !in_facts => {
                // In the narrative layout a field label only counts at the
                // start of a line of its own (not a sentence with a colon).
                if s.layout == Layout::Narrative && !looks_like_label(bare) {
                    prose.push(t.to_string());
                    continue;
                }
                flush(&mut current, &mut s.fields);
                current = Some((k, v.to_string()));
            }
            Some((m, v)) if fact_line(t) || in_facts || looks_like_label(bare) => {
                flush(&mut current, &mut s.fields);
                match m {
                    Meaning::Name if !says_nothing(v) => s.name = Some(v.to_string()),
                    Meaning::Language if !says_nothing(v) => s.language = Some(v.to_string()),
                    Meaning::Level => s.level = level_word(v),
                    Meaning::Practiced => s.practiced = pose_list(v),
                    Meaning::Correct => s.correct = pose_list(v),
                    _ => {}
                }
            }
            _ if is_heading(t) => flush(&mut current, &mut s.fields),
            _ => match &mut current {
                Some((_, v)) => {
                    v.push(' ');
                    v.push_str(t);
                }
                None if !in_facts => prose.push(t.to_string()),
                None => {}
            },
        }
    }
    flush(&mut current, &mut s.fields);
    s.prose = prose.join("\n");
    Some(s)
}

/// A free-text field's label at the start of a line.
fn labelled_field(line: &str) -> Option<&'static str> {
    let b = line.trim().trim_start_matches(['-', '*', '•']).trim_start();
    match labelled(b) {
        Some((Meaning::Field(k), _)) if looks_like_label(b) => Some(k),
        _ => None,
    }
}

/// Whether the text before the first colon reads as a label (a few words,
/// numbered or bold, or starting "User"), not a sentence.
fn looks_like_label(line: &str) -> bool {
    let Some((label, _)) = line.split_once(':') else {
        return false;
    };
    let l = label.trim();
    let numbered = l
        .trim_start_matches(['*', '('])
        .chars()
        .next()
        .is_some_and(|c| c.is_ascii_digit());
    let bold = l.starts_with("**");
    let words = l.split_whitespace().count();
    numbered || bold || (words <= 8 && l.chars().next().is_some_and(char::is_uppercase))
}

#[cfg(test)]
mod tests {
    use super::*;

    const STRUCTURED: &str = "**User Information:**\n\n\
        1) User interests and hobbies: The user enjoys reading and gardening.\n\n\
        2) User sport practiced currently and frequency: The user plays tennis twice a week\n\
        and goes swimming on Sundays.\n\n\
        3) User past sport experience: Not explicitly mentioned in the conversation.\n\n\
        4) User experience with yoga: The user has never practiced yoga before.\n\n\
        **Training Session:**\n\n\
        5) Particular difficulties encountered by the user: The user struggled with the \"granchio\" pose (left wrist).\n\n\
        6) Feedback given by the user to the robot: None mentioned.\n\n\
        **Additional Information:**\n\n\
        - User Name: Marta Gallo\n\
        - User Language: Italian\n\
        - Training Level: Intermediate\n\
        - Poses Practiced: ['aeroplano', 'granchio', 'guerriero']\n\
        - Poses Done Correctly: ['aeroplano']\n";

    #[test]
    fn the_structured_layout_reads_by_meaning() {
        let s = read(STRUCTURED).expect("a paper summary");
        assert_eq!(s.layout, Layout::Structured);
        assert_eq!(s.name.as_deref(), Some("Marta Gallo"));
        assert_eq!(s.language.as_deref(), Some("Italian"));
        assert_eq!(s.level, Some(2));
        assert_eq!(s.practiced, ["aeroplano", "granchio", "guerriero"]);
        assert_eq!(s.correct, ["aeroplano"]);
        assert_eq!(
            s.field("current_sports"),
            Some("The user plays tennis twice a week and goes swimming on Sundays.")
        );
        assert_eq!(s.field("past_sports"), None, "not mentioned is no value");
        assert_eq!(s.field("feedback"), None);
        assert!(s.field("difficulties").unwrap().contains("granchio"));
        assert!(s.field("yoga_experience").unwrap().contains("never"));
    }

    #[test]
    fn the_narrative_layout_keeps_its_prose() {
        let text =
            "The session went well. The user, Piero, said he plays football every Saturday: \
                    he found the tree pose hard on his right knee.\n\n\
                    The user's most important information is:\n\
                    - User Name: Piero Sala\n- User Language: English\n- Training Level: Beginner\n\
                    - Poses Practiced: ['albero']\n- Poses Done Correctly: []\n";
        let s = read(text).expect("a paper summary");
        assert_eq!(s.layout, Layout::Narrative);
        assert_eq!(s.level, Some(1));
        assert_eq!(s.practiced, ["albero"]);
        assert!(s.correct.is_empty());
        assert!(s.prose.contains("football every Saturday"), "{}", s.prose);
        assert!(s.fields.is_empty(), "{:?}", s.fields);
    }

    #[test]
    fn tutors_own_layout_and_plain_notes_are_not_paper_summaries() {
        assert!(read("# General information\nName: Ada\nTraining level: 1\n").is_none());
        assert!(read("Anna likes hiking.\nPoses done: tree\n").is_none());
    }

    #[test]
    fn labels_vary_and_still_mean_the_same() {
        for (label, want) in [
            (
                "2) User sport practiced currently",
                Meaning::Field("current_sports"),
            ),
            (
                "**Sports currently practiced by the user**",
                Meaning::Field("current_sports"),
            ),
            (
                "3. User past sport experience",
                Meaning::Field("past_sports"),
            ),
            (
                "Feedback given by the user to the robot",
                Meaning::Field("feedback"),
            ),
            ("Poses Done Correctly", Meaning::Correct),
            ("Poses Practiced", Meaning::Practiced),
            ("User Name", Meaning::Name),
            ("Livello di allenamento", Meaning::Level),
        ] {
            assert_eq!(meaning(label), Some(want), "{label}");
        }
        assert_eq!(level_word("Advanced"), Some(3));
        assert_eq!(level_word("principiante"), Some(1));
        assert_eq!(level_word("level 4"), None);
        assert!(says_nothing("Not explicitly mentioned in the conversation"));
        assert!(says_nothing("Non menzionato"));
        assert!(!says_nothing("The user plays no instrument but swims"));
    }
}
