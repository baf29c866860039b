//! An utterance cut into the clauses that can state a fact about the user,
//! each tidied and normalised, and grouped into facts.

use super::cues::*;
use super::talk::is_difficulty;
use crate::agent::intent::{self, has, normalise, Intent};

/// A clause as said, with its normalised words.
#[derive(Debug, Clone)]
pub(super) struct Piece {
    pub(super) text: String,
    pub(super) norm: String,
}

impl Piece {
    pub(super) fn new(text: &str) -> Piece {
        let text = tidy_clause(text);
        let norm = norm(&text);
        Piece { text, norm }
    }
}

/// [`normalise`], with Italian elisions cut off the word they join
/// ("sull'equilibrio" → "sull' equilibrio"), so cues match the word.
/// English contractions ("can't", "I'm") and "l'ho" are left whole: no
/// vowel follows.
pub(super) fn norm(text: &str) -> String {
    let n = normalise(text);
    let mut out = String::with_capacity(n.len() + 8);
    let mut chars = n.chars().peekable();
    while let Some(c) = chars.next() {
        out.push(c);
        if c == '\'' && chars.peek().is_some_and(|v| "aeiou".contains(*v)) {
            out.push(' ');
        }
    }
    // Rome's "nun ce la faccio" is "non" (texting's "nn" is read out by
    // `normalise`).
    out.replace(" nun ", " non ")
}

/// The sentences of an utterance, each cut into clauses at commas and
/// conjunctions, keeping only clauses that can state a fact about the user:
/// questions, requests ("next one", "let's stop"), instructions to the robot,
/// words about the robot and bare acknowledgements are left out.
pub(super) fn statements(text: &str) -> Vec<Sentence> {
    let mut out = Vec::new();
    // "Yoga? Not really. I went to a class at uni": the echo alone opens
    // the topic of the sentences after it.
    let mut topic_open = false;
    let sentences = intent::sentences(text);
    let orders = intent::said_to_the_robot(&sentences);
    for ((sentence, question), order) in sentences.into_iter().zip(orders) {
        let whole = norm(&sentence);
        if order {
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
        let mut yoga_topic = topic_open;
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
                        | "yoga itself"
                        | "oh yoga itself"
                        | "yoga then"
                        | "quanto allo yoga"
                        | "lo yoga in se"
                );
                yoga_topic |= echo;
                !echo && !matches!(norm(p).trim(), "sport" | "sports" | "lo sport")
            })
            .map(|(_, p)| Piece::new(p))
            .filter(|p| !p.norm.trim().is_empty())
            .filter(|p| !is_ack(&p.norm) && !introduces(p) && !is_hedge(&p.norm))
            .filter(|p| !PREAMBLES.contains(&p.norm.trim()))
            // ", which is murder on my back": an aside about the clause before;
            // "I'll tell my daughter": news for someone else, no opinion.
            .filter(|p| !has_lead(&p.norm, ASIDES))
            // A plan for next time is kept though it names a pose ("I'll
            // have a proper go at the last one"); "I want to stop" is not.
            .filter(|p| {
                !is_request(&p.text)
                    || is_difficulty(&p.norm)
                    || has(&p.norm, RETRY) && !has(&p.norm, intent::START_WORDS)
            })
            .filter(|p| !about_the_robot(&p.norm))
            .collect();
        if pieces.is_empty() {
            topic_open |= yoga_topic;
        } else {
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
pub(super) fn split_at(text: &str, sep: &str) -> Vec<String> {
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
            // "Short and sweet", "veloce e chiara": two words that judge
            // one thing; a sport or pastime after "and" is a fact of its own.
            let one_word = |s: &str| s.split_whitespace().count() == 1;
            let pair = matches!(sep, " and " | " e ")
                && one_word(&a)
                && one_word(&b)
                && !is_activity_word(&norm(part))
                && !is_ack(&norm(&a))
                && !is_ack(&norm(&b));
            if pair
                || PAIRS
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

fn is_activity_word(n: &str) -> bool {
    super::is_sport(n) || super::is_hobby(n)
}

/// A sentence's fact-bearing clauses, and all its words.
pub(super) struct Sentence {
    pub(super) pieces: Vec<Piece>,
    pub(super) whole: String,
    /// It opened with "and yoga, …": what follows is about yoga.
    pub(super) yoga_topic: bool,
}

pub(super) fn is_question(norm: &str, sentence_asks: bool) -> bool {
    has_lead(norm, QUESTION_LEADS_EN) || (sentence_asks && has_lead(norm, QUESTION_LEADS_IT))
}

/// "I'm Anika", "mi chiamo Tommaso": the name, already known.
pub(super) fn introduces(p: &Piece) -> bool {
    // "This is hard" is no introduction: only a short clause with a name
    // written as one.
    has(&p.norm, &["my name", "name's", "mi chiamo"])
        || (words_count(&p.norm) <= 3
            && has(&p.norm, &["i'm", "im", "sono", "i am", "this is"])
            && intent::extract_name(&p.text).is_some_and(|n| p.text.contains(&n)))
}

/// "Interessante.", "Oh, I see.": a reaction to the robot's words and
/// nothing else.
pub(super) fn is_reaction(norm: &str) -> bool {
    let mut rest = format!(" {} ", norm.trim());
    // Longest first: "how interesting" before "interesting".
    let mut cues: Vec<&str> = REACTIONS.to_vec();
    cues.sort_by_key(|c| std::cmp::Reverse(c.len()));
    let mut found = false;
    for c in cues {
        let pat = format!(" {c} ");
        while rest.contains(&pat) {
            rest = rest.replacen(&pat, " ", 1);
            found = true;
        }
    }
    // "Oh yes" answers; "ah ok, interesting" does not.
    found
        && rest.split_whitespace().all(|w| {
            matches!(
                w,
                "ok" | "okay" | "well" | "right" | "bene" | "allora" | "dunque" | "very" | "molto"
            )
        })
}

pub(super) fn is_ack(norm: &str) -> bool {
    intent::is_filler(norm) || norm.split_whitespace().all(|w| ACKS.contains(&w))
}

pub(super) fn is_request(text: &str) -> bool {
    matches!(
        intent::classify(text),
        Intent::Ready | Intent::Stop | Intent::Skip
    )
}

pub(super) fn about_the_robot(norm: &str) -> bool {
    // "Un corso di sei mesi": the number six, not "you are".
    let six = |w: &str| {
        matches!(
            w,
            "mesi"
                | "anni"
                | "volte"
                | "settimane"
                | "giorni"
                | "ore"
                | "minuti"
                | "km"
                | "chilometri"
                | "lezioni"
                | "persone"
                | "mese"
                | "o"
                | "e"
                | "sette"
                | "cinque"
        )
    };
    let words: Vec<&str> = norm.split_whitespace().collect();
    let kept: Vec<&str> = words
        .iter()
        .enumerate()
        .filter(|(i, w)| !(**w == "sei" && words.get(i + 1).is_some_and(|n| six(n))))
        .map(|(_, w)| *w)
        .collect();
    let n = format!(" {} ", kept.join(" "));
    has(&n, SECOND_PERSON) && !has(&n, POSITIVE)
}

/// A clause as a fact: trimmed, leading fillers and pronouns dropped
/// ("Well, I play football twice a week" → "play football twice a week").
pub(super) fn tidy_clause(p: &str) -> String {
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
            "now ",
            "le premetto che ",
            "premetto che ",
            "diciamo che ",
            "le dico che ",
            "ti dico che ",
            "devo dire che ",
            "le dirò che ",
            "le diro che ",
            "for the record ",
            "per la cronaca ",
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

/// Whether the clause opens with one of `leads` (whole words).
pub(super) fn has_lead(norm: &str, leads: &[&str]) -> bool {
    leads.iter().any(|w| norm.starts_with(&format!(" {w} ")))
}

/// "If that counts", "se conta": the clause hedges and states nothing.
pub(super) fn is_hedge(norm: &str) -> bool {
    let t = norm.trim();
    HEDGES.contains(&t)
}

/// A clause about someone else ("my husband plays golf", "lei fa yoga").
/// A piece that says nothing but a discourse marker ("to be fair", "dunque").
pub(super) fn is_discourse(norm: &str) -> bool {
    let t = norm.trim();
    // "T, A, M, S": a name spelled out is no fact.
    super::cues::DISCOURSE.contains(&t) || t.split_whitespace().all(|w| w.chars().count() == 1)
}

pub(super) fn about_someone_else(norm: &str) -> bool {
    (has_lead(norm, OTHER_PERSON) || kin_lead(norm)) && !has(norm, WITH_ME)
}

/// "My grandson plays rugby", "my son's mad about football", "il mio
/// vicino va in bici": a clause whose subject is one of the user's people.
fn kin_lead(norm: &str) -> bool {
    const MINE: &[&str] = &["my", "our", "mio", "mia", "miei", "mie", "nostro", "nostra"];
    let w: Vec<&str> = norm.split_whitespace().collect();
    let (poss, kin) = match w.as_slice() {
        ["il" | "la" | "i" | "le", p, k, ..] => (*p, *k),
        [p, k, ..] => (*p, *k),
        _ => return false,
    };
    let kin = kin.trim_end_matches("'s").trim_end_matches('\'');
    // "The wife does parkrun every Saturday": British English says "the"
    // for the closest of one's people.
    let the_kin = poss == "the"
        && matches!(
            kin,
            "wife" | "missus" | "husband" | "hubby" | "kids" | "boys" | "girls" | "lads"
        );
    (MINE.contains(&poss) && KIN.contains(&kin)) || the_kin
}

pub(super) fn words_count(s: &str) -> usize {
    s.split_whitespace().count()
}

/// The fields a sentence's clauses go to. A clause that points nowhere
/// (`None`) belongs with the clause before it in the same sentence, or the
/// one after ("I go running, about 5 km" is one fact).
pub(super) fn group<L: Copy + PartialEq>(
    pieces: &[Piece],
    attach: bool,
    label: impl Fn(&Piece) -> Option<L>,
) -> Vec<(L, String)> {
    let labels: Vec<Option<L>> = pieces.iter().map(&label).collect();
    let mut owner: Vec<Option<usize>> = Vec::with_capacity(pieces.len());
    for i in 0..pieces.len() {
        owner.push(if labels[i].is_some() {
            Some(i)
        } else if !attach || starts_anew(&pieces[i].norm) && !gives_up(&pieces[i].norm) {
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

/// "…and I gave it up after my hip surgery", "e ho smesso": why a sport
/// ended belongs with the sport, though the clause has a subject of its own.
pub(super) fn gives_up(norm: &str) -> bool {
    // "Non ho mai smesso", "I quit smoking": not a sport's end.
    let other = has(
        norm,
        &[
            "smoking",
            "drinking",
            "my job",
            "fumare",
            "di fumare",
            "il lavoro",
        ],
    ) || super::talk::negated(
        norm,
        &["smesso", "stopped", "quit", "gave up", "gave it up"],
    );
    !other
        && has(
            norm,
            &[
                "gave it up",
                "gave up",
                "give it up",
                "given up",
                "given it up",
                // "I've had to give up the badminton".
                "had to give up",
                "have to give up",
                "quit",
                "stopped",
                "packed it in",
                "packed in",
                "smesso",
                "smettere",
                "ho lasciato",
                "lasciato perdere",
                "mollato",
                // "la corsa l'ho mollata", "l'ho lasciata".
                "mollata",
                "mollati",
                "mollate",
                "l'ho lasciata",
                "l'ho lasciato",
            ],
        )
}

/// A clause with its own subject ("I'm quite flexible") is a statement of
/// its own, not a detail of the one before.
pub(super) fn starts_anew(norm: &str) -> bool {
    has_lead(
        norm,
        &[
            "i", "i'm", "im", "i've", "i'd", "i'll", "my", "we", "it", "it's", "its", "that",
            "this", "io", "sono", "ho", "mi", "sto",
        ],
    )
}
