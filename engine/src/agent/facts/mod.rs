//! Facts about the user, captured by code from their own words as they say
//! them. The summary's fields come from here, not from the model: the 0.5B
//! model, asked after the session, copied facts from its prompt's worked
//! example into users who never said them and mixed fields. Here a fact is a
//! clause the user said, filed under the field its words point to, so nothing
//! in `Summary.txt` is invented; what the cue lists miss is lost, and the
//! dialogue evaluation counts it.

mod clauses;
mod cues;
mod lexicon;
pub mod reader;
mod talk;

use crate::agent::intent::{has, normalise};
use clauses::{
    about_someone_else, gives_up, group, has_lead, is_ack, is_discourse, is_reaction, is_request,
    norm, starts_anew, statements, tidy_clause, words_count, Piece, Sentence,
};
use cues::*;
use serde::{Deserialize, Serialize};
use talk::negated;
pub use talk::{capture_past, capture_talk};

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

/// A sport named: from the dialogues' lists or the world's.
pub(super) fn is_sport(n: &str) -> bool {
    has(n, SPORTS) || has(n, SPORTS_MORE) || has(n, lexicon::SPORTS_WIDE)
}

/// A pastime named: from the dialogues' lists or the world's.
pub(super) fn is_hobby(n: &str) -> bool {
    has(n, HOBBIES) || has(n, lexicon::HOBBIES_WIDE)
}

/// Whether an answer to the sports question answers it ("no" does; "bananas
/// are my favourite colour" does not).
fn answers_sports(text: &str) -> bool {
    let n = norm(text);
    is_sport(&n) || is_hobby(&n) || has(&n, NONE) || has(&n, ACTIVITY)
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
    // "Look, can we just crack on?" asks to begin and answers nothing.
    let request_turn = is_request(text);
    let mut sport_seen = false;
    let mut yoga_seen = false;
    let mut none_said = false;
    // The last fact filed, so "Boxing. Three times a week." stays one.
    let mut last: Option<(Profile, String)> = None;
    let mut filed: Vec<(Profile, String)> = Vec::new();
    for (
        nth,
        Sentence {
            pieces: sentence,
            whole,
            yoga_topic,
        },
    ) in statements(text).into_iter().enumerate()
    {
        // Yoga said about this session ("let's start the yoga") is no experience.
        let about_yoga = whole.contains(" yoga ") && !has(&whole, SESSION_YOGA);
        // "I've taken up swimming! Well, my grandson has": the fact before
        // was someone else's.
        if let Some(first) = sentence.first() {
            if takes_it_back(&first.norm) && matches!(last, Some((Profile::Current, _))) {
                last = None;
            }
        }
        // What someone else does is not the user's fact, nor what the
        // clauses after them say until the user speaks of themselves ("mio
        // marito, buonanima, giocava a bocce…, e io…").
        let mut others = false;
        let sentence: Vec<Piece> = sentence
            .into_iter()
            .filter(|p| {
                if about_someone_else(&p.norm) {
                    others = true;
                    return false;
                }
                if others && still_theirs(&p.norm) {
                    return false;
                }
                others = false;
                !is_discourse(&p.norm)
            })
            .collect();
        if sentence.is_empty() {
            continue;
        }
        // "Da giovane, andavo in bici": a sentence that opens on the past
        // is about the past throughout.
        let past_opening = sentence.first().is_some_and(|p| {
            has(&p.norm, PAST)
                && !has(&p.norm, &["was", "did", "played", "ho fatto"])
                && !is_sport(&p.norm)
                && words_count(&p.norm) <= 3
        });
        // "I bowled in a league for twenty years, but I gave it up": the
        // clauses before a giving-up are about the past; not when it names
        // its own sport ("I still cycle, but I've had to give up the squash").
        let given_up: Vec<&str> = match sentence.iter().rposition(|p| gives_up(&p.norm)) {
            Some(i) if !is_sport(&sentence[i].norm) => {
                sentence[..i].iter().map(|p| p.norm.as_str()).collect()
            }
            _ => Vec::new(),
        };
        let topic_filed = std::cell::Cell::new(false);
        let groups = group(&sentence, true, |p| {
            let n = &p.norm;
            if has(n, TRY_WISH) {
                // Wanted, not done.
                return None;
            }
            if has(n, HOBBY_FIRST) && !(asked == Some(Slot::Yoga) || n.contains(" yoga ")) {
                return Some(Profile::Hobby);
            }
            // "Two classes at a gym": where the yoga was, not a sport.
            let at_a_place = has(n, SOME_EXPERIENCE) && has(n, PLACES);
            let sport = is_sport(n) && !(yoga_topic && at_a_place);
            // "Yoga? Mai. Preferisco leggere.": a pastime closes the topic.
            if yoga_topic && !sport && !is_hobby(n) {
                // One fact: the clauses after the first are its details.
                return (!topic_filed.replace(true) || starts_anew(n)).then_some(Profile::Yoga);
            }
            if (about_yoga || asked == Some(Slot::Yoga))
                && (n.contains(" yoga ")
                    // "Ho fatto pilates per un paio d'anni": experience of
                    // what looks like yoga and is not.
                    || has(n, SOME_EXPERIENCE)
                        && !has(n, PAST_SPORT_ONLY)
                        && !has(n, &["pilates", "tai chi", "qi gong", "barre"])
                        // "Da ragazza facevo atletica": a sport's past, unless
                        // the sport's word is where ("lezioni in palestra") or
                        // the stretching is the experience.
                        && (!is_sport(n)
                            || at_a_place
                            || has(n, &["stretch*"]))
                    // At the yoga question a pastime and nothing of yoga
                    // ("I love music and fashion") is a hobby, and the
                    // question is still unanswered.
                    // Only the answer's first sentence: "Un giorno mi
                    // piacerebbe provare il surf, ma è un'altra storia" after
                    // it is no yoga.
                    || (asked == Some(Slot::Yoga)
                        && nth == 0
                        && !sport
                        && !is_hobby(n)
                        // "Interessante." to the chat's answer before it.
                        && !is_reaction(n)
                        && !request_turn
                        // "Poi ho dovuto smettere per il gomito": the end of
                        // a sport told before, no yoga.
                        && !gives_up(n)))
            {
                // "Off and on for a decade, nothing fancy" is one answer.
                // A clause with its own subject is a fact of its own.
                return (!topic_filed.replace(true) || n.contains(" yoga ") || starts_anew(n))
                    .then_some(Profile::Yoga);
            }
            let past =
                has(n, PAST) || past_opening || given_up.contains(&n.as_str()) || gives_up(n);
            let strong_past = has(n, STRONG_PAST);
            let did = strong_past && has(n, ACTIVITY_VERBS);
            let played = has(n, PAST_VERBS);
            if (sport || did || (strong_past && asked == Some(Slot::Sports))) && past
                || sport && played
            {
                Some(Profile::Past)
            } else if sport && !has(n, NONE) {
                Some(Profile::Current)
            } else if is_hobby(n) && !has(n, NONE) {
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
        if groups.is_empty() && sentence.iter().any(|p| gives_up(&p.norm)) {
            if let Some((Profile::Past, t)) = last.as_mut() {
                // "Da giovane giocavo a tennis. Poi ho dovuto smettere."
                for p in &sentence {
                    t.push_str(", ");
                    t.push_str(&p.text);
                }
                continue;
            }
        }
        // "I'm a swimmer. Well, was.": the fact before is the past.
        if groups.is_empty() && was_then(&sentence) {
            if let Some((f @ Profile::Current, _)) = last.as_mut() {
                *f = Profile::Past;
                continue;
            }
        }
        // "Four times a week. No, three.": how often, in sentences of their
        // own after the sport, even when no question was pending.
        let detail_of_sport = matches!(last, Some((Profile::Current, _)))
            && sentence
                .iter()
                .all(|p| has(&p.norm, FREQUENCY) || is_correction(&p.norm));
        if groups.is_empty() && (asked == Some(Slot::Sports) || detail_of_sport) {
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
        let mut groups = groups;
        // "I play squash. Well, I used to…", "gioco a tennis... anzi,
        // giocavo": the sport just told is the past.
        let corrected = matches!(
            (groups.first(), &last),
            (Some((Profile::Past, t)), Some((Profile::Current, _)))
                if corrects_to_past(&norm(t))
        );
        if corrected {
            groups.remove(0);
            if let Some((f, _)) = last.as_mut() {
                *f = Profile::Past;
            }
        }
        if let Some(l) = last.take() {
            filed.push(l);
        }
        last = groups.pop();
        filed.extend(groups);
    }
    filed.extend(last);
    let mut current_filed = false;
    let mut yoga_told: Vec<String> = Vec::new();
    for (field, fact) in filed {
        current_filed |= field == Profile::Current;
        match field {
            Profile::Current => Facts::add(&mut facts.current_sports, fact),
            Profile::Past => Facts::add(&mut facts.past_sports, fact),
            Profile::Hobby => Facts::add(&mut facts.hobbies, fact),
            Profile::NoSport => none_said = true,
            Profile::Yoga => {
                if !crate::agent::intent::is_filler(&fact) {
                    yoga_told.push(never_or(&fact));
                    yoga_seen = true;
                }
                continue;
            }
        }
        sport_seen |= field != Profile::NoSport;
    }
    // "Not really. I went to a class at uni, twice": the experience told
    // says more than the "never" before it.
    let some = yoga_told
        .iter()
        .any(|y| !matches!(y.as_str(), "never" | "mai") && has(&norm(y), SOME_EXPERIENCE));
    for y in yoga_told {
        if !(some && matches!(y.as_str(), "never" | "mai")) {
            Facts::add(&mut facts.yoga_experience, y);
        }
    }
    if yoga_seen {
        filled.push(Slot::Yoga);
    }
    match asked {
        // "I've done yoga on and off for years" asked about sports: yoga,
        // and the sports question is still open.
        Some(Slot::Sports)
            if (answers_sports(text) || none_said)
                && !(yoga_seen && !sport_seen && !none_said && !is_hobby(&all)) =>
        {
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

/// Places that share a sport's word: "classes at a gym", "in palestra".
const PLACES: &[&str] = &[
    "at a gym",
    "at the gym",
    "at my gym",
    "in a gym",
    "in the gym",
    "at a pool",
    "at the pool",
    "in palestra",
    "alla palestra",
    "in una palestra",
    "in piscina",
];

/// How often, in words: a detail of the sport before it.
const FREQUENCY: &[&str] = &[
    "a week",
    "a day",
    "every day",
    "per week",
    "times",
    "twice",
    "weekly",
    "daily",
    "a month",
    "weekend",
    "weekends",
    "volte",
    "a settimana",
    "alla settimana",
    "al giorno",
    "ogni",
    "al mese",
];

/// "No, three", "anzi no": a correction of the detail before.
/// "Well, my grandson has", "anzi, lo fa mio figlio": the fact just told
/// belongs to someone else.
fn takes_it_back(norm: &str) -> bool {
    let rest = norm
        .trim()
        .trim_start_matches("well ")
        .trim_start_matches("actually ")
        .trim_start_matches("anzi ")
        .trim_start_matches("beh ")
        .trim_start_matches("no ");
    let n = format!(" {rest} ");
    about_someone_else(&n)
        && words_count(&n) <= 4
        && matches!(
            rest.split_whitespace().last(),
            Some("has" | "does" | "is" | "did" | "ha" | "fa" | "lui" | "lei")
        )
}

/// After a clause about someone else, a clause that goes on about them:
/// an aside ("the show-off", "buonanima") or a verb in the third person
/// with no subject of its own ("giocava a bocce", "runs ultramarathons",
/// "torna tutto sudato"). "esco tutte le domeniche", "I swim": the user's.
fn still_theirs(norm: &str) -> bool {
    const SELF: &[&str] = &[
        "i", "i'm", "im", "me", "my", "myself", "io", "mi", "ho", "sono", "we", "noi",
    ];
    let words: Vec<&str> = norm.split_whitespace().collect();
    if words.iter().any(|w| SELF.contains(w)) {
        return false;
    }
    let first = words
        .iter()
        .copied()
        .find(|w| {
            !matches!(
                *w,
                "and"
                    | "e"
                    | "also"
                    | "anche"
                    | "poi"
                    | "still"
                    | "ancora"
                    | "adesso"
                    | "now"
                    | "ora"
                    | "then"
                    | "who"
                    | "che"
            )
        })
        .unwrap_or("");
    let aside = words.len() <= 2
        || matches!(
            first,
            "the" | "a" | "an" | "il" | "la" | "lo" | "un" | "una" | "uno"
        );
    let third_person_en = first.chars().count() > 2
        && (first.ends_with('s') && !first.ends_with("ss") || first.ends_with("ed"))
        || matches!(
            first,
            "is" | "was" | "has" | "does" | "did" | "goes" | "plays"
        );
    let third_person_it = first.chars().count() >= 2
        && (first.ends_with("ava") || first.ends_with("eva") || first.ends_with('a'))
        && !first.ends_with("ia");
    aside || third_person_en || third_person_it
}

/// A past told as the correction of what was just said: "Well, I used to,
/// until my elbow packed in", "anzi, giocavo"; not a sport of its own.
fn corrects_to_past(norm: &str) -> bool {
    let lead = has_lead(
        norm,
        &[
            "well",
            "actually",
            "anzi",
            "cioe",
            "or rather",
            "i mean",
            "beh",
            "no",
            "sorry",
            "ok",
        ],
    ) || has_lead(norm, &["i used to", "used to"]);
    let imperfect = norm.split_whitespace().any(|w| {
        w.chars().count() >= 5 && (w.ends_with("avo") || w.ends_with("evo") || w.ends_with("ivo"))
    });
    lead && !is_sport(norm) && (has(norm, PAST) || has(norm, PAST_VERBS) || imperfect)
}

fn is_correction(norm: &str) -> bool {
    has(norm, &["no", "anzi", "actually", "well", "i mean", "cioe"]) && words_count(norm) <= 4
}

/// A sentence that only puts the fact before in the past: "Well, was.",
/// "used to be", "not any more", "ex".
fn was_then(sentence: &[Piece]) -> bool {
    let t: Vec<&str> = sentence.iter().map(|p| p.norm.trim()).collect();
    matches!(
        t.join(" ").as_str(),
        "was"
            | "well was"
            | "i was"
            | "used to be"
            | "used to"
            | "not any more"
            | "not anymore"
            | "ex"
            | "ero"
            | "una volta"
            | "non piu"
            | "not now"
    )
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
mod tests;
