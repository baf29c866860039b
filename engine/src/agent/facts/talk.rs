//! What the user says during the training and at the feedback question:
//! difficulties and opinions of the session, and past sports volunteered.

use super::clauses::{
    group, has_lead, is_discourse, norm, statements, tidy_clause, words_count, Piece,
};
use super::cues::*;
use super::{capture, Facts};
use crate::agent::intent::{self, has};

#[derive(Debug, Clone, Copy, PartialEq)]
enum Talk {
    Hard,
    Opinion,
}

/// Whether a cue in `cues` has a negator among the four words before it.
pub(super) fn negated(norm: &str, cues: &[&str]) -> bool {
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
pub(super) fn is_difficulty(norm: &str) -> bool {
    has(norm, NEGATIVE_FORMS)
        || difficulty_cue(norm) && !negated(norm, DIFFICULT) && !negated(norm, DIFFICULT_MORE)
        || body_let_down(norm)
}

/// "My right wrist really doesn't like this one", "le ginocchia non mi
/// tenevano": a part of the body that did not do its part, with no
/// difficulty word to turn round ("my knee didn't hurt") and nothing good
/// said of it.
fn body_let_down(norm: &str) -> bool {
    let liked = has(norm, POSITIVE) && !negated(norm, POSITIVE);
    !difficulty_cue(norm)
        && !liked
        && !has(norm, FEEDBACK_WORDS)
        && has(norm, BODY_PARTS)
        && negated(norm, BODY_PARTS_AND_AFTER)
}

/// Words that liken the body to something ("like overcooked spaghetti",
/// "come due secchi d'acqua", "two rusty springs").
const SIMILE: &[&str] = &[
    "feel like",
    "feels like",
    "felt like",
    "like a",
    "like an",
    "like two",
    "like someone",
    "like i'd",
    "like i had",
    "come un",
    "come una",
    "come uno",
    "come due",
    "come se",
    "come dei",
    "come delle",
    "erano due",
    "were two",
    "sono due",
    "like jelly",
    "like holding",
    "like carrying",
    "like being",
    "like lead",
];

/// A simile: one of [`SIMILE`], or "like" before a doing ("like running
/// uphill").
fn likens(n: &str) -> bool {
    let w: Vec<&str> = n.split_whitespace().collect();
    has(n, SIMILE)
        || w.windows(2)
            .any(|p| p[0] == "like" && p[1].ends_with("ing") && p[1].chars().count() > 4)
}

/// What a part of the body does when it is not well: "the knees grumbled",
/// "the second one got my shoulder", "la spalla non tiene".
const COMPLAINTS: &[&str] = &[
    "grumbl*",
    "burn*",
    "hate*",
    "scream*",
    "pesa*",
    "pung*",
    "brucia*",
    "tira",
    "tirano",
    "object*",
    "annoy*",
    "suck*",
    "got my",
    "shame",
    "pity",
    "remind*",
    "protest*",
    "complain*",
    "weird",
    "strano",
    "strana",
    "fastidio*",
    "capricci",
    "not",
    "no",
    "non",
    "n't",
    "wouldn't",
    "doesn't",
    "didn't",
    "isn't",
    "won't",
    "niente da fare",
];

/// A clause that is only a part of the body ("il ginocchio sinistro", "my
/// back!"): said during the training, it hurts.
fn body_alone(norm: &str) -> bool {
    const AROUND: &[&str] = &[
        "the", "my", "il", "la", "lo", "le", "i", "gli", "mio", "mia", "left", "right", "sinistro",
        "sinistra", "destro", "destra", "oh", "ah", "ahi", "ow", "ouch",
    ];
    has(norm, BODY_PARTS)
        && norm
            .split_whitespace()
            .all(|w| AROUND.contains(&w) || has(&format!(" {w} "), BODY_PARTS))
}

/// "Harder than I thought", "più faticoso di quanto pensassi": the session
/// measured against something, an opinion of it when it answers "how was
/// it?" and names no part of the body.
fn is_comparison(norm: &str) -> bool {
    has(
        norm,
        &[
            "harder than",
            "easier than",
            "tougher than",
            "more tiring than",
            "piu faticoso di",
            "piu faticosa di",
            "piu difficile di",
            "piu dura di",
            "piu duro di",
            "piu facile di",
        ],
    ) && !has(norm, BODY_PARTS)
}

/// A body part followed by what it did not do: the negation comes after
/// the part ("my knees wouldn't do it"), so the words after it are looked at.
const BODY_PARTS_AND_AFTER: &[&str] = &[
    "like*",
    "do",
    "hold",
    "work",
    "want",
    "tenev*",
    "teneva",
    "regg*",
    "viene",
    "veniva",
    "vogliono",
    "voleva",
    "volevano",
    "cooperat*",
    "play",
    "bend",
    "piega*",
];

/// "Not hard at all", "non mi ha dato problemi": an opinion.
fn is_turned_round(norm: &str) -> bool {
    difficulty_cue(norm) && !is_difficulty(norm)
}

fn is_opinion(norm: &str) -> bool {
    (has(norm, POSITIVE) && !negated(norm, POSITIVE))
        || is_turned_round(norm)
        || (has(norm, DISLIKE) && !negated(norm, DISLIKE))
}

/// What the user says during the training and at the feedback question,
/// clause by clause: what was hard goes under difficulties, an opinion
/// about the session under feedback. `asked`: the tutor asked for feedback,
/// so whatever else the answer states is feedback too.
pub fn capture_talk(facts: &mut Facts, text: &str, asked: bool) {
    let mut found: Vec<(Talk, String)> = Vec::new();
    for sentence in statements(text) {
        let mut pieces: Vec<Piece> = Vec::new();
        for p in sentence
            .pieces
            .into_iter()
            .filter(|p| !is_discourse(&p.norm))
        {
            // "…burned in the second one, like holding shopping bags": the
            // image belongs to the clause it describes.
            match pieces.last_mut() {
                Some(prev) if has_lead(&p.norm, &["like", "come", "as if", "come se"]) => {
                    *prev = Piece::new(&format!("{}, {}", prev.text, p.text));
                }
                _ => pieces.push(p),
            }
        }
        found.extend(group(&pieces, false, |p| {
            let n = &p.norm;
            if has_lead(
                n,
                &[
                    "quanto dura",
                    "quanto durano",
                    "quanto manca",
                    "how long",
                    "how many",
                ],
            ) {
                // "ma quanto dura sta roba": a question typed without its mark.
                return None;
            }
            if is_past_sport(n)
                || is_own_hobby(n)
                || has(n, MADE_IT)
                // "I'd love to try aerial silks", not "I'll have a proper go
                // at the last one next time".
                || has(n, TRY_WISH) && (super::is_sport(n) || super::is_hobby(n))
            {
                // "I used to swim laps at the Y": a past sport, filed there.
                // "Ce l'ho fatta": how the pose went. "I'd love to try aerial
                // silks": a sport wished for, not an opinion of the session.
                None
            } else if has(n, BODY_PARTS) && likens(n) && !has(n, WISH) {
                // "My arms feel like overcooked spaghetti", "le braccia mi
                // pesano come due secchi d'acqua": the body said as an image.
                Some(Talk::Hard)
            } else if body_alone(n) {
                // "Ahi, il ginocchio sinistro": the part named alone.
                Some(Talk::Hard)
            } else if has(n, BODY_PARTS)
                && has(n, COMPLAINTS)
                && !is_opinion(n)
                && !has(n, &["careful", "prefer*", "attent*", "need to", "devo"])
            {
                // "The knees grumbled on the middle one", "the wrist thing
                // was annoying": the body named, and not well.
                Some(Talk::Hard)
            } else if has(n, WISH) || has(n, RETRY) {
                // "I'd like harder poses next time": a wish about the session.
                Some(Talk::Opinion)
            } else if asked && is_comparison(n) {
                Some(Talk::Opinion)
            } else if is_difficulty(n) {
                Some(Talk::Hard)
            } else if is_opinion(n) && (asked || words_count(n) >= 2) {
                Some(Talk::Opinion)
            } else if asked
                && (words_count(n) >= 2
                    || is_opinion(n)
                    || has(n, FEEDBACK_WORDS)
                    || has(n, VERDICTS))
            {
                // Whatever else the answer to "how was it?" says; a word
                // alone only when it judges ("fun", "piacevole"), not "really"
                // or "wait".
                Some(Talk::Opinion)
            } else {
                None
            }
        }));
    }
    // "È normale che mi tremino le gambe?": a question that tells what the
    // user feels is a difficulty all the same.
    for (sentence, asks) in intent::sentences(text) {
        let n = norm(&sentence);
        if !asks || !is_difficulty(&n) || !has(&n, FIRST_PERSON) {
            continue;
        }
        let clause = tidy_clause(sentence.trim_end_matches('?'));
        let fact = strip_question_lead(&clause);
        if fact != clause {
            found.push((Talk::Hard, fact));
        }
    }
    let mut any = false;
    for (l, fact) in found {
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
        // "Ok", "va bene": a word that is filler elsewhere is the answer here.
        if words_count(&c) > 0 && has(&n, FEEDBACK_WORDS) {
            Facts::add(&mut facts.feedback, c);
        }
    }
}

/// Words of the user's own body or self: "my knee", "mi tremano".
const FIRST_PERSON: &[&str] = &[
    "my", "i", "i'm", "me", "mi", "mio", "mia", "miei", "mie", "io",
];

/// The question asked about a feeling, without the asking: "è normale che
/// mi tremino le gambe" → "mi tremino le gambe".
fn strip_question_lead(s: &str) -> String {
    let lower = s.to_lowercase();
    for lead in [
        "ma è normale che ",
        "ma e normale che ",
        "è normale che ",
        "e normale che ",
        "è normale se ",
        "is it normal that ",
        "is it normal my ",
        "is it normal ",
        "is it ok that ",
        "is it okay that ",
        "should i worry that ",
        "perché mi ",
        "why does my ",
        "why do my ",
        "why is my ",
        "why are my ",
    ] {
        // "why does my arm…" keeps "my arm…": the owner word stays.
        let cut = lead
            .strip_suffix("my ")
            .or_else(|| lead.strip_suffix("mi "))
            .unwrap_or(lead);
        if let Some(rest) = lower
            .starts_with(lead)
            .then(|| s.get(cut.len()..))
            .flatten()
        {
            return rest.trim().to_string();
        }
    }
    s.to_string()
}

/// A clause about a sport the user did before, not about this session.
fn is_past_sport(norm: &str) -> bool {
    let mut said = Facts::default();
    capture(&mut said, norm, None);
    !said.past_sports.is_empty() && !is_difficulty(norm)
}

/// A pastime of the user's said at the feedback question or during the
/// training ("I bake most weekends"): a hobby, not an opinion. A pastime
/// named about the pose ("stiff from all the gardening") is a difficulty.
fn is_own_hobby(norm: &str) -> bool {
    let mut said = Facts::default();
    capture(&mut said, norm, None);
    !said.hobbies.is_empty() && !is_difficulty(norm) && !has(norm, POSITIVE)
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
    // A pastime clause by itself: what stands beside it in the sentence is
    // about the session ("mi sento le gambe leggere, la sera suono il piano").
    if said.hobbies.is_empty() {
        return;
    }
    for sentence in statements(text) {
        for p in sentence.pieces {
            let mut one = Facts::default();
            capture(&mut one, &p.text, None);
            if !one.hobbies.is_empty() && !is_difficulty(&p.norm) && !has(&p.norm, POSITIVE) {
                Facts::add(&mut facts.hobbies, p.text);
            }
        }
    }
}
