//! Facts about the user, captured by code from their own words as they say
//! them. The summary's fields come from here, not from the model: the 0.5B
//! model, asked after the session, copied facts from its prompt's worked
//! example into users who never said them and mixed fields. Here a fact is a
//! clause the user said, filed under the field its words point to, so nothing
//! in `Summary.txt` is invented; what the cue lists miss is lost, and the
//! dialogue evaluation counts it.

mod cues;

use crate::agent::intent::{self, has, normalise, Intent};
use cues::*;
use serde::{Deserialize, Serialize};

/// The profiling questions, asked in this order while unknown.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Slot {
    Sports,
    Yoga,
}

#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Facts {
    pub current_sports: Vec<String>,
    pub hobbies: Vec<String>,
    pub past_sports: Vec<String>,
    pub yoga_experience: Vec<String>,
    pub difficulties: Vec<String>,
    pub feedback: Vec<String>,
}

impl Facts {
    pub fn is_empty(&self) -> bool {
        *self == Facts::default()
    }

    /// The summary's fields, keys as in [`crate::memory::dataset::summary::FIELDS`].
    pub fn field(&self, key: &str) -> &[String] {
        match key {
            "current_sports" => &self.current_sports,
            "hobbies" => &self.hobbies,
            "past_sports" => &self.past_sports,
            "yoga_experience" => &self.yoga_experience,
            "difficulties" => &self.difficulties,
            "feedback" => &self.feedback,
            _ => &[],
        }
    }

    fn add(list: &mut Vec<String>, item: String) {
        let n = normalise(&item);
        if !item.is_empty() && !list.iter().any(|x| normalise(x) == n) {
            list.push(item);
        }
    }
}

/// A clause as said, with its normalised words.
#[derive(Debug, Clone)]
struct Piece {
    text: String,
    norm: String,
}

impl Piece {
    fn new(text: &str) -> Piece {
        let text = tidy_clause(text);
        let norm = norm(&text);
        Piece { text, norm }
    }
}

/// [`normalise`], with Italian elisions cut off the word they join
/// ("sull'equilibrio" → "sull' equilibrio"), so cues match the word.
/// English contractions ("can't", "I'm") and "l'ho" are left whole: no
/// vowel follows.
fn norm(text: &str) -> String {
    let n = normalise(text);
    let mut out = String::with_capacity(n.len() + 8);
    let mut chars = n.chars().peekable();
    while let Some(c) = chars.next() {
        out.push(c);
        if c == '\'' && chars.peek().is_some_and(|v| "aeiou".contains(*v)) {
            out.push(' ');
        }
    }
    out
}

/// The sentences of an utterance, each cut into clauses at commas and
/// conjunctions, keeping only clauses that can state a fact about the user:
/// questions, requests ("next one", "let's stop"), instructions to the robot,
/// words about the robot and bare acknowledgements are left out.
fn statements(text: &str) -> Vec<Sentence> {
    let mut out = Vec::new();
    for (sentence, question) in intent::sentences(text) {
        let whole = norm(&sentence);
        if intent::is_injection(&whole) {
            continue;
        }
        let mut parts = vec![sentence.clone()];
        for sep in [
            ",",
            ":",
            " and ",
            " but ",
            " though ",
            " although ",
            " e ",
            " ma ",
            " però ",
            " pero ",
            " also ",
            " anche se ",
            " even though ",
            " anche ",
            " mentre ",
        ] {
            parts = parts.iter().flat_map(|p| split_at(p, sep)).collect();
        }
        let single = parts.len() == 1;
        let mut yoga_topic = false;
        let pieces: Vec<Piece> = parts
            .iter()
            .enumerate()
            // After a conjunction a verb may come first ("… and did yoga at
            // uni"): only the question mark makes a later clause a question.
            .filter(|(i, p)| {
                let asks = if *i == 0 {
                    is_question(&norm(p), question)
                } else {
                    question && is_question(&norm(p), true)
                };
                !(asks || question && single)
            })
            // "Yoga?" echoed, or "And yoga, …" opening what follows.
            .filter(|(_, p)| {
                let echo = matches!(
                    norm(p).trim(),
                    "yoga"
                        | "and yoga"
                        | "e lo yoga"
                        | "lo yoga"
                        | "as for yoga"
                        | "quanto allo yoga"
                );
                yoga_topic |= echo;
                !echo && !matches!(norm(p).trim(), "sport" | "sports" | "lo sport")
            })
            .map(|(_, p)| Piece::new(p))
            .filter(|p| !p.norm.trim().is_empty())
            .filter(|p| !is_ack(&p.norm) && !introduces(p) && !is_hedge(&p.norm))
            // ", which is murder on my back": an aside about the clause before;
            // "I'll tell my daughter": news for someone else, no opinion.
            .filter(|p| {
                !has_lead(
                    &p.norm,
                    &[
                        "which",
                        "che mi",
                        "che e",
                        "che ci",
                        "i'll tell",
                        "ill tell",
                        "lo diro",
                    ],
                )
            })
            .filter(|p| !is_request(&p.text) || is_difficulty(&p.norm))
            .filter(|p| !about_the_robot(&p.norm))
            .collect();
        if !pieces.is_empty() {
            out.push(Sentence {
                pieces,
                whole,
                yoga_topic,
            });
        }
    }
    out
}

/// `text` cut at `sep`, except inside fixed pairs ("on and off", "now and
/// then", "vero e proprio"), which are one phrase.
fn split_at(text: &str, sep: &str) -> Vec<String> {
    const PAIRS: &[&str] = &[
        "on and off",
        "off and on",
        "now and then",
        "now and again",
        "veri e propri",
        "vero e proprio",
        "vera e propria",
        "vere e proprie",
    ];
    let mut out: Vec<String> = Vec::new();
    for part in text.split(sep) {
        if let Some(prev) = out.last_mut() {
            let joined = format!("{prev}{sep}{part}").to_lowercase();
            let (a, b) = (prev.to_lowercase(), part.to_lowercase());
            if PAIRS
                .iter()
                .any(|p| joined.contains(p) && !a.contains(p) && !b.contains(p))
            {
                prev.push_str(sep);
                prev.push_str(part);
                continue;
            }
        }
        out.push(part.to_string());
    }
    out
}

/// A sentence's fact-bearing clauses, and all its words.
struct Sentence {
    pieces: Vec<Piece>,
    whole: String,
    /// It opened with "and yoga, …": what follows is about yoga.
    yoga_topic: bool,
}

fn is_question(norm: &str, sentence_asks: bool) -> bool {
    let leads = |cues: &[&str]| cues.iter().any(|w| norm.starts_with(&format!(" {w} ")));
    leads(QUESTION_LEADS_EN) || (sentence_asks && leads(QUESTION_LEADS_IT))
}

/// "I'm Anika", "mi chiamo Tommaso": the name, already known.
fn introduces(p: &Piece) -> bool {
    // "This is hard" is no introduction: only a short clause with a name
    // written as one.
    has(&p.norm, &["my name", "name's", "mi chiamo"])
        || (words_count(&p.norm) <= 3
            && has(&p.norm, &["i'm", "im", "sono", "i am", "this is"])
            && intent::extract_name(&p.text).is_some_and(|n| p.text.contains(&n)))
}

fn is_ack(norm: &str) -> bool {
    intent::is_filler(norm) || norm.split_whitespace().all(|w| ACKS.contains(&w))
}

fn is_request(text: &str) -> bool {
    matches!(
        intent::classify(text),
        Intent::Ready | Intent::Stop | Intent::Skip
    )
}

fn about_the_robot(norm: &str) -> bool {
    has(norm, SECOND_PERSON) && !has(norm, POSITIVE)
}

/// A clause as a fact: trimmed, leading fillers and pronouns dropped
/// ("Well, I play football twice a week" → "play football twice a week").
fn tidy_clause(p: &str) -> String {
    let mut s = p
        .trim()
        .trim_matches(|c: char| c == '"' || c == '\'' || c == '.' || c == '!')
        .trim();
    loop {
        let lower = s.to_lowercase();
        let mut cut = None;
        for lead in [
            "well ",
            "oh ",
            "so ",
            "yes ",
            "yeah ",
            "um ",
            "hmm ",
            "ok ",
            "okay ",
            "and ",
            "but ",
            "also ",
            "then ",
            "beh ",
            "allora ",
            "si ",
            "sì ",
            "ehm ",
            "mah ",
            "e ",
            "ma ",
            "però ",
            "pero ",
            "poi ",
            "anche ",
            "guardi ",
            "comunque ",
            "insomma ",
            "dunque ",
            "hi ",
            "hello ",
            "hey there ",
            "hey ",
            "ciao ",
            "salve ",
            "buongiorno ",
            "ugh ",
            "ahia ",
            "ahi ",
        ] {
            if lower.starts_with(lead) {
                cut = Some(lead.len());
                break;
            }
        }
        match cut {
            Some(n) => s = s[n..].trim_start(),
            None => break,
        }
    }
    // "un po' corta però": a conjunction left at the end joins nothing.
    loop {
        let lower = s.to_lowercase();
        let cut = [" però", " pero", " though", " anyway", " comunque", " too"]
            .iter()
            .find(|t| lower.ends_with(*t) && !(**t == " too" && words_count(s) <= 2));
        match cut {
            Some(t) => s = s[..s.len() - t.len()].trim_end(),
            None => break,
        }
    }
    s.trim().to_string()
}

fn has_lead(norm: &str, leads: &[&str]) -> bool {
    leads.iter().any(|w| norm.starts_with(&format!(" {w} ")))
}

/// "If that counts", "se conta": the clause hedges and states nothing.
fn is_hedge(norm: &str) -> bool {
    let t = norm.trim();
    HEDGES.contains(&t)
}

/// A clause about someone else ("my husband plays golf", "lei fa yoga").
fn about_someone_else(norm: &str) -> bool {
    OTHER_PERSON
        .iter()
        .any(|w| norm.starts_with(&format!(" {w} ")))
        && !has(norm, WITH_ME)
}

fn words_count(s: &str) -> usize {
    s.split_whitespace().count()
}

/// The fields a sentence's clauses go to. A clause that points nowhere
/// (`None`) belongs with the clause before it in the same sentence, or the
/// one after ("I go running, about 5 km" is one fact).
fn group<L: Copy + PartialEq>(
    pieces: &[Piece],
    attach: bool,
    label: impl Fn(&Piece) -> Option<L>,
) -> Vec<(L, String)> {
    let labels: Vec<Option<L>> = pieces.iter().map(&label).collect();
    let mut owner: Vec<Option<usize>> = Vec::with_capacity(pieces.len());
    for i in 0..pieces.len() {
        owner.push(if labels[i].is_some() {
            Some(i)
        } else if !attach || starts_anew(&pieces[i].norm) {
            None
        } else {
            (0..i)
                .rev()
                .find(|&j| labels[j].is_some())
                .or_else(|| (i + 1..pieces.len()).find(|&j| labels[j].is_some()))
        });
    }
    let mut out: Vec<(usize, L, String)> = Vec::new();
    for (i, p) in pieces.iter().enumerate() {
        let Some(o) = owner[i] else { continue };
        let l = labels[o].expect("an owner has a label");
        match out.iter_mut().find(|(k, _, _)| *k == o) {
            Some((_, _, t)) => {
                t.push_str(", ");
                t.push_str(&p.text);
            }
            None => out.push((o, l, p.text.clone())),
        }
    }
    out.into_iter().map(|(_, l, t)| (l, t)).collect()
}

/// A clause with its own subject ("I'm quite flexible") is a statement of
/// its own, not a detail of the one before.
fn starts_anew(norm: &str) -> bool {
    [
        "i", "i'm", "im", "i've", "i'd", "i'll", "my", "we", "it", "it's", "its", "that", "this",
        "io", "sono", "ho", "mi", "sto",
    ]
    .iter()
    .any(|w| norm.starts_with(&format!(" {w} ")))
}

/// Whether an answer to the sports question answers it ("no" does; "bananas
/// are my favourite colour" does not).
fn answers_sports(text: &str) -> bool {
    let n = norm(text);
    has(&n, SPORTS)
        || has(&n, SPORTS_MORE)
        || has(&n, HOBBIES)
        || has(&n, NONE)
        || has(&n, ACTIVITY)
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Profile {
    Current,
    Past,
    Hobby,
    Yoga,
    NoSport,
}

/// File the clauses of an utterance under the fields their words point to.
/// `asked`: the slot the tutor asked about just before, if any, so that a
/// bare answer ("no", "twice, on Sundays") is filed under it.
pub fn capture(facts: &mut Facts, text: &str, asked: Option<Slot>) -> Vec<Slot> {
    let mut filled = Vec::new();
    let all = norm(text);
    let mut sport_seen = false;
    let mut yoga_seen = false;
    let mut none_said = false;
    // The last fact filed, so "Boxing. Three times a week." stays one.
    let mut last: Option<(Profile, String)> = None;
    let mut filed: Vec<(Profile, String)> = Vec::new();
    for Sentence {
        pieces: sentence,
        whole,
        yoga_topic,
    } in statements(text)
    {
        // Yoga said about this session ("let's start the yoga") is no experience.
        let about_yoga = whole.contains(" yoga ") && !has(&whole, SESSION_YOGA);
        // What someone else does is not the user's fact.
        let sentence: Vec<Piece> = sentence
            .into_iter()
            .filter(|p| !about_someone_else(&p.norm))
            .collect();
        if sentence.is_empty() {
            continue;
        }
        let topic_filed = std::cell::Cell::new(false);
        let groups = group(&sentence, true, |p| {
            let n = &p.norm;
            if has(n, HOBBY_FIRST) && !(asked == Some(Slot::Yoga) || n.contains(" yoga ")) {
                return Some(Profile::Hobby);
            }
            let sport = has(n, SPORTS) || has(n, SPORTS_MORE);
            if yoga_topic && !sport {
                // One fact: the clauses after the first are its details.
                return (!topic_filed.replace(true) || starts_anew(n)).then_some(Profile::Yoga);
            }
            if (about_yoga || asked == Some(Slot::Yoga))
                && (n.contains(" yoga ")
                    || has(n, SOME_EXPERIENCE) && !has(n, PAST_SPORT_ONLY)
                    || (asked == Some(Slot::Yoga) && !sport))
            {
                // "Off and on for a decade, nothing fancy" is one answer.
                // A clause with its own subject is a fact of its own.
                return (!topic_filed.replace(true) || n.contains(" yoga ") || starts_anew(n))
                    .then_some(Profile::Yoga);
            }
            let past = has(n, PAST);
            let strong_past = has(n, STRONG_PAST);
            let did = strong_past && has(n, ACTIVITY_VERBS);
            let played = has(n, PAST_VERBS);
            if (sport || did || (strong_past && asked == Some(Slot::Sports))) && past
                || sport && played
            {
                Some(Profile::Past)
            } else if sport && !has(n, NONE) {
                Some(Profile::Current)
            } else if has(n, HOBBIES) && !has(n, NONE) {
                Some(Profile::Hobby)
            } else if has(n, NONE) && has(n, &["sport", "sports", "sport*"]) {
                Some(Profile::NoSport)
            } else if asked == Some(Slot::Sports) && !has(n, NONE) && has(n, ACTIVITY_VERBS) {
                // "I do aquafit on Mondays": an activity the word lists lack.
                Some(Profile::Current)
            } else {
                None
            }
        });
        if groups.is_empty() && asked == Some(Slot::Sports) {
            if let Some((_, t)) = last.as_mut() {
                // A detail in a sentence of its own: "Three times a week."
                let detail = sentence
                    .iter()
                    .filter(|p| !starts_anew(&p.norm))
                    .map(|p| p.text.as_str())
                    .collect::<Vec<_>>()
                    .join(", ");
                if !detail.is_empty() {
                    t.push_str(", ");
                    t.push_str(&detail);
                }
            }
            continue;
        }
        if let Some(l) = last.take() {
            filed.push(l);
        }
        let mut groups = groups;
        last = groups.pop();
        filed.extend(groups);
    }
    filed.extend(last);
    let mut current_filed = false;
    for (field, fact) in filed {
        current_filed |= field == Profile::Current;
        match field {
            Profile::Current => Facts::add(&mut facts.current_sports, fact),
            Profile::Past => Facts::add(&mut facts.past_sports, fact),
            Profile::Hobby => Facts::add(&mut facts.hobbies, fact),
            Profile::NoSport => none_said = true,
            Profile::Yoga => {
                if !crate::agent::intent::is_filler(&fact) {
                    Facts::add(&mut facts.yoga_experience, never_or(&fact));
                    yoga_seen = true;
                }
                continue;
            }
        }
        sport_seen |= field != Profile::NoSport;
    }
    if yoga_seen {
        filled.push(Slot::Yoga);
    }
    match asked {
        Some(Slot::Sports) if answers_sports(text) || none_said => {
            if none_said && !current_filed {
                // "No sport, but I paint": the hobby does not answer for sport.
                Facts::add(&mut facts.current_sports, never_word_sport(&all).into());
            } else if !sport_seen && has(&all, NONE) {
                Facts::add(&mut facts.current_sports, never_word_sport(&all).into());
            } else if !sport_seen {
                // "twice a week, on Sundays": an answer without a sport word.
                let c = tidy_clause(text);
                if words_count(&c) > 0 && !is_ack(&norm(&c)) && !is_request(text) {
                    Facts::add(&mut facts.current_sports, c);
                }
            }
            filled.push(Slot::Sports);
        }
        Some(Slot::Yoga)
            if !yoga_seen
                && !crate::agent::intent::is_filler(text)
                && (has(&all, NEGATIVE) || has(&all, NONE)) =>
        {
            Facts::add(&mut facts.yoga_experience, never_word(&all).into());
            filled.push(Slot::Yoga);
        }
        None if none_said && !sport_seen => {
            Facts::add(&mut facts.current_sports, never_word_sport(&all).into());
            filled.push(Slot::Sports);
        }
        _ => {}
    }
    if sport_seen && !filled.contains(&Slot::Sports) {
        filled.push(Slot::Sports);
    }
    filled
}

/// "No sport" in the session's words.
fn never_word_sport(norm: &str) -> &'static str {
    if never_word(norm) == "mai" || has(norm, &["nessuno", "niente", "nulla", "non faccio"]) {
        "nessuno"
    } else {
        "none"
    }
}

fn never_word(norm: &str) -> &'static str {
    if norm.contains(" mai ") || norm.contains(" nessuna ") || norm.contains(" non ") {
        "mai"
    } else {
        "never"
    }
}

/// A yoga answer that says "never" is filed as that word ("mai" in Italian),
/// anything with some experience in it as the user said it.
fn never_or(clause: &str) -> String {
    let n = norm(clause);
    // "Never tried it": the experience word is itself denied.
    let some = has(&n, SOME_EXPERIENCE) && !negated(&n, SOME_EXPERIENCE);
    if has(&n, NEGATIVE) && !some {
        never_word(&n).into()
    } else {
        clause.to_string()
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Talk {
    Hard,
    Opinion,
}

/// Whether a cue in `cues` has a negator among the four words before it.
fn negated(norm: &str, cues: &[&str]) -> bool {
    let words: Vec<&str> = norm.split_whitespace().collect();
    cues.iter().any(|c| {
        let cw: Vec<&str> = c.split_whitespace().collect();
        (0..words.len()).any(|i| {
            // A negator up to four words before: "non mi ha dato problemi".
            let here = match cw.as_slice() {
                [one] if one.ends_with('*') => words[i].starts_with(one.trim_end_matches('*')),
                _ => words[i..].starts_with(&cw),
            };
            here && words[i.saturating_sub(4)..i]
                .iter()
                .any(|w| NEGATORS.contains(w) || w.ends_with("n't"))
        })
    })
}

fn difficulty_cue(norm: &str) -> bool {
    has(norm, DIFFICULT) || has(norm, DIFFICULT_MORE)
}

/// Whether a clause says something was hard, tiring or painful, and not
/// the opposite ("not hard", "la spalla non mi ha dato problemi").
fn is_difficulty(norm: &str) -> bool {
    has(norm, NEGATIVE_FORMS)
        || difficulty_cue(norm) && !negated(norm, DIFFICULT) && !negated(norm, DIFFICULT_MORE)
}

/// "Not hard at all", "non mi ha dato problemi": an opinion.
fn is_turned_round(norm: &str) -> bool {
    difficulty_cue(norm) && !is_difficulty(norm)
}

fn is_opinion(norm: &str) -> bool {
    (has(norm, POSITIVE) && !negated(norm, POSITIVE)) || is_turned_round(norm)
}

/// What the user says during the training and at the feedback question,
/// clause by clause: what was hard goes under difficulties, an opinion
/// about the session under feedback. `asked`: the tutor asked for feedback,
/// so whatever else the answer states is feedback too.
pub fn capture_talk(facts: &mut Facts, text: &str, asked: bool) {
    let mut found: Vec<(Talk, String)> = Vec::new();
    for sentence in statements(text) {
        found.extend(group(&sentence.pieces, false, |p| {
            let n = &p.norm;
            if has(n, WISH) {
                // "I'd like harder poses next time": a wish about the session.
                Some(Talk::Opinion)
            } else if is_difficulty(n) {
                Some(Talk::Hard)
            } else if is_opinion(n) && (asked || words_count(n) >= 2) {
                Some(Talk::Opinion)
            } else if asked {
                // Whatever else the answer to "how was it?" says.
                Some(Talk::Opinion)
            } else {
                None
            }
        }));
    }
    // "Lovely. Much better than last time": the one word says less than
    // the sentence beside it.
    let said_more = found
        .iter()
        .any(|(l, t)| *l == Talk::Opinion && words_count(t) >= 3);
    let mut any = false;
    for (l, fact) in found {
        if l == Talk::Opinion && said_more && words_count(&fact) == 1 {
            continue;
        }
        any = true;
        match l {
            Talk::Hard => Facts::add(&mut facts.difficulties, fact),
            Talk::Opinion => Facts::add(&mut facts.feedback, fact),
        }
    }
    if asked && !any {
        // "Fine." as the whole answer to "how was it?" is the feedback.
        let c = tidy_clause(text);
        let n = norm(&c);
        if words_count(&c) > 0 && !intent::is_filler(&n) && has(&n, FEEDBACK_WORDS) {
            Facts::add(&mut facts.feedback, c);
        }
    }
}

/// A past sport volunteered during the training ("I was a gymnast until I
/// was fifteen"): filed as the profiling answers file it. Only the past:
/// a sport or pastime named now ("stiff from all the gardening") is about
/// the pose.
pub fn capture_past(facts: &mut Facts, text: &str) {
    let mut said = Facts::default();
    capture(&mut said, text, None);
    for p in said.past_sports {
        if !is_difficulty(&norm(&p)) {
            Facts::add(&mut facts.past_sports, p);
        }
    }
}

/// The level a new user's yoga experience points to: 1 for none or a little,
/// 2 for regular practice, 3 for teachers and advanced practitioners.
pub fn level_for(facts: &Facts) -> u8 {
    let all = normalise(&facts.yoga_experience.join(". "));
    if has(
        &all,
        &[
            "teacher",
            "instructor",
            "advanced",
            "expert",
            "insegnante",
            "istruttore",
            "istruttrice",
            "avanzato",
            "avanzata",
            "esperto",
            "esperta",
        ],
    ) {
        3
    } else if has(
        &all,
        &[
            "every week",
            "every day",
            "regularly",
            "often",
            "for years",
            "years",
            "twice a week",
            "ogni settimana",
            "ogni giorno",
            "regolarmente",
            "spesso",
            "da anni",
            "anni",
            "volte a settimana",
        ],
    ) && !has(
        &all,
        &["years ago", "anni fa", "once", "una volta", "never", "mai"],
    ) {
        2
    } else {
        1
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cues_are_written_as_normalised_words() {
        for list in [
            SPORTS,
            SPORTS_MORE,
            HOBBIES,
            PAST,
            NONE,
            DIFFICULT,
            DIFFICULT_MORE,
            NEGATIVE_FORMS,
            NEGATORS,
            POSITIVE,
            ACKS,
            SECOND_PERSON,
            QUESTION_LEADS_EN,
            QUESTION_LEADS_IT,
            SESSION_YOGA,
            SOME_EXPERIENCE,
            NEGATIVE,
            ACTIVITY,
            ACTIVITY_VERBS,
            STRONG_PAST,
            FEEDBACK_WORDS,
            PAST_SPORT_ONLY,
            WISH,
            PAST_VERBS,
            HEDGES,
            OTHER_PERSON,
            WITH_ME,
            HOBBY_FIRST,
        ] {
            for cue in list {
                let bare = cue.trim_end_matches('*');
                assert_eq!(norm(bare).trim(), bare, "cue {cue:?} would never match");
            }
        }
    }

    #[test]
    fn questions_requests_and_acknowledgements_state_nothing() {
        let mut f = Facts::default();
        capture_talk(
            &mut f,
            "Is it gonna be hard? Thanks, ok. Let's go on.",
            false,
        );
        assert!(f.is_empty(), "{f:?}");
        capture_talk(
            &mut f,
            "Vabbè, grazie. Mi è piaciuta, la spalla non mi ha dato problemi.",
            true,
        );
        assert!(f.difficulties.is_empty(), "{f:?}");
        assert_eq!(f.feedback.len(), 2, "{f:?}");
        capture_talk(
            &mut f,
            "My calves are cramping, can we skip this one?",
            false,
        );
        assert_eq!(f.difficulties, vec!["My calves are cramping".to_string()]);
    }

    #[test]
    fn a_detail_in_its_own_sentence_stays_with_its_sport() {
        let mut f = Facts::default();
        capture(&mut f, "boxing. three times a week.", Some(Slot::Sports));
        assert_eq!(
            f.current_sports,
            vec!["boxing, three times a week".to_string()]
        );
        let mut g = Facts::default();
        capture(
            &mut g,
            "I do CrossFit and I also did yoga for about a year at uni.",
            None,
        );
        assert_eq!(g.current_sports, vec!["I do CrossFit".to_string()]);
        assert_eq!(g.yoga_experience.len(), 1, "{g:?}");
    }

    #[test]
    fn someone_elses_sport_hedges_and_asides_state_nothing() {
        let mut f = Facts::default();
        capture(
            &mut f,
            "My brother plays rugby but I don't do any sport. I paint, if that counts.",
            Some(Slot::Sports),
        );
        assert!(
            f.past_sports.is_empty() && f.hobbies == ["I paint"],
            "{f:?}"
        );
        assert_eq!(f.current_sports, ["none"], "{f:?}");
        let mut g = Facts::default();
        capture(
            &mut g,
            "Mia moglie fa yoga da anni. Io mai.",
            Some(Slot::Yoga),
        );
        assert_eq!(g.yoga_experience, ["mai"], "{g:?}");
        let mut h = Facts::default();
        capture(
            &mut h,
            "I go climbing on Saturdays, which my knees hate.",
            Some(Slot::Sports),
        );
        assert_eq!(h.current_sports, ["I go climbing on Saturdays"], "{h:?}");
    }

    #[test]
    fn a_yoga_topic_keeps_its_details_together() {
        let mut f = Facts::default();
        let filled = capture(
            &mut f,
            "I cycle to work. Oh, and yoga, only three times, with my aunt, last spring.",
            Some(Slot::Sports),
        );
        assert!(filled.contains(&Slot::Yoga), "{filled:?}");
        assert_eq!(
            f.yoga_experience,
            ["only three times, with my aunt, last spring"],
            "{f:?}"
        );
        let mut g = Facts::default();
        capture(
            &mut g,
            "Off and on for a decade, nothing fancy.",
            Some(Slot::Yoga),
        );
        assert_eq!(g.yoga_experience.len(), 1, "{g:?}");
        assert!(g.yoga_experience[0].starts_with("Off and on"), "{g:?}");
    }

    #[test]
    fn a_past_sport_said_during_the_training_is_kept() {
        let mut f = Facts::default();
        capture_past(&mut f, "Ha, I was a rower until I was twenty. Next one!");
        assert_eq!(f.past_sports.len(), 1, "{f:?}");
        let mut g = Facts::default();
        capture_past(&mut g, "My legs are stiff from all the gardening.");
        assert!(g.is_empty(), "{g:?}");
    }

    #[test]
    fn sports_hobbies_and_the_past() {
        let mut f = Facts::default();
        let filled = capture(
            &mut f,
            "I play football twice a week and I go cycling on Sundays.",
            Some(Slot::Sports),
        );
        assert!(filled.contains(&Slot::Sports));
        assert_eq!(f.current_sports.len(), 2, "{f:?}");
        let mut g = Facts::default();
        capture(
            &mut g,
            "I used to play volleyball at school, now I love painting.",
            None,
        );
        assert_eq!(g.past_sports.len(), 1, "{g:?}");
        assert_eq!(g.hobbies.len(), 1, "{g:?}");
    }

    #[test]
    fn a_non_answer_fills_nothing() {
        let mut f = Facts::default();
        let filled = capture(
            &mut f,
            "Bananas are my favourite colour.",
            Some(Slot::Sports),
        );
        assert!(filled.is_empty());
        let filled = capture(&mut f, "No, nessuno sport.", Some(Slot::Sports));
        assert_eq!(filled, vec![Slot::Sports]);
        assert_eq!(f.current_sports, vec!["nessuno".to_string()]);
    }

    #[test]
    fn yoga_answers() {
        let mut f = Facts::default();
        capture(
            &mut f,
            "No, I have never done yoga before.",
            Some(Slot::Yoga),
        );
        assert_eq!(f.yoga_experience.len(), 1);
        assert_eq!(level_for(&f), 1);
        let mut g = Facts::default();
        capture(
            &mut g,
            "Sì, lo pratico da anni ogni settimana",
            Some(Slot::Yoga),
        );
        assert_eq!(level_for(&g), 2);
    }
}
