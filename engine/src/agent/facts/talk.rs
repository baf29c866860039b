//! What the user says during the training and at the feedback question:
//! difficulties and opinions of the session, and past sports volunteered.

use super::clauses::{group, is_discourse, norm, statements, tidy_clause, words_count};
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
        let pieces: Vec<_> = sentence
            .pieces
            .into_iter()
            .filter(|p| !is_discourse(&p.norm))
            .collect();
        found.extend(group(&pieces, false, |p| {
            let n = &p.norm;
            if is_past_sport(n) || is_own_hobby(n) || has(n, MADE_IT) {
                // "I used to swim laps at the Y": a past sport, filed there.
                // "Ce l'ho fatta": how the pose went.
                None
            } else if has(n, WISH) {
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
